//! Walking geometry for the Wolfgang-OP: planar poses, footsteps and the walking engine.
//!
//! ```text
//!   env (Footstep2d: footstep geometry; Footstep3d: the Walker)   baseline (step limits)
//!        │                                                           │
//!        ▼                                                           ▼
//!   walk:  footstep ──► engine (splines, state machine) ──► walker (engine + leg IK) ──► joint targets
//!                 ▲                                            │
//!            velocity                                      record (a walk tick by tick: `cli walk`)
//! ```
//!
//! - [`pose`]: [`Pose2`], the planar pose with composition and the circular mean, and [`wrap_angle`].
//! - [`footstep`]: the footstep model of spec §1 (thesis §5.1, §5.4, Fig. 5.6): which foot flies,
//!   its resting pose beside the support foot, how a scaled action places it, and the double step
//!   that one environment step performs.
//! - [`spline`]: C² piecewise quintic splines through knots with position, velocity and
//!   acceleration.
//! - [`params`]: the walking parameters ([`WalkParams`], the 2022 Wolfgang-OP simulator set by
//!   default) and their validation.
//! - [`velocity`]: velocity mode's rule turning (v_x, v_y, ω) into one footstep per step.
//! - [`engine`]: the quintic walking engine (thesis §3.3): per single step, splines of the
//!   flying foot and the trunk in the support foot's frame, the start/walk/stop state
//!   machine, footstep and velocity commands; it places footsteps with [`FootstepGeometry`].
//! - [`kinematics`]: forward and inverse kinematics of the two 6-DoF legs from the URDF.
//! - [`walker`]: one control tick: the engine's plan turned into 12 leg joint targets.
//! - [`record`]: a walk from footsteps or a velocity recorded tick by tick, with its landings
//!   (and, from a simulation, how far each landed from the plan).
//!
//! Pure math without physics; the 2D environment uses the footstep model, the 3D environment
//! and the baseline drive the [`Walker`].

#![warn(missing_docs)]

pub mod engine;
pub mod footstep;
pub mod kinematics;
pub mod params;
pub mod pose;
pub mod record;
pub mod spline;
pub mod velocity;
pub mod walker;

pub use engine::{EngineError, WalkEngine, WalkOutput, WalkState};
pub use footstep::{Feet, Foot, Footstep, FootstepGeometry, StepLimits};
pub use kinematics::{IkError, IkSolution, LEG_JOINT_NAMES, LegKinematics};
pub use params::{ParamError, WalkParams};
pub use pose::{Pose2, wrap_angle};
pub use spline::{Knot, SmoothSpline, SplineError};
pub use velocity::{Velocity, footstep_from_velocity};
pub use walker::{WalkError, WalkTick, Walker};
