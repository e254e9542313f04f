//! [`RandomSampler`]: independent uniform draws (log-uniform on log scales).

use rand::RngExt;

use super::{Context, Sampler, entropy_seed, rng_for};
use crate::distributions::Distribution;
use crate::error::Result;
use crate::frozen::FrozenTrial;

/// Samples every parameter uniformly on its sampling interval (Optuna's `RandomSampler`): a
/// stepped parameter gets every grid point with equal probability, a log-scaled one is uniform
/// in the logarithm, a categorical one picks each choice equally often.
#[derive(Debug, Clone)]
pub struct RandomSampler {
    seed: u64,
}

impl RandomSampler {
    /// A sampler with a fixed seed (same seed, same draws).
    pub fn new(seed: u64) -> Self {
        Self { seed }
    }

    /// A sampler seeded from the clock.
    pub fn unseeded() -> Self {
        Self::new(entropy_seed())
    }

    /// One draw for `trial`'s parameter `name`.
    pub(crate) fn draw(&self, trial_number: usize, name: &str, distribution: &Distribution) -> f64 {
        let mut rng = rng_for(self.seed, trial_number, &format!("random:{name}"));
        match distribution.numeric_space() {
            Some(space) => {
                let (lo, hi) = (space.adapted_low(), space.adapted_high());
                let u: f64 = rng.random();
                space.round(lo + u * (hi - lo))
            }
            None => {
                let Distribution::Categorical(c) = distribution else {
                    unreachable!("only categoricals lack a numeric space")
                };
                rng.random_range(0..c.choices.len()) as f64
            }
        }
    }
}

impl Sampler for RandomSampler {
    fn sample_independent(
        &self,
        _ctx: &Context<'_>,
        trial: &FrozenTrial,
        name: &str,
        distribution: &Distribution,
    ) -> Result<f64> {
        Ok(self.draw(trial.number, name, distribution))
    }
}
