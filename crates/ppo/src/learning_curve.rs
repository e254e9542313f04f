//! The learning curve of a staged run as one: success and fall rates of the training episodes
//! and of the evaluations, against the environment steps and the wall time of all stages
//! together (each stage's logs continue where the previous stage's ended).

use crate::recipe::StagedRun;
use crate::run_dir::RunDir;
use std::path::Path;

/// One point of a staged run's learning curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StagePoint {
    /// The stage's index in the recipe.
    pub stage: usize,
    /// Environment steps of all stages so far.
    pub steps: f64,
    /// Wall seconds of all stages so far (NaN where the log has no time).
    pub wall_s: f64,
    /// Success rate (NaN before the first finished episode).
    pub success: f64,
    /// Fall rate (NaN where the log has none).
    pub fall: f64,
}

/// A staged run's curves: per iteration the last 100 training episodes, per evaluation the
/// deterministic policy.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StagedCurves {
    /// The stage names, in order.
    pub stages: Vec<String>,
    /// Training points.
    pub training: Vec<StagePoint>,
    /// Evaluation points.
    pub evaluation: Vec<StagePoint>,
}

impl StagedRun {
    /// The learning curves of the stages trained so far (a stage not started has none).
    pub fn curves(&self) -> Result<StagedCurves, String> {
        let mut curves = StagedCurves {
            stages: self.recipe.stages.iter().map(|s| s.name.clone()).collect(),
            ..StagedCurves::default()
        };
        let (mut steps0, mut wall0) = (0.0, 0.0);
        for index in 0..self.recipe.stages.len() {
            let dir = self.stage_dir(index);
            if !dir.progress().is_file() {
                break;
            }
            let (training, evaluation) = stage_points(&dir, index, steps0, wall0)?;
            if let Some(last) = training.last() {
                (steps0, wall0) = (last.steps, last.wall_s);
            }
            curves.training.extend(training);
            curves.evaluation.extend(evaluation);
        }
        Ok(curves)
    }
}

/// The points of one stage's logs, its steps and wall time offset by `steps0` and `wall0`;
/// an evaluation's wall time is that of the iteration it followed. A log from before
/// `time/time_elapsed` existed gets the sum of its rollout and update times instead (the
/// evaluations' time left out).
fn stage_points(
    dir: &RunDir,
    stage: usize,
    steps0: f64,
    wall0: f64,
) -> Result<(Vec<StagePoint>, Vec<StagePoint>), String> {
    let progress = read_columns(
        &dir.progress(),
        &[
            "time/total_timesteps",
            "time/time_elapsed",
            "rollout/success_rate",
            "rollout/fall_rate",
            "time/rollout_s",
            "time/update_s",
        ],
    )?;
    let mut summed = 0.0;
    let progress: Vec<Vec<f64>> = progress
        .into_iter()
        .map(|mut row| {
            summed += row[4] + row[5];
            if !row[1].is_finite() {
                row[1] = summed;
            }
            row
        })
        .collect();
    let point = |row: &[f64]| StagePoint {
        stage,
        steps: steps0 + row[0],
        wall_s: wall0 + row[1],
        success: row[2],
        fall: row[3],
    };
    let training: Vec<StagePoint> = progress.iter().map(|r| point(r)).collect();
    let wall_at = |steps: f64| {
        progress
            .iter()
            .find(|r| r[0] >= steps)
            .map_or(f64::NAN, |r| r[1])
    };
    let evaluation = read_columns(
        &dir.evaluations(),
        &[
            "time/total_timesteps",
            "eval/success_rate",
            "eval/fall_rate",
        ],
    )?
    .iter()
    .map(|r| point(&[r[0], wall_at(r[0]), r[1], r[2]]))
    .collect();
    Ok((training, evaluation))
}

/// The named columns of a CSV log, row by row; a column the log lacks or an empty cell (a
/// log written before the column existed) reads as NaN. Errors name the file and row.
fn read_columns(path: &Path, names: &[&str]) -> Result<Vec<Vec<f64>>, String> {
    let at = |what: String| format!("{}: {what}", path.display());
    let mut reader = csv::Reader::from_path(path).map_err(|e| at(format!("cannot read: {e}")))?;
    let headers = reader.headers().map_err(|e| at(e.to_string()))?.clone();
    let index: Vec<Option<usize>> = names
        .iter()
        .map(|n| headers.iter().position(|h| h == *n))
        .collect();
    let mut rows = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| at(format!("row {}: {e}", row + 2)))?;
        let values = index
            .iter()
            .map(|i| match i.and_then(|i| record.get(i)).unwrap_or("") {
                "" => Ok(f64::NAN),
                text => text
                    .parse()
                    .map_err(|_| at(format!("row {}: {text:?} is not a number", row + 2))),
            })
            .collect::<Result<Vec<f64>, String>>()?;
        rows.push(values);
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::defaults::EnvChoice;
    use crate::recipe::Recipe;

    #[test]
    fn stages_continue_each_other_in_steps_and_wall_time() {
        let text = "[[stage]]\nname = \"a\"\n[[stage]]\nname = \"b\"\n[[stage]]\nname = \"c\"\n";
        let recipe =
            Recipe::from_table(toml::from_str(text).unwrap(), EnvChoice::default(), "r").unwrap();
        let tmp = tempfile::tempdir().unwrap();
        let run = StagedRun::create(&tmp.path().join("run"), recipe).unwrap();
        let write = |index: usize, progress: &str, evaluations: &str| {
            let dir = run.stage_dir(index);
            std::fs::create_dir_all(&dir.root).unwrap();
            std::fs::write(dir.progress(), progress).unwrap();
            std::fs::write(dir.evaluations(), evaluations).unwrap();
        };
        // Stage a: an older log without the fall rate and the elapsed time.
        write(
            0,
            "time/total_timesteps,rollout/success_rate,time/rollout_s,time/update_s\n\
             100,0.5,3,1\n200,0.75,4,2\n",
            "time/total_timesteps,eval/success_rate\n200,1.0\n",
        );
        write(
            1,
            "time/total_timesteps,time/time_elapsed,rollout/success_rate,rollout/fall_rate\n\
             50,10,0.25,0.5\n100,20,0.5,0.25\n",
            "time/total_timesteps,eval/success_rate,eval/fall_rate\n100,0.9,0.1\n",
        );
        let c = run.curves().unwrap();
        assert_eq!(c.stages, ["a", "b", "c"]);
        let steps: Vec<f64> = c.training.iter().map(|p| p.steps).collect();
        assert_eq!(steps, [100.0, 200.0, 250.0, 300.0]);
        let wall: Vec<f64> = c.training.iter().map(|p| p.wall_s).collect();
        // Stage a's time is its rollouts' and updates'; stage b's continues from it.
        assert_eq!(wall, [4.0, 10.0, 20.0, 30.0]);
        assert!(c.training[0].fall.is_nan());
        assert_eq!(c.evaluation[0].wall_s, 10.0);
        let last = c.evaluation.last().unwrap();
        assert_eq!(
            (last.stage, last.steps, last.success, last.fall),
            (1, 300.0, 0.9, 0.1)
        );
        std::fs::write(run.stage_dir(1).progress(), "time/total_timesteps\nfifty\n").unwrap();
        let e = run.curves().unwrap_err();
        assert!(e.contains("progress.csv: row 2: \"fifty\""), "{e}");
    }
}
