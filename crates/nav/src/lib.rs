//! Global navigation on the ground plane: what the classical baseline plans with and what the
//! footstep environment can show its policy (thesis §4.1–§4.2, spec §7).
//!
//! ```text
//!   circles ──► costmap ──► planner (Theta*) ──► path ──► route (progress along it, points ahead)
//! ```
//!
//! - [`costmap`]: the grid with its obstacle and inflation layers (§4.1) from circular
//!   obstacles.
//! - [`planner`]: the global planner (§4.2): Theta*, Lazy Theta* or A* on the costmap, and what
//!   it does when the robot stands inside an inflated obstacle (§6.2.2).
//! - [`route`]: a planned path with its arc length, to find where a robot is along it and the
//!   points ahead of it.
//!
//! The crate knows nothing of robots, walking or learning: `baseline` adds its local planner on
//! top, and `env` observes a route's points ahead in the robot frame.

#![warn(missing_docs)]

pub mod costmap;
pub mod planner;
pub mod route;

use serde::{Deserialize, Serialize};

pub use costmap::{Costmap, CostmapParams};
pub use planner::{Algorithm, Path, Planner, PlannerParams, densify, path_length};
pub use route::Route;

/// A circular (cylindrical) obstacle in the ground plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Circle {
    /// Centre x [m].
    pub x: f64,
    /// Centre y [m].
    pub y: f64,
    /// Radius [m].
    pub radius: f64,
}

impl Circle {
    /// Distance from point (x, y) to the circle's surface; negative inside.
    pub fn surface_distance(&self, x: f64, y: f64) -> f64 {
        let (dx, dy) = (x - self.x, y - self.y);
        (dx * dx + dy * dy).sqrt() - self.radius
    }
}
