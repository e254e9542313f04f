//! Staged training recipes: a training file made of `[[stage]]` tables trains its stages one
//! after the other, each from the previous stage's policy, in one run directory — e.g. the 3D
//! recipe (`configs/footstep3d-recipe.toml`): a 2D pre-training, a 3D fine-tune, and a last
//! 3D stage under domain randomisation.
//!
//! Each stage is a training file of its own (rl-zoo keys over its environment's tuned
//! defaults, and an `[env]` table) with four keys more: `name` (required), `start` (`"final"`,
//! the default, or `"best"`: which policy of the previous stage it starts from), `init_from`
//! (a policy directory to start from instead) and `average = { from, every }` (optional: the
//! stage's `final/` is then the mean of its policies every `every` steps from `from` on,
//! [`crate::averaging`]). The run directory holds the resolved recipe as `config.toml` and one ordinary run directory per stage
//! (`stage-<k>-<name>/`); when the last stage ends, its `final/` and `best/` are copied to the
//! run's own, so commands given the run directory find the recipe's policy. A stopped recipe
//! resumes where it stopped: finished stages are kept, the current one continues from its
//! checkpoint ([`StagedRun::next`]).

use crate::averaging::Averaging;
use crate::config::PpoConfig;
use crate::defaults::{self, EnvChoice};
use crate::run_dir::RunDir;
use crate::saved::META_FILE;
use crate::setup::{self, NewRun, SetupError};
use crate::trainer::Trainer;
use env::{AnyEnv, EnvConfig, EnvName};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The key of a recipe's stage tables.
pub const STAGE_KEY: &str = "stage";

/// Which policy of the previous stage a stage starts from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StageStart {
    /// The policy at the end of the previous stage.
    #[default]
    Final,
    /// The previous stage's best evaluated policy (its final one if it has none).
    Best,
}

/// One stage of a recipe, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Stage {
    /// Its name, part of its directory's (letters, digits, `-` and `_`).
    pub name: String,
    /// Which policy of the previous stage it starts from.
    pub start: StageStart,
    /// A policy to start from instead of the previous stage's (the first stage: instead of
    /// fresh weights).
    pub init_from: Option<PathBuf>,
    /// Its hyperparameters.
    pub config: PpoConfig,
    /// Its environment.
    pub env: EnvConfig,
    /// If set, the stage's `final/` is the mean of its late policies ([`Averaging`]).
    pub average: Option<Averaging>,
}

/// A staged training recipe.
#[derive(Clone, Debug, PartialEq)]
pub struct Recipe {
    /// The stages, in training order (at least one).
    pub stages: Vec<Stage>,
}

impl Recipe {
    /// Whether a training file is a recipe (has `[[stage]]` tables).
    pub fn is_recipe(table: &toml::Table) -> bool {
        table.contains_key(STAGE_KEY)
    }

