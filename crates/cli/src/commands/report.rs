//! `cli report`: the thesis' evaluation (§6.2) in one command. Every approach (trained
//! policies, the baseline) runs every scenario set it applies to, without and with noise; the
//! tables (layout of Tables 6.1/6.2, with the thesis' figures), the per-episode CSV and the
//! figures (6.3–6.5, 6.8) go to one directory.

mod tables;

use super::EnvName;
use super::eval::{BaselineArgs, Setting, evaluate, load_footstep_policy};
use super::render::trace_in;
use super::train::policy_dir;
use crate::plot::episode::{EpisodeTrace, draw_episode_grid};
use crate::plot::goals::{GoalPanel, GoalResult, draw_goal_times};
use crate::plot::learning::{RunCurves, draw_learning_curves};
use anyhow::{Context, bail};
use baseline::{BaselineController, BaselineParams};
use env::ScenarioSet;
use env::evaluation::{Controller, EpisodeResult, Summary};
use env::files::write_atomic;
use env::footstep::task::EVALUATION_MAX_STEPS;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use ppo::saved::DeterministicPolicy;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};
use tables::Row;
use walk::WalkParams;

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
            let envs: Vec<&str> = self.envs.iter().map(|e| e.name()).collect();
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
        line += &format!(" --out {}", self.out.display());
        line
    }
}

/// A scenario set of the report.
struct SetInfo {
    path: PathBuf,
    /// The file stem, used in figure names.
    name: String,
    set: ScenarioSet,
    obstacles: bool,
}

/// What drives the robot.
enum Driver {
    Policy(Box<DeterministicPolicy>),
    Baseline(Box<BaselineParams>),
}

/// One approach the report compares.
struct Approach {
    label: String,
    /// How it came about, for the report's list of approaches.
    description: String,
    driver: Driver,
    /// For a policy: whether it observes obstacles (it runs only sets that match).
    obstacles: Option<bool>,
    envs: Vec<&'static str>,
    /// The training run's directory, if its logs are there (for the learning curves).
    run_dir: Option<PathBuf>,
}

impl Approach {
    fn applies_to(&self, set: &SetInfo) -> bool {
        self.obstacles.is_none_or(|o| o == set.obstacles)
    }

    fn is_baseline(&self) -> bool {
        matches!(self.driver, Driver::Baseline(_))
    }

    /// Runs `f` with this approach's controller (a fresh baseline each time).
    fn with_controller<R>(&mut self, f: impl FnOnce(&mut dyn Controller) -> R) -> R {
        match &mut self.driver {
            Driver::Policy(policy) => f(policy.as_mut()),
            Driver::Baseline(params) => f(&mut BaselineController::new(
                **params,
                WalkParams::default(),
            )),
        }
    }
}

/// One evaluation of the report: an approach on a set in an environment, without or with noise.
struct Evaluation {
    approach: usize,
    set: usize,
    env: &'static str,
    noise: bool,
    results: Vec<EpisodeResult>,
    summary: Summary,
}

/// A controller passed through, moving the progress bar as episodes end: every call sees
/// one percept per episode still running.
struct Counting<'a> {
    inner: &'a mut dyn Controller,
    bar: &'a ProgressBar,
    /// Episodes of earlier evaluations.
    before: usize,
    /// Episodes of this one.
    episodes: usize,
}

impl Controller for Counting<'_> {
    fn act(&mut self, percepts: &[env::evaluation::Percept<'_>], actions: &mut [f32]) {
        let finished = self.episodes.saturating_sub(percepts.len());
        self.bar.set_position((self.before + finished) as u64);
        self.inner.act(percepts, actions);
    }
}

/// A row of `summary.json`.
#[derive(Serialize)]
struct SummaryRecord<'a> {
    approach: &'a str,
    env: &'a str,
    scenarios: String,
    obstacles: bool,
    noise: bool,
    summary: &'a Summary,
}

