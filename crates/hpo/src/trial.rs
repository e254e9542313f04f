//! [`Trial`]: what the objective sees of one evaluation — suggestions, reports, pruning.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde_json::{Map, Value};

use crate::distributions::{
    CategoricalDistribution, Choice, Distribution, FloatDistribution, IntDistribution, ParamValue,
};
use crate::error::{Error, Result};
use crate::frozen::FrozenTrial;
use crate::sampler::{Context, SearchSpace};
use crate::storage::JournalOp;
use crate::study::Study;

/// Why an objective did not return a value.
#[derive(Debug, Clone, PartialEq)]
pub enum TrialError {
    /// The trial was pruned (see [`Trial::should_prune`]).
    Pruned,
    /// The evaluation failed; the message is kept as the trial's `fail_reason`.
    Failed(String),
}

impl TrialError {
    /// A failure with the given message.
    pub fn failed(message: impl std::fmt::Display) -> Self {
        TrialError::Failed(message.to_string())
    }
}

impl std::fmt::Display for TrialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TrialError::Pruned => write!(f, "trial pruned"),
            TrialError::Failed(m) => write!(f, "trial failed: {m}"),
        }
    }
}

/// Any error (this crate's included) fails the trial, so `?` works inside objectives.
impl<E: std::error::Error> From<E> for TrialError {
    fn from(e: E) -> Self {
        TrialError::Failed(e.to_string())
    }
}

/// A running trial of a [`Study`].
pub struct Trial {
    study: Study,
    trial_id: usize,
    number: usize,
    relative_space: SearchSpace,
    relative_params: BTreeMap<String, f64>,
    fixed_params: Map<String, Value>,
}

impl std::fmt::Debug for Trial {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Trial")
            .field("study", &self.study.name())
            .field("number", &self.number)
            .field("trial_id", &self.trial_id)
            .finish()
    }
}

impl Trial {
    pub(crate) fn new(
        study: Study,
        trial_id: usize,
        number: usize,
        relative_space: SearchSpace,
        relative_params: BTreeMap<String, f64>,
        fixed_params: Map<String, Value>,
    ) -> Self {
        Self {
            study,
            trial_id,
            number,
            relative_space,
            relative_params,
            fixed_params,
        }
    }

    /// The trial's number within its study.
    pub fn number(&self) -> usize {
        self.number
    }

    /// The storage-wide trial id.
    pub fn trial_id(&self) -> usize {
        self.trial_id
    }

    /// The study this trial belongs to.
    pub fn study(&self) -> &Study {
        &self.study
    }

    /// The trial as the storage holds it now.
    pub fn frozen(&self) -> Result<Arc<FrozenTrial>> {
        self.study.storage().trial(self.trial_id)
    }

    /// Suggests a value for parameter `name` from `distribution`. Asking again for the same
    /// name returns the same value; an enqueued (fixed) value is used if it fits.
    pub fn suggest(&mut self, name: &str, distribution: Distribution) -> Result<ParamValue> {
        let storage = self.study.storage();
        let trials = storage.trials(self.study.study_id())?;
        let me = trials
            .get(self.number)
            .cloned()
            .ok_or(Error::TrialNotFound(self.trial_id))?;
        if let (Some(old), Some(&value)) = (me.distributions.get(name), me.params.get(name)) {
            if !old.compatible(&distribution) {
                return Err(Error::IncompatibleDistribution {
                    param: name.to_owned(),
                    old: old.to_optuna_json(),
                    new: distribution.to_optuna_json(),
                });
            }
            return Ok(old.to_external(value));
        }
        let internal = if let Some(v) = self.fixed_params.get(name) {
            fixed_internal(name, &distribution, v)?
        } else if distribution.single() {
            // One value only: no sampler is asked (as in Optuna), so none sees a zero width.
            distribution.single_internal()
        } else if let Some(&v) = self
            .relative_params
            .get(name)
            .filter(|_| self.relative_space.get(name) == Some(&distribution))
        {
            v
        } else {
            let ctx = Context {
                direction: self.study.direction(),
                trials: &trials,
            };
            self.study
                .sampler()
                .sample_independent(&ctx, &me, name, &distribution)?
        };
        storage.commit(JournalOp::SetParam {
            trial_id: self.trial_id,
            name: name.to_owned(),
            internal,
            distribution: distribution.clone(),
        })?;
        Ok(distribution.to_external(internal))
    }

    /// A float on [low, high].
    pub fn suggest_float(&mut self, name: &str, low: f64, high: f64) -> Result<f64> {
        self.float(name, FloatDistribution::new(name, low, high, false, None)?)
    }

    /// A float on [low, high], log-uniform.
    pub fn suggest_float_log(&mut self, name: &str, low: f64, high: f64) -> Result<f64> {
        self.float(name, FloatDistribution::new(name, low, high, true, None)?)
    }

