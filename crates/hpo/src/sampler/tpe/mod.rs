//! [`TpeSampler`]: the Tree-structured Parzen Estimator with Optuna's algorithm and defaults.
//!
//! After `n_startup_trials` finished (complete or pruned) trials sampled at random, each
//! suggestion splits the finished trials into the γ(n) best ("below": complete ones by value,
//! then pruned ones by how far they got and their last report) and the rest ("above"), fits a
//! [`ParzenEstimator`] to each with the trial weights, draws `n_ei_candidates` points from the
//! "below" density l and keeps the one maximising ln l(x) − ln g(x). With `multivariate`, all
//! parameters every finished trial has are drawn jointly from product kernels; with
//! `constant_liar`, running trials count as "above", so parallel workers avoid each other.
//!
//! The parts: `history` splits the trials and gathers their observations, `parzen` builds an
//! estimator's kernels, `density` evaluates their log-density (visiting only kernels that can
//! matter), [`truncnorm`] holds the normal distribution's functions. Across suggestions the
//! sampler keeps (`cache`) what only grows with the history: the finished trials' values by
//! parameter and the search space; and per trial the below/above split for that trial's next
//! parameters. Each of these is what the suggestion time at 1000 trials needs to stay within a
//! millisecond (`benches/tpe_suggest.rs`).

mod cache;
mod density;
mod history;
mod parzen;
pub mod truncnorm;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use serde_json::{Map, Value};

pub use history::split_trials;
pub use parzen::{Kernels, ParzenEstimator, ParzenOptions};

use super::stream::NumpyRandomState;
use super::{Context, RandomSampler, RandomStream, Sampler, SearchSpace, entropy_seed, rng_for};
use crate::distributions::Distribution;
use crate::error::Result;
use crate::frozen::{FrozenTrial, TrialState};
use cache::{HistoryCache, study_identity};
use history::observations;

/// Optuna's default γ: the best 10 % of finished trials, at most 25.
pub fn default_gamma(n: usize) -> usize {
    n.div_ceil(10).min(25)
}

/// hyperopt's γ: ⌈¼ √n⌉, at most 25.
pub fn hyperopt_gamma(n: usize) -> usize {
    ((0.25 * (n as f64).sqrt()).ceil() as usize).min(25)
}

/// Optuna's default trial weights: equal for fewer than 25 trials, otherwise a linear ramp from
/// 1/n for the oldest trials up to 1 for the newest 25.
pub fn default_weights(n: usize) -> Vec<f64> {
    if n < 25 {
        return vec![1.0; n];
    }
    let ramp = n - 25;
    let mut w: Vec<f64> = (0..ramp)
        .map(|i| {
            if ramp == 1 {
                1.0 / n as f64
            } else {
                1.0 / n as f64 + (1.0 - 1.0 / n as f64) * i as f64 / (ramp - 1) as f64
            }
        })
        .collect();
    w.extend(std::iter::repeat_n(1.0, 25));
    w
}

/// The options of [`TpeSampler`]; `Default` gives Optuna 5.1's defaults for one objective:
/// multivariate, with the constant liar (which only acts when trials run in parallel or
/// several workers share a study).
#[derive(Debug, Clone)]
pub struct TpeOptions {
    /// Kernel shapes: prior, prior weight, magic clip, endpoints.
    pub parzen: ParzenOptions,
    /// Random trials before TPE starts (Optuna: 10).
    pub n_startup_trials: usize,
    /// Candidates drawn from l(x) per suggestion (Optuna: 24).
    pub n_ei_candidates: usize,
    /// γ: how many of n finished trials form the "below" group.
    pub gamma: fn(usize) -> usize,
    /// Weights of the trials of a group, oldest first, given the group's size.
    pub weights: fn(usize) -> Vec<f64>,
    /// Seed of the random generator; `None` seeds from the clock.
    pub seed: Option<u64>,
    /// Sample the parameters every finished trial has jointly (Optuna's `multivariate`).
    pub multivariate: bool,
    /// Treat running trials as "above" (bad), for parallel workers (Optuna's `constant_liar`).
    pub constant_liar: bool,
    /// Where the random numbers come from; [`RandomStream::Numpy`] chooses the trials of
    /// Optuna's `TPESampler(seed=seed)` in a sequential study.
    pub stream: RandomStream,
}

