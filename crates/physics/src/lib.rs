//! The Wolfgang-OP humanoid in rapier3d: robot model, position servos, sensors and a steppable
//! [`World`]. Knows nothing of walking or learning: it takes joint targets and returns state.
//!
//! ```text
//!   env (Footstep3d, SimRobot) ── joint targets, pushes, scene ──►  physics::World
//!                              ◄── sensors, step outcome ─────────  (rapier3d: model, servos,
//!                                                                    ground, obstacles, ball)
//! ```
//!
//! - [`model`]: the robot from the shipped URDF (`data/wolfgang.urdf`, Hamburg Bit-Bots, MIT):
//!   bodies, masses, simplified collision shapes, the 20 joints in [`JOINT_NAMES`] order, the
//!   [`STAND_POSE`]; [`ModelVariant`] chooses 12 moving leg joints (arms and head welded) or 20.
//! - [`servo`]: servo targets tracked by torque- and speed-limited motors: Webots' position
//!   control (the reference simulation's, default) or a stiff PD servo.
//! - [`sensors`]: base pose and twist, IMU, fused angles ([`FusedAngles`]), foot contact, joint
//!   encoders, read as one [`Sensors`] value.
//! - [`world`]: [`World`] = robot + turf ground + cylinder obstacles + ball; [`World::reset`] puts
//!   the robot in the standing pose anywhere on the plane, [`World::step`] advances a fixed dt and
//!   reports a numerical blow-up as [`StepOutcome::BlownUp`] instead of panicking; a robot part or
//!   ball placed inside an obstacle passes through it until it is out, instead of being shot out of
//!   it; [`World::robot_touches_obstacle`] tells whether the robot pushed on an obstacle in the
//!   last step; [`World::snapshot`] / [`World::restore`] save and restore its complete state
//!   ([`WorldSnapshot`], serde), after which it steps on bit-identically.
//! - [`bench`]: real-time factor of one or many worlds on rayon.
//!
//! rapier speaks glam (f32); this crate's public API speaks nalgebra (f64) and converts at the
//! boundary. Defaults (multibody joints, dt 12 ms, 2 solver iterations with 4 internal PGS
//! iterations, 12 moving joints) are the cheapest settings measured to stand still and track
//! servo steps stably; the measurements are in the crate's `README.md`.

#![warn(missing_docs)]

pub mod bench;
mod convert;
mod error;
pub mod model;
pub mod sensors;
pub mod servo;
pub mod world;

pub use error::PhysicsError;
pub use model::{
    JOINT_NAMES, ModelConfig, ModelVariant, NUM_JOINTS, NUM_LEG_JOINTS, STAND_POSE, joint_index,
    joint_limits, sole_poses_in_torso,
};
pub use sensors::{FootContact, FusedAngles, Sensors};
pub use servo::ServoConfig;
pub use world::{
    BallConfig, BlowUp, JointSolver, LinkBox, Obstacle, Scene, StepOutcome, World, WorldConfig,
    WorldSnapshot,
};

// Many worlds step in parallel on rayon: a World must stay Send (compile-time check).
const _: () = {
    const fn assert_send<T: Send>() {}
    assert_send::<World>();
};