    /// The staged recipe `cli train` runs for an environment given no training file and no
    /// starting policy, if it has one: footstep3d, and either environment with obstacles.
    pub fn embedded(choice: EnvChoice) -> Option<&'static str> {
        match (choice.name, choice.obstacles) {
            (Some(EnvName::Footstep3d), false) => {
                Some(include_str!("../configs/footstep3d-recipe.toml"))
            }
            (Some(EnvName::Footstep3d), true) => {
                Some(include_str!("../configs/footstep3d-obstacles-recipe.toml"))
            }
            (None | Some(EnvName::Footstep2d), true) => {
                Some(include_str!("../configs/footstep2d-obstacles-recipe.toml"))
            }
            _ => None,
        }
    }

    /// Resolves a recipe's table: every stage over its environment's tuned defaults, with
    /// `choice`'s obstacles and noise (not its environment name: each stage names its own).
    /// Errors name `origin` (the file), the stage and the key.
    pub fn from_table(
        mut table: toml::Table,
        choice: EnvChoice,
        origin: &str,
    ) -> Result<Recipe, String> {
        let stages = table.remove(STAGE_KEY);
        if let Some(key) = table.keys().next() {
            return Err(format!(
                "{origin}: `{key}`: a recipe holds only [[stage]] tables, each a training file of its own"
            ));
        }
        let Some(toml::Value::Array(values)) =
            stages.filter(|s| s.as_array().is_some_and(|a| !a.is_empty()))
        else {
            return Err(format!(
                "{origin}: `stage` must be a non-empty array of tables ([[stage]])"
            ));
        };
        let choice = EnvChoice {
            name: None,
            ..choice
        };
        let mut stages: Vec<Stage> = Vec::with_capacity(values.len());
        for (i, value) in values.into_iter().enumerate() {
            let at = format!("{origin}: stage {}", i + 1);
            let toml::Value::Table(mut t) = value else {
                return Err(format!("{at}: must be a table ([[stage]])"));
            };
            let name = match t.remove("name") {
                Some(toml::Value::String(n)) if valid_name(&n) => n,
                _ => {
                    return Err(format!(
                        "{at}: `name` is required: a string of letters, digits, - and _"
                    ));
                }
            };
            if stages.iter().any(|s| s.name == name) {
                return Err(format!(
                    "{at}: the name `{name}` is taken by an earlier stage"
                ));
            }
            let at = format!("{at} ({name})");
            let start = match t.remove("start") {
                None => StageStart::Final,
                Some(v) => v
                    .try_into()
                    .map_err(|_| format!("{at}: `start` must be \"final\" or \"best\""))?,
            };
            let init_from = match t.remove("init_from") {
                None => None,
                Some(toml::Value::String(p)) => Some(PathBuf::from(p)),
                Some(_) => return Err(format!("{at}: `init_from` must be a path (a string)")),
            };
            let average: Option<Averaging> = match t.remove("average") {
                None => None,
                Some(v) => Some(v.try_into().map_err(|e| {
                    format!(
                        "{at}: `average` must be a table {{ from = <steps>, every = <steps> }}: {e}"
                    )
                })?),
            };
            let (config, env) = defaults::resolve_table(choice, t, &at)?;
            config
                .validate()
                .map_err(|e| format!("{at}: invalid hyperparameter {e}"))?;
            if let Some(average) = &average {
                average
                    .validate(config.n_timesteps)
                    .map_err(|e| format!("{at}: {e}"))?;
            }
            stages.push(Stage {
                name,
                start,
                init_from,
                config,
                env,
                average,
            });
        }
        Ok(Recipe { stages })
    }

    /// The resolved recipe as TOML, as recorded in a run directory's `config.toml`;
    /// [`Recipe::from_table`] reads it back to the same recipe.
    pub fn to_toml(&self) -> String {
        let stages = self
            .stages
            .iter()
            .map(|s| {
                let text = defaults::to_toml(&s.config, Some(&s.env));
                let mut table: toml::Table =
                    toml::from_str(&text).expect("a resolved configuration is valid TOML");
                table.insert("name".into(), s.name.clone().into());
                let start = toml::Value::try_from(s.start).expect("a start serialises");
                table.insert("start".into(), start);
                if let Some(p) = &s.init_from {
                    table.insert("init_from".into(), p.display().to_string().into());
                }
                if let Some(average) = &s.average {
                    let value = toml::Value::try_from(average).expect("a schedule serialises");
                    table.insert("average".into(), value);
                }
                toml::Value::Table(table)
            })
            .collect();
        let mut root = toml::Table::new();
        root.insert(STAGE_KEY.into(), toml::Value::Array(stages));
        toml::to_string(&root).expect("a recipe serialises")
    }

    /// The environment steps of all stages.
    pub fn total_timesteps(&self) -> u64 {
        self.stages.iter().map(|s| s.config.n_timesteps).sum()
    }
}

