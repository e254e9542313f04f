//! A restored [`WorldSnapshot`] steps on bit-identically to the world it was taken from.

use nalgebra::Vector2;
use physics::{
    JointSolver, Obstacle, STAND_POSE, Scene, StepOutcome, World, WorldConfig, WorldSnapshot,
    joint_index,
};
use std::time::Instant;

/// Where the ball lies: overlapping the left foot's toe, so the contact pushes it and the
/// robot's motion keeps it rolling.
const BALL: [f64; 2] = [0.13, 0.086];

/// A cylinder that the ball rests against, and one that the robot's back-left corner starts
/// 9 cm deep in (its parts inside pass through it until they are out).
fn scene() -> Scene {
    Scene {
        obstacles: vec![
            Obstacle {
                center: Vector2::new(BALL[0] + 0.07 + 0.1, BALL[1]),
                radius: 0.1,
                height: 0.5,
            },
            Obstacle {
                center: Vector2::new(-0.25, 0.27),
                radius: 0.245,
                height: 1.0,
            },
        ],
        ball: Some(Vector2::from(BALL)),
    }
}

/// Squat targets at tick `k`: knees and hips bending and stretching, ankles leaning forward,
/// so the feet press and shift on the ground and the toes roll against the ball.
fn squat(world: &mut World, k: u32) {
    let phase = f64::from(k) * 0.008 * std::f64::consts::TAU * 1.5;
    let depth = 0.25 * (1.0 - phase.cos());
    let mut q = STAND_POSE;
    for (name, gain) in [
        ("LKnee", 1.0),
        ("RKnee", -1.0),
        ("LHipPitch", -0.5),
        ("RHipPitch", 0.5),
        ("LAnklePitch", -0.6),
        ("RAnklePitch", 0.6),
    ] {
        let i = joint_index(name).unwrap();
        q[i] += gain * depth;
    }
    world.set_targets(&q).unwrap();
}

/// Steps both worlds `ticks` times from tick `from`, requiring identical sensors after each;
/// returns the mean total normal force on the feet (N).
fn step_both(a: &mut World, b: &mut World, from: u32, ticks: u32) -> f64 {
    let mut force = 0.0;
    for k in from..from + ticks {
        squat(a, k);
        squat(b, k);
        assert_eq!(a.step(), StepOutcome::Ok, "tick {k}");
        assert_eq!(b.step(), StepOutcome::Ok, "tick {k}");
        let (sa, sb) = (a.sensors(), b.sensors());
        // Every field, compared with == (no tolerance).
        assert_eq!(sa.time, sb.time, "tick {k}");
        assert_eq!(sa.base_pose, sb.base_pose, "tick {k}");
        assert_eq!(sa.base_linear_velocity, sb.base_linear_velocity, "tick {k}");
        assert_eq!(
            sa.base_angular_velocity, sb.base_angular_velocity,
            "tick {k}"
        );
        assert_eq!(sa.imu_orientation, sb.imu_orientation, "tick {k}");
        assert_eq!(sa.imu_angular_velocity, sb.imu_angular_velocity, "tick {k}");
        assert_eq!(sa.fused, sb.fused, "tick {k}");
        assert_eq!(sa.sole_poses, sb.sole_poses, "tick {k}");
        assert_eq!(sa.feet, sb.feet, "tick {k}");
        assert_eq!(sa.joint_positions, sb.joint_positions, "tick {k}");
        assert_eq!(sa.joint_velocities, sb.joint_velocities, "tick {k}");
        assert_eq!(sa, sb, "tick {k}");
        assert_eq!(a.ball_position(), b.ball_position(), "tick {k}");
        force += sa.feet.iter().map(|f| f.normal_force).sum::<f64>();
    }
    force / f64::from(ticks)
}

/// Steps a world `n` ticks, snapshots it through JSON into a fresh world, and checks `m`
/// more ticks of both.
fn round_trip(config: WorldConfig, n: u32, m: u32) {
    let mut world = World::new(config.clone()).unwrap();
    world.reset(Vector2::new(0.0, 0.0), 0.0, &scene()).unwrap();
    for k in 0..n {
        squat(&mut world, k);
        assert_eq!(world.step(), StepOutcome::Ok, "tick {k}");
    }
    let ball_before = world.ball_position().unwrap();

    let start = Instant::now();
    let snapshot = world.snapshot().unwrap();
    let json = serde_json::to_string(&snapshot).unwrap();
    let saved = start.elapsed();
    let start = Instant::now();
    let back: WorldSnapshot = serde_json::from_str(&json).unwrap();
    let mut restored = World::new(config).unwrap();
    let built = start.elapsed();
    restored.restore(&back).unwrap();
    let loaded = start.elapsed();
    eprintln!(
        "{:?}: snapshot {} rapier bytes, {} JSON bytes; save {saved:?}, load {loaded:?} \
         (of which World::new {built:?})",
        restored.config().joint_solver,
        snapshot.rapier_bytes(),
        json.len(),
    );
    assert_eq!(back, snapshot);
    assert_eq!(restored.time(), world.time());
    assert_eq!(restored.sensors(), world.sensors());

    let force = step_both(&mut world, &mut restored, n, m);
    // The scene was live: the feet carried weight (the robot weighs about 60 N; the impulse
    // joints let it bob, so less of it on average) and the ball was pushed.
    assert!(force > 10.0, "mean foot force {force} N");
    let ball_after = world.ball_position().unwrap();
    assert!(
        (ball_after - ball_before).norm() > 1e-4,
        "the ball did not move: {ball_before:?} -> {ball_after:?}"
    );
}

#[test]
fn a_restored_multibody_world_steps_on_bit_identically() {
    round_trip(WorldConfig::default(), 150, 150);
}

#[test]
fn a_restored_impulse_joint_world_steps_on_bit_identically() {
    let config = WorldConfig {
        joint_solver: JointSolver::Impulse,
        dt: 0.002,
        solver_iterations: 1,
        ..WorldConfig::default()
    };
    round_trip(config, 300, 200);
}

#[test]
fn a_snapshot_of_another_configuration_or_damaged_data_is_refused_with_the_reason() {
    let mut world = World::new(WorldConfig::default()).unwrap();
    world.reset(Vector2::zeros(), 0.0, &scene()).unwrap();
    world.step_for(0.1);
    let snapshot = world.snapshot().unwrap();

    let mut other = World::new(WorldConfig {
        dt: 0.004,
        ground_friction: 0.7,
        ..WorldConfig::default()
    })
    .unwrap();
    let before = other.sensors();
    let e = other.restore(&snapshot).unwrap_err().to_string();
    assert!(
        e.contains("another configuration")
            && e.contains(&format!(
                "dt: saved {}, this world 0.004",
                WorldConfig::default().dt
            ))
            && e.contains("ground_friction: saved 0.5, this world 0.7")
            && !e.contains("solver_iterations"),
        "{e}"
    );
    assert_eq!(
        other.sensors(),
        before,
        "a refused snapshot leaves the world as it was"
    );

    let mut json = serde_json::to_value(&snapshot).unwrap();
    json["rapier"] = serde_json::Value::String("AAAA".into());
    let damaged: WorldSnapshot = serde_json::from_value(json.clone()).unwrap();
    let e = world.restore(&damaged).unwrap_err().to_string();
    assert!(e.contains("rapier state is damaged"), "{e}");
    json["rapier"] = serde_json::Value::String("not base64!".into());
    let e = serde_json::from_value::<WorldSnapshot>(json)
        .unwrap_err()
        .to_string();
    assert!(e.contains("not base64"), "{e}");
}
