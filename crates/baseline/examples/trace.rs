//! Prints the baseline's cycle by cycle in one scenario of a set:
//! `cargo run -p baseline --example trace -- SET.json INDEX [reference|tuned]`.

use baseline::{BaselineController, BaselineParams, Preset};
use env::evaluation::{Controller, Percept, TaskState};
use env::{Env, Footstep2d, Footstep2dConfig, ScenarioEnv, ScenarioSet};
use walk::WalkParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: trace SET.json INDEX [reference|tuned]".into());
    }
    let set = ScenarioSet::load(std::path::Path::new(&args[1]))?;
    let index: usize = args[2].parse()?;
    if index >= set.scenarios.len() {
        return Err(format!(
            "INDEX {index}: the set has {} scenarios",
            set.scenarios.len()
        )
        .into());
    }
    let preset = match args.get(3).map(String::as_str) {
        Some("reference") => Preset::Reference,
        _ => Preset::Tuned,
    };
    let scenario = set.scenarios[index].clone();
    println!("{scenario:?}");
    let obstacles = scenario.ball.is_some();
    let mut config = Footstep2dConfig::new(obstacles, false);
    config.task.max_steps = 196;
    let mut env = Footstep2d::new(config);
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(scenario.clone(), 0, &mut obs)?;
    let mut controller =
        BaselineController::new(BaselineParams::preset(preset), WalkParams::default());
    for _ in 0..196 {
        let task = env.task();
        let percept = Percept {
            episode: 0,
            observation: &obs,
            task: Some(TaskState {
                pose_estimate: task.observed_pose(),
                scenario: task.scenario(),
                steps: task.steps(),
            }),
        };
        let mut action = [0.0f32; 6];
        controller.act(&[percept], &mut action);
        let view = controller.last_plan(0).expect("planned");
        let p = &view.plan;
        let pose = env.pose();
        let clearance = scenario
            .circles()
            .map(|c| c.surface_distance(pose.x, pose.y))
            .fold(f64::INFINITY, f64::min);
        println!(
            "pose ({:.3} {:.3} {:.3}) clear {clearance:.3} {:?} target ({:.2} {:.2}) carrot ({:.2} {:.2}) v ({:.3} {:.3} {:.3}) planned {} path {:?}",
            pose.x,
            pose.y,
            pose.theta,
            p.phase,
            p.target.x,
            p.target.y,
            p.carrot.0,
            p.carrot.1,
            p.velocity.x,
            p.velocity.y,
            p.velocity.yaw,
            p.planned,
            p.path
                .iter()
                .map(|q| format!("({:.2},{:.2})", q.0, q.1))
                .collect::<Vec<_>>()
        );
        let t = env.step(&action, &mut obs)?;
        if let Some(outcome) = t.outcome {
            let pose = env.pose();
            println!(
                "{outcome:?} at ({:.3} {:.3} {:.3})",
                pose.x, pose.y, pose.theta
            );
            break;
        }
    }
    Ok(())
}
