//! Name helpers shared by parsing and checking: the built-in constants.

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants() {
        assert_eq!(constant("PI"), Some(std::f64::consts::PI));
        assert_eq!(constant("TAU"), Some(std::f64::consts::TAU));
        assert_eq!(constant("pi"), None);
    }
}
