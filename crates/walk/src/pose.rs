//! Planar poses (x, y, θ) in metres and radians; x forward, y left, θ counter-clockwise.

use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Maps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    // Almost every angle here is at most one turn off: skip the costly remainder for those.
    if a > -PI && a <= PI {
        a
    } else if a > PI && a <= 3.0 * PI {
        a - TAU
    } else if a > -3.0 * PI && a <= -PI {
        a + TAU
    } else {
        let r = a.rem_euclid(TAU);
        if r > PI { r - TAU } else { r }
    }
}

/// A pose in the ground plane: position (x, y) and heading θ.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    /// Forward position [m].
    pub x: f64,
    /// Leftward position [m].
    pub y: f64,
    /// Heading, counter-clockwise from the x axis [rad].
    pub theta: f64,
}

impl Pose2 {
    /// The origin with heading 0.
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// A pose from its components (θ is kept as given; use [`Pose2::wrapped`] to normalise).
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose2 { x, y, theta }
    }

    /// The same pose with θ mapped to (−π, π].
    pub fn wrapped(self) -> Self {
        Pose2 {
            theta: wrap_angle(self.theta),
            ..self
        }
    }

    /// `self ∘ local`: the pose `local`, given in this pose's frame, expressed in this pose's
    /// parent frame (spec §1).
    pub fn compose(&self, local: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: self.x + c * local.x - s * local.y,
            y: self.y + s * local.x + c * local.y,
            theta: wrap_angle(self.theta + local.theta),
        }
    }

    /// The inverse transform, so that `p.compose(&p.inverse())` is the identity.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2 {
            x: -c * self.x - s * self.y,
            y: s * self.x - c * self.y,
            theta: wrap_angle(-self.theta),
        }
    }

    /// The pose `other` expressed in this pose's frame: `self⁻¹ ∘ other`.
    pub fn to_local(&self, other: &Pose2) -> Pose2 {
        self.inverse().compose(other)
    }

    /// Euclidean distance between the two positions.
    pub fn distance(&self, other: &Pose2) -> f64 {
        let (dx, dy) = (self.x - other.x, self.y - other.y);
        (dx * dx + dy * dy).sqrt()
    }

    /// Mean of two poses: the mean position and the circular mean of the headings.
    ///
    /// For exactly opposite headings the circular mean is undefined; the result then takes
    /// the heading half-way counter-clockwise from `a` to `b`.
    pub fn mean(a: &Pose2, b: &Pose2) -> Pose2 {
        Pose2 {
            x: 0.5 * (a.x + b.x),
            y: 0.5 * (a.y + b.y),
            theta: wrap_angle(a.theta + 0.5 * wrap_angle(b.theta - a.theta)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn wrap_maps_into_the_half_open_interval() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-0.5 * PI - TAU) + 0.5 * PI).abs() < 1e-12);
        assert_eq!(wrap_angle(0.25), 0.25);
        assert!((wrap_angle(2.5 * PI) - 0.5 * PI).abs() < 1e-12);
        assert!((wrap_angle(-2.5 * PI) + 0.5 * PI).abs() < 1e-12);
        assert!((wrap_angle(100.5 * PI) - 0.5 * PI).abs() < 1e-9);
        assert_eq!(wrap_angle(-3.0 * PI), PI);
    }

    #[test]
    fn compose_matches_the_hand_computed_transform() {
        let a = Pose2::new(1.0, 2.0, FRAC_PI_2);
        let p = a.compose(&Pose2::new(0.5, 0.25, FRAC_PI_2));
        // (0.5, 0.25) rotated by 90° is (−0.25, 0.5).
        assert!((p.x - 0.75).abs() < 1e-12 && (p.y - 2.5).abs() < 1e-12);
        assert!((p.theta - PI).abs() < 1e-12);
    }

    #[test]
    fn inverse_and_to_local_undo_compose() {
        let a = Pose2::new(0.3, -1.2, 2.5);
        let b = Pose2::new(-0.7, 0.4, -2.9);
        let back = a.compose(&a.to_local(&b));
        assert!((back.x - b.x).abs() < 1e-12 && (back.y - b.y).abs() < 1e-12);
        assert!(wrap_angle(back.theta - b.theta).abs() < 1e-12);
        let id = a.compose(&a.inverse());
        assert!(id.x.abs() < 1e-12 && id.y.abs() < 1e-12 && id.theta.abs() < 1e-12);
    }

    #[test]
    fn mean_is_circular_across_the_branch_cut() {
        let m = Pose2::mean(
            &Pose2::new(0.0, 0.0, PI - 0.1),
            &Pose2::new(2.0, 4.0, -PI + 0.3),
        );
        assert_eq!((m.x, m.y), (1.0, 2.0));
        // Headings 0.4 apart straddling ±π: the mean is 0.1 past π, not near 0.
        assert!((m.theta - (-PI + 0.1)).abs() < 1e-12, "{}", m.theta);
        let m2 = Pose2::mean(&Pose2::new(0.0, 0.0, 0.2), &Pose2::new(0.0, 0.0, 0.6));
        assert!((m2.theta - 0.4).abs() < 1e-12);
    }
}
