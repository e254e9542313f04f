//! Helpers the end-to-end tests share: running the command line in-process and checking
//! figure files.

#![allow(dead_code)] // each test file uses a different part

use clap::Parser;
use std::path::Path;

/// Runs `cli ARGS…` in-process and returns what it wrote to its output.
pub fn run_cli(args: &[&str]) -> anyhow::Result<String> {
    let cli = cli::Cli::try_parse_from(std::iter::once("cli").chain(args.iter().copied()))?;
    let mut out = Vec::new();
    cli::run(cli, &mut out)?;
    Ok(String::from_utf8(out)?)
}

/// Trains a tiny footstep2d policy (512 steps, 4 environments, evaluations every 256 steps)
/// into `run`, its configuration file beside it in `dir`; returns what `train` printed.
pub fn train_tiny(dir: &Path, run: &Path) -> String {
    let small = dir.join("small.toml");
    std::fs::write(
        &small,
        "n_envs = 4\nn_steps = 64\nbatch_size = 128\nn_epochs = 2\n",
    )
    .unwrap();
    run_cli(&[
        "train",
        "--steps",
        "512",
        "--config",
        p(&small),
        "--out",
        p(run),
        "--eval-freq",
        "256",
        "--eval-episodes",
        "4",
        "--quiet",
    ])
    .unwrap()
}

/// The path as a command-line argument.
pub fn p(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// Checks that the file is a PNG of more than 10 kB and returns its width and height.
pub fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is not a PNG",
        path.display()
    );
    assert!(
        bytes.len() > 10_000,
        "{}: only {} bytes",
        path.display(),
        bytes.len()
    );
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}

/// Checks that the file is a PNG of more than 10 kB, `width` wide and (unless 0) `height` high.
pub fn assert_png(path: &Path, (width, height): (u32, u32)) {
    let (w, h) = png_size(path);
    assert_eq!(w, width, "{}", path.display());
    if height > 0 {
        assert_eq!(h, height, "{}", path.display());
    }
}
