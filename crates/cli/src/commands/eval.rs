//! `cli eval`: run a policy on every scenario of a set and print the outcome table (SPEC §8).

use super::EnvName;
use super::train::policy_dir;
use anyhow::{Context, bail};
use env::evaluation::{Summary, run_scenarios, write_episodes_csv};
use env::footstep::task::{BASE_OBSERVATION_DIM, EVALUATION_MAX_STEPS, OBSTACLE_OBSERVATION_DIM};
use env::{Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig, ScenarioSet};
use ppo::saved::{DeterministicPolicy, PolicyMeta};
use std::io::Write;
use std::path::{Path, PathBuf};

/// Options of `cli eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The policy: a run directory (its final/, best/ or checkpoint/) or a policy directory.
    #[arg(long)]
    pub policy: PathBuf,
    /// The scenario set (from `cli scenarios`).
    #[arg(long)]
    pub scenarios: PathBuf,
    /// The environment to evaluate in [default: the one the policy was trained on]; a
    /// footstep2d policy runs in footstep3d unchanged (same spaces, thesis §6.3).
    #[arg(long, value_enum)]
    pub env: Option<EnvName>,
    /// Add localization noise to the observed pose.
    #[arg(long)]
    pub noise: bool,
    /// Seed of the noise (scenario i uses a stream derived from it).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode time limit in steps [default: 196, i.e. 100 s of walking].
    #[arg(long, default_value_t = EVALUATION_MAX_STEPS)]
    pub max_steps: u32,
    /// Also write one row per episode (scenario, outcome, steps, time, return) to this CSV file.
    #[arg(long)]
    pub episodes_csv: Option<PathBuf>,
}

/// Evaluates and prints the markdown table.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let dir = policy_dir(&args.policy)?;
    let set = ScenarioSet::load(&args.scenarios)?;
    if args.max_steps == 0 {
        bail!("--max-steps 0: an episode needs at least one step");
    }
    let (mut policy, meta, obstacles) = load_footstep_policy(&dir)?;
    let env_name: &str = match args.env {
        Some(e) => e.name(),
        None => meta.env.name.as_str(),
    };
    if !matches!(env_name, "footstep2d" | "footstep3d") {
        bail!("--env {env_name}: eval runs footstep policies in footstep2d or footstep3d");
    }
    let results = if env_name == "footstep3d" {
        let mut config = Footstep3dConfig::new(obstacles, args.noise);
        config.task.max_steps = args.max_steps;
        let mut envs = set
            .scenarios
            .iter()
            .map(|_| Footstep3d::new(config))
            .collect::<Result<Vec<_>, _>>()?;
        run_scenarios(&mut envs, &set.scenarios, args.seed, &mut policy)?
    } else {
        let mut config = Footstep2dConfig::new(obstacles, args.noise);
        config.task.max_steps = args.max_steps;
        let mut envs: Vec<Footstep2d> = set
            .scenarios
            .iter()
            .map(|_| Footstep2d::new(config))
            .collect();
        run_scenarios(&mut envs, &set.scenarios, args.seed, &mut policy)?
    };
    let summary = Summary::new(&results);
    let label = format!(
        "{} in {env_name}{}",
        dir.display(),
        if args.noise { " (noise)" } else { "" }
    );
    writeln!(out, "{}", Summary::markdown_header())?;
    writeln!(out, "{}", summary.markdown_row(&label))?;
    if let Some(path) = &args.episodes_csv {
        write_episodes_csv(path, &results)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Loads a footstep policy for deterministic control, with its description and whether it
/// observes obstacles (53 values) or not (17).
pub fn load_footstep_policy(dir: &Path) -> anyhow::Result<(DeterministicPolicy, PolicyMeta, bool)> {
    let (policy, meta) = DeterministicPolicy::load(dir, ppo::config::Backend::Flex.device())?;
    if !meta.env.name.starts_with("footstep") {
        bail!(
            "{}: trained on {}; footstep scenario sets need a footstep policy",
            dir.display(),
            meta.env.name
        );
    }
    let obstacles = match meta.spec.obs_dim {
        BASE_OBSERVATION_DIM => false,
        OBSTACLE_OBSERVATION_DIM => true,
        d => bail!(
            "{}: the policy takes {d} observations; the footstep task gives 17 or 53",
            dir.display()
        ),
    };
    Ok((policy, meta, obstacles))
}
