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
