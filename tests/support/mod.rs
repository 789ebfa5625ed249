//! Helpers shared by the integration tests (each test file is its own crate and takes
//! what it needs with `mod support;`).

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Output;

/// What a finished process printed on stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What a finished process printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// An empty scratch folder for one test, named by the test file's `area`, the test's
/// `name` and the process, so that parallel tests and test files never share one.
pub fn scratch(area: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-{area}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
