//! The carrot local planner (thesis §4.3; the Bit-Bots' `BBPlanner`, NOTES-bitbots §c).
//!
//! Each cycle: the carrot is the point `carrot_distance` samples ahead on the densified global
//! path (the first sample being the robot). With `d` the distance to the path's end (the current
//! target):
//! - speed = min(translation_slow_down_factor · d, max_vel_x): proportional, then clamped;
//! - (v_x, v_y) = speed in the direction of the carrot, in the robot frame (holonomic);
//! - heading error e = (direction of the carrot − θ) while d > orient_to_goal_distance, so that
//!   the robot turns to walk forward along the path, and (target θ − θ) once nearer, so that it
//!   turns to the goal's orientation while approaching holonomically;
//!   ω = clamp(rotation_slow_down_factor · e, ±max_rotation_vel);
//! - (v_x, v_y) scaled together so that min_vel_x ≤ v_x ≤ max_vel_x and |v_y| ≤ max_vel_y;
//! - exponential smoothing with the previous command: v ← k·v + (1 − k)·v_prev, with k =
//!   `smoothing_k` for the linear and `smoothing_k_rotation` for the angular part;
//! - within position_accuracy and rotation_accuracy of the target the command is zero.
//!
//! Two choices differ from the 2022 nav2 port: the far-mode heading aims at the carrot rather
//! than at the path's end (the thesis' "moving forwards along the path"; with obstacles the end
//! may lie behind one), and the smoothing filters with the previous command (as the 2023
//! `bitbots_path_planning` does) where the nav2 port had a zero placeholder, i.e. sent 0.4·v.

use serde::{Deserialize, Serialize};
use walk::{Pose2, Velocity, wrap_angle};

/// Parameters of the carrot planner (names as in the Bit-Bots' configuration).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalPlannerParams {
    /// The carrot's index on the densified path (samples at the costmap resolution).
    pub carrot_distance: usize,
    /// Largest forward velocity [m/s].
    pub max_vel_x: f64,
    /// Smallest (most backward) forward velocity [m/s], ≤ 0.
    pub min_vel_x: f64,
    /// Largest lateral speed [m/s].
    pub max_vel_y: f64,
    /// Largest turning speed [rad/s].
    pub max_rotation_vel: f64,
    /// Speed per metre of distance to the target [1/s].
    pub translation_slow_down_factor: f64,
    /// Turning speed per radian of heading error [1/s].
    pub rotation_slow_down_factor: f64,
    /// Within this distance of the target the robot turns to the target's orientation [m].
    pub orient_to_goal_distance: f64,
    /// Weight of the new linear command in the exponential smoothing, in (0, 1].
    pub smoothing_k: f64,
    /// Weight of the new angular command in the exponential smoothing, in (0, 1].
    pub smoothing_k_rotation: f64,
    /// Within this distance and `rotation_accuracy` the target is reached: stop [m].
    pub position_accuracy: f64,
    /// Heading tolerance of a reached target [rad].
    pub rotation_accuracy: f64,
    /// Speed at which the robot leaves an inflated obstacle, straight for the nearest free
    /// cell and without turning (turning steps shift the robot, which there may mean a
    /// collision); 0 follows the escape path like any other [m/s].
    pub escape_speed: f64,
}

impl LocalPlannerParams {
    /// The 2022 values (nav2 = ROS 1 2021, `bitbots_local_planner_config.yaml`); the angular
    /// smoothing of nav2 was none (k = 1).
    pub const REFERENCE: LocalPlannerParams = LocalPlannerParams {
        carrot_distance: 20,
        max_vel_x: 0.25,
        min_vel_x: -0.2,
        max_vel_y: 0.08,
        max_rotation_vel: 0.4,
        translation_slow_down_factor: 0.5,
        rotation_slow_down_factor: 0.3,
        orient_to_goal_distance: 1.0,
        smoothing_k: 0.4,
        smoothing_k_rotation: 1.0,
        position_accuracy: 0.05,
        rotation_accuracy: 0.1,
        escape_speed: 0.0,
    };
}

