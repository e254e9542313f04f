//! The walking engine through its public API: landing, the 2D footstep model, continuity,
//! velocity mode, the state machine and the joint targets.

use nalgebra::{Isometry3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use walk::{
    EngineError, Feet, Foot, Footstep, LegKinematics, Pose2, Velocity, WalkEngine, WalkOutput,
    WalkParams, WalkState, Walker, footstep_from_velocity, wrap_angle,
};

const DT: f64 = 0.002;

fn engine() -> WalkEngine {
    WalkEngine::new(WalkParams::default()).unwrap()
}

/// Runs until the current step ends exactly (starting the next one first if the engine sits at
/// a step's end) and returns the plan at that instant.
fn run_to_step_end(engine: &mut WalkEngine) -> WalkOutput {
    let mut out = engine.update(DT).unwrap();
    while engine.time_to_step_end() > 0.0 {
        out = engine.update(DT.min(engine.time_to_step_end())).unwrap();
    }
    out
}

/// (x, y, yaw) of a 3D pose; also asserts that it lies flat on the ground.
fn flat(p: &Isometry3<f64>) -> Pose2 {
    let (roll, pitch, yaw) = p.rotation.euler_angles();
    let z = p.translation.vector.z;
    assert!(
        z.abs() < 1e-12 && roll.abs() < 1e-12 && pitch.abs() < 1e-12,
        "not flat: {p:?}"
    );
    Pose2::new(p.translation.vector.x, p.translation.vector.y, yaw)
}

fn assert_pose_eq(a: &Pose2, b: &Pose2, tol: f64, what: &str) {
    let ok = (a.x - b.x).abs() <= tol
        && (a.y - b.y).abs() <= tol
        && wrap_angle(a.theta - b.theta).abs() <= tol;
    assert!(ok, "{what}: {a:?} != {b:?}");
}

fn random_action(rng: &mut Xoshiro256PlusPlus) -> [f64; 6] {
    std::array::from_fn(|_| rng.random_range(-1.0..=1.0))
}

/// A step that flies `foot`: runs step ends until one where `foot` just landed while walking.
fn run_until_landed(engine: &mut WalkEngine, foot: Foot) -> WalkOutput {
    for _ in 0..8 {
        let out = run_to_step_end(engine);
        let walking = matches!(out.state, WalkState::StartStep | WalkState::Walking);
        if walking && out.flying() == foot {
            return out;
        }
    }
    panic!("the {foot:?} foot never stepped");
}

#[test]
fn flying_foot_lands_exactly_on_the_commanded_footstep() {
    let mut e = engine();
    let steps = [
        (
            Foot::Left,
            Footstep {
                x: 0.1,
                y: 0.03,
                theta: 0.4,
            },
        ),
        (
            Foot::Right,
            Footstep {
                x: -0.05,
                y: -0.1,
                theta: -0.7,
            },
        ),
        (
            Foot::Left,
            Footstep {
                x: 0.156,
                y: -0.02,
                theta: 0.0,
            },
        ),
        (
            Foot::Right,
            Footstep {
                x: 0.0,
                y: 0.0,
                theta: 0.764,
            },
        ),
    ];
    for (foot, step) in steps {
        e.push_footstep(foot, step).unwrap();
    }
    let geometry = *e.geometry();
    for (foot, step) in steps {
        let out = run_until_landed(&mut e, foot);
        // Relative to the support foot: exactly the spec §1 placement, flat on the ground.
        let want = geometry.place(&Pose2::IDENTITY, foot, &step);
        assert_pose_eq(&flat(&out.support_to_flying), &want, 1e-12, "landing");
    }
}

#[test]
fn landed_feet_agree_with_the_2d_double_step() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let mut e = engine();
    let geometry = *e.geometry();
    let mut feet = Feet::standing(geometry.foot_distance);
    for _ in 0..12 {
        let a = random_action(&mut rng);
        e.push_footstep(Foot::Left, geometry.scale([a[0], a[1], a[2]]))
            .unwrap();
        e.push_footstep(Foot::Right, geometry.scale([a[3], a[4], a[5]]))
            .unwrap();
        let out = run_until_landed(&mut e, Foot::Right);
        feet = geometry.double_step(&feet, &a);
        let planned = e.planned_feet();
        for foot in [Foot::Left, Foot::Right] {
            let from_3d = flat(&out.foot_in_world(foot));
            assert_pose_eq(&from_3d, &feet.foot(foot), 1e-9, "3D pose vs 2D");
            assert_pose_eq(&planned.foot(foot), &feet.foot(foot), 1e-9, "planned vs 2D");
        }
    }
}

