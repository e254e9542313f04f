//! Samplers choose parameter values. A [`Sampler`] sees the study's history in a [`Context`];
//! it may sample several parameters jointly at the start of a trial (*relative* sampling over a
//! search space it infers from finished trials) and samples each other parameter alone
//! (*independent* sampling) when the objective asks for it. Values are internal (see
//! [`crate::distributions`]).

mod random;
mod stream;
pub mod tpe;

use std::collections::BTreeMap;
use std::sync::Arc;

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

pub use random::RandomSampler;
pub use stream::RandomStream;
pub use tpe::{TpeOptions, TpeSampler};

use crate::distributions::Distribution;
use crate::error::Result;
use crate::frozen::{Direction, FrozenTrial};

/// What a sampler sees of the study.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    /// The study's direction.
    pub direction: Direction,
    /// All trials of the study by number, the one being sampled included.
    pub trials: &'a [Arc<FrozenTrial>],
}

/// A search space: distributions by parameter name.
pub type SearchSpace = BTreeMap<String, Distribution>;

/// Chooses parameter values for trials.
pub trait Sampler: Send + Sync {
    /// The parameters to sample jointly for `trial`; none by default.
    fn infer_relative_search_space(&self, _ctx: &Context<'_>, _trial: &FrozenTrial) -> SearchSpace {
        SearchSpace::new()
    }

    /// Samples `space` jointly for `trial` (internal values); may return fewer parameters or
    /// none, which are then sampled independently.
    fn sample_relative(
        &self,
        _ctx: &Context<'_>,
        _trial: &FrozenTrial,
        _space: &SearchSpace,
    ) -> Result<BTreeMap<String, f64>> {
        Ok(BTreeMap::new())
    }

    /// Samples one parameter of `trial` on its own; returns its internal value.
    fn sample_independent(
        &self,
        ctx: &Context<'_>,
        trial: &FrozenTrial,
        name: &str,
        distribution: &Distribution,
    ) -> Result<f64>;

    /// Whether relative samples are to be recorded in the trial's system attributes
    /// (`tpe:relative_params:N`, as Optuna's TPE does for the constant liar), so that other
    /// workers see a running trial's whole configuration before the objective asks for it.
    fn records_relative_params(&self) -> bool {
        false
    }
}

/// A random generator for one decision of one trial, derived from the sampler's seed, the
/// trial's number and a label, so that a trial's draws do not depend on how many draws other
/// threads made before (deterministic for a given history).
pub(crate) fn rng_for(seed: u64, trial_number: usize, label: &str) -> Xoshiro256PlusPlus {
    // FNV-1a over the label, then SplitMix64 to spread seed, label and trial number.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in label.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    Xoshiro256PlusPlus::seed_from_u64(splitmix(seed ^ splitmix(h ^ splitmix(trial_number as u64))))
}

fn splitmix(z: u64) -> u64 {
    let z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    let z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A seed from the clock and the process id, for samplers built without one.
pub(crate) fn entropy_seed() -> u64 {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    t ^ (u64::from(std::process::id()) << 40)
}
