//! The callbacks a training run is made of, as stable-baselines3 has them:
//! [`ProgressLog`] (`progress.csv`), [`EvalCallback`] (deterministic evaluation, best-policy
//! save, `evaluations.csv`), [`CheckpointCallback`] (periodic and final checkpoints),
//! [`SnapshotCallback`] (a policy kept every so many steps, as stable-baselines3's
//! `CheckpointCallback` keeps its models) and [`StopFlag`] (stop on request, e.g. Ctrl-C).

use crate::learn::{Callback, Control, LearnError, Stop};
use crate::run_dir::CsvLog;
use crate::trainer::{IterationLog, Trainer};
use env::evaluation::run_seeded;
use env::{Env, EnvConfig, EnvError, Summary};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The columns of `progress.csv`: stable-baselines3's names for [`IterationLog`]'s figures.
pub const PROGRESS_COLUMNS: [&str; 21] = [
    "time/total_timesteps",
    "time/iterations",
    "rollout/ep_rew_mean",
    "rollout/ep_len_mean",
    "rollout/success_rate",
    "rollout/blowup_rate",
    "rollout/fall_rate",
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
    "time/time_elapsed",
];

/// An iteration's figures in [`PROGRESS_COLUMNS`] order.
pub fn progress_row(l: &IterationLog) -> [f64; 21] {
    [
        l.timesteps as f64,
        l.iteration as f64,
        l.ep_rew_mean,
        l.ep_len_mean,
        l.success_rate,
        l.blowup_rate,
        l.fall_rate,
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
        l.time_elapsed,
    ]
}

/// Appends one row per iteration to a `progress.csv`.
pub struct ProgressLog {
    path: PathBuf,
    log: CsvLog,
}

impl ProgressLog {
    /// Opens the log at `path` (appending; the header is written if it is new).
    pub fn open(path: &Path) -> Result<Self, LearnError> {
        let log = CsvLog::open(path, &PROGRESS_COLUMNS)
            .map_err(|e| LearnError::callback(format!("cannot open {}", path.display()), e))?;
        Ok(ProgressLog {
            path: path.to_path_buf(),
            log,
        })
    }
}

impl<E: Env> Callback<E> for ProgressLog {
    fn on_iteration(
        &mut self,
        _: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        self.log.row(&progress_row(log)).map_err(|e| {
            LearnError::callback(format!("cannot write {}", self.path.display()), e)
        })?;
        Ok(Control::Continue)
    }
}

/// One evaluation of the deterministic policy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EvalResult {
    /// Environment steps of training behind the policy.
    pub timesteps: u64,
    /// Which evaluation of the run this is (0 first).
    pub index: usize,
    /// Mean return over the episodes.
    pub mean_return: f64,
    /// Share of successful episodes.
    pub success_rate: f64,
    /// Share of episodes that ended in a fall.
    pub fall_rate: f64,
}

impl std::fmt::Display for EvalResult {
    /// One line: the steps, the mean return, the success and fall rates.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} steps: eval return {:.2}, success {:.3}, falls {:.3}",
            self.timesteps, self.mean_return, self.success_rate, self.fall_rate
        )
    }
}

/// Evaluates a trainer's deterministic policy on `episodes` seeded episodes of fresh
/// environments (episode `i` reset with a seed derived from `seed` and `i`).
pub struct Evaluator<V: Env> {
    make: Box<dyn Fn() -> Result<V, EnvError> + Send>,
    episodes: usize,
    seed: u64,
}

impl<V: Env> Evaluator<V> {
    /// An evaluator on environments made by `make`.
    pub fn new(
        make: impl Fn() -> Result<V, EnvError> + Send + 'static,
        episodes: usize,
        seed: u64,
    ) -> Self {
        Evaluator {
            make: Box::new(make),
            episodes: episodes.max(1),
            seed,
        }
    }

    /// The outcomes of `trainer`'s deterministic policy.
    pub fn evaluate<E: Env>(&self, trainer: &Trainer<E>) -> Result<Summary, EnvError> {
        let mut policy = trainer.policy();
        let mut envs = (0..self.episodes)
            .map(|_| (self.make)())
            .collect::<Result<Vec<V>, _>>()?;
        let seed = env::seeding::derive_seed(self.seed, 0xE7A1);
        let results = run_seeded(&mut envs, seed, &mut policy)?;
        Ok(Summary::new(&results))
    }
}

/// When to evaluate: after the first iteration that reaches each of these step counts.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EvalSchedule {
    /// Every this many steps, and at the end of the budget (0: only at the end).
    Every(u64),
    /// At these step counts (ascending).
    At(Vec<u64>),
}

impl EvalSchedule {
    /// `count` evaluations spread evenly over `total` steps, the last at `total`.
    pub fn evenly(total: u64, count: usize) -> Self {
        EvalSchedule::At(
            (1..=count as u64)
                .map(|k| total * k / count as u64)
                .collect(),
        )
    }

