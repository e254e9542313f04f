//! One robot geometry for walking and physics: the walking engine's leg kinematics (in `walk`,
//! pure math) must be the simulated robot's (built by `physics` from its URDF).

use nalgebra::Isometry3;
use physics::{NUM_JOINTS, STAND_POSE, joint_limits, sole_poses_in_torso};
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use walk::{Foot, LegKinematics, WalkParams, Walker};

/// Distance plus rotation angle between two poses.
fn gap(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        a.rotation.angle_to(&b.rotation),
    )
}

#[test]
fn walk_forward_kinematics_equals_the_simulated_robots() {
    let legs = [
        LegKinematics::new(Foot::Left),
        LegKinematics::new(Foot::Right),
    ];
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    for _ in 0..50 {
        let mut q = STAND_POSE;
        for (k, leg) in legs.iter().enumerate() {
            for (i, (lo, hi)) in leg.limits().iter().enumerate() {
                q[6 * k + i] = rng.random_range(*lo..*hi);
            }
        }
        let sim = sole_poses_in_torso(&q).unwrap();
        for (k, leg) in legs.iter().enumerate() {
            let joints: [f64; 6] = q[6 * k..6 * k + 6].try_into().unwrap();
            let (dp, da) = gap(&leg.forward(&joints), &sim[k]);
            // physics computes in f32.
            assert!(
                dp < 2e-5 && da < 2e-5,
                "leg {k} q {joints:?}: {dp} m, {da} rad"
            );
        }
    }
}

#[test]
fn walk_joint_limits_are_the_simulated_robots() {
    let sim = joint_limits().unwrap();
    let legs = [
        LegKinematics::new(Foot::Left),
        LegKinematics::new(Foot::Right),
    ];
    for (k, leg) in legs.iter().enumerate() {
        for (i, limit) in leg.limits().iter().enumerate() {
            assert_eq!(*limit, sim[6 * k + i], "joint {}", 6 * k + i);
        }
    }
    assert_eq!(sim.len(), NUM_JOINTS);
}

#[test]
fn the_engines_stand_is_the_simulations_stand_pose() {
    // The physics' stand pose was solved for the default walking parameters; the engine's IK
    // of its standing plan must give the same legs, and its soles must sit where the plan says.
    let mut walker = Walker::new(WalkParams::default()).unwrap();
    let tick = walker.tick(0.0).unwrap();
    for (i, (ik, stand)) in tick.leg_joints.iter().zip(&STAND_POSE).enumerate() {
        assert!(
            (ik - stand).abs() < 1e-4,
            "joint {i}: IK {ik}, stand {stand}"
        );
    }
    let mut q = STAND_POSE;
    q[..12].copy_from_slice(&tick.leg_joints);
    let sim = sole_poses_in_torso(&q).unwrap();
    for (k, foot) in [Foot::Left, Foot::Right].into_iter().enumerate() {
        let (dp, da) = gap(&tick.plan.foot_in_trunk(foot), &sim[k]);
        assert!(dp < 2e-5 && da < 2e-5, "{foot:?}: {dp} m, {da} rad");
    }
}
