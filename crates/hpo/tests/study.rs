//! The study API: outcomes of objectives, threads, the median pruner's rule, CSV export,
//! enqueued trials, callbacks and the constant liar's records.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

use hpo::sampler::tpe::{RELATIVE_PARAMS_KEY, TpeOptions};
use hpo::{
    Direction, Error, FrozenTrial, MedianPruner, NopPruner, Pruner, RandomSampler, Study,
    TpeSampler, TrialError, TrialState,
};
use serde_json::{Map, json};

fn random_study() -> Study {
    Study::builder()
        .sampler(RandomSampler::new(1))
        .pruner(NopPruner)
        .build()
        .unwrap()
}

#[test]
fn failing_panicking_and_nan_objectives_fail_their_trial_only() {
    let study = random_study();
    study
        .optimize(
            |t| {
                let x = t.suggest_float("x", 0.0, 1.0)?;
                match t.number() {
                    1 => panic!("boom at trial one"),
                    2 => Err(TrialError::failed("simulation diverged")),
                    3 => Ok(f64::NAN),
                    // An error of the library itself (an invalid distribution) fails the trial too.
                    4 => t.suggest_float("bad", 2.0, 1.0).map_err(Into::into),
                    _ => Ok(x),
                }
            },
            8,
            1,
        )
        .unwrap();
    let trials = study.trials().unwrap();
    assert_eq!(trials.len(), 8);
    let reason = |i: usize| {
        trials[i].system_attrs["fail_reason"]
            .as_str()
            .unwrap()
            .to_owned()
    };
    assert!(reason(1).contains("panicked") && reason(1).contains("boom at trial one"));
    assert_eq!(reason(2), "simulation diverged");
    assert!(reason(3).contains("NaN"));
    assert!(reason(4).contains("bad") && reason(4).contains("above"));
    for t in &trials[1..=4] {
        assert_eq!(t.state, TrialState::Fail, "trial {}", t.number);
        assert!(t.values.is_none());
    }
    for i in [0, 5, 6, 7] {
        assert_eq!(trials[i].state, TrialState::Complete, "trial {i}");
    }
}

#[test]
fn parallel_jobs_run_exactly_the_requested_trials() {
    let study = Study::builder()
        .sampler(TpeSampler::new(TpeOptions {
            seed: Some(2),
            constant_liar: true,
            ..TpeOptions::default()
        }))
        .build()
        .unwrap();
    let calls = AtomicUsize::new(0);
    study
        .optimize(
            |t| {
                calls.fetch_add(1, Ordering::SeqCst);
                let x = t.suggest_float("x", -3.0, 3.0)?;
                Ok(x * x)
            },
            40,
            4,
        )
        .unwrap();
    assert_eq!(calls.load(Ordering::SeqCst), 40);
    let trials = study.trials().unwrap();
    assert_eq!(trials.len(), 40);
    assert!(
        trials
            .iter()
            .enumerate()
            .all(|(i, t)| t.number == i && t.state == TrialState::Complete)
    );
}

#[test]
fn callback_sees_every_finished_trial_and_can_stop_the_search() {
    let study = random_study();
    let seen = std::sync::Mutex::new(Vec::new());
    study
        .optimize_with_callback(
            |t| t.suggest_float("x", 0.0, 1.0).map_err(Into::into),
            100,
            1,
            &|s, t| {
                seen.lock().unwrap().push(t.number);
                if t.number == 9 {
                    s.stop();
                }
            },
        )
        .unwrap();
    assert_eq!(*seen.lock().unwrap(), (0..10).collect::<Vec<_>>());
    assert_eq!(study.trials().unwrap().len(), 10);
}

#[test]
fn best_trial_follows_the_direction() {
    let study = Study::builder()
        .direction(Direction::Maximize)
        .sampler(RandomSampler::new(4))
        .build()
        .unwrap();
    study
        .optimize(
            |t| t.suggest_float("x", -1.0, 1.0).map_err(Into::into),
            30,
            1,
        )
        .unwrap();
    let best = study.best_trial().unwrap().unwrap();
    let max = study
        .trials()
        .unwrap()
        .iter()
        .filter_map(|t| t.value())
        .fold(f64::NEG_INFINITY, f64::max);
    assert_eq!(best.value(), Some(max));
    assert_eq!(
        study.best_params().unwrap().unwrap()["x"].as_f64(),
        Some(max)
    );
}

