//! `cli report`: the thesis' evaluation (§6.2) in one command. Every approach (trained
//! policies, the baseline) runs every scenario set it applies to, without and with noise; the
//! tables (layout of Tables 6.1/6.2, with the thesis' figures), the per-episode CSV and the
//! figures (6.3–6.5, 6.8) go to one directory. The evaluation itself is
//! `env::evaluation::suite`; this module builds its approaches, draws and lays out the files.

use super::EnvName;
use super::eval::BaselineArgs;
use anyhow::{Context, anyhow, bail};
use env::evaluation::suite::{Suite, SuiteError, SuiteSet};
use env::files::write_atomic;
use env::footstep::task::EVALUATION_MAX_STEPS;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::Write;
use std::path::PathBuf;

/// Which noise settings to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum NoiseArg {
    /// Without and with localization noise, as the thesis did.
    Both,
    /// Without noise only.
    Off,
    /// With noise only.
    On,
}

impl NoiseArg {
    fn settings(self) -> &'static [bool] {
        match self {
            NoiseArg::Both => &[false, true],
            NoiseArg::Off => &[false],
            NoiseArg::On => &[true],
        }
    }
}

/// Options of `cli report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario sets, comma-separated (from `cli scenarios`); a set with obstacles makes a
    /// Table 6.2 section, one without a Table 6.1 section.
    #[arg(long, value_delimiter = ',', required = true)]
    pub scenarios: Vec<PathBuf>,
    /// Trained policies, comma-separated: run directories (their final/ policy) or policy
    /// directories (e.g. runs/A/best). A policy runs the sets that match what it observes:
    /// one trained with obstacles the sets with obstacles, the others the sets without.
    #[arg(long, value_delimiter = ',')]
    pub policies: Vec<PathBuf>,
    /// Also run the navigation baseline, on every set.
    #[arg(long)]
    pub baseline: bool,
    /// The baseline's options.
    #[command(flatten)]
    pub baseline_args: BaselineArgs,
    /// Environments, comma-separated [default: each policy's training environment; the
    /// baseline in every environment a policy runs in, or footstep2d].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub envs: Vec<EnvName>,
    /// Which noise settings to run.
    #[arg(long, value_enum, default_value = "both")]
    pub noise: NoiseArg,
    /// Seed of the noise (scenario i uses a stream derived from it, as in `cli eval`).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Episode time limit in steps [default: 196, i.e. 100 s of walking].
    #[arg(long, default_value_t = EVALUATION_MAX_STEPS)]
    pub max_steps: u32,
    /// Scenarios (0-based, comma-separated) whose paths are drawn side by side for every
    /// approach (Figure 6.4); `--paths` alone for none.
    #[arg(long, value_delimiter = ',', num_args = 0.., default_value = "0")]
    pub paths: Vec<usize>,
    /// The directory to write the report into (created if missing).
    #[arg(long, default_value = "report")]
    pub out: PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Also draw every episode that did not succeed into this directory, as `cli eval
    /// --render-failures` does (not part of report.md).
    #[arg(long)]
    pub render_failures: Option<PathBuf>,
    /// A training file whose `[env.footstep3d]` table sets the simulated robot of every
    /// footstep3d evaluation (physics, domain randomisation; e.g. a 3D recipe stage's).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// How --render-failures draws footstep3d episodes.
    #[command(flatten)]
    pub view: super::render::ViewArgs,
}

impl Args {
    /// The command line that reproduces this report.
    fn command_line(&self) -> String {
        let list = |paths: &[PathBuf]| {
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(",")
        };
        let mut line = format!("cli report --scenarios {}", list(&self.scenarios));
        if !self.policies.is_empty() {
            line += &format!(" --policies {}", list(&self.policies));
        }
        if self.baseline {
            line += " --baseline";
            line += &format!(
                " --baseline-preset {}",
                format!("{:?}", self.baseline_args.baseline_preset).to_lowercase()
            );
            if let Some(p) = &self.baseline_args.baseline_params {
                line += &format!(" --baseline-params {}", p.display());
            }
        }
        if !self.envs.is_empty() {
            let envs: Vec<&str> = self.envs.iter().map(|e| e.as_str()).collect();
            line += &format!(" --envs {}", envs.join(","));
        }
        line += &format!(
            " --noise {} --seed {} --max-steps {}",
            format!("{:?}", self.noise).to_lowercase(),
            self.seed,
            self.max_steps
        );
        let paths: Vec<String> = self.paths.iter().map(usize::to_string).collect();
        line += " --paths";
        if !paths.is_empty() {
            line += &format!(" {}", paths.join(","));
        }
        if let Some(config) = &self.config {
            line += &format!(" --config {}", config.display());
        }
        line += &format!(" --out {}", self.out.display());
        line
    }
}

