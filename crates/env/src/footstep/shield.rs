//! The shield: a safety layer between the policy and the robot (`[env.shield]`).
//!
//! The policy proposes a double step. The shield predicts where that step would take the torso
//! and checks the prediction against the obstacles as the robot senses them: the points its 36
//! rays hit (spec §3), which are measured from the true pose, so localization noise does not
//! reach them. If the torso, on its straight path to the predicted pose, would come closer than
//! the thesis' collision radius (0.1 m, spec §2) plus a margin to one of those points (the rays
//! see only an obstacle's near side), the shield sends instead the alternative nearest
//! to the proposal (in action space) whose prediction keeps clear. The alternatives are:
//! - the proposed step shortened to 80, 60, 40 and 20 %;
//! - its turns alone, and the feet back to their resting poses;
//! - its translations reversed, at 30 and 60 %, without the turns;
//! - its translations at 100 to 0 % with its turns and a sidestep of ±0.5 or ±1 (in action
//!   units) added to both feet, so that a robot pressed against an obstacle slides along it.
//!
//! If none keeps clear, it sends the one that comes least close. This is a safety layer in the
//! sense of safe reinforcement learning: the learned policy stays the controller, and the layer
//! changes its step only where its sensing says the step is unsafe, as a robot's reflex on its
//! range sensor would. It predicts the step's motion with the footstep geometry of the 2D
//! model, which the simulated robot of footstep3d follows only roughly. The rays sample the
//! obstacles' surfaces 10° apart, so between two rays a surface can lie a few millimetres
//! closer than the nearest point. Rewards, the observed action history and the outcome see the
//! step that was sent, and the collision rule of every evaluation stays the thesis' own.

use super::rays::{NUM_RAYS, hit_points};
use super::scenario::ROBOT_RADIUS;
use super::task::ACTION_DIM;
use crate::api::EnvError;
use serde::{Deserialize, Serialize};
use walk::Pose2;

/// The widest margin a configuration may ask for [m]: the robot's own radius again.
pub const MAX_SHIELD_MARGIN: f64 = 0.1;

/// Options of the shield (`[env.shield]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShieldOptions {
    /// The clearance beyond the 0.1 m collision radius the predicted torso must keep from
    /// every point the rays hit [m]; 0 by default. A margin also keeps the torso that much
    /// farther from the ball, whose keep-out then covers more of the goal's success disc.
    pub margin: f64,
}

impl ShieldOptions {
    /// Checks the range; the error names the key, its value and what is allowed.
    pub fn validate(&self) -> Result<(), EnvError> {
        if !(0.0..=MAX_SHIELD_MARGIN).contains(&self.margin) {
            return Err(EnvError::Config(format!(
                "env.shield.margin = {}: must be in [0, {MAX_SHIELD_MARGIN}] m",
                self.margin
            )));
        }
        Ok(())
    }

    /// The options in words: `shielded with a 0.02 m margin`.
    pub fn describe(&self) -> String {
        format!("shielded with a {} m margin", self.margin)
    }
}

/// Where along the straight path to a predicted pose the shield checks the clearance.
const PATH_FRACTIONS: [f64; 4] = [0.25, 0.5, 0.75, 1.0];
/// The fractions of the proposed step the shield tries shortened.
const SHORTENED: [f64; 4] = [0.8, 0.6, 0.4, 0.2];
/// The fractions of the proposed translations the shield tries reversed.
const REVERSED: [f64; 2] = [0.3, 0.6];
/// The fractions of the proposed translations the shield tries with a sidestep.
const SIDESTEPPED: [f64; 6] = [1.0, 0.8, 0.6, 0.4, 0.2, 0.0];
/// The sidesteps the shield adds to both steps' lateral components (in action units).
const SIDESTEPS: [f64; 4] = [-1.0, -0.5, 0.5, 1.0];

/// The steps the shield may send for the `proposed` one: the proposal, shortened, its turns
/// alone, the resting step, its translations reversed, and its translations shortened with
/// a sidestep to either side (turns kept), so that the robot can slide along an obstacle.
fn alternatives(proposed: &[f64; ACTION_DIM]) -> impl Iterator<Item = [f64; ACTION_DIM]> {
    let with_turns = |mut step: [f64; ACTION_DIM]| {
        (step[2], step[5]) = (proposed[2], proposed[5]);
        step
    };
    let translated = |s: f64| proposed.map(|a| a * s);
    let shortened = SHORTENED.map(translated);
    let reversed = REVERSED.map(|s| {
        let mut back = translated(-s);
        (back[2], back[5]) = (0.0, 0.0);
        back
    });
    let sidestepped = SIDESTEPPED.into_iter().flat_map(move |s| {
        SIDESTEPS.map(|side| {
            let mut step = with_turns(translated(s));
            for lateral in [1, 4] {
                step[lateral] = (step[lateral] + side).clamp(-1.0, 1.0);
            }
            step
        })
    });
    std::iter::once(*proposed)
        .chain(shortened)
        .chain([with_turns([0.0; ACTION_DIM]), [0.0; ACTION_DIM]])
        .chain(reversed)
        .chain(sidestepped)
}

