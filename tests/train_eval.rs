//! The user's path end to end: scenarios → train → eval → resume, and a tiny search whose best
//! configuration `train` accepts.

mod common;

use common::{assert_png, p, run_cli, train_tiny};

#[test]
fn train_writes_a_run_that_eval_and_resume_accept() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let set = dir.path().join("set.json");
    let episodes = dir.path().join("episodes.csv");
    let out = train_tiny(dir.path(), &run);
    assert!(out.contains("trained 512 steps"), "{out}");
    for f in [
        "config.toml",
        "progress.csv",
        "evaluations.csv",
        "final/policy.bpk",
        "best/policy.json",
        "checkpoint/trainer.json",
        "learning-curve.png",
    ] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    let progress = std::fs::read_to_string(run.join("progress.csv")).unwrap();
    assert_eq!(
        progress.lines().count(),
        1 + 2,
        "a header and one row per update of 256 steps"
    );
    assert!(progress.starts_with("time/total_timesteps,time/iterations,rollout/ep_rew_mean"));
    assert_eq!(
        std::fs::read_to_string(run.join("evaluations.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 2
    );

    run_cli(&["scenarios", "--n", "12", "--out", p(&set)]).unwrap();
    let table = run_cli(&[
        "eval",
        "--policy",
        p(&run),
        "--scenarios",
        p(&set),
        "--episodes-csv",
        p(&episodes),
    ])
    .unwrap();
    let row = table.lines().nth(2).unwrap();
    assert!(row.contains("| 12 |"), "{table}");
    let rates: Vec<f64> = row
        .split('|')
        .skip(3)
        .take(5)
        .map(|c| c.trim().parse().unwrap())
        .collect();
    let csv = std::fs::read_to_string(&episodes).unwrap();
    assert_eq!(csv.lines().count(), 13);
    let column = |name: &str| {
        csv.lines()
            .next()
            .unwrap()
            .split(',')
            .position(|c| c == name)
    };
    let outcome_column = column("outcome").expect("an outcome column");
    // Each rate of the table is its outcome's share of the episodes written.
    for (rate, outcome) in rates
        .iter()
        .zip(["success", "timeout", "fall", "collision", "blow-up"])
    {
        let n = csv
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(outcome_column) == Some(outcome))
            .count();
        assert!(
            (rate - n as f64 / 12.0).abs() < 1e-3,
            "{outcome}: {rate} vs {n} of 12\n{table}\n{csv}"
        );
    }

    // Where each episode ended: a success within the goal's bounds (d < 0.05 m, |α| < 10°).
    let (distance, heading) = (
        column("end_distance").unwrap(),
        column("end_heading").unwrap(),
    );
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        let (d, a): (f64, f64) = (
            cells[distance].parse().unwrap(),
            cells[heading].parse().unwrap(),
        );
        assert!(d >= 0.0 && (0.0..=180.0).contains(&a), "{row}");
        if cells[outcome_column] == "success" {
            assert!(d < 0.05 && a < 10.0, "{row}");
        }
    }

    assert_png(&run.join("learning-curve.png"), (1000, 700));
    let figure = dir.path().join("episode.png");
    let said = run_cli(&[
        "render",
        "--policy",
        p(&run),
        "--scenarios",
        p(&set),
        "--index",
        "3",
        "--out",
        p(&figure),
    ])
    .unwrap();
    assert!(said.starts_with("scenario 3: "), "{said}");
    assert_png(&figure, (900, 0));
    let plan = dir.path().join("baseline.png");
    let said = run_cli(&[
        "render",
        "--controller",
        "baseline",
        "--scenarios",
        p(&set),
        "--index",
        "3",
        "--out",
        p(&plan),
    ])
    .unwrap();
    assert!(said.starts_with("scenario 3: "), "{said}");
    assert_png(&plan, (900, 0));
    let err = run_cli(&[
        "render",
        "--policy",
        p(&run),
        "--scenarios",
        p(&set),
        "--index",
        "12",
    ])
    .unwrap_err()
    .to_string();
    assert!(err.contains("the set has 12 scenarios (0 to 11)"), "{err}");

    // The run is complete, so a resume has nothing to do but must accept the checkpoint.
    let again = run_cli(&["train", "--out", p(&run), "--resume", "--quiet"]).unwrap();
    assert!(again.contains("trained 512 steps"), "{again}");
    // Refusals: an existing run without --resume, a policy for another observation size.
    let err = run_cli(&["train", "--out", p(&run), "--steps", "256"])
        .unwrap_err()
        .to_string();
    assert!(err.contains("already exists"), "{err}");
    let err = run_cli(&[
        "train",
        "--env",
        "pendulum",
        "--init-from",
        p(&run),
        "--out",
        p(&dir.path().join("x")),
        "--steps",
        "256",
    ])
    .unwrap_err()
    .to_string();
    assert!(err.contains("takes 17 observations"), "{err}");
    // The obstacle task's observation begins with the 17 values of the one without: the
    // policy takes the rays with zero weights.
    let widened = run_cli(&[
        "train",
        "--obstacles",
        "--init-from",
        p(&run),
        "--out",
        p(&dir.path().join("y")),
        "--steps",
        "256",
        "--quiet",
    ])
    .unwrap();
    assert!(widened.contains("policy in"), "{widened}");

    // --init-from carries the weights over and keeps the policy's architecture, whatever the
    // configuration asks for; the run's config.toml says so. A learning rate too small to
    // move any weight leaves the policy as it was, so both act alike.
    let other = dir.path().join("other.toml");
    std::fs::write(
        &other,
        "n_envs = 4\nn_steps = 64\nbatch_size = 128\nn_epochs = 1\nlearning_rate = 1e-20\n\
         net_arch = [32]\nactivation_fn = \"relu\"\n",
    )
    .unwrap();
    let child = dir.path().join("child");
    run_cli(&[
        "train",
        "--init-from",
        p(&run),
        "--config",
        p(&other),
        "--steps",
        "256",
        "--out",
        p(&child),
        "--eval-freq",
        "0",
        "--quiet",
    ])
    .unwrap();
    let meta = |dir: &std::path::Path| ppo::saved::load_meta(dir).unwrap();
    let (parent, child_meta) = (meta(&run.join("final")), meta(&child.join("final")));
    assert_eq!(child_meta.timesteps, 256);
    assert_eq!(child_meta.initial_timesteps, parent.total_timesteps());
    assert_eq!(parent.initial_timesteps, 0);
    let written = std::fs::read_to_string(child.join("config.toml")).unwrap();
    assert!(written.contains("net_arch = [64, 64]"), "{written}");
    assert!(written.contains("activation_fn = \"tanh\""), "{written}");
    // On observations where the parent's deterministic actions vary, the child's equal them.
    let actions = |policy: &std::path::Path| -> Vec<f32> {
        let device = ppo::config::Backend::Flex.device();
        let (policy, _) = ppo::saved::Policy::load(policy, &device).unwrap();
        let obs: Vec<f32> = (0..32 * 17)
            .map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0)
            .collect();
        policy.actions(&obs)
    };
    let (theirs, ours) = (actions(&run.join("final")), actions(&child.join("final")));
    assert!(
        theirs.iter().any(|&a| (a - theirs[0]).abs() > 1e-3),
        "{theirs:?}"
    );
    for (a, b) in theirs.iter().zip(&ours) {
        assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    }
}

