//! `cli bench`: speed measurements a user can run without the benchmark harness, and the
//! measured gap between the 2D footstep model and the simulated robot.

use anyhow::Context;
use env::{Env, VecEnv};
use physics::bench::real_time_factor;
use physics::model::ModelVariant;
use physics::world::WorldConfig;
use std::io::Write;
use std::time::Instant;

/// What to measure.
#[derive(Debug, clap::Subcommand)]
pub enum Target {
    /// Real-time factor of the simulated robot standing: one world, then N worlds in parallel.
    Physics(PhysicsArgs),
    /// The default `cli train` on footstep2d: steps/s, where time goes, time to 99 % success.
    Train(TrainArgs),
    /// Steps per second of the 3D footstep environment: one environment, then a VecEnv.
    Footstep3d(Footstep3dArgs),
    /// The gap between the 2D footstep model and the simulated feet for random actions.
    Gap(GapArgs),
}

/// Options of `cli bench footstep3d`.
#[derive(Debug, clap::Args)]
pub struct Footstep3dArgs {
    /// Environments in the VecEnv measurement.
    #[arg(long, default_value_t = 4)]
    pub envs: usize,
    /// Threads of the VecEnv [default: all cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Environment steps (double steps) per measurement.
    #[arg(long, default_value_t = 400)]
    pub steps: usize,
}

/// Options of `cli bench gap`.
#[derive(Debug, clap::Args)]
pub struct GapArgs {
    /// Random double steps to take.
    #[arg(long, default_value_t = 1000)]
    pub steps: usize,
    /// Seed of the actions and scenarios.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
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
        Target::Footstep3d(args) => bench_footstep3d(args, out),
        Target::Gap(args) => bench_gap(args, out),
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

/// A varied action sequence in [−1, 1]⁶ without a random generator (the speed of a step does
/// not depend on how the actions were drawn).
fn action(step: usize, env: usize) -> [f32; 6] {
    std::array::from_fn(|i| ((step as f32) * 1.7 + (env * 6 + i) as f32 * 0.9).sin())
}

fn bench_footstep3d(args: &Footstep3dArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.envs == 0 || args.steps == 0 {
        anyhow::bail!("--envs and --steps must be at least 1");
    }
    let make = || env::Footstep3d::new(env::Footstep3dConfig::new(false, false));
    let mut single = make()?;
    let mut obs = vec![0.0; single.spec().observation.dim()];
    single.reset(Some(0), &mut obs)?;
    let start = Instant::now();
    for k in 0..args.steps {
        if single.step(&action(k, 0), &mut obs)?.done() {
            single.reset(None, &mut obs)?;
        }
    }
    let one = args.steps as f64 / start.elapsed().as_secs_f64();
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let envs = (0..args.envs)
        .map(|_| make())
        .collect::<Result<Vec<_>, _>>()?;
    let mut vec_env = VecEnv::new(envs, 0)?.with_threads(threads)?;
    let rounds = args.steps.div_ceil(args.envs);
    let mut actions = vec![0.0; args.envs * 6];
    let start = Instant::now();
    for k in 0..rounds {
        for (i, a) in actions.chunks_exact_mut(6).enumerate() {
            a.copy_from_slice(&action(k, i));
        }
        vec_env.step(&actions)?;
    }
    let many = (rounds * args.envs) as f64 / start.elapsed().as_secs_f64();
    writeln!(
        out,
        "| footstep3d | envs | threads | env steps/s | simulated s per wall s |"
    )?;
    writeln!(out, "|---|---|---|---|---|")?;
    for (label, envs, threads, rate) in [("Env", 1, 1, one), ("VecEnv", args.envs, threads, many)] {
        writeln!(
            out,
            "| {label} | {envs} | {threads} | {rate:.0} | {:.1} |",
            rate * env::footstep::task::DOUBLE_STEP_PERIOD
        )?;
    }
    Ok(())
}

fn bench_gap(args: &GapArgs, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.steps == 0 {
        anyhow::bail!("--steps must be at least 1");
    }
    let r = env::footstep3d::gap::measure(args.steps, args.seed)?;
    writeln!(
        out,
        "2D model vs simulated feet: {} single steps of random actions ({} double steps fell and are left out)\n",
        r.single_steps, r.falls
    )?;
    writeln!(
        out,
        "| model | error | mean | std | max abs |\n|---|---|---|---|---|"
    )?;
    for (model, row) in [
        ("footstep2d", &r.footstep2d),
        ("with 0.12 m clamp", &r.clamped),
    ] {
        for (name, s, unit) in [
            ("forward", &row.forward, "m"),
            ("lateral", &row.lateral, "m"),
            ("position", &row.position, "m"),
            ("yaw", &row.yaw, "rad"),
        ] {
            writeln!(
                out,
                "| {model} | {name} [{unit}] | {:.4} | {:.4} | {:.4} |",
                s.mean, s.std, s.max_abs
            )?;
        }
    }
    Ok(())
}
