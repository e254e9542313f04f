//! `cli tune-baseline`: tune the navigation baseline's parameters with TPE (`crates/hpo`) on
//! training scenario sets, as the thesis re-tuned the Bit-Bots' values by hand (§4.3, §7.1).
//!
//! A trial runs the baseline on every scenario of every given set in footstep2d (without and,
//! with `--noise`, also with localization noise); its value is `baseline::search::score` (the
//! space is `baseline::search::space`). The first trial is the starting preset.
//! The default evaluation set (seed 2022) is refused: tuning on it would flatter the baseline.

use super::EnvName;
use super::scenarios::DEFAULT_SEED;
use anyhow::{Context, bail};
use baseline::search::{Run, Tuning};
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{EnvConfig, ScenarioSet};
use hpo::Study;
use std::io::Write;
use std::path::PathBuf;

/// Options of `cli tune-baseline`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Training scenario sets (from `cli scenarios` with a seed other than 2022); repeat the
    /// option for several, e.g. one without and one with obstacles.
    #[arg(long, required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Also run every set with localization noise.
    #[arg(long)]
    pub noise: bool,
    /// Trials to run (in addition to those already in --storage).
    #[arg(long, default_value_t = 60)]
    pub trials: usize,
    /// The preset the search starts from (its first trial) and falls back to for parameters
    /// it does not search.
    #[arg(long, value_enum, default_value = "tuned")]
    pub preset: baseline::Preset,
    /// Episode time limit in steps [default: 196, i.e. 100 s of walking].
    #[arg(long, default_value_t = EVALUATION_MAX_STEPS)]
    pub max_steps: u32,
    /// Where to keep the search to resume or share it, in Optuna's forms: `sqlite:///FILE.db`,
    /// `postgresql://USER:PASSWORD@HOST/DB` or a journal file's path; in memory without it.
    #[arg(long, value_name = "URL|PATH")]
    pub storage: Option<String>,
    /// Name of the study in the storage.
    #[arg(long, default_value = "footstep2d-baseline")]
    pub study_name: String,
    /// Seed of the sampler and of the noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Where to write the best parameters (a file `cli eval --baseline-params` accepts).
    #[arg(long, default_value = "baseline-tuned.toml")]
    pub out: PathBuf,
}

/// The runs of the score: every set, without and (with `--noise`) with noise. Sets made
/// with the evaluation seed are refused.
fn runs(args: &Args) -> anyhow::Result<Vec<Run>> {
    let mut runs = Vec::new();
    for path in &args.scenarios {
        let set = ScenarioSet::load(path)?;
        if set
            .generator
            .as_ref()
            .is_some_and(|g| g.seed == DEFAULT_SEED)
        {
            bail!(
                "{}: generated with seed {DEFAULT_SEED}, the evaluation set's; tune on a training \
                 set (`cli scenarios --seed <other>`)",
                path.display()
            );
        }
        for noise in [false, true].into_iter().take(1 + usize::from(args.noise)) {
            let env = EnvConfig::new(EnvName::Footstep2d, set.has_obstacles(), noise)
                .with_max_steps(args.max_steps);
            runs.push(Run {
                set: set.clone(),
                env,
            });
        }
    }
    Ok(runs)
}

/// Runs the search and writes the best parameters.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.trials == 0 || args.max_steps == 0 {
        bail!("--trials and --max-steps must be at least 1");
    }
    let tuning = Tuning {
        base: baseline::BaselineParams::preset(args.preset),
        runs: runs(args)?,
        seed: args.seed,
    };
    let storage = hpo::storage::open(args.storage.as_deref()).context("--storage")?;
    let study = tuning.study(&args.study_name, storage)?;
    let progress = |s: &Study, t: &hpo::FrozenTrial| {
        let best = s.best_value().ok().flatten().unwrap_or(f64::NAN);
        let value = t.value().unwrap_or(f64::NAN);
        eprintln!(
            "trial {} {:?} value {value:.4} (best {best:.4})",
            t.number, t.state
        );
    };
    study.optimize_with_callback(|t| tuning.trial(t), args.trials, 1, &progress)?;
    let Some(best) = tuning.best(&study).map_err(anyhow::Error::msg)? else {
        bail!("no trial completed; nothing to write");
    };
    env::files::write_atomic(&args.out, best.toml.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let successes: Vec<String> = best.successes.iter().map(|s| format!("{s:.3}")).collect();
    writeln!(
        out,
        "best trial {} with value {:.4} (success per run: {}); parameters written to {}",
        best.number,
        best.value,
        successes.join(", "),
        args.out.display()
    )?;
    Ok(())
}
