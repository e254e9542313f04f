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
//! The parts: `parzen` builds an estimator's kernels, `density` evaluates its log-density
//! (visiting only kernels that can matter), `fastmath` holds the vectorisable exp and ln it
//! uses, [`truncnorm`] the normal distribution's functions. Across suggestions the sampler
//! keeps what only grows with the history: the search space, and the finished trials' values
//! by parameter, also sorted by value (so estimators need not sort); per trial it keeps the
//! below/above split for that trial's parameters.

mod density;
mod fastmath;
mod parzen;
pub mod truncnorm;

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

use serde_json::{Map, Value};

pub use parzen::{Kernels, ParzenEstimator, ParzenOptions};

use super::{Context, RandomSampler, Sampler, SearchSpace, entropy_seed, rng_for};
use crate::distributions::{Choice, Distribution, ParamValue};
use crate::error::Result;
use crate::frozen::{Direction, FrozenTrial, TrialState};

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

/// The options of [`TpeSampler`]; `Default` gives Optuna's defaults.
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
            multivariate: false,
            constant_liar: false,
        }
    }
}

/// The TPE sampler.
#[derive(Debug)]
pub struct TpeSampler {
    opts: TpeOptions,
    seed: u64,
    random: RandomSampler,
    space_cache: Mutex<SpaceCache>,
    value_cache: Mutex<ValueCache>,
    split_cache: Mutex<Option<CachedSplit>>,
}

/// A split kept by [`TpeSampler::split`].
#[derive(Debug)]
struct CachedSplit {
    key: SplitKey,
    /// The "below" and "above" trials as (number, finished).
    below: Vec<(usize, bool)>,
    above: Vec<(usize, bool)>,
}

/// A trial of a "below" or "above" group: its number and whether it was finished (complete or
/// pruned) in the history split, so that gathering observations from the value cache need not
/// read the trial itself (a scattered record per trial, read for every parameter).
#[derive(Debug, Clone, Copy)]
struct Member<'a> {
    number: usize,
    finished: bool,
    trial: &'a FrozenTrial,
}

impl<'a> Member<'a> {
    fn of(trial: &'a FrozenTrial) -> Self {
        Self {
            number: trial.number,
            finished: matches!(trial.state, TrialState::Complete | TrialState::Pruned),
            trial,
        }
    }
}

/// What identifies a history for [`TpeSampler::split`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct SplitKey {
    study: (usize, usize),
    len: usize,
    finished: usize,
    running: usize,
    number: usize,
}

/// The intersection search space so far, and where to resume scanning: the first trial that
/// was not finished at the last scan (Optuna's `IntersectionSearchSpace` keeps a cursor too).
/// Intersecting a trial twice changes nothing, so rescanning from the cursor is exact.
#[derive(Debug, Default)]
struct SpaceCache {
    /// The study's identity and the id of the trial before the cursor, to notice a different
    /// history.
    anchor: Anchor,
    cursor: usize,
    space: Option<SearchSpace>,
}

/// Where a cache of a history stands: the study's identity and the id of the trial before the
/// cursor (`None` for an empty history), to notice a different history.
type Anchor = Option<((usize, usize), Option<usize>)>;

/// The anchor of `trials` at `cursor`.
fn anchor_at(trials: &[Arc<FrozenTrial>], cursor: usize) -> Anchor {
    trials.first()?;
    let before = cursor.checked_sub(1).and_then(|i| trials.get(i));
    Some((study_identity(trials), before.map(|t| t.trial_id)))
}

/// The parameter values of the finished trials, by name and trial number, kept incrementally
/// with a cursor as [`SpaceCache`] is: a finished trial's parameters never change, so each
/// trial is read once, walking its parameters in order, instead of every suggestion looking
/// up every trial's parameter by name (those string comparisons were a large part of a
/// suggestion's time with a long history).
#[derive(Debug, Default)]
struct ValueCache {
    anchor: Anchor,
    cursor: usize,
    /// The length of the longest history read: parallel workers hand in snapshots of
    /// different lengths, and a shorter one must not cut the columns.
    len: usize,
    /// The parameter names met so far.
    names: Vec<String>,
    /// `columns[j][i]`: trial i's value of `names[j]`, if trial i was finished when read and
    /// has that parameter.
    columns: Vec<Vec<Option<f64>>>,
    /// `sorted[j]`: the trials with a value in column j, by value (`total_cmp`), equal values
    /// by trial number; so that estimators need not sort their centres every suggestion.
    sorted: Vec<Vec<u32>>,
}

