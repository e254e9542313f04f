//! Domain randomisation of the simulated robot (thesis §9): per episode, the ground friction,
//! the robot's mass and the servo gains are drawn from ranges. All off by default.

use crate::api::EnvError;
use crate::seeding::{EnvRng, derive_seed};
use physics::WorldConfig;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// A closed range [low, high] a value is drawn from uniformly; `low == high` fixes it.
pub type Range = [f64; 2];

/// Which simulation parameters vary from episode to episode. `None` keeps the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DomainRandomisation {
    /// Ground friction coefficient (default 0.5, the HLVS turf).
    pub friction: Option<Range>,
    /// Mass added to the robot, spread over its links in proportion to their mass [kg]
    /// (default 0; the real robot carries about 1.4 kg more than the URDF, thesis §3.2.1).
    pub extra_mass_kg: Option<Range>,
    /// Factor on the servo gains (default 1): Webots' P and velocity gain, or a PD servo's kp
    /// and kd.
    pub servo_gain_scale: Option<Range>,
}

/// The generator of the randomisation for an episode stream seeded with `seed`, independent of
/// the task's (scenario and noise) generator.
pub fn rng_for_seed(seed: u64) -> EnvRng {
    EnvRng::seed_from_u64(derive_seed(seed, 0x3d3d))
}

impl DomainRandomisation {
    /// Checks every range: finite, low ≤ high, and within what the simulation accepts.
    pub fn validate(&self) -> Result<(), EnvError> {
        let fields = [
            ("randomisation.friction", self.friction, 0.0, 10.0),
            ("randomisation.extra_mass_kg", self.extra_mass_kg, 0.0, 10.0),
            (
                "randomisation.servo_gain_scale",
                self.servo_gain_scale,
                0.01,
                10.0,
            ),
        ];
        for (field, range, min, max) in fields {
            if let Some([lo, hi]) = range {
                let ok = lo.is_finite() && hi.is_finite() && min <= lo && lo <= hi && hi <= max;
                if !ok {
                    return Err(EnvError::Config(format!(
                        "{field} = [{lo}, {hi}]: must be finite with {min} <= low <= high <= {max}"
                    )));
                }
            }
        }
        Ok(())
    }

    /// Whether anything varies.
    pub fn enabled(&self) -> bool {
        self.friction.is_some() || self.extra_mass_kg.is_some() || self.servo_gain_scale.is_some()
    }

    /// The simulation settings of one episode: the defaults with the randomised fields drawn.
    /// Draws nothing when nothing varies.
    pub fn sample(&self, rng: &mut EnvRng) -> WorldConfig {
        let mut config = WorldConfig::default();
        let mut draw = |range: Range| {
            if range[0] == range[1] {
                range[0]
            } else {
                rng.random_range(range[0]..range[1])
            }
        };
        if let Some(r) = self.friction {
            config.ground_friction = draw(r);
        }
        if let Some(r) = self.extra_mass_kg {
            config.model.extra_mass_kg = draw(r);
        }
        if let Some(r) = self.servo_gain_scale {
            config.servo = config.servo.with_gains_scaled(draw(r));
        }
        config
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use physics::ServoConfig;

    #[test]
    fn off_by_default_and_ranges_are_respected() {
        let mut rng = rng_for_seed(1);
        let none = DomainRandomisation::default();
        assert!(!none.enabled());
        assert_eq!(none.sample(&mut rng), WorldConfig::default());
        let some = DomainRandomisation {
            friction: Some([0.3, 0.7]),
            extra_mass_kg: Some([1.0, 1.0]),
            servo_gain_scale: Some([0.5, 2.0]),
        };
        let base = WorldConfig::default();
        let mut frictions = Vec::new();
        for _ in 0..200 {
            let c = some.sample(&mut rng);
            assert!((0.3..0.7).contains(&c.ground_friction));
            assert_eq!(c.model.extra_mass_kg, 1.0);
            let (
                ServoConfig::Webots {
                    p_gain,
                    velocity_gain,
                },
                ServoConfig::Webots {
                    p_gain: p0,
                    velocity_gain: g0,
                },
            ) = (c.servo, base.servo)
            else {
                panic!(
                    "the default servo is Webots' position control: {:?}",
                    c.servo
                );
            };
            let s = p_gain / p0;
            assert!((0.5..2.0).contains(&s) && (velocity_gain / g0 - s).abs() < 1e-12);
            frictions.push(c.ground_friction);
        }
        assert!(frictions.iter().any(|&f| f < 0.4) && frictions.iter().any(|&f| f > 0.6));
    }

    #[test]
    fn bad_ranges_name_the_field() {
        let bad = DomainRandomisation {
            friction: Some([0.7, 0.3]),
            ..Default::default()
        };
        let e = bad.validate().unwrap_err().to_string();
        assert!(
            e.contains("randomisation.friction") && e.contains("0.7"),
            "{e}"
        );
        let bad = DomainRandomisation {
            servo_gain_scale: Some([f64::NAN, 1.0]),
            ..Default::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("servo_gain_scale")
        );
    }
}
