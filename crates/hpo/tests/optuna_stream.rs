//! The samplers with [`RandomStream::Numpy`] choose the trials Optuna 5.1's samplers choose
//! with the same seed: every trial of `tests/data/optuna/optuna-5.1-trials.json` (written by
//! Optuna itself with `docs/hpo/optuna-trials.py`: TPE and random sampling of three test
//! functions with float, log-float, stepped-int and categorical parameters, three seeds each).

use hpo::test_functions;
use hpo::{
    Choice, NopPruner, ParamValue, RandomSampler, RandomStream, Study, TpeOptions, TpeSampler,
};
use serde_json::Value;

fn fixture() -> Value {
    let path = "tests/data/optuna/optuna-5.1-trials.json";
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).expect("the fixture is JSON")
}

/// Whether our value of a parameter is Optuna's: floats to 1e-9 (relative), integers and
/// choices exactly.
fn same(ours: &ParamValue, optuna: &Value) -> bool {
    match (ours, optuna) {
        (ParamValue::Float(a), Value::Number(b)) => {
            let b = b.as_f64().unwrap();
            (a - b).abs() <= 1e-9 * (1.0 + b.abs())
        }
        (ParamValue::Int(a), Value::Number(b)) => b.as_i64() == Some(*a),
        (ParamValue::Choice(Choice::Str(a)), Value::String(b)) => a == b,
        _ => false,
    }
}

#[test]
fn numpy_streams_choose_optunas_trials() {
    let fixture = fixture();
    let studies = fixture["studies"].as_array().expect("studies");
    assert_eq!(studies.len(), 18);
    for s in studies {
        let (sampler, function) = (
            s["sampler"].as_str().unwrap(),
            s["function"].as_str().unwrap(),
        );
        let seed = s["seed"].as_u64().unwrap();
        let expected = s["trials"].as_array().unwrap();
        let f = test_functions::named(function).unwrap();
        let builder = Study::builder().pruner(NopPruner);
        let study = match sampler {
            "tpe" => builder.sampler(TpeSampler::new(TpeOptions {
                seed: Some(seed),
                stream: RandomStream::Numpy,
                ..TpeOptions::default()
            })),
            _ => builder.sampler(RandomSampler::with_stream(seed, RandomStream::Numpy)),
        }
        .build()
        .unwrap();
        study.optimize(f.objective, expected.len(), 1).unwrap();
        let trials = study.trials().unwrap();
        assert_eq!(trials.len(), expected.len());
        for (t, e) in trials.iter().zip(expected) {
            let params = e["params"].as_object().unwrap();
            assert_eq!(t.params.len(), params.len());
            for (name, value) in params {
                let ours = t.param(name).unwrap_or_else(|| panic!("no {name}"));
                assert!(
                    same(&ours, value),
                    "{sampler} on {function}, seed {seed}, trial {}: {name} = {ours:?}, Optuna's {value}",
                    t.number
                );
            }
            let (ours, theirs) = (t.value().unwrap(), e["value"].as_f64().unwrap());
            assert!((ours - theirs).abs() <= 1e-9 * (1.0 + theirs.abs()));
        }
    }
}

#[test]
fn the_per_trial_stream_is_another_one() {
    // The default stream draws differently: the first trial of TPE's seed 0 differs.
    let fixture = fixture();
    let first = &fixture["studies"][0];
    assert_eq!(
        (first["sampler"].as_str(), first["seed"].as_u64()),
        (Some("tpe"), Some(0))
    );
    let study = Study::builder()
        .pruner(NopPruner)
        .sampler(TpeSampler::seeded(0))
        .build()
        .unwrap();
    let f = test_functions::named(first["function"].as_str().unwrap()).unwrap();
    study.optimize(f.objective, 1, 1).unwrap();
    let t = &study.trials().unwrap()[0];
    let (name, value) = first["trials"][0]["params"]
        .as_object()
        .unwrap()
        .iter()
        .next()
        .unwrap();
    assert!(!same(&t.param(name).unwrap(), value));
}
