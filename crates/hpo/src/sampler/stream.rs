//! Where a seeded sampler's random numbers come from: a generator per trial and decision (the
//! default, which parallel trials cannot disturb), or NumPy's `RandomState`, drawn from in the
//! order Optuna's samplers draw, so that a sequential study chooses the trials Optuna chooses
//! with the same seed.

use std::sync::Mutex;

use rand::RngExt;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The random stream of a seeded sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RandomStream {
    /// A generator (xoshiro256++) for each decision of each trial, derived from the seed, the
    /// trial's number and what is drawn: a trial's draws do not depend on how many draws other
    /// trials made before it, however threads or worker processes interleave.
    #[default]
    PerTrial,
    /// One NumPy `RandomState(seed)` (MT19937) per sampler, drawn from in Optuna's order: a
    /// study whose trials run one after another chooses the same trials as Optuna's
    /// `TPESampler(seed=seed)` or `RandomSampler(seed=seed)`. Parallel trials draw in the order
    /// they ask, which the threads' timing decides. NumPy refuses seeds of 2³² and more; such a
    /// seed's lower 32 bits are used.
    Numpy,
}

impl RandomStream {
    /// The stream's name, as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::PerTrial => "per-trial",
            Self::Numpy => "numpy",
        }
    }
}

/// Uniform draws in [0, 1).
pub(crate) trait Uniform {
    /// The next draw.
    fn next_f64(&mut self) -> f64;
}

impl Uniform for Xoshiro256PlusPlus {
    fn next_f64(&mut self) -> f64 {
        self.random()
    }
}

/// NumPy's legacy `RandomState`: MT19937 seeded as `RandomState(seed)` seeds it (Matsumoto and
/// Nishimura's `init_genrand`), each double made of 53 bits of two outputs as `random_sample`
/// makes it.
#[derive(Debug)]
pub(crate) struct NumpyRandomState(rand_mt::Mt);

impl NumpyRandomState {
    /// `numpy.random.RandomState(seed)`, for the seed's lower 32 bits.
    pub(crate) fn new(seed: u64) -> Self {
        Self(rand_mt::Mt::new(seed as u32))
    }

    /// The generator a sampler drawing from `stream` keeps, behind a lock for a sampler shared
    /// by threads: `RandomState(seed)` for [`RandomStream::Numpy`], none for per-trial draws.
    pub(crate) fn for_stream(stream: RandomStream, seed: u64) -> Option<Mutex<Self>> {
        (stream == RandomStream::Numpy).then(|| Mutex::new(Self::new(seed)))
    }
}

impl Uniform for NumpyRandomState {
    fn next_f64(&mut self) -> f64 {
        let a = self.0.next_u32() >> 5;
        let b = self.0.next_u32() >> 6;
        (f64::from(a) * 67_108_864.0 + f64::from(b)) / 9_007_199_254_740_992.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numpy_stream_starts_as_numpy_random_state() {
        // numpy.random.RandomState(0).random_sample(3) and RandomState(1)'s first draw.
        let mut rng = NumpyRandomState::new(0);
        let draws: Vec<f64> = (0..3).map(|_| rng.next_f64()).collect();
        assert_eq!(
            draws,
            [0.5488135039273248, 0.7151893663724195, 0.6027633760716439]
        );
        assert_eq!(NumpyRandomState::new(1).next_f64(), 0.417022004702574);
    }
}
