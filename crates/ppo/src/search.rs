//! rl-baselines3-zoo's PPO search space (spec §6, thesis §5.6) as data: the table of
//! parameters and ranges ([`RL_ZOO_SPACE`], printed in the docs with `hpo::space::markdown`)
//! and how a trial's values become a [`PpoConfig`]; [`Search`] runs the thesis' search.

use crate::callbacks::{EvalCallback, EvalSchedule, Evaluator, StopFlag};
use crate::config::{PpoConfig, Schedule};
use crate::distribution::DistributionKind;
use crate::learn::{Control, LearnError};
use crate::policy::Activation;
use crate::trainer::{TrainError, Trainer};
use env::EnvConfig;
use hpo::{
    Direction, FrozenTrial, MedianPruner, Param, Range, Storage, Study, TpeOptions, TpeSampler,
    Trial, TrialError, TrialState,
};
use std::cell::Cell;
use std::sync::Arc;
use std::time::Duration;

/// The parameters rl-zoo samples for PPO, in its order. Powers of two are sampled as their
/// exponent; γ and λ as 1 − value, log-uniform.
pub const RL_ZOO_SPACE: [Param; 12] = [
    Param::int("batch_size_pow", 2, 10),
    Param::int("n_steps_pow", 5, 12),
    Param::float_log("one_minus_gamma", 1e-4, 0.03),
    Param::float_log("one_minus_gae_lambda", 1e-4, 0.1),
    Param::float_log("learning_rate", 1e-5, 2e-3),
    Param::float_log("ent_coef", 1e-8, 0.1),
    Param {
        name: "clip_range",
        range: Range::Floats(&[0.1, 0.2, 0.3, 0.4]),
    },
    Param {
        name: "n_epochs",
        range: Range::Ints(&[1, 5, 10, 20]),
    },
    Param::float("max_grad_norm", 0.3, 2.0),
    Param::names("net_arch", &["small", "medium"]),
    Param::names("activation_fn", &["tanh", "relu"]),
    Param::names("distribution", &["beta", "gaussian"]),
];

/// A trial's configuration: `base` with every parameter of the space sampled. The smallest
/// minibatch is `2^min_batch_pow` (rl-zoo: 2^2); a minibatch larger than the rollout becomes
/// the whole rollout (recorded in the trial's `batch_size_clamped_to`), and the resolved
/// configuration is recorded as the trial's `config` attribute.
pub fn sample(trial: &mut Trial, base: &PpoConfig, min_batch_pow: i64) -> hpo::Result<PpoConfig> {
    let mut space = RL_ZOO_SPACE;
    space[0].range = Range::Int {
        low: min_batch_pow,
        high: 10,
        log: false,
    };
    let mut v = Vec::with_capacity(space.len());
    for p in &space {
        v.push(p.suggest(trial)?);
    }
    let mut c = base.clone();
    c.batch_size = 1 << v[0].int();
    c.n_steps = 1 << v[1].int();
    c.gamma = 1.0 - v[2].float();
    c.gae_lambda = 1.0 - v[3].float();
    c.learning_rate = Schedule::Constant(v[4].float());
    c.ent_coef = v[5].float();
    c.clip_range = Schedule::Constant(v[6].float());
    c.n_epochs = v[7].int() as usize;
    c.max_grad_norm = v[8].float();
    c.net_arch = if v[9].name() == "small" {
        vec![64, 64]
    } else {
        vec![256, 256]
    };
    c.activation_fn = if v[10].name() == "tanh" {
        Activation::Tanh
    } else {
        Activation::Relu
    };
    c.distribution = if v[11].name() == "beta" {
        DistributionKind::Beta
    } else {
        DistributionKind::Gaussian
    };
    if c.batch_size > c.rollout_size() {
        c.batch_size = c.rollout_size();
        trial.set_user_attr("batch_size_clamped_to", serde_json::json!(c.batch_size))?;
    }
    let json = serde_json::to_value(&c).expect("a configuration always serialises");
    trial.set_user_attr("config", json)?;
    Ok(c)
}

