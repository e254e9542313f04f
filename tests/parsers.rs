//! Property tests of every loader a user's file reaches (issue 22): scenario sets, training
//! files with their `[env]` table, action CSV, policy descriptions, journals, walk commands.
//! For each, a valid input round-trips, and any mutation of it (bytes replaced, deleted,
//! inserted or repeated, numbers replaced by extremes) loads or fails with an error, never a
//! panic. Inputs stay small, so memory stays bounded by construction of the loaders' checks.
//!
//! `cargo test --test parsers` runs [`CASES`] mutations per loader with a fixed seed;
//! `cargo test --test parsers -- --ignored` runs [`LONG_CASES`].

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use std::path::Path;

/// Mutations per loader in the default suite.
const CASES: u32 = 64;
/// Mutations per loader in the long, ignored run.
const LONG_CASES: u32 = 2048;

/// Numbers a mutation may put in place of one in the text.
const EXTREMES: [&str; 10] = [
    "1e308",
    "-1e308",
    "1e999",
    "NaN",
    "inf",
    "-0",
    "18446744073709551616",
    "-1",
    "0",
    "1e-320",
];

/// Mutated copies of `valid`: one to five edits, each replacing, deleting, inserting or
/// repeating bytes, or replacing the number at a position by an extreme.
fn mutations(valid: String) -> impl Strategy<Value = String> {
    let len = valid.len().max(1);
    prop::collection::vec((0..len, 0u8..5, any::<u8>(), 0usize..24), 1..6).prop_map(move |ops| {
        let mut b = valid.clone().into_bytes();
        for (at, kind, byte, n) in ops {
            let at = at.min(b.len());
            let end = (at + n).min(b.len());
            match kind {
                0 if at < b.len() => b[at] = byte,
                1 => {
                    b.drain(at..end);
                }
                2 => b.insert(at, byte),
                3 => {
                    let run = b[at..end].to_vec();
                    b.splice(at..at, run);
                }
                _ => {
                    let start = (at..b.len()).find(|&i| b[i].is_ascii_digit());
                    if let Some(s) = start {
                        let e = (s..b.len())
                            .find(|&i| !(b[i].is_ascii_digit() || b[i] == b'.'))
                            .unwrap_or(b.len());
                        let extreme = EXTREMES[usize::from(byte) % EXTREMES.len()];
                        b.splice(s..e, extreme.bytes());
                    }
                }
            }
        }
        String::from_utf8_lossy(&b).into_owned()
    })
}

