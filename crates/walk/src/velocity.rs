//! Velocity mode: a walking velocity turned into one footstep per single step (thesis §3.3).
//!
//! The rule of the Bit-Bots walk node: each single step's offset is the velocity times the
//! half period `T/2`, times the parameter set's speed multipliers. A lateral step is doubled
//! and taken only by the foot on the side it points to (the other foot returns to the resting
//! width), since only every other step can move outward. Each component is then clamped to the
//! step limits.

use crate::footstep::{Foot, Footstep};
use crate::params::WalkParams;
use serde::{Deserialize, Serialize};

/// A walking velocity in the robot frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Velocity {
    /// Forward velocity [m/s].
    pub x: f64,
    /// Leftward velocity [m/s].
    pub y: f64,
    /// Turning rate, counter-clockwise [rad/s].
    pub yaw: f64,
}

impl Velocity {
    /// A velocity from its components.
    pub const fn new(x: f64, y: f64, yaw: f64) -> Self {
        Velocity { x, y, yaw }
    }

    /// Whether all components are finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// The footstep for `flying` that walks at `velocity` (see the module documentation).
pub fn footstep_from_velocity(params: &WalkParams, velocity: &Velocity, flying: Foot) -> Footstep {
    let half = params.half_period();
    let limits = &params.step_limits;
    let lateral = 2.0 * velocity.y * half * params.y_speed_multiplier;
    let outward = lateral * flying.side() > 0.0;
    Footstep {
        x: (velocity.x * half * params.x_speed_multiplier).clamp(-limits.x, limits.x),
        y: if outward {
            lateral.clamp(-limits.y, limits.y)
        } else {
            0.0
        },
        theta: (velocity.yaw * half * params.yaw_speed_multiplier)
            .clamp(-limits.theta, limits.theta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_follow_the_reference_rule_within_the_limits() {
        let p = WalkParams::default();
        let half = 0.5 / p.freq;
        // NOTES-bitbots: with the sim values step_x = 0.331·vx, step_y = 0.764·vy, yaw = 0.382·ω.
        assert!((half * p.x_speed_multiplier - 0.331).abs() < 1e-3);
        let v = Velocity::new(0.2, 0.05, -0.3);
        let left = footstep_from_velocity(&p, &v, Foot::Left);
        assert!((left.x - 0.2 * half * 1.3).abs() < 1e-15);
        assert!((left.y - 0.05 * 2.0 * half * 1.5).abs() < 1e-15);
        assert!((left.theta + 0.3 * half * 1.5).abs() < 1e-15);
        // The right foot does not step leftward (inward): it returns to the resting width.
        let right = footstep_from_velocity(&p, &v, Foot::Right);
        assert_eq!((right.x, right.y, right.theta), (left.x, 0.0, left.theta));
        // Rightward velocity: only the right foot steps sideways.
        let v = Velocity::new(0.0, -0.05, 0.0);
        assert_eq!(footstep_from_velocity(&p, &v, Foot::Left).y, 0.0);
        assert!(footstep_from_velocity(&p, &v, Foot::Right).y < 0.0);
    }

    #[test]
    fn large_velocities_are_clamped_to_the_step_limits() {
        let p = WalkParams::default();
        let fast = footstep_from_velocity(&p, &Velocity::new(5.0, 5.0, 50.0), Foot::Left);
        assert_eq!((fast.x, fast.y, fast.theta), (0.156, 0.103, 0.764));
        let back = footstep_from_velocity(&p, &Velocity::new(-5.0, -5.0, -50.0), Foot::Right);
        assert_eq!((back.x, back.y, back.theta), (-0.156, -0.103, -0.764));
        // Just inside the limits nothing is clamped.
        let vx = 0.15 / (p.half_period() * p.x_speed_multiplier);
        let s = footstep_from_velocity(&p, &Velocity::new(vx, 0.0, 0.0), Foot::Left);
        assert!((s.x - 0.15).abs() < 1e-15);
    }
}
