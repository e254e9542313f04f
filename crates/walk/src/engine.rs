//! The quintic walking engine: the walk cycle, its state machine and the two command modes.
//!
//! An algorithm of the Bit-Bots Quintic Walk (thesis §3.3), written from its description in
//! `reference/NOTES-bitbots.md`. Every single step (half a cycle of period `T = 1/freq`) the
//! engine builds twelve quintic splines in the frame of the support foot: x, y, z, roll, pitch
//! and yaw of the flying foot and of the trunk. The first knot of each trunk spline is the
//! trunk's state at the end of the previous step re-expressed in the new support frame, so the
//! trunk is C² across support switches; the flying foot starts at rest where it stood and ends
//! at rest on its target, so it lands exactly on the commanded footstep.
//!
//! States: `Idle` → `StartMovement` (one half period of double support in which only the trunk
//! moves toward the first support foot) → `StartStep` (the first step, with the first-step
//! trunk phase and swing) → `Walking` … → `StopStep` (the flying foot steps back to its
//! resting pose) → `StopMovement` (the trunk returns to the standing pose) → `Idle`.
//!
//! Commands: footstep mode takes a queue of footsteps (spec §1: the offset from the flying
//! foot's resting pose in the support foot's frame), velocity mode turns a velocity into one
//! footstep per step ([`crate::velocity`]). A step is planned lazily, when the first update
//! after the previous step's end arrives, so a caller that stops exactly at a step's end (see
//! [`WalkEngine::time_to_step_end`]) can still queue the next footstep.

mod trajectory;

use crate::footstep::{Feet, Foot, Footstep, FootstepGeometry};
use crate::params::{ParamError, WalkParams};
use crate::pose::Pose2;
use crate::spline::SplineError;
use crate::velocity::{Velocity, footstep_from_velocity};
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use thiserror::Error;
use trajectory::{PoseSplines, reframe};

/// The longest time one update may cover [s] (a control loop ticks far more often).
pub const MAX_UPDATE: f64 = 10.0;

/// Times closer than this [s] count as equal when an update reaches a step's end.
const TIME_EPS: f64 = 1e-12;

/// Why the engine refused a command or an update.
#[derive(Debug, Error, PartialEq)]
pub enum EngineError {
    /// The parameters are invalid.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A command holds NaN or an infinity.
    #[error("walking command {0} is not finite")]
    NonFinite(&'static str),
    /// Footsteps must alternate feet.
    #[error("footstep for the {got:?} foot queued, but the {expected:?} foot steps next")]
    WrongFoot {
        /// The foot that steps next.
        expected: Foot,
        /// The foot the command was for.
        got: Foot,
    },
    /// The time step is negative, not finite or longer than [`MAX_UPDATE`].
    #[error("update time step {0} s is invalid: it must be in [0, 10] s")]
    BadTimeStep(f64),
    /// A trajectory could not be built (a command too large to be represented).
    #[error("trajectory could not be built: {0}")]
    Spline(#[from] SplineError),
}

/// Where the engine is in its state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum WalkState {
    /// Standing still.
    Idle,
    /// Double support while the trunk shifts toward the first support foot.
    StartMovement,
    /// The first step.
    StartStep,
    /// Walking.
    Walking,
    /// The flying foot returns to its resting pose.
    StopStep,
    /// Double support while the trunk returns to the standing pose.
    StopMovement,
}

/// What the engine plans for one control tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkOutput {
    /// The state machine's state.
    pub state: WalkState,
    /// Phase of the walking cycle in [0, 1): below 0.5 the left foot supports, above the right.
    pub phase: f64,
    /// The foot on the ground (both are in double support).
    pub support: Foot,
    /// Whether both feet are on the ground.
    pub double_support: bool,
    /// The flying foot's sole in the support sole's frame.
    pub support_to_flying: Isometry3<f64>,
    /// The trunk (torso) in the support sole's frame.
    pub support_to_trunk: Isometry3<f64>,
    /// The support sole in the world (odometry) frame, where the robot started standing
    /// around the origin.
    pub support_in_world: Isometry3<f64>,
}