fn load_sets(paths: &[PathBuf]) -> anyhow::Result<Vec<SetInfo>> {
    let mut sets: Vec<SetInfo> = Vec::new();
    for path in paths {
        let set = ScenarioSet::load(path)?;
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .with_context(|| format!("--scenarios {}: not a file name", path.display()))?;
        if sets.iter().any(|s| s.name == name) {
            bail!(
                "--scenarios: two sets are named {name}; figures are named after the sets, so \
                 give them different file names"
            );
        }
        let obstacles = set
            .scenarios
            .iter()
            .any(|s| s.ball.is_some() || !s.obstacles.is_empty());
        sets.push(SetInfo {
            path: path.clone(),
            name,
            set,
            obstacles,
        });
    }
    Ok(sets)
}

/// The training run a policy directory belongs to, if its logs are there.
fn run_dir_of(given: &Path, policy: &Path) -> Option<PathBuf> {
    [given, policy.parent().unwrap_or(policy)]
        .into_iter()
        .find(|d| d.join("progress.csv").is_file())
        .map(Path::to_path_buf)
}

fn load_approaches(args: &Args) -> anyhow::Result<Vec<Approach>> {
    let forced: Vec<&'static str> = args.envs.iter().map(|e| e.name()).collect();
    if let Some(bad) = args.envs.iter().find(|e| **e == EnvName::Pendulum) {
        bail!(
            "--envs {}: the report runs the footstep task in footstep2d or footstep3d",
            bad.name()
        );
    }
    let mut approaches = Vec::new();
    for path in &args.policies {
        let dir = policy_dir(path)?;
        let (policy, meta, obstacles) = load_footstep_policy(&dir)?;
        // `load_footstep_policy` accepted only footstep policies: one of the two.
        let trained_in = [EnvName::Footstep3d, EnvName::Footstep2d]
            .map(EnvName::name)
            .into_iter()
            .find(|name| *name == meta.env.name)
            .unwrap_or(EnvName::Footstep2d.name());
        approaches.push(Approach {
            label: dir.display().to_string(),
            description: format!(
                "{:?} policy, {:?} {:?}, trained {} steps{} in {}{}{}",
                meta.spec.distribution,
                meta.spec.activation,
                meta.spec.net_arch,
                meta.timesteps,
                if meta.initial_timesteps > 0 {
                    format!(
                        " from a policy trained {} steps before ({} in all)",
                        meta.initial_timesteps,
                        meta.total_timesteps()
                    )
                } else {
                    String::new()
                },
                meta.env.name,
                if meta.env.obstacles {
                    ", with obstacles"
                } else {
                    ""
                },
                if meta.env.noise { ", with noise" } else { "" },
            )
            .to_lowercase(),
            driver: Driver::Policy(Box::new(policy)),
            obstacles: Some(obstacles),
            envs: if forced.is_empty() {
                vec![trained_in]
            } else {
                forced.clone()
            },
            run_dir: run_dir_of(path, &dir),
        });
    }
    if args.baseline {
        let mut envs = forced.clone();
        if envs.is_empty() {
            for a in &approaches {
                for e in &a.envs {
                    if !envs.contains(e) {
                        envs.push(e);
                    }
                }
            }
        }
        if envs.is_empty() {
            envs.push(EnvName::Footstep2d.name());
        }
        approaches.push(Approach {
            label: args.baseline_args.label(),
            description: "the navigation baseline (thesis §4): costmap, Theta*, carrot planner"
                .into(),
            driver: Driver::Baseline(Box::new(args.baseline_args.params()?)),
            obstacles: None,
            envs,
            run_dir: None,
        });
    }
    if approaches.is_empty() {
        bail!("nothing to report: give --policies, --baseline, or both");
    }
    Ok(approaches)
}

