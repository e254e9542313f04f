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
//! A step keeps clear only if the robot can still stop after it: the torso's path on to where
//! the resting step that follows would take it (a walking robot cannot halt at once; its
//! trailing foot still catches up) must keep clear as well. Without that look-ahead a fast
//! step towards an obstacle passes, and the next step, whatever it is, collides.
//! Standing still comes last among the steps that keep clear: a deterministic policy whose
//! step was stopped that way proposes the same step again from the same state, and the robot
//! would stand until the time runs out. If none keeps clear, it sends the one that comes
//! least close.
//!
//! This is a safety layer in the sense of safe reinforcement learning: the learned policy
//! stays the controller, and the layer changes its step only where its sensing says the step
//! is unsafe, as a robot's reflex on its range sensor would. It predicts the step's motion
//! with the footstep geometry of the 2D model, which the simulated robot of footstep3d
//! follows only roughly. The rays sample the obstacles' surfaces 10° apart, so between two
//! rays a surface can lie a few millimetres closer than the nearest point. Rewards, the
//! observed action history and the outcome see the step that was sent, and the collision rule
//! of every evaluation stays the thesis' own.

use super::rays::{NUM_RAYS, hit_points};
use super::scenario::ROBOT_RADIUS;
use super::task::ACTION_DIM;
use crate::api::EnvError;
use serde::{Deserialize, Serialize};
use walk::{Feet, FootstepGeometry, Pose2};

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
/// A step that moves the torso less than this [m] and turns it less than [`STILL_TURN`]
/// [rad] leaves the robot standing where it is.
const STILL_DISTANCE: f64 = 0.005;
/// See [`STILL_DISTANCE`].
const STILL_TURN: f64 = 0.02;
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

/// Where the navigation pose of a robot standing on `feet` would be, in its own frame, after
/// `step` and after the resting step (all zeros) that follows it, as `geometry` predicts.
fn motion(geometry: &FootstepGeometry, feet: &Feet, step: &[f64; ACTION_DIM]) -> [Pose2; 2] {
    let stepped = geometry.double_step(feet, step);
    let stopped = geometry.double_step(&stepped, &[0.0; ACTION_DIM]);
    let standing = feet.navigation_pose();
    [stepped, stopped].map(|f| standing.to_local(&f.navigation_pose()))
}

/// The points the shield checks along a step's `motion`: the torso's straight paths from
/// where it stands to the stepped pose and on to the stopped one, at [`PATH_FRACTIONS`].
fn path([stepped, stopped]: [Pose2; 2]) -> impl Iterator<Item = (f64, f64)> {
    [(Pose2::IDENTITY, stepped), (stepped, stopped)]
        .into_iter()
        .flat_map(|(from, to)| {
            PATH_FRACTIONS
                .iter()
                .map(move |f| (from.x + f * (to.x - from.x), from.y + f * (to.y - from.y)))
        })
}

/// How far `step` is from the `proposed` one in action space (squared Euclidean), the
/// shield's measure of how much it changes the policy's step.
fn change(step: &[f64; ACTION_DIM], proposed: &[f64; ACTION_DIM]) -> f64 {
    step.iter()
        .zip(proposed)
        .map(|(a, b)| (a - b).powi(2))
        .sum()
}

/// Whether a step's `motion` leaves the torso where it stood (the resting step from resting
/// feet does).
fn stands_still([stepped, _]: &[Pose2; 2]) -> bool {
    stepped.x.hypot(stepped.y) < STILL_DISTANCE && stepped.theta.abs() < STILL_TURN
}

