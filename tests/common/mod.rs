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
