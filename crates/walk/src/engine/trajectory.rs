//! The splines of one step: the flying foot's and the trunk's six coordinates in the support
//! foot's frame, built from the walk parameters for each kind of step.

use super::{WalkEngine, WalkState};
use crate::pose::{Pose2, wrap_angle};
use crate::spline::{Knot, MIN_SEGMENT, SmoothSpline, SplineError, State};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// The six coordinates x, y, z, roll, pitch, yaw of a pose trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct PoseSplines(pub(super) [SmoothSpline; 6]);

impl PoseSplines {
    pub(super) fn constant(pose: [f64; 6]) -> Self {
        PoseSplines(pose.map(SmoothSpline::constant))
    }

    pub(super) fn eval(&self, t: f64) -> [State; 6] {
        std::array::from_fn(|i| self.0[i].eval(t))
    }

    pub(super) fn pose(&self, t: f64) -> Isometry3<f64> {
        let p: [f64; 6] = std::array::from_fn(|i| self.0[i].pos(t));
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_euler_angles(p[3], p[4], p[5]),
        )
    }
}

/// A spline that starts in `start` at t = 0 and then passes the `later` knots; knots at or
/// before the start are dropped so the start state always holds.
fn from_start(start: State, later: &[Knot]) -> Result<SmoothSpline, SplineError> {
    let mut knots = Vec::with_capacity(later.len() + 1);
    knots.push(Knot::with_state(0.0, start));
    knots.extend(later.iter().filter(|k| k.t > MIN_SEGMENT));
    SmoothSpline::new(&knots)
}

/// Re-expresses a trunk state (x, y, z, roll, pitch, yaw with derivatives) in the frame of
/// `origin`, a planar pose given in the current frame. Velocities and accelerations are
/// rotated too; with Z-Y-X Euler angles roll and pitch are unchanged and yaw shifts.
pub(super) fn reframe(s: [State; 6], origin: &Pose2) -> [State; 6] {
    let (sin, cos) = origin.theta.sin_cos();
    let rot = |x: f64, y: f64| (cos * x + sin * y, -sin * x + cos * y);
    let (px, py) = rot(s[0].pos - origin.x, s[1].pos - origin.y);
    let (vx, vy) = rot(s[0].vel, s[1].vel);
    let (ax, ay) = rot(s[0].acc, s[1].acc);
    let mut out = s;
    out[0] = State {
        pos: px,
        vel: vx,
        acc: ax,
    };
    out[1] = State {
        pos: py,
        vel: vy,
        acc: ay,
    };
    out[5].pos = s[5].pos - origin.theta;
    out
}

impl WalkEngine {
    /// The flying foot's splines for a step from `last` to `next` (support frame).
    pub(super) fn flying_trajectory(
        &self,
        state: WalkState,
        last: &Pose2,
        next: &Pose2,
    ) -> Result<PoseSplines, SplineError> {
        let lifting = matches!(
            state,
            WalkState::StartStep | WalkState::Walking | WalkState::StopStep
        );
        if !lifting {
            return Ok(PoseSplines::constant([
                last.x, last.y, 0.0, 0.0, 0.0, last.theta,
            ]));
        }
        let p = &self.params;
        let (half, ds) = (self.half, self.double_support);
        let ss = half - ds;
        let put = ds + ss * p.foot_put_down_phase;
        // Put-down knots only when put-down comes before the step's end (else the end knot
        // is the put-down, on the target and flat).
        let early = put < half - MIN_SEGMENT;
        let over = ds + ss * p.foot_put_down_phase * p.foot_overshoot_phase;
        let overshoot = over < put - MIN_SEGMENT;
        let r = Knot::at_rest;
        let yaw_end = last.theta + wrap_angle(next.theta - last.theta);
        let mut xs = vec![r(0.0, last.x), r(ds, last.x)];
        let mut ys = vec![r(0.0, last.y), r(ds, last.y)];
        let mut zs = vec![r(0.0, 0.0), r(ds, 0.0)];
        let mut rolls = vec![r(0.0, 0.0), r(ds + 0.1 * ss, 0.0)];
        let mut yaws = vec![r(0.0, last.theta), r(ds, last.theta)];
        if overshoot {
            xs.push(r(over, next.x * (1.0 + p.foot_overshoot_ratio)));
            ys.push(r(over, next.y + (next.y - last.y) * p.foot_overshoot_ratio));
        }
        let apex = ds + ss * p.foot_apex_phase;
        let pause = 0.5 * p.foot_z_pause * ss;
        if pause > 0.0 {
            zs.extend([r(apex - pause, p.foot_rise), r(apex + pause, p.foot_rise)]);
        } else {
            zs.push(r(apex, p.foot_rise));
        }
        if early {
            let sign = self.support.side();
            xs.push(r(put, next.x));
            ys.push(r(put, next.y));
            zs.push(r(put, p.foot_put_down_z_offset));
            rolls.push(r(put, sign * p.foot_put_down_roll_offset));
            yaws.push(r(put, yaw_end));
        }
        xs.push(r(half, next.x));
        ys.push(r(half, next.y));
        zs.push(r(half, 0.0));
        rolls.push(r(half, 0.0));
        yaws.push(r(half, yaw_end));
        Ok(PoseSplines([
            SmoothSpline::new(&xs)?,
            SmoothSpline::new(&ys)?,
            SmoothSpline::new(&zs)?,
            SmoothSpline::new(&rolls)?,
            SmoothSpline::constant(0.0),
            SmoothSpline::new(&yaws)?,
        ]))
    }