/// What the local planner decided in one cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalCommand {
    /// The velocity command (after limits and smoothing).
    pub velocity: Velocity,
    /// The carrot it steered to (world frame).
    pub carrot: (f64, f64),
    /// Whether the target counts as reached (the command is zero).
    pub reached: bool,
}

/// The carrot planner's state: its parameters and the previous command (for smoothing).
#[derive(Clone, Debug)]
pub struct CarrotPlanner {
    params: LocalPlannerParams,
    previous: Velocity,
}

impl CarrotPlanner {
    /// A planner at rest.
    pub fn new(params: LocalPlannerParams) -> Self {
        CarrotPlanner {
            params,
            previous: Velocity::default(),
        }
    }

    /// The previous command (zero at the start).
    pub fn previous(&self) -> Velocity {
        self.previous
    }

    /// The command to leave an inflated obstacle towards `exit` (the nearest free cell): a
    /// straight walk at `escape_speed` within the velocity limits, no turning, no smoothing.
    pub fn escape(&mut self, pose: &Pose2, exit: (f64, f64)) -> LocalCommand {
        let p = &self.params;
        let bearing = (exit.1 - pose.y).atan2(exit.0 - pose.x) - pose.theta;
        let (mut vx, mut vy) = (
            bearing.cos() * p.escape_speed,
            bearing.sin() * p.escape_speed,
        );
        let scale = [
            if vx > p.max_vel_x {
                p.max_vel_x / vx
            } else {
                1.0
            },
            if vx < p.min_vel_x {
                p.min_vel_x / vx
            } else {
                1.0
            },
            if vy.abs() > p.max_vel_y {
                p.max_vel_y / vy.abs()
            } else {
                1.0
            },
        ]
        .into_iter()
        .fold(1.0, f64::min);
        (vx, vy) = (vx * scale, vy * scale);
        self.previous = Velocity::new(vx, vy, 0.0);
        LocalCommand {
            velocity: self.previous,
            carrot: exit,
            reached: false,
        }
    }