/// World-frame positions and rotations of the trunk and both soles.
fn world_poses(out: &WalkOutput) -> [Isometry3<f64>; 3] {
    [
        out.trunk_in_world(),
        out.foot_in_world(Foot::Left),
        out.foot_in_world(Foot::Right),
    ]
}

#[test]
fn trajectories_are_continuous_in_position_and_velocity_across_steps() {
    let dt = 1e-4;
    let mut e = engine();
    e.set_velocity(Velocity::new(0.2, 0.06, 0.5)).unwrap();
    let mut history: Vec<[Isometry3<f64>; 3]> = vec![world_poses(&e.update(0.0).unwrap())];
    let mut boundaries = 0;
    let mut last_support = e.support();
    let mut t = 0.0;
    while t < 3.0 {
        if (2.0..2.0 + dt).contains(&t) {
            e.stop();
        }
        let out = e.update(dt).unwrap();
        if out.support != last_support {
            boundaries += 1;
            last_support = out.support;
        }
        history.push(world_poses(&out));
        t += dt;
    }
    assert_eq!(
        e.state(),
        WalkState::Idle,
        "stopped within 1 s of the request"
    );
    assert!(boundaries >= 10, "{boundaries} support switches");
    // Bounded velocity and acceleration from finite differences: a jump in position (> 1e-3 m
    // per tick) or in velocity (> 0.02 m/s or rad/s per tick) would exceed these bounds.
    // (The boundary test below checks velocities at the step ends much more tightly.)
    let (v_max, a_max) = (10.0, 200.0);
    for (k, w) in history.windows(3).enumerate() {
        for body in [0, 1, 2] {
            let p: [Vector3<f64>; 3] = std::array::from_fn(|i| w[i][body].translation.vector);
            let v1 = (p[1] - p[0]) / dt;
            let v2 = (p[2] - p[1]) / dt;
            assert!(
                v2.norm() < v_max,
                "tick {k} body {body}: speed {}",
                v2.norm()
            );
            assert!(
                (v2 - v1).norm() / dt < a_max,
                "tick {k} body {body}: accel {}",
                (v2 - v1).norm() / dt
            );
            let r: [_; 3] = std::array::from_fn(|i| w[i][body].rotation);
            let w1 = (r[1] * r[0].inverse()).scaled_axis() / dt;
            let w2 = (r[2] * r[1].inverse()).scaled_axis() / dt;
            assert!(
                w2.norm() < v_max,
                "tick {k} body {body}: rate {}",
                w2.norm()
            );
            let alpha = (w2 - w1) / dt;
            assert!(
                alpha.norm() < a_max,
                "tick {k} body {body}: angular acceleration {alpha:?}"
            );
        }
    }
}

/// Linear and angular velocity of each body between two plans `h` seconds apart.
fn velocities(a: &WalkOutput, b: &WalkOutput, h: f64) -> [(Vector3<f64>, Vector3<f64>); 3] {
    let (pa, pb) = (world_poses(a), world_poses(b));
    std::array::from_fn(|i| {
        let v = (pb[i].translation.vector - pa[i].translation.vector) / h;
        let w = (pb[i].rotation * pa[i].rotation.inverse()).scaled_axis() / h;
        (v, w)
    })
}