/// Writes the report and prints its tables.
pub fn run(args: &Args, out: &mut dyn Write) -> anyhow::Result<()> {
    if args.max_steps == 0 {
        bail!("--max-steps 0: an episode needs at least one step");
    }
    let sets = load_sets(&args.scenarios)?;
    for &index in &args.paths {
        if let Some(set) = sets.iter().find(|s| index >= s.set.scenarios.len()) {
            bail!(
                "--paths {index}: {} has {} scenarios (0 to {})",
                set.path.display(),
                set.set.scenarios.len(),
                set.set.scenarios.len().saturating_sub(1)
            );
        }
    }
    let mut approaches = load_approaches(args)?;
    if let Some(a) = approaches
        .iter()
        .find(|a| !sets.iter().any(|s| a.applies_to(s)))
    {
        bail!(
            "{}: {} obstacles, but no scenario set {} them",
            a.label,
            if a.obstacles == Some(true) {
                "observes"
            } else {
                "does not observe"
            },
            if a.obstacles == Some(true) {
                "has"
            } else {
                "is without"
            },
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;

    // Every (set, noise, approach, environment) the approaches apply to.
    let mut jobs = Vec::new();
    for (s, set) in sets.iter().enumerate() {
        for &noise in args.noise.settings() {
            for (a, approach) in approaches.iter().enumerate() {
                if approach.applies_to(set) {
                    jobs.extend(approach.envs.iter().map(|&env| (a, s, env, noise)));
                }
            }
        }
    }
    let episodes: usize = jobs.iter().map(|j| sets[j.1].set.scenarios.len()).sum();
    let bar = if args.quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::with_draw_target(Some(episodes as u64), ProgressDrawTarget::stderr())
    };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} episodes, {elapsed}, ETA {eta} {msg}")
            .expect("the template is valid"),
    );
    let mut evaluations = Vec::new();
    let mut done = 0;
    for (a, s, env, noise) in jobs {
        let approach = &mut approaches[a];
        let set = &sets[s];
        bar.set_message(format!(
            "{} on {}{} in {env}",
            approach.label,
            set.name,
            if noise { " (noise)" } else { "" }
        ));
        let setting = Setting {
            env,
            obstacles: approach.obstacles.unwrap_or(set.obstacles),
            noise,
            seed: args.seed,
            max_steps: args.max_steps,
        };
        let n = set.set.scenarios.len();
        let results = approach
            .with_controller(|c| {
                let mut counting = Counting {
                    inner: c,
                    bar: &bar,
                    before: done,
                    episodes: n,
                };
                evaluate(&set.set, &setting, &mut counting)
            })
            .with_context(|| format!("{} on {}", approach.label, set.path.display()))?;
        done += n;
        bar.set_position(done as u64);
        let summary = Summary::new(&results);
        evaluations.push(Evaluation {
            approach: a,
            set: s,
            env,
            noise,
            results,
            summary,
        });
    }
    bar.finish_and_clear();

    let mut figures = Vec::new();
    let markdown = write_tables(args, &sets, &approaches, &evaluations)?;
    write_episodes(args, &sets, &approaches, &evaluations)?;
    figures.extend(draw_goals(args, &sets, &approaches, &evaluations)?);
    figures.extend(draw_paths(args, &sets, &mut approaches, &evaluations)?);
    figures.extend(draw_learning(args, &approaches)?);
    let mut text = markdown;
    text += "## Figures\n\n";
    for (file, caption) in &figures {
        text += &format!("**{caption}**\n\n![{caption}]({file})\n\n");
    }
    write_atomic(&args.out.join("report.md"), text.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.join("report.md").display()))?;
    writeln!(
        out,
        "{} evaluations, {} figures; report in {}",
        evaluations.len(),
        figures.len(),
        args.out.join("report.md").display()
    )?;
    Ok(())
}

