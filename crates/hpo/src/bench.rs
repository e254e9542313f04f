//! The sampler benchmark behind `cli bench tpe`: a sampler run on a test function for a
//! number of trials from several seeds; the best value of every seed, their median, the
//! median regret (best − known minimum) and the time per trial.

use crate::test_functions::TestFunction;
use crate::{NopPruner, RandomSampler, RandomStream, Study, TpeOptions, TpeSampler};
use serde::Serialize;
use std::time::Instant;

/// Which sampler to measure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SamplerKind {
    /// TPE as Optuna 5 runs it by default: multivariate, 10 start-up trials.
    Tpe,
    /// TPE with independent per-parameter densities (Optuna 4's default).
    TpeIndependent,
    /// Uniform random sampling.
    Random,
}

impl SamplerKind {
    /// The sampler's name, as the command line spells it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Tpe => "tpe",
            Self::TpeIndependent => "tpe-independent",
            Self::Random => "random",
        }
    }
}

/// What one benchmark measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SamplerBench {
    /// The test function's name.
    pub function: &'static str,
    /// The sampler.
    pub sampler: SamplerKind,
    /// TPE's candidates per suggestion ([`TpeOptions::n_ei_candidates`]); none for random.
    pub ei_candidates: Option<usize>,
    /// Where the samplers' random numbers came from.
    pub rng: RandomStream,
    /// Trials per seed.
    pub trials: usize,
    /// The best value found with each seed 0, 1, …
    pub best: Vec<f64>,
    /// The median of `best`.
    pub median_best: f64,
    /// The median of best − the function's minimum.
    pub median_regret: f64,
    /// Wall time per trial, suggestions and bookkeeping included (the test functions take
    /// microseconds) [ms].
    pub ms_per_trial: f64,
}

impl SamplerBench {
    /// The result as a one-row markdown table (its header included) and the best value of
    /// each seed.
    pub fn markdown(&self) -> String {
        let best: Vec<String> = self.best.iter().map(|b| format!("{b:.4}")).collect();
        let sampler = match self.ei_candidates {
            Some(n) if n != TpeOptions::default().n_ei_candidates => {
                format!("{}, {n} candidates", self.sampler.name())
            }
            _ => self.sampler.name().to_string(),
        };
        let sampler = match self.rng {
            RandomStream::PerTrial => sampler,
            stream => format!("{sampler}, {} stream", stream.name()),
        };
        format!(
            "| function | sampler | trials | seeds | median best | median regret | ms per trial |\n\
             |---|---|---|---|---|---|---|\n\
             | {} | {} | {} | {} | {:.5} | {:.5} | {:.3} |\n\nbest per seed: {}\n",
            self.function,
            sampler,
            self.trials,
            self.best.len(),
            self.median_best,
            self.median_regret,
            self.ms_per_trial,
            best.join(", ")
        )
    }
}

/// The median of `values` (NaN for none).
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

/// Runs `sampler` on `function` for `trials` trials with each of the seeds `0..seeds`; TPE
/// draws `ei_candidates` candidates per suggestion (Optuna's default: 24). With
/// [`RandomStream::Numpy`] each seed's study is the one Optuna's sampler makes with that seed.
pub fn run(
    function: TestFunction,
    sampler: SamplerKind,
    trials: usize,
    seeds: u64,
    ei_candidates: usize,
    rng: RandomStream,
) -> crate::Result<SamplerBench> {
    let start = Instant::now();
    let mut best = Vec::new();
    for seed in 0..seeds {
        let builder = Study::builder().pruner(NopPruner);
        let study = match sampler {
            SamplerKind::Random => builder.sampler(RandomSampler::with_stream(seed, rng)),
            SamplerKind::Tpe | SamplerKind::TpeIndependent => {
                builder.sampler(TpeSampler::new(TpeOptions {
                    seed: Some(seed),
                    multivariate: sampler == SamplerKind::Tpe,
                    n_ei_candidates: ei_candidates,
                    stream: rng,
                    ..TpeOptions::default()
                }))
            }
        }
        .build()?;
        study.optimize(function.objective, trials, 1)?;
        best.push(study.best_value()?.unwrap_or(f64::NAN));
    }
    let runs = (trials as u64 * seeds).max(1) as f64;
    Ok(SamplerBench {
        function: function.name,
        sampler,
        ei_candidates: (sampler != SamplerKind::Random).then_some(ei_candidates),
        rng,
        trials,
        median_best: median(best.clone()),
        median_regret: median(best.iter().map(|b| b - function.minimum).collect()),
        best,
        ms_per_trial: start.elapsed().as_secs_f64() * 1e3 / runs,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_functions::{BRANIN, SPHERE};

    #[test]
    fn medians_and_regrets_are_of_the_seeds_and_tpe_finds_more_than_random() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        let tpe = run(BRANIN, SamplerKind::Tpe, 60, 5, 24, RandomStream::PerTrial).unwrap();
        let random = run(
            BRANIN,
            SamplerKind::Random,
            60,
            5,
            24,
            RandomStream::PerTrial,
        )
        .unwrap();
        assert_eq!(tpe.best.len(), 5);
        assert!(tpe.best.iter().all(|&b| b >= BRANIN.minimum - 1e-9));
        assert!((tpe.median_regret - (tpe.median_best - BRANIN.minimum)).abs() < 1e-12);
        assert!(
            tpe.median_regret < random.median_regret,
            "{tpe:?} {random:?}"
        );
        // The same seeds give the same values.
        assert_eq!(
            run(SPHERE, SamplerKind::Tpe, 20, 2, 24, RandomStream::PerTrial)
                .unwrap()
                .best,
            run(SPHERE, SamplerKind::Tpe, 20, 2, 24, RandomStream::PerTrial)
                .unwrap()
                .best
        );
    }
}