#[test]
fn a_parameter_keeps_its_kind_of_distribution_and_repeats_its_value() {
    let study = random_study();
    let mut t = study.ask().unwrap();
    let a = t.suggest_float("x", 0.0, 1.0).unwrap();
    assert_eq!(t.suggest_float("x", 0.0, 1.0).unwrap(), a);
    let err = t.suggest_int("x", 0, 10).unwrap_err();
    assert!(
        matches!(err, Error::IncompatibleDistribution { .. }),
        "{err}"
    );
    study.tell(t, Ok(a)).unwrap();
    // Across trials too: a categorical with other choices is refused.
    let mut t = study.ask().unwrap();
    t.suggest_categorical("c", &["a", "b"]).unwrap();
    study.tell(t, Ok(0.0)).unwrap();
    let mut t = study.ask().unwrap();
    assert!(t.suggest_categorical("c", &["a", "z"]).is_err());
    assert!(t.report(1.0, -1).is_err());
}

#[test]
fn enqueued_parameters_are_used_by_the_next_trial() {
    let study = random_study();
    let mut fixed = Map::new();
    fixed.insert("lr".into(), json!(0.001));
    fixed.insert("act".into(), json!("relu"));
    study.enqueue_trial(fixed).unwrap();
    let mut bad = Map::new();
    bad.insert("lr".into(), json!(5.0));
    study.enqueue_trial(bad).unwrap();
    let objective = |t: &mut hpo::Trial| -> Result<f64, TrialError> {
        let lr = t.suggest_float_log("lr", 1e-5, 1e-1)?;
        let act = t.suggest_categorical("act", &["tanh", "relu"])?;
        Ok(lr + if act == "relu" { 1.0 } else { 0.0 })
    };
    study.optimize(objective, 3, 1).unwrap();
    let trials = study.trials().unwrap();
    assert_eq!(trials[0].param("lr").unwrap().as_f64(), Some(0.001));
    assert_eq!(trials[0].param("act").unwrap().to_string(), "relu");
    // An enqueued value outside the range fails its trial with the reason.
    assert_eq!(trials[1].state, TrialState::Fail);
    assert!(
        trials[1].system_attrs["fail_reason"]
            .as_str()
            .unwrap()
            .contains("outside")
    );
    assert_eq!(trials[2].state, TrialState::Complete);
}

#[test]
fn pruned_trials_keep_their_last_report_as_value() {
    let study = Study::builder()
        .sampler(RandomSampler::new(3))
        .pruner(MedianPruner {
            n_startup_trials: 3,
            ..MedianPruner::default()
        })
        .build()
        .unwrap();
    study
        .optimize(
            |t| {
                // Later trials are worse at every step, so they get pruned at step 0.
                let base = t.number() as f64;
                for step in 0..4 {
                    t.report(base + step as f64, step)?;
                    if t.should_prune()? {
                        return Err(TrialError::Pruned);
                    }
                }
                Ok(base + 3.0)
            },
            6,
            1,
        )
        .unwrap();
    let trials = study.trials().unwrap();
    let states: Vec<TrialState> = trials.iter().map(|t| t.state).collect();
    use TrialState::*;
    assert_eq!(
        states,
        [Complete, Complete, Complete, Pruned, Pruned, Pruned]
    );
    assert_eq!(trials[3].values, Some(vec![3.0]));
    assert_eq!(trials[3].intermediate_values.len(), 1);
}

fn trial(number: usize, state: TrialState, reports: &[(i64, f64)]) -> Arc<FrozenTrial> {
    let mut t = FrozenTrial::new(number, number, state);
    t.intermediate_values = reports.iter().copied().collect::<BTreeMap<_, _>>();
    Arc::new(t)
}

