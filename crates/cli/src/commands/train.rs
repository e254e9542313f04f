//! `cli train`: train a PPO policy, with a progress bar, logs, evaluations and checkpoints.
//!
//! A run directory holds `config.toml` (the resolved hyperparameters), `progress.csv` (one row
//! per update, stable-baselines3's figures), `evaluations.csv`, `checkpoint/` (to resume),
//! `best/` (the best evaluated policy), `final/` (the policy at the end) and
//! `learning-curve.png` (return and success rate over steps, redrawn when training stops).

use super::EnvName;
use crate::config;
use crate::plot::learning::{RunCurves, draw_learning_curves};
use anyhow::{Context, anyhow, bail};
use env::evaluation::run_seeded;
use env::{Env, Pendulum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ppo::checkpoint::saved_run;
use ppo::saved::{EnvOptions, load_policy, save_policy};
use ppo::{IterationLog, Trainer};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The learning-curve figure in a run directory, redrawn whenever training stops.
pub const LEARNING_CURVE_FILE: &str = "learning-curve.png";

/// Options of `cli train`.
#[derive(Clone, Debug, clap::Args)]
pub struct Args {
    /// The environment to train on [default: footstep2d; with --resume, the run's].
    #[arg(long, value_enum)]
    pub env: Option<EnvName>,
    /// The footstep task's options (with --resume, the run's).
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Hyperparameters as TOML with stable-baselines3 / rl-zoo keys (learning_rate, n_steps,
    /// batch_size, n_epochs, gamma, gae_lambda, clip_range, ent_coef, vf_coef, max_grad_norm,
    /// target_kl, n_envs, normalize, net_arch, activation_fn, distribution, …); keys left out
    /// keep the environment's tuned defaults (`crates/cli/configs/`).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Total environment steps (overrides the configuration's n_timesteps).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Seed of the weights, the environments and the action sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Parallel environments (overrides the configuration's n_envs).
    #[arg(long)]
    pub envs: Option<usize>,
    /// Run directory [default: runs/<env>[-obstacles][-noise]_<k>, the first free k].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its checkpoint, in the environment and with the
    /// hyperparameters it was started with.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// Start from the weights of this policy (a run directory or a policy directory).
    #[arg(long)]
    pub init_from: Option<PathBuf>,
    /// Evaluate the deterministic policy every this many steps (0: only at the end).
    #[arg(long, default_value_t = 100_000)]
    pub eval_freq: u64,
    /// Episodes per evaluation.
    #[arg(long, default_value_t = 100)]
    pub eval_episodes: usize,
    /// No progress bar; print a line per evaluation instead.
    #[arg(long)]
    pub quiet: bool,
}

/// Trains on the chosen environment.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let args = &with_run_environment(args)?;
    match args.env() {
        EnvName::Footstep2d => {
            let task = args.task;
            train(args, move || task.footstep2d(), out)
        }
        EnvName::Footstep3d => {
            let task = args.task;
            // Building the simulated robot can only fail on the shipped URDF: check it once.
            task.footstep3d()?;
            let make = move || task.footstep3d().expect("built once above");
            train(args, make, out)
        }
        EnvName::Pendulum => {
            if args.task.obstacles || args.task.noise {
                bail!(
                    "--obstacles and --noise are options of the footstep environments, not of pendulum"
                );
            }
            train(args, Pendulum::new, out)
        }
    }
}

/// The policy directory inside `path`: the path itself if it holds a policy, else its
/// `final/`, `best/` or `checkpoint/` (in that order).
pub fn policy_dir(path: &Path) -> anyhow::Result<PathBuf> {
    for candidate in [
        path.to_path_buf(),
        path.join("final"),
        path.join("best"),
        path.join("checkpoint"),
    ] {
        if candidate.join(ppo::saved::META_FILE).is_file() {
            return Ok(candidate);
        }
    }
    bail!(
        "{} holds no policy ({} not found there, nor in its final/, best/ or checkpoint/)",
        path.display(),
        ppo::saved::META_FILE
    )
}

impl Args {
    /// The environment to train on.
    pub fn env(&self) -> EnvName {
        self.env.unwrap_or(EnvName::Footstep2d)
    }
}

/// With --resume, the arguments with the environment the run was started in, read from its
/// checkpoint; options given on the command line must agree with it.
fn with_run_environment(args: &Args) -> anyhow::Result<Args> {
    let Some(run_dir) = args.out.as_ref().filter(|_| args.resume) else {
        return Ok(args.clone());
    };
    let checkpoint = run_dir.join("checkpoint");
    let (_, saved) = saved_run(&checkpoint)
        .with_context(|| format!("{} has no checkpoint to resume", run_dir.display()))?;
    let env = <EnvName as clap::ValueEnum>::from_str(&saved.name, false).map_err(|_| {
        anyhow!(
            "{}: the run trained in {:?}, which this cli does not know",
            checkpoint.display(),
            saved.name
        )
    })?;
    let differs = args.env.is_some_and(|e| e != env)
        || (args.task.obstacles && !saved.obstacles)
        || (args.task.noise && !saved.noise);
    if differs {
        let options = match (saved.obstacles, saved.noise) {
            (true, true) => " with obstacles and noise",
            (true, false) => " with obstacles",
            (false, true) => " with noise",
            (false, false) => "",
        };
        bail!(
            "--resume: the run in {} trained in {}{options}; leave out --env, --obstacles and --noise, it continues as it started",
            run_dir.display(),
            saved.name,
        );
    }
    let mut args = args.clone();
    args.env = Some(env);
    args.task.obstacles = saved.obstacles;
    args.task.noise = saved.noise;
    Ok(args)
}

fn default_run_dir(args: &Args) -> PathBuf {
    let mut name = args.env().name().to_string();
    if args.task.obstacles {
        name += "-obstacles";
    }
    if args.task.noise {
        name += "-noise";
    }
    (1..)
        .map(|k| PathBuf::from("runs").join(format!("{name}_{k}")))
        .find(|p| !p.exists())
        .expect("some k is free")
}

fn train<E: Env + 'static>(
    args: &Args,
    make: impl Fn() -> E,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    let env_options = EnvOptions {
        name: args.env().name().into(),
        obstacles: args.task.obstacles,
        noise: args.task.noise,
    };
    let run_dir = args.out.clone().unwrap_or_else(|| default_run_dir(args));
    let checkpoint_dir = run_dir.join("checkpoint");
    let mut trainer = if args.resume {
        if args.config.is_some()
            || args.init_from.is_some()
            || args.steps.is_some()
            || args.envs.is_some()
        {
            bail!(
                "--resume continues a run as it was configured: leave out --config, --init-from, --steps and --envs"
            );
        }
        let (config, _) = saved_run(&checkpoint_dir)
            .with_context(|| format!("{} has no checkpoint to resume", run_dir.display()))?;
        let envs = (0..config.n_envs).map(|_| make()).collect();
        let trainer = Trainer::resume(&checkpoint_dir, envs)?;
        // Rows logged after the checkpoint describe work that is about to be redone.
        for log in ["progress.csv", "evaluations.csv"] {
            truncate_log(&run_dir.join(log), trainer.num_timesteps())?;
        }
        trainer
    } else {
        if run_dir.exists() {
            bail!(
                "{} already exists: pass --resume to continue that run, or choose another --out",
                run_dir.display()
            );
        }
        let mut config = config::resolve(args.env(), args.task.obstacles, args.config.as_deref())?;
        if let Some(steps) = args.steps {
            config.n_timesteps = steps;
        }
        if let Some(n) = args.envs {
            config.n_envs = n;
        }
        config
            .validate()
            .map_err(|e| anyhow!("invalid hyperparameter {e}"))?;
        let envs: Vec<E> = (0..config.n_envs).map(|_| make()).collect();
        let trainer = match &args.init_from {
            None => Trainer::new(config.clone(), envs, args.seed)?,
            Some(path) => {
                let dir = policy_dir(path)?;
                let (model, meta) = load_policy(&dir, &config.backend.device())?;
                let spec = make().spec().clone();
                if meta.spec.obs_dim != spec.observation.dim()
                    || meta.spec.act_dim != spec.action.dim()
                {
                    bail!(
                        "--init-from {}: the policy takes {} observations and gives {} actions, {} needs {} and {}",
                        dir.display(),
                        meta.spec.obs_dim,
                        meta.spec.act_dim,
                        spec.name,
                        spec.observation.dim(),
                        spec.action.dim()
                    );
                }
                if meta.spec.net_arch != config.net_arch
                    || meta.spec.activation != config.activation_fn
                    || meta.spec.distribution != config.distribution
                {
                    eprintln!(
                        "note: --init-from keeps the policy's net_arch {:?}, activation_fn {} and distribution {}",
                        meta.spec.net_arch,
                        meta.spec.activation.name(),
                        meta.spec.distribution.name()
                    );
                }
                let mut trainer = Trainer::with_policy(config.clone(), envs, args.seed, model)?;
                trainer.set_initial_timesteps(meta.total_timesteps());
                trainer
            }
        };
        std::fs::create_dir_all(&run_dir)
            .with_context(|| format!("cannot create {}", run_dir.display()))?;
        env::files::write_atomic(
            &run_dir.join("config.toml"),
            config::to_toml(trainer.config()).as_bytes(),
        )
        .with_context(|| format!("cannot write {}", run_dir.join("config.toml").display()))?;
        trainer
    };
    let total = trainer.config().n_timesteps;

    let interrupted = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupted.clone();
        // A second handler cannot be installed in the same process (tests train twice); the
        // first one keeps working for the process's lifetime.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let bar = ProgressBar::with_draw_target(
        Some(total),
        if args.quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        },
    );
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    bar.set_position(trainer.num_timesteps());

    let progress_path = run_dir.join("progress.csv");
    let mut progress = open_csv(&progress_path, &PROGRESS_COLUMNS)?;
    let evaluations_path = run_dir.join("evaluations.csv");
    let mut evaluations = open_csv(
        &evaluations_path,
        &[
            "time/total_timesteps",
            "eval/mean_reward",
            "eval/success_rate",
        ],
    )?;
    let mut best = f64::NEG_INFINITY;
    let next_eval_after = |t: u64| {
        t.checked_div(args.eval_freq)
            .map_or(u64::MAX, |q| (q + 1) * args.eval_freq)
    };
    let mut next_eval = next_eval_after(trainer.num_timesteps());
    let mut last_checkpoint = Instant::now();
    let mut last_log = IterationLog::default();
    while trainer.num_timesteps() < total && !interrupted.load(Ordering::SeqCst) {
        let log = match trainer.iterate() {
            Ok(log) => log,
            Err(e) => {
                bar.abandon();
                return Err(anyhow!(e)).with_context(|| {
                    format!(
                        "training stopped; the last good checkpoint is in {}",
                        checkpoint_dir.display()
                    )
                });
            }
        };
        write_progress(&mut progress, &log)
            .with_context(|| format!("cannot write {}", progress_path.display()))?;
        bar.set_position(log.timesteps);
        bar.set_message(format!(
            "return {:.1}, success {:.2}",
            log.ep_rew_mean, log.success_rate
        ));
        if log.timesteps >= next_eval || log.timesteps >= total {
            next_eval = next_eval_after(log.timesteps);
            let (mean, success) = evaluate(&trainer, &make, args.eval_episodes, args.seed)?;
            writeln!(evaluations, "{},{mean},{success}", log.timesteps)?;
            evaluations.flush()?;
            if mean > best {
                best = mean;
                save_policy(
                    &run_dir.join("best"),
                    trainer.policy(),
                    &trainer.policy_meta(&env_options),
                )?;
            }
            if args.quiet {
                writeln!(
                    out,
                    "{} steps: eval return {mean:.2}, success {success:.3}",
                    log.timesteps
                )?;
            }
        }
        if last_checkpoint.elapsed() > Duration::from_secs(30) {
            trainer.save_checkpoint(&checkpoint_dir, &env_options)?;
            last_checkpoint = Instant::now();
        }
        last_log = log;
    }
    trainer.save_checkpoint(&checkpoint_dir, &env_options)?;
    bar.finish_and_clear();
    let curve = run_dir.join(LEARNING_CURVE_FILE);
    if let Err(e) = RunCurves::read(&run_dir, &run_dir.display().to_string())
        .and_then(|c| draw_learning_curves(&[c], &curve))
    {
        eprintln!(
            "note: no learning curve drawn: {}",
            crate::error_message(&e)
        );
    }
    if interrupted.load(Ordering::SeqCst) {
        writeln!(
            out,
            "interrupted at {} steps; checkpoint saved. Continue with: cli train --out {} --resume",
            trainer.num_timesteps(),
            run_dir.display()
        )?;
        return Ok(());
    }
    save_policy(
        &run_dir.join("final"),
        trainer.policy(),
        &trainer.policy_meta(&env_options),
    )?;
    let episodes = if last_log.ep_rew_mean.is_finite() {
        format!(
            "last 100 episodes: return {:.2}, success {:.3}",
            last_log.ep_rew_mean, last_log.success_rate
        )
    } else {
        "no training episode finished".to_string()
    };
    writeln!(
        out,
        "trained {} steps in {:.1} s ({:.0} steps/s); {episodes}; policy in {}",
        trainer.num_timesteps(),
        trainer.elapsed(),
        last_log.fps,
        run_dir.join("final").display()
    )?;
    Ok(())
}

