//! The options of the simulated robot beyond the task's (`[env.footstep3d]`): how the episode
//! ends on ball contact, the physics settings, their per-episode randomisation, and whether
//! the policy also observes the IMU.

use super::imu::ImuOptions;
use super::randomisation::DomainRandomisation;
use crate::api::EnvError;
use physics::WorldConfig;
use serde::{Deserialize, Serialize};

/// The 3D environment's own options.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Footstep3dOptions {
    /// Touching the ball ends the episode as a collision (thesis §6.2.2); off by default.
    #[serde(default)]
    pub terminate_on_ball_contact: bool,
    /// The simulation settings of every episode (before randomisation).
    #[serde(default)]
    pub physics: PhysicsOptions,
    /// Per-episode randomisation of the simulation (thesis §9); all off by default.
    #[serde(default)]
    pub randomisation: DomainRandomisation,
    /// The torso IMU and foot contacts in the observation (thesis §9); off by default.
    #[serde(default)]
    pub imu: ImuOptions,
    /// Training only: subtracted from a double step's reward, times the fraction of its
    /// physics steps in which a robot part pushed on an obstacle
    /// ([`physics::World::robot_touches_obstacle`]), so that the policy learns to keep clear
    /// of the obstacles it could otherwise shove and topple over. 0 by default; evaluations
    /// score by the thesis' reward ([`crate::EnvConfig::judged`]).
    #[serde(default, skip_serializing_if = "crate::config::is_zero")]
    pub contact_penalty: f64,
    /// Training only: subtracted from the reward of the double step in which the robot falls,
    /// so that a fall costs more than the discounted reward it forgoes (which is small at the
    /// recipe's γ = 0.95) without lengthening the horizon, which makes hovering next to a goal
    /// as good as reaching it. 0 by default; evaluations score by the thesis' reward
    /// ([`crate::EnvConfig::judged`]).
    #[serde(default, skip_serializing_if = "crate::config::is_zero")]
    pub fall_penalty: f64,
}

/// The largest [`Footstep3dOptions::contact_penalty`] a configuration may ask for: ten steps'
/// worth of the thesis' reward, whose weighted terms sum to at most 1.
pub const MAX_CONTACT_PENALTY: f64 = 10.0;

/// The largest [`Footstep3dOptions::fall_penalty`] a configuration may ask for: the largest
/// success bonus (spec §4: the steps left of a 100-step episode).
pub const MAX_FALL_PENALTY: f64 = 100.0;

impl Footstep3dOptions {
    /// Checks every option's range; the error names the key.
    pub fn validate(&self) -> Result<(), EnvError> {
        if !(0.0..=MAX_CONTACT_PENALTY).contains(&self.contact_penalty) {
            return Err(EnvError::Config(format!(
                "env.footstep3d.contact_penalty = {}: must be in [0, {MAX_CONTACT_PENALTY}]",
                self.contact_penalty
            )));
        }
        if !(0.0..=MAX_FALL_PENALTY).contains(&self.fall_penalty) {
            return Err(EnvError::Config(format!(
                "env.footstep3d.fall_penalty = {}: must be in [0, {MAX_FALL_PENALTY}]",
                self.fall_penalty
            )));
        }
        self.physics.validate()?;
        self.randomisation.validate()?;
        self.imu.validate()
    }
}

/// The physics settings a user may change (`[env.footstep3d.physics]`); the defaults are
/// [`WorldConfig::default`]'s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsOptions {
    /// Physics time step and control period [s] (default 0.012; the reference Webots world's
    /// is 0.008).
    pub dt: f64,
    /// rapier solver iterations (TGS substeps) per step (default 2).
    pub solver_iterations: usize,
    /// rapier PGS iterations per substep (default 4).
    pub pgs_iterations: usize,
    /// Ground friction coefficient (default 0.5, the turf).
    pub ground_friction: f64,
    /// Mass added to the robot, spread over its links in proportion to their mass [kg];
    /// negative takes mass away (default 0: the URDF's 6.1 kg; the real robot carries about
    /// 1.4 kg more).
    pub extra_mass_kg: f64,
    /// Factor on the servo gains (default 1).
    pub servo_gain_scale: f64,
}

impl Default for PhysicsOptions {
    fn default() -> Self {
        let world = WorldConfig::default();
        PhysicsOptions {
            dt: world.dt,
            solver_iterations: world.solver_iterations,
            pgs_iterations: world.pgs_iterations,
            ground_friction: world.ground_friction,
            extra_mass_kg: world.model.extra_mass_kg,
            servo_gain_scale: 1.0,
        }
    }
}

impl PhysicsOptions {
    /// Checks every value against its allowed range.
    pub fn validate(&self) -> Result<(), EnvError> {
        let reals = [
            ("dt", self.dt, 1e-4, 0.05),
            ("ground_friction", self.ground_friction, 0.0, 10.0),
            ("extra_mass_kg", self.extra_mass_kg, -3.0, 10.0),
            ("servo_gain_scale", self.servo_gain_scale, 0.01, 10.0),
        ];
        for (key, value, low, high) in reals {
            if !(value.is_finite() && (low..=high).contains(&value)) {
                return Err(EnvError::Config(format!(
                    "env.footstep3d.physics.{key} = {value}: must be in [{low}, {high}]"
                )));
            }
        }
        let counts = [
            ("solver_iterations", self.solver_iterations),
            ("pgs_iterations", self.pgs_iterations),
        ];
        for (key, value) in counts {
            if !(1..=64).contains(&value) {
                return Err(EnvError::Config(format!(
                    "env.footstep3d.physics.{key} = {value}: must be in 1..=64"
                )));
            }
        }
        Ok(())
    }

    /// The world settings these options give.
    pub fn world_config(&self) -> WorldConfig {
        let mut world = WorldConfig {
            dt: self.dt,
            solver_iterations: self.solver_iterations,
            pgs_iterations: self.pgs_iterations,
            ground_friction: self.ground_friction,
            ..WorldConfig::default()
        };
        world.model.extra_mass_kg = self.extra_mass_kg;
        if self.servo_gain_scale != 1.0 {
            world.servo = world.servo.with_gains_scaled(self.servo_gain_scale);
        }
        world
    }
}