/// The step to send for the `proposed` one: of the alternatives whose predicted torso keeps
/// clear of every point the `rays` hit, the nearest to the proposal (Euclidean, in action
/// space; the earlier on a tie), else the one that comes least close. `rays` are the ray
/// distances from the robot's pose (as [`super::rays::cast_rays`] measures them) and
/// `motion(step)` the navigation pose's displacement by a step in the robot's frame.
pub fn filter(
    options: &ShieldOptions,
    rays: &[f32; NUM_RAYS],
    proposed: &[f64; ACTION_DIM],
    motion: impl Fn(&[f64; ACTION_DIM]) -> Pose2,
) -> [f64; ACTION_DIM] {
    let keep_out = ROBOT_RADIUS + options.margin;
    let (mut hits, mut n) = ([(0.0, 0.0); NUM_RAYS], 0);
    for point in hit_points(rays) {
        (hits[n], n) = (point, n + 1);
    }
    let hits = &hits[..n];
    // The least distance to a hit point beyond the keep-out radius, along the straight path
    // to the predicted pose (the rays see only the near side of an obstacle, so an end pose
    // behind it would seem clear).
    let clearance = |step: &[f64; ACTION_DIM]| {
        let p = motion(step);
        PATH_FRACTIONS
            .iter()
            .flat_map(|f| {
                hits.iter()
                    .map(move |(x, y)| (x - f * p.x).hypot(y - f * p.y))
            })
            .fold(f64::INFINITY, f64::min)
            - keep_out
    };
    let own = clearance(proposed);
    if own >= 0.0 {
        return *proposed;
    }
    let change = |step: &[f64; ACTION_DIM]| -> f64 {
        step.iter()
            .zip(proposed)
            .map(|(a, b)| (a - b).powi(2))
            .sum()
    };
    let (mut nearest_clear, mut least_close) = (None, (own, *proposed));
    // The proposal, the first alternative, was just found too close.
    for step in alternatives(proposed).skip(1) {
        let c = clearance(&step);
        if c >= 0.0 {
            let d = change(&step);
            if nearest_clear.is_none_or(|(best, _)| d < best) {
                nearest_clear = Some((d, step));
            }
        } else if c > least_close.0 {
            least_close = (c, step);
        }
    }
    nearest_clear.map_or(least_close.1, |(_, step)| step)
}

#[cfg(test)]
mod tests {
    use super::super::rays::cast_rays;
    use super::super::scenario::Circle;
    use super::*;
    use walk::{Feet, FootstepGeometry};

    fn circle(x: f64, y: f64, radius: f64) -> Circle {
        Circle { x, y, radius }
    }

    /// The 2D model's displacement of the navigation pose from standing feet.
    fn motion_from_standing(step: &[f64; ACTION_DIM]) -> Pose2 {
        let geometry = FootstepGeometry::default();
        let feet = Feet::standing(geometry.foot_distance);
        feet.navigation_pose()
            .to_local(&geometry.double_step(&feet, step).navigation_pose())
    }

    /// The rays from the origin, heading along x.
    fn rays(circles: &[Circle]) -> [f32; NUM_RAYS] {
        let mut rays = [0.0; NUM_RAYS];
        cast_rays(&Pose2::IDENTITY, circles, &mut rays);
        rays
    }

    /// The least distance of the torso after `step` (from standing at the origin) to a
    /// surface, and to a point the rays hit along its path there.
    fn nearest(circles: &[Circle], step: &[f64; ACTION_DIM]) -> (f64, f64) {
        let p = motion_from_standing(step);
        let surface = circles
            .iter()
            .map(|c| c.surface_distance(p.x, p.y))
            .fold(f64::INFINITY, f64::min);
        let rays = rays(circles);
        let sensed = PATH_FRACTIONS
            .iter()
            .flat_map(|f| hit_points(&rays).map(move |(x, y)| (x - f * p.x).hypot(y - f * p.y)))
            .fold(f64::INFINITY, f64::min);
        (surface, sensed)
    }

