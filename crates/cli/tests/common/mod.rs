//! Running the `cli` binary from the integration tests.

use std::path::Path;
use std::process::Command;

/// Runs `cli args…` in `dir`: whether it succeeded, its stdout and its stderr.
pub fn cli(dir: &Path, args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_cli"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
