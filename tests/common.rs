//! Helpers shared by the tests that run the real `angle-diag` executable.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The executable under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_angle-diag"))
}

/// A bundled recording in `testdata/`.
pub fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("testdata")
        .join(name)
}

/// Runs the executable with `args` and collects its output.
pub fn run(args: &[&str]) -> Output {
    bin().args(args).output().expect("runs")
}

/// Standard output as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Standard error as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}