impl WalkOutput {
    /// The flying foot: the one not supporting.
    pub fn flying(&self) -> Foot {
        self.support.other()
    }

    /// The trunk in the world frame.
    pub fn trunk_in_world(&self) -> Isometry3<f64> {
        self.support_in_world * self.support_to_trunk
    }

    /// A sole in the world frame.
    pub fn foot_in_world(&self, foot: Foot) -> Isometry3<f64> {
        if foot == self.support {
            self.support_in_world
        } else {
            self.support_in_world * self.support_to_flying
        }
    }

    /// A sole in the trunk's frame: the target of that leg's inverse kinematics.
    pub fn foot_in_trunk(&self, foot: Foot) -> Isometry3<f64> {
        let trunk_to_support = self.support_to_trunk.inverse();
        if foot == self.support {
            trunk_to_support
        } else {
            trunk_to_support * self.support_to_flying
        }
    }
}

/// How the engine gets its footsteps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
enum Mode {
    Footsteps,
    Velocity(Velocity),
}
/// The quintic walking engine (see the module documentation). Serialisable (serde) mid-walk:
/// a deserialised engine continues exactly as the original would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkEngine {
    params: WalkParams,
    geometry: FootstepGeometry,
    half: f64,
    double_support: f64,
    state: WalkState,
    support: Foot,
    /// Time since the current single step began [s], in [0, half].
    t: f64,
    /// The flying foot's target: its pose at the end of the current step, in the support
    /// frame.
    next: Pose2,
    support_in_world: Pose2,
    flying_splines: PoseSplines,
    trunk_splines: PoseSplines,
    mode: Mode,
    queue: VecDeque<(Foot, Footstep)>,
    stop_requested: bool,
}

impl WalkEngine {
    /// A standing engine with the feet at (0, ±d_s/2, 0) in the world frame.
    pub fn new(params: WalkParams) -> Result<Self, EngineError> {
        params.validate()?;
        let geometry = params.geometry();
        let half = params.half_period();
        // Standing, support right: the left foot rests beside it.
        let rest = geometry.resting_pose(&Pose2::IDENTITY, Foot::Left);
        let mut engine = WalkEngine {
            params,
            geometry,
            half,
            double_support: params.double_support_ratio * half,
            state: WalkState::Idle,
            support: Foot::Right,
            t: half,
            next: rest,
            support_in_world: Pose2::new(0.0, -0.5 * params.foot_distance, 0.0),
            flying_splines: PoseSplines::constant([rest.x, rest.y, 0.0, 0.0, 0.0, rest.theta]),
            trunk_splines: PoseSplines::constant([0.0; 6]),
            mode: Mode::Footsteps,
            queue: VecDeque::new(),
            stop_requested: false,
        };
        engine.trunk_splines = PoseSplines::constant(engine.standing_trunk(&rest));
        Ok(engine)
    }

    /// The parameters in use.
    pub fn params(&self) -> &WalkParams {
        &self.params
    }

    /// The footstep model in use (`d_s` and the separation clamp of spec §1).
    pub fn geometry(&self) -> &FootstepGeometry {
        &self.geometry
    }

    /// The state machine's state.
    pub fn state(&self) -> WalkState {
        self.state
    }

    /// The current support foot.
    pub fn support(&self) -> Foot {
        self.support
    }

    /// Phase of the cycle in [0, 1): [0, 0.5) while the left foot supports, [0.5, 1) while the
    /// right one does.
    pub fn phase(&self) -> f64 {
        let base = match self.support {
            Foot::Left => 0.0,
            Foot::Right => 0.5,
        };
        (base + self.t / (2.0 * self.half)).rem_euclid(1.0)
    }

    /// Time left until the current single step ends [s]; 0 when standing.
    pub fn time_to_step_end(&self) -> f64 {
        self.half - self.t
    }

