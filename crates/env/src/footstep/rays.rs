//! The laser-scan-like obstacle measurement (spec §3 item 5, thesis §5.2).
//!
//! 36 rays from the robot centre at 0°, 10°, …, 350° relative to its heading; each measures the
//! distance to the first circle it hits, or [`RAY_RANGE`] if it hits none within that range.
//! A ray starting inside a circle measures 0.

use super::scenario::Circle;
use walk::Pose2;

/// Number of rays.
pub const NUM_RAYS: usize = 36;
/// The distance a ray reports when it hits nothing [m].
pub const RAY_RANGE: f32 = 5.0;

/// Unit directions of the rays in the robot frame, cos and sin of k·10°.
fn ray_directions() -> &'static ([f32; NUM_RAYS], [f32; NUM_RAYS]) {
    static DIRS: std::sync::OnceLock<([f32; NUM_RAYS], [f32; NUM_RAYS])> =
        std::sync::OnceLock::new();
    DIRS.get_or_init(|| {
        let angle = |k: usize| (k as f64 * 10.0).to_radians();
        (
            std::array::from_fn(|k| angle(k).cos() as f32),
            std::array::from_fn(|k| angle(k).sin() as f32),
        )
    })
}

/// The points the rays hit, in the robot frame (x forward, y left), one per ray that hit
/// something within [`RAY_RANGE`].
pub fn hit_points(rays: &[f32; NUM_RAYS]) -> impl Iterator<Item = (f64, f64)> + '_ {
    let (cos_k, sin_k) = ray_directions();
    (0..NUM_RAYS).filter(|&k| rays[k] < RAY_RANGE).map(|k| {
        let r = f64::from(rays[k]);
        (r * f64::from(cos_k[k]), r * f64::from(sin_k[k]))
    })
}

/// Casts the rays from `pose` against `circles` and writes the 36 distances into `out`.
///
/// Single precision, as the observation is: the inner loop over the rays has no branches, so
/// it runs four rays per instruction.
pub fn cast_rays<'a>(
    pose: &Pose2,
    circles: impl IntoIterator<Item = &'a Circle>,
    out: &mut [f32; NUM_RAYS],
) {
    let (s, c) = pose.theta.sin_cos();
    let (s, c) = (s as f32, c as f32);
    let (cos_k, sin_k) = ray_directions();
    let ux: [f32; NUM_RAYS] = std::array::from_fn(|k| c * cos_k[k] - s * sin_k[k]);
    let uy: [f32; NUM_RAYS] = std::array::from_fn(|k| s * cos_k[k] + c * sin_k[k]);
    let range = RAY_RANGE;
    out.fill(range);
    for circle in circles {
        let (cx, cy) = ((circle.x - pose.x) as f32, (circle.y - pose.y) as f32);
        let r = circle.radius as f32;
        let c2 = cx * cx + cy * cy;
        let r2 = r * r;
        if c2 <= r2 {
            out.fill(0.0);
            return;
        }
        if c2.sqrt() - r >= range {
            continue;
        }
        // Closest approach along the ray at t = c·u; it hits where r² − (|c|² − t²) ≥ 0, first
        // at t − √(that). Outside the circle, a hit ahead (t ≥ 0) is always at a positive
        // distance; rays pointing away (t < 0) miss.
        for k in 0..NUM_RAYS {
            let t = cx * ux[k] + cy * uy[k];
            let disc = r2 - (c2 - t * t);
            let hit = t - disc.max(0.0).sqrt();
            let hit = if t >= 0.0 && disc >= 0.0 { hit } else { range };
            out[k] = out[k].min(hit);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const TOL: f32 = 1e-6;

    fn rays(pose: Pose2, circles: &[Circle]) -> [f32; NUM_RAYS] {
        let mut out = [0.0; NUM_RAYS];
        cast_rays(&pose, circles, &mut out);
        out
    }

    #[test]
    fn a_circle_straight_ahead_is_hit_at_its_near_surface() {
        let r = rays(
            Pose2::IDENTITY,
            &[Circle {
                x: 2.0,
                y: 0.0,
                radius: 0.5,
            }],
        );
        assert!((r[0] - 1.5).abs() < TOL);
        // The ray at 10° passes 2·sin 10° = 0.347 from the centre: hit at 2cos10° − √(0.25 − 0.347²).
        let a = 10f64.to_radians();
        let expect = (2.0 * a.cos() - (0.25 - (2.0 * a.sin()).powi(2)).sqrt()) as f32;
        assert!((r[1] - expect).abs() < TOL, "{} {expect}", r[1]);
        assert!((r[35] - expect).abs() < TOL);
        // 20° passes 0.684 from the centre: a miss, like every ray pointing away.
        assert_eq!(r[2], RAY_RANGE);
        assert!(r[3..34].iter().all(|&d| d == RAY_RANGE));
    }

    #[test]
    fn a_tangent_ray_touches_at_the_closest_approach() {
        // Circle centred at (2, 1) with radius 1 touches the x axis at (2, 0).
        let r = rays(
            Pose2::IDENTITY,
            &[Circle {
                x: 2.0,
                y: 1.0,
                radius: 1.0,
            }],
        );
        assert_eq!(r[0], 2.0);
    }

    #[test]
    fn circles_behind_and_beyond_range_are_misses() {
        let behind = Circle {
            x: -2.0,
            y: 0.0,
            radius: 0.5,
        };
        let far = Circle {
            x: 0.0,
            y: 7.0,
            radius: 1.0,
        };
        let r = rays(Pose2::new(0.0, 0.0, 0.0), &[behind, far]);
        assert!((r[18] - 1.5).abs() < TOL); // 180° points at it
        assert_eq!(r[0], RAY_RANGE); // the ray ahead misses the circle behind
        assert_eq!(r[9], RAY_RANGE); // 6.0 away is past the range
    }

    #[test]
    fn rays_turn_with_the_robot_and_take_the_nearest_hit() {
        let near = Circle {
            x: 1.0,
            y: 2.0,
            radius: 0.5,
        };
        let farther = Circle {
            x: 1.0,
            y: 4.0,
            radius: 0.5,
        };
        // Robot at (1, 0) facing +y: ray 0 points at both, the nearer wins.
        let r = rays(Pose2::new(1.0, 0.0, FRAC_PI_2), &[farther, near]);
        assert!((r[0] - 1.5).abs() < TOL);
        assert_eq!(r[9], RAY_RANGE);
    }

    #[test]
    fn a_robot_inside_a_circle_measures_zero() {
        let r = rays(
            Pose2::new(0.1, 0.0, 0.0),
            &[Circle {
                x: 0.0,
                y: 0.0,
                radius: 0.3,
            }],
        );
        assert!(r.iter().all(|&d| d == 0.0));
    }
}