/// The suite of the command line, checked: every approach has a set to run, every --paths
/// index exists.
fn suite(args: &Args) -> anyhow::Result<Suite> {
    if let Some(bad) = args.envs.iter().find(|e| **e == EnvName::Pendulum) {
        bail!("--envs {bad}: the report runs the footstep task in footstep2d or footstep3d");
    }
    let sets = SuiteSet::load_all(&args.scenarios).context("--scenarios")?;
    let mut approaches = Vec::new();
    for path in &args.policies {
        approaches.push(ppo::saved::policy_approach(path, &args.envs)?);
    }
    if args.baseline {
        // The baseline runs in every environment a policy runs in (footstep2d if none).
        let envs = Suite::envs_of(&approaches, &args.envs);
        let (params, label) = (args.baseline_args.params()?, args.baseline_args.label());
        approaches.push(baseline::BaselineController::approach(params, label, envs));
    }
    let noise = args.noise.settings().to_vec();
    let mut suite =
        Suite::new(sets, approaches, noise, args.seed, args.max_steps).map_err(|e| match e {
            SuiteError::NoApproach => {
                anyhow!("nothing to report: give --policies, --baseline, or both")
            }
            SuiteError::NoSteps => anyhow!("--max-steps 0: an episode needs at least one step"),
            e => e.into(),
        })?;
    let options = super::eval::options_file(EnvName::Footstep3d, args.config.as_deref())?;
    suite.footstep3d = options.footstep3d.unwrap_or_default();
    for &index in &args.paths {
        suite
            .check_scenario(index)
            .with_context(|| format!("--paths {index}"))?;
    }
    Ok(suite)
}

/// Writes the report and prints its tables.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut suite = suite(args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(suite.episodes() as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} episodes, {elapsed}, ETA {eta} {msg}")
            .expect("the template is valid"),
    );
    let evaluations = suite.run(&mut |job| bar.set_message(job.to_string()), &mut |done| {
        bar.set_position(done as u64)
    })?;
    bar.finish_and_clear();

    let (tables, summary) = suite.tables(&evaluations);
    write(&args.out.join("summary.json"), summary.as_bytes())?;
    write(
        &args.out.join("episodes.csv"),
        &suite.episodes_csv(&evaluations),
    )?;
    let mut figures = viz::report::goal_figures(&suite, &evaluations, &args.out)?;
    figures.extend(viz::report::path_figures(
        &mut suite,
        &evaluations,
        &args.paths,
        &args.out,
    )?);
    figures.extend(viz::report::learning_figures(&suite.approaches, &args.out)?);
    let mut text = header(args, &suite) + &tables;
    text += "## Figures\n\n";
    for viz::report::Figure { file, caption } in &figures {
        text += &format!("**{caption}**\n\n![{caption}]({file})\n\n");
    }
    write(&args.out.join("report.md"), text.as_bytes())?;
    if let Some(dir) = &args.render_failures {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let style = args.view.style();
        let files = viz::report::failure_pictures(&mut suite, &evaluations, style, dir)?;
        writeln!(
            out,
            "{} failed episodes drawn in {}",
            files.len(),
            dir.display()
        )?;
    }
    writeln!(
        out,
        "{} evaluations, {} figures; report in {}",
        evaluations.len(),
        figures.len(),
        args.out.join("report.md").display()
    )?;
    Ok(())
}

/// Writes a file of the report atomically.
fn write(path: &std::path::Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_atomic(path, bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The report's text before the tables: how it was made, the approaches.
fn header(args: &Args, suite: &Suite) -> String {
    let mut text = String::from("# Evaluation report\n\n");
    text += &format!(
        "Made by\n\n```\n{}\n```\n\nEpisodes end after {} double steps ({:.0} s of walking); the \
         policies act deterministically; noise is seeded per scenario from seed {} \
         (thesis §6.2, spec §8). `episodes.csv` has every episode, `summary.json` these \
         tables.\n\n",
        args.command_line(),
        args.max_steps,
        f64::from(args.max_steps) * env::footstep::task::DOUBLE_STEP_PERIOD,
        args.seed
    );
    text += &suite.options_note();
    text += "Approaches:\n\n";
    for a in &suite.approaches {
        text += &format!("- `{}`: {}\n", a.label, a.description);
    }
    text += "\nThe rows in italics are the thesis' own figures (Tables 6.1 and 6.2); its 3D \
             policy and baseline ran in Webots. *time / baseline* is the mean success time over \
             the baseline's in the same environment (for the thesis' rows, over its Webots \
             baseline's, as the thesis compares them).\n\n";
    text
}
