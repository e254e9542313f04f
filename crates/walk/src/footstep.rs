//! The footstep model (spec §1; thesis §5.1, §5.4 and Fig. 5.6).
//!
//! A footstep is an offset (x, y, θ) of the flying foot from its *resting pose*, expressed in
//! the support foot's frame. The resting pose sits beside the support foot at the standing foot
//! distance `d_s`, with the support foot's x and heading. One environment step is a double step:
//! the left foot moves first (support = right), then the right foot (support = left).

use crate::pose::Pose2;
use serde::{Deserialize, Serialize};

/// One of the robot's two feet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Foot {
    /// The left foot (+y side).
    Left,
    /// The right foot (−y side).
    Right,
}

impl Foot {
    /// +1 for the left foot, −1 for the right: the sign of its lateral offset from the other.
    pub fn side(self) -> f64 {
        match self {
            Foot::Left => 1.0,
            Foot::Right => -1.0,
        }
    }

    /// The other foot.
    pub fn other(self) -> Foot {
        match self {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        }
    }
}

/// The largest single step, per unit of action: the scale from [−1, 1] to metres and radians.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepLimits {
    /// Largest forward/backward offset [m].
    pub x: f64,
    /// Largest lateral offset [m].
    pub y: f64,
    /// Largest rotation [rad].
    pub theta: f64,
}

impl Default for StepLimits {
    /// The Wolfgang-OP's limits: 0.156 m, 0.103 m and 0.764 rad (thesis §5.4).
    fn default() -> Self {
        StepLimits {
            x: 0.156,
            y: 0.103,
            theta: 0.764,
        }
    }
}

/// An offset of the flying foot from its resting pose, in the support foot's frame [m, m, rad].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Footstep {
    /// Forward offset [m].
    pub x: f64,
    /// Lateral offset, positive to the left [m].
    pub y: f64,
    /// Rotation [rad].
    pub theta: f64,
}

/// The poses of both feet in the world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Feet {
    /// Left foot pose.
    pub left: Pose2,
    /// Right foot pose.
    pub right: Pose2,
}

impl Feet {
    /// The standing posture at the origin: the feet at (0, ±d_s/2, 0).
    pub fn standing(foot_distance: f64) -> Feet {
        Feet {
            left: Pose2::new(0.0, 0.5 * foot_distance, 0.0),
            right: Pose2::new(0.0, -0.5 * foot_distance, 0.0),
        }
    }

    /// The pose of one foot.
    pub fn foot(&self, foot: Foot) -> Pose2 {
        match foot {
            Foot::Left => self.left,
            Foot::Right => self.right,
        }
    }

    /// Mutable access to one foot's pose.
    pub fn foot_mut(&mut self, foot: Foot) -> &mut Pose2 {
        match foot {
            Foot::Left => &mut self.left,
            Foot::Right => &mut self.right,
        }
    }

    /// The robot's navigation pose in 2D: the mean of the two foot poses (spec §1).
    pub fn navigation_pose(&self) -> Pose2 {
        Pose2::mean(&self.left, &self.right)
    }
}

/// The geometric parameters of footstep placement.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct FootstepGeometry {
    /// Lateral distance between the feet when standing, `d_s` [m].
    pub foot_distance: f64,
    /// Scale from a unit action to a footstep.
    pub limits: StepLimits,
    /// If set, the flying foot never comes laterally closer than this to the support foot
    /// (in the support frame) [m]; `None` lets the feet overlap, as in the thesis.
    pub min_foot_separation: Option<f64>,
}

impl FootstepGeometry {
    /// `foot_distance` of the 2022 Wolfgang simulator walking parameters [m].
    pub const DEFAULT_FOOT_DISTANCE: f64 = 0.1799;
    /// Smallest lateral distance between the feet that keeps the soles apart:
    /// the sole width 0.106 m plus a margin (spec §1) [m].
    pub const MIN_FOOT_SEPARATION: f64 = 0.12;

    /// The flying foot's resting pose: beside the support foot at `d_s` (Fig. 5.6).
    pub fn resting_pose(&self, support: &Pose2, flying: Foot) -> Pose2 {
        support.compose(&Pose2::new(0.0, flying.side() * self.foot_distance, 0.0))
    }

    /// Scales one single step's action (each component in [−1, 1]) to a footstep.
    pub fn scale(&self, action: [f64; 3]) -> Footstep {
        Footstep {
            x: action[0] * self.limits.x,
            y: action[1] * self.limits.y,
            theta: action[2] * self.limits.theta,
        }
    }

    /// Where the flying foot lands for `step` taken from `support`:
    /// `support ∘ (x, side·d_s + y, θ)`, with the optional lateral separation clamp.
    pub fn place(&self, support: &Pose2, flying: Foot, step: &Footstep) -> Pose2 {
        let side = flying.side();
        let mut lateral = side * self.foot_distance + step.y;
        if let Some(min) = self.min_foot_separation
            && side * lateral < min
        {
            lateral = side * min;
        }
        support.compose(&Pose2::new(step.x, lateral, step.theta))
    }

