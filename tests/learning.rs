//! Learning checks: the user's `cli train` on embedded defaults must learn what the thesis
//! reports. Each takes minutes, so they are ignored by default; run them with
//!
//! ```text
//! cargo test --test learning -- --ignored --nocapture --test-threads 1
//! ```
//!
//! Each prints the steps it trained and the wall time it took.

use clap::Parser;
use env::evaluation::{Summary, run_scenarios, run_seeded};
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{EnvConfig, EnvName, Footstep2d, Footstep2dConfig, Pendulum, ScenarioSet};
use ppo::saved::Policy;
use std::path::Path;
use std::time::Instant;

fn train(args: &[&str], run: &Path) {
    let start = Instant::now();
    let mut argv = vec!["cli", "train", "--quiet", "--out"];
    argv.push(run.to_str().unwrap());
    argv.extend_from_slice(args);
    let cli = cli::Cli::try_parse_from(argv).unwrap();
    let mut out = Vec::new();
    cli::run(cli, &mut out).unwrap();
    eprintln!(
        "cli train {}: {:.1} s wall; {}",
        args.join(" "),
        start.elapsed().as_secs_f64(),
        String::from_utf8_lossy(&out).lines().last().unwrap_or("")
    );
}

/// The run's best evaluated policy (kept by the periodic evaluation, like stable-baselines3's
/// `EvalCallback`).
fn policy(run: &Path) -> Policy {
    load(&run.join("best"))
}

fn load(policy_dir: &Path) -> Policy {
    Policy::load(policy_dir, &ppo::config::Backend::Flex.device())
        .unwrap()
        .0
}

/// Mean return of the deterministic policy over 100 seeded Pendulum episodes.
fn pendulum_return(run: &Path) -> f64 {
    let mut envs: Vec<Pendulum> = (0..100).map(|_| Pendulum::new()).collect();
    let results = run_seeded(&mut envs, 12_345, &mut policy(run)).unwrap();
    Summary::new(&results).mean_return
}

/// The outcome table of the policy in `policy_dir` on the default 500 evaluation scenarios.
fn footstep_summary(policy_dir: &Path, obstacles: bool) -> Summary {
    let set = ScenarioSet::generate(500, cli::commands::scenarios::DEFAULT_SEED, obstacles);
    let mut config = Footstep2dConfig::new(obstacles, false);
    config.task.max_steps = EVALUATION_MAX_STEPS;
    let mut envs: Vec<Footstep2d> = set
        .scenarios
        .iter()
        .map(|_| Footstep2d::new(config))
        .collect();
    let results = run_scenarios(&mut envs, &set.scenarios, 0, &mut load(policy_dir)).unwrap();
    let summary = Summary::new(&results);
    eprintln!(
        "{}\n{}",
        Summary::markdown_header(),
        summary.markdown_row("policy")
    );
    summary
}

#[test]
#[ignore = "trains for minutes; run with --ignored"]
fn pendulum_gaussian_reaches_minus_300() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(
        &[
            "--env",
            "pendulum",
            "--eval-freq",
            "50000",
            "--eval-episodes",
            "20",
        ],
        &run,
    );
    let mean = pendulum_return(&run);
    eprintln!("pendulum, Gaussian: mean return {mean:.1}");
    assert!(mean >= -300.0, "mean return {mean}");
}

#[test]
#[ignore = "trains for minutes; run with --ignored"]
fn pendulum_beta_reaches_minus_300() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    let config = dir.path().join("beta.toml");
    // The Beta mode is erratic while α and β are still near 1, so the Beta head needs more
    // steps than the Gaussian mean before its deterministic action is good.
    std::fs::write(&config, "distribution = \"beta\"\nn_timesteps = 1000000\n").unwrap();
    train(
        &["--env", "pendulum", "--config", config.to_str().unwrap()],
        &run,
    );
    let mean = pendulum_return(&run);
    eprintln!("pendulum, Beta: mean return {mean:.1}");
    assert!(mean >= -300.0, "mean return {mean}");
}

