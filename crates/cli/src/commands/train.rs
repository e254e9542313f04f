//! `cli train`: train a PPO policy with a progress bar, logs, evaluations and checkpoints —
//! wiring over `ppo::learn` and its callbacks.
//!
//! A run directory (`ppo::RunDir`) holds `config.toml` (the resolved hyperparameters and
//! `[env]`), `progress.csv`, `evaluations.csv`, `checkpoint/`, `best/`, `final/` and
//! `learning-curve.png` (return and success rate over steps, redrawn when training stops).
//! A staged recipe's run directory (`ppo::recipe`) holds one such directory per stage.

use super::EnvName;
use anyhow::{Context, anyhow, bail};
use env::{AnyEnv, EnvConfig};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ppo::averaging::Averaging;
use ppo::checkpoint::saved_run;
use ppo::defaults::EnvChoice;
use ppo::learn::{Callback, Control, LearnError, Stop};
use ppo::recipe::StagedRun;
use ppo::setup::{self, NewRun};
use ppo::tensorboard::TensorBoardLog;
use ppo::{
    CheckpointCallback, EvalCallback, EvalSchedule, Evaluator, IterationLog, ProgressLog, RunDir,
    SnapshotCallback, Trainer,
};
use std::io::Write;
use std::path::Path;
use std::path::PathBuf;
use std::time::Duration;
use viz::learning::{RunCurves, draw_learning_curves};

/// The learning-curve figure in a run directory, redrawn whenever training stops.
pub const LEARNING_CURVE_FILE: &str = "learning-curve.png";

/// How often a run writes its checkpoint.
const CHECKPOINT_EVERY: Duration = Duration::from_secs(30);

/// Options of `cli train`.
#[derive(Clone, Debug, clap::Args)]
pub struct Args {
    /// The environment to train on [default: the --config file's `[env] name`, else
    /// footstep2d; with --resume, the run's].
    #[arg(long, value_enum)]
    pub env: Option<EnvName>,
    /// The footstep task's options (with --resume, the run's).
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Hyperparameters as TOML with stable-baselines3 / rl-zoo keys (learning_rate, n_steps,
    /// batch_size, n_epochs, gamma, gae_lambda, clip_range, ent_coef, vf_coef, max_grad_norm,
    /// target_kl, n_envs, normalize, net_arch, activation_fn, distribution, …); keys left out
    /// keep the environment's tuned defaults (`crates/ppo/configs/`). An `[env]` table sets
    /// the environment and every option it has (name, obstacles, noise, max_steps, and
    /// `[env.footstep3d]` ball contact, `physics` and `randomisation`; see `docs/usage.md`).
    /// A file of `[[stage]]` tables is a staged recipe: each stage a training file of its own,
    /// started from the previous stage's policy. Without --config and --init-from, `--env
    /// footstep3d` runs the embedded 3D recipe (`crates/ppo/configs/footstep3d-recipe.toml`:
    /// 2D pre-training, 3D fine-tune, domain randomisation; about two hours on 2 cores), and
    /// `--obstacles` the obstacle recipe of its environment (`footstep2d-obstacles-recipe.toml`,
    /// `footstep3d-obstacles-recipe.toml`), which observes the route of a global plan.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Total environment steps (overrides the configuration's n_timesteps; not for a recipe).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Seed of the weights, the environments and the action sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Parallel environments (overrides the configuration's n_envs; not for a recipe).
    #[arg(long)]
    pub envs: Option<usize>,
    /// Run directory [default: runs/<env>[-obstacles][-noise]_<k>, the first free k].
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Continue the run in --out from its checkpoint, in the environment and with the
    /// hyperparameters it was started with.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// Start from the weights of this policy (a run directory or a policy directory); an environment that observes more after the policy's own values (e.g. `[env.footstep3d.imu] observe`) gives the added inputs zero weights, so the policy first acts as before.
    #[arg(long)]
    pub init_from: Option<PathBuf>,
    /// Evaluate the deterministic policy every this many steps (0: only at the end).
    #[arg(long, default_value_t = 100_000)]
    pub eval_freq: u64,
    /// Episodes per evaluation.
    #[arg(long, default_value_t = 100)]
    pub eval_episodes: usize,
    /// Also keep the policy every this many steps, in <run>/snapshots/<steps>-steps/ (each
    /// stage's own directory in a recipe), to compare a run's policies afterwards with `cli
    /// eval` on more episodes than its evaluations use (0: none).
    #[arg(long, default_value_t = 0)]
    pub save_freq: u64,
    /// No progress bar; print a line per evaluation instead.
    #[arg(long)]
    pub quiet: bool,
    /// Also log the progress figures as TensorBoard events in <run>/tensorboard/
    /// (`tensorboard --logdir runs/`).
    #[arg(long)]
    pub tensorboard: bool,
}

/// Trains: sets the run (or each stage of a recipe) up or resumes it, runs `ppo::learn` with
/// its callbacks, and saves the final policy.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.resume && new_run(args).overrides() {
        bail!(
            "--resume continues a run as it was configured: leave out --config, --init-from, --steps and --envs"
        );
    }
    if let Some(staged) = staged_run(args)? {
        return run_stages(&staged, args, out);
    }
    let (trainer, env, run) = if args.resume {
        resume(args)?
    } else {
        start(args)?
    };
    train(trainer, env, &run, &run.root, None, args, out).map(|_| ())
}

