//! The classical navigation baseline (thesis §4, spec §7): the Bit-Bots' navigation2 setup of
//! 2022 rebuilt natively, the yardstick the learned footstep policy is measured against.
//!
//! ```text
//!   cli ──► baseline ──► env (Controller, scenarios), walk (step limits), hpo (its search space)
//!
//!   scenario ──► costmap ──► planner (Theta*) ──► local planner (carrot) ──► velocity
//!                                                                 ──► footsteps (the env's action)
//! ```
//!
//! - [`costmap`]: the grid with its obstacle and inflation layers (§4.1), from a scenario's
//!   obstacles and ball.
//! - [`planner`]: the global planner (§4.2): Theta*, Lazy Theta* or A* on the costmap, and what
//!   it does when the robot stands inside an inflated obstacle (§6.2.2).
//! - [`local`]: the carrot local planner (§4.3): the global path → a velocity (v_x, v_y, ω).
//! - [`params`]: all parameters in one struct, with the `reference` (2022) and `tuned` presets.
//! - [`search`]: the tuning problem — the search space as a table and the score on training
//!   scenario sets (`cli tune-baseline`).
//! - [`controller`]: [`BaselineController`], the [`env::Controller`] that runs the approach
//!   strategy (§4.4), replans every step and turns the velocity into footsteps with the walking
//!   engine's velocity rule, so that it drives any footstep environment.

#![warn(missing_docs)]

pub mod controller;
pub mod costmap;
pub mod local;
pub mod params;
pub mod planner;
pub mod recorder;
pub mod search;

pub use controller::{BaselineController, LastPlan, Phase, PlanView, velocity_to_action};
pub use costmap::{Costmap, CostmapParams};
pub use local::{CarrotPlanner, LocalCommand, LocalPlannerParams};
pub use params::{ApproachParams, BaselineParams, ParamsError, Preset};
pub use planner::{Algorithm, Planner, PlannerParams};
pub use recorder::PlanRecorder;