    /// The command for a robot at `pose` following the densified `path` (first sample at the
    /// robot) to `target` (the path's end, with the orientation to arrive in).
    pub fn command(&mut self, pose: &Pose2, path: &[(f64, f64)], target: &Pose2) -> LocalCommand {
        let p = &self.params;
        let carrot = path
            .get(p.carrot_distance.min(path.len().saturating_sub(1)))
            .copied()
            .unwrap_or((target.x, target.y));
        let d = (target.x - pose.x).hypot(target.y - pose.y);
        let orientation_error = wrap_angle(target.theta - pose.theta);
        if d < p.position_accuracy && orientation_error.abs() < p.rotation_accuracy {
            self.previous = Velocity::default();
            return LocalCommand {
                velocity: self.previous,
                carrot,
                reached: true,
            };
        }
        let (cx, cy) = (carrot.0 - pose.x, carrot.1 - pose.y);
        let walk_angle = if cx == 0.0 && cy == 0.0 {
            pose.theta
        } else {
            cy.atan2(cx)
        };
        let speed = (d * p.translation_slow_down_factor).min(p.max_vel_x);
        let heading_error = if d > p.orient_to_goal_distance {
            wrap_angle(walk_angle - pose.theta)
        } else {
            orientation_error
        };
        let yaw = (p.rotation_slow_down_factor * heading_error)
            .clamp(-p.max_rotation_vel, p.max_rotation_vel);
        let relative = walk_angle - pose.theta;
        let (mut vx, mut vy) = (relative.cos() * speed, relative.sin() * speed);
        if vx > p.max_vel_x || vx < p.min_vel_x {
            let bound = if vx > p.max_vel_x {
                p.max_vel_x
            } else {
                p.min_vel_x
            };
            let scale = bound / vx;
            (vx, vy) = (bound, vy * scale);
        }
        if vy.abs() > p.max_vel_y {
            let scale = p.max_vel_y / vy.abs();
            (vx, vy) = (vx * scale, vy.signum() * p.max_vel_y);
        }
        let (k, kr) = (p.smoothing_k, p.smoothing_k_rotation);
        let smooth = |new: f64, old: f64, k: f64| k * new + (1.0 - k) * old;
        self.previous = Velocity::new(
            smooth(vx, self.previous.x, k),
            smooth(vy, self.previous.y, k),
            smooth(yaw, self.previous.yaw, kr),
        );
        LocalCommand {
            velocity: self.previous,
            carrot,
            reached: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    /// The reference values without smoothing, so a single command shows the rule.
    fn unsmoothed() -> LocalPlannerParams {
        LocalPlannerParams {
            smoothing_k: 1.0,
            smoothing_k_rotation: 1.0,
            ..LocalPlannerParams::REFERENCE
        }
    }

    fn line(from: (f64, f64), to: (f64, f64)) -> Vec<(f64, f64)> {
        nav::densify(&[from, to], 0.05)
    }

    #[test]
    fn far_from_the_goal_it_turns_to_walk_along_the_path() {
        let mut planner = CarrotPlanner::new(unsmoothed());
        // Goal 3 m to the left, robot facing +x: the carrot (1 m along the path) is at 90°.
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let target = Pose2::new(0.0, 3.0, -FRAC_PI_2);
        let cmd = planner.command(&pose, &line((0.0, 0.0), (0.0, 3.0)), &target);
        assert!(!cmd.reached);
        assert!((cmd.carrot.1 - 1.0).abs() < 1e-9, "{:?}", cmd.carrot);
        // Turns towards the path (left), not towards the goal's orientation (right).
        assert!((cmd.velocity.yaw - 0.4_f64.min(0.3 * FRAC_PI_2)).abs() < 1e-12);
        // Sideways motion limited by max_vel_y, the forward part scaled with it (here ~0).
        assert!((cmd.velocity.y - 0.08).abs() < 1e-12);
        assert!(cmd.velocity.x.abs() < 1e-9);
        // Facing the path, it walks forward at the top speed.
        let along = planner.command(
            &Pose2::new(0.0, 0.0, FRAC_PI_2),
            &line((0.0, 0.0), (0.0, 3.0)),
            &target,
        );
        assert!((along.velocity.x - 0.25).abs() < 1e-12);
        assert!(along.velocity.y.abs() < 1e-9 && along.velocity.yaw.abs() < 1e-12);
    }

    #[test]
    fn near_the_goal_it_approaches_holonomically_and_turns_to_the_goal_orientation() {
        let mut planner = CarrotPlanner::new(unsmoothed());
        let pose = Pose2::new(0.0, 0.0, 0.0);
        // 0.3 m ahead-left, goal orientation 45° to the right.
        let target = Pose2::new(0.2, 0.2236, -0.785);
        let cmd = planner.command(&pose, &line((0.0, 0.0), (0.2, 0.2236)), &target);
        let d = 0.2_f64.hypot(0.2236);
        let speed = 0.5 * d;
        let angle = 0.2236_f64.atan2(0.2);
        // Both components towards the goal, proportional to the distance.
        assert!(cmd.velocity.x > 0.0 && cmd.velocity.y > 0.0);
        let vy = (angle.sin() * speed).min(0.08);
        assert!((cmd.velocity.y - vy).abs() < 1e-9);
        assert!((cmd.velocity.x - angle.cos() * speed * vy / (angle.sin() * speed)).abs() < 1e-9);
        // Turning right, to the goal's orientation, although the goal lies to the left.
        assert!((cmd.velocity.yaw + 0.3 * 0.785).abs() < 1e-12);
    }

    #[test]
    fn at_the_goal_it_stops() {
        let mut planner = CarrotPlanner::new(LocalPlannerParams::REFERENCE);
        let target = Pose2::new(1.0, 1.0, 0.5);
        // Moving first, so that smoothing has something to carry over.
        planner.command(
            &Pose2::new(0.0, 0.0, 0.0),
            &line((0.0, 0.0), (1.0, 1.0)),
            &target,
        );
        assert!(planner.previous().x > 0.0);
        let pose = Pose2::new(1.03, 0.98, 0.45);
        let cmd = planner.command(&pose, &line((1.03, 0.98), (1.0, 1.0)), &target);
        assert!(cmd.reached);
        assert_eq!(cmd.velocity, Velocity::default());
        // Close in position but turned too far: not reached, it turns in place (nearly).
        let turned = Pose2::new(1.03, 0.98, 0.0);
        let cmd = planner.command(&turned, &line((1.03, 0.98), (1.0, 1.0)), &target);
        assert!(!cmd.reached && cmd.velocity.yaw > 0.0);
        assert!(cmd.velocity.x.hypot(cmd.velocity.y) < 0.5 * 0.04);
    }

    #[test]
    fn limits_hold_in_every_direction() {
        let p = LocalPlannerParams {
            translation_slow_down_factor: 10.0,
            rotation_slow_down_factor: 10.0,
            ..unsmoothed()
        };
        for k in 0..72 {
            let heading = k as f64 * 5f64.to_radians();
            let mut planner = CarrotPlanner::new(p);
            let pose = Pose2::new(0.0, 0.0, heading);
            for target in [Pose2::new(2.0, 0.5, 1.0), Pose2::new(-0.3, 0.2, -2.0)] {
                let path = line((0.0, 0.0), (target.x, target.y));
                let v = planner.command(&pose, &path, &target).velocity;
                assert!(
                    v.x <= p.max_vel_x + 1e-12 && v.x >= p.min_vel_x - 1e-12,
                    "{v:?}"
                );
                assert!(v.y.abs() <= p.max_vel_y + 1e-12, "{v:?}");
                assert!(v.yaw.abs() <= p.max_rotation_vel + 1e-12, "{v:?}");
                // Scaling keeps the direction towards the carrot.
                let bearing = wrap_angle(target.y.atan2(target.x) - heading);
                if v.x.hypot(v.y) > 1e-9 {
                    assert!(wrap_angle(v.y.atan2(v.x) - bearing).abs() < 1e-6, "{v:?}");
                }
            }
        }
    }

    #[test]
    fn escape_walks_straight_out_without_turning() {
        let p = LocalPlannerParams {
            escape_speed: 0.1,
            ..LocalPlannerParams::REFERENCE
        };
        let mut planner = CarrotPlanner::new(p);
        // Exit behind-left of a robot facing +x: backwards and sideways, limited by max_vel_y.
        let cmd = planner.escape(&Pose2::new(0.0, 0.0, 0.0), (-0.1, 0.1));
        let v = cmd.velocity;
        assert_eq!(v.yaw, 0.0);
        assert!(
            (v.y - 0.08_f64.min(0.1 * 0.5f64.sqrt())).abs() < 1e-12,
            "{v:?}"
        );
        assert!((v.x + v.y).abs() < 1e-12, "{v:?}");
        assert_eq!(planner.previous(), v);
    }

    #[test]
    fn smoothing_moves_a_fraction_k_towards_each_new_command() {
        let p = LocalPlannerParams {
            smoothing_k: 0.4,
            smoothing_k_rotation: 0.5,
            ..LocalPlannerParams::REFERENCE
        };
        let mut planner = CarrotPlanner::new(p);
        let pose = Pose2::new(0.0, 0.0, 0.0);
        let target = Pose2::new(3.0, 0.0, 0.0);
        let path = line((0.0, 0.0), (3.0, 0.0));
        // Raw command: 0.25 forward. Smoothed from rest: 0.1, 0.16, 0.196, … → 0.25.
        let mut expected = 0.0;
        for _ in 0..10 {
            let v = planner.command(&pose, &path, &target).velocity;
            expected = 0.4 * 0.25 + 0.6 * expected;
            assert!((v.x - expected).abs() < 1e-12, "{} vs {expected}", v.x);
        }
        assert!((expected - 0.25).abs() < 0.002);
        // The angular part is smoothed with its own factor.
        let turned = Pose2::new(0.0, 0.0, 1.0);
        let mut planner = CarrotPlanner::new(p);
        let first = planner.command(&turned, &path, &target).velocity.yaw;
        let second = planner.command(&turned, &path, &target).velocity.yaw;
        assert!((first + 0.5 * 0.3).abs() < 1e-12);
        assert!((second - (0.5 * -0.3 + 0.5 * first)).abs() < 1e-12);
    }
}