    /// Moves `flying` by a single step and returns the new feet.
    pub fn single_step(&self, feet: &Feet, flying: Foot, step: &Footstep) -> Feet {
        let mut next = *feet;
        *next.foot_mut(flying) = self.place(&feet.foot(flying.other()), flying, step);
        next
    }

    /// One environment step (spec §1): the left foot takes `action[0..3]`, then the right foot
    /// takes `action[3..6]`, each component already clipped to [−1, 1].
    pub fn double_step(&self, feet: &Feet, action: &[f64; 6]) -> Feet {
        let first = self.scale([action[0], action[1], action[2]]);
        let second = self.scale([action[3], action[4], action[5]]);
        let feet = self.single_step(feet, Foot::Left, &first);
        self.single_step(&feet, Foot::Right, &second)
    }
}

impl Default for FootstepGeometry {
    /// The Wolfgang-OP: `d_s` = 0.1799 m, the thesis' step limits, no separation clamp.
    fn default() -> Self {
        FootstepGeometry {
            foot_distance: Self::DEFAULT_FOOT_DISTANCE,
            limits: StepLimits::default(),
            min_foot_separation: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const EPS: f64 = 1e-12;

    fn assert_pose(p: Pose2, x: f64, y: f64, theta: f64) {
        assert!(
            (p.x - x).abs() < EPS && (p.y - y).abs() < EPS && (p.theta - theta).abs() < EPS,
            "{p:?} != ({x}, {y}, {theta})"
        );
    }

    #[test]
    fn zero_action_keeps_the_standing_posture() {
        let g = FootstepGeometry::default();
        let feet = g.double_step(&Feet::standing(g.foot_distance), &[0.0; 6]);
        assert_pose(feet.left, 0.0, 0.0899_5, 0.0);
        assert_pose(feet.right, 0.0, -0.0899_5, 0.0);
        assert_pose(feet.navigation_pose(), 0.0, 0.0, 0.0);
    }

    #[test]
    fn full_forward_double_step_advances_each_foot_by_the_limit() {
        let g = FootstepGeometry {
            foot_distance: 0.2,
            ..Default::default()
        };
        let feet = g.double_step(&Feet::standing(0.2), &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
        // Left lands 0.156 ahead of the right (at x = 0), then the right 0.156 ahead of the left.
        assert_pose(feet.left, 0.156, 0.1, 0.0);
        assert_pose(feet.right, 0.312, -0.1, 0.0);
        assert_pose(feet.navigation_pose(), 0.234, 0.0, 0.0);
    }

    #[test]
    fn steps_are_taken_in_the_rotated_support_frame() {
        let g = FootstepGeometry {
            foot_distance: 0.2,
            limits: StepLimits {
                theta: FRAC_PI_2,
                ..Default::default()
            },
            ..Default::default()
        };
        // Left: turn by +90° with a 0.1 forward offset from its resting pose beside the right foot.
        let after_left = g.single_step(
            &Feet::standing(0.2),
            Foot::Left,
            &g.scale([0.1 / 0.156, 0.0, 1.0]),
        );
        assert_pose(after_left.left, 0.1, 0.1, FRAC_PI_2);
        // Right: support is the turned left foot; its resting pose is 0.2 to the left foot's right,
        // i.e. +x in the world; then a lateral step of −0.05 in the left foot's frame is +x too.
        let step = Footstep {
            x: 0.0,
            y: -0.05,
            theta: 0.0,
        };
        let after_right = g.single_step(&after_left, Foot::Right, &step);
        assert_pose(after_right.right, 0.1 + 0.25, 0.1, FRAC_PI_2);
    }

    #[test]
    fn resting_pose_is_beside_the_support_foot() {
        let g = FootstepGeometry::default();
        let support = Pose2::new(1.0, 2.0, FRAC_PI_2);
        assert_pose(
            g.resting_pose(&support, Foot::Right),
            1.0 + 0.1799,
            2.0,
            FRAC_PI_2,
        );
        assert_pose(
            g.resting_pose(&support, Foot::Left),
            1.0 - 0.1799,
            2.0,
            FRAC_PI_2,
        );
    }

    #[test]
    fn separation_clamp_stops_inward_steps_only_when_enabled() {
        let mut g = FootstepGeometry::default();
        assert_eq!(g.min_foot_separation, None);
        let inward = g.scale([0.0, -1.0, 0.0]); // left foot moves 0.103 towards the right foot
        let open = g.single_step(&Feet::standing(g.foot_distance), Foot::Left, &inward);
        assert_pose(open.left, 0.0, -0.0899_5 + 0.1799 - 0.103, 0.0);
        g.min_foot_separation = Some(FootstepGeometry::MIN_FOOT_SEPARATION);
        let clamped = g.single_step(&Feet::standing(g.foot_distance), Foot::Left, &inward);
        assert_pose(clamped.left, 0.0, -0.0899_5 + 0.12, 0.0);
        // An outward step is untouched by the clamp.
        let outward = g.scale([0.0, -1.0, 0.0]);
        let right = g.single_step(&Feet::standing(g.foot_distance), Foot::Right, &outward);
        assert_pose(right.right, 0.0, 0.0899_5 - 0.1799 - 0.103, 0.0);
    }
}
