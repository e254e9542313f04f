//! Position servos: a target angle per joint, turned into a rapier motor command each step.
//!
//! Two servo models, both limited to the URDF `effort` (MX-64 7.3 N m, MX-106 10 N m, XH540
//! 12.9 N m) and `velocity` (8.17, 5.76, 3.87 rad/s), which are the reference Webots motors'
//! `maxTorque` and `maxVelocity`:
//!
//! - [`ServoConfig::Webots`] (default) is Webots' position control, the motor model of the
//!   simulator the thesis trained and evaluated in (NOTES-bitbots.md §d): every step the
//!   commanded velocity is `P·(target − q)` clamped to `maxVelocity`, and the motor drives the
//!   joint at that velocity with at most `maxTorque`. With the reference `controlPID` P = 10 the
//!   joint follows a target like a first-order lag of 0.1 s. The 2022 walking parameters were
//!   optimised in that simulator, lag included: with it the open-loop walk of our engine stays
//!   up, walks on the spot with the trunk within 0.07 rad of its planned roll, and walks 20
//!   cycles forward, sideways and turning (crates/env/tests/walking3d.rs); with the stiff PD
//!   servo below the same walk falls on the spot after 3.1 s.
//! - [`ServoConfig::Pd`] is a stiff PD motor `τ = kp·(q_s − q) + kd·(q̇_s − q̇)` on a setpoint
//!   `q_s` that moves toward the target at most at the speed limit: a servo that tracks as fast
//!   as its limits allow.
//!
//! Both are rapier force-based motors, solved implicitly (stable for any gain). Not modelled:
//! gear backlash (0.01 rad in the reference simulation), Coulomb joint friction, the knees'
//! torsion springs, encoder quantisation.

use crate::PhysicsError;
use crate::model::{NUM_JOINTS, RobotModel};
use serde::{Deserialize, Serialize};

/// How the servos track their targets.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum ServoConfig {
    /// Webots position control (the reference simulation's motors).
    Webots {
        /// Webots' `controlPID` P [1/s]: commanded velocity per radian of error. Default 10,
        /// the value of every joint of the reference Wolfgang-OP model.
        p_gain: f64,
        /// How hard the motor holds the commanded velocity [N m s/rad]: τ = g·(v_c − q̇).
        /// Default 30, so the position stiffness P·g is 300 N m/rad and a joint carrying 3 N m
        /// settles 0.01 rad off its target. Webots (ODE) holds the velocity exactly, but its
        /// contacts are soft (the turf's softCFM 0.03); on rapier's rigid contacts a stiffer
        /// servo makes the legs fight through the ground: standing 10 s, the feet slide
        /// 1.6 mm at 30, 4.2 mm at 100 and 15 mm at 1000 (`examples/measure.rs`).
        velocity_gain: f64,
    },
    /// A stiff PD motor on a speed-limited setpoint.
    Pd {
        /// Proportional gain [N m/rad], e.g. 300: a 0.3 rad step of a hanging knee settles to
        /// within 0.01 rad in 0.1 s (the speed limit alone needs 0.08 s) and holds the leg's
        /// weight with a 0.003 rad error.
        kp: f64,
        /// Derivative gain [N m s/rad], on top of the URDF joint damping, e.g. 6 (kp/50).
        kd: f64,
        /// Whether the setpoint moves at most at the servo's speed limit. Without it the
        /// setpoint jumps to the target, and only the torque limit bounds the motion.
        limit_velocity: bool,
    },
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self::webots()
    }
}

impl ServoConfig {
    /// Webots position control with the reference model's gain (P = 10).
    pub fn webots() -> Self {
        Self::Webots {
            p_gain: 10.0,
            velocity_gain: 30.0,
        }
    }

    /// The stiff PD servo with kp 300, kd 6 and the speed limit on.
    pub fn stiff_pd() -> Self {
        Self::Pd {
            kp: 300.0,
            kd: 6.0,
            limit_velocity: true,
        }
    }

    /// The same servo with its gains multiplied by `factor` (domain randomisation of the servo
    /// stiffness): P and the velocity gain for Webots servos, kp and kd for PD ones.
    pub fn with_gains_scaled(self, factor: f64) -> Self {
        match self {
            Self::Webots {
                p_gain,
                velocity_gain,
            } => Self::Webots {
                p_gain: p_gain * factor,
                velocity_gain: velocity_gain * factor,
            },
            Self::Pd {
                kp,
                kd,
                limit_velocity,
            } => Self::Pd {
                kp: kp * factor,
                kd: kd * factor,
                limit_velocity,
            },
        }
    }

    pub(crate) fn validate(&self) -> Result<(), PhysicsError> {
        let gains = match *self {
            Self::Webots {
                p_gain,
                velocity_gain,
            } => [
                ("servo.p_gain", p_gain),
                ("servo.velocity_gain", velocity_gain),
            ],
            Self::Pd { kp, kd, .. } => [("servo.kp", kp), ("servo.kd", kd)],
        };
        for (field, v) in gains {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PhysicsError::InvalidConfig(format!(
                    "{field} = {v}: must be finite and >= 0"
                )));
            }
        }
        Ok(())
    }
}

/// One step's command for a rapier force-based motor: `τ = stiffness·(position − q) +
/// damping·(velocity − q̇)`, clamped to the joint's effort by rapier.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MotorCommand {
    pub position: f64,
    pub velocity: f64,
    pub stiffness: f64,
    pub damping: f64,
}