/// The recipe a new run asks for: a training file with `[[stage]]` tables, or, given neither
/// a file nor a starting policy, the environment's embedded recipe ([`Recipe::embedded`]);
/// `init_from` becomes the first stage's. `None`: one ordinary training.
fn requested(
    choice: EnvChoice,
    file: Option<&Path>,
    init_from: Option<&Path>,
) -> Result<Option<Recipe>, String> {
    let (table, origin) = match (file, init_from) {
        (Some(path), _) => (defaults::read_table(path)?, path.display().to_string()),
        (None, None) => match Recipe::embedded(choice) {
            Some(text) => (
                toml::from_str(text).expect("the embedded recipe is valid TOML"),
                "the embedded recipe".to_string(),
            ),
            None => return Ok(None),
        },
        (None, Some(_)) => return Ok(None),
    };
    if !Recipe::is_recipe(&table) {
        return Ok(None);
    }
    let mut recipe = Recipe::from_table(table, choice, &origin)?;
    if let Some(path) = init_from {
        recipe.stages[0].init_from = Some(path.to_path_buf());
    }
    Ok(Some(recipe))
}

fn valid_name(name: &str) -> bool {
    !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}

/// What to do next in a staged run.
#[derive(Clone, Debug, PartialEq)]
pub enum Next {
    /// Start stage `index` in `dir`, from `init_from` (fresh weights if `None`).
    Start {
        /// The stage's index in the recipe.
        index: usize,
        /// Its run directory (not created yet).
        dir: RunDir,
        /// The policy it starts from.
        init_from: Option<PathBuf>,
    },
    /// Continue stage `index` from the checkpoint in `dir`.
    Resume {
        /// The stage's index in the recipe.
        index: usize,
        /// Its run directory.
        dir: RunDir,
    },
    /// Every stage has finished.
    Done,
}

/// A stage set up to train by [`StagedRun::run`].
pub struct StageRun {
    /// The stage's index in the recipe.
    pub index: usize,
    /// Its trainer, fresh from the starting policy or resumed.
    pub trainer: Trainer<AnyEnv>,
    /// Its environment.
    pub env: EnvConfig,
    /// Its run directory.
    pub dir: RunDir,
    /// Whether its `final/` is the mean of its late policies.
    pub average: Option<Averaging>,
    /// [`Started::note`](crate::setup::Started::note) of a
    /// stage just started.
    pub note: Option<String>,
}

/// A recipe's run directory.
#[derive(Clone, Debug, PartialEq)]
pub struct StagedRun {
    /// The run directory.
    pub dir: RunDir,
    /// The recipe it trains.
    pub recipe: Recipe,
}

impl StagedRun {
    /// Creates the run directory at `root` with the recipe recorded in its `config.toml`.
    pub fn create(root: &Path, recipe: Recipe) -> Result<Self, SetupError> {
        let dir = RunDir::new(root);
        if dir.root.exists() {
            return Err(SetupError::Exists(dir.root));
        }
        let io = |path: PathBuf| move |source| SetupError::Io { path, source };
        std::fs::create_dir_all(&dir.root).map_err(io(dir.root.clone()))?;
        env::files::write_atomic(&dir.config(), recipe.to_toml().as_bytes())
            .map_err(io(dir.config()))?;
        Ok(StagedRun { dir, recipe })
    }

    /// The staged run a new run asks for ([`Recipe::embedded`], or a training file with
    /// `[[stage]]` tables), created in `run.out` or `runs/<last stage's environment>_<k>`;
    /// `None`: one ordinary training. Refuses `run.steps` and `run.envs`: the stages set their
    /// own.
    pub fn for_new_run(run: &NewRun) -> Result<Option<Self>, SetupError> {
        let recipe =
            requested(run.env, run.config_file, run.init_from).map_err(SetupError::Config)?;
        let Some(recipe) = recipe else {
            return Ok(None);
        };
        if run.steps.is_some() || run.envs.is_some() {
            return Err(SetupError::Config(
                "a staged recipe's stages set their own n_timesteps and n_envs: leave out the steps and envs overrides (--steps, --envs)".into(),
            ));
        }
        let root = match run.out {
            Some(out) => out.to_path_buf(),
            None => RunDir::first_free(&recipe.stages[recipe.stages.len() - 1].env.slug()).root,
        };
        Self::create(&root, recipe).map(Some)
    }

