//! `cli tune-baseline`: tune the navigation baseline's parameters with TPE (`crates/hpo`) on
//! training scenario sets, as the thesis re-tuned the Bit-Bots' values by hand (§4.3, §7.1).
//!
//! A trial runs the baseline on every scenario of every given set in footstep2d (without and,
//! with `--noise`, also with localization noise); its value is the mean over these runs of
//! success rate − 0.002 · mean success time [s], so success counts first and speed breaks ties
//! (10 s slower costs as much as 2 % fewer successes). The first trial is the starting preset.
//! The default evaluation set (seed 2022) is refused: tuning on it would flatter the baseline.

use super::eval::PresetArg;
use super::scenarios::DEFAULT_SEED;
use anyhow::{Context, bail};
use baseline::{Algorithm, BaselineController, BaselineParams};
use env::evaluation::run_scenarios;
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{Footstep2d, Footstep2dConfig, ScenarioSet, Summary};
use hpo::{
    Direction, InMemoryStorage, JournalStorage, Study, TpeOptions, TpeSampler, Trial, TrialError,
};
use serde_json::{Map, Value, json};
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;
use walk::WalkParams;

/// Options of `cli tune-baseline`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Training scenario sets (from `cli scenarios` with a seed other than 2022); repeat the
    /// option for several, e.g. one without and one with obstacles.
    #[arg(long, required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Also run every set with localization noise.
    #[arg(long)]
    pub noise: bool,
    /// Trials to run (in addition to those already in --storage).
    #[arg(long, default_value_t = 60)]
    pub trials: usize,
    /// The preset the search starts from (its first trial) and falls back to for parameters
    /// it does not search.
    #[arg(long, value_enum, default_value = "tuned")]
    pub preset: PresetArg,
    /// Episode time limit in steps [default: 196, i.e. 100 s of walking].
    #[arg(long, default_value_t = EVALUATION_MAX_STEPS)]
    pub max_steps: u32,
    /// Journal file (Optuna's format) to resume or share the search; in memory without it.
    #[arg(long)]
    pub storage: Option<PathBuf>,
    /// Name of the study in the storage.
    #[arg(long, default_value = "footstep2d-baseline")]
    pub study_name: String,
    /// Seed of the sampler and of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the best parameters (a file `cli eval --baseline-params` accepts).
    #[arg(long, default_value = "baseline-tuned.toml")]
    pub out: PathBuf,
}

/// The search space on top of `base`; names are the TOML paths (inflation as a margin
/// beyond the robot radius, so that every sample is valid).
fn sample(trial: &mut Trial, base: &BaselineParams) -> Result<BaselineParams, TrialError> {
    let mut p = *base;
    let c = &mut p.costmap;
    c.robot_radius = trial.suggest_float("costmap.robot_radius", 0.1, 0.25)?;
    c.inflation_radius =
        c.robot_radius + trial.suggest_float("costmap.inflation_margin", 0.02, 0.8)?;
    c.cost_scaling_factor = trial.suggest_float_log("costmap.cost_scaling_factor", 1.0, 20.0)?;
    let pl = &mut p.planner;
    pl.algorithm =
        match trial.suggest_categorical("planner.algorithm", &["theta_star", "lazy_theta_star"])? {
            "theta_star" => Algorithm::ThetaStar,
            _ => Algorithm::LazyThetaStar,
        };
    pl.w_traversal_cost = trial.suggest_float("planner.w_traversal_cost", 0.0, 5.0)?;
    let l = &mut p.local;
    l.carrot_distance = trial.suggest_int("local.carrot_distance", 2, 20)? as usize;
    l.max_vel_x = trial.suggest_float("local.max_vel_x", 0.1, 0.47)?;
    l.min_vel_x = trial.suggest_float("local.min_vel_x", -0.3, 0.0)?;
    l.max_vel_y = trial.suggest_float("local.max_vel_y", 0.03, 0.135)?;
    l.max_rotation_vel = trial.suggest_float("local.max_rotation_vel", 0.3, 2.0)?;
    l.translation_slow_down_factor =
        trial.suggest_float_log("local.translation_slow_down_factor", 0.3, 5.0)?;
    l.rotation_slow_down_factor =
        trial.suggest_float_log("local.rotation_slow_down_factor", 0.3, 5.0)?;
    l.orient_to_goal_distance = trial.suggest_float("local.orient_to_goal_distance", 0.1, 1.5)?;
    l.smoothing_k = trial.suggest_float("local.smoothing_k", 0.2, 1.0)?;
    l.smoothing_k_rotation = trial.suggest_float("local.smoothing_k_rotation", 0.2, 1.0)?;
    l.position_accuracy = trial.suggest_float("local.position_accuracy", 0.01, 0.05)?;
    l.rotation_accuracy = trial.suggest_float("local.rotation_accuracy", 0.03, 0.17)?;
    l.escape_speed = trial.suggest_float("local.escape_speed", 0.0, 0.3)?;
    let a = &mut p.approach;
    a.distance = trial.suggest_float("approach.distance", 0.0, 0.5)?;
    a.switch_distance = trial.suggest_float("approach.switch_distance", 0.03, 0.3)?;
    a.switch_angle = trial.suggest_float("approach.switch_angle", 0.1, 1.5)?;
    Ok(p)
}

