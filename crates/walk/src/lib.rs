//! Walking geometry for the Wolfgang-OP: planar poses, footsteps and the walking engine.
//!
//! - [`pose`]: [`Pose2`], the planar pose with composition and the circular mean, and [`wrap_angle`].
//! - [`footstep`]: the footstep model of SPEC §1 (thesis §5.1, §5.4, Fig. 5.6): which foot flies,
//!   its resting pose beside the support foot, how a scaled action places it, and the double step
//!   that one environment step performs.
//! - [`spline`]: C² piecewise quintic splines through knots with position, velocity and
//!   acceleration.
//! - [`kinematics`]: forward and inverse kinematics of the two 6-DoF legs from the URDF.
//!
//! Pure math without physics; both the 2D environment and the walking engine build on it.

pub mod footstep;
pub mod kinematics;
pub mod pose;
pub mod spline;

pub use footstep::{Feet, Foot, Footstep, FootstepGeometry, StepLimits};
pub use kinematics::{IkError, IkSolution, LegKinematics};
pub use pose::{Pose2, wrap_angle};
pub use spline::{Knot, SmoothSpline, SplineError};
