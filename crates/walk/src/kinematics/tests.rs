//! Tests of the leg kinematics: the walkready pose, the measured geometry, IK against FK
//! across the workspace, and clamping of unreachable targets.

use super::*;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

#[test]
fn walkready_pose_puts_the_soles_under_the_hips() {
    // The walkready_sim animation (degrees); NOTES-bitbots: soles at (0, ±0.10, −0.40).
    let left = [
        -0.000_144_9,
        5.843_57,
        16.921_44,
        63.779_9,
        -31.858_23,
        5.843_64,
    ]
    .map(|d| d * DEG);
    let right = [
        0.000_309, -5.563_11, -16.845_42, -63.811_66, 31.965_93, -6.850_94,
    ]
    .map(|d| d * DEG);
    for (foot, q, y) in [(Foot::Left, left, 0.10), (Foot::Right, right, -0.10)] {
        let p = LegKinematics::new(foot).forward(&q).translation.vector;
        assert!(
            (p.x).abs() < 2e-3 && (p.y - y).abs() < 2e-3 && (p.z + 0.40).abs() < 2e-3,
            "{foot:?}: {p:?}"
        );
    }
}

#[test]
fn measured_geometry_matches_the_notes() {
    let leg = LegKinematics::new(Foot::Left);
    let id = &leg.ideal;
    // Hip roll/pitch centre 0.0231 in front of the yaw axis, 0.0414 below the torso origin.
    assert!(
        (id.hip_offset.x - 0.0231).abs() < 1e-4,
        "{:?}",
        id.hip_offset
    );
    assert!((id.yaw_point.z + 0.0414).abs() < 1e-4);
    let lt = id.thigh[0].hypot(id.thigh[1]);
    let ls = id.shank[0].hypot(id.shank[1]);
    assert!(
        (lt - 0.16885).abs() < 5e-4 && (ls - 0.17).abs() < 5e-4,
        "{lt} {ls}"
    );
    // Zero knee angle bends the leg backwards by 15° + 1.5° (NOTES-bitbots).
    let straight = straight_knee(&leg);
    assert!((straight - 16.5 * DEG).abs() < 0.5 * DEG, "{straight}");
}

/// The knee angle of the straight leg (the knee's zero is hyperextended).
fn straight_knee(leg: &LegKinematics) -> f64 {
    let id = &leg.ideal;
    wrap_angle(id.sign[3] * (id.thigh[0].atan2(id.thigh[1]) - id.shank[0].atan2(id.shank[1])))
}

/// Random joint angles inside the limits, away from the straight-knee singularity.
fn sample(rng: &mut Xoshiro256PlusPlus, leg: &LegKinematics) -> [f64; 6] {
    let side = leg.ideal.sign[3];
    let straight = straight_knee(leg).abs();
    let mut q: [f64; 6] = std::array::from_fn(|i| {
        let (lo, hi) = leg.limits[i];
        rng.random_range(lo..=hi)
    });
    // Keep to the workspace a walking leg uses (within the limits): yaw within ±1 rad,
    // roll within ±0.6 rad, the knee bent by 0.1–2.2 rad from straight, the hip pitch within
    // ±1.4 rad, ankle roll within ±0.8 rad.
    let mut within = |i: usize, a: f64, b: f64| {
        let (lo, hi) = leg.limits[i];
        rng.random_range(a.max(lo)..=b.min(hi))
    };
    q[0] = within(0, -1.0, 1.0);
    q[1] = within(1, -0.6, 0.6);
    q[2] = within(2, -1.4, 1.4);
    let bend = [straight + 0.1, straight + 2.2].map(|b| side * b);
    q[3] = within(3, bend[0].min(bend[1]), bend[0].max(bend[1]));
    q[5] = within(5, -0.8, 0.8);
    q
}

#[test]
fn ik_inverts_fk_across_the_workspace() {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
    for foot in [Foot::Left, Foot::Right] {
        let leg = LegKinematics::new(foot);
        let mut worst: f64 = 0.0;
        for _ in 0..3000 {
            let q = sample(&mut rng, &leg);
            let target = leg.forward(&q);
            let sol = leg.inverse(&target).unwrap();
            let reached = leg.forward(&sol.joints);
            let dp = (reached.translation.vector - target.translation.vector).norm();
            let da = reached.rotation.angle_to(&target.rotation);
            worst = worst.max(dp + da);
            assert!(sol.reached(), "{foot:?} q={q:?} -> {sol:?}");
            assert!(dp < 1e-6 && da < 1e-6, "{foot:?} q={q:?}: dp={dp} da={da}");
            assert_eq!((sol.position_error, sol.orientation_error), (dp, da));
        }
        assert!(worst < 1e-9, "{foot:?} worst error {worst}");
    }
}

#[test]
fn unreachable_targets_are_clamped_and_reported_never_nan() {
    let leg = LegKinematics::new(Foot::Left);
    let targets = [
        // A metre below the hip: beyond the straight leg.
        Isometry3::translation(0.0, 0.055, -1.0),
        // Inside the hip.
        Isometry3::translation(0.0, 0.055, -0.04),
        // Far away and twisted.
        Isometry3::from_parts(
            Translation3::new(30.0, -40.0, 5.0),
            UnitQuaternion::from_euler_angles(2.0, -1.0, 3.0),
        ),
        // Reachable height but the foot yawed beyond the hip yaw limit.
        Isometry3::from_parts(
            Translation3::new(0.0, 0.09, -0.36),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 2.5),
        ),
    ];
    for t in &targets {
        let sol = leg.inverse(t).unwrap();
        assert!(sol.clamped && !sol.reached(), "{t:?}: {sol:?}");
        for (v, (lo, hi)) in sol.joints.iter().zip(leg.limits()) {
            assert!(v.is_finite() && lo <= v && v <= hi, "{t:?}: {sol:?}");
        }
        assert!(sol.position_error.is_finite() && sol.orientation_error.is_finite());
    }
    // The leg stretched toward a far target ends nearer to it than the walking pose does.
    let stretched = leg.inverse(&targets[0]).unwrap();
    assert!(stretched.position_error < 0.62, "{stretched:?}");
    let nan = Isometry3::translation(f64::NAN, 0.0, 0.0);
    assert_eq!(leg.inverse(&nan), Err(IkError::NonFinite(Foot::Left)));
}