    /// The trunk's splines for a step from `last` to `next` (support frame), starting in
    /// `start`. They run over a whole cycle but only the first half period is used.
    pub(super) fn trunk_trajectory(
        &self,
        state: WalkState,
        last: &Pose2,
        next: &Pose2,
        start: [State; 6],
    ) -> Result<PoseSplines, SplineError> {
        let p = &self.params;
        let (half, ds) = (self.half, self.double_support);
        let period = 2.0 * half;
        let r = Knot::at_rest;
        if state == WalkState::StopMovement || state == WalkState::Idle {
            let goal = self.standing_trunk(next);
            let to_goal = |i: usize| from_start(start[i], &[r(half, goal[i])]);
            return Ok(PoseSplines([
                to_goal(0)?,
                to_goal(1)?,
                to_goal(2)?,
                to_goal(3)?,
                to_goal(4)?,
                to_goal(5)?,
            ]));
        }
        let first = matches!(state, WalkState::StartMovement | WalkState::StartStep);
        let phase = if first {
            p.first_step_trunk_phase
        } else {
            p.trunk_phase
        };
        let swing = p.trunk_swing
            * if first {
                p.first_step_swing_factor
            } else {
                1.0
            };
        let shift = -0.5 * half + 0.5 * ds + phase * half;
        let (t_support, t_next) = (half + shift, period + shift);
        // Apexes over the support foot and over the next footstep.
        let x_extra = p.trunk_x_offset_p_coef_forward * next.x
            + p.trunk_x_offset_p_coef_turn * next.theta.abs();
        let support_pt = [p.trunk_x_offset + x_extra, p.trunk_y_offset];
        let next_pt = [
            next.x + p.trunk_x_offset + x_extra,
            next.y + p.trunk_y_offset,
        ];
        let mid = [
            0.5 * (support_pt[0] + next_pt[0]),
            0.5 * (support_pt[1] + next_pt[1]),
        ];
        let v = [support_pt[0] - mid[0], (support_pt[1] - mid[1]) * swing];
        let apex_s = [mid[0] + v[0], mid[1] + v[1]];
        let apex_n = [mid[0] - v[0], mid[1] - v[1]];
        let turn = wrap_angle(next.theta - last.theta);
        let (ss, h, zm) = (half - ds, p.trunk_height, p.trunk_z_movement);
        let pitch = p.trunk_pitch
            + p.trunk_pitch_p_coef_forward * next.x
            + p.trunk_pitch_p_coef_turn * next.theta.abs();
        let pause = 0.5 * p.trunk_pause * half;
        let apex_y = |t: f64, y: f64| -> Vec<Knot> {
            if pause > 0.0 {
                vec![r(t - pause, y), r(t + pause, y)]
            } else {
                vec![r(t, y)]
            }
        };
        let splines = if state == WalkState::StartMovement {
            // Feet on the ground: the trunk heads for the apex over the first step's support.
            [
                from_start(start[0], &[Knot::moving(t_next, apex_n[0], 0.0)])?,
                from_start(start[1], &apex_y(t_next, apex_n[1]))?,
                from_start(start[2], &[r(half, h)])?,
                from_start(start[3], &[r(half, 0.0)])?,
                from_start(start[4], &[r(t_next, p.trunk_pitch)])?,
                from_start(start[5], &[r(t_next, 0.5 * next.theta)])?,
            ]
        } else {
            // The first step's support apex falls into its double support (first_step_trunk_phase
            // −0.5), where the start movement has already brought the trunk: it heads straight
            // for the apex over the next support instead.
            let support_apex = !first;
            let mut x_knots = vec![Knot::moving(t_next, apex_n[0], next.x / half)];
            let mut y_knots = apex_y(t_next, apex_n[1]);
            let mut roll_knots = vec![r(t_next, 0.0)];
            let mut pitch_knots = vec![r(t_next, pitch)];
            let mut yaw_knots = vec![Knot::moving(t_next, last.theta + turn, turn / period)];
            if support_apex {
                x_knots.push(Knot::moving(
                    t_support,
                    apex_s[0],
                    (next.x - last.x) / period,
                ));
                y_knots.extend(apex_y(t_support, apex_s[1]));
                roll_knots.push(r(t_support, 0.0));
                pitch_knots.push(r(t_support, pitch));
                yaw_knots.push(Knot::moving(
                    t_support,
                    last.theta + 0.5 * turn,
                    turn / period,
                ));
            }
            let z_knots = [
                r(0.5 * ds, h),
                r(ds + 0.5 * ss, h + zm),
                r(half + 0.5 * ds, h),
                r(half + ds + 0.5 * ss, h + zm),
                r(period + 0.5 * ds, h),
            ];
            [
                from_start(start[0], &x_knots)?,
                from_start(start[1], &y_knots)?,
                from_start(start[2], &z_knots)?,
                from_start(start[3], &roll_knots)?,
                from_start(start[4], &pitch_knots)?,
                from_start(start[5], &yaw_knots)?,
            ]
        };
        Ok(PoseSplines(splines))
    }
}