    /// Both feet in the world frame where the current step leaves them: the support foot
    /// and the flying foot's target (the 2D footprints of spec §1).
    pub fn planned_feet(&self) -> Feet {
        let flying = self.support_in_world.compose(&self.next);
        let mut feet = Feet {
            left: self.support_in_world,
            right: self.support_in_world,
        };
        *feet.foot_mut(self.support.other()) = flying;
        feet
    }

    /// The foot that takes the next step that has not been planned yet, if it is determined:
    /// `None` while standing or stopping (a new walk may start with either foot).
    fn next_flying(&self) -> Option<Foot> {
        match self.state {
            WalkState::Idle | WalkState::StopStep | WalkState::StopMovement => None,
            // The current support foot flies in the step after this one.
            WalkState::StartMovement | WalkState::StartStep | WalkState::Walking => {
                Some(self.support)
            }
        }
    }

    /// Footstep mode: queues a footstep for `foot` (spec §1: an offset from its resting pose
    /// in the support foot's frame). Feet must alternate; a standing robot starts walking
    /// with the first queued foot. When the queue runs dry the robot stops.
    pub fn push_footstep(&mut self, foot: Foot, step: Footstep) -> Result<(), EngineError> {
        if !(step.x.is_finite() && step.y.is_finite() && step.theta.is_finite()) {
            return Err(EngineError::NonFinite("footstep"));
        }
        if self.mode != Mode::Footsteps {
            self.mode = Mode::Footsteps;
            self.queue.clear();
        }
        let expected = match self.queue.back() {
            Some((last, _)) => Some(last.other()),
            None => self.next_flying(),
        };
        if let Some(expected) = expected.filter(|e| *e != foot) {
            return Err(EngineError::WrongFoot {
                expected,
                got: foot,
            });
        }
        self.queue.push_back((foot, step));
        self.stop_requested = false;
        Ok(())
    }

    /// Velocity mode: walks at `velocity` (robot frame) until [`WalkEngine::stop`]; a zero
    /// velocity steps in place. Discards queued footsteps.
    pub fn set_velocity(&mut self, velocity: Velocity) -> Result<(), EngineError> {
        if !velocity.is_finite() {
            return Err(EngineError::NonFinite("velocity"));
        }
        self.mode = Mode::Velocity(velocity);
        self.queue.clear();
        self.stop_requested = false;
        Ok(())
    }

    /// Stops: finishes the current step, steps back to the resting width and stands.
    /// Discards queued footsteps and the velocity.
    pub fn stop(&mut self) {
        self.mode = Mode::Footsteps;
        self.queue.clear();
        self.stop_requested = true;
    }

    fn has_work(&self) -> bool {
        match self.mode {
            Mode::Velocity(_) => !self.stop_requested,
            Mode::Footsteps => !self.queue.is_empty(),
        }
    }

    /// Advances the walk by `dt` seconds (crossing as many step ends as it covers, at most
    /// [`MAX_UPDATE`]) and returns the plan for the new instant.
    pub fn update(&mut self, dt: f64) -> Result<WalkOutput, EngineError> {
        if !(0.0..=MAX_UPDATE).contains(&dt) {
            return Err(EngineError::BadTimeStep(dt));
        }
        let mut remaining = dt;
        while remaining > 0.0 {
            if self.t >= self.half && !self.begin_next()? {
                break;
            }
            let left = self.half - self.t;
            if remaining + TIME_EPS >= left {
                // Rounding never leaves a step a hair short or starts the next one a hair in.
                remaining -= left;
                if remaining < TIME_EPS {
                    remaining = 0.0;
                }
                self.t = self.half;
            } else {
                self.t += remaining;
                remaining = 0.0;
            }
        }
        Ok(self.output())
    }