impl ValueCache {
    /// Reads the trials finished since the last call; false (and nothing kept) if the trials
    /// are not indexed by number, which the columns rely on.
    fn update(&mut self, trials: &[Arc<FrozenTrial>]) -> bool {
        if self.cursor > trials.len() || self.anchor != anchor_at(trials, self.cursor) {
            *self = Self::default();
        }
        if trials.len() > self.len {
            self.len = trials.len();
            for column in &mut self.columns {
                column.resize(self.len, None);
            }
        }
        let mut next_cursor = trials.len();
        // The columns of the previous trial's parameters, in their (sorted) order: most trials
        // have the same ones.
        let mut layout: Vec<usize> = Vec::new();
        // Values read for the first time, as (column, trial).
        let mut fresh: Vec<(usize, u32)> = Vec::new();
        for (i, t) in trials.iter().enumerate().skip(self.cursor) {
            if t.number != i {
                *self = Self::default();
                return false;
            }
            match t.state {
                TrialState::Complete | TrialState::Pruned => {
                    let same = t.params.len() == layout.len()
                        && t.params
                            .keys()
                            .zip(&layout)
                            .all(|(k, &j)| *k == self.names[j]);
                    if !same {
                        layout = t.params.keys().map(|k| self.column_of(k)).collect();
                    }
                    for (&v, &j) in t.params.values().zip(&layout) {
                        if self.columns[j][i].replace(v).is_none() {
                            fresh.push((j, i as u32));
                        }
                    }
                }
                TrialState::Running | TrialState::Waiting => next_cursor = next_cursor.min(i),
                TrialState::Fail => {}
            }
        }
        self.cursor = next_cursor;
        self.anchor = anchor_at(trials, next_cursor);
        self.sort_in(&mut fresh);
        true
    }

    /// Adds trials read for the first time (`fresh`, as (column, trial)) to the sorted lists:
    /// one at a time by binary search where they are few against the list, else appended and
    /// the list sorted again.
    fn sort_in(&mut self, fresh: &mut [(usize, u32)]) {
        fresh.sort_unstable();
        for run in fresh.chunk_by(|a, b| a.0 == b.0) {
            let j = run[0].0;
            let column = &self.columns[j];
            let key = |i: u32| (column[i as usize].map(order_key), i);
            let sorted = &mut self.sorted[j];
            if run.len() * 16 < sorted.len() {
                for &(_, i) in run {
                    let at = sorted.partition_point(|&k| key(k) < key(i));
                    sorted.insert(at, i);
                }
            } else {
                sorted.extend(run.iter().map(|&(_, i)| i));
                sorted.sort_unstable_by_key(|&i| key(i));
            }
        }
    }

    /// The index of the column of `name`, added if new.
    fn column_of(&mut self, name: &str) -> usize {
        match self.names.iter().position(|n| n == name) {
            Some(j) => j,
            None => {
                self.names.push(name.to_owned());
                self.columns.push(vec![None; self.len]);
                self.sorted.push(Vec::new());
                self.names.len() - 1
            }
        }
    }

    /// The column of `name`: per trial number, its value.
    fn column(&self, name: &str) -> Option<&[Option<f64>]> {
        let j = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[j])
    }

    /// For a group of finished trials (their numbers, in the order of their observations) and
    /// each parameter of `space`, the order of their values that [`ParzenEstimator`] would
    /// find by sorting: the parameter's sorted list with the group's trials kept. (A log
    /// transform keeps that order, except where it makes distinct values equal; the estimator
    /// checks.)
    fn order_hints(
        &self,
        numbers: &[usize],
        space: &[(&str, &Distribution)],
    ) -> Vec<Option<Vec<usize>>> {
        let mut position = vec![u32::MAX; self.len];
        for (k, &i) in numbers.iter().enumerate() {
            if let Some(p) = position.get_mut(i) {
                *p = k as u32;
            }
        }
        space
            .iter()
            .map(|(name, _)| {
                let j = self.names.iter().position(|n| n == name)?;
                Some(
                    self.sorted[j]
                        .iter()
                        .filter_map(|&i| match position[i as usize] {
                            u32::MAX => None,
                            k => Some(k as usize),
                        })
                        .collect(),
                )
            })
            .collect()
    }
}