/// The median pruner's rule on constructed histories (minimising unless said otherwise).
#[test]
fn median_pruner_rule_on_constructed_reports() {
    use TrialState::*;
    // Complete trials reported 1, 2, 3, 4, 5 at steps 0..=4 (trial k: k + step).
    let complete: Vec<Arc<FrozenTrial>> = (0..5)
        .map(|k| {
            trial(
                k,
                Complete,
                &(0..5)
                    .map(|s| (s, (k + s as usize) as f64))
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let pruner = MedianPruner::default();
    let min = Direction::Minimize;
    // Median at step 0 of values 0..4 is 2: best 2.5 is worse → prune; 1.5 is better → keep.
    assert!(pruner.prune(min, &complete, &trial(9, Running, &[(0, 2.5)])));
    assert!(!pruner.prune(min, &complete, &trial(9, Running, &[(0, 1.5)])));
    // Equal to the median is not worse.
    assert!(!pruner.prune(min, &complete, &trial(9, Running, &[(0, 2.0)])));
    // The trial's best report over all steps counts, not its last.
    assert!(!pruner.prune(min, &complete, &trial(9, Running, &[(0, 0.0), (1, 100.0)])));
    // Maximising flips the comparison.
    assert!(!pruner.prune(
        Direction::Maximize,
        &complete,
        &trial(9, Running, &[(0, 2.5)])
    ));
    assert!(pruner.prune(
        Direction::Maximize,
        &complete,
        &trial(9, Running, &[(0, 1.5)])
    ));
    // All-NaN reports are pruned; no report, no decision.
    assert!(pruner.prune(min, &complete, &trial(9, Running, &[(0, f64::NAN)])));
    assert!(!pruner.prune(min, &complete, &trial(9, Running, &[])));
    // Fewer complete trials than n_startup_trials (5): never prune. Pruned trials do not count.
    let four: Vec<Arc<FrozenTrial>> = complete[..4]
        .iter()
        .cloned()
        .chain([trial(7, Pruned, &[(0, 0.0)])])
        .collect();
    assert!(!pruner.prune(min, &four, &trial(9, Running, &[(0, 50.0)])));
    // Warm-up: no pruning before step 2.
    let warm = MedianPruner {
        n_warmup_steps: 2,
        ..MedianPruner::default()
    };
    assert!(!warm.prune(min, &complete, &trial(9, Running, &[(0, 50.0), (1, 50.0)])));
    assert!(warm.prune(
        min,
        &complete,
        &trial(9, Running, &[(0, 50.0), (1, 50.0), (2, 50.0)])
    ));
    // Interval 3 from warm-up 0: checked at the first report in [0, 3), [3, 6), …
    let every3 = MedianPruner {
        interval_steps: 3,
        ..MedianPruner::default()
    };
    assert!(every3.prune(min, &complete, &trial(9, Running, &[(0, 50.0)])));
    assert!(!every3.prune(min, &complete, &trial(9, Running, &[(0, 50.0), (1, 50.0)])));
    assert!(every3.prune(
        min,
        &complete,
        &trial(9, Running, &[(0, 50.0), (1, 50.0), (3, 50.0)])
    ));
    // A step no complete trial reported at: fewer than n_min_trials values, no decision.
    assert!(!pruner.prune(min, &complete, &trial(9, Running, &[(7, 50.0)])));
    let two_needed = MedianPruner {
        n_min_trials: 6,
        ..MedianPruner::default()
    };
    assert!(!two_needed.prune(min, &complete, &trial(9, Running, &[(0, 50.0)])));
    // An even count takes the mean of the middle two: steps-0 values 0..=5 → median 2.5.
    let six: Vec<Arc<FrozenTrial>> = (0..6)
        .map(|k| trial(k, Complete, &[(0, k as f64)]))
        .collect();
    assert!(pruner.prune(min, &six, &trial(9, Running, &[(0, 2.6)])));
    assert!(!pruner.prune(min, &six, &trial(9, Running, &[(0, 2.4)])));
}

#[test]
fn csv_export_has_optunas_columns_and_one_row_per_trial() {
    let study = random_study();
    study
        .optimize(
            |t| {
                let lr = t.suggest_float_log("lr", 1e-4, 1e-2)?;
                let act = t.suggest_categorical("act", &["tanh", "relu"])?;
                t.set_user_attr("note", json!("hi, there"))?;
                if t.number() == 1 {
                    return Err(TrialError::failed("x"));
                }
                Ok(lr + act.len() as f64)
            },
            3,
            1,
        )
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trials.csv");
    study.export_csv(&path).unwrap();
    let mut r = csv::Reader::from_path(&path).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(str::to_owned).collect();
    assert_eq!(
        header,
        [
            "number",
            "value",
            "datetime_start",
            "datetime_complete",
            "params_act",
            "params_lr",
            "user_attrs_note",
            "state"
        ]
    );
    let rows: Vec<csv::StringRecord> = r.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 3);
    let trials = study.trials().unwrap();
    for (row, t) in rows.iter().zip(&trials) {
        assert_eq!(row[0], t.number.to_string());
        assert_eq!(row[7], *t.state.name());
        assert_eq!(row[4], t.param("act").unwrap().to_string());
        assert_eq!(
            row[5].parse::<f64>().unwrap(),
            t.param("lr").unwrap().as_f64().unwrap()
        );
        assert_eq!(&row[6], "hi, there");
    }
    assert_eq!(&rows[1][1], "");
    assert_eq!(&rows[1][7], "FAIL");
    assert_eq!(
        rows[0][1].parse::<f64>().unwrap(),
        trials[0].value().unwrap()
    );
}

#[test]
fn constant_liar_records_relative_params_that_other_workers_can_read() {
    let study = Study::builder()
        .sampler(TpeSampler::new(TpeOptions {
            seed: Some(8),
            n_startup_trials: 3,
            multivariate: true,
            constant_liar: true,
            ..TpeOptions::default()
        }))
        .build()
        .unwrap();
    study
        .optimize(
            |t| {
                let x = t.suggest_float("x", -2.0, 2.0)?;
                let n = t.suggest_int("n", 1, 8)?;
                Ok(x * x + n as f64)
            },
            4,
            1,
        )
        .unwrap();
    // The fourth trial was sampled jointly: its relative sample is recorded as Optuna does.
    let t3 = &study.trials().unwrap()[3];
    let text = t3.system_attrs[&format!("{RELATIVE_PARAMS_KEY}:0")]
        .as_str()
        .unwrap();
    let rel: serde_json::Value = serde_json::from_str(text).unwrap();
    assert_eq!(rel["x"].as_f64(), t3.param("x").unwrap().as_f64());
    assert_eq!(
        rel["n"].as_i64(),
        Some(t3.param("n").unwrap().as_f64().unwrap() as i64)
    );
    // A running trial's recorded configuration counts as "above" for the next suggestion;
    // with one running trial at the optimum region, suggestions still work and stay in range.
    let running = study.ask().unwrap();
    assert!(
        running
            .frozen()
            .unwrap()
            .system_attrs
            .contains_key(&format!("{RELATIVE_PARAMS_KEY}:0"))
    );
    // A second worker's trial gets a relative sample of its own, not the running one's.
    let mut next = study.ask().unwrap();
    next.suggest_float("x", -2.0, 2.0).unwrap();
    let key = format!("{RELATIVE_PARAMS_KEY}:0");
    let recorded = |t: &hpo::Trial| t.frozen().unwrap().system_attrs[&key].clone();
    assert_ne!(recorded(&running), recorded(&next));
}

/// A distribution of one value is answered without the sampler (Optuna does the same): TPE
/// past its start-up trials never sees a zero-width range, and every trial completes.
#[test]
fn single_valued_parameters_skip_the_sampler() {
    let study = Study::builder()
        .sampler(TpeSampler::new(TpeOptions {
            seed: Some(1),
            n_startup_trials: 2,
            ..TpeOptions::default()
        }))
        .build()
        .unwrap();
    study
        .optimize(
            |t| {
                let c = t.suggest_float("c", 2.5, 2.5)?;
                let s = t.suggest_float_step("s", 0.0, 0.05, 0.1)?;
                let n = t.suggest_int("n", 3, 3)?;
                let x = t.suggest_float("x", -1.0, 1.0)?;
                assert_eq!((c, s, n), (2.5, 0.0, 3));
                Ok(x * x)
            },
            8,
            1,
        )
        .unwrap();
    let trials = study.trials().unwrap();
    assert!(
        trials.iter().all(|t| t.state == TrialState::Complete),
        "{trials:?}"
    );
}
