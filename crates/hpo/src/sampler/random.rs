//! [`RandomSampler`]: independent uniform draws (log-uniform on log scales).

use std::sync::Mutex;

use rand::RngExt;

use super::stream::{NumpyRandomState, RandomStream, Uniform};
use super::{Context, Sampler, entropy_seed, rng_for};
use crate::distributions::Distribution;
use crate::error::Result;
use crate::frozen::FrozenTrial;

/// Samples every parameter uniformly on its sampling interval (Optuna's `RandomSampler`): a
/// stepped parameter gets every grid point with equal probability, a log-scaled one is uniform
/// in the logarithm, a categorical one picks each choice equally often.
#[derive(Debug)]
pub struct RandomSampler {
    seed: u64,
    /// The NumPy generator of [`RandomStream::Numpy`]; `None` for per-trial generators.
    numpy: Option<Mutex<NumpyRandomState>>,
}

impl RandomSampler {
    /// A sampler with a fixed seed (same seed, same draws) and per-trial generators.
    pub fn new(seed: u64) -> Self {
        Self::with_stream(seed, RandomStream::PerTrial)
    }

    /// A sampler with a fixed seed drawing from `stream`; with [`RandomStream::Numpy`] a
    /// sequential study gets the trials of Optuna's `RandomSampler(seed=seed)`.
    pub fn with_stream(seed: u64, stream: RandomStream) -> Self {
        Self {
            seed,
            numpy: NumpyRandomState::for_stream(stream, seed),
        }
    }

    /// A sampler seeded from the clock.
    pub fn unseeded() -> Self {
        Self::new(entropy_seed())
    }

    /// One draw for `trial`'s parameter `name`.
    pub(crate) fn draw(&self, trial_number: usize, name: &str, distribution: &Distribution) -> f64 {
        if let Some(numpy) = &self.numpy {
            let mut rng = numpy.lock().unwrap_or_else(|e| e.into_inner());
            return optuna_draw(&mut *rng, distribution);
        }
        let mut rng = rng_for(self.seed, trial_number, &format!("random:{name}"));
        match distribution.numeric_space() {
            Some(space) => {
                let (lo, hi) = (space.adapted_low(), space.adapted_high());
                let u: f64 = rng.random();
                space.round(lo + u * (hi - lo))
            }
            None => rng.random_range(0..n_choices(distribution)) as f64,
        }
    }
}

fn n_choices(distribution: &Distribution) -> usize {
    let Distribution::Categorical(c) = distribution else {
        unreachable!("only categoricals lack a numeric space")
    };
    c.choices.len()
}

/// One draw as Optuna's `RandomSampler.sample_independent` makes it: a uniform draw on the
/// parameter's interval in its `_SearchSpaceTransform` (log applied, half a step beyond each
/// end), mapped back as that transform does (continuous values kept below `high`, grid
/// points rounded half to even, integers rounded half up); a categorical one draws a value
/// per choice and takes the largest.
fn optuna_draw(rng: &mut impl Uniform, distribution: &Distribution) -> f64 {
    let Some(space) = distribution.numeric_space() else {
        let mut best = (0, f64::NEG_INFINITY);
        for c in 0..n_choices(distribution) {
            let u = rng.next_f64();
            if u > best.1 {
                best = (c, u);
            }
        }
        return best.0 as f64;
    };
    let (low, high) = (space.low, space.high);
    if low == high {
        return low;
    }
    let (lo, hi) = (space.adapted_low(), space.adapted_high());
    let v = lo + (hi - lo) * rng.next_f64();
    match (distribution, space.step) {
        (Distribution::Int(_), _) if space.log => v.exp().round_ties_even().clamp(low, high),
        (Distribution::Int(_), Some(step)) => {
            (((v - low) / step + 0.5).floor() * step + low).clamp(low, high)
        }
        (_, Some(step)) => (((v - low) / step).round_ties_even() * step + low).clamp(low, high),
        _ if space.log => v.exp().clamp(low, high.next_down()),
        _ => v.min(high.next_down()),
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