/// Runs `test` on `cases` mutations of `valid` with a fixed seed.
fn check(valid: String, cases: u32, test: impl Fn(String) -> Result<(), TestCaseError>) {
    let config = Config {
        cases,
        rng_seed: RngSeed::Fixed(2022),
        failure_persistence: None,
        ..Config::default()
    };
    TestRunner::new(config)
        .run(&mutations(valid), test)
        .unwrap();
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

fn scenario_sets(cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("set.json");
    let set = env::ScenarioSet::generate(3, 5, true);
    set.save(&path).unwrap();
    let valid = std::fs::read_to_string(&path).unwrap();
    assert_eq!(env::ScenarioSet::parse(&valid, &path).unwrap(), set);
    check(valid, cases, |text| {
        let _ = env::ScenarioSet::parse(&text, &path);
        Ok(())
    });
}

fn training_files(cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("train.toml");
    let choice = ppo::defaults::EnvChoice::default();
    let mut env = env::EnvConfig::new(env::EnvName::Footstep3d, true, false);
    env.footstep3d = Some(Default::default());
    let config = ppo::defaults::tuned(&env);
    let valid = ppo::defaults::to_toml(&config, Some(&env));
    write(&path, &valid);
    let (back, back_env) = ppo::defaults::resolve(choice, Some(&path)).unwrap();
    assert_eq!((back, back_env.resolved()), (config, env.resolved()));
    check(valid, cases, |text| {
        write(&path, &text);
        if let Ok((config, env)) = ppo::defaults::resolve(choice, Some(&path)) {
            // What loads is usable: it validates as the trainer will check it.
            let _ = (config.validate(), env.validate());
        }
        Ok(())
    });
}

fn action_files(cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("actions.csv");
    let valid = "# left x,y,θ then right\n0.5,0,0.1,0.5,0,-0.1\n-1,1,0,0.25,-0.5,1\n".to_string();
    write(&path, &valid);
    let rows = env::footstep::replay::read_actions(&path, 6).unwrap();
    assert_eq!(rows[1], vec![-1.0, 1.0, 0.0, 0.25, -0.5, 1.0]);
    check(valid, cases, |text| {
        write(&path, &text);
        if let Ok(rows) = env::footstep::replay::read_actions(&path, 6) {
            prop_assert!(rows.iter().flatten().all(|v| v.is_finite()));
        }
        Ok(())
    });
}

fn policy_descriptions(cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    let env = env::EnvConfig::new(env::EnvName::Footstep2d, false, false);
    let config = ppo::PpoConfig {
        n_envs: 1,
        normalize: true,
        ..Default::default()
    };
    let trainer = ppo::Trainer::new(config, env.build_many(1).unwrap(), 0).unwrap();
    trainer.save_policy(dir.path(), &env).unwrap();
    let meta_path = dir.path().join(ppo::saved::META_FILE);
    let valid = std::fs::read_to_string(&meta_path).unwrap();
    let device = ppo::config::Backend::Flex.device();
    let (_, meta) = ppo::saved::Policy::load(dir.path(), &device).unwrap();
    assert_eq!(meta, trainer.policy_meta(&env));
    check(valid, cases, |text| {
        write(&meta_path, &text);
        let _ = ppo::saved::Policy::load(dir.path(), &device);
        Ok(())
    });
}

fn journals(cases: u32) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.log");
    let open = |path: &Path| -> hpo::Result<hpo::Study> {
        hpo::Study::builder()
            .name("p")
            .storage(hpo::JournalStorage::open(path)?)
            .load_if_exists(true)
            .build()
    };
    let study = open(&path).unwrap();
    study
        .optimize(
            |t| {
                let x = t.suggest_float("x", -1.0, 1.0)?;
                let k = t.suggest_categorical("k", &["a", "b"])?;
                t.report(x, 0)?;
                Ok(x * x + if k == "a" { 0.0 } else { 1.0 })
            },
            4,
            1,
        )
        .unwrap();
    let before = study.trials().unwrap();
    let valid = std::fs::read_to_string(&path).unwrap();
    let again = open(&path).unwrap().trials().unwrap();
    assert_eq!(again.len(), before.len());
    for (a, b) in again.iter().zip(&before) {
        assert_eq!(
            (a.number, &a.params, a.value()),
            (b.number, &b.params, b.value())
        );
    }
    check(valid, cases, |text| {
        let mutated = dir.path().join("mutated.log");
        write(&mutated, &text);
        if let Ok(study) = open(&mutated) {
            let _ = study.trials();
        }
        Ok(())
    });
}

fn walk_commands(cases: u32) {
    let valid = "0.05,0,0.1;0.05,-0.02,0.1;0,0,0".to_string();
    let parsed: walk::record::WalkCommand = valid.parse().unwrap();
    let walk::record::WalkCommand::Footsteps(steps) = &parsed else {
        panic!("{parsed:?}")
    };
    let text: Vec<String> = steps
        .iter()
        .map(|s| format!("{},{},{}", s.x, s.y, s.theta))
        .collect();
    assert_eq!(
        text.join(";").parse::<walk::record::WalkCommand>().unwrap(),
        parsed
    );
    check(valid, cases, |text| {
        if let Ok(walk::record::WalkCommand::Footsteps(steps)) = text.parse() {
            prop_assert!(
                steps
                    .iter()
                    .all(|s| s.x.is_finite() && s.y.is_finite() && s.theta.is_finite())
            );
        }
        let _ = walk::record::WalkCommand::velocity(&text, 1.0);
        Ok(())
    });
}

#[test]
fn every_loader_round_trips_and_survives_mutations() {
    scenario_sets(CASES);
    training_files(CASES);
    action_files(CASES);
    policy_descriptions(CASES);
    journals(CASES);
    walk_commands(CASES);
}

#[test]
#[ignore = "long: 2048 mutations per loader"]
fn every_loader_survives_many_mutations() {
    scenario_sets(LONG_CASES);
    training_files(LONG_CASES);
    action_files(LONG_CASES);
    policy_descriptions(LONG_CASES);
    journals(LONG_CASES);
    walk_commands(LONG_CASES);
}
