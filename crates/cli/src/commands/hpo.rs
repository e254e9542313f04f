//! `cli hpo`: a TPE search over PPO's hyperparameters on a footstep task, as the thesis did
//! with rl-baselines3-zoo and Optuna (§5.6); the space is `ppo::search::RL_ZOO_SPACE`, the
//! settings those of spec §6.

use super::EnvName;
use anyhow::{Context, bail};
use hpo::{Study, TrialState};
use indicatif::{ProgressBar, ProgressStyle};
use ppo::StopFlag;
use ppo::defaults::{self, EnvChoice};
use ppo::search::Search;
use std::io::Write;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

/// Options of `cli hpo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The environment (the 2D model: the thesis tuned only there).
    #[arg(long, value_enum, default_value = "footstep2d")]
    pub env: EnvName,
    /// The footstep task's options.
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Trials to run (in addition to those already in --storage).
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// Trials trained at the same time: with a storage file or database, one worker process
    /// each (they share the storage, as Optuna's workers do); in memory, threads of this
    /// process.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Environment steps per trial.
    #[arg(long, default_value_t = 200_000)]
    pub budget: u64,
    /// Evaluations per trial (reported for pruning; the last is the trial's value).
    #[arg(long, default_value_t = 10)]
    pub evals: usize,
    /// Deterministic episodes per evaluation.
    #[arg(long, default_value_t = 5)]
    pub eval_episodes: usize,
    /// Where the study lives, in Optuna's forms: `sqlite:///FILE.db`, `sqlite:////ABS.db`,
    /// `postgresql://USER:PASSWORD@HOST:PORT/DB` (workers on many hosts share it), or the path
    /// of a journal file (Optuna's JournalStorage). A killed or interrupted search resumes from
    /// it, and optuna-dashboard and Python workers of Optuna 5.1 open it too [default:
    /// sqlite:///runs/hpo/<study name>.db]; `memory` keeps the study in memory only.
    #[arg(long, value_name = "URL|PATH")]
    pub storage: Option<String>,
    /// Worker K (≥ 1) of a multi-process search started by `--jobs`: runs its trials only.
    #[arg(long, hide = true)]
    pub worker: Option<u64>,
    /// Name of the study in the storage.
    #[arg(long, default_value = "footstep2d-ppo")]
    pub study_name: String,
    /// Seed of the sampler and of the trainings.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Smallest minibatch size in the search (a power of two, 4 to 1024). rl-zoo searches from
    /// 4, but every minibatch costs milliseconds of fixed overhead on a CPU (measured: 3 ms at
    /// 4 samples, 5 ms at 64), so a trial with tiny minibatches and 20 epochs takes most of an
    /// hour; 64 kept a 30-trial search of 200 k steps within 25 minutes.
    #[arg(long, default_value_t = 4)]
    pub min_batch_size: usize,
    /// Where to write the best configuration (a file `cli train --config` accepts).
    #[arg(long, default_value = "best-hyperparameters.toml")]
    pub out: PathBuf,
}

impl Args {
    /// The search the options describe, once every count is known to be usable.
    fn search(&self) -> anyhow::Result<Search> {
        if self.trials == 0 || self.jobs == 0 {
            bail!("--trials and --jobs must be at least 1");
        }
        let choice = EnvChoice {
            name: Some(self.env),
            obstacles: self.task.obstacles,
            noise: self.task.noise,
        };
        let counts = (self.budget, self.evals, self.eval_episodes);
        Search::new(choice, counts, self.min_batch_size, self.seed)
            .map_err(|e| anyhow::anyhow!("cli hpo: {e}"))
    }
}

/// Where the study lives: a storage URL or journal path, or `None` for memory.
fn storage_address(args: &Args) -> anyhow::Result<Option<String>> {
    Ok(match args.storage.as_deref() {
        Some("memory") => None,
        Some(address) => Some(address.to_owned()),
        None => {
            let dir = PathBuf::from("runs").join("hpo");
            std::fs::create_dir_all(&dir)
                .with_context(|| format!("cannot create {}", dir.display()))?;
            Some(format!("sqlite:///runs/hpo/{}.db", args.study_name))
        }
    })
}