#[test]
fn the_next_step_starts_where_and_as_fast_as_the_last_one_ended() {
    let h = 1e-6;
    for v in [
        Velocity::new(0.15, -0.05, -0.4),
        Velocity::new(-0.1, 0.08, 0.6),
    ] {
        let mut e = engine();
        e.set_velocity(v).unwrap();
        for k in 0..10 {
            if k == 7 {
                e.stop();
            }
            e.update(DT).unwrap();
            while e.time_to_step_end() > DT + 10.0 * h {
                e.update(DT).unwrap();
            }
            let before = e.update(e.time_to_step_end() - h).unwrap();
            let end = e.update(h).unwrap();
            assert_eq!(e.time_to_step_end(), 0.0);
            // The first instant of the next step (which switches the support foot).
            let start = e.update(h).unwrap();
            if start.state != WalkState::Idle {
                assert_ne!(end.support, start.support, "step {k}");
            }
            let (v_in, v_out) = (velocities(&before, &end, h), velocities(&end, &start, h));
            for (body, (a, b)) in v_in.iter().zip(v_out.iter()).enumerate() {
                assert!(
                    (a.0 - b.0).norm() < 1e-3,
                    "step {k} body {body}: {a:?} -> {b:?}"
                );
                assert!(
                    (a.1 - b.1).norm() < 1e-3,
                    "step {k} body {body}: {a:?} -> {b:?}"
                );
            }
        }
    }
}

#[test]
fn velocity_mode_takes_the_rule_s_footstep_every_step() {
    for v in [
        Velocity::new(0.25, 0.0, 0.0),
        Velocity::new(-0.1, 0.08, 0.3),
        Velocity::new(0.05, -0.08, -0.6),
        Velocity::new(3.0, -2.0, 9.0), // beyond every limit
    ] {
        let mut e = engine();
        e.set_velocity(v).unwrap();
        let geometry = *e.geometry();
        let params = *e.params();
        let mut walked = 0;
        while walked < 6 {
            let out = run_to_step_end(&mut e);
            if !matches!(out.state, WalkState::StartStep | WalkState::Walking) {
                continue;
            }
            walked += 1;
            let step = footstep_from_velocity(&params, &v, out.flying());
            let limits = params.step_limits;
            assert!(step.x.abs() <= limits.x && step.y.abs() <= limits.y);
            assert!(step.theta.abs() <= limits.theta);
            let want = geometry.place(&Pose2::IDENTITY, out.flying(), &step);
            assert_pose_eq(&flat(&out.support_to_flying), &want, 1e-12, "velocity step");
        }
    }
}

#[test]
fn starts_from_and_stops_to_a_stand() {
    let mut e = engine();
    let p = *e.params();
    let stand = e.update(0.5).unwrap();
    assert_eq!(stand.state, WalkState::Idle, "no command: stays standing");
    e.push_footstep(
        Foot::Left,
        Footstep {
            x: 0.08,
            y: 0.0,
            theta: 0.2,
        },
    )
    .unwrap();
    e.push_footstep(
        Foot::Right,
        Footstep {
            x: 0.08,
            y: 0.0,
            theta: 0.2,
        },
    )
    .unwrap();
    let mut states = vec![];
    for _ in 0..6 {
        let out = run_to_step_end(&mut e);
        states.push((out.state, out.support));
        let lifting = [
            WalkState::StartStep,
            WalkState::Walking,
            WalkState::StopStep,
        ];
        if !lifting.contains(&out.state) {
            // In start and stop movements the feet stay on the ground.
            assert!(out.double_support);
            assert!(out.support_to_flying.translation.vector.z.abs() < 1e-12);
        }
    }
    use WalkState::*;
    assert_eq!(
        states,
        [
            (StartMovement, Foot::Left),
            (StartStep, Foot::Right),
            (Walking, Foot::Left),
            (StopStep, Foot::Right),
            (StopMovement, Foot::Left),
            (Idle, Foot::Left),
        ]
    );
    // Standing again: feet side by side at d_s, the trunk centred at its height and pitch, and
    // nothing moves any more.
    let end = e.update(DT).unwrap();
    let (l, r) = (
        flat(&end.foot_in_world(Foot::Left)),
        flat(&end.foot_in_world(Foot::Right)),
    );
    let rel = l.to_local(&r);
    assert_pose_eq(
        &rel,
        &Pose2::new(0.0, -p.foot_distance, 0.0),
        1e-12,
        "stance",
    );
    let trunk = end.support_to_trunk;
    let (roll, pitch, yaw) = trunk.rotation.euler_angles();
    let tv = trunk.translation.vector;
    assert!((tv.x - p.trunk_x_offset).abs() < 1e-12, "{tv:?}");
    assert!(
        (tv.y - (-0.5 * p.foot_distance + p.trunk_y_offset)).abs() < 1e-12,
        "{tv:?}"
    );
    assert!((tv.z - p.trunk_height).abs() < 1e-12);
    assert!(roll.abs() < 1e-12 && (pitch - p.trunk_pitch).abs() < 1e-12 && yaw.abs() < 1e-12);
    assert_eq!(e.update(1.0).unwrap(), end);
}

