//! `cli hpo`: a TPE search over PPO's hyperparameters on a footstep task, as the thesis did
//! with rl-baselines3-zoo and Optuna (§5.6); search space and settings of SPEC §6.

use crate::config;
use anyhow::{Context, bail};
use env::evaluation::run_seeded;
use env::{Footstep2d, Summary};
use hpo::{
    Direction, InMemoryStorage, JournalStorage, MedianPruner, Study, TpeOptions, TpeSampler, Trial,
    TrialError, TrialState,
};
use indicatif::{ProgressBar, ProgressStyle};
use ppo::policy::Activation;
use ppo::{DistributionKind, PpoConfig, TrainError, Trainer};
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

/// Options of `cli hpo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The environment (the 2D model: the thesis tuned only there).
    #[arg(long, value_enum, default_value = "footstep2d")]
    pub env: super::EnvName,
    /// The footstep task's options.
    #[command(flatten)]
    pub task: super::TaskArgs,
    /// Trials to run (in addition to those already in --storage).
    #[arg(long, default_value_t = 50)]
    pub trials: usize,
    /// Trials trained at the same time.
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
    /// Journal file (Optuna's JournalStorage format): a killed search resumes from it and
    /// several processes can share it. Without it the study lives in memory.
    #[arg(long)]
    pub storage: Option<PathBuf>,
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

/// rl-baselines3-zoo's PPO search space (SPEC §6), on top of the environment's defaults.
/// `min_batch_pow` (2 in rl-zoo) raises the smallest minibatch size to `2^min_batch_pow`.
fn sample(
    trial: &mut Trial,
    base: &PpoConfig,
    min_batch_pow: i64,
) -> Result<PpoConfig, TrialError> {
    let mut c = base.clone();
    c.batch_size = 1 << trial.suggest_int("batch_size_pow", min_batch_pow, 10)?;
    c.n_steps = 1 << trial.suggest_int("n_steps_pow", 5, 12)?;
    c.gamma = 1.0 - trial.suggest_float_log("one_minus_gamma", 1e-4, 0.03)?;
    c.gae_lambda = 1.0 - trial.suggest_float_log("one_minus_gae_lambda", 1e-4, 0.1)?;
    c.learning_rate =
        ppo::config::Schedule::Constant(trial.suggest_float_log("learning_rate", 1e-5, 2e-3)?);
    c.ent_coef = trial.suggest_float_log("ent_coef", 1e-8, 0.1)?;
    c.clip_range = ppo::config::Schedule::Constant(
        trial.suggest_categorical("clip_range", &[0.1, 0.2, 0.3, 0.4])?,
    );
    c.n_epochs = trial.suggest_categorical("n_epochs", &[1i64, 5, 10, 20])? as usize;
    c.max_grad_norm = trial.suggest_float("max_grad_norm", 0.3, 2.0)?;
    c.net_arch = match trial.suggest_categorical("net_arch", &["small", "medium"])? {
        "small" => vec![64, 64],
        _ => vec![256, 256],
    };
    c.activation_fn = match trial.suggest_categorical("activation_fn", &["tanh", "relu"])? {
        "tanh" => Activation::Tanh,
        _ => Activation::Relu,
    };
    c.distribution = match trial.suggest_categorical("distribution", &["beta", "gaussian"])? {
        "beta" => DistributionKind::Beta,
        _ => DistributionKind::Gaussian,
    };
    // Repair rather than prune: a minibatch larger than the rollout becomes the whole rollout.
    if c.batch_size > c.rollout_size() {
        c.batch_size = c.rollout_size();
        trial.set_user_attr("batch_size_clamped_to", serde_json::json!(c.batch_size))?;
    }
    // The resolved configuration travels with the trial, so the best one can be written back.
    let json = serde_json::to_value(&c).map_err(TrialError::failed)?;
    trial.set_user_attr("config", json)?;
    Ok(c)
}

