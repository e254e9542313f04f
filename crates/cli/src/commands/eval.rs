//! `cli eval`: run a policy or the navigation baseline on every scenario of a set, in the 2D
//! model or the simulated robot, and print the outcome table (spec §8).

use super::EnvName;
use anyhow::{Context, bail};
use baseline::{BaselineController, BaselineParams, Preset};
use env::evaluation::{Controller, Summary, run_set, write_episodes_csv};
use env::footstep::ShieldOptions;
use env::footstep::shield::MAX_SHIELD_MARGIN;
use env::footstep::task::EVALUATION_MAX_STEPS;
use env::{EnvConfig, Outcome, ScenarioSet};
use ppo::saved::Policy;
use std::io::Write;
use std::path::PathBuf;

/// Which controller drives the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ControllerKind {
    /// A trained policy (`--policy`).
    Policy,
    /// The navigation baseline (thesis §4).
    Baseline,
}

/// The baseline's options, shared by the commands that run it.
#[derive(Debug, clap::Args)]
pub struct BaselineArgs {
    /// The baseline's parameter preset.
    #[arg(long, value_enum, default_value = "tuned")]
    pub baseline_preset: Preset,
    /// A TOML file overriding some of the preset's baseline parameters.
    #[arg(long)]
    pub baseline_params: Option<PathBuf>,
}

impl BaselineArgs {
    /// The preset with the file's overrides.
    pub fn params(&self) -> anyhow::Result<BaselineParams> {
        let base = BaselineParams::preset(self.baseline_preset);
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
    /// A TOML file whose `[env]` table sets the environment's options (e.g. footstep3d's
    /// physics and robot, as in a training file); --env, --noise and the set's obstacles
    /// still decide the rest.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Put the shield between the controller and the robot: a safety layer that changes a
    /// step whose torso would come within 0.1 m + MARGIN of a point the rays hit
    /// (env::footstep::shield) [default: the policy's own, if it was trained with one]
    #[arg(long, value_name = "MARGIN", conflicts_with = "no_shield")]
    pub shield: Option<f64>,
    /// Run a policy trained with a shield without it.
    #[arg(long)]
    pub no_shield: bool,
}

/// A controller ready to run, with its label and the environment it runs in.
pub struct Loaded {
    /// The controller.
    pub controller: Box<dyn Controller>,
    /// Its name in tables and titles.
    pub label: String,
    /// The environment: the options' or the policy's, with the scenario set's obstacles.
    pub env: EnvConfig,
}

impl RunArgs {
    /// The scenario set, once the episode limit is known to be usable.
    pub fn scenario_set(&self) -> anyhow::Result<ScenarioSet> {
        if self.max_steps == 0 {
            bail!("--max-steps 0: an episode needs at least one step");
        }
        Ok(ScenarioSet::load(&self.scenarios)?)
    }