/// The unsigned integer whose order is `f64::total_cmp`'s.
fn order_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 1 { !b } else { b | 1 << 63 }
}

/// The system attribute prefix under which Optuna's TPE records relative samples.
pub const RELATIVE_PARAMS_KEY: &str = "tpe:relative_params";

impl TpeSampler {
    /// A sampler with the given options.
    pub fn new(opts: TpeOptions) -> Self {
        let seed = opts.seed.unwrap_or_else(entropy_seed);
        Self {
            opts,
            seed,
            random: RandomSampler::new(seed),
            space_cache: Mutex::new(SpaceCache::default()),
            value_cache: Mutex::new(ValueCache::default()),
            split_cache: Mutex::new(None),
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

    /// The "below" and "above" trials for sampling `trial`; the split is kept for the trial's
    /// next parameters while the history stays the same (trials only get added and finish, so
    /// the counts below identify it).
    fn split<'a>(
        &self,
        ctx: &Context<'a>,
        trial: &FrozenTrial,
    ) -> (Vec<Member<'a>>, Vec<Member<'a>>) {
        let (mut finished, mut running) = (0, 0);
        // The cache refers to trials by number, which is their index in a study's history.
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
        let mut cache = self.split_cache.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(c) = cache.as_ref()
            && c.key == key
            && by_index
        {
            // The same key means the same states: trials only get added and finish.
            return (self.members(ctx, &c.below), self.members(ctx, &c.above));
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
        let members = |v: &[&'a FrozenTrial]| v.iter().map(|t| Member::of(t)).collect::<Vec<_>>();
        let (below, above) = (members(&below), members(&above));
        let kept = |v: &[Member]| v.iter().map(|m| (m.number, m.finished)).collect();
        *cache = by_index.then(|| CachedSplit {
            key,
            below: kept(&below),
            above: kept(&above),
        });
        (below, above)
    }

    /// The members of a cached group, in the history `ctx`.
    fn members<'a>(&self, ctx: &Context<'a>, kept: &[(usize, bool)]) -> Vec<Member<'a>> {
        kept.iter()
            .filter_map(|&(number, finished)| {
                let trial = ctx.trials.get(number).map(Arc::as_ref)?;
                Some(Member {
                    number,
                    finished,
                    trial,
                })
            })
            .collect()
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
            let mut values = self.value_cache.lock().unwrap_or_else(|e| e.into_inner());
            let values = values.update(ctx.trials).then_some(&*values);
            let gather = |group: &[Member]| {
                let (obs, numbers) = observations(group, space, values);
                // Orders from the cache, when every observation came from it.
                let hints = match (values, numbers) {
                    (Some(v), Some(numbers)) => v.order_hints(&numbers, space),
                    _ => Vec::new(),
                };
                (obs, hints)
            };
            (gather(&below), gather(&above))
        };
        let build = |(obs, hints): (Vec<Vec<f64>>, Vec<Option<Vec<usize>>>)| {
            let w = (self.opts.weights)(obs.first().map_or(0, Vec::len));
            ParzenEstimator::with_order_hints(&obs, &dists, &w, &self.opts.parzen, hints)
        };
        let (l, g) = (build(below), build(above));
        let mut rng = rng_for(self.seed, trial.number, label);
        let candidates = l.sample(&mut rng, self.opts.n_ei_candidates.max(1));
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

/// Tells one study's history from another's for the caches, even with equal trial ids (two
/// in-memory storages): the first trial's id and the address of its record, which the storage
/// shares with every snapshot and never changes once the trial has finished.
fn study_identity(trials: &[Arc<FrozenTrial>]) -> (usize, usize) {
    trials
        .first()
        .map_or((0, 0), |t| (t.trial_id, Arc::as_ptr(t) as usize))
}

/// The relative sample a running trial recorded (`tpe:relative_params:N`), in internal values.
fn recorded_relative_params(
    t: &FrozenTrial,
    space: &[(&str, &Distribution)],
) -> BTreeMap<String, f64> {
    let mut chunks: Vec<(usize, &str)> = t
        .system_attrs
        .iter()
        .filter_map(|(k, v)| {
            let i = k
                .strip_prefix(RELATIVE_PARAMS_KEY)?
                .strip_prefix(':')?
                .parse()
                .ok()?;
            Some((i, v.as_str()?))
        })
        .collect();
    let mut params = BTreeMap::new();
    if chunks.is_empty() {
        return params;
    }
    chunks.sort_unstable();
    let text: String = chunks.iter().map(|(_, s)| *s).collect();
    if let Ok(Value::Object(map)) = serde_json::from_str::<Value>(&text) {
        for (name, d) in space {
            if let Some(internal) = map.get(*name).and_then(|v| internal_from_json(d, v)) {
                params.insert((*name).to_owned(), internal);
            }
        }
    }
    params
}

fn internal_from_json(d: &Distribution, v: &Value) -> Option<f64> {
    let value = match d {
        Distribution::Float(_) => ParamValue::Float(v.as_f64()?),
        Distribution::Int(_) => ParamValue::Int(v.as_i64()?),
        Distribution::Categorical(_) => {
            ParamValue::Choice(serde_json::from_value::<Choice>(v.clone()).ok()?)
        }
    };
    d.to_internal(&value).ok()
}

/// Internal values per parameter of the trials that have every parameter of `space` (a running
/// trial also by the relative sample it recorded); finished trials' values from `values`, if
/// given (up to date for these trials). Also the numbers of the trials observed, if all were
/// read from `values`.
fn observations(
    trials: &[Member],
    space: &[(&str, &Distribution)],
    values: Option<&ValueCache>,
) -> (Vec<Vec<f64>>, Option<Vec<usize>>) {
    let mut obs = vec![Vec::with_capacity(trials.len()); space.len()];
    let mut numbers = Some(Vec::with_capacity(trials.len()));
    let columns: Option<Vec<Option<&[Option<f64>]>>> =
        values.map(|c| space.iter().map(|(name, _)| c.column(name)).collect());
    let mut row = Vec::with_capacity(space.len());
    for m in trials {
        row.clear();
        let cached = match (&columns, m.finished) {
            (Some(columns), true) => {
                for column in columns {
                    match column.and_then(|c| c.get(m.number).copied().flatten()) {
                        Some(v) => row.push(v),
                        None => break,
                    }
                }
                true
            }
            _ => {
                let t = m.trial;
                // Only running trials can have a recorded relative sample; don't build one
                // otherwise.
                let recorded =
                    (t.state == TrialState::Running).then(|| recorded_relative_params(t, space));
                for (name, _) in space {
                    let value = t.params.get(*name);
                    match value.or_else(|| recorded.as_ref()?.get(*name)) {
                        Some(&v) => row.push(v),
                        None => break,
                    }
                }
                false
            }
        };
        if row.len() == space.len() {
            for (o, &v) in obs.iter_mut().zip(&row) {
                o.push(v);
            }
            numbers = numbers.filter(|_| cached).map(|mut n| {
                n.push(m.number);
                n
            });
        }
    }
    (obs, numbers)
}

/// Optuna's split: the `n_below` best complete trials, then pruned trials that got furthest
/// (and reported best at their last step) fill "below"; the rest and running trials are
/// "above". Both groups are returned by trial number.
pub fn split_trials<'a>(
    trials: &[&'a FrozenTrial],
    n_below: usize,
    direction: Direction,
) -> (Vec<&'a FrozenTrial>, Vec<&'a FrozenTrial>) {
    let mut complete: Vec<&FrozenTrial> = Vec::new();
    let mut pruned: Vec<&FrozenTrial> = Vec::new();
    let mut running: Vec<&FrozenTrial> = Vec::new();
    for t in trials {
        match t.state {
            TrialState::Complete => complete.push(t),
            TrialState::Pruned => pruned.push(t),
            TrialState::Running => running.push(t),
            _ => {}
        }
    }
    let loss = |t: &FrozenTrial| direction.as_loss(t.value().unwrap_or(f64::NAN));
    let losses: Vec<f64> = complete.iter().map(|t| loss(t)).collect();
    let pruned_score = |t: &FrozenTrial| -> (f64, f64) {
        match t.intermediate_values.iter().next_back() {
            Some((&step, &v)) if v.is_nan() => (-(step as f64), f64::INFINITY),
            Some((&step, &v)) => (-(step as f64), direction.as_loss(v)),
            None => (1.0, 0.0),
        }
    };
    let scores: Vec<(f64, f64)> = pruned.iter().map(|t| pruned_score(t)).collect();
    let nc = n_below.min(complete.len());
    let np = (n_below - nc).min(pruned.len());
    let best_complete =
        first_of_stable_sort(complete.len(), nc, |a, b| losses[a].total_cmp(&losses[b]));
    let best_pruned = first_of_stable_sort(pruned.len(), np, |a, b| {
        let (x, y) = (scores[a], scores[b]);
        x.0.total_cmp(&y.0).then(x.1.total_cmp(&y.1))
    });
    let mut below: Vec<&FrozenTrial> = Vec::with_capacity(nc + np);
    let mut above: Vec<&FrozenTrial> = Vec::with_capacity(trials.len() - nc - np);
    for (group, best) in [(&complete, &best_complete), (&pruned, &best_pruned)] {
        for (t, &b) in group.iter().zip(best) {
            if b { below.push(t) } else { above.push(t) }
        }
    }
    above.extend(&running);
    // Trial numbers are distinct: an unstable sort gives the one order.
    below.sort_unstable_by_key(|t| t.number);
    above.sort_unstable_by_key(|t| t.number);
    (below, above)
}

/// Which of `n` items (by position) the first `k` of a stable sort by `cmp` would be: the k
/// smallest by (`cmp`, position), found by selection, without sorting the rest.
fn first_of_stable_sort(
    n: usize,
    k: usize,
    cmp: impl Fn(usize, usize) -> std::cmp::Ordering,
) -> Vec<bool> {
    let mut chosen = vec![k >= n; n];
    if 0 < k && k < n {
        let mut order: Vec<usize> = (0..n).collect();
        order.select_nth_unstable_by(k - 1, |&a, &b| cmp(a, b).then(a.cmp(&b)));
        for &i in &order[..k] {
            chosen[i] = true;
        }
    }
    chosen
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
        let trials = ctx.trials;
        let mut c = self.space_cache.lock().unwrap_or_else(|e| e.into_inner());
        if c.cursor > trials.len() || c.anchor != anchor_at(trials, c.cursor) {
            *c = SpaceCache::default();
        }
        let mut next_cursor = trials.len();
        for (i, t) in trials.iter().enumerate().skip(c.cursor) {
            match t.state {
                TrialState::Complete | TrialState::Pruned => match &mut c.space {
                    None => c.space = Some(t.distributions.clone()),
                    Some(s) => s.retain(|k, d| t.distributions.get(k) == Some(d)),
                },
                TrialState::Running | TrialState::Waiting => next_cursor = next_cursor.min(i),
                TrialState::Fail => {}
            }
        }
        c.cursor = next_cursor;
        c.anchor = anchor_at(trials, next_cursor);
        let mut space = c.space.clone().unwrap_or_default();
        space.retain(|_, d| !d.single());
        space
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

    /// The split kept for a trial follows the history: the same when only the sampled trial's
    /// record changes (it gets parameters), renewed when another trial finishes; always what
    /// splitting afresh gives.
    #[test]
    fn cached_split_follows_the_history() {
        let sampler = TpeSampler::new(TpeOptions {
            seed: Some(1),
            constant_liar: true,
            ..TpeOptions::default()
        });
        let make = |i: usize, state: TrialState, value: f64, param: bool| {
            let mut t = FrozenTrial::new(i, i, state);
            if state == TrialState::Complete {
                t.values = Some(vec![value]);
            }
            if param {
                t.params.insert("x".to_owned(), value);
            }
            Arc::new(t)
        };
        let mut trials: Vec<Arc<FrozenTrial>> = (0..40)
            .map(|i| {
                let state = if i % 9 == 4 {
                    TrialState::Running
                } else {
                    TrialState::Complete
                };
                make(i, state, ((i * 17) % 13) as f64, true)
            })
            .collect();
        let me = 39;
        let check = |trials: &[Arc<FrozenTrial>]| {
            let ctx = Context {
                direction: Direction::Minimize,
                trials,
            };
            let numbers = |v: &[Member]| v.iter().map(|m| m.number).collect::<Vec<_>>();
            let (below, above) = sampler.split(&ctx, &trials[me]);
            let pool: Vec<&FrozenTrial> = trials
                .iter()
                .map(Arc::as_ref)
                .filter(|t| t.state != TrialState::Running || t.number != me)
                .collect();
            let finished = pool
                .iter()
                .filter(|t| t.state != TrialState::Running)
                .count();
            let (b, a) = split_trials(&pool, default_gamma(finished), Direction::Minimize);
            let fresh = |v: &[&FrozenTrial]| v.iter().map(|t| t.number).collect::<Vec<_>>();
            assert_eq!((numbers(&below), numbers(&above)), (fresh(&b), fresh(&a)));
            for m in below.iter().chain(&above) {
                assert_eq!(m.finished, m.trial.state != TrialState::Running);
            }
        };
        check(&trials);
        check(&trials);
        trials[me] = make(me, TrialState::Running, 0.0, false);
        check(&trials);
        trials[13] = make(13, TrialState::Complete, -1.0, true);
        check(&trials);
        trials[22] = make(22, TrialState::Complete, -2.0, true);
        trials.push(make(40, TrialState::Complete, 0.5, true));
        check(&trials);
    }

    /// The selection picks what a stable sort puts first, ties by position, for every k.
    #[test]
    fn selection_picks_the_first_of_a_stable_sort() {
        let keys = [3.0, 1.0, 2.0, 1.0, f64::NAN, 2.0, 0.5, 1.0, -0.0, 0.0];
        let mut sorted: Vec<usize> = (0..keys.len()).collect();
        sorted.sort_by(|&a, &b| keys[a].total_cmp(&keys[b]));
        for k in 0..=keys.len() + 1 {
            let chosen = first_of_stable_sort(keys.len(), k, |a, b| keys[a].total_cmp(&keys[b]));
            let want: Vec<bool> = (0..keys.len())
                .map(|i| sorted[..k.min(keys.len())].contains(&i))
                .collect();
            assert_eq!(chosen, want, "k = {k}");
        }
    }

    /// Observations read through the incremental value cache equal those looked up trial by
    /// trial, at every point of a history where trials finish out of order (one gaining a
    /// parameter while it runs), parameter sets differ and another study's history comes.
    #[test]
    fn cached_values_give_the_observations_of_a_fresh_lookup() {
        let x = Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
        let n = Distribution::Int(IntDistribution::new("n", 1, 9, false, 1).unwrap());
        let spaces: [&[(&str, &Distribution)]; 4] = [
            &[("x", &x)],
            &[("n", &n)],
            &[("n", &n), ("x", &x)],
            &[("z", &x)],
        ];
        let make = |i: usize, state: TrialState, names: &[&str]| {
            let mut t = FrozenTrial::new(i, i, state);
            // Values repeat across trials, so that ties are ordered by number.
            for (j, k) in names.iter().enumerate() {
                t.params.insert((*k).to_owned(), ((i * 37) % 7 + j) as f64);
            }
            Arc::new(t)
        };
        let mut cache = ValueCache::default();
        let check = |trials: &[Arc<FrozenTrial>], cache: &mut ValueCache| {
            assert!(cache.update(trials));
            let group: Vec<Member> = trials.iter().map(|t| Member::of(t)).collect();
            for space in spaces {
                let names = space.iter().map(|(k, _)| *k).collect::<Vec<_>>();
                let (obs, numbers) = observations(&group, space, Some(cache));
                assert_eq!(obs, observations(&group, space, None).0, "{names:?}");
                // With only finished trials observed, the cached orders are the sorted ones.
                let finished: Vec<Member> = group.iter().copied().filter(|m| m.finished).collect();
                let (obs, numbers) = match numbers {
                    Some(n) => (obs, n),
                    None => {
                        let (o, n) = observations(&finished, space, Some(cache));
                        (o, n.expect("finished trials are cached"))
                    }
                };
                for (p, hint) in cache.order_hints(&numbers, space).into_iter().enumerate() {
                    let mut want: Vec<usize> = (0..obs[p].len()).collect();
                    want.sort_by(|&a, &b| obs[p][a].total_cmp(&obs[p][b]));
                    let hint = hint.unwrap_or_default();
                    assert!(
                        obs[p].is_empty() || hint == want,
                        "{names:?}, parameter {p}"
                    );
                }
            }
        };
        let mut trials: Vec<Arc<FrozenTrial>> = Vec::new();
        for i in 0..12 {
            let (state, names): (TrialState, &[&str]) = match i % 5 {
                1 => (TrialState::Running, &["x"]),
                2 => (TrialState::Pruned, &["x"]),
                3 => (TrialState::Fail, &["n", "x"]),
                4 => (TrialState::Complete, &["n", "x", "z"]),
                _ => (TrialState::Complete, &["n", "x"]),
            };
            trials.push(make(i, state, names));
            check(&trials, &mut cache);
        }
        // Running trials gain a parameter, then finish.
        trials[1] = make(1, TrialState::Running, &["n", "x"]);
        check(&trials, &mut cache);
        trials[1] = make(1, TrialState::Complete, &["n", "x"]);
        trials[6] = make(6, TrialState::Pruned, &["z"]);
        check(&trials, &mut cache);
        trials[11] = make(11, TrialState::Complete, &["n", "x"]);
        check(&trials, &mut cache);
        // A parallel worker's older, shorter snapshot after the longer one, then the longer
        // one again: nothing is lost or left stale.
        let older: Vec<Arc<FrozenTrial>> = trials[..7]
            .iter()
            .enumerate()
            .map(|(i, t)| match i {
                6 => make(6, TrialState::Running, &["x"]),
                _ => t.clone(),
            })
            .collect();
        check(&older, &mut cache);
        check(&trials, &mut cache);
        // Another study's history resets the cache.
        let other: Vec<Arc<FrozenTrial>> = (0..3)
            .map(|i| make(i, TrialState::Complete, &["x"]))
            .collect();
        check(&other, &mut cache);
        // Trials not indexed by number are not cached.
        let shuffled = vec![trials[1].clone(), trials[0].clone()];
        assert!(!cache.update(&shuffled));
    }

    /// The cached, incremental search space equals a full recomputation at every point of a
    /// history where trials finish out of order and a parameter changes its range.
    #[test]
    fn cached_search_space_equals_a_full_recomputation() {
        let sampler = TpeSampler::new(TpeOptions {
            seed: Some(1),
            multivariate: true,
            ..TpeOptions::default()
        });
        let x = Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
        let x2 = Distribution::Float(FloatDistribution::new("x", 0.0, 2.0, false, None).unwrap());
        let n = Distribution::Int(IntDistribution::new("n", 1, 9, false, 1).unwrap());
        let mut trials: Vec<Arc<FrozenTrial>> = Vec::new();
        let check = |trials: &[Arc<FrozenTrial>]| {
            let me = FrozenTrial::new(trials.len(), trials.len(), TrialState::Running);
            let ctx = Context {
                direction: Direction::Minimize,
                trials,
            };
            assert_eq!(
                sampler.infer_relative_search_space(&ctx, &me),
                intersection_search_space(trials),
                "after {} trials",
                trials.len()
            );
        };
        let make = |i: usize, state: TrialState, dists: &[(&str, &Distribution)]| {
            let mut t = FrozenTrial::new(i, i, state);
            for (k, d) in dists {
                t.distributions.insert((*k).to_owned(), (*d).clone());
                t.params.insert((*k).to_owned(), 1.0);
            }
            Arc::new(t)
        };
        for i in 0..12 {
            let state = match i % 4 {
                1 => TrialState::Running,
                3 => TrialState::Fail,
                _ => TrialState::Complete,
            };
            let dists: Vec<(&str, &Distribution)> = if i == 6 {
                vec![("x", &x2), ("n", &n)]
            } else {
                vec![("x", &x), ("n", &n)]
            };
            trials.push(make(i, state, &dists));
            check(&trials);
        }
        // Running trials finish later, one with only part of the space.
        let one = trials[1].clone();
        let mut done = (*one).clone();
        done.state = TrialState::Complete;
        done.distributions.remove("n");
        trials[1] = Arc::new(done);
        check(&trials);
        let mut done = (*trials[5]).clone();
        done.state = TrialState::Pruned;
        trials[5] = Arc::new(done);
        check(&trials);
        // Another study's history resets the cache.
        let other: Vec<Arc<FrozenTrial>> = (100..103)
            .map(|i| make(i, TrialState::Complete, &[("x", &x)]))
            .collect();
        check(&other);
    }
}
