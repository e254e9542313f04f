//! The thesis' evaluation (§6.2) as a library: every approach (a learned policy, the baseline,
//! any [`Controller`]) runs every scenario set it applies to, in each of its environments,
//! without and with noise; the results become the tables of Tables 6.1/6.2, `summary.json`
//! and `episodes.csv`. `cli report` adds only the figures and the file layout.

use super::film::{Film, film_episode};
use super::tables::{self, Row};
use super::trace::{Trace, trace_in};
use super::{Controller, EPISODE_COLUMNS, EpisodeResult, Percept, Summary, episode_row, run_set};
use crate::api::EnvError;
use crate::config::{EnvConfig, EnvName};
use crate::footstep::{RouteOptions, ScenarioSet, ShieldOptions};
use crate::footstep3d::options::Footstep3dOptions;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// A scenario set of the suite.
pub struct SuiteSet {
    /// Where it was read from.
    pub path: PathBuf,
    /// The file stem, used in figure names.
    pub name: String,
    /// The scenarios.
    pub set: ScenarioSet,
    /// Whether it has obstacles (a Table 6.2 set) or not (6.1).
    pub obstacles: bool,
}

impl SuiteSet {
    /// Reads scenario sets; two with the same file stem are an error (figures are named after
    /// the sets).
    pub fn load_all(paths: &[PathBuf]) -> Result<Vec<SuiteSet>, EnvError> {
        let mut sets: Vec<SuiteSet> = Vec::new();
        for path in paths {
            let set = ScenarioSet::load(path).map_err(|e| EnvError::Config(e.to_string()))?;
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .ok_or_else(|| EnvError::Config(format!("{}: not a file name", path.display())))?;
            if sets.iter().any(|s| s.name == name) {
                return Err(EnvError::Config(format!(
                    "two sets are named {name}; figures are named after the sets, so give them \
                     different file names"
                )));
            }
            let obstacles = set.has_obstacles();
            sets.push(SuiteSet {
                path: path.clone(),
                name,
                set,
                obstacles,
            });
        }
        Ok(sets)
    }
}

/// Makes an approach's controller for one evaluation in a given environment.
pub type ControllerFactory = Box<dyn FnMut(&EnvConfig) -> Box<dyn Controller>>;

/// One approach the suite compares.
pub struct Approach {
    /// Its name in tables and figures.
    pub label: String,
    /// How it came about, for the report's list of approaches.
    pub description: String,
    /// A controller for one evaluation in the given environment (a policy can hand out
    /// copies of itself; a planner a fresh instance for that environment's walking).
    pub controller: ControllerFactory,
    /// For a policy: whether it observes obstacles (it runs only the sets that match); `None`
    /// runs every set.
    pub obstacles: Option<bool>,
    /// For a policy: the route it observes, if any (`env.route` of its training).
    pub route: Option<RouteOptions>,
    /// For a policy: whether it observes the simulated robot's IMU (footstep3d only).
    pub imu: bool,
    /// For a policy: the shield it was trained with, if any (`env.shield`), which it keeps.
    pub shield: Option<ShieldOptions>,
    /// The environments it runs in.
    pub envs: Vec<EnvName>,
    /// Whether it is the baseline the others' times are compared with.
    pub baseline: bool,
    /// The training run's directory, if its logs are there (for learning curves).
    pub run_dir: Option<PathBuf>,
}

impl Approach {
    /// Whether it runs the set.
    pub fn applies_to(&self, set: &SuiteSet) -> bool {
        self.obstacles.is_none_or(|o| o == set.obstacles)
    }
}

/// One evaluation: an approach on a set in an environment, without or with noise.
pub struct Evaluation {
    /// Index of the approach.
    pub approach: usize,
    /// Index of the set.
    pub set: usize,
    /// The environment.
    pub env: EnvName,
    /// Whether the observed pose was noisy.
    pub noise: bool,
    /// Every episode, in scenario order.
    pub results: Vec<EpisodeResult>,
    /// Their summary.
    pub summary: Summary,
}

/// The sets, the approaches and how to run them.
pub struct Suite {
    /// The scenario sets.
    pub sets: Vec<SuiteSet>,
    /// The approaches.
    pub approaches: Vec<Approach>,
    /// The noise settings to run (the thesis ran both).
    pub noise: Vec<bool>,
    /// Seed of the noise (scenario i uses a stream derived from it).
    pub seed: u64,
    /// Episode limit in steps.
    pub max_steps: u32,
    /// The simulated robot's options in every footstep3d evaluation (physics, randomisation,
    /// IMU); the defaults unless set.
    pub footstep3d: Footstep3dOptions,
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

/// A controller passed through, telling how many of the episodes have ended: every call sees
/// one percept per episode still running.
struct Counting<'a> {
    inner: &'a mut dyn Controller,
    progress: &'a mut dyn FnMut(usize),
    before: usize,
    episodes: usize,
}

