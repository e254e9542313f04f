//! Environments for footstep-rl, with a gymnasium-like protocol.
//!
//! ```text
//!   ppo (training), baseline (a Controller), cli ──► env ──► walk (footsteps, the Walker)
//!                                                     │
//!   EnvConfig ──build──► Footstep2d | Footstep3d ──► FootstepTask (observation, reward,
//!                        | Pendulum                  outcome) ──► VecEnv ──► evaluation
//!                                  │                    └──► nav (the route's global plan)
//!                                  └──► physics (the simulated robot)        (suite, tables)
//! ```
//!
//! - [`api`]: the [`Env`] trait (reset, step into caller-owned buffers), spaces, [`Outcome`]s.
//! - [`config`]: [`EnvConfig`], the environment as a value (the `[env]` table of a training
//!   TOML, recorded in runs and policies), which builds [`AnyEnv`] or [`FootstepEnv`].
//! - [`vec_env`]: [`VecEnv`], N environments stepped in parallel on rayon with auto-reset and
//!   the final observation kept for bootstrapping; bit-identical to stepping them one by one.
//! - [`footstep`]: the thesis' footstep task (§5.1–§5.5) — scenarios and scenario sets, rays,
//!   observation, reward, termination and noise — shared by every robot model; and the route
//!   observation, the points ahead on a global plan (`footstep::route`).
//! - [`footstep2d`]: [`Footstep2d`], the fast geometric model of the feet (§5.1.1).
//! - [`footstep3d`]: [`Footstep3d`], the walking engine driving the simulated Wolfgang-OP
//!   (§5.1.2), with the same spaces as the 2D model.
//! - [`pendulum`]: gymnasium's Pendulum-v1, to validate learners on a task with known results.
//! - [`evaluation`]: running a scenario set with a batched [`Controller`] and summarising the
//!   outcomes as in the thesis' Tables 6.1/6.2.
//! - [`files`]: atomic file writes, so a killed run never leaves a half-written file.
//! - [`seeding`]: one run seed → independent per-environment and per-scenario streams.
//! - [`speed`]: steps per second of an environment and of a `VecEnv`.

pub mod api;
pub mod config;
pub mod evaluation;
pub mod files;
pub mod footstep;
pub mod footstep2d;
pub mod footstep3d;
pub mod pendulum;
pub mod seeding;
pub mod speed;
pub mod vec_env;

pub use api::{BoxSpace, Env, EnvError, EnvSpec, Outcome, Transition};
pub use config::{AnyEnv, EnvConfig, EnvName, FootstepEnv};
pub use evaluation::{Controller, EpisodeResult, Percept, ScenarioEnv, Summary, TaskState};
pub use footstep::{ObstacleLayout, RouteOptions, Scenario, ScenarioSet, ScenarioSetError};
pub use footstep2d::{Footstep2d, Footstep2dConfig, Footstep2dOptions};
pub use footstep3d::{
    DomainRandomisation, Footstep3d, Footstep3dConfig, Footstep3dOptions, PhysicsOptions, Pushes,
};
pub use pendulum::Pendulum;
pub use vec_env::{EpisodeInfo, VecEnv, VecEnvState};
