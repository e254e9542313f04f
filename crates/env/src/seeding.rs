//! Deriving independent seeds from one seed, so that one number fixes a whole run.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The random generator of every environment: small, fast, portable and serialisable.
pub type EnvRng = Xoshiro256PlusPlus;

/// One round of the SplitMix64 finaliser: a bijective, well-mixing map of 64-bit words.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of stream `index` (an environment, a scenario) under the run seed `seed`.
///
/// Unlike `seed + index`, neighbouring run seeds do not share streams.
pub fn derive_seed(seed: u64, index: u64) -> u64 {
    splitmix64(seed ^ splitmix64(index.wrapping_add(0x5EED)))
}

/// A generator for stream `index` under `seed`.
pub fn rng_for(seed: u64, index: u64) -> EnvRng {
    EnvRng::seed_from_u64(derive_seed(seed, index))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;

    #[test]
    fn derived_seeds_are_distinct_across_indices_and_neighbouring_seeds() {
        let mut seen = HashSet::new();
        for seed in 0..64 {
            for index in 0..64 {
                assert!(
                    seen.insert(derive_seed(seed, index)),
                    "collision at {seed}/{index}"
                );
            }
        }
    }
}
