//! Running the `crowdnav` binary from the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the binary with `args`.
pub fn crowdnav(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crowdnav"))
        .args(args)
        .output()
        .expect("binary runs")
}

/// Runs the binary and checks that it succeeded, showing its stderr otherwise.
pub fn crowdnav_ok(args: &[&str]) -> Output {
    let out = crowdnav(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// An empty scratch directory of this test process, `crowdnav-{suite}-{pid}-{name}`.
pub fn scratch(suite: &str, name: &str) -> PathBuf {
    let pid = std::process::id();
    let dir = std::env::temp_dir().join(format!("crowdnav-{suite}-{pid}-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch dir");
    dir
}
