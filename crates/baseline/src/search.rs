//! The baseline's tuning problem as data: the search space (each parameter's name, range
//! and field, written once) and the score of a parameter set on training scenario sets —
//! what `cli tune-baseline` optimises with TPE.
//!
//! A parameter set's score is the mean over its runs (a scenario set without or with noise)
//! of success rate − 0.002 · mean success time [s] (100 s when nothing succeeds): success
//! counts first, speed breaks ties (10 s slower costs as much as 2 % fewer successes).

use crate::{Algorithm, BaselineController, BaselineParams};
use env::evaluation::run_set;
use env::{EnvConfig, EnvError, ScenarioSet, Summary};
use hpo::{
    Direction, Param, Range, Storage, Study, TpeOptions, TpeSampler, Trial, TrialError, Value,
};
use serde_json::{Map, Value as Json, json};
use std::sync::Arc;

/// A searched parameter: its range, and how it is read from and written to the parameters.
struct Knob {
    param: Param,
    get: fn(&BaselineParams) -> Value,
    set: fn(&mut BaselineParams, Value),
}

/// A float knob on a field of [`BaselineParams`].
macro_rules! float {
    ($name:literal, $low:expr, $high:expr, $log:expr, $($field:ident).+) => {
        Knob {
            param: Param { name: $name, range: Range::Float { low: $low, high: $high, log: $log } },
            get: |p| Value::Float(p.$($field).+),
            set: |p, v| p.$($field).+ = v.float(),
        }
    };
}

const ALGORITHMS: &[&str] = &["theta_star", "lazy_theta_star"];

/// The space, in the order a trial samples it (names are the TOML paths; the inflation is a
/// margin beyond the robot radius, so that every sample is valid).
fn knobs() -> Vec<Knob> {
    vec![
        float!(
            "costmap.robot_radius",
            0.1,
            0.25,
            false,
            costmap.robot_radius
        ),
        Knob {
            param: Param::float("costmap.inflation_margin", 0.02, 0.8),
            get: |p| Value::Float(p.costmap.inflation_radius - p.costmap.robot_radius),
            set: |p, v| p.costmap.inflation_radius = p.costmap.robot_radius + v.float(),
        },
        float!(
            "costmap.cost_scaling_factor",
            1.0,
            20.0,
            true,
            costmap.cost_scaling_factor
        ),
        Knob {
            param: Param::names("planner.algorithm", ALGORITHMS),
            get: |p| {
                Value::Name(match p.planner.algorithm {
                    Algorithm::LazyThetaStar => "lazy_theta_star",
                    _ => "theta_star",
                })
            },
            set: |p, v| {
                p.planner.algorithm = match v.name() {
                    "theta_star" => Algorithm::ThetaStar,
                    _ => Algorithm::LazyThetaStar,
                }
            },
        },
        float!(
            "planner.w_traversal_cost",
            0.0,
            5.0,
            false,
            planner.w_traversal_cost
        ),
        Knob {
            param: Param::int("local.carrot_distance", 2, 20),
            get: |p| Value::Int(p.local.carrot_distance as i64),
            set: |p, v| p.local.carrot_distance = v.int() as usize,
        },
        float!("local.max_vel_x", 0.1, 0.47, false, local.max_vel_x),
        float!("local.min_vel_x", -0.3, 0.0, false, local.min_vel_x),
        float!("local.max_vel_y", 0.03, 0.135, false, local.max_vel_y),
        float!(
            "local.max_rotation_vel",
            0.3,
            2.0,
            false,
            local.max_rotation_vel
        ),
        float!(
            "local.translation_slow_down_factor",
            0.3,
            5.0,
            true,
            local.translation_slow_down_factor
        ),
        float!(
            "local.rotation_slow_down_factor",
            0.3,
            5.0,
            true,
            local.rotation_slow_down_factor
        ),
        float!(
            "local.orient_to_goal_distance",
            0.1,
            1.5,
            false,
            local.orient_to_goal_distance
        ),
        float!("local.smoothing_k", 0.2, 1.0, false, local.smoothing_k),
        float!(
            "local.smoothing_k_rotation",
            0.2,
            1.0,
            false,
            local.smoothing_k_rotation
        ),
        float!(
            "local.position_accuracy",
            0.01,
            0.05,
            false,
            local.position_accuracy
        ),
        float!(
            "local.rotation_accuracy",
            0.03,
            0.17,
            false,
            local.rotation_accuracy
        ),
        float!("local.escape_speed", 0.0, 0.3, false, local.escape_speed),
        float!("approach.distance", 0.0, 0.5, false, approach.distance),
        float!(
            "approach.switch_distance",
            0.03,
            0.3,
            false,
            approach.switch_distance
        ),
        float!(
            "approach.switch_angle",
            0.1,
            1.5,
            false,
            approach.switch_angle
        ),
    ]
}

/// The searched parameters and their ranges (for the docs: [`hpo::space::markdown`]).
pub fn space() -> Vec<Param> {
    knobs().into_iter().map(|k| k.param).collect()
}

/// A trial's parameter set: `base` with every searched parameter sampled.
pub fn sample(trial: &mut Trial, base: &BaselineParams) -> hpo::Result<BaselineParams> {
    let mut p = *base;
    for knob in knobs() {
        let value = knob.param.suggest(trial)?;
        (knob.set)(&mut p, value);
    }
    Ok(p)
}