impl Controller for Counting<'_> {
    fn act(&mut self, percepts: &[Percept<'_>], actions: &mut [f32]) {
        (self.progress)(self.before + self.episodes.saturating_sub(percepts.len()));
        self.inner.act(percepts, actions);
    }
}

/// A suite that cannot run.
#[derive(Debug, thiserror::Error)]
pub enum SuiteError {
    /// Episodes of no step.
    #[error("max_steps 0: an episode needs at least one step")]
    NoSteps,
    /// No approach to evaluate.
    #[error("nothing to evaluate: no approach")]
    NoApproach,
    /// An approach for which no set fits what it observes.
    #[error("{label}: {}, but no scenario set {}", if *.observes { "observes obstacles" } else { "does not observe obstacles" }, if *.observes { "has them" } else { "is without them" })]
    NoSet {
        /// The approach.
        label: String,
        /// Whether it observes obstacles.
        observes: bool,
    },
    /// A scenario index past the end of a set.
    #[error("no scenario {index}: {} has {len} scenarios (0 to {})", path.display(), len.saturating_sub(1))]
    NoScenario {
        /// The index asked for.
        index: usize,
        /// The set.
        path: PathBuf,
        /// Its size.
        len: usize,
    },
}

impl Suite {
    /// A suite, checked: episodes have a step, there is an approach, and each has a set to
    /// run.
    pub fn new(
        sets: Vec<SuiteSet>,
        approaches: Vec<Approach>,
        noise: Vec<bool>,
        seed: u64,
        max_steps: u32,
    ) -> Result<Suite, SuiteError> {
        if max_steps == 0 {
            return Err(SuiteError::NoSteps);
        }
        if approaches.is_empty() {
            return Err(SuiteError::NoApproach);
        }
        if let Some(a) = approaches
            .iter()
            .find(|a| !sets.iter().any(|s| a.applies_to(s)))
        {
            return Err(SuiteError::NoSet {
                label: a.label.clone(),
                observes: a.obstacles == Some(true),
            });
        }
        Ok(Suite {
            sets,
            approaches,
            noise,
            seed,
            max_steps,
            footstep3d: Footstep3dOptions::default(),
        })
    }

    /// A sentence for the report naming the footstep3d options, if they are not the defaults.
    pub fn options_note(&self) -> String {
        if self.footstep3d == Footstep3dOptions::default() {
            return String::new();
        }
        let options = serde_json::to_string(&self.footstep3d).expect("options serialise");
        format!("Every footstep3d episode runs with these options: `{options}`.\n\n")
    }

    /// Checks that every set has a scenario `index` (to trace it).
    pub fn check_scenario(&self, index: usize) -> Result<(), SuiteError> {
        match self.sets.iter().find(|s| index >= s.set.scenarios.len()) {
            Some(s) => Err(SuiteError::NoScenario {
                index,
                path: s.path.clone(),
                len: s.set.scenarios.len(),
            }),
            None => Ok(()),
        }
    }

    /// The environments the approaches run in (footstep2d if none names one), in order of
    /// appearance after `first`: where a baseline that runs "everywhere" goes.
    pub fn envs_of(approaches: &[Approach], first: &[EnvName]) -> Vec<EnvName> {
        let mut envs = first.to_vec();
        for e in approaches.iter().flat_map(|a| a.envs.iter()) {
            if !envs.contains(e) {
                envs.push(*e);
            }
        }
        if envs.is_empty() {
            envs.push(EnvName::Footstep2d);
        }
        envs
    }

    /// The environment an approach runs a set in.
    fn env(&self, approach: &Approach, set: &SuiteSet, env: EnvName, noise: bool) -> EnvConfig {
        let mut config = EnvConfig::new(env, approach.obstacles.unwrap_or(set.obstacles), noise)
            .with_max_steps(self.max_steps);
        config.route = approach.route;
        config.shield = approach.shield;
        if env == EnvName::Footstep3d {
            let mut options = self.footstep3d;
            options.imu.observe |= approach.imu;
            config.footstep3d = Some(options);
        }
        config
    }

    /// Every (approach, set, environment, noise) to run, in report order.
    pub fn jobs(&self) -> Vec<(usize, usize, EnvName, bool)> {
        let mut jobs = Vec::new();
        for (s, set) in self.sets.iter().enumerate() {
            for &noise in &self.noise {
                for (a, approach) in self.approaches.iter().enumerate() {
                    if approach.applies_to(set) {
                        jobs.extend(approach.envs.iter().map(|&env| (a, s, env, noise)));
                    }
                }
            }
        }
        jobs
    }

    /// The episodes all jobs run.
    pub fn episodes(&self) -> usize {
        self.jobs()
            .iter()
            .map(|j| self.sets[j.1].set.scenarios.len())
            .sum()
    }

