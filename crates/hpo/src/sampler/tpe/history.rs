//! What TPE reads from the history: the split of the trials into the γ(n) best ("below") and
//! the rest ("above"), and a group's observations of the parameters being sampled.

use std::collections::BTreeMap;

use serde_json::Value;

use super::RELATIVE_PARAMS_KEY;
use super::cache::HistoryCache;
use crate::distributions::{Choice, Distribution, ParamValue};
use crate::frozen::{Direction, FrozenTrial, TrialState};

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

/// Internal values per parameter of the trials that have every parameter of `space` (a running
/// trial also by the relative sample it recorded); finished trials' values from `cache`, if
/// given (up to date for these trials).
pub(super) fn observations(
    trials: &[&FrozenTrial],
    space: &[(&str, &Distribution)],
    cache: Option<&HistoryCache>,
) -> Vec<Vec<f64>> {
    let mut obs = vec![Vec::with_capacity(trials.len()); space.len()];
    let columns: Option<Vec<Option<&[Option<f64>]>>> =
        cache.map(|c| space.iter().map(|(name, _)| c.column(name)).collect());
    let mut row = Vec::with_capacity(space.len());
    for t in trials {
        row.clear();
        let finished = matches!(t.state, TrialState::Complete | TrialState::Pruned);
        match &columns {
            Some(columns) if finished => {
                for column in columns {
                    match column.and_then(|c| c.get(t.number).copied().flatten()) {
                        Some(v) => row.push(v),
                        None => break,
                    }
                }
            }
            _ => {
                // Only running trials can have a recorded relative sample; don't build one
                // otherwise.
                let recorded =
                    (t.state == TrialState::Running).then(|| recorded_relative_params(t, space));
                for (name, _) in space {
                    match t
                        .params
                        .get(*name)
                        .or_else(|| recorded.as_ref()?.get(*name))
                    {
                        Some(&v) => row.push(v),
                        None => break,
                    }
                }
            }
        }
        if row.len() == space.len() {
            for (o, &v) in obs.iter_mut().zip(&row) {
                o.push(v);
            }
        }
    }
    obs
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
