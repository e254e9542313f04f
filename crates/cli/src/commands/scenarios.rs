//! `cli scenarios`: generate a scenario set.

use anyhow::{Context, bail};
use env::ScenarioSet;
use std::io::Write;
use std::path::PathBuf;

/// The seed of the default evaluation set.
pub const DEFAULT_SEED: u64 = env::ScenarioSet::EVALUATION_SEED;

/// Options of `cli scenarios`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of scenarios.
    #[arg(long, default_value_t = 500)]
    pub n: usize,
    /// Seed; scenario i depends only on the seed and i, so smaller sets are prefixes.
    #[arg(long, default_value_t = DEFAULT_SEED)]
    pub seed: u64,
    /// Place 6 robot obstacles and the ball in every scenario (thesis §5.1).
    #[arg(long)]
    pub obstacles: bool,
    /// Where to write the set (JSON; the format is documented in the env crate's
    /// `footstep::scenario_set` module and in the README).
    #[arg(long)]
    pub out: PathBuf,
}

/// Generates the set and writes it atomically.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let max = env::footstep::scenario_set::MAX_SCENARIOS;
    if !(1..=max).contains(&args.n) {
        bail!("--n {}: a scenario set holds 1 to {max} scenarios", args.n);
    }
    let set = ScenarioSet::generate(args.n, args.seed, args.obstacles);
    set.save(&args.out)
        .context("cannot write the scenario set")?;
    writeln!(
        out,
        "wrote {} scenarios ({} obstacles, seed {}) to {}",
        args.n,
        if args.obstacles { "with" } else { "without" },
        args.seed,
        args.out.display()
    )?;
    Ok(())
}
