//! `cli hpo`: a TPE search over PPO's hyperparameters on a footstep task, as the thesis did
//! with rl-baselines3-zoo and Optuna (§5.6); the space is `ppo::search::RL_ZOO_SPACE`, the
//! settings those of spec §6.

use super::EnvName;
use anyhow::{Context, bail};
use hpo::{Study, TrialState};
use indicatif::{ProgressBar, ProgressStyle};
use ppo::defaults::{self, EnvChoice};
use ppo::search::Search;
use std::io::Write;
use std::path::PathBuf;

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
    /// Trials trained at the same time: with a storage file or database, worker processes that
    /// share it as Optuna's do, each taking the next trial when free until the study holds
    /// --trials more than at the start; in memory, threads of this process.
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
    /// A worker process of a search started by `--jobs`: runs trials until the study holds
    /// this many.
    #[arg(long, hide = true, value_name = "TOTAL")]
    pub worker: Option<usize>,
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

/// Starts worker processes 1 to `jobs − 1` on the storage at `at`; each, as this one, takes
/// trials until the study holds `total`. The processes (this one too, unless its rayon pool
/// exists) share the cores: a thread per core in each made two workers on 2 cores 1.4× as fast
/// as one instead of 1.85× (measured on the search's first 10 trials).
fn spawn_workers(args: &Args, at: &str, total: usize) -> anyhow::Result<Vec<std::process::Child>> {
    let exe = std::env::current_exe().context("cannot find the cli executable")?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = std::env::var("RAYON_NUM_THREADS")
        .unwrap_or_else(|_| (cores / args.jobs).max(1).to_string());
    let _ = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.parse().unwrap_or(0))
        .build_global();
    (1..args.jobs.min(args.trials))
        .map(|k| {
            let mut command = std::process::Command::new(&exe);
            command.args(["hpo", "--env", args.env.as_str()]);
            command.args(args.task.obstacles.then_some("--obstacles"));
            command.args(args.task.noise.then_some("--noise"));
            command.env("RAYON_NUM_THREADS", &threads);
            let values = [
                ("--trials", args.trials.to_string()),
                ("--budget", args.budget.to_string()),
                ("--evals", args.evals.to_string()),
                ("--eval-episodes", args.eval_episodes.to_string()),
                ("--study-name", args.study_name.clone()),
                ("--seed", args.seed.to_string()),
                ("--min-batch-size", args.min_batch_size.to_string()),
                ("--worker", total.to_string()),
            ];
            for (flag, value) in values {
                command.args([flag, &value]);
            }
            command.args(["--storage", at]);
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
    let study = search.study(&args.study_name, storage)?;
    let flag = super::stop_flag();
    let objective = |t: &mut hpo::Trial| {
        let result = search.trial(t, &flag);
        if flag.raised() {
            study.stop();
        }
        result
    };
    if let Some(total) = args.worker {
        study.limit_trials(Some(total));
        return Ok(study.optimize(objective, args.trials, 1)?);
    }
    if let Some(a) = &addr {
        eprintln!("study {:?} in {a}", args.study_name);
    }
    // --jobs processes share the trials by speed, up to `total`; a lone one runs its --trials.
    let start = study.trials()?.len();
    let total = start + args.trials;
    let workers = match &addr {
        Some(p) if args.jobs > 1 => spawn_workers(args, p, total)?,
        _ => Vec::new(),
    };
    let threads = if workers.is_empty() { args.jobs } else { 1 };
    study.limit_trials((!workers.is_empty()).then_some(total));
    let bar = ProgressBar::new(args.trials as u64);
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
        let done = trials[start.min(trials.len())..].iter();
        bar.set_position(done.filter(|t| t.state.is_finished()).count() as u64);
        bar.set_message(format!(
            "{} in the study, best {best}, pruned {pruned}",
            trials.len()
        ));
    };
    study.optimize_with_callback(objective, args.trials, threads, &progress)?;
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