/// `params` as fixed values of the space (for enqueuing a starting preset), each moved into
/// its range.
pub fn fixed(params: &BaselineParams) -> Map<String, Json> {
    knobs()
        .into_iter()
        .map(|k| (k.param.name.to_string(), k.param.fixed((k.get)(params))))
        .collect()
}

/// One run of the score: a scenario set in an environment (2D, with or without noise).
pub struct Run {
    /// The scenarios.
    pub set: ScenarioSet,
    /// The environment to run them in.
    pub env: EnvConfig,
}

/// The score of `params` on `runs` (noise seeded from `seed`), and each run's success rate.
pub fn score(params: BaselineParams, runs: &[Run], seed: u64) -> Result<(f64, Vec<f64>), EnvError> {
    let mut value = 0.0;
    let mut successes = Vec::new();
    for run in runs {
        let mut controller = BaselineController::new(params, run.env.walk_params());
        let results = run_set(&run.env, &run.set.scenarios, seed, &mut controller)?;
        let summary = Summary::new(&results);
        let time = if summary.success_time.0.is_finite() {
            summary.success_time.0
        } else {
            100.0
        };
        value += (summary.success_rate() - 0.002 * time) / runs.len() as f64;
        successes.push(summary.success_rate());
    }
    Ok((value, successes))
}

/// A tuning of the baseline (`cli tune-baseline`): TPE over [`space`] from `base`, each
/// trial's value its [`score`] on `runs`.
pub struct Tuning {
    /// The starting parameters (the study's first trial) and the values of what is not searched.
    pub base: BaselineParams,
    /// What every trial runs.
    pub runs: Vec<Run>,
    /// Seed of the sampler and of the noise.
    pub seed: u64,
}

/// The best trial of a tuning: its number, value, parameters (as TOML) and success per run.
pub struct Best {
    /// The trial's number.
    pub number: usize,
    /// Its score.
    pub value: f64,
    /// Its parameters, as a file `BaselineParams::load` reads.
    pub toml: String,
    /// Its success rate in each run.
    pub successes: Vec<f64>,
}

impl Tuning {
    /// The study in `storage` (resumed if it holds `name`): TPE with 10 start-up trials,
    /// multivariate, seeded, maximising; a new study's first trial is `base`.
    pub fn study(&self, name: &str, storage: Arc<dyn Storage>) -> hpo::Result<Study> {
        let sampler = TpeSampler::new(TpeOptions {
            n_startup_trials: 10,
            multivariate: true,
            seed: Some(self.seed),
            ..TpeOptions::default()
        });
        let study = Study::builder()
            .name(name.to_string())
            .direction(Direction::Maximize)
            .shared_storage(storage)
            .sampler(sampler)
            .load_if_exists(true)
            .build()?;
        if study.trials()?.is_empty() {
            study.enqueue_trial(fixed(&self.base))?;
        }
        Ok(study)
    }

    /// One trial: sampled parameters, scored; each run's success and the parameters are
    /// recorded as the trial's attributes.
    pub fn trial(&self, trial: &mut Trial) -> Result<f64, TrialError> {
        let params = sample(trial, &self.base)?;
        params.validate().map_err(TrialError::failed)?;
        let (value, successes) =
            score(params, &self.runs, self.seed).map_err(TrialError::failed)?;
        for (k, success) in successes.iter().enumerate() {
            trial.set_user_attr(&format!("run{k}.success"), json!(success))?;
        }
        trial.set_user_attr("params", json!(params.to_toml()))?;
        Ok(value)
    }

    /// The best trial so far, `None` if none completed.
    pub fn best(&self, study: &Study) -> Result<Option<Best>, String> {
        let Some(best) = study.best_trial().map_err(|e| e.to_string())? else {
            return Ok(None);
        };
        let toml = best
            .user_attrs
            .get("params")
            .and_then(Json::as_str)
            .ok_or("the best trial has no parameters attribute")?
            .to_string();
        let successes = (0..self.runs.len())
            .filter_map(|k| best.user_attrs.get(&format!("run{k}.success")))
            .map(|v| v.as_f64().unwrap_or(f64::NAN))
            .collect();
        Ok(Some(Best {
            number: best.number,
            value: best.value().unwrap_or(f64::NAN),
            toml,
            successes,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_knob_reads_back_what_it_wrote() {
        let mut p = BaselineParams::tuned();
        for knob in knobs() {
            let value = match knob.param.range {
                Range::Float { low, high, .. } => Value::Float(0.3 * low + 0.7 * high),
                Range::Int { low, high, .. } => Value::Int((low + high) / 2),
                Range::Names(c) => Value::Name(c[1]),
                _ => unreachable!("the space has no numeric choices"),
            };
            (knob.set)(&mut p, value);
            let back = (knob.get)(&p);
            match value {
                Value::Float(v) => assert!((back.float() - v).abs() < 1e-12, "{}", knob.param.name),
                _ => assert_eq!(back, value, "{}", knob.param.name),
            }
        }
        assert_eq!(fixed(&p).len(), space().len());
    }
}
