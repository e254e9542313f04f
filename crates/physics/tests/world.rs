//! The "Must show" checks of the physics crate: model vs data, standing, servo step,
//! fused angles on the robot, determinism, rayon vs sequential.

use std::collections::BTreeSet;

use nalgebra::Vector2;
use physics::model::urdf_summary;
use physics::{
    JOINT_NAMES, ModelConfig, ModelVariant, NUM_JOINTS, Obstacle, PhysicsError, STAND_POSE, Scene,
    Sensors, ServoConfig, StepOutcome, World, WorldConfig, joint_index,
};
use rayon::prelude::*;

fn config(variant: ModelVariant) -> WorldConfig {
    WorldConfig {
        model: ModelConfig {
            variant,
            extra_mass_kg: 0.0,
        },
        ..WorldConfig::default()
    }
}

/// Standing pose with both legs bent by `a` (hip pitch a, knee 2a, ankle −a; right mirrored).
fn squat(a: f64) -> [f64; NUM_JOINTS] {
    let mut q = STAND_POSE;
    for (leg, sign) in [(0, 1.0), (6, -1.0)] {
        q[leg + 2] += sign * a;
        q[leg + 3] += sign * 2.0 * a;
        q[leg + 4] -= sign * a;
    }
    q
}

#[test]
fn model_mass_and_joints_match_the_urdf() {
    let data = urdf_summary().unwrap();
    assert_eq!(data.revolute_joints, 20);
    let names: BTreeSet<&str> = data.revolute_names.iter().map(String::as_str).collect();
    assert_eq!(names, JOINT_NAMES.iter().copied().collect::<BTreeSet<_>>());
    // NOTES-bitbots.md: 6.1167 kg in the URDF.
    assert!(
        (data.total_mass - 6.1167).abs() < 1e-3,
        "{}",
        data.total_mass
    );
    for (variant, moving, bodies) in [
        (ModelVariant::Legs12, 12, 13),
        (ModelVariant::Full20, 20, 21),
    ] {
        let world = World::new(config(variant)).unwrap();
        let mass = world.robot_mass();
        assert!(
            (mass - data.total_mass).abs() < 1e-4 * data.total_mass,
            "{variant:?}: simulated mass {mass} vs URDF {}",
            data.total_mass
        );
        assert_eq!(world.moving_joints().len(), moving, "{variant:?}");
        assert_eq!(world.robot_body_count(), bodies, "{variant:?}");
    }
    // The real robot's 7.5 kg with the extra-mass option.
    let heavy = World::new(WorldConfig {
        model: ModelConfig {
            variant: ModelVariant::Legs12,
            extra_mass_kg: 7.5 - data.total_mass,
        },
        ..WorldConfig::default()
    })
    .unwrap();
    assert!(
        (heavy.robot_mass() - 7.5).abs() < 1e-3,
        "{}",
        heavy.robot_mass()
    );
}

#[test]
fn joints_are_addressed_by_urdf_name_or_index() {
    assert_eq!(joint_index("LKnee").unwrap(), 3);
    assert_eq!(joint_index("HeadTilt").unwrap(), 19);
    assert!(matches!(
        joint_index("LeftKnee"),
        Err(PhysicsError::UnknownJoint(_))
    ));
    let mut world = World::new(WorldConfig::default()).unwrap();
    world.set_target_by_name("RKnee", -1.0).unwrap();
    assert_eq!(world.targets()[9], -1.0);
    // Targets are clamped to the URDF limits (RKnee: [-2.8, 0.2]).
    world.set_target(9, -5.0).unwrap();
    assert_eq!(world.targets()[9], -2.8);
    assert!(matches!(
        world.set_target(20, 0.0),
        Err(PhysicsError::JointIndex(20))
    ));
    let err = world.set_target(3, f64::NAN).unwrap_err().to_string();
    assert!(err.contains("LKnee"), "{err}");
}

