//! The footstep-rl command line: every job a user runs, one subcommand each.
//!
//! ```text
//!   cli ──► ppo (train, hpo, eval/report policies), baseline (eval, report, tune-baseline),
//!           env (scenarios, replay, evaluation suite), walk (walk), physics (bench), hpo,
//!           viz (figures and animations)
//!   commands: parse arguments ──► call the libraries ──► progress bars, tables, figures
//! ```
//!
//! [`Cli`] is the clap definition (its doc comments are the `--help`); [`run`] executes a
//! parsed command line, writing its regular output to the given writer so that tests can
//! run commands in-process. Each subcommand lives in its own module under [`commands`].

pub mod commands;

use clap::{Parser, Subcommand};
use std::io::Write;

/// Learn footstep plans for the Wolfgang-OP humanoid with reinforcement learning.
#[derive(Debug, Parser)]
#[command(name = "cli", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Generate a scenario set (goals, obstacles, ball) from a seed and write it as JSON.
    Scenarios(commands::scenarios::Args),
    /// Run one scenario with a given action sequence and print every step as a JSON line.
    Replay(commands::replay::Args),
    /// Train a PPO policy (footstep2d without obstacles on tuned defaults if no options).
    Train(commands::train::Args),
    /// Evaluate a policy or the baseline on a scenario set: outcome rates and success times
    /// (Tables 6.1/6.2).
    Eval(commands::eval::Args),
    /// Export a policy for robot-side programs: an ONNX graph, and safetensors weights plus a
    /// JSON description.
    Export(commands::export::Args),
    /// Average several policies of one run parameter by parameter (stochastic weight
    /// averaging), e.g. its late snapshots, into one policy.
    Average(commands::average::Args),
    /// Draw one episode of a scenario set from above: footsteps, poses, obstacles, rays, goal.
    Render(commands::render::Args),
    /// The thesis' evaluation in one command: every policy and the baseline on every scenario
    /// set, without and with noise; tables, per-episode CSV and figures in one directory.
    Report(commands::report::Args),
    /// Search PPO hyperparameters with TPE and median pruning (rl-zoo's search space).
    Hpo(commands::hpo::Args),
    /// Walk a list of footsteps or a velocity with the walking engine: the planned trunk and
    /// feet as a figure; with --physics the simulated robot over it and the gap per step.
    Walk(commands::walk::Args),
    /// Tune the navigation baseline's parameters with TPE on training scenario sets.
    TuneBaseline(commands::tune_baseline::Args),
    /// Measure speed (physics real-time factor, footstep3d steps/s, default training) and
    /// the gap between the 2D model and the simulated robot.
    #[command(subcommand)]
    Bench(commands::bench::Target),
}

/// Runs a parsed command line; regular output goes to `out`, progress and notes to stderr.
pub fn run(cli: Cli, out: &mut dyn Write) -> anyhow::Result<()> {
    match cli.command {
        Command::Scenarios(args) => commands::scenarios::run(&args, out),
        Command::Replay(args) => commands::replay::run(&args, out),
        Command::Train(args) => commands::train::run(&args, out),
        Command::Eval(args) => commands::eval::run(&args, out),
        Command::Bench(target) => commands::bench::run(&target, out),
        Command::Hpo(args) => commands::hpo::run(&args, out),
        Command::Export(args) => commands::export::run(&args, out),
        Command::Average(args) => commands::average::run(&args, out),
        Command::Render(args) => commands::render::run(&args, out),
        Command::Report(args) => commands::report::run(&args, out),
        Command::TuneBaseline(args) => commands::tune_baseline::run(&args, out),
        Command::Walk(args) => commands::walk::run(&args, out),
    }
}

/// The error and its causes on one line, `a: b: c`, leaving out a cause whose text an outer
/// message already quotes (many libraries repeat their source in their own message).
pub fn error_message(err: &anyhow::Error) -> String {
    let mut message = err.to_string();
    for cause in err.chain().skip(1) {
        let text = cause.to_string();
        if !message.contains(&text) {
            message.push_str(": ");
            message.push_str(&text);
        }
    }
    message
}
