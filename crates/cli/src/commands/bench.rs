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
    /// The default `cli train` on footstep2d: steps/s, where time goes, time to 99 % success.
    Train(TrainArgs),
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
        Target::Train(args) => bench_train(args, out),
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

/// Options of `cli bench train`.
#[derive(Debug, clap::Args)]
pub struct TrainArgs {
    /// The footstep task's options.
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Environment steps per measurement.
    #[arg(long, default_value_t = 1_000_000)]
    pub steps: u64,
    /// Tensor backends to measure, one training each.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "flex,ndarray"
    )]
    pub backends: Vec<BackendName>,
    /// Seed of the trainings.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scenarios of the final deterministic evaluation (the default set's first N, seed 2022).
    #[arg(long, default_value_t = 500)]
    pub eval_scenarios: usize,
}

/// A tensor backend, as the command line names it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendName {
    /// burn's flex backend (SIMD, the default).
    Flex,
    /// burn's ndarray backend.
    Ndarray,
}

/// The training success rate that counts as "learned" for the time-to-success figure.
const LEARNED_SUCCESS: f64 = 0.99;

fn bench_train(args: &TrainArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    use env::evaluation::{Summary, run_scenarios};
    use ppo::config::Backend;
    writeln!(
        out,
        "| backend | steps | wall s | steps/s | rollout s | update s | steps to {LEARNED_SUCCESS} training success | s to it | eval success | eval time [s] |"
    )?;
    writeln!(out, "|---|---|---|---|---|---|---|---|---|---|")?;
    let set = env::ScenarioSet::generate(
        args.eval_scenarios,
        super::scenarios::DEFAULT_SEED,
        args.task.obstacles,
    );
    for &name in &args.backends {
        let mut config =
            crate::config::resolve(super::EnvName::Footstep2d, args.task.obstacles, None)?;
        config.n_timesteps = args.steps;
        config.backend = match name {
            BackendName::Flex => Backend::Flex,
            BackendName::Ndarray => Backend::Ndarray,
        };
        let envs = (0..config.n_envs).map(|_| args.task.footstep2d()).collect();
        let mut trainer = ppo::Trainer::new(config, envs, args.seed)?;
        let (mut rollout, mut update) = (0.0, 0.0);
        let mut learned: Option<(u64, f64)> = None;
        while trainer.num_timesteps() < args.steps {
            let log = trainer.iterate()?;
            rollout += log.time_rollout;
            update += log.time_update;
            if learned.is_none() && log.success_rate >= LEARNED_SUCCESS {
                learned = Some((log.timesteps, trainer.elapsed()));
            }
        }
        let wall = trainer.elapsed();
        let mut eval_config = env::Footstep2dConfig::new(args.task.obstacles, args.task.noise);
        eval_config.task.max_steps = env::footstep::task::EVALUATION_MAX_STEPS;
        let mut envs: Vec<env::Footstep2d> = set
            .scenarios
            .iter()
            .map(|_| env::Footstep2d::new(eval_config))
            .collect();
        let results = run_scenarios(
            &mut envs,
            &set.scenarios,
            0,
            &mut trainer.deterministic_policy(),
        )?;
        let summary = Summary::new(&results);
        let (to_steps, to_secs) = learned.map_or(("never".into(), "–".into()), |(s, t)| {
            (s.to_string(), format!("{t:.1}"))
        });
        writeln!(
            out,
            "| {name:?} | {} | {wall:.1} | {:.0} | {rollout:.1} | {update:.1} | {to_steps} | {to_secs} | {:.3} | {:.2} ± {:.2} |",
            trainer.num_timesteps(),
            trainer.num_timesteps() as f64 / wall,
            summary.success_rate(),
            summary.success_time.0,
            summary.success_time.1,
        )?;
    }
    Ok(())
}