/// Starts worker processes 1 to `jobs − 1` of this search on the storage at `address`, each
/// with its share of the trials (this process keeps the rest).
fn spawn_workers(args: &Args, address: &str) -> anyhow::Result<Vec<std::process::Child>> {
    let exe = std::env::current_exe().context("cannot find the cli executable")?;
    let share = |k: usize| args.trials / args.jobs + usize::from(k < args.trials % args.jobs);
    (1..args.jobs)
        .filter(|&k| share(k) > 0)
        .map(|k| {
            let mut command = std::process::Command::new(&exe);
            command.args(["hpo", "--env", args.env.as_str()]);
            for (flag, on) in [
                ("--obstacles", args.task.obstacles),
                ("--noise", args.task.noise),
            ] {
                if on {
                    command.arg(flag);
                }
            }
            let values = [
                ("--trials", share(k).to_string()),
                ("--budget", args.budget.to_string()),
                ("--evals", args.evals.to_string()),
                ("--eval-episodes", args.eval_episodes.to_string()),
                ("--study-name", args.study_name.clone()),
                ("--seed", args.seed.to_string()),
                ("--min-batch-size", args.min_batch_size.to_string()),
                ("--worker", k.to_string()),
            ];
            for (flag, value) in values {
                command.args([flag, &value]);
            }
            command.args(["--storage", address]);
            command
                .stdout(std::process::Stdio::null())
                .spawn()
                .with_context(|| format!("cannot start worker {k}"))
        })
        .collect()
}

/// Runs the search and writes the best configuration.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let search = args.search()?;
    let addr = storage_address(args)?;
    let storage = hpo::storage::open(addr.as_deref()).context("--storage")?;
    let study = search.study(&args.study_name, storage, args.worker.unwrap_or(0))?;
    let flag = StopFlag::default();
    {
        let flag = flag.0.clone();
        // One handler per process (tests run commands in-process more than once).
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let objective = |t: &mut hpo::Trial| {
        let result = search.trial(t, &flag);
        if flag.raised() {
            study.stop();
        }
        result
    };
    if args.worker.is_some() {
        return Ok(study.optimize(objective, args.trials, 1)?);
    }
    if let Some(a) = &addr {
        eprintln!("study {:?} in {a}", args.study_name);
    }
    let workers = match &addr {
        Some(p) if args.jobs > 1 => spawn_workers(args, p)?,
        _ => Vec::new(),
    };
    let (own, threads) = if workers.is_empty() {
        (args.trials, args.jobs)
    } else {
        (
            args.trials / args.jobs + usize::from(!args.trials.is_multiple_of(args.jobs)),
            1,
        )
    };
    let bar = ProgressBar::new(own as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} trials, ETA {eta} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let progress = |s: &Study, _: &hpo::FrozenTrial| {
        let trials = s.trials().unwrap_or_default();
        let pruned = trials
            .iter()
            .filter(|t| t.state == TrialState::Pruned)
            .count();
        let best = s
            .best_value()
            .ok()
            .flatten()
            .map_or("-".into(), |v| format!("{v:.2}"));
        bar.inc(1);
        bar.set_message(format!(
            "{} in the study, best {best}, pruned {pruned}",
            trials.len()
        ));
    };
    study.optimize_with_callback(objective, own, threads, &progress)?;
    for (k, mut worker) in workers.into_iter().enumerate() {
        let status = worker.wait().context("waiting for a worker")?;
        if !status.success() {
            eprintln!("note: worker {} ended with {status}", k + 1);
        }
    }
    bar.finish_and_clear();
    report(args, &search, &study, flag.raised(), addr.as_deref(), out)
}

/// Says how the search ended: the interrupted study's place, or the best trials and the best
/// configuration written to --out.
fn report(
    args: &Args,
    search: &Search,
    study: &Study,
    interrupted: bool,
    address: Option<&str>,
    out: &mut dyn Write,
) -> anyhow::Result<()> {
    if interrupted {
        let trials = study.trials()?.len();
        match address {
            Some(a) => writeln!(
                out,
                "interrupted with {trials} trials in {a}; the same command continues the study"
            )?,
            None => writeln!(out, "interrupted; the study was in memory only")?,
        }
        return Ok(());
    }
    write!(out, "{}", hpo::report::top_trials(&study.trials()?, 10))?;
    let Some((best, config)) = search.best(study).map_err(anyhow::Error::msg)? else {
        bail!("no trial completed; nothing to write");
    };
    env::files::write_atomic(&args.out, defaults::to_toml(&config, None).as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    writeln!(
        out,
        "best trial {} with value {:.3}; configuration written to {}",
        best.number,
        best.value().unwrap_or(f64::NAN),
        args.out.display()
    )?;
    Ok(())
}