#[test]
fn resume_continues_in_the_environment_the_run_started_in() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let small = dir.path().join("small.toml");
    std::fs::write(
        &small,
        "n_envs = 2\nn_steps = 64\nbatch_size = 64\nn_epochs = 1\nnet_arch = [16, 16]\n",
    )
    .unwrap();
    let common = [
        "--config",
        p(&small),
        "--out",
        p(&run),
        "--eval-freq",
        "0",
        "--quiet",
    ];
    // A finished run: the resume has nothing left to do, but must build the run's environment
    // (53 observations) to accept the checkpoint.
    let mut first = vec!["train", "--obstacles", "--noise", "--steps", "256"];
    first.extend_from_slice(&common);
    run_cli(&first).unwrap();
    // The command the interrupted-run message suggests names neither obstacles nor noise.
    let resumed = run_cli(&["train", "--out", p(&run), "--resume", "--quiet"]).unwrap();
    assert!(resumed.contains("trained 256 steps"), "{resumed}");
    let err = run_cli(&["train", "--out", p(&run), "--resume", "--env", "pendulum"])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("trained in footstep2d with obstacles and noise; leave out --env"),
        "{err}"
    );
}

#[test]
fn a_tiny_search_writes_a_configuration_train_accepts() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("study.db");
    let url = format!("sqlite:///{}", db.display());
    let best = dir.path().join("best.toml");
    let out = run_cli(&[
        "hpo",
        "--trials",
        "2",
        "--budget",
        "1024",
        "--evals",
        "2",
        "--eval-episodes",
        "2",
        "--min-batch-size",
        "64",
        "--storage",
        &url,
        "--out",
        p(&best),
    ])
    .unwrap();
    assert!(out.contains("configuration written to"), "{out}");
    // Both trials are in the database, each with its parameters and its evaluations.
    let storage = hpo::storage::open(Some(&url)).unwrap();
    let (study_id, _) = storage.find_study("footstep2d-ppo").unwrap().unwrap();
    let trials = storage.trials(study_id).unwrap();
    assert_eq!(trials.len(), 2);
    for t in &trials {
        assert!(t.params.len() >= 5, "{t:?}");
        assert!(!t.intermediate_values.is_empty() || t.state != hpo::TrialState::Complete);
    }
    let footstep2d = ppo::defaults::EnvChoice::default();
    let (config, _) = ppo::defaults::resolve(footstep2d, Some(&best)).unwrap();
    config.validate().unwrap();
    assert!(config.batch_size <= config.rollout_size());
    assert!(config.batch_size >= 64, "{}", config.batch_size);
    // The search's budget is not a training length: the best file keeps the default.
    let (default, _) = ppo::defaults::resolve(footstep2d, None).unwrap();
    assert_eq!(config.n_timesteps, default.n_timesteps);
}
