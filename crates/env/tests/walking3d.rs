//! The open-loop walking engine walks the simulated robot (issue 7's must-show): 20 cycles on
//! the spot, forward at half the maximum step, turning and sideways, without falling.
//!
//! With the reference simulation's servos (Webots position control, `physics::ServoConfig`) the
//! robot walks upright: fused roll stays within about 0.15 rad and pitch within 0.2 rad of
//! the trunk's planned 0.106 rad. It covers a half to two thirds of what the 2D model promises
//! (the feet land short of their targets, since the servos lag): 2.1 m of 3.1 m forward,
//! 1.4 m of 2.1 m sideways, 8.3 rad of 15.3 rad turning. The open-loop walk has no heading
//! feedback; the policy closes that loop. Forward steps above about 0.11 m (70 % of the limit)
//! and turns near the 0.764 rad limit fall within a few cycles.

use env::footstep3d::robot::{FALL_THRESHOLD, SimRobot};
use physics::{Scene, WorldConfig};
use walk::{Footstep, Pose2, StepLimits, WalkParams, wrap_angle};

/// What 20 cycles of one double step did.
struct Walked {
    /// The final navigation pose (from the origin facing +x).
    pose: Pose2,
    /// The heading change summed over the cycles (not wrapped) [rad].
    turned: f64,
    /// The largest fused |roll| and |pitch| seen [rad].
    tilt: [f64; 2],
}

/// Walks `cycles` double steps of `step` for each foot from standing at the origin.
fn walk(step: Footstep, cycles: usize) -> Walked {
    let world = WorldConfig::default();
    // A double step is 0.509 s: 42–43 physics steps of the default 12 ms.
    let min_ticks = (0.509 / world.dt).floor() as u32;
    let mut robot = SimRobot::new(world, WalkParams::default()).unwrap();
    robot.reset(&Pose2::IDENTITY, &Scene::default()).unwrap();
    let mut tilt = [0.0f64; 2];
    let mut turned = 0.0;
    let mut heading = robot.pose().theta;
    for c in 0..cycles {
        let r = robot.double_step(step, step, None).unwrap();
        tilt = [tilt[0].max(r.max_tilt[0]), tilt[1].max(r.max_tilt[1])];
        assert!(!r.fell, "fell in cycle {c}: {r:?}");
        assert!(r.ticks >= min_ticks, "a double step is 0.509 s: {r:?}");
        let now = robot.pose().theta;
        turned += wrap_angle(now - heading);
        heading = now;
    }
    assert!(tilt[0] < FALL_THRESHOLD && tilt[1] < FALL_THRESHOLD);
    // Upright: the trunk walks pitched forward by 0.106 rad; the open-loop walk adds little.
    assert!(tilt[0] < 0.25 && tilt[1] < 0.3, "tilt {tilt:?}");
    Walked {
        pose: robot.pose(),
        turned,
        tilt,
    }
}

fn half_max(x: f64, y: f64, theta: f64) -> Footstep {
    let l = StepLimits::default();
    Footstep {
        x: 0.5 * x * l.x,
        y: 0.5 * y * l.y,
        theta: 0.5 * theta * l.theta,
    }
}

#[test]
fn walks_on_the_spot_twenty_cycles_without_drifting() {
    let w = walk(half_max(0.0, 0.0, 0.0), 20);
    let p = w.pose;
    assert!(p.x.hypot(p.y) < 0.1 && w.turned.abs() < 0.2, "{p:?}");
    assert!(w.tilt[0] < 0.1, "roll {:?}", w.tilt);
}

#[test]
fn walks_forward_twenty_cycles_at_half_the_maximum_step() {
    let w = walk(half_max(1.0, 0.0, 0.0), 20);
    // The 2D model advances 3.12 m; the simulated robot gets about two thirds as far.
    let p = w.pose;
    assert!(
        p.x > 1.6 && p.y.abs() < 0.5 && w.turned.abs() < 0.5,
        "{p:?} {}",
        w.turned
    );
}

#[test]
fn turns_twenty_cycles_at_half_the_maximum_step() {
    for dir in [1.0, -1.0] {
        let w = walk(half_max(0.0, 0.0, dir), 20);
        // On the spot, turning the commanded way: the 2D model turns 15.3 rad in 20 cycles,
        // the simulated robot a little over half of that.
        let p = w.pose;
        assert!(p.x.hypot(p.y) < 0.3, "{p:?}");
        assert!(dir * w.turned > 6.5, "turned {} rad", w.turned);
    }
}

#[test]
fn walks_sideways_twenty_cycles_at_half_the_maximum_step() {
    for dir in [1.0, -1.0] {
        let w = walk(half_max(0.0, dir, 0.0), 20);
        // The 2D model moves 2.06 m sideways.
        let p = w.pose;
        assert!(dir * p.y > 1.1 && p.x.abs() < 0.4, "{p:?}");
        assert!(w.turned.abs() < 0.5, "turned {} rad", w.turned);
    }
}
