//! Domain randomisation of the simulated robot (thesis §9): per episode, the ground friction,
//! the robot's mass and the servo gains are drawn from ranges; per double step, the torso may
//! be pushed. All off by default.

use crate::api::EnvError;
use crate::seeding::{EnvRng, derive_seed};
use nalgebra::Vector3;
use physics::WorldConfig;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// A closed range [low, high] a value is drawn from uniformly; `low == high` fixes it.
pub type Range = [f64; 2];

/// Which simulation parameters vary from episode to episode. `None` keeps the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainRandomisation {
    /// Ground friction coefficient (default 0.5, the HLVS turf).
    pub friction: Option<Range>,
    /// Mass added to the robot, spread over its links in proportion to their mass [kg];
    /// negative takes mass away (default 0; the real robot carries about 1.4 kg more than the
    /// URDF, thesis §3.2.1; ±10 % of the URDF's 6.117 kg is [-0.61, 0.61]).
    pub extra_mass_kg: Option<Range>,
    /// Factor on the servo gains (default 1): Webots' P and velocity gain, or a PD servo's kp
    /// and kd.
    pub servo_gain_scale: Option<Range>,
    /// Random pushes of the torso (default none).
    pub pushes: Option<Pushes>,
}

/// Random shoves of the walking robot: in each double step, with probability `probability`,
/// a horizontal impulse in a uniformly random direction with a magnitude drawn from
/// `impulse_ns` [N s], applied to the torso as a constant force over `duration_s` (force =
/// impulse / duration), starting at a uniformly random phase of the double step. For scale:
/// 1 N s changes the 6.1 kg robot's velocity by 0.16 m/s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pushes {
    /// Chance of a push per double step, in [0, 1].
    pub probability: f64,
    /// Magnitude range of the impulse [N s].
    pub impulse_ns: Range,
    /// How long the force acts [s], 0 to 0.5; 0 (the default) is one physics step.
    #[serde(default)]
    pub duration_s: f64,
}

/// One push drawn for a double step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Push {
    /// The horizontal impulse [N s] in the world frame.
    pub impulse: Vector3<f64>,
    /// Where in the double step it starts, in [0, 1).
    pub phase: f64,
    /// How long the force acts [s] (0: one physics step).
    pub duration: f64,
}

/// The generator of the randomisation for an episode stream seeded with `seed`, independent of
/// the task's (scenario and noise) generator.
pub fn rng_for_seed(seed: u64) -> EnvRng {
    EnvRng::seed_from_u64(derive_seed(seed, 0x3d3d))
}

impl DomainRandomisation {
    /// Checks every range: finite, low ≤ high, and within what the simulation accepts.
    pub fn validate(&self) -> Result<(), EnvError> {
        if let Some(p) = self.pushes
            && !(0.0..=1.0).contains(&p.probability)
        {
            return Err(EnvError::Config(format!(
                "env.footstep3d.randomisation.pushes.probability = {}: must be in [0, 1]",
                p.probability
            )));
        }
        if let Some(p) = self.pushes
            && !(0.0..=0.5).contains(&p.duration_s)
        {
            return Err(EnvError::Config(format!(
                "env.footstep3d.randomisation.pushes.duration_s = {}: must be in [0, 0.5]",
                p.duration_s
            )));
        }
        let fields = [
            (
                "env.footstep3d.randomisation.friction",
                self.friction,
                0.0,
                10.0,
            ),
            (
                "env.footstep3d.randomisation.extra_mass_kg",
                self.extra_mass_kg,
                -3.0,
                10.0,
            ),
            (
                "randomisation.servo_gain_scale",
                self.servo_gain_scale,
                0.01,
                10.0,
            ),
            (
                "randomisation.pushes.impulse_ns",
                self.pushes.map(|p| p.impulse_ns),
                0.0,
                100.0,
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
        self.friction.is_some()
            || self.extra_mass_kg.is_some()
            || self.servo_gain_scale.is_some()
            || self.pushes.is_some()
    }

    /// The simulation settings of one episode: `base` with the randomised fields drawn.
    /// Draws nothing when nothing varies.
    pub fn sample(&self, base: &WorldConfig, rng: &mut EnvRng) -> WorldConfig {
        let mut config = base.clone();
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

    /// The push of a double step, if any. Draws nothing when pushes are off.
    pub fn push(&self, rng: &mut EnvRng) -> Option<Push> {
        let p = self.pushes?;
        if rng.random::<f64>() >= p.probability {
            return None;
        }
        let [lo, hi] = p.impulse_ns;
        let magnitude = if lo == hi {
            lo
        } else {
            rng.random_range(lo..hi)
        };
        let direction = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        Some(Push {
            impulse: Vector3::new(
                magnitude * direction.cos(),
                magnitude * direction.sin(),
                0.0,
            ),
            phase: rng.random::<f64>(),
            duration: p.duration_s,
        })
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
        assert_eq!(
            none.sample(&WorldConfig::default(), &mut rng),
            WorldConfig::default()
        );
        let some = DomainRandomisation {
            friction: Some([0.3, 0.7]),
            extra_mass_kg: Some([1.0, 1.0]),
            servo_gain_scale: Some([0.5, 2.0]),
            pushes: Some(Pushes {
                probability: 0.25,
                impulse_ns: [1.0, 3.0],
                duration_s: 0.1,
            }),
        };
        assert!(some.enabled());
        let mut pushed = 0;
        let mut phases = [0; 4];
        for _ in 0..4000 {
            if let Some(p) = some.push(&mut rng) {
                pushed += 1;
                let n = p.impulse.norm();
                assert!((1.0..3.0).contains(&n) && p.impulse.z == 0.0, "{p:?}");
                assert!((0.0..1.0).contains(&p.phase) && p.duration == 0.1, "{p:?}");
                phases[(p.phase * 4.0) as usize] += 1;
            }
        }
        // The phases spread over the whole double step, each quarter about equally.
        assert!(
            phases.iter().all(|&n| (200..300).contains(&n)),
            "{phases:?}"
        );
        assert!(
            (900..1100).contains(&pushed),
            "{pushed} of 4000 double steps pushed"
        );
        assert_eq!(none.push(&mut rng), None);
        let base = WorldConfig::default();
        let mut frictions = Vec::new();
        for _ in 0..200 {
            let c = some.sample(&WorldConfig::default(), &mut rng);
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
            e.contains("env.footstep3d.randomisation.friction") && e.contains("0.7"),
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
