//! Time for TPE to suggest one trial's 10 parameters after 100 and after 1000 finished trials
//! (issue 4 aims at ≤ 1 ms at 1000), independent and multivariate. A study is filled with random
//! trials of the same space; each iteration then samples a next trial's parameters from that
//! fixed history, as `Study::ask` and the `suggest_*` calls do (storage lookups left out, so the
//! history does not grow while measuring). Iterations take turns among eight trial numbers, so
//! that what the sampler keeps for one trial (its below/above split) is rebuilt every time, as
//! in a study, while what it keeps for the history carries over; and the time is that of eight
//! trials' candidates, not of one trial's.

use std::sync::Arc;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use hpo::sampler::Context;
use hpo::sampler::tpe::TpeOptions;
use hpo::{
    Direction, Distribution, FrozenTrial, NopPruner, RandomSampler, Sampler, Study, TpeSampler,
    Trial, TrialError, TrialState,
};

/// Ten parameters of the kinds a PPO search uses.
fn suggest_all(t: &mut Trial) -> Result<f64, TrialError> {
    let mut s = 0.0;
    for i in 0..4 {
        s += t.suggest_float(&format!("f{i}"), -5.0, 5.0)?.powi(2);
    }
    s += t.suggest_float_log("lr", 1e-5, 1e-2)?.log10().abs();
    s += t.suggest_float_log("ent", 1e-8, 1e-1)?.log10().abs();
    s += t.suggest_float_step("g", 0.9, 0.999, 0.001)?;
    s += t.suggest_int("epochs", 1, 20)? as f64;
    s += t.suggest_int_log("batch", 4, 1024)? as f64 / 1024.0;
    s += t.suggest_categorical("act", &["tanh", "relu"])?.len() as f64;
    Ok(s)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("tpe_suggest_10_params");
    for history in [100usize, 1000] {
        let filler = Study::builder()
            .sampler(RandomSampler::new(1))
            .pruner(NopPruner)
            .build()
            .unwrap();
        filler.optimize(suggest_all, history, 1).unwrap();
        let mut trials = filler.trials().unwrap();
        let space: Vec<(String, Distribution)> = trials[0]
            .distributions
            .iter()
            .map(|(k, d)| (k.clone(), d.clone()))
            .collect();
        // The trial being sampled is the next one, running.
        let me = FrozenTrial::new(history, history, TrialState::Running);
        trials.push(Arc::new(me.clone()));
        let ctx = Context {
            direction: Direction::Minimize,
            trials: &trials,
        };
        for multivariate in [false, true] {
            let sampler = TpeSampler::new(TpeOptions {
                seed: Some(3),
                multivariate,
                ..TpeOptions::default()
            });
            let label = if multivariate {
                "multivariate"
            } else {
                "independent"
            };
            let turns: Vec<FrozenTrial> = (history..history + 8)
                .map(|n| FrozenTrial::new(n, n, TrialState::Running))
                .collect();
            group.bench_with_input(BenchmarkId::new(label, history), &history, |b, _| {
                let mut turn = 0;
                b.iter(|| {
                    turn = (turn + 1) % turns.len();
                    let me = &turns[turn];
                    let relative_space = sampler.infer_relative_search_space(&ctx, me);
                    let relative = sampler.sample_relative(&ctx, me, &relative_space).unwrap();
                    let mut sum = 0.0;
                    for (name, d) in &space {
                        sum += match relative.get(name) {
                            Some(v) => *v,
                            None => sampler.sample_independent(&ctx, me, name, d).unwrap(),
                        };
                    }
                    sum
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