    /// The plan at the current instant.
    pub fn output(&self) -> WalkOutput {
        let lifting = matches!(
            self.state,
            WalkState::StartStep | WalkState::Walking | WalkState::StopStep
        );
        let s = &self.support_in_world;
        WalkOutput {
            state: self.state,
            phase: self.phase(),
            support: self.support,
            double_support: !lifting || self.t < self.double_support,
            support_to_flying: self.flying_splines.pose(self.t),
            support_to_trunk: self.trunk_splines.pose(self.t),
            support_in_world: Isometry3::from_parts(
                Translation3::new(s.x, s.y, 0.0),
                UnitQuaternion::from_euler_angles(0.0, 0.0, s.theta),
            ),
        }
    }

    /// At the end of a step: moves the state machine on and plans the next step; false if the
    /// robot stands and has nothing to do.
    fn begin_next(&mut self) -> Result<bool, EngineError> {
        let stop = self.stop_requested;
        let next = match self.state {
            WalkState::Idle => return self.start(),
            WalkState::StartMovement if stop => WalkState::StopMovement,
            WalkState::StartMovement => WalkState::StartStep,
            WalkState::StartStep | WalkState::Walking if stop || !self.has_work() => {
                WalkState::StopStep
            }
            WalkState::StartStep | WalkState::Walking => WalkState::Walking,
            WalkState::StopStep => WalkState::StopMovement,
            WalkState::StopMovement => {
                self.state = WalkState::Idle;
                self.stop_requested = false;
                return self.start();
            }
        };
        self.begin(next, true)?;
        Ok(true)
    }

    /// From standing: starts walking if there is something to do.
    fn start(&mut self) -> Result<bool, EngineError> {
        if !self.has_work() {
            return Ok(false);
        }
        let first = match self.mode {
            Mode::Footsteps => self.queue.front().map_or(Foot::Left, |(f, _)| *f),
            // spec §1: the left foot steps first.
            Mode::Velocity(_) => Foot::Left,
        };
        // The start movement's support is the foot that steps first.
        self.begin(WalkState::StartMovement, first != self.support)?;
        Ok(true)
    }

    /// Plans a step of kind `state`; `switch` swaps the support foot first.
    fn begin(&mut self, state: WalkState, switch: bool) -> Result<(), EngineError> {
        let trunk_end = self.trunk_splines.eval(self.t);
        let (trunk_start, last) = if switch {
            let landed = self.next;
            self.support_in_world = self.support_in_world.compose(&landed);
            self.support = self.support.other();
            (reframe(trunk_end, &landed), landed.inverse())
        } else {
            (trunk_end, self.next)
        };
        let flying = self.support.other();
        let next = match state {
            WalkState::StartStep | WalkState::Walking => {
                let step = match self.mode {
                    Mode::Velocity(v) => footstep_from_velocity(&self.params, &v, flying),
                    Mode::Footsteps => self
                        .queue
                        .pop_front()
                        .map_or(Footstep::default(), |(_, s)| s),
                };
                self.geometry.place(&Pose2::IDENTITY, flying, &step)
            }
            WalkState::StopStep => {
                self.geometry
                    .place(&Pose2::IDENTITY, flying, &Footstep::default())
            }
            WalkState::Idle | WalkState::StartMovement | WalkState::StopMovement => last,
        };
        self.flying_splines = self.flying_trajectory(state, &last, &next)?;
        self.trunk_splines = self.trunk_trajectory(state, &last, &next, trunk_start)?;
        self.state = state;
        self.next = next;
        self.t = 0.0;
        Ok(())
    }

    /// The trunk pose of a robot standing on the support foot with the other foot at
    /// `other`: centred between the feet plus the trunk offsets, at trunk height and pitch.
    fn standing_trunk(&self, other: &Pose2) -> [f64; 6] {
        let p = &self.params;
        [
            0.5 * other.x + p.trunk_x_offset,
            0.5 * other.y + p.trunk_y_offset,
            p.trunk_height,
            0.0,
            p.trunk_pitch,
            0.5 * other.theta,
        ]
    }
}