    /// The staged run in `root`, or `None` if `root` holds no `config.toml` or one that is
    /// not a recipe.
    pub fn open(root: &Path) -> Result<Option<Self>, SetupError> {
        let dir = RunDir::new(root);
        let path = dir.config();
        if !path.is_file() {
            return Ok(None);
        }
        let table = defaults::read_table(&path).map_err(SetupError::Config)?;
        if !Recipe::is_recipe(&table) {
            return Ok(None);
        }
        let recipe = Recipe::from_table(table, EnvChoice::default(), &path.display().to_string())
            .map_err(SetupError::Config)?;
        Ok(Some(StagedRun { dir, recipe }))
    }

    /// The run directory of stage `index`: `stage-<index + 1>-<name>/`.
    pub fn stage_dir(&self, index: usize) -> RunDir {
        let name = &self.recipe.stages[index].name;
        RunDir::new(self.dir.root.join(format!("stage-{}-{name}", index + 1)))
    }

    /// The first stage that has not finished (no `final/` policy): resumed if it has a
    /// checkpoint, else started (a directory it left without a checkpoint, in its first
    /// seconds, is removed: nothing in it can be resumed).
    pub fn next(&self) -> Result<Next, SetupError> {
        for (index, stage) in self.recipe.stages.iter().enumerate() {
            let dir = self.stage_dir(index);
            if holds_policy(&dir.final_policy()) {
                continue;
            }
            if holds_policy(&dir.checkpoint()) {
                return Ok(Next::Resume { index, dir });
            }
            if dir.root.exists() {
                std::fs::remove_dir_all(&dir.root).map_err(|source| SetupError::Io {
                    path: dir.root.clone(),
                    source,
                })?;
            }
            let init_from = match (&stage.init_from, index) {
                (Some(path), _) => Some(path.clone()),
                (None, 0) => None,
                (None, _) => {
                    let previous = self.stage_dir(index - 1);
                    let best = previous.best();
                    Some(match stage.start {
                        StageStart::Best if holds_policy(&best) => best,
                        _ => previous.final_policy(),
                    })
                }
            };
            return Ok(Next::Start {
                index,
                dir,
                init_from,
            });
        }
        Ok(Next::Done)
    }

    /// Trains every stage that has not finished: sets each up ([`StagedRun::next`]: started
    /// from its predecessor's policy with `seed`, or resumed from its checkpoint) and hands it
    /// to `train`, which says whether it finished. Stops at the first that did not (`None`);
    /// when all have, returns the recipe's policy ([`StagedRun::finish`]).
    pub fn run<E: From<SetupError>>(
        &self,
        seed: u64,
        mut train: impl FnMut(StageRun) -> Result<bool, E>,
    ) -> Result<Option<PathBuf>, E> {
        loop {
            let stage = match self.next()? {
                Next::Done => return Ok(Some(self.finish()?)),
                Next::Start {
                    index,
                    dir,
                    init_from,
                } => {
                    let stage = &self.recipe.stages[index];
                    let run = NewRun {
                        seed,
                        out: Some(&dir.root),
                        init_from: init_from.as_deref(),
                        ..NewRun::default()
                    };
                    let started = setup::start_resolved(stage.config.clone(), stage.env, &run)?;
                    StageRun {
                        index,
                        note: started.note(),
                        trainer: started.trainer,
                        env: started.env,
                        dir: started.dir,
                        average: stage.average,
                    }
                }
                Next::Resume { index, dir } => {
                    let (trainer, env) = setup::resume(&dir)?;
                    StageRun {
                        index,
                        trainer,
                        env,
                        dir,
                        average: self.recipe.stages[index].average,
                        note: None,
                    }
                }
            };
            if !train(stage)? {
                return Ok(None);
            }
        }
    }

    /// A line introducing a stage: its number, name and environment.
    pub fn banner(&self, stage: &StageRun) -> String {
        let n = self.recipe.stages.len();
        let name = &self.recipe.stages[stage.index].name;
        let k = stage.index + 1;
        format!("stage {k}/{n} ({name}): {}", stage.env.describe())
    }

