//! The `cli` binary: parses the command line and reports errors without a backtrace.

use clap::Parser;
use std::process::ExitCode;

/// mimalloc rather than glibc's malloc: the PPO update's thousands of small buffers a
/// minibatch, allocated on one thread and freed on another, took a tenth of its time.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    let stdout = std::io::stdout();
    match cli::run(args, &mut stdout.lock()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("error: {}", cli::error_message(&err));
            ExitCode::FAILURE
        }
    }
}