/// The staged run the arguments ask for: --resume of a recipe's run directory, or a new run
/// of a recipe (`ppo::recipe::StagedRun::for_new_run`).
fn staged_run(args: &Args) -> anyhow::Result<Option<StagedRun>> {
    Ok(match (&args.out, args.resume) {
        (Some(root), true) => StagedRun::open(root)?,
        _ => StagedRun::for_new_run(&new_run(args))?,
    })
}

/// Trains the stages of a recipe that have not finished, each in its own run directory.
fn run_stages(staged: &StagedRun, args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let root = &staged.dir.root;
    let policy = staged.run(args.seed, |stage| {
        stage.note.iter().for_each(|note| eprintln!("{note}"));
        writeln!(out, "{}", staged.banner(&stage))?;
        let average = stage.average;
        train(
            stage.trainer,
            stage.env,
            &stage.dir,
            root,
            average,
            args,
            out,
        )
    })?;
    if let Some(policy) = policy {
        let steps = staged.recipe.total_timesteps();
        let policy = policy.display();
        writeln!(out, "recipe finished: {steps} steps; policy in {policy}")?;
    }
    let curve = staged.dir.root.join(LEARNING_CURVE_FILE);
    if let Err(e) = viz::learning::draw_staged_run(staged, &curve) {
        eprintln!("note: no learning curve drawn: {e}");
    }
    Ok(())
}

/// Trains one run to its end or until stopped; says how to continue (`--resume` of
/// `resume_root`) if stopped. With `average`, keeps the members of its mean and writes the
/// mean as `final/`. Returns whether the run finished.
fn train(
    mut trainer: Trainer<AnyEnv>,
    env: EnvConfig,
    run: &RunDir,
    resume_root: &Path,
    average: Option<Averaging>,
    args: &Args,
    out: &mut dyn Write,
) -> anyhow::Result<bool> {
    let total = trainer.config().n_timesteps;
    let flag = super::stop_flag();
    let mut bar = Bar::new(total, trainer.num_timesteps(), args.quiet);
    let learned = {
        let mut progress = ProgressLog::open(&run.progress())?;
        let judged = env.judged();
        let evaluator = Evaluator::new(move || judged.build(), args.eval_episodes, args.seed);
        let mut eval = EvalCallback::new(evaluator, EvalSchedule::Every(args.eval_freq))
            .save_best(&run.best(), env)
            .log_to(&run.evaluations())?;
        if args.quiet {
            eval = eval.on_result(|r| {
                writeln!(out, "{r}").map_err(|e| LearnError::callback("output", e))?;
                Ok(Control::Continue)
            });
        }
        let mut checkpoint = CheckpointCallback::new(&run.checkpoint(), env, CHECKPOINT_EVERY);
        let mut snapshots = SnapshotCallback::new(|t| run.snapshot(t), env, args.save_freq);
        let members = |t| run.average_members().join(format!("{t}-steps"));
        let mut members =
            average.map(|a| SnapshotCallback::new(members, env, a.every).from_step(a.from));
        let mut stop = flag.clone();
        let mut tensorboard = match args.tensorboard {
            true => Some(TensorBoardLog::create(&run.root.join("tensorboard"))?),
            false => None,
        };
        let mut callbacks: Vec<&mut dyn Callback<AnyEnv>> = vec![
            &mut progress,
            &mut bar,
            &mut eval,
            &mut checkpoint,
            &mut snapshots,
            &mut stop,
        ];
        if let Some(tb) = &mut tensorboard {
            callbacks.push(tb);
        }
        if let Some(members) = &mut members {
            callbacks.push(members);
        }
        ppo::learn(&mut trainer, total, &mut callbacks)
    };
    let learned = learned.map_err(|e| {
        bar.0.abandon();
        anyhow!(e).context(format!(
            "training stopped; the last good checkpoint is in {}",
            run.checkpoint().display()
        ))
    })?;
    bar.0.finish_and_clear();
    draw_curve(run);
    if learned.stop == Stop::Requested {
        writeln!(
            out,
            "interrupted at {} steps; checkpoint saved. Continue with: cli train --out {} --resume",
            trainer.num_timesteps(),
            resume_root.display()
        )?;
        return Ok(false);
    }
    // The members were kept as the run went, the last one at its last iteration; final/ is
    // written once, whole, so a stage with final/ is finished.
    match average {
        Some(_) => {
            let count = Averaging::write_final(run)?;
            writeln!(
                out,
                "final policy: the mean of the {count} policies in {}",
                run.average_members().display()
            )?;
        }
        None => trainer.save_policy(&run.final_policy(), &env)?,
    }
    writeln!(
        out,
        "trained {} steps in {:.1} s ({:.0} steps/s); {}; policy in {}",
        trainer.num_timesteps(),
        trainer.elapsed(),
        learned.last.fps,
        learned.last.episodes_summary(),
        run.final_policy().display()
    )?;
    Ok(true)
}

