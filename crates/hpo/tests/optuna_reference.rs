//! Checks against files Optuna itself wrote (`tests/data/optuna/`, copied from the project's
//! reference data with their README): the Parzen-estimator
//! test vectors of Optuna 5.1 and 4.9, and JournalStorage logs of both versions.

use std::path::PathBuf;

use hpo::distributions::{CategoricalDistribution, FloatDistribution, IntDistribution};
use hpo::sampler::tpe::{Kernels, ParzenEstimator, ParzenOptions, default_gamma, default_weights};
use hpo::storage::{JournalOp, decode_line, encode_line};
use hpo::{
    Choice, Direction, Distribution, JournalStorage, ParamValue, RandomSampler, Study, TrialState,
};
use serde_json::Value;

fn reference(file: &str) -> PathBuf {
    let dir = PathBuf::from("tests/data/optuna");
    let path = dir.join(file);
    assert!(
        path.exists(),
        "reference file {} is missing",
        path.display()
    );
    path
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + b.abs())
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("a list")
        .iter()
        .map(|x| x.as_f64().expect("a number"))
        .collect()
}

/// The vectors list the kernels Optuna built but not what it built them from; those inputs are
/// recovered from the kernels themselves: the observations are the kernel centres before the
/// prior (the last kernel, at the interval's centre), and the three evaluation points are the
/// ones whose log-densities the file lists — x ∈ {0, 0.3, 0.9}, lr ∈ {1e-5, 5e-4, 0.1},
/// n ∈ {1, 5, 10}, c ∈ {0, 1, 2} — found by solving for each listed value.
fn check_estimator(section: &Value, version: &str) {
    let x = Distribution::Float(FloatDistribution::new("x", 0.0, 1.0, false, None).unwrap());
    let lr = Distribution::Float(FloatDistribution::new("lr", 1e-5, 0.1, true, None).unwrap());
    let n = Distribution::Int(IntDistribution::new("n", 1, 10, false, 1).unwrap());
    let c = Distribution::Categorical(
        CategoricalDistribution::new("c", vec!["a".into(), "b".into(), "c".into()]).unwrap(),
    );
    let observations = vec![
        vec![0.1, 0.5, 0.7],
        vec![1e-4, 1e-3, 0.03],
        vec![2.0, 5.0, 9.0],
        vec![0.0, 2.0, 2.0],
    ];
    let pe = ParzenEstimator::new(
        &observations,
        &[&x, &lr, &n, &c],
        &default_weights(3),
        &ParzenOptions::default(),
    );
    let want_w = floats(&section["mixture_weights"]);
    assert_eq!(pe.weights.len(), want_w.len());
    for (a, b) in pe.weights.iter().zip(&want_w) {
        assert!(close(*a, *b, 1e-12), "{version}: mixture weight {a} vs {b}");
    }
    for (i, key) in ["x", "lr", "n"].iter().enumerate() {
        let Kernels::Numeric { mu, sigma, .. } = &pe.kernels[i] else {
            panic!("{key} should have numeric kernels")
        };
        for (a, b) in mu.iter().zip(floats(&section[key]["mu"])) {
            assert!(close(*a, b, 1e-12), "{version} {key}: mu {a} vs {b}");
        }
        for (a, b) in sigma.iter().zip(floats(&section[key]["sigma"])) {
            assert!(close(*a, b, 1e-12), "{version} {key}: sigma {a} vs {b}");
        }
    }
    let Kernels::Categorical { weights } = &pe.kernels[3] else {
        panic!("c should have categorical kernels")
    };
    let want = section["c"]["weights"].as_array().unwrap();
    assert_eq!(weights.len(), want.len());
    for (row, want_row) in weights.iter().zip(want) {
        for (a, b) in row.iter().zip(floats(want_row)) {
            assert!(close(*a, b, 1e-12), "{version} c: weight {a} vs {b}");
        }
    }
    // Log-densities: per parameter alone (a one-parameter estimator) and jointly.
    let points = [
        [0.0, 1e-5, 1.0, 0.0],
        [0.3, 5e-4, 5.0, 1.0],
        [0.9, 0.1, 10.0, 2.0],
    ];
    let dists = [&x, &lr, &n, &c];
    for (i, key) in ["x", "lr", "n", "c"].iter().enumerate() {
        let single = ParzenEstimator::new(
            &observations[i..=i],
            &dists[i..=i],
            &default_weights(3),
            &ParzenOptions::default(),
        );
        let pts: Vec<Vec<f64>> = points.iter().map(|p| vec![p[i]]).collect();
        let got = single.log_pdf(&pts);
        for (a, b) in got
            .iter()
            .zip(floats(&section[key]["univariate_log_pdf_at_pts"]))
        {
            assert!(close(*a, b, 1e-9), "{version} {key}: log pdf {a} vs {b}");
        }
    }
    let pts: Vec<Vec<f64>> = points.iter().map(|p| p.to_vec()).collect();
    for (a, b) in pe
        .log_pdf(&pts)
        .iter()
        .zip(floats(&section["log_pdf_at_pts"]))
    {
        assert!(close(*a, b, 1e-9), "{version}: joint log pdf {a} vs {b}");
    }
}

fn vectors(version: &str) -> Value {
    let text =
        std::fs::read_to_string(reference(&format!("tpe_test_vectors_v{version}.json"))).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["optuna_version"], version);
    v
}