#[test]
#[ignore = "trains for about a minute; run with --ignored"]
fn footstep2d_reaches_the_thesis_2d_figure() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&[], &run);
    let summary = footstep_summary(&run.join("best"), false);
    // Thesis Table 6.1, 2D policy without obstacles: success 0.99+, 2.27 s mean success time.
    assert!(summary.success_rate() >= 0.99, "{summary:?}");
    assert!(summary.success_time.0 <= 2.27, "{summary:?}");
}

/// The documented hand-staged obstacle runs (docs/README.md), on the thesis' observation: the
/// obstacle defaults (6 M steps; then `cli train --obstacles`, now with an empty `--config`) and
/// 3 M steps more at a lower learning rate made `docs/policies/footstep2d-obstacles-finetuned`
/// (0.946 success); five stages of 3 M steps at a longer horizon (γ 0.98, then 0.99) follow.
/// This runs those five from the committed policy with the seed that made
/// `docs/policies/footstep2d-obstacles-horizon`, so it repeats that run bit for bit (on 2
/// threads, as it was made).
#[test]
#[ignore = "trains 15 M steps, about 80 minutes on 2 cores; run with --ignored"]
fn footstep2d_with_obstacles_reaches_the_thesis_figure() {
    let root = Path::new(".");
    let dir = tempfile::tempdir().unwrap();
    let mut from = root.join("docs/policies/footstep2d-obstacles-finetuned/final");
    for stage in [
        "1-gamma-0.98",
        "2-gamma-0.99",
        "3-gamma-0.99-slower",
        "4-gamma-0.99-larger-rollout",
        "5-gamma-0.99-largest-rollout",
    ] {
        let config = root
            .join("docs/policies/footstep2d-obstacles-horizon/stages")
            .join(format!("{stage}.toml"));
        let run = dir.path().join(stage);
        train(
            &[
                "--obstacles",
                "--config",
                config.to_str().unwrap(),
                "--init-from",
                from.to_str().unwrap(),
                "--eval-freq",
                "250000",
            ],
            &run,
        );
        from = run.join("final");
    }
    let summary = footstep_summary(&from, true);
    // Thesis Table 6.2, 2D policy with obstacles: success 0.968.
    assert!(summary.success_rate() >= 0.968, "{summary:?}");
}

/// Issue 17: the one-command 3D recipe (`cli train --env footstep3d`, the embedded
/// `crates/ppo/configs/footstep3d-recipe.toml`: 2D pre-training, 3D fine-tune, domain
/// randomisation) beats the thesis' Webots policy on the default 500 scenarios in footstep3d:
/// success ≥ 0.98 with falls ≤ 0.02 in ≤ 0.55× the tuned baseline's time, ≥ 0.97 / ≤ 0.03 with
/// localization noise, ≥ 0.95 under the recipe's own randomisation.
#[test]
#[ignore = "trains the 2.76 M-step 3D recipe, about 2 hours on 2 cores; run with --ignored"]
fn footstep3d_recipe_beats_the_thesis_3d_policy() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&["--env", "footstep3d", "--eval-freq", "50000"], &run);
    let recipe = ppo::recipe::Recipe::from_table(
        ppo::defaults::read_table(&run.join("config.toml")).unwrap(),
        ppo::defaults::EnvChoice::default(),
        "config.toml",
    )
    .unwrap();
    let randomised = recipe.stages.last().unwrap().env;
    let set = ScenarioSet::generate(500, cli::commands::scenarios::DEFAULT_SEED, false);
    // The tuned baseline in footstep3d at the default physics: 11.47 s (docs/footstep3d.md).
    let baseline_time = 11.47;
    for (label, env, success, falls) in [
        (
            "footstep3d",
            EnvConfig::new(EnvName::Footstep3d, false, false),
            0.98,
            0.02,
        ),
        (
            "with noise",
            EnvConfig::new(EnvName::Footstep3d, false, true),
            0.97,
            0.03,
        ),
        ("randomised", randomised, 0.95, 1.0),
    ] {
        let env = env.with_max_steps(EVALUATION_MAX_STEPS);
        let results = env::evaluation::run_set(&env, &set.scenarios, 0, &mut policy(&run)).unwrap();
        let summary = Summary::new(&results);
        eprintln!("{label}: {}", summary.markdown_row("recipe"));
        assert!(summary.success_rate() >= success, "{label}: {summary:?}");
        assert!(
            summary.rate(env::Outcome::Fall) <= falls,
            "{label}: {summary:?}"
        );
        if label == "footstep3d" {
            assert!(
                summary.success_time.0 <= 0.55 * baseline_time,
                "{summary:?}"
            );
        }
    }
}