impl Default for TpeOptions {
    fn default() -> Self {
        Self {
            parzen: ParzenOptions::default(),
            n_startup_trials: 10,
            n_ei_candidates: 24,
            gamma: default_gamma,
            weights: default_weights,
            seed: None,
            multivariate: true,
            constant_liar: true,
            stream: RandomStream::PerTrial,
        }
    }
}

/// The TPE sampler.
#[derive(Debug)]
pub struct TpeSampler {
    opts: TpeOptions,
    seed: u64,
    /// The NumPy generator of [`RandomStream::Numpy`] (Optuna's `TPESampler._rng`, seeded
    /// apart from the start-up sampler's with the same seed); `None` for per-trial generators.
    numpy: Option<Mutex<NumpyRandomState>>,
    random: RandomSampler,
    history: Mutex<HistoryCache>,
    split: Mutex<Option<KeptSplit>>,
}

/// A trial's split, kept for its next parameters (independent sampling splits the history once
/// per parameter, a tenth of a suggestion's time at 1000 trials).
#[derive(Debug)]
struct KeptSplit {
    key: SplitKey,
    /// The "below" and "above" trials' numbers.
    below: Vec<usize>,
    above: Vec<usize>,
}

/// What identifies the history a split was made of: trials only get added and finish, so the
/// study, the number of trials and of finished and running ones say that the states are the same.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SplitKey {
    study: (usize, usize),
    len: usize,
    finished: usize,
    running: usize,
    number: usize,
}

/// The system attribute prefix under which Optuna's TPE records relative samples.
pub const RELATIVE_PARAMS_KEY: &str = "tpe:relative_params";

impl TpeSampler {
    /// A sampler with the given options.
    pub fn new(opts: TpeOptions) -> Self {
        let seed = opts.seed.unwrap_or_else(entropy_seed);
        Self {
            numpy: NumpyRandomState::for_stream(opts.stream, seed),
            random: RandomSampler::with_stream(seed, opts.stream),
            opts,
            seed,
            history: Mutex::new(HistoryCache::default()),
            split: Mutex::new(None),
        }
    }

    /// A sampler with Optuna's defaults and a seed.
    pub fn seeded(seed: u64) -> Self {
        Self::new(TpeOptions {
            seed: Some(seed),
            ..TpeOptions::default()
        })
    }

    /// The options in use.
    pub fn options(&self) -> &TpeOptions {
        &self.opts
    }

    fn n_finished(ctx: &Context<'_>) -> usize {
        ctx.trials
            .iter()
            .filter(|t| matches!(t.state, TrialState::Complete | TrialState::Pruned))
            .count()
    }

