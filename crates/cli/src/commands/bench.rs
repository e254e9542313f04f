//! `cli bench`: speed measurements a user can run without the benchmark harness, and the
//! measured gap between the 2D footstep model and the simulated robot.

use anyhow::Context;
use physics::bench::{RealTimeFactor, real_time_factor};
use physics::model::ModelVariant;
use physics::world::WorldConfig;
use std::io::Write;
use std::path::PathBuf;

/// What to measure.
#[derive(Debug, clap::Subcommand)]
pub enum Target {
    /// Real-time factor of the simulated robot standing: one world, then N worlds in parallel.
    Physics(PhysicsArgs),
    /// The default `cli train` on footstep2d: steps/s, where time goes, time to 99 % success.
    Train(TrainArgs),
    /// Steps per second of the 3D footstep environment: one environment, a VecEnv, and a PPO
    /// training rollout of that VecEnv with the policy in the loop.
    Footstep3d(Footstep3dArgs),
    /// The gap between the 2D footstep model and the simulated feet for random actions.
    Gap(GapArgs),
    /// A sampler on a test function (sphere, branin, hartmann6, rosenbrock, mixed): the best
    /// value of each seed, their median, the median regret and the time per trial.
    Tpe(TpeArgs),
}

/// Options of `cli bench tpe`.
#[derive(Debug, clap::Args)]
pub struct TpeArgs {
    /// The test function: sphere, branin, hartmann6, rosenbrock or mixed.
    #[arg(long, default_value = "branin")]
    pub function: String,
    /// Trials per seed.
    #[arg(long, default_value_t = 100)]
    pub trials: usize,
    /// Seeds 0 to K − 1, one study each.
    #[arg(long, default_value_t = 20)]
    pub seeds: u64,
    /// The sampler: tpe (multivariate, Optuna 5's default), tpe-independent or random.
    #[arg(long, value_enum, default_value = "tpe")]
    pub sampler: hpo::bench::SamplerKind,
    /// TPE's candidates per suggestion, drawn from the good trials' density and ranked by
    /// the ratio of the densities: more exploits harder (Optuna's default, 24, is the
    /// library's; docs/hyperparameter-search.md measures 64 and 128). TPE samplers only.
    #[arg(long, value_name = "N")]
    pub ei_candidates: Option<usize>,
    /// Where the sampler's random numbers come from: per-trial (the library's default, a
    /// generator per trial and decision) or numpy (one NumPy RandomState(seed), drawn from in
    /// Optuna's order: each seed's study is the one Optuna 5.1's sampler makes with that seed,
    /// trial by trial).
    #[arg(long, value_enum, default_value = "per-trial")]
    pub rng: hpo::RandomStream,
    /// Print the result as one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
}

fn bench_tpe(args: &TpeArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let function = hpo::test_functions::named(&args.function)
        .map_err(|e| anyhow::anyhow!("--function {e}"))?;
    if args.trials == 0 || args.seeds == 0 || args.ei_candidates == Some(0) {
        anyhow::bail!("--trials, --seeds and --ei-candidates must be at least 1");
    }
    if args.sampler == hpo::bench::SamplerKind::Random && args.ei_candidates.is_some() {
        anyhow::bail!("--ei-candidates applies to the TPE samplers, not to --sampler random");
    }
    let ei_candidates = args
        .ei_candidates
        .unwrap_or(hpo::TpeOptions::default().n_ei_candidates);
    let r = hpo::bench::run(
        function,
        args.sampler,
        args.trials,
        args.seeds,
        ei_candidates,
        args.rng,
    )?;
    if args.json {
        writeln!(out, "{}", serde_json::to_string(&r)?)?;
        return Ok(());
    }
    Ok(write!(out, "{}", r.markdown())?)
}