/// `params` as fixed values of [`sample`]'s space (for enqueuing the starting preset), each
/// clamped into its range.
fn as_trial_params(params: &BaselineParams) -> Map<String, Value> {
    let (c, pl, l, a) = (
        &params.costmap,
        &params.planner,
        &params.local,
        &params.approach,
    );
    let algorithm = match pl.algorithm {
        Algorithm::LazyThetaStar => "lazy_theta_star",
        _ => "theta_star",
    };
    let entries = [
        (
            "costmap.robot_radius",
            json!(c.robot_radius.clamp(0.1, 0.25)),
        ),
        (
            "costmap.inflation_margin",
            json!((c.inflation_radius - c.robot_radius).clamp(0.02, 0.8)),
        ),
        (
            "costmap.cost_scaling_factor",
            json!(c.cost_scaling_factor.clamp(1.0, 20.0)),
        ),
        ("planner.algorithm", json!(algorithm)),
        (
            "planner.w_traversal_cost",
            json!(pl.w_traversal_cost.clamp(0.0, 5.0)),
        ),
        (
            "local.carrot_distance",
            json!(l.carrot_distance.clamp(2, 20)),
        ),
        ("local.max_vel_x", json!(l.max_vel_x.clamp(0.1, 0.47))),
        ("local.min_vel_x", json!(l.min_vel_x.clamp(-0.3, 0.0))),
        ("local.max_vel_y", json!(l.max_vel_y.clamp(0.03, 0.135))),
        (
            "local.max_rotation_vel",
            json!(l.max_rotation_vel.clamp(0.3, 2.0)),
        ),
        (
            "local.translation_slow_down_factor",
            json!(l.translation_slow_down_factor.clamp(0.3, 5.0)),
        ),
        (
            "local.rotation_slow_down_factor",
            json!(l.rotation_slow_down_factor.clamp(0.3, 5.0)),
        ),
        (
            "local.orient_to_goal_distance",
            json!(l.orient_to_goal_distance.clamp(0.1, 1.5)),
        ),
        ("local.smoothing_k", json!(l.smoothing_k.clamp(0.2, 1.0))),
        (
            "local.smoothing_k_rotation",
            json!(l.smoothing_k_rotation.clamp(0.2, 1.0)),
        ),
        (
            "local.position_accuracy",
            json!(l.position_accuracy.clamp(0.01, 0.05)),
        ),
        (
            "local.rotation_accuracy",
            json!(l.rotation_accuracy.clamp(0.03, 0.17)),
        ),
        ("local.escape_speed", json!(l.escape_speed.clamp(0.0, 0.3))),
        ("approach.distance", json!(a.distance.clamp(0.0, 0.5))),
        (
            "approach.switch_distance",
            json!(a.switch_distance.clamp(0.03, 0.3)),
        ),
        (
            "approach.switch_angle",
            json!(a.switch_angle.clamp(0.1, 1.5)),
        ),
    ];
    entries
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect()
}

/// One training run: a scenario set with or without noise.
struct Run {
    set: ScenarioSet,
    obstacles: bool,
    noise: bool,
}