    /// A float on the grid low, low + step, … ≤ high.
    pub fn suggest_float_step(
        &mut self,
        name: &str,
        low: f64,
        high: f64,
        step: f64,
    ) -> Result<f64> {
        self.float(
            name,
            FloatDistribution::new(name, low, high, false, Some(step))?,
        )
    }

    fn float(&mut self, name: &str, d: FloatDistribution) -> Result<f64> {
        let v = self.suggest(name, Distribution::Float(d))?;
        Ok(v.as_f64().unwrap_or(f64::NAN))
    }

    /// An integer on [low, high].
    pub fn suggest_int(&mut self, name: &str, low: i64, high: i64) -> Result<i64> {
        self.int(name, IntDistribution::new(name, low, high, false, 1)?)
    }

    /// An integer on [low, high], log-uniform.
    pub fn suggest_int_log(&mut self, name: &str, low: i64, high: i64) -> Result<i64> {
        self.int(name, IntDistribution::new(name, low, high, true, 1)?)
    }

    /// An integer on the grid low, low + step, … ≤ high.
    pub fn suggest_int_step(&mut self, name: &str, low: i64, high: i64, step: i64) -> Result<i64> {
        self.int(name, IntDistribution::new(name, low, high, false, step)?)
    }

    fn int(&mut self, name: &str, d: IntDistribution) -> Result<i64> {
        match self.suggest(name, Distribution::Int(d))? {
            ParamValue::Int(v) => Ok(v),
            other => Err(Error::InvalidValue(format!(
                "parameter `{name}`: {other} is not an integer"
            ))),
        }
    }

    /// One of `choices` (strings, numbers, booleans — anything convertible to a [`Choice`]).
    pub fn suggest_categorical<T: Clone + Into<Choice>>(
        &mut self,
        name: &str,
        choices: &[T],
    ) -> Result<T> {
        let as_choices: Vec<Choice> = choices.iter().cloned().map(Into::into).collect();
        let d = CategoricalDistribution::new(name, as_choices.clone())?;
        let picked = self.suggest(name, Distribution::Categorical(d))?;
        let ParamValue::Choice(c) = picked else {
            return Err(Error::InvalidValue(format!(
                "parameter `{name}` is not categorical"
            )));
        };
        let i = as_choices.iter().position(|x| *x == c).unwrap_or(0);
        Ok(choices[i].clone())
    }

    /// Reports an intermediate objective value at `step` (≥ 0), for the pruner. A second
    /// report at the same step is ignored, as in Optuna.
    pub fn report(&mut self, value: f64, step: i64) -> Result<()> {
        if step < 0 {
            return Err(Error::InvalidValue(format!(
                "report step must be >= 0, got {step}"
            )));
        }
        if self.frozen()?.intermediate_values.contains_key(&step) {
            return Ok(());
        }
        self.study.storage().commit(JournalOp::SetIntermediate {
            trial_id: self.trial_id,
            step,
            value,
        })?;
        Ok(())
    }

    /// Whether the study's pruner says to stop this trial now (then return
    /// `Err(TrialError::Pruned)` from the objective).
    pub fn should_prune(&self) -> Result<bool> {
        let trials = self.study.storage().trials(self.study.study_id())?;
        let me = trials
            .get(self.number)
            .cloned()
            .ok_or(Error::TrialNotFound(self.trial_id))?;
        Ok(self
            .study
            .pruner()
            .prune(self.study.direction(), &trials, &me))
    }

    /// Sets a user attribute of the trial.
    pub fn set_user_attr(&mut self, key: &str, value: Value) -> Result<()> {
        self.study.storage().commit(JournalOp::SetTrialUserAttr {
            trial_id: self.trial_id,
            key: key.to_owned(),
            value,
        })?;
        Ok(())
    }

    /// The parameters suggested so far, as the objective saw them.
    pub fn params(&self) -> Result<BTreeMap<String, ParamValue>> {
        let t = self.frozen()?;
        Ok(t.params
            .keys()
            .filter_map(|k| Some((k.clone(), t.param(k)?)))
            .collect())
    }
}

/// The internal value of an enqueued (fixed) parameter.
fn fixed_internal(name: &str, d: &Distribution, v: &Value) -> Result<f64> {
    let value = match d {
        Distribution::Float(_) => v.as_f64().map(ParamValue::Float),
        Distribution::Int(_) => v
            .as_i64()
            .or_else(|| v.as_f64().filter(|x| x.fract() == 0.0).map(|x| x as i64))
            .map(ParamValue::Int),
        Distribution::Categorical(_) => serde_json::from_value::<Choice>(v.clone())
            .ok()
            .map(ParamValue::Choice),
    };
    let value = value.ok_or_else(|| {
        Error::InvalidValue(format!(
            "enqueued parameter `{name}` = {v} has the wrong type"
        ))
    })?;
    d.to_internal(&value).map_err(|_| {
        Error::InvalidValue(format!(
            "enqueued parameter `{name}` = {v} lies outside {}",
            d.to_optuna_json()
        ))
    })
}
