//! A staged recipe end to end: two stages in one run directory, each a run of its own in its
//! own environment, the second starting from the first's best policy; the recipe's policy at
//! the run's root; snapshots in each stage's directory; a resume of the finished recipe trains
//! nothing.

mod common;

use common::{assert_png, p, run_cli};

const RECIPE: &str = r#"
[[stage]]
name = "first"
n_timesteps = 256
n_envs = 4
n_steps = 64
batch_size = 128
n_epochs = 2
[stage.env]
name = "footstep2d"

[[stage]]
name = "noisy"
start = "best"
# So small a step that no weight moves: the second stage's policy is the one it started from.
learning_rate = 1e-15
n_timesteps = 128
n_envs = 2
n_steps = 64
batch_size = 64
n_epochs = 1
[stage.env]
name = "footstep2d"
noise = true
"#;

#[test]
fn a_recipe_trains_its_stages_in_order_each_from_the_previous_one() {
    let dir = tempfile::tempdir().unwrap();
    let (recipe, run) = (dir.path().join("recipe.toml"), dir.path().join("run"));
    std::fs::write(&recipe, RECIPE).unwrap();
    let train = |extra: &[&str]| {
        let mut args = vec!["train", "--out", p(&run), "--eval-freq", "128"];
        args.extend(["--eval-episodes", "2", "--quiet"]);
        args.extend(extra);
        run_cli(&args)
    };
    let out = train(&["--config", p(&recipe), "--save-freq", "128"]).unwrap();
    assert!(
        out.contains("stage 1/2 (first): footstep2d")
            && out.contains("stage 2/2 (noisy): footstep2d with noise")
            && out.contains("recipe finished: 384 steps"),
        "{out}"
    );
    let (first, second) = (run.join("stage-1-first"), run.join("stage-2-noisy"));
    let config = |d: &std::path::Path| std::fs::read_to_string(d.join("config.toml")).unwrap();
    assert!(config(&first).contains("n_envs = 4") && config(&second).contains("n_envs = 2"));
    assert!(config(&second).contains("noise = true") && !config(&first).contains("noise = true"));
    // --save-freq keeps each stage's policies in the stage's own directory, by its own steps
    // (iterations of 256 steps in the first stage, of 128 in the second).
    let snapshots = |d: &std::path::Path| {
        let mut names: Vec<String> = std::fs::read_dir(d.join("snapshots"))
            .unwrap()
            .map(|e| e.unwrap().file_name().into_string().unwrap())
            .collect();
        names.sort();
        names
    };
    assert_eq!(snapshots(&first), ["256-steps"]);
    assert_eq!(snapshots(&second), ["128-steps"]);
    // The recorded recipe holds both stages, resolved.
    let recorded = config(&run);
    assert!(recorded.matches("[[stage]]").count() == 2 && recorded.contains("start = \"best\""));
    // The policies' actions on a few observations tell them apart.
    let device = ppo::config::Backend::Flex.device();
    let acts = |d: std::path::PathBuf| {
        let (policy, _) = ppo::saved::Policy::load(&d, &device).unwrap();
        let dim = policy.spec().obs_dim;
        let obs: Vec<f32> = (0..4 * dim)
            .map(|i| ((i * 7) % 11) as f32 / 11.0 - 0.5)
            .collect();
        policy.actions(&obs)
    };
    let started_from = acts(second.join("final"));
    assert!(
        started_from == acts(first.join("best")),
        "stage 2 starts from stage 1's best policy"
    );
    assert!(
        acts(run.join("final")) == started_from,
        "the recipe's policy is the last stage's"
    );

    // The recipe's learning curve: success and falls against steps and wall time.
    assert_png(&run.join("learning-curve.png"), (1200, 800));

    // Finished: a resume trains nothing; the recipe's options cannot be changed on resume.
    let again = train(&["--resume"]).unwrap();
    assert!(again.starts_with("recipe finished"), "{again}");
    let e = train(&["--resume", "--steps", "10"])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("leave out --config, --init-from, --steps"),
        "{e}"
    );
    let e = run_cli(&[
        "train",
        "--config",
        p(&recipe),
        "--steps",
        "10",
        "--out",
        p(&dir.path().join("x")),
    ]);
    assert!(
        e.unwrap_err()
            .to_string()
            .contains("stages set their own n_timesteps")
    );
}

/// A stage with `average` keeps its policies from `from` on, every `every` steps and at its
/// end, and its `final/` (the recipe's policy) is their mean.
#[test]
fn a_stage_that_averages_ends_with_the_mean_of_its_late_policies() {
    let dir = tempfile::tempdir().unwrap();
    let (recipe, run) = (dir.path().join("recipe.toml"), dir.path().join("run"));
    std::fs::write(
        &recipe,
        r#"
[[stage]]
name = "averaged"
n_timesteps = 512
n_envs = 2
n_steps = 64
batch_size = 64
n_epochs = 2
average = { from = 256, every = 128 }
[stage.env]
name = "footstep2d"
"#,
    )
    .unwrap();
    let out = run_cli(&[
        "train",
        "--config",
        p(&recipe),
        "--out",
        p(&run),
        "--eval-freq",
        "0",
        "--eval-episodes",
        "2",
        "--quiet",
    ])
    .unwrap();
    let stage = run.join("stage-1-averaged");
    assert!(
        out.contains("final policy: the mean of the 3 policies"),
        "{out}"
    );
    let mut names: Vec<String> = std::fs::read_dir(stage.join("average-members"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    assert_eq!(names, ["256-steps", "384-steps", "512-steps"]);
    let device = ppo::config::Backend::Flex.device();
    let load = |d: std::path::PathBuf| ppo::saved::Policy::load(&d, &device).unwrap();
    let members: Vec<_> = names
        .iter()
        .map(|n| load(stage.join("average-members").join(n)).0)
        .collect();
    let mean = ppo::saved::Policy::averaged(&members).unwrap();
    let (last, meta) = load(run.join("final"));
    assert_eq!(
        (meta.timesteps, &meta.averaged_over[..]),
        (512, &[256, 384, 512][..])
    );
    let described = meta.describe();
    let expected = "trained 512 steps, the mean of its policies after 256, 384, 512 steps in";
    assert!(described.contains(expected), "{described}");
    let obs: Vec<f32> = (0..4 * 17)
        .map(|i| ((i * 5) % 13) as f32 / 13.0 - 0.5)
        .collect();
    assert_eq!(last.actions(&obs), mean.actions(&obs));
    assert_ne!(
        last.actions(&obs),
        members[2].actions(&obs),
        "training moved the policy"
    );

    // `cli average` makes the same mean from the members; it needs two or more policies.
    let member = |n: &str| stage.join("average-members").join(n);
    let listed: Vec<String> = names.iter().map(|n| p(&member(n)).to_string()).collect();
    let averaged = dir.path().join("averaged");
    run_cli(&[
        "average",
        "--policies",
        &listed.join(","),
        "--out",
        p(&averaged),
    ])
    .unwrap();
    let (by_hand, by_hand_meta) = load(averaged);
    assert_eq!(by_hand.actions(&obs), mean.actions(&obs));
    assert_eq!(by_hand_meta, meta);
    let one = p(&member("256-steps")).to_string();
    let e = run_cli(&["average", "--policies", &one, "--out", p(&run)]);
    assert!(e.unwrap_err().to_string().contains("two or more"));
}