#[test]
fn bad_configuration_and_scene_are_rejected_with_the_field_named() {
    let err = World::new(WorldConfig {
        dt: 0.0,
        ..WorldConfig::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(err.contains("dt"), "{err}");
    let mut world = World::new(WorldConfig::default()).unwrap();
    let scene = Scene {
        obstacles: vec![Obstacle {
            center: Vector2::new(1.0, 0.0),
            radius: -0.1,
            height: 0.5,
        }],
        ball: None,
    };
    let err = world
        .reset(Vector2::zeros(), 0.0, &scene)
        .unwrap_err()
        .to_string();
    assert!(err.contains("obstacles[0]"), "{err}");
    assert!(
        world
            .reset(Vector2::new(f64::INFINITY, 0.0), 0.0, &Scene::default())
            .is_err()
    );
}

#[test]
fn stands_ten_seconds_without_falling_or_drifting() {
    let mut world = World::new(WorldConfig::default()).unwrap();
    let (x, y, yaw) = (3.0, -2.0, 1.0);
    world
        .reset(Vector2::new(x, y), yaw, &Scene::default())
        .unwrap();
    let start = world.sensors();
    // The standing pose: soles level puts the torso at the walk's trunk pitch 0.1056 rad, its
    // origin 0.392 m above the ground (trunk height 0.3948 above the sole frames, which lie
    // 2.9 mm below the cleat spheres' bottoms).
    assert!(
        (start.fused.pitch - 0.1056).abs() < 2e-3,
        "{:?}",
        start.fused
    );
    assert!(start.fused.roll.abs() < 2e-3 && (start.fused.yaw - yaw).abs() < 1e-3);
    let torso = start.base_pose.translation.vector;
    assert!((torso.x - x).abs() < 1e-6 && (torso.y - y).abs() < 1e-6);
    assert!((torso.z - 0.392).abs() < 2e-3, "torso height {}", torso.z);

    let mut at_1s = start.clone();
    let mut max_tilt_change: f64 = 0.0;
    let steps = (10.0 / world.config().dt).round() as usize;
    for k in 1..=steps {
        assert_eq!(world.step(), StepOutcome::Ok, "step {k}");
        let s = world.sensors();
        max_tilt_change = max_tilt_change.max((s.fused.tilt() - start.fused.tilt()).abs());
        if k == steps / 10 {
            at_1s = s;
        }
    }
    let end = world.sensors();
    assert!((end.time - steps as f64 * world.config().dt).abs() < 1e-9 && end.time > 9.99);
    assert!(
        max_tilt_change < 0.01,
        "tilt changed by {max_tilt_change} rad"
    );
    let drift = (end.base_pose.translation.vector - at_1s.base_pose.translation.vector).norm();
    assert!(drift < 2e-3, "torso drifted {drift} m between 1 s and 10 s");
    let sag = (end.base_pose.translation.vector - start.base_pose.translation.vector).norm();
    assert!(sag < 5e-3, "torso moved {sag} m from the reset pose");
    for k in 0..2 {
        let slip =
            (end.sole_poses[k].translation.vector - start.sole_poses[k].translation.vector).norm();
        assert!(slip < 3e-3, "sole {k} slipped {slip} m");
        assert!(end.feet[k].touching, "foot {k} lost contact");
    }
    let weight = world.robot_mass() * 9.81;
    let support = end.feet[0].normal_force + end.feet[1].normal_force;
    assert!(
        (support - weight).abs() < 0.05 * weight,
        "feet carry {support} N of {weight} N"
    );
    assert!(end.joint_velocities.iter().all(|v| v.abs() < 0.01));
}

/// Webots position control (the default servo): on a hanging robot, the joint follows a
/// target step like Webots' motor, `q̇ = clamp(P·(target − q), ±maxVelocity)` — at the speed
/// limit while the error is large, then a first-order lag of 1/P = 0.1 s. Checked against that
/// law integrated per step, for a knee step that starts at the speed limit and a hip step that
/// does not. The law changes speed instantly; the joint needs two or three steps to get there
/// under its torque limit, which puts it up to 0.02 rad behind.
#[test]
fn webots_servo_follows_the_velocity_law_of_webots_position_control() {
    let mut world = World::new(WorldConfig {
        fixed_base: true,
        ..WorldConfig::default()
    })
    .unwrap();
    let ServoConfig::Webots { p_gain, .. } = world.config().servo else {
        panic!("the default servo is Webots' position control");
    };
    let dt = world.config().dt;
    for (joint, step, speed_limit) in [("LKnee", 0.6, 3.87), ("RHipRoll", -0.3, 5.76)] {
        world
            .reset(Vector2::zeros(), 0.0, &Scene::default())
            .unwrap();
        let i = joint_index(joint).unwrap();
        let target = STAND_POSE[i] + step;
        world.set_target(i, target).unwrap();
        let mut model = world.sensors().joint_positions[i];
        let (mut worst, mut top_speed) = (0.0f64, 0.0f64);
        let mut errors = Vec::new();
        for _ in 0..((0.5 / dt).round() as usize) {
            assert_eq!(world.step(), StepOutcome::Ok);
            model += dt * (p_gain * (target - model)).clamp(-speed_limit, speed_limit);
            let s = world.sensors();
            worst = worst.max((s.joint_positions[i] - model).abs());
            top_speed = top_speed.max(s.joint_velocities[i].abs());
            errors.push(target - s.joint_positions[i]);
        }
        assert!(worst < 0.03, "{joint}: {worst} rad off the Webots law");
        // The knee's 0.6 rad needs the speed limit (P·0.6 = 6 > 3.87 rad/s) and reaches it;
        // the hip's 0.3 rad starts at 3 rad/s, below its 5.76.
        assert!(
            top_speed <= speed_limit * 1.001,
            "{joint}: {top_speed} rad/s"
        );
        if joint == "LKnee" {
            assert!(top_speed > 0.98 * speed_limit, "{joint}: {top_speed} rad/s");
        } else {
            assert!(top_speed < 0.6 * speed_limit, "{joint}: {top_speed} rad/s");
        }
        // Off the limit, the error decays by e^-1 per 1/P = 0.1 s (from 0.2 s to 0.3 s).
        let at = |t: f64| errors[(t / dt).round() as usize - 1];
        let (e1, e2) = (at(0.2), at(0.3));
        let decay = e2 / e1;
        assert!((decay - (-1.0f64).exp()).abs() < 0.04, "{joint}: {decay}");
        // By the law the knee is 0.387·e^-4.5 = 0.004 rad short after 0.5 s.
        let err = errors[errors.len() - 1];
        assert!(err.abs() < 0.01, "{joint} error after 0.5 s: {err}");
    }
}

/// The stiff PD servo, documented in `ServoConfig::Pd`: on a hanging robot a 0.3 rad knee step
/// (XH540: 12.9 N m, 3.87 rad/s) settles to within 0.01 rad in ≤ 0.15 s and to within
/// 0.005 rad after 0.5 s, never faster than the speed limit and without overshoot > 0.01 rad.
#[test]
fn pd_servo_reaches_a_step_target_within_the_documented_time() {
    let mut world = World::new(WorldConfig {
        fixed_base: true,
        servo: ServoConfig::stiff_pd(),
        ..WorldConfig::default()
    })
    .unwrap();
    let dt = world.config().dt;
    for joint in ["LKnee", "RHipRoll"] {
        world
            .reset(Vector2::zeros(), 0.0, &Scene::default())
            .unwrap();
        let i = joint_index(joint).unwrap();
        let q0 = world.sensors().joint_positions[i];
        let target = STAND_POSE[i] + 0.3;
        world.set_target(i, target).unwrap();
        let speed_limit = if joint == "LKnee" { 3.87 } else { 5.76 };
        let mut settled_at = None;
        for k in 1..=((0.5 / dt).round() as usize) {
            assert_eq!(world.step(), StepOutcome::Ok);
            let q = world.sensors().joint_positions[i];
            let t = k as f64 * dt;
            assert!(
                q - q0 <= speed_limit * t + 0.01,
                "{joint} at {t} s: {q} moved too fast"
            );
            assert!(q - target < 0.01, "{joint} overshoots: {q}");
            match ((q - target).abs() <= 0.01, settled_at) {
                (true, None) => settled_at = Some(t),
                (false, _) => settled_at = None,
                _ => {}
            }
        }
        let settled_at = settled_at.unwrap_or(f64::INFINITY);
        assert!(settled_at <= 0.15, "{joint} settled at {settled_at} s");
        let end = world.sensors();
        let err = end.joint_positions[i] - target;
        assert!(err.abs() < 0.005, "{joint} error after 0.5 s: {err}");
        // Hanging 0.1 m up, neither foot touches the ground.
        assert!(
            end.feet
                .iter()
                .all(|f| !f.touching && f.normal_force == 0.0)
        );
    }
}

/// Runs 1 s of squatting with a ball and an obstacle nearby and returns the final state.
fn squat_run(world: &mut World, phase: f64) -> (Sensors, Option<nalgebra::Vector3<f64>>) {
    let dt = world.config().dt;
    for k in 0..((1.0 / dt).round() as usize) {
        let t = k as f64 * dt;
        let a = 0.1 * (std::f64::consts::TAU * 2.0 * t + phase).sin();
        world.set_targets(&squat(a)).unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
    }
    (world.sensors(), world.ball_position())
}

fn scene_around(x: f64) -> Scene {
    Scene {
        obstacles: vec![Obstacle {
            center: Vector2::new(x + 0.6, 0.3),
            radius: 0.1,
            height: 0.6,
        }],
        ball: Some(Vector2::new(x + 0.25, -0.05)),
    }
}

#[test]
fn two_runs_give_identical_states() {
    let run = || {
        let mut world = World::new(WorldConfig::default()).unwrap();
        world
            .reset(Vector2::new(0.5, 0.2), 0.3, &scene_around(0.5))
            .unwrap();
        squat_run(&mut world, 0.0)
    };
    let (a, ball_a) = run();
    let (b, ball_b) = run();
    assert_eq!(a, b);
    assert_eq!(ball_a, ball_b);
    // The ball settles on the turf.
    let ball = ball_a.unwrap();
    assert!((ball.z - 0.07).abs() < 2e-3, "ball at {ball:?}");
    // A reset world replays the same run too.
    let mut world = World::new(WorldConfig::default()).unwrap();
    squat_run(&mut world, 1.0);
    world
        .reset(Vector2::new(0.5, 0.2), 0.3, &scene_around(0.5))
        .unwrap();
    assert_eq!(squat_run(&mut world, 0.0).0, a);
}

#[test]
fn worlds_on_rayon_equal_sequential_runs() {
    let make = |i: usize| {
        let mut world = World::new(WorldConfig::default()).unwrap();
        let x = i as f64;
        world
            .reset(Vector2::new(x, 0.0), 0.2 * i as f64, &scene_around(x))
            .unwrap();
        world
    };
    let n = 4;
    let mut sequential: Vec<World> = (0..n).map(make).collect();
    let expected: Vec<_> = sequential
        .iter_mut()
        .enumerate()
        .map(|(i, w)| squat_run(w, i as f64))
        .collect();
    let mut parallel: Vec<World> = (0..n).map(make).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let got: Vec<_> = pool.install(|| {
        parallel
            .par_iter_mut()
            .enumerate()
            .map(|(i, w)| squat_run(w, i as f64))
            .collect()
    });
    assert_eq!(got, expected);
    // Different inputs give different states (the comparison above is not vacuous).
    assert_ne!(expected[0].0.joint_positions, expected[1].0.joint_positions);
}

#[test]
fn full_model_stands_and_moves_its_arms() {
    let mut world = World::new(config(ModelVariant::Full20)).unwrap();
    let shoulder = joint_index("LShoulderPitch").unwrap();
    world
        .set_target(shoulder, STAND_POSE[shoulder] - 0.5)
        .unwrap();
    assert_eq!(world.step_for(1.0), StepOutcome::Ok);
    let s = world.sensors();
    assert!((s.joint_positions[shoulder] - (STAND_POSE[shoulder] - 0.5)).abs() < 0.01);
    assert!(s.fused.tilt() < 0.2 && s.feet.iter().all(|f| f.touching));
    // In the 12-joint model the same target is stored but the arm stays welded: the robot
    // moves exactly as one never given the target (a moving arm would shift the torso and
    // the load on the feet).
    let mut legs = World::new(WorldConfig::default()).unwrap();
    legs.set_target(shoulder, STAND_POSE[shoulder] - 0.5)
        .unwrap();
    assert_eq!(legs.step_for(0.5), StepOutcome::Ok);
    let mut untouched = World::new(WorldConfig::default()).unwrap();
    assert_eq!(untouched.step_for(0.5), StepOutcome::Ok);
    let (a, b) = (legs.sensors(), untouched.sensors());
    assert_eq!(a.base_pose, b.base_pose);
    assert_eq!(a.sole_poses, b.sole_poses);
    assert_eq!(
        a.feet.map(|f| f.normal_force),
        b.feet.map(|f| f.normal_force)
    );
    assert_eq!(a.joint_positions[shoulder], STAND_POSE[shoulder]);
}

#[test]
fn robot_collides_with_obstacles_and_the_ball() {
    let run = |scene: &Scene| {
        let mut world = World::new(WorldConfig::default()).unwrap();
        world.reset(Vector2::zeros(), 0.0, scene).unwrap();
        let start_ball = world.ball_position();
        assert_eq!(world.step_for(0.5), StepOutcome::Ok);
        (world.sensors(), start_ball, world.ball_position())
    };
    let (free, _, _) = run(&Scene::default());
    // A ball dropped into the left foot is pushed out of it.
    let foot = free.sole_poses[0].translation.vector;
    let (_, ball_start, ball_end) = run(&Scene {
        obstacles: vec![],
        ball: Some(Vector2::new(foot.x, foot.y)),
    });
    let moved = (ball_end.unwrap() - ball_start.unwrap()).xy().norm();
    assert!(moved > 0.02, "ball moved only {moved} m out of the foot");
    // A post just in front of the robot is felt: shoved forward into it, the torso stops
    // at it, where the free robot topples on.
    // Returns how far forward the torso got and in how many steps the robot touched the post.
    let shove = |scene: &Scene| {
        let mut world = World::new(WorldConfig::default()).unwrap();
        world.reset(Vector2::zeros(), 0.0, scene).unwrap();
        world.step_for(0.5);
        assert!(!world.robot_touches_obstacle(), "touching before the push");
        world.push(nalgebra::Vector3::new(3.0, 0.0, 0.0)).unwrap();
        let (mut furthest, mut touching): (f64, usize) = (0.0, 0);
        for _ in 0..((1.5 / world.config().dt).round() as usize) {
            world.step();
            furthest = furthest.max(world.sensors().base_pose.translation.x);
            touching += usize::from(world.robot_touches_obstacle());
        }
        (furthest, touching)
    };
    let post = |x: f64| Scene {
        obstacles: vec![Obstacle {
            center: Vector2::new(x, 0.0),
            radius: 0.06,
            height: 1.0,
        }],
        ball: None,
    };
    // The robot's collision boxes reach 0.129 m ahead of the torso origin; the post's surface
    // stands 3 cm beyond.
    let ((open, _), (blocked, touching)) =
        (shove(&Scene::default()), shove(&post(0.129 + 0.03 + 0.06)));
    assert!(open > 0.3, "the free robot went only {open} m");
    assert!(
        blocked < 0.05,
        "the post let the torso reach x = {blocked} m"
    );
    assert!(
        touching > 0,
        "the robot never touched the post it stopped at"
    );
    // A post 0.3 m behind the robot's back (0.161 m behind the torso origin) is never
    // touched by the robot shoved forward.
    assert_eq!(shove(&post(-(0.161 + 0.3 + 0.06))).1, 0);
    // A post through the front of the torso, where no post could stand, does not shove the
    // robot: the parts inside it pass through until they are out.
    let (inside, _, _) = run(&post(0.12));
    let moved = (inside.base_pose.translation.vector - free.base_pose.translation.vector).norm();
    assert!(
        moved < 1e-3,
        "a post the robot started inside moved it {moved} m"
    );
    // Nor do those parts count as touching it while they pass.
    let mut world = World::new(WorldConfig::default()).unwrap();
    world.reset(Vector2::zeros(), 0.0, &post(0.12)).unwrap();
    world.step();
    assert!(!world.robot_touches_obstacle());
}

/// A push is a one-step shove of the torso: right after it the torso moves the pushed way; a
/// small one is absorbed, a large one topples the standing robot; a non-finite one is refused.
#[test]
fn pushes_shove_the_torso_and_large_ones_topple_the_robot() {
    let mut world = World::new(WorldConfig::default()).unwrap();
    let dt = world.config().dt;
    let mut run = |impulse: nalgebra::Vector3<f64>| {
        world
            .reset(Vector2::zeros(), 0.0, &Scene::default())
            .unwrap();
        world.step_for(0.5);
        world.push(impulse).unwrap();
        assert_eq!(world.step(), StepOutcome::Ok);
        let v = world.sensors().base_linear_velocity;
        let mut max_tilt: f64 = 0.0;
        for _ in 0..((2.0 / dt).round() as usize) {
            world.step();
            max_tilt = max_tilt.max(world.sensors().fused.tilt());
        }
        (v, max_tilt)
    };
    let (still, tilt) = run(nalgebra::Vector3::zeros());
    assert!(still.norm() < 0.01 && tilt < 0.2, "{still:?} {tilt}");
    // 0.5 N s sideways would give the free 6.1 kg robot 0.08 m/s; the feet's friction takes
    // some of it within the step.
    let (v, tilt) = run(nalgebra::Vector3::new(0.0, 0.5, 0.0));
    assert!(v.y > 0.02 && v.y > 5.0 * v.x.abs(), "{v:?}");
    assert!(tilt < 0.5, "a small push toppled the robot: {tilt}");
    let (v, tilt) = run(nalgebra::Vector3::new(-8.0, 0.0, 0.0));
    assert!(v.x < -0.5, "{v:?}");
    assert!(tilt > 0.8, "an 8 N s push left the robot standing: {tilt}");
    let bad = world.push(nalgebra::Vector3::new(f64::NAN, 0.0, 0.0));
    assert!(bad.unwrap_err().to_string().contains("finite"));
}
