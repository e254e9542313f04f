//! A push acts at its phase of the double step for its duration; a physics blow-up ends the
//! double step with its own report, not as a fall (the task turns it into `Outcome::BlowUp`:
//! `footstep::task` tests).

use env::footstep3d::randomisation::{Push, Pushes};
use env::footstep3d::robot::SimRobot;
use env::{Env, Footstep3d, Footstep3dConfig, Outcome, Scenario, ScenarioEnv};
use nalgebra::Vector3;
use physics::{Scene, WorldConfig};
use walk::{Footstep, Pose2, WalkParams};

/// The torso's sideways velocity at the end of the second double step on the spot, pushed
/// sideways by 2 N s in that step as `push` says.
fn sideways_velocity_after(phase: f64, duration: f64) -> (f64, u32) {
    let mut robot = SimRobot::new(WorldConfig::default(), WalkParams::default()).unwrap();
    robot.reset(&Pose2::IDENTITY, &Scene::default()).unwrap();
    let still = Footstep::default();
    robot.double_step(still, still, None).unwrap();
    let push = Push {
        impulse: Vector3::new(0.0, 2.0, 0.0),
        phase,
        duration,
    };
    let r = robot.double_step(still, still, Some(push)).unwrap();
    (
        robot.world().sensors().base_linear_velocity.y,
        r.pushed_ticks,
    )
}

#[test]
fn a_push_acts_at_its_phase_for_its_duration() {
    // A one-step shove in the last ticks leaves the torso moving sideways at about the
    // 0.33 m/s that 2 N s gives 6.1 kg; one at the start has been absorbed by the end.
    let (late, late_ticks) = sideways_velocity_after(0.97, 0.0);
    let (early, early_ticks) = sideways_velocity_after(0.0, 0.0);
    assert_eq!((late_ticks, early_ticks), (1, 1));
    assert!(late > 0.2, "late push: {late} m/s");
    assert!(
        early.abs() < 0.5 * late,
        "early push: {early} m/s, late {late} m/s"
    );
    // A 0.1 s push lasts 0.1 s rounded to whole physics steps (8 of the default 12 ms); one
    // starting near the end is cut short.
    let full = (0.1 / WorldConfig::default().dt).round() as u32;
    assert_eq!(sideways_velocity_after(0.2, 0.1).1, full);
    let (_, cut) = sideways_velocity_after(0.95, 0.1);
    assert!((1..full).contains(&cut), "{cut}");
}

#[test]
fn pushes_come_at_seeded_phases_from_the_environment() {
    let run = |seed| {
        let mut config = Footstep3dConfig::new(false, false);
        config.options.randomisation.pushes = Some(Pushes {
            probability: 1.0,
            impulse_ns: [0.5, 0.5],
            duration_s: 0.05,
        });
        let mut env = Footstep3d::new(config).unwrap();
        let mut obs = vec![0.0; env.spec().observation.dim()];
        env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), seed, &mut obs)
            .unwrap();
        env.step(&[0.0; 6], &mut obs).unwrap();
        env.step(&[0.0; 6], &mut obs).unwrap();
        env.pose()
    };
    assert_eq!(run(3), run(3));
    assert_ne!(run(3), run(4));
}

#[test]
fn a_blow_up_is_its_own_outcome() {
    // 10 000 N s on a 6.1 kg torso: a runaway velocity the physics reports as a blow-up.
    let mut robot = SimRobot::new(WorldConfig::default(), WalkParams::default()).unwrap();
    robot.reset(&Pose2::IDENTITY, &Scene::default()).unwrap();
    let push = Push {
        impulse: Vector3::new(1e4, 0.0, 0.0),
        phase: 0.5,
        duration: 0.0,
    };
    let r = robot
        .double_step(Footstep::default(), Footstep::default(), Some(push))
        .unwrap();
    assert!(r.blew_up && !r.fell, "{r:?}");
    assert!(robot.fallen(), "a blown-up robot cannot walk on");
    // 100 N s, the largest push a configuration may ask for, is a fall, not a blow-up.
    let mut config = Footstep3dConfig::new(false, false);
    config.options.randomisation.pushes = Some(Pushes {
        probability: 1.0,
        impulse_ns: [100.0, 100.0],
        duration_s: 0.0,
    });
    let mut env = Footstep3d::new(config).unwrap();
    let mut obs = vec![0.0; env.spec().observation.dim()];
    env.reset_to(Scenario::open(Pose2::new(1.0, 0.0, 0.0)), 1, &mut obs)
        .unwrap();
    let t = env.step(&[0.0; 6], &mut obs).unwrap();
    assert_eq!(t.outcome, Some(Outcome::Fall), "{t:?}");
}

/// How many of 48 pushes of `impulse` N s (8 directions × 6 phases, 50 ms each, in the second
/// double step) topple the robot walking on the spot within four double steps.
fn falls_walking_on_the_spot(impulse: f64) -> usize {
    (0..48)
        .filter(|k| {
            let mut robot = SimRobot::new(WorldConfig::default(), WalkParams::default()).unwrap();
            robot.reset(&Pose2::IDENTITY, &Scene::default()).unwrap();
            let still = Footstep::default();
            robot.double_step(still, still, None).unwrap();
            let a = (k % 8) as f64 * std::f64::consts::TAU / 8.0;
            let push = Push {
                impulse: Vector3::new(impulse * a.cos(), impulse * a.sin(), 0.0),
                phase: (k / 8) as f64 / 6.0,
                duration: 0.05,
            };
            let mut fell = robot.double_step(still, still, Some(push)).unwrap().fell;
            for _ in 0..3 {
                fell = fell || robot.double_step(still, still, None).unwrap().fell;
            }
            fell
        })
        .count()
}

/// The pushes of the 3D recipe's randomisation (`crates/ppo/configs/footstep3d-recipe.toml`)
/// go up to 1.5 N s, the largest the open-loop walk survives: it has no balance feedback, and
/// a footstep policy acts only between double steps, so a larger push mid-step is the walking
/// engine's to absorb, not the policy's. Measured 2026-12-22: 0 of 48 fall at 1.5 N s, 3 at
/// 2, 14 at 2.5, 33 at 3.
#[test]
fn the_walk_survives_every_push_up_to_1_5_newton_seconds_but_not_3() {
    assert_eq!(falls_walking_on_the_spot(1.5), 0);
    assert!(falls_walking_on_the_spot(3.0) > 24);
}
