//! Scenario sets: the fixed list of episodes an evaluation runs, as a JSON file (spec §8).
//!
//! The format, version 1:
//!
//! ```json
//! {
//!   "format": "footstep-rl scenarios",
//!   "version": 1,
//!   "generator": { "seed": 42, "obstacles": true },
//!   "scenarios": [
//!     {
//!       "goal": { "x": 0.8, "y": -0.3, "theta": 1.2 },
//!       "obstacles": [ { "x": 0.4, "y": 0.5, "radius": 0.2 } ],
//!       "ball": { "x": 0.87, "y": -0.11, "radius": 0.07 }
//!     }
//!   ]
//! }
//! ```
//!
//! Lengths in metres, angles in radians. The robot starts at the origin facing +x. `obstacles`
//! (robot obstacles) and `ball` may be left out; `generator` records how a generated set was
//! made and is optional. Unknown fields are errors, so a misspelt key never goes unnoticed.
//! Scenario `i` of a generated set depends only on the seed and `i`, so a short set is a prefix
//! of a longer one with the same seed.

use super::scenario::{Scenario, ScenarioProblem};
use crate::seeding::rng_for;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use thiserror::Error;

/// The value of the `format` field.
pub const FORMAT: &str = "footstep-rl scenarios";
/// The format version this code reads and writes.
pub const VERSION: u32 = 1;

/// How a generated set was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Generator {
    /// The seed of the set.
    pub seed: u64,
    /// Whether the scenarios have obstacles.
    pub obstacles: bool,
}

/// The most scenarios a set may hold (every evaluation runs them all at once).
pub const MAX_SCENARIOS: usize = 100_000;

/// A list of scenarios, as stored in a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSet {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`].
    pub version: u32,
    /// How the set was generated, if it was.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub generator: Option<Generator>,
    /// The scenarios, in evaluation order.
    pub scenarios: Vec<Scenario>,
}

/// A scenario file that cannot be used, with where and why.
#[derive(Debug, Error)]
pub enum ScenarioSetError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The system's error.
        source: std::io::Error,
    },
    /// The file is not valid JSON, or not of the expected shape.
    #[error("{path}: {at}{message}")]
    Malformed {
        /// The file.
        path: PathBuf,
        /// Where: `scenario 3, field obstacles[1].radius: ` or `line 4, column 7: `.
        at: String,
        /// What is wrong.
        message: String,
    },
    /// A scenario is well-formed but cannot be run.
    #[error("{path}: scenario {index}, field {}: {}", problem.field, problem.message)]
    Impossible {
        /// The file.
        path: PathBuf,
        /// The scenario's index (from 0).
        index: usize,
        /// The problem.
        problem: ScenarioProblem,
    },
}

impl ScenarioSet {
    /// Whether any scenario has obstacles or a ball (a set for Table 6.2, not 6.1).
    pub fn has_obstacles(&self) -> bool {
        self.scenarios
            .iter()
            .any(|s| s.ball.is_some() || !s.obstacles.is_empty())
    }

    /// The seed of the default evaluation set (`cli scenarios`' default; the thesis' year).
    pub const EVALUATION_SEED: u64 = 2022;

    /// `n` scenarios from `seed`; scenario `i` is sampled from stream `i` of the seed.
    pub fn generate(n: usize, seed: u64, obstacles: bool) -> Self {
        ScenarioSet {
            format: FORMAT.into(),
            version: VERSION,
            generator: Some(Generator { seed, obstacles }),
            scenarios: (0..n)
                .map(|i| Scenario::sample(&mut rng_for(seed, i as u64), obstacles))
                .collect(),
        }
    }