    /// The "below" and "above" trials for sampling `trial`: the finished trials, and with the
    /// constant liar the other running ones. The split is kept for the trial's next parameters
    /// while the history stays the same.
    fn split<'a>(
        &self,
        ctx: &Context<'a>,
        trial: &FrozenTrial,
    ) -> (Vec<&'a FrozenTrial>, Vec<&'a FrozenTrial>) {
        let (mut finished, mut running) = (0, 0);
        // The kept split refers to trials by number, which is their index in a study's history.
        let mut by_index = true;
        for (i, t) in ctx.trials.iter().enumerate() {
            by_index &= t.number == i;
            match t.state {
                TrialState::Complete | TrialState::Pruned => finished += 1,
                TrialState::Running => running += 1,
                _ => {}
            }
        }
        let key = SplitKey {
            study: study_identity(ctx.trials),
            len: ctx.trials.len(),
            finished,
            running,
            number: trial.number,
        };
        let trial_of = |&number: &usize| ctx.trials[number].as_ref();
        let mut kept = self.split.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(k) = kept.as_ref()
            && k.key == key
            && by_index
        {
            return (
                k.below.iter().map(trial_of).collect(),
                k.above.iter().map(trial_of).collect(),
            );
        }
        let trials: Vec<&FrozenTrial> = ctx
            .trials
            .iter()
            .map(Arc::as_ref)
            .filter(|t| match t.state {
                TrialState::Complete | TrialState::Pruned => true,
                TrialState::Running => self.opts.constant_liar && t.number != trial.number,
                _ => false,
            })
            .collect();
        let (below, above) = split_trials(&trials, (self.opts.gamma)(finished), ctx.direction);
        let numbers = |v: &[&FrozenTrial]| v.iter().map(|t| t.number).collect();
        *kept = by_index.then(|| KeptSplit {
            key,
            below: numbers(&below),
            above: numbers(&above),
        });
        (below, above)
    }

    /// One TPE suggestion for `space`, jointly.
    fn sample(
        &self,
        ctx: &Context<'_>,
        trial: &FrozenTrial,
        space: &[(&str, &Distribution)],
        label: &str,
    ) -> BTreeMap<String, f64> {
        let (below, above) = self.split(ctx, trial);
        let dists: Vec<&Distribution> = space.iter().map(|(_, d)| *d).collect();
        let (below, above) = {
            let mut cache = self.history.lock().unwrap_or_else(|e| e.into_inner());
            let cache = cache.update(ctx.trials).then_some(&*cache);
            (
                observations(&below, space, cache),
                observations(&above, space, cache),
            )
        };
        let build = |obs: &[Vec<f64>]| {
            let w = (self.opts.weights)(obs.first().map_or(0, Vec::len));
            ParzenEstimator::new(obs, &dists, &w, &self.opts.parzen)
        };
        let (l, g) = (build(&below), build(&above));
        let n = self.opts.n_ei_candidates.max(1);
        let candidates = match &self.numpy {
            Some(numpy) => l.sample(&mut *numpy.lock().unwrap_or_else(|e| e.into_inner()), n),
            None => l.sample(&mut rng_for(self.seed, trial.number, label), n),
        };
        let (ll, lg) = (l.log_pdf(&candidates), g.log_pdf(&candidates));
        let mut best = 0;
        for i in 1..candidates.len() {
            if ll[i] - lg[i] > ll[best] - lg[best] {
                best = i;
            }
        }
        space
            .iter()
            .zip(&candidates[best])
            .map(|((name, _), &v)| ((*name).to_owned(), v))
            .collect()
    }
}

/// The parameters with one and the same distribution in every finished trial (Optuna's
/// `IntersectionSearchSpace` with pruned trials included), single-valued ones left out.
pub fn intersection_search_space(trials: &[Arc<FrozenTrial>]) -> SearchSpace {
    let mut space: Option<SearchSpace> = None;
    for t in trials
        .iter()
        .filter(|t| matches!(t.state, TrialState::Complete | TrialState::Pruned))
    {
        match &mut space {
            None => space = Some(t.distributions.clone()),
            Some(s) => s.retain(|k, d| t.distributions.get(k) == Some(d)),
        }
    }
    let mut space = space.unwrap_or_default();
    space.retain(|_, d| !d.single());
    space
}

impl Sampler for TpeSampler {
    fn infer_relative_search_space(&self, ctx: &Context<'_>, _trial: &FrozenTrial) -> SearchSpace {
        if !self.opts.multivariate {
            return SearchSpace::new();
        }
        let mut cache = self.history.lock().unwrap_or_else(|e| e.into_inner());
        if cache.update(ctx.trials) {
            cache.space()
        } else {
            intersection_search_space(ctx.trials)
        }
    }