/// The report's text up to the figures, and `summary.json`.
fn write_tables(
    args: &Args,
    sets: &[SetInfo],
    approaches: &[Approach],
    evaluations: &[Evaluation],
) -> anyhow::Result<String> {
    let mut text = String::from("# Evaluation report\n\n");
    text += &format!(
        "Made by\n\n```\n{}\n```\n\nEpisodes end after {} double steps ({:.0} s of walking); the \
         policies act deterministically; noise is seeded per scenario from seed {} \
         (thesis §6.2, SPEC §8). `episodes.csv` has every episode, `summary.json` these \
         tables.\n\n",
        args.command_line(),
        args.max_steps,
        f64::from(args.max_steps) * env::footstep::task::DOUBLE_STEP_PERIOD,
        args.seed
    );
    text += "Approaches:\n\n";
    for a in approaches {
        text += &format!("- `{}`: {}\n", a.label, a.description);
    }
    text += "\nThe rows in italics are the thesis' own figures (Tables 6.1 and 6.2); its 3D \
             policy and baseline ran in Webots. *time / baseline* is the mean success time over \
             the baseline's in the same environment (for the thesis' rows, over its Webots \
             baseline's, as the thesis compares them).\n\n";
    let mut records = Vec::new();
    for (s, set) in sets.iter().enumerate() {
        text += &format!(
            "## {} obstacles: {} ({} scenarios, Table 6.{})\n\n",
            if set.obstacles { "With" } else { "Without" },
            set.path.display(),
            set.set.scenarios.len(),
            if set.obstacles { 2 } else { 1 }
        );
        for &noise in args.noise.settings() {
            let mut rows: Vec<Row> = Vec::new();
            for e in evaluations
                .iter()
                .filter(|e| e.set == s && e.noise == noise)
            {
                let approach = &approaches[e.approach];
                rows.push(Row::measured(
                    &approach.label,
                    e.env,
                    &e.summary,
                    approach.is_baseline(),
                ));
                records.push(SummaryRecord {
                    approach: &approach.label,
                    env: e.env,
                    scenarios: set.path.display().to_string(),
                    obstacles: set.obstacles,
                    noise,
                    summary: &e.summary,
                });
            }
            tables::compare_with_baseline(&mut rows);
            rows.extend(tables::thesis_rows(set.obstacles, noise));
            text += &format!(
                "### {} noise\n\n{}\n",
                if noise { "With" } else { "Without" },
                tables::markdown(&rows, set.obstacles)
            );
        }
    }
    let json = serde_json::to_string_pretty(&records)?;
    write_atomic(&args.out.join("summary.json"), json.as_bytes())
        .with_context(|| format!("cannot write {}", args.out.join("summary.json").display()))?;
    Ok(text)
}

/// `episodes.csv`: one row per episode of every evaluation.
fn write_episodes(
    args: &Args,
    sets: &[SetInfo],
    approaches: &[Approach],
    evaluations: &[Evaluation],
) -> anyhow::Result<()> {
    let mut writer = csv::Writer::from_writer(Vec::new());
    writer.write_record([
        "approach",
        "env",
        "scenarios",
        "obstacles",
        "noise",
        "scenario",
        "goal_x",
        "goal_y",
        "goal_theta",
        "outcome",
        "steps",
        "time",
        "return",
    ])?;
    for e in evaluations {
        let set = &sets[e.set];
        for r in &e.results {
            let goal = set.set.scenarios[r.scenario].goal;
            writer.write_record([
                approaches[e.approach].label.clone(),
                e.env.into(),
                set.path.display().to_string(),
                set.obstacles.to_string(),
                e.noise.to_string(),
                r.scenario.to_string(),
                format!("{:.4}", goal.x),
                format!("{:.4}", goal.y),
                format!("{:.4}", goal.theta),
                r.outcome.name().into(),
                r.steps.to_string(),
                format!("{:.4}", r.time),
                format!("{:.4}", r.episode_return),
            ])?;
        }
    }
    let bytes = writer
        .into_inner()
        .context("cannot assemble episodes.csv")?;
    let path = args.out.join("episodes.csv");
    write_atomic(&path, &bytes).with_context(|| format!("cannot write {}", path.display()))
}

/// The figure name's part for a set and noise setting: `set` or `set-noise`.
fn kind_name(set: &SetInfo, noise: bool) -> String {
    format!("{}{}", set.name, if noise { "-noise" } else { "" })
}

