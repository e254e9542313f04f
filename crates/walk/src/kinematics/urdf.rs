//! The two legs' joint chains as the URDF gives them (`crates/physics/data/wolfgang.urdf`):
//! each joint's origin, axis and limits, and the fixed sole frame, copied number for number.

/// One revolute joint as the URDF gives it.
pub(super) struct JointSpec {
    pub(super) xyz: [f64; 3],
    pub(super) rpy: [f64; 3],
    pub(super) axis: [f64; 3],
    pub(super) lower: f64,
    pub(super) upper: f64,
}

/// A leg as the URDF gives it: six joints, hip to ankle, then the fixed sole frame.
pub(super) struct LegSpec {
    pub(super) joints: [JointSpec; 6],
    pub(super) sole_xyz: [f64; 3],
    pub(super) sole_rpy: [f64; 3],
}

const fn joint(xyz: [f64; 3], rpy: [f64; 3], axis: [f64; 3], lower: f64, upper: f64) -> JointSpec {
    JointSpec {
        xyz,
        rpy,
        axis,
        lower,
        upper,
    }
}

/// `crates/physics/data/wolfgang.urdf`: LHipYaw, LHipRoll, LHipPitch, LKnee, LAnklePitch,
/// LAnkleRoll, l_sole.
// The URDF's own rounded numbers (1.5708, 3.14159), kept as they are: the physics model
// reads the same file, and env's tests check that both chains agree.
#[allow(clippy::approx_constant)]
pub(super) const LEFT_LEG: LegSpec = LegSpec {
    joints: [
        joint(
            [1.82493e-15, 0.055, -4.22839e-18],
            [-1.5708, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            -1.5708,
            1.5708,
        ),
        joint(
            [-0.046, 0.0414, 6.93889e-18],
            [3.14159, 1.5708, 0.0],
            [0.0, 0.0, -1.0],
            -1.6,
            1.9,
        ),
        joint(
            [0.026, 6.93889e-18, -0.0691],
            [2.67116e-16, -1.5708, 0.0],
            [7.95491e-17, -3.00167e-16, -1.0],
            -0.79,
            2.77,
        ),
        joint(
            [0.00435596, -0.168793, 0.049],
            [1.5708, -4.90478e-17, 2.87979],
            [0.0, 1.0, 0.0],
            -0.2,
            2.8,
        ),
        joint(
            [1.11022e-16, -0.0505, -0.17],
            [-1.5708, -1.45847e-15, 3.14159],
            [0.0, 0.0, -1.0],
            -1.42,
            0.37,
        ),
        joint(
            [0.0691, 1.66533e-16, -0.026],
            [1.5708, -1.5708, 0.0],
            [0.0, -1.0, 0.0],
            -1.58,
            1.4,
        ),
    ],
    sole_xyz: [-0.0152219, 0.0907683, -0.0529],
    sole_rpy: [-5.77818e-15, -6.98371e-15, 1.5708],
};

/// `crates/physics/data/wolfgang.urdf`: RHipYaw, RHipRoll, RHipPitch, RKnee, RAnklePitch,
/// RAnkleRoll, r_sole.
#[allow(clippy::approx_constant)]
pub(super) const RIGHT_LEG: LegSpec = LegSpec {
    joints: [
        joint(
            [7.99361e-15, -0.055, 4.68375e-17],
            [-1.5708, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            -1.5708,
            1.5708,
        ),
        joint(
            [-0.046, 0.0414, 6.93889e-18],
            [-3.14159, 1.5708, 0.0],
            [0.0, 0.0, -1.0],
            -1.9,
            1.6,
        ),
        joint(
            [-0.0265, -9.71445e-17, -0.0691],
            [-1.5708, 1.5708, 0.0],
            [0.0, 1.0, 0.0],
            -2.77,
            0.79,
        ),
        joint(
            [-0.00392295, -0.051, -0.169043],
            [1.05132e-15, -0.261799, -2.52921e-15],
            [0.0, -1.0, 0.0],
            -2.8,
            0.2,
        ),
        joint(
            [4.16334e-16, 0.0505, -0.17],
            [-1.5708, 4.23642e-15, 1.2925e-15],
            [0.0, 0.0, -1.0],
            -0.37,
            1.42,
        ),
        joint(
            [-0.0691, -1.11022e-16, -0.026],
            [-1.46564e-14, 1.5708, -1.5708],
            [0.0, -1.0, 0.0],
            -1.4,
            1.58,
        ),
    ],
    sole_xyz: [0.0152219, 0.0907683, -0.0529],
    sole_rpy: [-4.1858e-16, 2.36866e-15, 1.5708],
};
