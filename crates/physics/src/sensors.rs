//! What the robot senses: base state, IMU, fused angles, foot contact, joint encoders.

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use crate::model::NUM_JOINTS;

/// Body orientation as fused angles (Allgeuer & Behnke, "Fused Angles: A Representation of Body
/// Orientation for Balance", IROS 2015), used by the thesis for fall detection (§5.1.2).
///
/// With `R` the rotation from the body frame to the world frame (z up): fused pitch
/// `θ = asin(−R₃₁)`, fused roll `φ = asin(R₃₂)`, fused yaw `ψ = 2·atan2(q_z, q_w)` (wrapped to
/// (−π, π]) and the hemisphere `h = R₃₃ ≥ 0`. Unlike Euler angles, pitch and roll are the
/// tilt of the body's x and y axes out of the horizontal plane, independent of yaw and of the
/// order of rotations, so `|θ|` or `|φ|` above a threshold means "falling forward/sideways".
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FusedAngles {
    /// Fused yaw ψ (rad), in (−π, π].
    pub yaw: f64,
    /// Fused pitch θ (rad), in [−π/2, π/2]; positive = leaning forward (x axis down).
    pub pitch: f64,
    /// Fused roll φ (rad), in [−π/2, π/2]; positive = leaning right (y axis up).
    pub roll: f64,
    /// Whether the body's z axis points into the upper hemisphere (upright rather than upside
    /// down).
    pub upright: bool,
}

impl FusedAngles {
    /// The fused angles of an orientation (body frame to world frame, world z up).
    pub fn from_orientation(q: &UnitQuaternion<f64>) -> Self {
        let r = q.to_rotation_matrix();
        let m = r.matrix();
        let pitch = (-m[(2, 0)]).clamp(-1.0, 1.0).asin();
        let roll = m[(2, 1)].clamp(-1.0, 1.0).asin();
        // q and −q are the same rotation; the wrap makes ψ independent of the sign.
        let yaw = wrap_angle(2.0 * q.k.atan2(q.w));
        Self {
            yaw,
            pitch,
            roll,
            upright: m[(2, 2)] >= 0.0,
        }
    }

    /// The tilt angle α ∈ [0, π] between the body's z axis and the world's z axis.
    pub fn tilt(&self) -> f64 {
        // sin²α = sin²θ + sin²φ in the upper hemisphere (Allgeuer & Behnke 2015, eq. 14).
        let s = (self.pitch.sin().powi(2) + self.roll.sin().powi(2))
            .min(1.0)
            .sqrt();
        if self.upright {
            s.asin()
        } else {
            std::f64::consts::PI - s.asin()
        }
    }
}

/// Wraps an angle to (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let w = a - two_pi * ((a + std::f64::consts::PI) / two_pi).floor();
    if w <= -std::f64::consts::PI {
        w + two_pi
    } else {
        w
    }
}

/// Contact of one foot with the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootContact {
    /// Whether any of the foot's colliders (sole box, four cleats) touches the ground.
    pub touching: bool,
    /// Vertical ground reaction force on the foot during the last step (N), from the contact
    /// impulses the solver applied, divided by dt.
    pub normal_force: f64,
}

/// Everything the simulation reports about the robot after a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// Simulated time since the last reset (s).
    pub time: f64,
    /// Pose of the torso frame (the URDF `torso`/`base_link` frame) in the world.
    pub base_pose: Isometry3<f64>,
    /// Velocity of the torso frame's origin, world frame (m/s).
    pub base_linear_velocity: Vector3<f64>,
    /// Angular velocity of the torso, world frame (rad/s).
    pub base_angular_velocity: Vector3<f64>,
    /// Orientation of the IMU frame (`imu_frame_uncalibrated`, parallel to the torso) in the world.
    pub imu_orientation: UnitQuaternion<f64>,
    /// Angular velocity of the IMU, in the IMU frame (what a gyroscope measures, rad/s).
    pub imu_angular_velocity: Vector3<f64>,
    /// Fused angles of the IMU orientation.
    pub fused: FusedAngles,
    /// Pose of the `l_sole` and `r_sole` frames in the world (index 0 left, 1 right).
    pub sole_poses: [Isometry3<f64>; 2],
    /// Ground contact of the left and right foot.
    pub feet: [FootContact; 2],
    /// Joint angles in [`crate::JOINT_NAMES`] order (rad); welded joints report their weld angle.
    pub joint_positions: [f64; NUM_JOINTS],
    /// Joint velocities in [`crate::JOINT_NAMES`] order (rad/s); 0 for welded joints.
    pub joint_velocities: [f64; NUM_JOINTS],
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn fused(q: UnitQuaternion<f64>) -> FusedAngles {
        FusedAngles::from_orientation(&q)
    }

    #[test]
    fn pure_pitch_and_roll_are_the_fused_angles() {
        for a in [-1.2, -0.3, 0.0, 0.2, 1.0] {
            let p = fused(UnitQuaternion::from_axis_angle(&Vector3::y_axis(), a));
            assert!((p.pitch - a).abs() < 1e-12 && p.roll.abs() < 1e-12 && p.upright);
            let r = fused(UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a));
            assert!((r.roll - a).abs() < 1e-12 && r.pitch.abs() < 1e-12);
            assert!((r.tilt() - a.abs()).abs() < 1e-12);
        }
    }

    #[test]
    fn yaw_does_not_change_pitch_and_roll() {
        let tilt = UnitQuaternion::from_euler_angles(0.2, -0.35, 0.0);
        let base = fused(tilt);
        for yaw in [-3.0, -1.0, 0.5, 2.5] {
            let f = fused(UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * tilt);
            assert!((f.pitch - base.pitch).abs() < 1e-12);
            assert!((f.roll - base.roll).abs() < 1e-12);
            assert!((f.yaw - wrap_angle(base.yaw + yaw)).abs() < 1e-12);
        }
    }

    #[test]
    fn tilt_about_a_horizontal_axis_splits_into_pitch_and_roll() {
        // Tilting by α about the horizontal axis at angle γ from the y axis gives
        // sin θ = sin α cos γ and sin φ = sin α sin γ (the fused angles' defining property).
        let (alpha, gamma): (f64, f64) = (0.6, 0.4);
        let axis = nalgebra::Unit::new_normalize(Vector3::new(gamma.sin(), gamma.cos(), 0.0));
        let f = fused(UnitQuaternion::from_axis_angle(&axis, alpha));
        assert!((f.pitch.sin() - alpha.sin() * gamma.cos()).abs() < 1e-12);
        assert!((f.roll.sin() - alpha.sin() * gamma.sin()).abs() < 1e-12);
        assert!((f.tilt() - alpha).abs() < 1e-12);
        assert!(
            f.yaw.abs() < 1e-12,
            "a pure tilt has zero fused yaw, got {}",
            f.yaw
        );
    }

    #[test]
    fn upside_down_is_the_lower_hemisphere() {
        let f = fused(UnitQuaternion::from_axis_angle(
            &Vector3::x_axis(),
            PI - 0.1,
        ));
        assert!(!f.upright);
        assert!((f.tilt() - (PI - 0.1)).abs() < 1e-9);
        let lying = fused(UnitQuaternion::from_axis_angle(
            &Vector3::y_axis(),
            FRAC_PI_2,
        ));
        assert!((lying.pitch - FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5 - 4.0 * PI) - 0.5).abs() < 1e-12);
    }
}