    /// Reads and checks a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioSetError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioSetError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks the text of a scenario file; `path` is only used in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, ScenarioSetError> {
        let malformed = |at: String, message: String| ScenarioSetError::Malformed {
            path: path.to_path_buf(),
            at,
            message,
        };
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| {
            // serde_json's message ends with the position, which `at` already gives.
            let message = e.to_string();
            let suffix = format!(" at line {} column {}", e.line(), e.column());
            malformed(
                format!("line {}, column {}: ", e.line(), e.column()),
                message
                    .strip_suffix(&suffix)
                    .unwrap_or(&message)
                    .to_string(),
            )
        })?;
        let serde_json::Value::Object(mut top) = value else {
            return Err(malformed(
                String::new(),
                "expected a JSON object with a \"scenarios\" list".into(),
            ));
        };
        // Scenarios one by one, so that an error can name the scenario and the field.
        let scenarios_value = top.remove("scenarios").unwrap_or(serde_json::Value::Null);
        let serde_json::Value::Array(items) = scenarios_value else {
            return Err(malformed(
                String::new(),
                "missing or malformed field \"scenarios\": expected a list".into(),
            ));
        };
        top.insert("scenarios".into(), serde_json::Value::Array(Vec::new()));
        let mut set: ScenarioSet = serde_path_to_error::deserialize(serde_json::Value::Object(top))
            .map_err(|e| malformed(field_at(e.path()), e.inner().to_string()))?;
        if set.format != FORMAT {
            return Err(malformed(
                "field format: ".into(),
                format!("{:?} is not {FORMAT:?}", set.format),
            ));
        }
        if set.version != VERSION {
            return Err(malformed(
                "field version: ".into(),
                format!(
                    "version {} is not supported (this program reads version {VERSION})",
                    set.version
                ),
            ));
        }
        if items.is_empty() {
            return Err(malformed(
                "field scenarios: ".into(),
                "the set has no scenarios (an evaluation needs at least one)".into(),
            ));
        }
        if items.len() > MAX_SCENARIOS {
            return Err(malformed(
                "field scenarios: ".into(),
                format!(
                    "{} scenarios; a set holds at most {MAX_SCENARIOS}",
                    items.len()
                ),
            ));
        }
        for (index, item) in items.into_iter().enumerate() {
            let mut scenario: Scenario = serde_path_to_error::deserialize(item).map_err(|e| {
                malformed(
                    format!("scenario {index}, {}", field_at(e.path())),
                    e.inner().to_string(),
                )
            })?;
            scenario.goal = scenario.goal.wrapped();
            scenario
                .check()
                .map_err(|problem| ScenarioSetError::Impossible {
                    path: path.to_path_buf(),
                    index,
                    problem,
                })?;
            set.scenarios.push(scenario);
        }
        Ok(set)
    }

    /// Writes the set as pretty JSON, atomically (a temporary file renamed into place).
    pub fn save(&self, path: &Path) -> Result<(), ScenarioSetError> {
        let mut text = serde_json::to_vec_pretty(self).expect("a scenario set always serialises");
        text.push(b'\n');
        crate::files::write_atomic(path, &text).map_err(|source| ScenarioSetError::Io {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// `field a.b[2].c: ` for a serde path, or nothing for the top level.
fn field_at(path: &serde_path_to_error::Path) -> String {
    let p = path.to_string();
    if p.is_empty() || p == "." {
        String::new()
    } else {
        format!("field {p}: ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ScenarioSet, ScenarioSetError> {
        ScenarioSet::parse(text, Path::new("set.json"))
    }

    #[test]
    fn generated_sets_round_trip_through_a_file_and_are_prefix_stable() {
        let set = ScenarioSet::generate(20, 5, true);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("set.json");
        set.save(&path).unwrap();
        assert_eq!(ScenarioSet::load(&path).unwrap(), set);
        assert_eq!(
            ScenarioSet::generate(5, 5, true).scenarios,
            set.scenarios[..5]
        );
        assert_ne!(
            ScenarioSet::generate(5, 6, true).scenarios,
            set.scenarios[..5]
        );
    }

    #[test]
    fn syntax_errors_name_the_line() {
        let err = parse("{\n  \"format\": \"footstep-rl scenarios\",\n  \"version\": 1,\n  \"scenarios\": [,]\n}").unwrap_err();
        let msg = err.to_string();
        assert!(msg.starts_with("set.json: line 4, column"), "{msg}");
        assert_eq!(msg.matches("line 4").count(), 1, "{msg}");
    }

    #[test]
    fn shape_errors_name_the_scenario_and_field() {
        let text = r#"{"format": "footstep-rl scenarios", "version": 1, "scenarios": [
            {"goal": {"x": 1, "y": 0, "theta": 0}},
            {"goal": {"x": 1, "y": 0, "theta": 0}, "obstacles": [{"x": 2, "y": 2, "radius": "big"}]}]}"#;
        let msg = parse(text).unwrap_err().to_string();
        assert!(
            msg.starts_with("set.json: scenario 1, field obstacles[0].radius: invalid type"),
            "{msg}"
        );
        let typo = r#"{"format": "footstep-rl scenarios", "version": 1, "scenarios": [{"goal": {"x": 1, "y": 0, "theta": 0}, "bal": null}]}"#;
        let msg = parse(typo).unwrap_err().to_string();
        assert!(
            msg.contains("scenario 0") && msg.contains("unknown field `bal`"),
            "{msg}"
        );
        let missing = r#"{"format": "footstep-rl scenarios", "version": 1, "scenarios": [{"goal": {"x": 1, "theta": 0}}]}"#;
        let msg = parse(missing).unwrap_err().to_string();
        assert!(
            msg.contains("scenario 0, field goal: missing field `y`"),
            "{msg}"
        );
    }

    #[test]
    fn impossible_scenarios_and_wrong_versions_are_refused() {
        let text = r#"{"format": "footstep-rl scenarios", "version": 1, "scenarios": [
            {"goal": {"x": 1, "y": 0, "theta": 0}},
            {"goal": {"x": 1, "y": 0, "theta": 0}, "obstacles": [{"x": 0.2, "y": 0, "radius": 0.15}]}]}"#;
        let msg = parse(text).unwrap_err().to_string();
        assert!(
            msg.starts_with("set.json: scenario 1, field obstacles[0]: the start"),
            "{msg}"
        );
        let v2 = r#"{"format": "footstep-rl scenarios", "version": 2, "scenarios": []}"#;
        assert!(
            parse(v2)
                .unwrap_err()
                .to_string()
                .contains("version 2 is not supported")
        );
        assert!(
            parse(r#"{"scenarios": []}"#)
                .unwrap_err()
                .to_string()
                .contains("missing field `format`")
        );
        assert!(
            parse("[1, 2]")
                .unwrap_err()
                .to_string()
                .contains("expected a JSON object")
        );
    }

    #[test]
    fn far_goals_big_or_many_obstacles_and_empty_sets_are_refused_by_name() {
        let set = |scenarios: &str| {
            format!(
                r#"{{"format": "footstep-rl scenarios", "version": 1, "scenarios": [{scenarios}]}}"#
            )
        };
        let cases = [
            (
                set(r#"{"goal": {"x": 1e9, "y": 0, "theta": 0}}"#),
                "scenario 0, field goal.x: 1000000000 m is beyond",
            ),
            (
                set(r#"{"goal": {"x": 1, "y": -1e308, "theta": 0}}"#),
                "field goal.y",
            ),
            (
                set(
                    r#"{"goal": {"x": 1, "y": 0, "theta": 0}, "obstacles": [{"x": 3, "y": 80, "radius": 0.2}]}"#,
                ),
                "field obstacles[0].y",
            ),
            (
                set(
                    r#"{"goal": {"x": 1, "y": 0, "theta": 0}, "ball": {"x": 9, "y": 9, "radius": 50}}"#,
                ),
                "field ball.radius: 50 must be in (0, 5] m",
            ),
            (set(""), "field scenarios: the set has no scenarios"),
        ];
        for (text, named) in &cases {
            let msg = parse(text).unwrap_err().to_string();
            assert!(msg.contains(named), "{msg}");
        }
        let many: Vec<String> = (0..65)
            .map(|i| format!(r#"{{"x": {}, "y": 5, "radius": 0.1}}"#, f64::from(i) * 0.3))
            .collect();
        let text = set(&format!(
            r#"{{"goal": {{"x": 1, "y": 0, "theta": 0}}, "obstacles": [{}]}}"#,
            many.join(",")
        ));
        let msg = parse(&text).unwrap_err().to_string();
        assert!(
            msg.contains("65 obstacles: a scenario may have at most 64"),
            "{msg}"
        );
        // At the bound a goal still loads.
        parse(&set(r#"{"goal": {"x": 64, "y": -64, "theta": 0}}"#)).unwrap();
    }
}
