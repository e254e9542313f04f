//! Position servos: a target angle tracked by a PD motor with the servo's torque and speed limits.
//!
//! Each moving joint gets a rapier force-based motor, `τ = kp·(q_s − q) + kd·(q̇_s − q̇)`,
//! clamped to the URDF `effort` (MX-64 7.3 N m, MX-106 10 N m, XH540 12.9 N m), solved implicitly
//! by rapier (stable for any gain). The servo speed limit (URDF `velocity`: 8.17, 5.76,
//! 3.87 rad/s) acts on the setpoint `q_s`: each step it moves toward the target by at most
//! `velocity·dt`, and its rate `q̇_s` is the motor's velocity target. This mimics the Dynamixel
//! position mode with a profile-velocity limit and the reference Webots motors, which move at most
//! at `maxVelocity` with at most `maxTorque`. Not modelled: gear backlash (0.01 rad in the
//! reference simulation), Coulomb joint friction, encoder quantisation.

use crate::PhysicsError;
use crate::model::{NUM_JOINTS, RobotModel};

/// Servo gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ServoConfig {
    /// Proportional gain (N m/rad). Default 300: a 0.3 rad step of a hanging knee settles to
    /// within 0.01 rad in 0.1 s (the speed limit alone needs 0.08 s) and holds the leg's weight
    /// with a 0.003 rad error; kp 100 needs 0.26 s and errs by 0.008 rad. Both stand still.
    pub kp: f64,
    /// Derivative gain (N m s/rad), on top of the URDF joint damping. Default 6 (kp/50).
    pub kd: f64,
    /// Whether the setpoint moves at most at the servo's speed limit (default true). Without it
    /// the setpoint jumps to the target, and only the torque limit bounds the motion.
    pub limit_velocity: bool,
}

impl Default for ServoConfig {
    fn default() -> Self {
        Self {
            kp: 300.0,
            kd: 6.0,
            limit_velocity: true,
        }
    }
}

impl ServoConfig {
    pub(crate) fn validate(&self) -> Result<(), PhysicsError> {
        for (field, v) in [("servo.kp", self.kp), ("servo.kd", self.kd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PhysicsError::InvalidConfig(format!(
                    "{field} = {v}: must be finite and >= 0"
                )));
            }
        }
        Ok(())
    }
}

/// Targets and rate-limited setpoints of all 20 servos.
#[derive(Clone, Debug)]
pub(crate) struct Servos {
    targets: [f64; NUM_JOINTS],
    setpoints: [f64; NUM_JOINTS],
    rates: [f64; NUM_JOINTS],
    max_speed: [f64; NUM_JOINTS],
    limits: [[f64; 2]; NUM_JOINTS],
    limit_velocity: bool,
}

impl Servos {
    pub fn new(config: &ServoConfig, model: &RobotModel, stand: &[f64; NUM_JOINTS]) -> Self {
        let mut max_speed = [f64::INFINITY; NUM_JOINTS];
        let mut limits = [[f64::NEG_INFINITY, f64::INFINITY]; NUM_JOINTS];
        for j in &model.joints {
            max_speed[j.index] = j.velocity;
            limits[j.index] = j.limits;
        }
        Self {
            targets: *stand,
            setpoints: *stand,
            rates: [0.0; NUM_JOINTS],
            max_speed,
            limits,
            limit_velocity: config.limit_velocity,
        }
    }

    /// Targets and setpoints to `q`, at rest.
    pub fn reset(&mut self, q: &[f64; NUM_JOINTS]) {
        self.targets = *q;
        self.setpoints = *q;
        self.rates = [0.0; NUM_JOINTS];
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

    /// Moves the setpoints toward the targets for one step of `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        for i in 0..NUM_JOINTS {
            let delta = self.targets[i] - self.setpoints[i];
            if self.limit_velocity {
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

    /// The setpoint angle and rate of one joint.
    pub fn setpoint(&self, joint: usize) -> (f64, f64) {
        (self.setpoints[joint], self.rates[joint])
    }
}