    /// The first step count after `t` at which an evaluation is due (`u64::MAX`: none).
    fn next_after(&self, t: u64) -> u64 {
        match self {
            EvalSchedule::Every(freq) => t.checked_div(*freq).map_or(u64::MAX, |q| (q + 1) * freq),
            EvalSchedule::At(steps) => steps.iter().copied().find(|&s| s > t).unwrap_or(u64::MAX),
        }
    }

    /// Whether an iteration that ends at `t` steps is one to evaluate after.
    fn due(&self, next: u64, t: u64, total: u64) -> bool {
        t >= next || (matches!(self, EvalSchedule::Every(_)) && t >= total)
    }
}

/// What to do with each evaluation besides logging it: report it (a trial's pruning), print
/// it; its answer can stop the run.
pub type EvalListener<'a> = Box<dyn FnMut(&EvalResult) -> Result<Control, LearnError> + 'a>;

/// Evaluates the deterministic policy on a schedule, appends to `evaluations.csv`, and saves
/// the policy with the best mean return so far (stable-baselines3's `EvalCallback`).
pub struct EvalCallback<'a, V: Env> {
    evaluator: Evaluator<V>,
    schedule: EvalSchedule,
    next: u64,
    count: usize,
    best: f64,
    best_dir: Option<(PathBuf, EnvConfig)>,
    log: Option<(PathBuf, CsvLog)>,
    listener: Option<EvalListener<'a>>,
    last: Option<EvalResult>,
}

/// The columns of `evaluations.csv`.
pub const EVALUATION_COLUMNS: [&str; 4] = [
    "time/total_timesteps",
    "eval/mean_reward",
    "eval/success_rate",
    "eval/fall_rate",
];

impl<'a, V: Env> EvalCallback<'a, V> {
    /// Evaluations with `evaluator` on `schedule`, logged and saved nowhere yet.
    pub fn new(evaluator: Evaluator<V>, schedule: EvalSchedule) -> Self {
        EvalCallback {
            evaluator,
            schedule,
            next: 0,
            count: 0,
            best: f64::NEG_INFINITY,
            best_dir: None,
            log: None,
            listener: None,
            last: None,
        }
    }

    /// Saves the best policy so far into `dir`, described as trained in `env`.
    pub fn save_best(mut self, dir: &Path, env: EnvConfig) -> Self {
        self.best_dir = Some((dir.to_path_buf(), env));
        self
    }

    /// Appends each evaluation to the CSV log at `path`.
    pub fn log_to(mut self, path: &Path) -> Result<Self, LearnError> {
        let log = CsvLog::open(path, &EVALUATION_COLUMNS)
            .map_err(|e| LearnError::callback(format!("cannot open {}", path.display()), e))?;
        self.log = Some((path.to_path_buf(), log));
        Ok(self)
    }

    /// Calls `listener` with each evaluation; a [`Control::Stop`] from it stops the run.
    pub fn on_result(
        mut self,
        listener: impl FnMut(&EvalResult) -> Result<Control, LearnError> + 'a,
    ) -> Self {
        self.listener = Some(Box::new(listener));
        self
    }

    /// The last evaluation, if any.
    pub fn last(&self) -> Option<EvalResult> {
        self.last
    }
}

impl<E: Env, V: Env> Callback<E> for EvalCallback<'_, V> {
    fn on_start(&mut self, trainer: &Trainer<E>) -> Result<(), LearnError> {
        self.next = self.schedule.next_after(trainer.num_timesteps());
        Ok(())
    }

    fn on_iteration(
        &mut self,
        trainer: &Trainer<E>,
        log: &IterationLog,
        total: u64,
    ) -> Result<Control, LearnError> {
        if !self.schedule.due(self.next, log.timesteps, total) {
            return Ok(Control::Continue);
        }
        self.next = self.schedule.next_after(log.timesteps);
        let summary = self
            .evaluator
            .evaluate(trainer)
            .map_err(|e| LearnError::callback("evaluation", e))?;
        let (mean_return, success_rate) = (summary.mean_return, summary.success_rate());
        let fall_rate = summary.rate(env::Outcome::Fall);
        let result = EvalResult {
            timesteps: log.timesteps,
            index: self.count,
            mean_return,
            success_rate,
            fall_rate,
        };
        self.count += 1;
        self.last = Some(result);
        if let Some((path, csv)) = &mut self.log {
            csv.row(&[log.timesteps as f64, mean_return, success_rate, fall_rate])
                .map_err(|e| LearnError::callback(format!("cannot write {}", path.display()), e))?;
        }
        if mean_return > self.best {
            self.best = mean_return;
            if let Some((dir, env)) = &self.best_dir {
                trainer
                    .save_policy(dir, env)
                    .map_err(|e| LearnError::callback("saving the best policy", e))?;
            }
        }
        match &mut self.listener {
            Some(listener) => listener(&result),
            None => Ok(Control::Continue),
        }
    }
}