    /// Copies the last stage's `final/` and `best/` policies into the run directory's own;
    /// returns the run's `final/`.
    pub fn finish(&self) -> Result<PathBuf, SetupError> {
        let last = self.stage_dir(self.recipe.stages.len() - 1);
        for (from, to) in [
            (last.final_policy(), self.dir.final_policy()),
            (last.best(), self.dir.best()),
        ] {
            if holds_policy(&from) {
                copy_flat_dir(&from, &to).map_err(|source| SetupError::Io { path: to, source })?;
            }
        }
        Ok(self.dir.final_policy())
    }
}

fn holds_policy(dir: &Path) -> bool {
    dir.join(META_FILE).is_file()
}

/// Copies the files of `from` (a policy directory has no subdirectories) into `to`, each
/// written atomically, the metadata file last so that a reader never sees half a policy.
fn copy_flat_dir(from: &Path, to: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(to)?;
    let mut files: Vec<PathBuf> = std::fs::read_dir(from)?
        .map(|e| e.map(|e| e.path()))
        .collect::<Result<_, _>>()?;
    files.sort_by_key(|p| p.file_name().is_some_and(|n| n == META_FILE));
    for file in files.iter().filter(|p| p.is_file()) {
        let name = file.file_name().expect("a file has a name");
        env::files::write_atomic(&to.join(name), &std::fs::read(file)?)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recipe(text: &str) -> Result<Recipe, String> {
        Recipe::from_table(
            toml::from_str(text).unwrap(),
            EnvChoice::default(),
            "r.toml",
        )
    }

    const TWO: &str = r#"
[[stage]]
name = "plain"
n_timesteps = 4096
[stage.env]
name = "footstep2d"

[[stage]]
name = "noisy"
start = "best"
gamma = 0.9
n_timesteps = 2048
[stage.env]
name = "footstep2d"
noise = true
"#;

    #[test]
    fn stages_resolve_over_their_environments_defaults_and_round_trip() {
        let r = recipe(TWO).unwrap();
        assert_eq!(r.stages.len(), 2);
        let plain = defaults::tuned(&EnvConfig::new(EnvName::Footstep2d, false, false));
        assert_eq!(r.stages[0].config.gamma, plain.gamma);
        assert_eq!(r.stages[1].config.gamma, 0.9);
        assert!(!r.stages[0].env.noise && r.stages[1].env.noise);
        assert_eq!(r.stages[1].start, StageStart::Best);
        assert_eq!(r.total_timesteps(), 6144);
        let back = recipe(&r.to_toml()).unwrap();
        assert_eq!(back, r);
        // A stage's averaging schedule is recorded with it.
        let averaging = TWO.replace(
            "gamma = 0.9\n",
            "gamma = 0.9\naverage = { from = 1024, every = 512 }\n",
        );
        let r = recipe(&averaging).unwrap();
        let schedule = Averaging {
            from: 1024,
            every: 512,
        };
        assert_eq!(
            (r.stages[0].average, r.stages[1].average),
            (None, Some(schedule))
        );
        assert_eq!(recipe(&r.to_toml()).unwrap(), r);
        let embedded = Recipe::embedded(EnvChoice {
            name: Some(EnvName::Footstep3d),
            ..EnvChoice::default()
        })
        .unwrap();
        let r = recipe(embedded).unwrap();
        assert_eq!(r.stages.last().unwrap().env.name, EnvName::Footstep3d);
        // With obstacles, both environments' recipes observe the route in every stage.
        for name in [None, Some(EnvName::Footstep2d), Some(EnvName::Footstep3d)] {
            let choice = EnvChoice {
                name,
                obstacles: true,
                ..EnvChoice::default()
            };
            let r = Recipe::from_table(
                toml::from_str(Recipe::embedded(choice).unwrap()).unwrap(),
                choice,
                "embedded",
            )
            .unwrap();
            let last = r.stages.last().unwrap();
            assert_eq!(last.env.name, name.unwrap_or_default(), "{name:?}");
            assert!(
                r.stages
                    .iter()
                    .all(|s| s.env.obstacles && s.env.route.is_some())
            );
        }
    }

    #[test]
    fn bad_recipes_are_refused_with_the_stage_and_key() {
        let cases = [
            (
                "gamma = 0.9\n[[stage]]\nname = \"a\"",
                "`gamma`: a recipe holds only",
            ),
            ("stage = []", "non-empty array"),
            ("[[stage]]\nn_steps = 64", "stage 1: `name` is required"),
            ("[[stage]]\nname = \"a b\"", "stage 1: `name` is required"),
            (
                "[[stage]]\nname = \"a\"\n[[stage]]\nname = \"a\"",
                "stage 2: the name `a`",
            ),
            (
                "[[stage]]\nname = \"a\"\nstart = \"first\"",
                "stage 1 (a): `start`",
            ),
            (
                "[[stage]]\nname = \"a\"\ngama = 0.9",
                "stage 1 (a): unknown field `gama`",
            ),
            (
                "[[stage]]\nname = \"a\"\nbatch_size = 0",
                "stage 1 (a): invalid hyperparameter",
            ),
            (
                "[[stage]]\nname = \"a\"\nn_timesteps = 100\naverage = { from = 100, every = 10 }",
                "stage 1 (a): `average.from` = 100 must be below the stage's n_timesteps (100)",
            ),
            (
                "[[stage]]\nname = \"a\"\naverage = { from = 0, every = 0 }",
                "stage 1 (a): `average.every` must be",
            ),
            (
                "[[stage]]\nname = \"a\"\naverage = { form = 0, every = 1 }",
                "stage 1 (a): `average` must be a table { from = <steps>, every = <steps> }",
            ),
        ];
        for (text, expected) in cases {
            let e = recipe(text).unwrap_err();
            assert!(
                e.starts_with("r.toml: ") && e.contains(expected),
                "{text:?}: {e}"
            );
        }
    }

    #[test]
    fn the_next_stage_follows_what_the_run_directory_holds() {
        let tmp = tempfile::tempdir().unwrap();
        let root = tmp.path().join("run");
        let run = StagedRun::create(&root, recipe(TWO).unwrap()).unwrap();
        assert_eq!(StagedRun::open(&root).unwrap().unwrap(), run);
        assert!(matches!(
            StagedRun::create(&root, recipe(TWO).unwrap()),
            Err(SetupError::Exists(_))
        ));
        let put = |dir: PathBuf| {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join(META_FILE), "{}").unwrap();
        };
        let (first, second) = (run.stage_dir(0), run.stage_dir(1));
        assert!(first.root.ends_with("stage-1-plain"));
        let start = |index, dir: &RunDir, init_from| Next::Start {
            index,
            dir: dir.clone(),
            init_from,
        };
        assert_eq!(run.next().unwrap(), start(0, &first, None));
        // Started but never checkpointed: removed and started again.
        std::fs::create_dir_all(&first.root).unwrap();
        std::fs::write(first.progress(), "x").unwrap();
        assert_eq!(run.next().unwrap(), start(0, &first, None));
        assert!(!first.root.exists());
        put(first.checkpoint());
        let resume = Next::Resume {
            index: 0,
            dir: first.clone(),
        };
        assert_eq!(run.next().unwrap(), resume);
        // Stage 2 starts from stage 1's best, or its final without one.
        put(first.final_policy());
        assert_eq!(
            run.next().unwrap(),
            start(1, &second, Some(first.final_policy()))
        );
        put(first.best());
        assert_eq!(run.next().unwrap(), start(1, &second, Some(first.best())));
        put(second.final_policy());
        std::fs::write(second.final_policy().join("policy.bpk"), "w").unwrap();
        assert_eq!(run.next().unwrap(), Next::Done);
        assert_eq!(run.finish().unwrap(), run.dir.final_policy());
        assert_eq!(
            std::fs::read(run.dir.final_policy().join("policy.bpk")).unwrap(),
            b"w"
        );
        assert!(!run.dir.best().exists(), "stage 2 has no best/ to copy");
    }
}
