//! `cli eval`: run a policy or the navigation baseline on every scenario of a set, in the 2D
//! model or the simulated robot, and print the outcome table (SPEC §8).

use super::EnvName;
use super::train::policy_dir;
use anyhow::{Context, bail};
use baseline::{BaselineController, BaselineParams, Preset};
use env::evaluation::{Controller, EpisodeResult, Summary, run_scenarios, write_episodes_csv};
use env::footstep::task::{BASE_OBSERVATION_DIM, EVALUATION_MAX_STEPS, OBSTACLE_OBSERVATION_DIM};
use env::{Footstep2d, Footstep2dConfig, Footstep3d, Footstep3dConfig, ScenarioSet};
use ppo::saved::{DeterministicPolicy, PolicyMeta};
use std::io::Write;
use std::path::{Path, PathBuf};
use walk::WalkParams;

/// Which controller drives the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerKind {
    /// A trained policy (`--policy`).
    Policy,
    /// The navigation baseline (thesis §4).
    Baseline,
}

/// The baseline's named parameter sets.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PresetArg {
    /// The Bit-Bots' 2022 navigation values.
    Reference,
    /// Our values, tuned on a training scenario set.
    Tuned,
}

impl PresetArg {
    /// The preset's parameters.
    pub fn params(self) -> BaselineParams {
        BaselineParams::preset(match self {
            PresetArg::Reference => Preset::Reference,
            PresetArg::Tuned => Preset::Tuned,
        })
    }
}

/// The baseline's options, shared by the commands that run it.
#[derive(Debug, clap::Args)]
pub struct BaselineArgs {
    /// The baseline's parameter preset.
    #[arg(long, value_enum, default_value = "tuned")]
    pub baseline_preset: PresetArg,
    /// A TOML file overriding some of the preset's baseline parameters.
    #[arg(long)]
    pub baseline_params: Option<PathBuf>,
}

impl BaselineArgs {
    /// The preset with the file's overrides.
    pub fn params(&self) -> anyhow::Result<BaselineParams> {
        let base = self.baseline_preset.params();
        Ok(match &self.baseline_params {
            Some(path) => BaselineParams::load(path, &base)?,
            None => base,
        })
    }

    /// The baseline's name in tables and titles.
    pub fn label(&self) -> String {
        match &self.baseline_params {
            Some(path) => format!("baseline ({})", path.display()),
            None => format!("baseline ({:?})", self.baseline_preset).to_lowercase(),
        }
    }

    /// The controller, and whether the scenario set has obstacles (the baseline's maps do not
    /// depend on a policy's observation size, so the set decides).
    pub fn controller(&self, set: &ScenarioSet) -> anyhow::Result<(BaselineController, bool)> {
        let obstacles = set
            .scenarios
            .iter()
            .any(|s| s.ball.is_some() || !s.obstacles.is_empty());
        Ok((
            BaselineController::new(self.params()?, WalkParams::default()),
            obstacles,
        ))
    }
}

/// Which controller runs which scenarios in which environment: the options `cli eval` and
/// `cli render` share.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// The controller: a trained policy or the navigation baseline.
    #[arg(long, value_enum, default_value = "policy")]
    pub controller: ControllerKind,
    /// The policy: a run directory (its final/, best/ or checkpoint/) or a policy directory.
    #[arg(long, required_if_eq("controller", "policy"))]
    pub policy: Option<PathBuf>,
    /// The baseline's options.
    #[command(flatten)]
    pub baseline: BaselineArgs,
    /// The scenario set (from `cli scenarios`).
    #[arg(long)]
    pub scenarios: PathBuf,
    /// The environment [default: the policy's training environment, footstep2d for the
    /// baseline]; a footstep2d policy runs in footstep3d unchanged (same spaces, thesis §6.3).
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
}

impl RunArgs {
    /// The scenario set, once the episode limit is known to be usable.
    pub fn scenario_set(&self) -> anyhow::Result<ScenarioSet> {
        if self.max_steps == 0 {
            bail!("--max-steps 0: an episode needs at least one step");
        }
        Ok(ScenarioSet::load(&self.scenarios)?)
    }