/// The step to send for the `proposed` one: of the alternatives whose predicted torso keeps
/// clear of every point the `rays` hit, the nearest to the proposal (Euclidean, in action
/// space; the earlier on a tie; one that leaves the robot standing where it is only if no
/// other keeps clear), else the one that comes least close. `rays` are the ray
/// distances from the robot's pose (as [`super::rays::cast_rays`] measures them) and
/// `feet` where the robot stands, whose steps `geometry` predicts, each with the resting
/// step after it.
pub fn filter(
    options: &ShieldOptions,
    rays: &[f32; NUM_RAYS],
    proposed: &[f64; ACTION_DIM],
    geometry: &FootstepGeometry,
    feet: &Feet,
) -> [f64; ACTION_DIM] {
    let keep_out = ROBOT_RADIUS + options.margin;
    let (mut hits, mut n) = ([(0.0, 0.0); NUM_RAYS], 0);
    for point in hit_points(rays) {
        (hits[n], n) = (point, n + 1);
    }
    let hits = &hits[..n];
    // The least distance to a hit point beyond the keep-out radius, along the straight paths
    // to the predicted pose and on to where stopping would take the torso (the rays see only
    // the near side of an obstacle, so an end pose behind it would seem clear).
    let clearance = |predicted: [Pose2; 2]| {
        path(predicted)
            .flat_map(|(px, py)| hits.iter().map(move |(x, y)| (x - px).hypot(y - py)))
            .fold(f64::INFINITY, f64::min)
            - keep_out
    };
    let own = clearance(motion(geometry, feet, proposed));
    if own >= 0.0 {
        return *proposed;
    }
    let (mut nearest_clear, mut least_close) = (None, (own, *proposed));
    // The proposal, the first alternative, was just found too close.
    for step in alternatives(proposed).skip(1) {
        let predicted = motion(geometry, feet, &step);
        let c = clearance(predicted);
        if c >= 0.0 {
            // Standing still ranks after every other step that keeps clear (module docs).
            let d = (stands_still(&predicted), change(&step, proposed));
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

    fn circle(x: f64, y: f64, radius: f64) -> Circle {
        Circle { x, y, radius }
    }

    /// The 2D model's motion of the navigation pose from standing feet ([`motion`]).
    fn motion_from_standing(step: &[f64; ACTION_DIM]) -> [Pose2; 2] {
        motion(&FootstepGeometry::default(), &standing(), step)
    }

    /// Feet standing at the origin, heading along x.
    fn standing() -> Feet {
        Feet::standing(FootstepGeometry::default().foot_distance)
    }

    /// The rays from the origin, heading along x.
    fn rays(circles: &[Circle]) -> [f32; NUM_RAYS] {
        let mut rays = [0.0; NUM_RAYS];
        cast_rays(&Pose2::IDENTITY, circles, &mut rays);
        rays
    }

    /// The least distance of the torso after `step` (from standing at the origin) and after
    /// stopping to a surface, and of the torso along its path there to a point the rays hit.
    fn nearest(circles: &[Circle], step: &[f64; ACTION_DIM]) -> (f64, f64) {
        let poses = motion_from_standing(step);
        let surface = poses
            .iter()
            .flat_map(|p| circles.iter().map(|c| c.surface_distance(p.x, p.y)))
            .fold(f64::INFINITY, f64::min);
        let rays = rays(circles);
        let sensed = path(poses)
            .flat_map(|(px, py)| hit_points(&rays).map(move |(x, y)| (x - px).hypot(y - py)))
            .fold(f64::INFINITY, f64::min);
        (surface, sensed)
    }

    fn filtered(circles: &[Circle], proposed: [f64; ACTION_DIM]) -> [f64; ACTION_DIM] {
        filter(
            &ShieldOptions::default(),
            &rays(circles),
            &proposed,
            &FootstepGeometry::default(),
            &standing(),
        )
    }

    /// Asserts that `sent` keeps clear of the sensed points (and of the surfaces, but for the
    /// few millimetres the rays miss between them), and that no alternative that keeps clear
    /// is nearer to the proposal.
    fn assert_nearest_clear(circles: &[Circle], proposed: &[f64; ACTION_DIM], sent: &[f64; 6]) {
        let (surface, sensed) = nearest(circles, sent);
        assert!(
            sensed >= ROBOT_RADIUS && surface > ROBOT_RADIUS - 0.005,
            "{sent:?}"
        );
        let still = |step: &[f64; ACTION_DIM]| stands_still(&motion_from_standing(step));
        for step in alternatives(proposed) {
            if nearest(circles, &step).1 >= ROBOT_RADIUS && still(&step) <= still(sent) {
                assert!(
                    change(&step, proposed) >= change(sent, proposed),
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
        // Here that is the proposal shortened: 40 % of it keeps 0.1 m, stopping included.
        assert_eq!(sent, FULL_AHEAD.map(|a| a * 0.4));
        assert_nearest_clear(&ahead, &FULL_AHEAD, &sent);
    }

    #[test]
    fn a_step_after_which_the_robot_could_not_stop_clear_is_refused() {
        // A full step ahead, then the trailing foot catches up: the torso moves on.
        let [stepped, stopped] = motion_from_standing(&FULL_AHEAD);
        assert!(stopped.x > stepped.x + 0.02, "{stepped:?} {stopped:?}");
        // An obstacle whose surface the stepped torso clears by 2 cm more than the radius,
        // but the stopped one does not reach.
        let radius = 0.2;
        let ahead = [circle(
            stepped.x + ROBOT_RADIUS + 0.02 + radius,
            0.0,
            radius,
        )];
        assert!(ahead[0].surface_distance(stopped.x, stopped.y) < ROBOT_RADIUS);
        let sent = filtered(&ahead, FULL_AHEAD);
        assert_ne!(sent, FULL_AHEAD);
        assert_nearest_clear(&ahead, &FULL_AHEAD, &sent);
    }

    #[test]
    fn a_stopped_step_moves_the_robot_rather_than_leaving_it_standing() {
        // Facing an obstacle 0.105 m ahead: standing keeps clear, the steps ahead do not.
        let ahead = [circle(ROBOT_RADIUS + 0.005 + 0.2, 0.0, 0.2)];
        let rest = [0.0; ACTION_DIM];
        assert!(nearest(&ahead, &rest).1 >= ROBOT_RADIUS);
        let sent = filtered(&ahead, FULL_AHEAD);
        assert!(!stands_still(&motion_from_standing(&sent)), "{sent:?}");
        assert_nearest_clear(&ahead, &FULL_AHEAD, &sent);
        // Standing still was nearer to the proposal, and would have been sent before.
        assert!(change(&rest, &FULL_AHEAD) < change(&sent, &FULL_AHEAD));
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
            &FootstepGeometry::default(),
            &standing(),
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
