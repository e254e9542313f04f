//! All of the baseline's parameters in one serde struct, with two named presets:
//! [`Preset::Reference`] (the Bit-Bots' 2022 values, NOTES-bitbots §c) and [`Preset::Tuned`]
//! (the default: tuned with `cli tune-baseline` on a training scenario set, never the
//! evaluation set). A TOML file may override any subset of a preset's fields.

use crate::local::LocalPlannerParams;
use nav::CostmapParams;
use nav::PlannerParams;
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// The approach strategy of thesis §4.4: first a pose behind the goal with the goal's
/// orientation, then the goal.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachParams {
    /// How far behind the goal (against its heading) the first pose lies [m]; 0 goes
    /// straight for the goal.
    pub distance: f64,
    /// The first pose counts as reached within this distance… [m]
    pub switch_distance: f64,
    /// …and this heading error [rad].
    pub switch_angle: f64,
    /// Plan the final approach without the ball in the costmap (the Bit-Bots' behaviour drops
    /// the ball obstacle once behind it).
    pub ignore_ball_on_final: bool,
}

impl ApproachParams {
    /// The 2022 body behaviour (`body_behavior.yaml`): the far pose 0.5 m behind the ball,
    /// the final one 0.2 m, i.e. 0.3 m behind the goal; reached within 0.2 m; no heading
    /// condition; the ball dropped for the final approach.
    pub const REFERENCE: ApproachParams = ApproachParams {
        distance: 0.3,
        switch_distance: 0.2,
        switch_angle: std::f64::consts::PI,
        ignore_ball_on_final: true,
    };
}

/// Every parameter of the navigation baseline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BaselineParams {
    /// The costmap's grid and inflation.
    pub costmap: CostmapParams,
    /// The global planner.
    pub planner: PlannerParams,
    /// The carrot local planner.
    pub local: LocalPlannerParams,
    /// The approach strategy.
    pub approach: ApproachParams,
}

/// A named parameter set.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The Bit-Bots' 2022 navigation values.
    Reference,
    /// Our values tuned on a training scenario set (the default).
    Tuned,
}