/// `goals-*.png`: per set and noise setting, the goals coloured by each approach's time.
fn draw_goals(
    args: &Args,
    sets: &[SetInfo],
    approaches: &[Approach],
    evaluations: &[Evaluation],
) -> anyhow::Result<Vec<(String, String)>> {
    let mut figures = Vec::new();
    for (s, set) in sets.iter().enumerate() {
        for &noise in args.noise.settings() {
            let panels: Vec<GoalPanel> = evaluations
                .iter()
                .filter(|e| e.set == s && e.noise == noise)
                .map(|e| GoalPanel {
                    title: format!("{} in {}", approaches[e.approach].label, e.env),
                    goals: e
                        .results
                        .iter()
                        .map(|r| GoalResult {
                            goal: set.set.scenarios[r.scenario].goal,
                            outcome: r.outcome,
                            time: r.time,
                        })
                        .collect(),
                })
                .collect();
            let file = format!("goals-{}.png", kind_name(set, noise));
            let caption = format!(
                "Time to reach each goal of {}{} (log scale); red: fall, black: timeout, cyan: \
                 collision",
                set.path.display(),
                if noise { ", with noise" } else { "" }
            );
            draw_goal_times(&panels, &caption, &args.out.join(&file))?;
            figures.push((file, caption));
        }
    }
    Ok(figures)
}

/// `paths-*.png`: per set and chosen scenario, every approach's episode (columns) without
/// and with noise (rows).
fn draw_paths(
    args: &Args,
    sets: &[SetInfo],
    approaches: &mut [Approach],
    evaluations: &[Evaluation],
) -> anyhow::Result<Vec<(String, String)>> {
    let mut figures = Vec::new();
    for (s, set) in sets.iter().enumerate() {
        for &index in &args.paths {
            let mut rows = Vec::new();
            for &noise in args.noise.settings() {
                let mut row = Vec::new();
                for e in evaluations
                    .iter()
                    .filter(|e| e.set == s && e.noise == noise)
                {
                    let approach = &mut approaches[e.approach];
                    let setting = Setting {
                        env: e.env,
                        obstacles: approach.obstacles.unwrap_or(set.obstacles),
                        noise,
                        seed: args.seed,
                        max_steps: args.max_steps,
                    };
                    let (feet, poses, outcome) =
                        approach.with_controller(|c| trace_in(&setting, &set.set, index, c))?;
                    let steps = poses.len() - 1;
                    row.push(EpisodeTrace {
                        scenario: set.set.scenarios[index].clone(),
                        feet,
                        poses,
                        outcome,
                        title: format!(
                            "{} in {}{}: {} after {steps} steps",
                            approach.label,
                            e.env,
                            if noise { ", noise" } else { "" },
                            outcome.name()
                        ),
                        overlay: None,
                    });
                }
                rows.push(row);
            }
            let file = format!("paths-{}-{index}.png", set.name);
            let caption = format!(
                "Paths to goal {index} of {} (rows: {})",
                set.path.display(),
                match args.noise {
                    NoiseArg::Both => "without, with noise",
                    NoiseArg::Off => "without noise",
                    NoiseArg::On => "with noise",
                }
            );
            draw_episode_grid(&rows, &caption, &args.out.join(&file))?;
            figures.push((file, caption));
        }
    }
    Ok(figures)
}

/// `learning-*.png`: the learning curves of the policies whose runs logged them, those
/// trained without obstacles and those with apart.
fn draw_learning(args: &Args, approaches: &[Approach]) -> anyhow::Result<Vec<(String, String)>> {
    let mut figures = Vec::new();
    for (obstacles, name) in [(false, "no-obstacles"), (true, "obstacles")] {
        let runs = approaches
            .iter()
            .filter(|a| a.obstacles == Some(obstacles))
            .filter_map(|a| a.run_dir.as_ref().map(|d| RunCurves::read(d, &a.label)))
            .collect::<anyhow::Result<Vec<_>>>()?;
        if runs.is_empty() {
            continue;
        }
        let file = format!("learning-{name}.png");
        let caption = format!(
            "Learning curves of the policies trained {} obstacles",
            if obstacles { "with" } else { "without" }
        );
        draw_learning_curves(&runs, &args.out.join(&file))?;
        figures.push((file, caption));
    }
    Ok(figures)
}