/// A search over [`RL_ZOO_SPACE`] as the thesis ran it with rl-zoo and Optuna (§5.6,
/// spec §6): every trial trains `budget` steps of `env` from `base` with a sampled
/// configuration and reports `evals` evenly spaced evaluations of `eval_episodes`
/// deterministic episodes; the last evaluation's mean return is the trial's value.
#[derive(Clone, Debug)]
pub struct Search {
    /// The environment every trial trains and evaluates in.
    pub env: EnvConfig,
    /// The configuration the sampled parameters replace parts of.
    pub base: PpoConfig,
    /// Environment steps per trial.
    pub budget: u64,
    /// Evaluations per trial, reported for pruning.
    pub evals: usize,
    /// Episodes per evaluation.
    pub eval_episodes: usize,
    /// Seed of the sampler; trial `k` trains with seed `seed + k`.
    pub seed: u64,
    /// The smallest minibatch is `2^min_batch_pow` (rl-zoo: 2).
    pub min_batch_pow: i64,
}

impl Search {
    /// The thesis' search on footstep2d with `choice`'s obstacles and noise from the tuned
    /// defaults: `budget` steps and `evals` evaluations of `eval_episodes` episodes per trial,
    /// minibatches from `min_batch_size` up. Refuses another environment (the thesis tuned in
    /// 2D, §5.6), a zero count, or a smallest minibatch that is not a power of two from 4 to
    /// 1024, naming the option.
    pub fn new(
        choice: crate::defaults::EnvChoice,
        (budget, evals, eval_episodes): (u64, usize, usize),
        min_batch_size: usize,
        seed: u64,
    ) -> Result<Search, String> {
        if let Some(name) = choice.name.filter(|n| *n != env::EnvName::Footstep2d) {
            return Err(format!(
                "env {name}: the search runs on footstep2d (the thesis tuned in 2D, §5.6)"
            ));
        }
        if budget == 0 || evals == 0 || eval_episodes == 0 {
            return Err("budget, evals and eval episodes must all be at least 1".into());
        }
        if !min_batch_size.is_power_of_two() || !(4..=1024).contains(&min_batch_size) {
            return Err(format!(
                "min batch size {min_batch_size}: must be a power of two from 4 to 1024"
            ));
        }
        let (mut base, env) = crate::defaults::resolve(choice, None)?;
        base.n_timesteps = budget;
        Ok(Search {
            env,
            base,
            budget,
            evals,
            eval_episodes,
            seed,
            min_batch_pow: i64::from(min_batch_size.trailing_zeros()),
        })
    }

    /// rl-zoo's study in `storage`: TPE with 10 start-up trials, multivariate, seeded; the
    /// median pruner with 10 start-up trials and a third of the evaluations as warm-up;
    /// maximising, resumed if the storage already holds `name`; running trials beat every
    /// minute, and one silent for two minutes (its worker killed, on any host) is failed.
    ///
    /// Workers sharing the storage all use `seed`: the sampler's random decisions are keyed by
    /// trial number, which the storage hands out once, so workers never repeat each other's
    /// draws, and the start-up trials are those a single process would run. The constant liar
    /// keeps their TPE suggestions apart.
    pub fn study(&self, name: &str, storage: Arc<dyn Storage>) -> hpo::Result<Study> {
        let sampler = TpeSampler::new(TpeOptions {
            n_startup_trials: 10,
            multivariate: true,
            constant_liar: true,
            seed: Some(self.seed),
            ..TpeOptions::default()
        });
        let pruner = MedianPruner {
            n_startup_trials: 10,
            n_warmup_steps: (self.evals / 3) as i64,
            ..MedianPruner::default()
        };
        Study::builder()
            .name(name.to_string())
            .direction(Direction::Maximize)
            .shared_storage(storage)
            .sampler(sampler)
            .pruner(pruner)
            // Optuna's common settings: a beat a minute, failed after two silent minutes.
            .heartbeat(Duration::from_secs(60), Duration::from_secs(120))
            .load_if_exists(true)
            .build()
    }