/// A parameter set that cannot be used.
#[derive(Debug, Error)]
pub enum ParamsError {
    /// A value out of its range.
    #[error("baseline parameter `{field}` = {value} is invalid: it must be {allowed}")]
    Invalid {
        /// The parameter, as in the TOML file (`section.name`).
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// A file that cannot be read.
    #[error("cannot read baseline parameters {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A file that is not valid TOML or names unknown fields or wrong types.
    #[error("baseline parameters {path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

impl Default for BaselineParams {
    /// The tuned preset.
    fn default() -> Self {
        BaselineParams::tuned()
    }
}

impl BaselineParams {
    /// The Bit-Bots' 2022 values (nav2 global costmap, Theta*, BBPlanner, body behaviour).
    pub fn reference() -> Self {
        BaselineParams {
            costmap: CostmapParams::REFERENCE,
            planner: PlannerParams::REFERENCE,
            local: LocalPlannerParams::REFERENCE,
            approach: ApproachParams::REFERENCE,
        }
    }

    /// The values tuned with `cli tune-baseline` (150 TPE trials, seed 1, started from our
    /// first guess) on two training sets of 150 footstep2d scenarios each (seed 7, without and
    /// with obstacles), each run without and with noise; rounded. Training-set success: 1.0,
    /// 1.0, 0.967, 0.893. The search found the approach pose unhelpful in 2D (0.015 m behind the
    /// goal) and a carrot only 2 cells ahead, which avoids cutting corners round obstacles.
    pub fn tuned() -> Self {
        BaselineParams {
            costmap: CostmapParams::TUNED,
            planner: PlannerParams::TUNED,
            local: LocalPlannerParams {
                carrot_distance: 2,
                max_vel_x: 0.301,
                min_vel_x: -0.0859,
                max_vel_y: 0.0683,
                max_rotation_vel: 0.341,
                translation_slow_down_factor: 0.418,
                rotation_slow_down_factor: 2.70,
                orient_to_goal_distance: 0.611,
                smoothing_k: 0.936,
                smoothing_k_rotation: 0.574,
                position_accuracy: 0.0174,
                rotation_accuracy: 0.062,
                escape_speed: 0.126,
            },
            approach: ApproachParams {
                distance: 0.0155,
                switch_distance: 0.103,
                switch_angle: 0.279,
                ignore_ball_on_final: true,
            },
        }
    }

    /// The values of a preset.
    pub fn preset(preset: Preset) -> Self {
        match preset {
            Preset::Reference => Self::reference(),
            Preset::Tuned => Self::tuned(),
        }
    }

    /// `base` with the fields given in the TOML `text` replaced, validated; `origin` names the
    /// text in errors (a file name).
    pub fn from_toml(text: &str, base: &BaselineParams, origin: &str) -> Result<Self, ParamsError> {
        let format = |message: String| ParamsError::Format {
            path: origin.to_string(),
            message,
        };
        let overrides: toml::Table = toml::from_str(text).map_err(|e| format(e.to_string()))?;
        let mut merged = toml::Table::try_from(base).map_err(|e| format(e.to_string()))?;
        merge(&mut merged, overrides);
        let params: BaselineParams = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| format(e.to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// [`BaselineParams::from_toml`] on a file's contents.
    pub fn load(path: &Path, base: &BaselineParams) -> Result<Self, ParamsError> {
        let text = std::fs::read_to_string(path).map_err(|source| ParamsError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text, base, &path.display().to_string())
    }

    /// The parameters as TOML (what [`BaselineParams::load`] reads back).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("plain numbers and enums serialise")
    }

    /// Checks every value; the first invalid one is reported.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let (c, p, l, a) = (&self.costmap, &self.planner, &self.local, &self.approach);
        let cells = (c.width / c.resolution) * (c.height / c.resolution);
        let checks: [(&'static str, f64, bool, &'static str); 27] = [
            (
                "costmap.resolution",
                c.resolution,
                c.resolution > 0.0 && c.resolution <= 1.0,
                "in (0, 1]",
            ),
            (
                "costmap.width",
                c.width,
                c.width >= c.resolution,
                ">= costmap.resolution",
            ),
            (
                "costmap.height",
                c.height,
                c.height >= c.resolution,
                ">= costmap.resolution",
            ),
            (
                "costmap.width",
                c.width,
                cells <= 4.0e6,
                "small enough for at most 4 million cells",
            ),
            (
                "costmap.robot_radius",
                c.robot_radius,
                c.robot_radius >= 0.0,
                ">= 0",
            ),
            (
                "costmap.inflation_radius",
                c.inflation_radius,
                c.inflation_radius >= c.robot_radius,
                ">= costmap.robot_radius",
            ),
            (
                "costmap.cost_scaling_factor",
                c.cost_scaling_factor,
                c.cost_scaling_factor >= 0.0,
                ">= 0",
            ),
            (
                "planner.w_euc_cost",
                p.w_euc_cost,
                p.w_euc_cost > 0.0,
                "> 0",
            ),
            (
                "planner.w_traversal_cost",
                p.w_traversal_cost,
                p.w_traversal_cost >= 0.0,
                ">= 0",
            ),
            (
                "planner.w_heuristic_cost",
                p.w_heuristic_cost,
                p.w_heuristic_cost >= 0.0,
                ">= 0",
            ),
            (
                "planner.escape_radius",
                p.escape_radius,
                p.escape_radius >= 0.0,
                ">= 0",
            ),
            (
                "local.carrot_distance",
                l.carrot_distance as f64,
                l.carrot_distance >= 1,
                ">= 1",
            ),
            ("local.max_vel_x", l.max_vel_x, l.max_vel_x > 0.0, "> 0"),
            ("local.min_vel_x", l.min_vel_x, l.min_vel_x <= 0.0, "<= 0"),
            ("local.max_vel_y", l.max_vel_y, l.max_vel_y >= 0.0, ">= 0"),
            (
                "local.max_rotation_vel",
                l.max_rotation_vel,
                l.max_rotation_vel > 0.0,
                "> 0",
            ),
            (
                "local.translation_slow_down_factor",
                l.translation_slow_down_factor,
                l.translation_slow_down_factor > 0.0,
                "> 0",
            ),
            (
                "local.rotation_slow_down_factor",
                l.rotation_slow_down_factor,
                l.rotation_slow_down_factor > 0.0,
                "> 0",
            ),
            (
                "local.orient_to_goal_distance",
                l.orient_to_goal_distance,
                l.orient_to_goal_distance >= 0.0,
                ">= 0",
            ),
            (
                "local.smoothing_k",
                l.smoothing_k,
                l.smoothing_k > 0.0 && l.smoothing_k <= 1.0,
                "in (0, 1]",
            ),
            (
                "local.smoothing_k_rotation",
                l.smoothing_k_rotation,
                l.smoothing_k_rotation > 0.0 && l.smoothing_k_rotation <= 1.0,
                "in (0, 1]",
            ),
            (
                "local.position_accuracy",
                l.position_accuracy,
                l.position_accuracy > 0.0,
                "> 0",
            ),
            (
                "local.rotation_accuracy",
                l.rotation_accuracy,
                l.rotation_accuracy > 0.0,
                "> 0",
            ),
            (
                "local.escape_speed",
                l.escape_speed,
                l.escape_speed >= 0.0,
                ">= 0",
            ),
            ("approach.distance", a.distance, a.distance >= 0.0, ">= 0"),
            (
                "approach.switch_distance",
                a.switch_distance,
                a.switch_distance > 0.0,
                "> 0",
            ),
            (
                "approach.switch_angle",
                a.switch_angle,
                a.switch_angle > 0.0,
                "> 0",
            ),
        ];
        for (field, value, ok, allowed) in checks {
            if !(ok && value.is_finite()) {
                return Err(ParamsError::Invalid {
                    field,
                    value,
                    allowed,
                });
            }
        }
        Ok(())
    }
}

/// Replaces `base`'s entries by `overrides`', recursing into tables.
fn merge(base: &mut toml::Table, overrides: toml::Table) {
    for (key, value) in overrides {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(inner)), toml::Value::Table(over)) => merge(inner, over),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_the_reference_has_the_2022_values() {
        for preset in [Preset::Reference, Preset::Tuned] {
            BaselineParams::preset(preset).validate().unwrap();
        }
        let r = BaselineParams::reference();
        assert_eq!(r.local.carrot_distance, 20);
        assert_eq!((r.local.max_vel_x, r.local.max_vel_y), (0.25, 0.08));
        assert_eq!(r.costmap.inflation_radius, 0.55);
        assert_eq!(r.planner.w_traversal_cost, 2.0);
        assert_eq!(BaselineParams::default(), BaselineParams::tuned());
    }

    #[test]
    fn a_toml_file_overrides_some_fields_of_a_preset() {
        let base = BaselineParams::reference();
        let text = "[local]\nmax_vel_x = 0.3\n[planner]\nalgorithm = \"a_star\"\n";
        let p = BaselineParams::from_toml(text, &base, "p.toml").unwrap();
        assert_eq!(p.local.max_vel_x, 0.3);
        assert_eq!(p.planner.algorithm, nav::Algorithm::AStar);
        assert_eq!(p.local.max_vel_y, base.local.max_vel_y);
        assert_eq!(p.costmap, base.costmap);
        // The full dump reads back to the same values.
        let tuned = BaselineParams::tuned();
        assert_eq!(
            BaselineParams::from_toml(&tuned.to_toml(), &base, "dump").unwrap(),
            tuned
        );
    }

    #[test]
    fn bad_files_name_the_problem() {
        let base = BaselineParams::tuned();
        let err = BaselineParams::from_toml("[local]\nmax_vel_x = -1.0\n", &base, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("local.max_vel_x") && err.contains("-1"),
            "{err}"
        );
        let err = BaselineParams::from_toml("[local]\nspeed = 1.0\n", &base, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("p.toml") && err.contains("speed"), "{err}");
        let err = BaselineParams::from_toml("[local\n", &base, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(err.contains("p.toml"), "{err}");
        let err = BaselineParams::load(Path::new("/nonexistent/b.toml"), &base)
            .unwrap_err()
            .to_string();
        assert!(err.contains("/nonexistent/b.toml"), "{err}");
    }
}
