//! The shield from the command line: a training file turns it on, the policy keeps it in
//! evaluation, `--no-shield` and `--shield MARGIN` override it, and bad margins are refused.

mod common;

use common::{p, run_cli};

/// The one row of an `eval` table: its label and its rates (success, timeout, fall,
/// collision, blow-up).
fn eval_row(table: &str) -> (String, Vec<f64>) {
    let row = table.lines().nth(2).unwrap();
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let rates = cells[3..8].iter().map(|c| c.parse().unwrap()).collect();
    (cells[1].to_string(), rates)
}

#[test]
fn a_shielded_policy_keeps_its_shield_in_evaluation_and_collides_less_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let (run, set, config) = (
        dir.path().join("run"),
        dir.path().join("set.json"),
        dir.path().join("shielded.toml"),
    );
    std::fs::write(
        &config,
        "n_envs = 4\nn_steps = 64\nbatch_size = 128\nn_epochs = 2\n\
         [env]\nobstacles = true\n[env.shield]\nmargin = 0.02\n",
    )
    .unwrap();
    let train = ["train", "--steps", "512", "--eval-freq", "256", "--quiet"];
    let mut args = train.to_vec();
    args.extend([
        "--eval-episodes",
        "4",
        "--config",
        p(&config),
        "--out",
        p(&run),
    ]);
    run_cli(&args).unwrap();
    let device = ppo::config::Backend::Flex.device();
    let (_, meta) = ppo::saved::Policy::load(&run.join("final"), &device).unwrap();
    assert_eq!(meta.env.shield.map(|s| s.margin), Some(0.02));
    assert!(
        meta.describe().ends_with("shielded with a 0.02 m margin"),
        "{}",
        meta.describe()
    );

    run_cli(&["scenarios", "--obstacles", "--n", "60", "--out", p(&set)]).unwrap();
    let eval = |extra: &[&str]| {
        let mut args = vec!["eval", "--policy", p(&run), "--scenarios", p(&set)];
        args.extend(extra);
        run_cli(&args)
    };
    let (label, shielded) = eval_row(&eval(&[]).unwrap());
    assert!(
        label.ends_with("(shielded with a 0.02 m margin)"),
        "{label}"
    );
    let (label, bare) = eval_row(&eval(&["--no-shield"]).unwrap());
    assert!(!label.contains("shield"), "{label}");
    // An untrained policy walks into obstacles; with its shield it mostly does not.
    let collisions = |rates: &[f64]| rates[3];
    assert!(
        collisions(&shielded) < 0.5 * collisions(&bare),
        "shielded {shielded:?}, without {bare:?}"
    );
    let (label, _) = eval_row(&eval(&["--shield", "0.05"]).unwrap());
    assert!(
        label.ends_with("(shielded with a 0.05 m margin)"),
        "{label}"
    );

    let err = eval(&["--shield", "0.5"]).unwrap_err().to_string();
    assert!(
        err.contains("--shield 0.5") && err.contains("[0, 0.1]"),
        "{err}"
    );
    assert!(eval(&["--shield", "0", "--no-shield"]).is_err());
}
