//! `cli bench`: speed measurements a user can run without the benchmark harness.

use anyhow::Context;
use physics::bench::real_time_factor;
use physics::model::ModelVariant;
use physics::world::WorldConfig;
use std::io::Write;

/// What to measure.
#[derive(Debug, clap::Subcommand)]
pub enum Target {
    /// Real-time factor of the simulated robot standing: one world, then N worlds in parallel.
    Physics(PhysicsArgs),
}

/// Options of `cli bench physics`.
#[derive(Debug, clap::Args)]
pub struct PhysicsArgs {
    /// Worlds stepped in parallel in the second measurement.
    #[arg(long, default_value_t = 8)]
    pub worlds: usize,
    /// Threads for the parallel measurement [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Simulated seconds per world.
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Simulate all 20 joints instead of the 12-joint walking model.
    #[arg(long)]
    pub full: bool,
}

/// Runs a measurement and prints the figures.
pub fn run(target: &Target, out: &mut dyn Write) -> anyhow::Result<()> {
    match target {
        Target::Physics(args) => {
            let mut config = WorldConfig::default();
            if args.full {
                config.model.variant = ModelVariant::Full20;
            }
            let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
            writeln!(
                out,
                "| worlds | threads | simulated s per wall s | µs per world step | env steps/s (0.509 s each) |"
            )?;
            writeln!(out, "|---|---|---|---|---|")?;
            for (worlds, threads) in [(1, 1), (args.worlds, threads)] {
                let r = real_time_factor(&config, worlds, threads, args.seconds)
                    .context("physics benchmark")?;
                writeln!(
                    out,
                    "| {} | {} | {:.1} | {:.1} | {:.0} |",
                    r.worlds,
                    r.threads,
                    r.real_time_factor,
                    r.micros_per_world_step,
                    r.real_time_factor / env::footstep::task::DOUBLE_STEP_PERIOD
                )?;
            }
            Ok(())
        }
    }
}
