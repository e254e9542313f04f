//! A study's trials as text, for command lines and logs.

use crate::frozen::FrozenTrial;
use std::sync::Arc;

/// The `n` best trials (highest value first; trials without one last) as a markdown table of
/// number, state, value and parameters.
pub fn top_trials(trials: &[Arc<FrozenTrial>], n: usize) -> String {
    let mut sorted: Vec<&Arc<FrozenTrial>> = trials.iter().collect();
    let key = |t: &FrozenTrial| t.value().unwrap_or(f64::NEG_INFINITY);
    sorted.sort_by(|a, b| key(b).total_cmp(&key(a)));
    let mut text = String::from("| trial | state | value | parameters |\n|---|---|---|---|\n");
    for t in sorted.into_iter().take(n) {
        let params: Vec<String> = t
            .params
            .keys()
            .filter_map(|k| t.param(k).map(|v| format!("{k}={v}")))
            .collect();
        let value = t.value().map_or("-".into(), |v| format!("{v:.3}"));
        text += &format!(
            "| {} | {:?} | {value} | {} |\n",
            t.number,
            t.state,
            params.join(", ")
        );
    }
    text
}
