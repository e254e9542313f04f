//! The optional IMU part of the 3D observation (`[env.footstep3d.imu]`): what the torso's
//! inertial sensor and the feet report at the end of a double step, appended to the task's
//! observation — the thesis' route (§9) to a policy that knows it is about to fall.
//!
//! Off by default, so that the observation stays the task's and policies move between the 2D
//! and the 3D environment (§6.3). With it on, footstep3d observes [`IMU_DIM`] more values:
//!
//! | values | scaling |
//! |---|---|
//! | fused roll, fused pitch | ÷ [`FALL_THRESHOLD`], clipped to [−1, 1] |
//! | largest \|roll\|, \|pitch\| during the double step | ÷ [`FALL_THRESHOLD`], clipped to [0, 1] |
//! | angular velocity x, y, z in the IMU frame | tanh(ω / [`GYRO_SCALE`]) |
//! | left, right foot touching the ground | 0 or 1 |
//!
//! Noise (optional) is Gaussian on the fused angles and the angular velocity, drawn from the
//! episode's randomisation generator only when its standard deviation is above zero.

use super::robot::FALL_THRESHOLD;
use crate::api::EnvError;
use crate::seeding::EnvRng;
use physics::Sensors;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

/// Values the IMU option appends to the observation.
pub const IMU_DIM: usize = 9;

/// Where the two foot contacts sit among the appended values.
pub const CONTACTS: std::ops::Range<usize> = 7..IMU_DIM;

/// Angular velocity that maps to tanh(1) ≈ 0.76 in the observation [rad/s]: walking turns
/// the torso at up to about 2 rad/s, a fall at more.
pub const GYRO_SCALE: f64 = 4.0;

/// Whether the IMU is observed, and its noise (`[env.footstep3d.imu]`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuOptions {
    /// Append the IMU values to the observation (default off).
    pub observe: bool,
    /// Standard deviation of the noise on the fused roll and pitch [rad] (default 0).
    pub angle_noise: f64,
    /// Standard deviation of the noise on each angular velocity component [rad/s] (default 0).
    pub gyro_noise: f64,
}

impl ImuOptions {
    /// Checks the noise levels; the error names the key.
    pub fn validate(&self) -> Result<(), EnvError> {
        for (key, value, high) in [
            ("angle_noise", self.angle_noise, 0.5),
            ("gyro_noise", self.gyro_noise, 10.0),
        ] {
            if !(value.is_finite() && (0.0..=high).contains(&value)) {
                return Err(EnvError::Config(format!(
                    "env.footstep3d.imu.{key} = {value}: must be in [0, {high}]"
                )));
            }
        }
        if !self.observe && (self.angle_noise > 0.0 || self.gyro_noise > 0.0) {
            return Err(EnvError::Config(
                "env.footstep3d.imu: noise is set but observe = false; set observe = true".into(),
            ));
        }
        Ok(())
    }

    /// How many values the option adds to the observation: [`IMU_DIM`] or 0.
    pub fn dim(&self) -> usize {
        if self.observe { IMU_DIM } else { 0 }
    }

    /// What each appended value is, in order (empty when off).
    pub fn labels(&self) -> Vec<String> {
        if !self.observe {
            return Vec::new();
        }
        [
            "imu fused roll",
            "imu fused pitch",
            "imu max |roll| in the step",
            "imu max |pitch| in the step",
            "imu tanh(angular velocity x)",
            "imu tanh(angular velocity y)",
            "imu tanh(angular velocity z)",
            "left foot contact",
            "right foot contact",
        ]
        .map(String::from)
        .into()
    }

    /// The bounds of the appended values, low and high.
    pub fn bounds(&self) -> (Vec<f32>, Vec<f32>) {
        if !self.observe {
            return (Vec::new(), Vec::new());
        }
        let low = [-1.0, -1.0, 0.0, 0.0, -1.0, -1.0, -1.0, 0.0, 0.0];
        (low.into(), vec![1.0; IMU_DIM])
    }

    /// Writes the IMU values of `sensors`, with the largest |roll| and |pitch| `max_tilt` of
    /// the double step, into `out` ([`IMU_DIM`] values).
    pub fn write(&self, sensors: &Sensors, max_tilt: [f64; 2], rng: &mut EnvRng, out: &mut [f32]) {
        let mut noise = |std: f64| match Normal::new(0.0, std) {
            Ok(normal) if std > 0.0 => normal.sample(rng),
            _ => 0.0,
        };
        let tilt = |angle: f64| (angle / FALL_THRESHOLD).clamp(-1.0, 1.0) as f32;
        let roll = sensors.fused.roll + noise(self.angle_noise);
        let pitch = sensors.fused.pitch + noise(self.angle_noise);
        let w = sensors.imu_angular_velocity;
        let gyro = [w.x, w.y, w.z].map(|w| ((w + noise(self.gyro_noise)) / GYRO_SCALE).tanh());
        let contact = sensors.feet.map(|f| if f.touching { 1.0 } else { 0.0 });
        let values = [
            tilt(roll),
            tilt(pitch),
            tilt(max_tilt[0].abs()),
            tilt(max_tilt[1].abs()),
            gyro[0] as f32,
            gyro[1] as f32,
            gyro[2] as f32,
            contact[0],
            contact[1],
        ];
        out.copy_from_slice(&values);
    }
}