    fn filtered(circles: &[Circle], proposed: [f64; ACTION_DIM]) -> [f64; ACTION_DIM] {
        filter(
            &ShieldOptions::default(),
            &rays(circles),
            &proposed,
            motion_from_standing,
        )
    }

    /// Asserts that `sent` keeps clear of the sensed points (and of the surfaces, but for the
    /// few millimetres the rays miss between them), and that no alternative that keeps clear
    /// is nearer to the proposal.
    fn assert_nearest_clear(circles: &[Circle], proposed: &[f64; ACTION_DIM], sent: &[f64; 6]) {
        let change = |step: &[f64; ACTION_DIM]| -> f64 {
            step.iter()
                .zip(proposed)
                .map(|(a, b)| (a - b).powi(2))
                .sum()
        };
        let (surface, sensed) = nearest(circles, sent);
        assert!(
            sensed >= ROBOT_RADIUS && surface > ROBOT_RADIUS - 0.005,
            "{sent:?}"
        );
        for step in alternatives(proposed) {
            if nearest(circles, &step).1 >= ROBOT_RADIUS {
                assert!(
                    change(&step) >= change(sent),
                    "{step:?} is clear and nearer"
                );
            }
        }
    }

    const FULL_AHEAD: [f64; ACTION_DIM] = [1.0, 0.0, 0.0, 1.0, 0.0, 0.0];

    #[test]
    fn a_step_that_keeps_clear_is_sent_unchanged() {
        let far = [circle(2.0, 2.0, 0.2)];
        let proposed = [0.3, -0.2, 0.5, 0.7, 0.1, -0.4];
        assert_eq!(filtered(&far, proposed), proposed);
        assert_eq!(filtered(&[], proposed), proposed);
    }

    #[test]
    fn a_step_into_an_obstacle_becomes_the_nearest_that_keeps_clear() {
        let ahead = [circle(0.45, 0.0, 0.2)];
        assert!(nearest(&ahead, &FULL_AHEAD).0 < ROBOT_RADIUS);
        let sent = filtered(&ahead, FULL_AHEAD);
        // Here that is the proposal shortened: 60 % of it keeps 0.11 m.
        assert_eq!(sent, FULL_AHEAD.map(|a| a * 0.6));
        assert_nearest_clear(&ahead, &FULL_AHEAD, &sent);
    }

    #[test]
    fn pressed_against_an_obstacle_it_slides_along_or_backs_away() {
        for obstacle in [circle(0.22, 0.0, 0.1), circle(0.18, 0.0, 0.1)] {
            let sent = filtered(&[obstacle], FULL_AHEAD);
            assert_ne!(sent, FULL_AHEAD);
            assert_nearest_clear(&[obstacle], &FULL_AHEAD, &sent);
        }
        // Too close already (0.08 m), it gains clearance.
        let touching = [circle(0.18, 0.0, 0.1)];
        let sent = filtered(&touching, FULL_AHEAD);
        assert!(nearest(&touching, &sent).0 > nearest(&touching, &[0.0; ACTION_DIM]).0);
    }

    #[test]
    fn with_no_way_out_it_sends_the_step_that_comes_least_close() {
        let walls = [
            circle(0.18, 0.0, 0.12),
            circle(-0.18, 0.0, 0.12),
            circle(0.0, 0.18, 0.12),
            circle(0.0, -0.18, 0.12),
        ];
        let sent = filtered(&walls, FULL_AHEAD);
        let best = nearest(&walls, &sent).1;
        assert!(best < ROBOT_RADIUS);
        assert!(alternatives(&FULL_AHEAD).all(|step| nearest(&walls, &step).1 <= best));
    }

    #[test]
    fn a_margin_keeps_the_torso_farther() {
        let ahead = [circle(0.45, 0.0, 0.2)];
        let wide = filter(
            &ShieldOptions { margin: 0.05 },
            &rays(&ahead),
            &FULL_AHEAD,
            motion_from_standing,
        );
        let (_, sensed) = nearest(&ahead, &wide);
        assert!(sensed >= ROBOT_RADIUS + 0.05, "{wide:?}");
        assert!(wide[0] < filtered(&ahead, FULL_AHEAD)[0]);
    }

    #[test]
    fn margins_outside_their_range_are_refused_by_name() {
        for margin in [-0.01, 0.2, f64::NAN] {
            let err = ShieldOptions { margin }.validate().unwrap_err().to_string();
            assert!(err.contains("env.shield.margin"), "{err}");
        }
        assert!(ShieldOptions { margin: 0.05 }.validate().is_ok());
    }
}