#[test]
fn support_alternates_and_phase_tells_which_foot_supports() {
    let mut e = engine();
    e.set_velocity(Velocity::new(0.1, 0.0, 0.0)).unwrap();
    let mut supports = vec![];
    for k in 0..2000 {
        let out = e.update(DT).unwrap();
        assert!((0.0..1.0).contains(&out.phase));
        // Away from the exact step end, phase < 0.5 ⇔ the left foot supports.
        if e.time_to_step_end() > 1e-9 {
            assert_eq!(out.phase < 0.5, out.support == Foot::Left, "tick {k}");
        }
        if supports.last() != Some(&out.support) {
            supports.push(out.support);
        }
    }
    assert!(supports.len() > 10);
    assert!(supports.windows(2).all(|w| w[0] != w[1]));
}

#[test]
fn commands_and_parameters_are_checked() {
    let mut e = engine();
    let step = Footstep::default();
    e.push_footstep(Foot::Right, step).unwrap();
    assert_eq!(
        e.push_footstep(Foot::Right, step),
        Err(EngineError::WrongFoot {
            expected: Foot::Left,
            got: Foot::Right
        })
    );
    let nan = Footstep {
        x: f64::NAN,
        ..step
    };
    assert_eq!(
        e.push_footstep(Foot::Left, nan),
        Err(EngineError::NonFinite("footstep"))
    );
    let inf = Velocity::new(0.0, f64::INFINITY, 0.0);
    assert_eq!(e.set_velocity(inf), Err(EngineError::NonFinite("velocity")));
    assert_eq!(e.update(-0.1), Err(EngineError::BadTimeStep(-0.1)));
    assert!(matches!(
        e.update(f64::NAN),
        Err(EngineError::BadTimeStep(_))
    ));
    assert_eq!(e.update(1e9), Err(EngineError::BadTimeStep(1e9)));
    let bad = WalkParams {
        double_support_ratio: 1.0,
        ..WalkParams::default()
    };
    let err = WalkEngine::new(bad).unwrap_err();
    assert!(err.to_string().contains("double_support_ratio"), "{err}");
}