/// The outcome table of `policy` (a policy directory) on the default 500 scenarios with obstacles,
/// in `name`, observing what it was trained to observe (the route), with or without noise.
fn obstacle_summary(policy: &Path, name: EnvName, noise: bool) -> Summary {
    let (mut policy, meta) = Policy::load_footstep(policy).unwrap();
    let set = ScenarioSet::generate(500, cli::commands::scenarios::DEFAULT_SEED, true);
    let mut env = EnvConfig::new(name, true, noise).with_max_steps(EVALUATION_MAX_STEPS);
    (env.route, env.shield) = (meta.env.route, meta.env.shield);
    let results = env::evaluation::run_set(&env, &set.scenarios, 0, &mut policy).unwrap();
    let summary = Summary::new(&results);
    eprintln!("{name}, noise {noise}: {}", summary.markdown_row("recipe"));
    summary
}

/// Issue 18: the one-command 2D obstacle recipe (`cli train --obstacles`, the embedded
/// `crates/ppo/configs/footstep2d-obstacles-recipe.toml`, which observes the route of a global
/// plan) and the same with localization noise pass the thesis' 2D obstacle policy: success
/// ≥ 0.99 without noise, ≥ 0.98 with it (the thesis: 0.968).
#[test]
#[ignore = "trains the 2D obstacle recipe twice, about an hour on 2 cores; run with --ignored"]
fn footstep2d_obstacle_recipe_passes_the_thesis_obstacle_policy() {
    let dir = tempfile::tempdir().unwrap();
    for (noise, bound) in [(false, 0.99), (true, 0.98)] {
        let run = dir.path().join(format!("noise-{noise}"));
        let mut args = vec!["--obstacles", "--eval-freq", "250000"];
        if noise {
            args.push("--noise");
        }
        train(&args, &run);
        let summary = obstacle_summary(&run.join("best"), EnvName::Footstep2d, noise);
        assert!(
            summary.success_rate() >= bound,
            "noise {noise}: {summary:?}"
        );
    }
}

/// Issue 18: the one-command 3D obstacle recipe (`cli train --env footstep3d --obstacles`, the
/// embedded `crates/ppo/configs/footstep3d-obstacles-recipe.toml`) on the default 500 obstacle
/// scenarios in footstep3d: success ≥ 0.90 with falls ≤ 0.05 in less time than the tuned
/// baseline; ≥ 0.88 with localization noise (the thesis' 3D policy: 0.132, its baseline 0.666).
#[test]
#[ignore = "trains the 3D obstacle recipe, hours on 2 cores; run with --ignored"]
fn footstep3d_obstacle_recipe_beats_the_thesis_and_the_baseline() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    train(&["--env", "footstep3d", "--obstacles"], &run);
    // The tuned baseline on the same scenarios in footstep3d (docs/report-3d/report.md).
    let baseline_time = 16.68;
    // The recipe's policy: the mean of stage 2's late policies (its `average`).
    let policy = run.join("final");
    let summary = obstacle_summary(&policy, EnvName::Footstep3d, false);
    assert!(summary.success_rate() >= 0.90, "{summary:?}");
    assert!(summary.rate(env::Outcome::Fall) <= 0.05, "{summary:?}");
    assert!(summary.success_time.0 < baseline_time, "{summary:?}");
    let summary = obstacle_summary(&policy, EnvName::Footstep3d, true);
    assert!(summary.success_rate() >= 0.88, "with noise: {summary:?}");
}