#[test]
fn parzen_estimator_matches_optuna_5_1_univariate_and_multivariate() {
    let v = vectors("5.1.0");
    // In Optuna 5.1 the multivariate estimator builds the same kernels as the univariate one.
    check_estimator(&v["independent"], "5.1.0 independent");
    check_estimator(&v["multivariate"], "5.1.0 multivariate");
}

#[test]
fn parzen_estimator_matches_optuna_4_9_univariate() {
    check_estimator(&vectors("4.9.0")["independent"], "4.9.0 independent");
}

#[test]
fn gamma_and_weights_match_optuna() {
    let v = vectors("5.1.0");
    for (n, want) in v["default_gamma"].as_object().unwrap() {
        let n: usize = n.parse().unwrap();
        assert_eq!(
            default_gamma(n) as u64,
            want.as_u64().unwrap(),
            "gamma({n})"
        );
    }
    let want = floats(&v["default_weights_30"]);
    let got = default_weights(30);
    assert_eq!(got.len(), want.len());
    for (a, b) in got.iter().zip(&want) {
        assert!(close(*a, *b, 1e-12), "weights(30): {a} vs {b}");
    }
}

/// Every line of Optuna's journals decodes, and encodes back to the same JSON object.
#[test]
fn every_reference_journal_line_round_trips() {
    for version in ["4.9.0", "5.1.0"] {
        let text =
            std::fs::read_to_string(reference(&format!("optuna_journal_example_v{version}.log")))
                .unwrap();
        for (i, line) in text.lines().enumerate() {
            let (op, worker) =
                decode_line(line).unwrap_or_else(|e| panic!("{version} line {}: {e}", i + 1));
            let op = op.unwrap_or_else(|| panic!("{version} line {}: skipped", i + 1));
            let again = encode_line(&op, &worker);
            let parse = |s: &str| -> Value {
                let mut v: Value = serde_json::from_str(s).unwrap();
                // The distribution is a JSON string inside JSON: compare it parsed.
                if let Some(d) = v.get_mut("distribution") {
                    *d = serde_json::from_str(d.as_str().unwrap()).unwrap();
                }
                v
            };
            assert_eq!(parse(&again), parse(line), "{version} line {}", i + 1);
            if let JournalOp::SetParam { distribution, .. } = &op {
                // Distribution strings come out byte for byte as Optuna writes them.
                let original: Value = serde_json::from_str(line).unwrap();
                assert_eq!(
                    distribution.to_optuna_json(),
                    original["distribution"].as_str().unwrap()
                );
            }
        }
    }
}

#[test]
fn reference_journals_replay_to_the_study_optuna_recorded() {
    for version in ["4.9.0", "5.1.0"] {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("study.log");
        std::fs::copy(
            reference(&format!("optuna_journal_example_v{version}.log")),
            &path,
        )
        .unwrap();
        let study = Study::builder()
            .name("tiny-ppo")
            .direction(Direction::Maximize)
            .storage(JournalStorage::open(&path).unwrap())
            .sampler(RandomSampler::new(1))
            .load_if_exists(true)
            .build()
            .unwrap();
        let attrs = study.storage().study_user_attrs(study.study_id()).unwrap();
        assert_eq!(attrs["env_id"], "Pendulum-v1");
        let trials = study.trials().unwrap();
        let states: Vec<TrialState> = trials.iter().map(|t| t.state).collect();
        use TrialState::*;
        assert_eq!(
            states,
            [Complete, Complete, Pruned, Fail, Complete, Waiting],
            "{version}"
        );
        let t0 = &trials[0];
        assert_eq!(t0.param("x"), Some(ParamValue::Float(0.9762700785464951)));
        assert_eq!(t0.param("n_epochs"), Some(ParamValue::Int(13)));
        assert_eq!(t0.param("batch_size_pow"), Some(ParamValue::Int(104)));
        assert_eq!(
            t0.param("activation_fn"),
            Some(ParamValue::Choice(Choice::from("relu")))
        );
        assert_eq!(t0.intermediate_values.len(), 3);
        assert_eq!(t0.value(), Some(11.023729921453505));
        assert_eq!(t0.user_attrs["note"], "trial0");
        assert_eq!(trials[2].intermediate_values.len(), 2);
        assert!(trials[3].values.is_none());
        assert_eq!(trials[5].system_attrs["fixed_params"]["x"], 1.0);
        assert_eq!(study.best_trial().unwrap().unwrap().number, 0);

        // Resuming: the enqueued trial is taken first and gets its fixed x; new lines append.
        study
            .optimize(
                |t| {
                    let x = t.suggest_float("x", -10.0, 10.0)?;
                    let lr = t.suggest_float_log("learning_rate", 1e-5, 1.0)?;
                    let act = t.suggest_categorical("activation_fn", &["tanh", "relu"])?;
                    Ok(x + lr + if act == "relu" { 1.0 } else { 0.0 })
                },
                3,
                1,
            )
            .unwrap();
        let trials = study.trials().unwrap();
        assert_eq!(trials.len(), 8, "{version}");
        assert_eq!(trials[5].state, Complete);
        assert_eq!(trials[5].param("x"), Some(ParamValue::Float(1.0)));
        let reopened = JournalStorage::open(&path).unwrap();
        let as_dyn: &dyn hpo::Storage = &reopened;
        assert_eq!(as_dyn.trials(study.study_id()).unwrap(), trials);
    }
}