    /// Runs every job. `started` hears of each job as it starts (its description), `done` how
    /// many episodes of the whole suite have ended.
    pub fn run(
        &mut self,
        started: &mut dyn FnMut(&str),
        done: &mut dyn FnMut(usize),
    ) -> Result<Vec<Evaluation>, EnvError> {
        let mut evaluations = Vec::new();
        let mut finished = 0;
        for (a, s, env, noise) in self.jobs() {
            let set = &self.sets[s];
            let config = self.env(&self.approaches[a], set, env, noise);
            let approach = &mut self.approaches[a];
            started(&format!(
                "{} on {}{} in {env}",
                approach.label,
                set.name,
                if noise { " (noise)" } else { "" }
            ));
            let mut controller = (approach.controller)(&config);
            let n = set.set.scenarios.len();
            let mut counting = Counting {
                inner: controller.as_mut(),
                progress: &mut *done,
                before: finished,
                episodes: n,
            };
            let results =
                run_set(&config, &set.set.scenarios, self.seed, &mut counting).map_err(|e| {
                    EnvError::Config(format!("{} on {}: {e}", approach.label, set.path.display()))
                })?;
            finished += n;
            done(finished);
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
        Ok(evaluations)
    }

    /// Scenario `index` of set `set` as evaluation `e` ran it, step by step.
    pub fn trace(&mut self, e: &Evaluation, index: usize) -> Result<Trace, EnvError> {
        let set = &self.sets[e.set];
        let config = self.env(&self.approaches[e.approach], set, e.env, e.noise);
        let mut controller = (self.approaches[e.approach].controller)(&config);
        trace_in(&config, &set.set, index, self.seed, controller.as_mut())
    }

    /// Scenario `index` of set `set` as evaluation `e` ran it, filmed every `frame_interval`
    /// seconds (footstep3d evaluations only; see [`super::film::film_episode`]).
    pub fn film(
        &mut self,
        e: &Evaluation,
        index: usize,
        frame_interval: f64,
    ) -> Result<Film, EnvError> {
        let set = &self.sets[e.set];
        let config = self.env(&self.approaches[e.approach], set, e.env, e.noise);
        let mut controller = (self.approaches[e.approach].controller)(&config);
        let controller = controller.as_mut();
        film_episode(
            &config,
            &set.set,
            index,
            self.seed,
            controller,
            frame_interval,
        )
    }

    /// The result tables, one section per set and one table per noise setting (the layout of
    /// Tables 6.1/6.2 with the thesis' figures), and `summary.json`'s text.
    pub fn tables(&self, evaluations: &[Evaluation]) -> (String, String) {
        let mut text = String::new();
        let mut records = Vec::new();
        for (s, set) in self.sets.iter().enumerate() {
            text += &format!(
                "## {} obstacles: {} ({} scenarios, Table 6.{})\n\n",
                if set.obstacles { "With" } else { "Without" },
                set.path.display(),
                set.set.scenarios.len(),
                if set.obstacles { 2 } else { 1 }
            );
            for &noise in &self.noise {
                let mut rows: Vec<Row> = Vec::new();
                for e in evaluations
                    .iter()
                    .filter(|e| e.set == s && e.noise == noise)
                {
                    let approach = &self.approaches[e.approach];
                    let env = e.env.as_str();
                    rows.push(Row::measured(
                        &approach.label,
                        env,
                        &e.summary,
                        approach.baseline,
                    ));
                    records.push(SummaryRecord {
                        approach: &approach.label,
                        env,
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
        let json = serde_json::to_string_pretty(&records).expect("summaries always serialise");
        (text, json)
    }

    /// `episodes.csv`: one row per episode of every evaluation: the approach, environment, set
    /// and noise, then [`EPISODE_COLUMNS`].
    pub fn episodes_csv(&self, evaluations: &[Evaluation]) -> Vec<u8> {
        let mut writer = csv::Writer::from_writer(Vec::new());
        let header = ["approach", "env", "scenarios", "obstacles", "noise"];
        writer
            .write_record(header.iter().chain(&EPISODE_COLUMNS))
            .expect("writing to memory");
        for e in evaluations {
            let set = &self.sets[e.set];
            for r in &e.results {
                let run = [
                    self.approaches[e.approach].label.clone(),
                    e.env.as_str().into(),
                    set.path.display().to_string(),
                    set.obstacles.to_string(),
                    e.noise.to_string(),
                ];
                let episode = episode_row(r, &set.set.scenarios[r.scenario]);
                writer
                    .write_record(run.iter().chain(&episode))
                    .expect("writing to memory");
            }
        }
        writer.into_inner().expect("writing to memory")
    }
}

/// The training run a policy directory belongs to, if its logs are there: the path given or
/// the policy directory's parent.
pub fn run_dir_of(given: &Path, policy: &Path) -> Option<PathBuf> {
    [given, policy.parent().unwrap_or(policy)]
        .into_iter()
        .find(|d| d.join("progress.csv").is_file())
        .map(Path::to_path_buf)
}