/// Runs the search and writes the best parameters.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.trials == 0 || args.max_steps == 0 {
        bail!("--trials and --max-steps must be at least 1");
    }
    let mut runs = Vec::new();
    for path in &args.scenarios {
        let set = ScenarioSet::load(path)?;
        if set
            .generator
            .as_ref()
            .is_some_and(|g| g.seed == DEFAULT_SEED)
        {
            bail!(
                "{}: generated with seed {DEFAULT_SEED}, the evaluation set's; tune on a training \
                 set (`cli scenarios --seed <other>`)",
                path.display()
            );
        }
        let obstacles = set
            .scenarios
            .iter()
            .any(|s| s.ball.is_some() || !s.obstacles.is_empty());
        for noise in [false, true]
            .into_iter()
            .take(if args.noise { 2 } else { 1 })
        {
            runs.push(Run {
                set: set.clone(),
                obstacles,
                noise,
            });
        }
    }
    let base = args.preset.params();
    let storage: Arc<dyn hpo::Storage> = match &args.storage {
        Some(path) => Arc::new(
            JournalStorage::open(path)
                .with_context(|| format!("cannot open {}", path.display()))?,
        ),
        None => Arc::new(InMemoryStorage::new()),
    };
    let study = Study::builder()
        .name(args.study_name.clone())
        .direction(Direction::Maximize)
        .shared_storage(storage)
        .sampler(TpeSampler::new(TpeOptions {
            n_startup_trials: 10,
            multivariate: true,
            seed: Some(args.seed),
            ..TpeOptions::default()
        }))
        .load_if_exists(true)
        .build()?;
    if study.trials()?.is_empty() {
        study.enqueue_trial(as_trial_params(&base))?;
    }
    let objective = |trial: &mut Trial| -> Result<f64, TrialError> {
        let params = sample(trial, &base)?;
        params.validate().map_err(TrialError::failed)?;
        let mut value = 0.0;
        for (k, run) in runs.iter().enumerate() {
            let mut config = Footstep2dConfig::new(run.obstacles, run.noise);
            config.task.max_steps = args.max_steps;
            let mut envs: Vec<Footstep2d> = run
                .set
                .scenarios
                .iter()
                .map(|_| Footstep2d::new(config))
                .collect();
            let mut controller = BaselineController::new(params, WalkParams::default());
            let results = run_scenarios(&mut envs, &run.set.scenarios, args.seed, &mut controller)
                .map_err(TrialError::failed)?;
            let summary = Summary::new(&results);
            let time = if summary.success_time.0.is_finite() {
                summary.success_time.0
            } else {
                100.0
            };
            let score = summary.success_rate() - 0.002 * time;
            trial
                .set_user_attr(&format!("run{k}.success"), json!(summary.success_rate()))
                .map_err(TrialError::failed)?;
            value += score / runs.len() as f64;
        }
        let toml = params.to_toml();
        trial
            .set_user_attr("params", json!(toml))
            .map_err(TrialError::failed)?;
        Ok(value)
    };
    let progress = |s: &Study, t: &hpo::FrozenTrial| {
        let best = s.best_value().ok().flatten().unwrap_or(f64::NAN);
        eprintln!(
            "trial {} {:?} value {:.4} (best {best:.4})",
            t.number,
            t.state,
            t.value().unwrap_or(f64::NAN)
        );
    };
    study.optimize_with_callback(objective, args.trials, 1, &progress)?;
    let Some(best) = study.best_trial()? else {
        bail!("no trial completed; nothing to write");
    };
    let text = best
        .user_attrs
        .get("params")
        .and_then(Value::as_str)
        .context("the best trial has no parameters attribute")?;
    env::files::write_atomic(&args.out, text.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let successes: Vec<String> = (0..runs.len())
        .filter_map(|k| best.user_attrs.get(&format!("run{k}.success")))
        .map(|v| format!("{:.3}", v.as_f64().unwrap_or(f64::NAN)))
        .collect();
    writeln!(
        out,
        "best trial {} with value {:.4} (success per run: {}); parameters written to {}",
        best.number,
        best.value().unwrap_or(f64::NAN),
        successes.join(", "),
        args.out.display()
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::{Cli, run};
    use clap::Parser;

    fn cli(args: &[&str]) -> anyhow::Result<String> {
        let mut out = Vec::new();
        run(Cli::try_parse_from(args)?, &mut out)?;
        Ok(String::from_utf8(out)?)
    }

    #[test]
    fn tunes_on_a_training_set_and_refuses_the_evaluation_set() {
        let dir = tempfile::tempdir().unwrap();
        let path = |name: &str| dir.path().join(name).display().to_string();
        let (train, eval, best) = (path("train.json"), path("eval.json"), path("best.toml"));
        cli(&[
            "cli",
            "scenarios",
            "--n",
            "4",
            "--seed",
            "5",
            "--out",
            &train,
        ])
        .unwrap();
        cli(&["cli", "scenarios", "--n", "4", "--out", &eval]).unwrap();
        let err = cli(&["cli", "tune-baseline", "--scenarios", &eval, "--out", &best])
            .unwrap_err()
            .to_string();
        assert!(err.contains("seed 2022"), "{err}");
        let text = cli(&[
            "cli",
            "tune-baseline",
            "--scenarios",
            &train,
            "--trials",
            "2",
            "--out",
            &best,
        ])
        .unwrap();
        assert!(text.contains("best trial"), "{text}");
        // The written parameters are a complete set that eval accepts.
        let params =
            baseline::BaselineParams::load(std::path::Path::new(&best), &Default::default())
                .unwrap();
        params.validate().unwrap();
        let table = cli(&[
            "cli",
            "eval",
            "--controller",
            "baseline",
            "--baseline-params",
            &best,
            "--scenarios",
            &train,
        ])
        .unwrap();
        assert!(table.contains("| baseline ("), "{table}");
        assert!(table.lines().count() == 3, "{table}");
        // The policy controller still needs --policy.
        assert!(cli(&["cli", "eval", "--scenarios", &train]).is_err());
    }
}