/// Options of `cli bench footstep3d`.
#[derive(Debug, clap::Args)]
pub struct Footstep3dArgs {
    /// Environments in the VecEnv and rollout measurements.
    #[arg(long, default_value_t = 8)]
    pub envs: usize,
    /// Threads of the VecEnv [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Environment steps (double steps) per measurement.
    #[arg(long, default_value_t = 400)]
    pub steps: usize,
    /// A TOML file whose `[env.footstep3d]` table sets the physics and robot options.
    #[arg(long)]
    pub config: Option<PathBuf>,
}

/// Options of `cli bench gap`.
#[derive(Debug, clap::Args)]
pub struct GapArgs {
    /// Random double steps to take.
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Take the 40 moderate double steps the gap test bounds instead of random ones.
    #[arg(long)]
    pub moderate: bool,
    /// Seed of the actions and scenarios.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// A TOML file whose `[env.footstep3d]` table sets the physics and robot options.
    #[arg(long)]
    pub config: Option<PathBuf>,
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
            let period = env::footstep::task::DOUBLE_STEP_PERIOD;
            writeln!(out, "{}", RealTimeFactor::markdown_header(period))?;
            for (worlds, threads) in [(1, 1), (args.worlds, threads)] {
                let r = real_time_factor(&config, worlds, threads, args.seconds)
                    .context("physics benchmark")?;
                writeln!(out, "{}", r.markdown_row(period))?;
            }
            Ok(())
        }
        Target::Footstep3d(args) => bench_footstep3d(args, out),
        Target::Gap(args) => bench_gap(args, out),
        Target::Tpe(args) => bench_tpe(args, out),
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
    /// Tensor backends to measure, one training each (ndarray needs a build with the
    /// `ndarray` feature).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "flex")]
    pub backends: Vec<ppo::config::Backend>,
    /// Seed of the trainings.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Scenarios of the final deterministic evaluation (the default set's first N, seed 2022).
    #[arg(long, default_value_t = 500)]
    pub eval_scenarios: usize,
}

/// The training success rate that counts as "learned" for the time-to-success figure.
const LEARNED_SUCCESS: f64 = 0.99;

fn bench_train(args: &TrainArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    writeln!(
        out,
        "{}",
        ppo::bench::TrainingBench::markdown_header(LEARNED_SUCCESS)
    )?;
    let choice = ppo::defaults::EnvChoice {
        name: Some(super::EnvName::Footstep2d),
        obstacles: args.task.obstacles,
        noise: args.task.noise,
    };
    let set = env::ScenarioSet::generate(
        args.eval_scenarios,
        super::scenarios::DEFAULT_SEED,
        args.task.obstacles,
    );
    let (tuned, env) = ppo::defaults::resolve(choice, None).map_err(anyhow::Error::msg)?;
    let sb3 = (ppo::bench::sb3_default(), ppo::bench::SB3_DEFAULT_STEPS);
    for (workload, (mut config, steps)) in [("default", (tuned, args.steps)), ("SB3 default", sb3)]
    {
        for &backend in &args.backends {
            config.backend = backend;
            let r = ppo::bench::training(
                config.clone(),
                &env,
                steps,
                args.seed,
                LEARNED_SUCCESS,
                &set,
            )?;
            writeln!(
                out,
                "{}",
                r.markdown_row(&format!("{workload} | {backend:?}"))
            )?;
        }
    }
    Ok(())
}

fn bench_footstep3d(args: &Footstep3dArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let config = super::eval::options_file(super::EnvName::Footstep3d, args.config.as_deref())?;
    let speed = ppo::bench::footstep3d_speed(&config, args.envs, threads, args.steps)?;
    Ok(write!(out, "{}", speed.markdown())?)
}

fn bench_gap(args: &GapArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    use env::footstep3d::gap;
    if args.steps == 0 {
        anyhow::bail!("--steps must be at least 1");
    }
    let config = super::eval::options_file(super::EnvName::Footstep3d, args.config.as_deref())?;
    let options = config.footstep3d.unwrap_or_default();
    let report = if args.moderate {
        gap::measure_actions(options, &gap::moderate_actions(), args.seed)?
    } else {
        gap::measure(options, args.steps, args.seed)?
    };
    Ok(write!(out, "{}", report.markdown())?)
}