    /// The controller the options ask for and the environment to run `set` in: `--env`, else
    /// the policy's training environment (footstep2d for the baseline), observing obstacles
    /// if the policy does (the baseline: if the set has them).
    pub fn load(&self, set: &ScenarioSet) -> anyhow::Result<Loaded> {
        // What the controller observes: the policy's training options, the baseline the set's.
        let mut trained_shield = None;
        let (controller, label, trained_in, observes): (Box<dyn Controller>, _, _, _) =
            match self.controller {
                ControllerKind::Policy => {
                    let path = self
                        .policy
                        .as_ref()
                        .context("--controller policy needs --policy")?;
                    let dir = ppo::policy_dir(path)?;
                    let (policy, meta) = Policy::load_footstep(&dir)?;
                    let observes = (meta.env.obstacles, meta.env.route, meta.env.observes_imu());
                    trained_shield = meta.env.shield;
                    (
                        Box::new(policy),
                        dir.display().to_string(),
                        meta.env.name,
                        observes,
                    )
                }
                ControllerKind::Baseline => {
                    let env = EnvConfig::new(self.env.unwrap_or_default(), false, false);
                    let controller =
                        BaselineController::new(self.baseline.params()?, env.walk_params());
                    let observes = (set.has_obstacles(), None, false);
                    (
                        Box::new(controller),
                        self.baseline.label(),
                        EnvName::Footstep2d,
                        observes,
                    )
                }
            };
        let name = self.env.unwrap_or(trained_in);
        let mut env = options_file(name, self.config.as_deref())?;
        let imu;
        ((env.obstacles, env.route, imu), env.noise) = (observes, self.noise);
        env.shield = match (self.no_shield, self.shield) {
            (true, _) => None,
            (false, Some(margin)) if !(0.0..=MAX_SHIELD_MARGIN).contains(&margin) => {
                bail!("--shield {margin}: the margin must be in [0, {MAX_SHIELD_MARGIN}] m")
            }
            (false, Some(margin)) => Some(ShieldOptions { margin }),
            (false, None) => env.shield.or(trained_shield),
        };
        if imu {
            let options = env.footstep3d.as_mut().with_context(|| {
                format!(
                    "{label} observes the simulated robot's IMU: evaluate it with --env footstep3d"
                )
            })?;
            options.imu.observe = true;
        }
        let env = env.with_max_steps(self.max_steps);
        Ok(Loaded {
            controller,
            label,
            env,
        })
    }
}

/// The environment `name` with the options of the `[env]` table of `file` (defaults without
/// one).
pub fn options_file(name: EnvName, file: Option<&std::path::Path>) -> anyhow::Result<EnvConfig> {
    let choice = ppo::defaults::EnvChoice {
        name: Some(name),
        ..Default::default()
    };
    Ok(match file {
        Some(path) => ppo::defaults::resolve(choice, Some(path))
            .map_err(anyhow::Error::msg)?
            .1
            .resolved(),
        None => EnvConfig::new(name, false, false),
    })
}

/// Options of `cli eval`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The controller, scenarios and environment.
    #[command(flatten)]
    pub run: RunArgs,
    /// Also write one row per episode to this CSV file: the scenario, its goal and the gap
    /// between the goal and the nearest obstacle's surface, the outcome, steps, time and return,
    /// and where the robot ended (distance [m] and heading difference [°] from the goal).
    #[arg(long)]
    pub episodes_csv: Option<PathBuf>,
    /// Draw every episode that did not succeed into this directory (created if needed), as
    /// `scenario-<index>-<outcome>`: the top view (PNG) in footstep2d, the 3D animation (GIF)
    /// in footstep3d.
    #[arg(long)]
    pub render_failures: Option<PathBuf>,
    /// How --render-failures draws footstep3d episodes.
    #[command(flatten)]
    pub view: super::render::ViewArgs,
}

/// Evaluates and prints the markdown table.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let run = &args.run;
    let set = run.scenario_set()?;
    let mut loaded = run.load(&set)?;
    let results = run_set(
        &loaded.env,
        &set.scenarios,
        run.seed,
        loaded.controller.as_mut(),
    )?;
    let summary = Summary::new(&results);
    let label = format!(
        "{} in {}{}{}",
        loaded.label,
        loaded.env.name,
        if run.noise { " (noise)" } else { "" },
        loaded
            .env
            .shield
            .map_or(String::new(), |s| format!(" ({})", s.describe()))
    );
    writeln!(out, "{}", Summary::markdown_header())?;
    writeln!(out, "{}", summary.markdown_row(&label))?;
    if let Some(path) = &args.episodes_csv {
        write_episodes_csv(path, &results, &set.scenarios)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if let Some(dir) = &args.render_failures {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let extension = [".png", ".gif"][usize::from(loaded.env.name == EnvName::Footstep3d)];
        for r in results.iter().filter(|r| r.outcome != Outcome::Success) {
            let (i, outcome) = (r.scenario, r.outcome.name());
            let file = dir.join(format!("scenario-{i}-{outcome}{extension}"));
            super::render::render_episode(run, &mut loaded, &set, i, (0, &args.view), &file)?;
            writeln!(out, "drew scenario {i} ({outcome}) in {}", file.display())?;
        }
    }
    Ok(())
}