/// What the servos remember from step to step (the rest follows from config and model).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct ServoState {
    targets: [f64; NUM_JOINTS],
    setpoints: [f64; NUM_JOINTS],
    rates: [f64; NUM_JOINTS],
}

/// Targets (and, for PD servos, rate-limited setpoints) of all 20 servos.
#[derive(Clone, Debug)]
pub(crate) struct Servos {
    config: ServoConfig,
    targets: [f64; NUM_JOINTS],
    setpoints: [f64; NUM_JOINTS],
    rates: [f64; NUM_JOINTS],
    max_speed: [f64; NUM_JOINTS],
    limits: [[f64; 2]; NUM_JOINTS],
    /// The URDF joint damping [N m s/rad].
    damping: [f64; NUM_JOINTS],
}

impl Servos {
    pub fn new(config: &ServoConfig, model: &RobotModel, stand: &[f64; NUM_JOINTS]) -> Self {
        let mut max_speed = [f64::INFINITY; NUM_JOINTS];
        let mut limits = [[f64::NEG_INFINITY, f64::INFINITY]; NUM_JOINTS];
        let mut damping = [0.0; NUM_JOINTS];
        for j in &model.joints {
            max_speed[j.index] = j.velocity;
            limits[j.index] = j.limits;
            damping[j.index] = j.damping;
        }
        Self {
            config: *config,
            targets: *stand,
            setpoints: *stand,
            rates: [0.0; NUM_JOINTS],
            max_speed,
            limits,
            damping,
        }
    }

    /// Targets and setpoints to `q`, at rest.
    pub fn reset(&mut self, q: &[f64; NUM_JOINTS]) {
        self.targets = *q;
        self.setpoints = *q;
        self.rates = [0.0; NUM_JOINTS];
    }

    /// The targets, setpoints and rates, for a snapshot.
    pub fn state(&self) -> ServoState {
        ServoState {
            targets: self.targets,
            setpoints: self.setpoints,
            rates: self.rates,
        }
    }

    /// Restores a [`Self::state`] of servos with the same config and model.
    pub fn set_state(&mut self, state: &ServoState) {
        self.targets = state.targets;
        self.setpoints = state.setpoints;
        self.rates = state.rates;
    }

    pub fn set_target(&mut self, joint: usize, angle: f64) -> Result<(), PhysicsError> {
        if joint >= NUM_JOINTS {
            return Err(PhysicsError::JointIndex(joint));
        }
        if !angle.is_finite() {
            return Err(PhysicsError::InvalidTarget {
                joint: crate::JOINT_NAMES[joint],
                angle,
            });
        }
        let [lo, hi] = self.limits[joint];
        self.targets[joint] = angle.clamp(lo, hi);
        Ok(())
    }

    pub fn targets(&self) -> &[f64; NUM_JOINTS] {
        &self.targets
    }

    /// Moves the PD setpoints toward the targets for one step of `dt` seconds (Webots servos
    /// have no setpoint: they command from the target directly).
    pub fn advance(&mut self, dt: f64) {
        let ServoConfig::Pd { limit_velocity, .. } = self.config else {
            return;
        };
        for i in 0..NUM_JOINTS {
            let delta = self.targets[i] - self.setpoints[i];
            if limit_velocity {
                let max = self.max_speed[i] * dt;
                let delta = delta.clamp(-max, max);
                self.setpoints[i] += delta;
                self.rates[i] = delta / dt;
            } else {
                self.setpoints[i] = self.targets[i];
                self.rates[i] = 0.0;
            }
        }
    }

    /// The motor command of one joint at angle `q`. `solver_damping` is the URDF damping the
    /// joint solver applies by itself (multibody dof damping) or 0 (impulse joints); the
    /// command makes up the difference, so that both solvers give the same torque law.
    pub fn command(&self, joint: usize, q: f64, solver_damping: f64) -> MotorCommand {
        match self.config {
            ServoConfig::Webots {
                p_gain,
                velocity_gain,
            } => {
                // Total torque g·(v_c − q̇): like Webots' motor, ours overcomes the joint's
                // damping (within the torque limit), so the motor adds back what the solver's
                // damping takes.
                let speed = self.max_speed[joint];
                let wanted = (p_gain * (self.targets[joint] - q)).clamp(-speed, speed);
                // damping·(v − q̇) = g·v_c − (g − c)·q̇. The command comes from the angle at
                // the start of the step, as in Webots (explicit in the position).
                let damping = (velocity_gain - solver_damping).max(0.0);
                MotorCommand {
                    position: 0.0,
                    velocity: if damping > 0.0 {
                        velocity_gain * wanted / damping
                    } else {
                        0.0
                    },
                    stiffness: 0.0,
                    damping,
                }
            }
            // Total torque kp·(q_s − q) + kd·(q̇_s − q̇) − c·q̇ with the URDF damping c.
            ServoConfig::Pd { kp, kd, .. } => {
                let damping = kd + self.damping[joint] - solver_damping;
                MotorCommand {
                    position: self.setpoints[joint],
                    velocity: if damping > 0.0 {
                        self.rates[joint] * kd / damping
                    } else {
                        0.0
                    },
                    stiffness: kp,
                    damping,
                }
            }
        }
    }
}