    /// For `--controller policy`: the policy, whether it observes obstacles, its label and the
    /// environment it was trained in.
    pub fn load_policy(&self) -> anyhow::Result<(DeterministicPolicy, bool, String, String)> {
        let path = self
            .policy
            .as_ref()
            .context("--controller policy needs --policy")?;
        let dir = policy_dir(path)?;
        let (policy, meta, obstacles) = load_footstep_policy(&dir)?;
        Ok((policy, obstacles, dir.display().to_string(), meta.env.name))
    }

    /// How to run: in `--env`, else in `default_env`, with these task options and limits.
    pub fn setting<'a>(&self, default_env: &'a str, obstacles: bool) -> Setting<'a> {
        Setting {
            env: match self.env {
                Some(env) => env.name(),
                None => default_env,
            },
            obstacles,
            noise: self.noise,
            seed: self.seed,
            max_steps: self.max_steps,
        }
    }
}

/// Options of `cli eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The controller, scenarios and environment.
    #[command(flatten)]
    pub run: RunArgs,
    /// Also write one row per episode (scenario, outcome, steps, time, return) to this CSV file.
    #[arg(long)]
    pub episodes_csv: Option<PathBuf>,
}

/// Evaluates and prints the markdown table.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let run = &args.run;
    let set = run.scenario_set()?;
    let (mut controller, obstacles, label, trained_in): (Box<dyn Controller>, bool, String, _) =
        match run.controller {
            ControllerKind::Policy => {
                let (policy, obstacles, label, trained_in) = run.load_policy()?;
                (Box::new(policy), obstacles, label, trained_in)
            }
            ControllerKind::Baseline => {
                let (controller, obstacles) = run.baseline.controller(&set)?;
                let label = run.baseline.label();
                (Box::new(controller), obstacles, label, "footstep2d".into())
            }
        };
    let setting = run.setting(&trained_in, obstacles);
    let env_name = setting.env;
    let results = evaluate(&set, &setting, controller.as_mut())?;
    let summary = Summary::new(&results);
    let label = format!(
        "{label} in {env_name}{}",
        if run.noise { " (noise)" } else { "" }
    );
    writeln!(out, "{}", Summary::markdown_header())?;
    writeln!(out, "{}", summary.markdown_row(&label))?;
    if let Some(path) = &args.episodes_csv {
        write_episodes_csv(path, &results)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// How `cli eval` and `cli report` run a scenario set: the environment, the task options and
/// the episode limit.
#[derive(Clone, Copy, Debug)]
pub struct Setting<'a> {
    /// `footstep2d` or `footstep3d`.
    pub env: &'a str,
    /// Whether the environment observes obstacles (53 values instead of 17).
    pub obstacles: bool,
    /// Localization noise on the observed pose.
    pub noise: bool,
    /// Seed of the noise; scenario i uses a stream derived from it.
    pub seed: u64,
    /// Episode time limit in steps.
    pub max_steps: u32,
}

/// Runs every scenario of `set` once with `controller` (all episodes in parallel, one batched
/// controller call per step) and returns the results in scenario order.
pub fn evaluate(
    set: &ScenarioSet,
    setting: &Setting<'_>,
    controller: &mut dyn Controller,
) -> anyhow::Result<Vec<EpisodeResult>> {
    Ok(match setting.env {
        "footstep3d" => {
            let mut config = Footstep3dConfig::new(setting.obstacles, setting.noise);
            config.task.max_steps = setting.max_steps;
            let mut envs = set
                .scenarios
                .iter()
                .map(|_| Footstep3d::new(config))
                .collect::<Result<Vec<_>, _>>()?;
            run_scenarios(&mut envs, &set.scenarios, setting.seed, controller)?
        }
        "footstep2d" => {
            let mut config = Footstep2dConfig::new(setting.obstacles, setting.noise);
            config.task.max_steps = setting.max_steps;
            let mut envs: Vec<Footstep2d> = set
                .scenarios
                .iter()
                .map(|_| Footstep2d::new(config))
                .collect();
            run_scenarios(&mut envs, &set.scenarios, setting.seed, controller)?
        }
        other => bail!("--env {other}: the footstep task runs in footstep2d or footstep3d"),
    })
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
