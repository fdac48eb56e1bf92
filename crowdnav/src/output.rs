//! Writing result files so that nothing half-written looks complete: each file is written
//! under a temporary name in its directory and renamed into place at the end, and a directory
//! of several files carries an [`INCOMPLETE`] marker from before the first until after the
//! last.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The marker file of a directory whose files are being written, or whose writer stopped
/// before it finished.
pub const INCOMPLETE: &str = "INCOMPLETE";

/// Creates `dir` (and parents) and checks that a file can be written there. When the check
/// fails, the directories it created are removed again.
pub fn prepare_dir(dir: &Path) -> std::io::Result<()> {
    let created: Vec<&Path> = dir.ancestors().take_while(|d| !d.exists()).collect();
    let probe = dir.join(format!(".crowdnav-probe-{}", std::process::id()));
    let result = std::fs::create_dir_all(dir)
        .and_then(|()| std::fs::write(&probe, b""))
        .and_then(|()| std::fs::remove_file(&probe));
    if result.is_err() {
        // Innermost first; each is empty unless something else wrote there meanwhile, and
        // then it stays.
        for d in created {
            let _ = std::fs::remove_dir(d);
        }
    }
    result
}

/// Writes the [`INCOMPLETE`] marker into `dir`, saying what it means.
pub fn mark_incomplete(dir: &Path) -> std::io::Result<()> {
    let text = "crowdnav is writing this directory, or stopped before it finished: the other \
                files here may be from an earlier run. The marker is removed once every file \
                is written.\n";
    write_all_atomic(&[(dir.join(INCOMPLETE), text.as_bytes().to_vec())])
}

/// Removes the [`INCOMPLETE`] marker from `dir`.
pub fn mark_complete(dir: &Path) -> std::io::Result<()> {
    std::fs::remove_file(dir.join(INCOMPLETE))
}

/// Whether `dir` carries the [`INCOMPLETE`] marker.
pub fn is_incomplete(dir: &Path) -> bool {
    dir.join(INCOMPLETE).exists()
}

fn temp_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}

/// Writes `data` to a temporary file next to `path` and returns its name; call
/// [`commit`] to move it into place.
pub fn stage(path: &Path, data: &[u8]) -> std::io::Result<PathBuf> {
    let tmp = temp_name(path);
    let mut f = std::fs::File::create(&tmp)?;
    f.write_all(data)?;
    f.sync_all()?;
    Ok(tmp)
}

/// Renames staged files into place, in order.
pub fn commit(staged: &[(PathBuf, PathBuf)]) -> std::io::Result<()> {
    for (tmp, path) in staged {
        std::fs::rename(tmp, path)?;
    }
    Ok(())
}

/// Writes every `(path, data)` under temporary names, then renames them all into place.
pub fn write_all_atomic(files: &[(PathBuf, Vec<u8>)]) -> std::io::Result<()> {
    let mut staged = Vec::with_capacity(files.len());
    for (path, data) in files {
        match stage(path, data) {
            Ok(tmp) => staged.push((tmp, path.clone())),
            Err(e) => {
                for (tmp, _) in &staged {
                    let _ = std::fs::remove_file(tmp);
                }
                return Err(e);
            }
        }
    }
    commit(&staged)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_leaves_no_temporaries() {
        let dir = std::env::temp_dir().join(format!("crowdnav-output-test-{}", std::process::id()));
        prepare_dir(&dir).unwrap();
        let a = dir.join("a.txt");
        let b = dir.join("b.txt");
        write_all_atomic(&[(a.clone(), b"one".to_vec()), (b.clone(), b"two".to_vec())]).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"one");
        assert_eq!(std::fs::read(&b).unwrap(), b"two");
        let n = std::fs::read_dir(&dir).unwrap().count();
        assert_eq!(n, 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn the_marker_is_there_between_the_two_calls() {
        let dir = std::env::temp_dir().join(format!("crowdnav-marker-test-{}", std::process::id()));
        prepare_dir(&dir).unwrap();
        assert!(!is_incomplete(&dir));
        mark_incomplete(&dir).unwrap();
        assert!(is_incomplete(&dir));
        mark_complete(&dir).unwrap();
        assert!(!is_incomplete(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