/// A new run: the configuration resolved and recorded, the trainer fresh or from --init-from.
fn start(args: &Args) -> anyhow::Result<(Trainer<AnyEnv>, EnvConfig, RunDir)> {
    let started = setup::start(&new_run(args))?;
    if let Some(note) = started.note() {
        eprintln!("{note}");
    }
    Ok((started.trainer, started.env, started.dir))
}

/// The new run the arguments describe.
fn new_run(args: &Args) -> NewRun<'_> {
    NewRun {
        env: EnvChoice {
            name: args.env,
            obstacles: args.task.obstacles,
            noise: args.task.noise,
        },
        config_file: args.config.as_deref(),
        steps: args.steps,
        envs: args.envs,
        seed: args.seed,
        out: args.out.as_deref(),
        init_from: args.init_from.as_deref(),
    }
}

/// A resumed run: the environment and hyperparameters from its checkpoint, the logs cut back
/// to it. Options given on the command line must agree with the run's.
fn resume(args: &Args) -> anyhow::Result<(Trainer<AnyEnv>, EnvConfig, RunDir)> {
    let run = RunDir::new(
        args.out
            .as_ref()
            .expect("clap requires --out with --resume"),
    );
    let no_checkpoint = || format!("{} has no checkpoint to resume", run.root.display());
    let (_, saved) = saved_run(&run.checkpoint()).with_context(no_checkpoint)?;
    let differs = args.env.is_some_and(|e| e != saved.name)
        || (args.task.obstacles && !saved.obstacles)
        || (args.task.noise && !saved.noise);
    if differs {
        bail!(
            "--resume: the run in {} trained in {}; leave out --env, --obstacles and --noise, it continues as it started",
            run.root.display(),
            saved.describe(),
        );
    }
    let (trainer, env) = setup::resume(&run).with_context(no_checkpoint)?;
    Ok((trainer, env, run))
}

/// Draws the run's learning curve; a run too short for one gets a note, not an error.
fn draw_curve(run: &RunDir) {
    let curve = run.root.join(LEARNING_CURVE_FILE);
    if let Err(e) = RunCurves::read(&run.root, &run.root.display().to_string())
        .and_then(|c| draw_learning_curves(&[c], &curve))
    {
        eprintln!("note: no learning curve drawn: {e}");
    }
}

/// The progress bar, as a callback.
struct Bar(ProgressBar);

impl Bar {
    fn new(total: u64, position: u64, quiet: bool) -> Self {
        let target = if quiet {
            ProgressDrawTarget::hidden()
        } else {
            ProgressDrawTarget::stderr()
        };
        let bar = ProgressBar::with_draw_target(Some(total), target);
        bar.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{bar:30}] {pos}/{len} steps, {per_sec}, ETA {eta} {msg}",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_position(position);
        Bar(bar)
    }
}

impl Callback<AnyEnv> for Bar {
    fn on_iteration(
        &mut self,
        _: &Trainer<AnyEnv>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        self.0.set_position(log.timesteps);
        self.0.set_message(format!(
            "return {:.1}, success {:.2}",
            log.ep_rew_mean, log.success_rate
        ));
        Ok(Control::Continue)
    }
}
