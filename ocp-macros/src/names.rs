//! Name helpers shared by parsing and checking: the built-in constants, "did you mean"
//! suggestions by edit distance, and the message for `a::b` paths (which a spec cannot use).

/// The built-in constants, readable in every expression and bound side.
pub const CONSTANTS: &[(&str, f64)] = &[
    ("PI", std::f64::consts::PI),
    ("E", std::f64::consts::E),
    ("TAU", std::f64::consts::TAU),
];

/// The value of the built-in constant `name`, if it is one.
pub fn constant(name: &str) -> Option<f64> {
    CONSTANTS.iter().find(|(n, _)| *n == name).map(|c| c.1)
}

/// The number of single-character insertions, deletions and substitutions turning `a` into
/// `b` (Levenshtein distance), computed row by row.
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

/// The largest edit distance at which a candidate still counts as a likely misspelling of a
/// name of `len` characters: one edit per three characters, at least one, and always fewer
/// edits than characters (so `g` is not taken for a misspelt `h`).
fn tolerance(len: usize) -> usize {
    (len / 3).max(1).min(len.saturating_sub(1))
}

/// The closest of `candidates` to `name`, if one is close enough to be a likely misspelling.
/// A candidate differing only in letter case always qualifies. Ties go to the alphabetically
/// first candidate, so the suggestion does not depend on the order of `candidates`.
pub fn closest<'a, I>(name: &str, candidates: I) -> Option<&'a str>
where
    I: IntoIterator<Item = &'a str>,
{
    let limit = tolerance(name.chars().count());
    let lower = name.to_lowercase();
    candidates
        .into_iter()
        .filter(|c| *c != name)
        .map(|c| {
            let d = if c.to_lowercase() == lower {
                0
            } else {
                edit_distance(name, c)
            };
            (d, c)
        })
        .filter(|(d, _)| *d <= limit)
        .min()
        .map(|(_, c)| c)
}

/// `"; did you mean `x`?"` for the closest candidate, or nothing.
pub fn did_you_mean<'a, I>(name: &str, candidates: I) -> String
where
    I: IntoIterator<Item = &'a str>,
{
    match closest(name, candidates) {
        Some(c) => format!("; did you mean `{c}`?"),
        None => String::new(),
    }
}

/// The message for a path such as `std::f64::consts::PI` used where a name is expected. A
/// path ending in a built-in constant suggests that constant, another path through `consts`
/// lists the built-in constants, and one ending in a supported function (`f64::sqrt`)
/// suggests calling it directly.
pub fn path_message(path: &syn::Path, functions: &[&str]) -> String {
    let segments: Vec<String> = path.segments.iter().map(|s| s.ident.to_string()).collect();
    let text = segments.join("::");
    let last = segments.last().map(String::as_str).unwrap_or_default();
    if constant(last).is_some() {
        return format!(
            "paths are not supported in a spec: write the built-in constant `{last}` instead of \
             `{text}`"
        );
    }
    if segments.iter().any(|s| s == "consts") {
        let builtins: Vec<&str> = CONSTANTS.iter().map(|c| c.0).collect();
        return format!(
            "paths such as `{text}` are not supported in a spec; the built-in constants are {} \
             (write others as expressions, such as `PI / 2.0` or `2.0.sqrt()`)",
            builtins.join(", ")
        );
    }
    if functions.contains(&last) {
        return format!(
            "paths are not supported in a spec: call `{last}(..)` or the method `.{last}()` \
             instead of `{text}`"
        );
    }
    format!("paths such as `{text}` are not supported in a spec; use a declared name")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("", ""), 0);
        assert_eq!(edit_distance("abc", ""), 3);
        assert_eq!(edit_distance("", "ab"), 2);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("stage_cots", "stage_cost"), 2);
        assert_eq!(edit_distance("vx", "vy"), 1);
        assert_eq!(edit_distance("px", "px"), 0);
    }

    #[test]
    fn suggestions_are_close_and_deterministic() {
        let names = ["w_pos", "w_u", "w_term", "px", "py"];
        assert_eq!(closest("w_poss", names), Some("w_pos"));
        assert_eq!(closest("W_POS", names), Some("w_pos"));
        // `pz` is one edit from both `px` and `py`: the alphabetically first wins.
        assert_eq!(closest("pz", names), Some("px"));
        assert_eq!(closest("pz", names.iter().rev().copied()), Some("px"));
        // A one-letter name is only matched up to letter case.
        assert_eq!(closest("g", ["h"]), None);
        assert_eq!(closest("h", ["H"]), Some("H"));
        // Far names are not suggested, nor the name itself.
        assert_eq!(closest("speed", names), None);
        assert_eq!(closest("px", ["px"]), None);
        assert_eq!(did_you_mean("speed", names), "");
        assert_eq!(did_you_mean("w_uu", names), "; did you mean `w_u`?");
    }

    #[test]
    fn constants_and_paths() {
        assert_eq!(constant("PI"), Some(std::f64::consts::PI));
        assert_eq!(constant("TAU"), Some(std::f64::consts::TAU));
        assert_eq!(constant("pi"), None);
        let msg = |p: syn::Path| path_message(&p, &["sqrt"]);
        assert!(msg(syn::parse_quote!(std::f64::consts::E)).contains("constant `E` instead"));
        assert!(msg(syn::parse_quote!(f64::consts::SQRT_2)).contains("are PI, E, TAU"));
        assert!(msg(syn::parse_quote!(f64::sqrt)).contains("call `sqrt(..)`"));
        assert!(msg(syn::parse_quote!(a::b)).contains("`a::b` are not supported"));
    }
}
