//! `cli bench tpe`: the sampler benchmark's table and JSON agree with what they claim, TPE
//! beats random search on a smooth function, `--rng numpy` finds what Optuna finds, and bad
//! names are refused with the choices.

mod common;

use common::cli;

/// The JSON result of `cli bench tpe` with `args`.
fn bench(args: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let mut all = vec!["bench", "tpe", "--json"];
    all.extend_from_slice(args);
    let (ok, out, err) = cli(dir.path(), &all);
    assert!(ok, "{err}");
    serde_json::from_str(&out).unwrap()
}

#[test]
fn the_median_regret_is_the_median_best_less_the_minimum_and_tpe_beats_random() {
    let tpe = bench(&["--function", "branin", "--trials", "40", "--seeds", "5"]);
    let best: Vec<f64> = serde_json::from_value(tpe["best"].clone()).unwrap();
    assert_eq!(best.len(), 5);
    let mut sorted = best.clone();
    sorted.sort_by(f64::total_cmp);
    assert_eq!(tpe["median_best"].as_f64().unwrap(), sorted[2]);
    let regret = tpe["median_regret"].as_f64().unwrap();
    assert!((regret - (sorted[2] - 0.397_887_357_729_738)).abs() < 1e-12);
    assert_eq!(tpe["sampler"], "tpe");
    assert_eq!(tpe["ei_candidates"], 24);
    assert_eq!(tpe["rng"], "per-trial");
    assert!(tpe["ms_per_trial"].as_f64().unwrap() > 0.0);
    let random = bench(&[
        "--function",
        "branin",
        "--trials",
        "40",
        "--seeds",
        "5",
        "--sampler",
        "random",
    ]);
    let random_regret = random["median_regret"].as_f64().unwrap();
    assert!(
        regret < random_regret,
        "tpe {regret} against random {random_regret}"
    );
}

#[test]
fn the_table_names_the_sampler_and_bad_functions_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "bench",
        "tpe",
        "--function",
        "sphere",
        "--trials",
        "12",
        "--seeds",
        "2",
    ];
    let (ok, out, err) = cli(dir.path(), &args);
    assert!(ok, "{err}");
    assert!(out.contains("| sphere | tpe | 12 | 2 |"), "{out}");
    // Other candidates than Optuna's 24 are named, and change what TPE finds.
    let longer = [
        "bench",
        "tpe",
        "--function",
        "sphere",
        "--trials",
        "30",
        "--seeds",
        "2",
    ];
    let (ok, default, err) = cli(dir.path(), &longer);
    assert!(ok, "{err}");
    let (ok, other, err) = cli(
        dir.path(),
        &[&longer[..], &["--ei-candidates", "128"]].concat(),
    );
    assert!(ok, "{err}");
    assert!(
        other.contains("| sphere | tpe, 128 candidates | 30 | 2 |"),
        "{other}"
    );
    let best = |table: &str| table.lines().last().unwrap().to_string();
    assert_ne!(best(&default), best(&other));
    let (ok, _, err) = cli(dir.path(), &["bench", "tpe", "--ei-candidates", "0"]);
    assert!(!ok && err.contains("--ei-candidates"), "{err}");
    let (ok, _, err) = cli(
        dir.path(),
        &[
            "bench",
            "tpe",
            "--sampler",
            "random",
            "--ei-candidates",
            "64",
        ],
    );
    assert!(!ok && err.contains("not to --sampler random"), "{err}");
    let (ok, _, err) = cli(dir.path(), &["bench", "tpe", "--function", "ackley"]);
    assert!(!ok);
    assert!(err.contains("ackley") && err.contains("hartmann6"), "{err}");
}

#[test]
fn with_the_numpy_stream_each_seed_finds_what_optuna_found() {
    // Optuna 5.1's studies of the hpo crate's fixture (docs/hpo/optuna-trials.py): 40 trials
    // with TPESampler(seed=s) and 15 with RandomSampler(seed=s).
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../hpo/tests/data/optuna/optuna-5.1-trials.json"
    );
    let fixture: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let optuna_best = |sampler: &str, function: &str, seed: u64| {
        let study = fixture["studies"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["sampler"] == sampler && s["function"] == function && s["seed"] == seed)
            .unwrap();
        study["trials"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t["value"].as_f64().unwrap())
            .fold(f64::INFINITY, f64::min)
    };
    for (sampler, trials) in [("tpe", "40"), ("random", "15")] {
        for function in ["hartmann6", "mixed"] {
            let ours = bench(&[
                "--function",
                function,
                "--trials",
                trials,
                "--seeds",
                "2",
                "--sampler",
                sampler,
                "--rng",
                "numpy",
            ]);
            assert_eq!(ours["rng"], "numpy");
            let best: Vec<f64> = serde_json::from_value(ours["best"].clone()).unwrap();
            for (seed, b) in best.iter().enumerate() {
                let theirs = optuna_best(sampler, function, seed as u64);
                assert!(
                    (b - theirs).abs() <= 1e-9 * (1.0 + theirs.abs()),
                    "{sampler} on {function}, seed {seed}: {b} against Optuna's {theirs}"
                );
            }
        }
    }
}
