//! The classical navigation baseline (thesis §4, spec §7): the Bit-Bots' navigation2 setup of
//! 2022 rebuilt natively, the yardstick the learned footstep policy is measured against.
//!
//! ```text
//!   cli ──► baseline ──► nav (costmap, global planner), env (Controller, scenarios),
//!                        walk (step limits), hpo (its search space)
//!
//!   scenario ──► costmap ──► planner (Theta*) ──► local planner (carrot) ──► velocity
//!                                                                 ──► footsteps (the env's action)
//! ```
//!
//! The costmap (§4.1) and the global planner (§4.2) are the `nav` crate's, shared with the
//! environment's route observation; this crate adds the rest:
//! - [`local`]: the carrot local planner (§4.3): the global path → a velocity (v_x, v_y, ω).
//! - [`params`]: all parameters in one struct, with the `reference` (2022) and `tuned` presets.
//! - [`search`]: the tuning problem — the search space as a table and the score on training
//!   scenario sets (`cli tune-baseline`).
//! - [`controller`]: [`BaselineController`], the [`env::Controller`] that runs the approach
//!   strategy (§4.4), replans every step and turns the velocity into footsteps with the walking
//!   engine's velocity rule, so that it drives any footstep environment.

#![warn(missing_docs)]

pub mod controller;
pub mod local;
pub mod params;
pub mod recorder;
pub mod search;

pub use controller::{BaselineController, LastPlan, Phase, PlanView, velocity_to_action};
pub use local::{CarrotPlanner, LocalCommand, LocalPlannerParams};
pub use nav::{Algorithm, Costmap, CostmapParams, Planner, PlannerParams};
pub use params::{ApproachParams, BaselineParams, ParamsError, Preset};
pub use recorder::PlanRecorder;