    fn sample_relative(
        &self,
        ctx: &Context<'_>,
        trial: &FrozenTrial,
        space: &SearchSpace,
    ) -> Result<BTreeMap<String, f64>> {
        if space.is_empty() || Self::n_finished(ctx) < self.opts.n_startup_trials {
            return Ok(BTreeMap::new());
        }
        let space: Vec<(&str, &Distribution)> =
            space.iter().map(|(k, d)| (k.as_str(), d)).collect();
        Ok(self.sample(ctx, trial, &space, "tpe:relative"))
    }

    fn sample_independent(
        &self,
        ctx: &Context<'_>,
        trial: &FrozenTrial,
        name: &str,
        distribution: &Distribution,
    ) -> Result<f64> {
        if Self::n_finished(ctx) < self.opts.n_startup_trials {
            return Ok(self.random.draw(trial.number, name, distribution));
        }
        let space = [(name, distribution)];
        let label = format!("tpe:{name}");
        Ok(self.sample(ctx, trial, &space, &label)[name])
    }

    fn records_relative_params(&self) -> bool {
        self.opts.multivariate && self.opts.constant_liar
    }
}

/// The system attributes Optuna's TPE writes for a relative sample: its JSON (external values,
/// names sorted) cut into chunks of at most 2045 characters under `tpe:relative_params:N`.
pub fn relative_params_attrs(
    params: &BTreeMap<String, f64>,
    space: &SearchSpace,
) -> Map<String, Value> {
    let obj: Map<String, Value> = params
        .iter()
        .filter_map(|(k, &v)| Some((k.clone(), space.get(k)?.to_external(v).to_json())))
        .collect();
    let text = serde_json::to_string(&Value::Object(obj)).unwrap_or_default();
    let chars: Vec<char> = text.chars().collect();
    chars
        .chunks(2045)
        .enumerate()
        .map(|(i, c)| {
            (
                format!("{RELATIVE_PARAMS_KEY}:{i}"),
                Value::String(c.iter().collect()),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distributions::{FloatDistribution, IntDistribution};

    /// The search space keeps the parameters every finished trial has with one distribution:
    /// running and failed trials do not count, a changed range or a missing parameter in a
    /// complete or pruned trial drops the parameter, and single-valued ones are left out.
    #[test]
    fn the_search_space_is_the_intersection_over_finished_trials() {
        let float =
            |hi| Distribution::Float(FloatDistribution::new("x", 0.0, hi, false, None).unwrap());
        let int = |lo, hi| Distribution::Int(IntDistribution::new("n", lo, hi, false, 1).unwrap());
        let make = |i: usize, state: TrialState, dists: &[(&str, Distribution)]| {
            let mut t = FrozenTrial::new(i, i, state);
            for (k, d) in dists {
                t.distributions.insert((*k).to_owned(), d.clone());
                t.params.insert((*k).to_owned(), 1.0);
            }
            Arc::new(t)
        };
        let names = |trials: &[Arc<FrozenTrial>]| -> Vec<String> {
            intersection_search_space(trials).into_keys().collect()
        };
        let all = [
            ("x", float(1.0)),
            ("n", int(1, 9)),
            ("one", int(3, 3)),
            ("y", float(2.0)),
        ];
        let mut trials = vec![
            make(0, TrialState::Complete, &all),
            make(1, TrialState::Running, &all[..1]),
            make(2, TrialState::Fail, &[("x", float(5.0))]),
            make(3, TrialState::Pruned, &all),
        ];
        assert_eq!(names(&trials), ["n", "x", "y"]);
        trials.push(make(
            4,
            TrialState::Complete,
            &[("x", float(1.0)), ("n", int(1, 9))],
        ));
        assert_eq!(names(&trials), ["n", "x"]);
        trials.push(make(
            5,
            TrialState::Pruned,
            &[("x", float(1.0)), ("n", int(1, 8))],
        ));
        assert_eq!(names(&trials), ["x"]);
        assert!(names(&trials[1..3]).is_empty());
    }
}
