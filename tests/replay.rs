//! `cli replay` reproduces the environment bit for bit: the same scenario and actions stepped
//! directly through `Footstep2d` give the same observations, rewards and outcome.

use clap::Parser;
use env::{Env, Footstep2d, Footstep2dConfig, ScenarioEnv, ScenarioSet};

fn run_cli(args: &[&str]) -> String {
    let cli = cli::Cli::try_parse_from(std::iter::once("cli").chain(args.iter().copied())).unwrap();
    let mut out = Vec::new();
    cli::run(cli, &mut out).unwrap();
    String::from_utf8(out).unwrap()
}

#[test]
fn replay_matches_direct_stepping_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let set_path = dir.path().join("set.json");
    let actions_path = dir.path().join("a.csv");
    run_cli(&[
        "scenarios",
        "--n",
        "4",
        "--seed",
        "11",
        "--obstacles",
        "--out",
        set_path.to_str().unwrap(),
    ]);
    let set = ScenarioSet::load(&set_path).unwrap();
    // Small irregular actions, every fifth row with components outside [−1, 1], printed with
    // Rust's shortest round-trip format.
    let actions: Vec<[f32; 6]> = (0..30)
        .map(|k| {
            std::array::from_fn(|i| {
                ((k * 7 + i * 13) as f32 * 0.37).sin() * if k % 5 == 4 { 1.6 } else { 0.3 }
            })
        })
        .collect();
    let csv: String = actions
        .iter()
        .map(|a| a.map(|v| v.to_string()).join(",") + "\n")
        .collect();
    std::fs::write(&actions_path, csv).unwrap();

    // The first scenario whose episode lasts 10 steps or more with these actions.
    let steps_in = |index: usize| {
        let mut env = Footstep2d::new(Footstep2dConfig::new(true, true));
        let mut obs = vec![0.0f32; 53];
        env.reset_to(set.scenarios[index].clone(), 5, &mut obs)
            .unwrap();
        actions
            .iter()
            .take_while(|a| !env.step(&a[..], &mut obs).unwrap().done())
            .count()
    };
    let index = (0..set.scenarios.len())
        .find(|&i| steps_in(i) >= 10)
        .expect("a long enough episode");
    let index_arg = index.to_string();
    let out = run_cli(&[
        "replay",
        "--obstacles",
        "--noise",
        "--seed",
        "5",
        "--index",
        &index_arg,
        "--scenarios",
        set_path.to_str().unwrap(),
        "--actions",
        actions_path.to_str().unwrap(),
    ]);
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();

    let mut env = Footstep2d::new(Footstep2dConfig::new(true, true));
    let mut obs = vec![0.0f32; 53];
    env.reset_to(set.scenarios[index].clone(), 5, &mut obs)
        .unwrap();
    let as_f32 = |v: &serde_json::Value| -> Vec<f32> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap() as f32)
            .collect()
    };
    assert_eq!(as_f32(&lines[0]["observation"]), obs);
    let mut steps = 0;
    for (line, action) in lines[1..].iter().zip(&actions) {
        let t = env.step(action, &mut obs).unwrap();
        steps += 1;
        assert_eq!(as_f32(&line["observation"]), obs, "step {steps}");
        assert_eq!(line["reward"].as_f64().unwrap() as f32, t.reward);
        let terms = env.last_reward_terms();
        assert_eq!(
            line["reward_terms"]["distance"].as_f64().unwrap(),
            terms.distance
        );
        assert_eq!(
            line["reward_terms"]["continuity"].as_f64().unwrap(),
            terms.continuity
        );
        assert_eq!(line["pose"]["x"].as_f64().unwrap(), env.pose().x);
        assert_eq!(line["terminated"].as_bool().unwrap(), t.terminated);
        assert_eq!(line["outcome"].as_str(), t.outcome.map(|o| o.name()));
        if t.done() {
            break;
        }
    }
    assert_eq!(lines.len(), steps + 1);
    assert!(
        steps >= 10,
        "the episode should run long enough to compare: {steps} steps"
    );
}