/// Runs the search and writes the best configuration.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.env != super::EnvName::Footstep2d {
        bail!(
            "--env {}: the search runs on footstep2d (the thesis tuned in 2D, §5.6)",
            args.env.name()
        );
    }
    if args.evals == 0 || args.budget == 0 || args.trials == 0 || args.jobs == 0 {
        bail!("--trials, --jobs, --budget and --evals must all be at least 1");
    }
    if !args.min_batch_size.is_power_of_two() || !(4..=1024).contains(&args.min_batch_size) {
        bail!(
            "--min-batch-size {}: must be a power of two from 4 to 1024",
            args.min_batch_size
        );
    }
    let min_batch_pow = i64::from(args.min_batch_size.trailing_zeros());
    let mut base = config::resolve(args.env, args.task.obstacles, None)?;
    base.n_timesteps = args.budget;
    let storage: Arc<dyn hpo::Storage> = match &args.storage {
        Some(path) => Arc::new(
            JournalStorage::open(path)
                .with_context(|| format!("cannot open {}", path.display()))?,
        ),
        None => Arc::new(InMemoryStorage::new()),
    };
    // rl-zoo's settings: TPE with 10 start-up trials, multivariate; median pruner with 10
    // start-up trials and a third of the evaluations as warm-up.
    let sampler = TpeSampler::new(TpeOptions {
        n_startup_trials: 10,
        multivariate: true,
        seed: Some(args.seed),
        ..TpeOptions::default()
    });
    let pruner = MedianPruner {
        n_startup_trials: 10,
        n_warmup_steps: (args.evals / 3) as i64,
        ..MedianPruner::default()
    };
    let study = Study::builder()
        .name(args.study_name.clone())
        .direction(Direction::Maximize)
        .shared_storage(storage)
        .sampler(sampler)
        .pruner(pruner)
        .load_if_exists(true)
        .build()?;
    let task = args.task;
    let make = move || task.footstep2d();
    let objective = |trial: &mut Trial| -> Result<f64, TrialError> {
        let config = sample(trial, &base, min_batch_pow)?;
        let seed = args.seed.wrapping_add(trial.number() as u64);
        let envs = (0..config.n_envs).map(|_| make()).collect();
        let mut trainer = Trainer::new(config, envs, seed).map_err(TrialError::failed)?;
        let mut value = f64::NAN;
        for k in 1..=args.evals {
            let until = args.budget * k as u64 / args.evals as u64;
            while trainer.num_timesteps() < until {
                match trainer.iterate() {
                    Ok(_) => {}
                    // SPEC §6: a NaN in training prunes the trial.
                    Err(TrainError::NonFinite { .. }) => return Err(TrialError::Pruned),
                    Err(e) => return Err(TrialError::failed(e)),
                }
            }
            let mut policy = trainer.deterministic_policy();
            let mut envs: Vec<Footstep2d> = (0..args.eval_episodes).map(|_| make()).collect();
            let results = run_seeded(
                &mut envs,
                env::seeding::derive_seed(args.seed, 0xE7A1),
                &mut policy,
            )
            .map_err(TrialError::failed)?;
            value = Summary::new(&results).mean_return;
            trial.report(value, k as i64 - 1)?;
            if trial.should_prune()? {
                return Err(TrialError::Pruned);
            }
        }
        Ok(value)
    };
    let bar = ProgressBar::new(args.trials as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} trials, ETA {eta} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    let progress = |s: &Study, _t: &hpo::FrozenTrial| {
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
        bar.set_message(format!("best {best}, pruned {pruned}"));
    };
    study.optimize_with_callback(objective, args.trials, args.jobs, &progress)?;
    bar.finish_and_clear();

    let mut trials = study.trials()?;
    trials.sort_by(|a, b| {
        b.value()
            .unwrap_or(f64::NEG_INFINITY)
            .total_cmp(&a.value().unwrap_or(f64::NEG_INFINITY))
    });
    writeln!(out, "| trial | state | value | parameters |")?;
    writeln!(out, "|---|---|---|---|")?;
    for t in trials.iter().take(10) {
        let params: Vec<String> = t
            .params
            .keys()
            .filter_map(|k| t.param(k).map(|v| format!("{k}={v}")))
            .collect();
        let value = t.value().map_or("-".into(), |v| format!("{v:.3}"));
        writeln!(
            out,
            "| {} | {:?} | {value} | {} |",
            t.number,
            t.state,
            params.join(", ")
        )?;
    }
    let Some(best) = study.best_trial()? else {
        bail!("no trial completed; nothing to write");
    };
    let mut best_config: PpoConfig = best
        .user_attrs
        .get("config")
        .cloned()
        .map(serde_json::from_value)
        .transpose()
        .context("the best trial's configuration attribute")?
        .context("the best trial has no configuration attribute")?;
    // The budget was the search's, not a training length: keep the environment's.
    best_config.n_timesteps = config::resolve(args.env, args.task.obstacles, None)?.n_timesteps;
    env::files::write_atomic(&args.out, config::to_toml(&best_config).as_bytes())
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