    /// Runs one trial: samples a configuration, trains it with its evaluations reported to
    /// `trial`; pruned when the pruner says so or training diverges (spec §6). A raised
    /// `stop` (Ctrl-C) ends the training after its iteration and fails the trial, as Optuna
    /// fails a trial interrupted by the keyboard.
    pub fn trial(&self, trial: &mut Trial, stop: &StopFlag) -> Result<f64, TrialError> {
        let config = sample(trial, &self.base, self.min_batch_pow)?;
        let seed = self.seed.wrapping_add(trial.number() as u64);
        let env = self.env;
        let envs = env.build_many(config.n_envs).map_err(TrialError::failed)?;
        let mut trainer = Trainer::new(config, envs, seed).map_err(TrialError::failed)?;
        let pruned = Cell::new(false);
        let judged = env.judged();
        let evaluator = Evaluator::new(move || judged.build(), self.eval_episodes, self.seed);
        let mut eval = EvalCallback::new(evaluator, EvalSchedule::evenly(self.budget, self.evals))
            .on_result(|r| {
                let prune = trial
                    .report(r.mean_return, r.index as i64)
                    .and_then(|()| trial.should_prune())
                    .map_err(|e| LearnError::callback("trial", e))?;
                pruned.set(prune);
                Ok(if prune {
                    Control::Stop
                } else {
                    Control::Continue
                })
            });
        let mut stop = stop.clone();
        match crate::learn(&mut trainer, self.budget, &mut [&mut eval, &mut stop]) {
            Ok(learned) if learned.stop == crate::Stop::Requested && stop.raised() => {
                Err(TrialError::failed("interrupted"))
            }
            Err(LearnError::Train(TrainError::NonFinite { .. })) => Err(TrialError::Pruned),
            Err(e) => Err(TrialError::failed(e)),
            Ok(_) if pruned.get() => Err(TrialError::Pruned),
            Ok(_) => eval
                .last()
                .map(|r| r.mean_return)
                .ok_or_else(|| TrialError::failed("no evaluation ran")),
        }
    }

    /// The best trial of `study` and its configuration (recorded by [`sample`]), with the
    /// environment's tuned training length in place of the search's budget; `None` if no
    /// trial with a configuration completed. Trials without one (added by Optuna from Python,
    /// say) are passed over: their parameters alone do not say how they trained.
    pub fn best(&self, study: &Study) -> Result<Option<(Arc<FrozenTrial>, PpoConfig)>, String> {
        let trials = study.trials().map_err(|e| e.to_string())?;
        let best = trials
            .iter()
            .filter(|t| t.state == TrialState::Complete && t.user_attrs.contains_key("config"))
            .filter_map(|t| Some((t.value()?, t)))
            .max_by(|a, b| a.0.total_cmp(&b.0));
        let Some((_, best)) = best else {
            return Ok(None);
        };
        let json = best.user_attrs["config"].clone();
        let mut config: PpoConfig = serde_json::from_value(json)
            .map_err(|e| format!("the best trial's configuration attribute: {e}"))?;
        config.n_timesteps = crate::defaults::tuned(&self.env).n_timesteps;
        Ok(Some((best.clone(), config)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hpo::storage::{InMemoryStorage, JournalOp, TrialTemplate};

    /// A trial another tool added (no configuration attribute) is passed over even when its
    /// value is higher: the best is the best trial this search trained.
    #[test]
    fn the_best_is_the_best_trial_with_a_configuration() {
        let search = Search::new(Default::default(), (1000, 1, 1), 64, 0).unwrap();
        let study = search.study("s", Arc::new(InMemoryStorage::new())).unwrap();
        let storage = study.storage();
        for (value, config) in [(1.0, true), (3.0, true), (9.0, false), (2.0, true)] {
            let mut user_attrs = serde_json::Map::new();
            if config {
                let mut c = search.base.clone();
                c.gamma = value / 10.0;
                user_attrs.insert("config".into(), serde_json::to_value(c).unwrap());
            }
            let template = TrialTemplate {
                state: TrialState::Complete,
                values: Some(vec![value]),
                params: Default::default(),
                distributions: Default::default(),
                intermediate_values: Default::default(),
                user_attrs,
                system_attrs: Default::default(),
                datetime_complete: None,
            };
            storage
                .commit(JournalOp::CreateTrial {
                    study_id: study.study_id(),
                    datetime_start: None,
                    template: Some(Box::new(template)),
                    limit: None,
                })
                .unwrap();
        }
        let (best, config) = search.best(&study).unwrap().unwrap();
        assert_eq!((best.number, config.gamma), (1, 0.3));
        let tuned = crate::defaults::tuned(&search.env).n_timesteps;
        assert_eq!(config.n_timesteps, tuned);
    }
}