/// Writes a checkpoint every `every` of wall time and when the run ends, so a killed run
/// loses at most that much work and a stopped one resumes where it stopped.
pub struct CheckpointCallback {
    dir: PathBuf,
    env: EnvConfig,
    every: Duration,
    last: Instant,
}

impl CheckpointCallback {
    /// Checkpoints of a run in `env` into `dir`, every `every` and at the end.
    pub fn new(dir: &Path, env: EnvConfig, every: Duration) -> Self {
        CheckpointCallback {
            dir: dir.to_path_buf(),
            env,
            every,
            last: Instant::now(),
        }
    }

    fn save<E: Env>(&mut self, trainer: &Trainer<E>) -> Result<(), LearnError> {
        trainer
            .save_checkpoint(&self.dir, &self.env)
            .map_err(|e| LearnError::callback("checkpoint", e))?;
        self.last = Instant::now();
        Ok(())
    }
}

impl<E: Env> Callback<E> for CheckpointCallback {
    fn on_start(&mut self, _: &Trainer<E>) -> Result<(), LearnError> {
        self.last = Instant::now();
        Ok(())
    }

    fn on_iteration(
        &mut self,
        trainer: &Trainer<E>,
        _: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        if self.last.elapsed() > self.every {
            self.save(trainer)?;
        }
        Ok(Control::Continue)
    }

    fn on_end(&mut self, trainer: &Trainer<E>, _: Stop) -> Result<(), LearnError> {
        self.save(trainer)
    }
}

/// Keeps the policy every `every` environment steps in a directory of its own (`dir(steps)`),
/// so that a run's policies can be compared afterwards on more episodes than its evaluations
/// use. A resumed run keeps on where it stopped: the due step counts are multiples of `every`.
pub struct SnapshotCallback<'a> {
    dir: Box<dyn Fn(u64) -> PathBuf + 'a>,
    env: EnvConfig,
    schedule: EvalSchedule,
    from: u64,
    next: u64,
}

impl<'a> SnapshotCallback<'a> {
    /// Snapshots of a run in `env` every `every` steps (0: none), the one after `t` steps
    /// saved into `dir(t)`.
    pub fn new(dir: impl Fn(u64) -> PathBuf + 'a, env: EnvConfig, every: u64) -> Self {
        SnapshotCallback {
            dir: Box::new(dir),
            env,
            schedule: EvalSchedule::Every(every),
            from: 0,
            next: u64::MAX,
        }
    }

    /// Keeps only the snapshots after `from` steps or more (a stage's averaging members).
    pub fn from_step(mut self, from: u64) -> Self {
        self.from = from;
        self
    }
}

impl<E: Env> Callback<E> for SnapshotCallback<'_> {
    fn on_start(&mut self, trainer: &Trainer<E>) -> Result<(), LearnError> {
        self.next = self.schedule.next_after(trainer.num_timesteps());
        Ok(())
    }

    fn on_iteration(
        &mut self,
        trainer: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        if log.timesteps >= self.next {
            self.next = self.schedule.next_after(log.timesteps);
            if log.timesteps < self.from {
                return Ok(Control::Continue);
            }
            trainer
                .save_policy(&(self.dir)(log.timesteps), &self.env)
                .map_err(|e| LearnError::callback("snapshot", e))?;
        }
        Ok(Control::Continue)
    }
}

/// Stops the run after the iteration in which its flag was raised (by a Ctrl-C handler,
/// another thread, a test).
#[derive(Clone, Debug, Default)]
pub struct StopFlag(pub Arc<AtomicBool>);

impl StopFlag {
    /// Whether the flag has been raised.
    pub fn raised(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

impl<E: Env> Callback<E> for StopFlag {
    fn on_iteration(
        &mut self,
        _: &Trainer<E>,
        _: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        Ok(if self.raised() {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}

/// Stops the run once the training episodes' success rate (over the last 100) reaches a
/// target, and remembers when that was.
#[derive(Clone, Debug)]
pub struct SuccessTarget {
    /// The success rate that counts as learned.
    pub target: f64,
    /// Whether reaching it stops the run (otherwise it is only recorded).
    pub stop: bool,
    /// Steps and seconds of training when the target was first reached.
    pub reached: Option<(u64, f64)>,
}

impl<E: Env> Callback<E> for SuccessTarget {
    fn on_iteration(
        &mut self,
        trainer: &Trainer<E>,
        log: &IterationLog,
        _: u64,
    ) -> Result<Control, LearnError> {
        if self.reached.is_none() && log.success_rate >= self.target {
            self.reached = Some((log.timesteps, trainer.elapsed()));
        }
        Ok(if self.stop && self.reached.is_some() {
            Control::Stop
        } else {
            Control::Continue
        })
    }
}
