//! `cli tune-baseline` end to end: it tunes on a training set and refuses the evaluation set.

use clap::Parser;
use cli::{Cli, run};

fn cli(args: &[&str]) -> anyhow::Result<String> {
    let mut out = Vec::new();
    run(Cli::try_parse_from(args)?, &mut out)?;
    Ok(String::from_utf8(out)?)
}

#[test]
fn tunes_on_a_training_set_and_refuses_the_evaluation_set() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).display().to_string();
    let (train, eval, best) = (path("train.json"), path("eval.json"), path("best.toml"));
    cli(&[
        "cli",
        "scenarios",
        "--n",
        "4",
        "--seed",
        "5",
        "--out",
        &train,
    ])
    .unwrap();
    cli(&["cli", "scenarios", "--n", "4", "--out", &eval]).unwrap();
    let err = cli(&["cli", "tune-baseline", "--scenarios", &eval, "--out", &best])
        .unwrap_err()
        .to_string();
    assert!(err.contains("seed 2022"), "{err}");
    let text = cli(&[
        "cli",
        "tune-baseline",
        "--scenarios",
        &train,
        "--trials",
        "2",
        "--out",
        &best,
    ])
    .unwrap();
    assert!(text.contains("best trial"), "{text}");
    // The written parameters are a complete set that eval accepts.
    let params =
        baseline::BaselineParams::load(std::path::Path::new(&best), &Default::default()).unwrap();
    params.validate().unwrap();
    let table = cli(&[
        "cli",
        "eval",
        "--controller",
        "baseline",
        "--baseline-params",
        &best,
        "--scenarios",
        &train,
    ])
    .unwrap();
    assert!(table.contains("| baseline ("), "{table}");
    assert!(table.lines().count() == 3, "{table}");
    // The policy controller still needs --policy.
    assert!(cli(&["cli", "eval", "--scenarios", &train]).is_err());
}