/// Mean return and success rate of the deterministic policy over `episodes` seeded episodes.
fn evaluate<E: Env>(
    trainer: &Trainer<E>,
    make: &impl Fn() -> E,
    episodes: usize,
    seed: u64,
) -> anyhow::Result<(f64, f64)> {
    let mut policy = trainer.deterministic_policy();
    let mut envs: Vec<E> = (0..episodes.max(1)).map(|_| make()).collect();
    let results = run_seeded(
        &mut envs,
        env::seeding::derive_seed(seed, 0xE7A1),
        &mut policy,
    )?;
    let summary = env::Summary::new(&results);
    Ok((summary.mean_return, summary.success_rate()))
}

const PROGRESS_COLUMNS: [&str; 18] = [
    "time/total_timesteps",
    "time/iterations",
    "rollout/ep_rew_mean",
    "rollout/ep_len_mean",
    "rollout/success_rate",
    "train/policy_gradient_loss",
    "train/value_loss",
    "train/entropy_loss",
    "train/approx_kl",
    "train/clip_fraction",
    "train/loss",
    "train/explained_variance",
    "train/learning_rate",
    "train/clip_range",
    "train/grad_norm",
    "time/fps",
    "time/rollout_s",
    "time/update_s",
];

fn write_progress(file: &mut std::fs::File, l: &IterationLog) -> std::io::Result<()> {
    let row = [
        l.timesteps as f64,
        l.iteration as f64,
        l.ep_rew_mean,
        l.ep_len_mean,
        l.success_rate,
        l.policy_gradient_loss,
        l.value_loss,
        l.entropy_loss,
        l.approx_kl,
        l.clip_fraction,
        l.loss,
        l.explained_variance,
        l.learning_rate,
        l.clip_range,
        l.grad_norm,
        l.fps,
        l.time_rollout,
        l.time_update,
    ];
    let line: Vec<String> = row.iter().map(|v| v.to_string()).collect();
    writeln!(file, "{}", line.join(","))?;
    file.flush()
}

/// Opens a CSV log for appending, writing the header if the file is new.
fn open_csv(path: &Path, columns: &[&str]) -> anyhow::Result<std::fs::File> {
    let fresh = !path.exists();
    let mut file = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("cannot open {}", path.display()))?;
    if fresh {
        writeln!(file, "{}", columns.join(","))?;
    }
    Ok(file)
}

/// Drops the rows of a CSV log whose first column (the step count) is beyond `steps`,
/// rewriting the file atomically; a missing file is left alone.
fn truncate_log(path: &Path, steps: u64) -> anyhow::Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let first = line.split(',').next().unwrap_or("");
        if i == 0 || first.parse::<f64>().is_ok_and(|s| s <= steps as f64) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept.len() != text.len() {
        env::files::write_atomic(path, kept.as_bytes())
            .with_context(|| format!("cannot rewrite {}", path.display()))?;
    }
    Ok(())
}