/// Walks `double_steps` random double steps with actions in [−scale, scale]^6 and checks
/// every tick's joint targets against the URDF limits; returns the share of ticks in which both
/// legs reached the planned poses.
fn walk_and_check_joints(seed: u64, scale: f64, double_steps: usize) -> f64 {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut walker = Walker::new(WalkParams::default()).unwrap();
    let geometry = *walker.engine.geometry();
    let limits = [
        LegKinematics::new(Foot::Left),
        LegKinematics::new(Foot::Right),
    ]
    .map(|leg| *leg.limits());
    let (mut ticks, mut reached) = (0, 0);
    for _ in 0..double_steps {
        let a = random_action(&mut rng).map(|v| v * scale);
        let engine = &mut walker.engine;
        engine
            .push_footstep(Foot::Left, geometry.scale([a[0], a[1], a[2]]))
            .unwrap();
        engine
            .push_footstep(Foot::Right, geometry.scale([a[3], a[4], a[5]]))
            .unwrap();
        loop {
            let tick = walker.tick(DT).unwrap();
            ticks += 1;
            for (i, q) in tick.leg_joints.iter().enumerate() {
                let (lo, hi) = limits[i / 6][i % 6];
                assert!(q.is_finite() && lo <= *q && *q <= hi, "joint {i} = {q}");
            }
            for sol in [tick.left, tick.right] {
                // A miss is always reported as clamped, never silent.
                assert!(sol.clamped || sol.position_error + sol.orientation_error < 1e-9);
            }
            reached += usize::from(tick.left.reached() && tick.right.reached());
            let done = tick.plan.flying() == Foot::Right
                && tick.plan.state == WalkState::Walking
                && walker.engine.time_to_step_end() < DT;
            if done {
                break;
            }
        }
    }
    reached as f64 / ticks as f64
}

#[test]
fn joint_targets_stay_within_the_urdf_limits_and_reach_moderate_steps() {
    // Steps up to 60 % of the limits in every component: every tick reaches its plan exactly.
    assert_eq!(walk_and_check_joints(3, 0.6, 12), 1.0);
}

#[test]
fn extreme_steps_are_clamped_within_the_urdf_limits() {
    // Full-range random steps: some combinations (long step + sharp turn) stretch the support
    // leg beyond its length; those ticks are clamped and reported, the rest reached.
    let share = walk_and_check_joints(4, 1.0, 12);
    assert!(share > 0.8 && share < 1.0, "{share}");
}

#[test]
fn walk_cycle_passes_the_parameter_set_s_knots() {
    let mut e = engine();
    let p = *e.params();
    let step = Footstep {
        x: 0.1,
        y: 0.0,
        theta: 0.0,
    };
    for foot in [Foot::Left, Foot::Right, Foot::Left, Foot::Right] {
        e.push_footstep(foot, step).unwrap();
    }
    // Through the start movement and the first step: the next step is a regular one.
    run_until_landed(&mut e, Foot::Left);
    run_to_step_end(&mut e);
    let half = p.half_period();
    let ds = p.double_support_ratio * half;
    let ss = half - ds;
    // At the trunk's support apex (half + shift): lateral swing toward the support foot by
    // trunk_swing of the way, pitch from trunk_pitch and the forward coefficient.
    let shift = -0.5 * half + 0.5 * ds + p.trunk_phase * half;
    let apex = e.update(half + shift).unwrap();
    assert_eq!(
        (apex.state, apex.flying()),
        (WalkState::Walking, Foot::Left)
    );
    let target_y = p.foot_distance; // left foot lands at +d_s beside the right support
    let mid = 0.5 * target_y + p.trunk_y_offset;
    let want_y = mid + p.trunk_swing * (p.trunk_y_offset - mid);
    let trunk = apex.support_to_trunk;
    assert!(
        (trunk.translation.vector.y - want_y).abs() < 1e-9,
        "{trunk:?}"
    );
    let (_, pitch, _) = trunk.rotation.euler_angles();
    let want_pitch = p.trunk_pitch + p.trunk_pitch_p_coef_forward * step.x;
    assert!((pitch - want_pitch).abs() < 1e-9, "{pitch} vs {want_pitch}");
    // Mid single support (foot_apex_phase 0.5): foot at its apex, trunk at its highest.
    let mid_step = e.update(ds + 0.5 * ss - (half + shift)).unwrap();
    assert!((mid_step.support_to_flying.translation.vector.z - p.foot_rise).abs() < 1e-9);
    let trunk_z = mid_step.support_to_trunk.translation.vector.z;
    assert!((trunk_z - (p.trunk_height + p.trunk_z_movement)).abs() < 1e-9);
    assert!(!apex.double_support && mid_step.phase > 0.5);
}
