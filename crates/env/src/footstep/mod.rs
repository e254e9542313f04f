//! The footstep task of the thesis (§5.1–§5.5): scenarios, rays, observation, reward and
//! termination, shared by every robot model that walks it.

pub mod rays;
pub mod replay;
pub mod route;
pub mod scenario;
pub mod scenario_set;
pub mod shield;
pub mod task;

pub use route::RouteOptions;
pub use scenario::{Circle, Footprint, ObstacleLayout, Scenario, ScenarioProblem};
pub use scenario_set::{ScenarioSet, ScenarioSetError};
pub use shield::ShieldOptions;
pub use task::{FootstepTask, RewardTerms, RewardWeights, StepEvents, TaskConfig};
