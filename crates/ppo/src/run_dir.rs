//! The layout of a training run's directory, and finding the policy in one.
//!
//! A run directory holds `config.toml` (the resolved hyperparameters and `[env]`),
//! `progress.csv` (one row per iteration), `evaluations.csv`, `checkpoint/` (to resume),
//! `best/` (the best evaluated policy), `final/` (the policy at the end) and, if asked for,
//! `snapshots/` (the policy every so many steps); a recipe stage that averages its late
//! policies keeps them in `average-members/` and writes their mean as `final/`.

use crate::saved::META_FILE;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The paths inside a run directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    /// The directory itself.
    pub root: PathBuf,
}

impl RunDir {
    /// The run directory at `root`.
    pub fn new(root: impl Into<PathBuf>) -> Self {
        RunDir { root: root.into() }
    }

    /// `config.toml`: the resolved hyperparameters and environment.
    pub fn config(&self) -> PathBuf {
        self.root.join("config.toml")
    }

    /// `progress.csv`: one row per iteration.
    pub fn progress(&self) -> PathBuf {
        self.root.join("progress.csv")
    }

    /// `evaluations.csv`: one row per evaluation.
    pub fn evaluations(&self) -> PathBuf {
        self.root.join("evaluations.csv")
    }

    /// `checkpoint/`: what a resumed run continues from.
    pub fn checkpoint(&self) -> PathBuf {
        self.root.join("checkpoint")
    }

    /// `best/`: the policy with the best evaluation.
    pub fn best(&self) -> PathBuf {
        self.root.join("best")
    }

    /// `final/`: the policy at the end of training.
    pub fn final_policy(&self) -> PathBuf {
        self.root.join("final")
    }

    /// `snapshots/<steps>-steps/`: the policy kept after `steps` steps (`cli train
    /// --save-freq`).
    pub fn snapshot(&self, steps: u64) -> PathBuf {
        self.root.join("snapshots").join(format!("{steps}-steps"))
    }

    /// `average-members/`: the policies a stage that averages keeps for its mean
    /// ([`crate::averaging`]), one `<steps>-steps/` directory each.
    pub fn average_members(&self) -> PathBuf {
        self.root.join("average-members")
    }

    /// Drops the rows of the CSV logs that describe work after `steps` (the checkpoint a run
    /// resumes from), so a resumed run's logs read as if it had never stopped.
    pub fn truncate_logs(&self, steps: u64) -> std::io::Result<()> {
        truncate_log(&self.progress(), steps)?;
        truncate_log(&self.evaluations(), steps)
    }

    /// `runs/<name>_<k>` for the first `k` from 1 that does not exist yet.
    pub fn first_free(name: &str) -> Self {
        (1..)
            .map(|k| RunDir::new(Path::new("runs").join(format!("{name}_{k}"))))
            .find(|d| !d.root.exists())
            .expect("some k is free")
    }
}

/// One point of a learning curve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurvePoint {
    /// Environment steps so far.
    pub steps: f64,
    /// Mean episode return.
    pub mean_return: f64,
    /// Success rate.
    pub success: f64,
}

impl RunDir {
    /// The training curve from `progress.csv`: per iteration, the last 100 training episodes
    /// (iterations before the first finished episode are left out).
    pub fn training_curve(&self) -> Result<Vec<CurvePoint>, String> {
        let columns = [
            "time/total_timesteps",
            "rollout/ep_rew_mean",
            "rollout/success_rate",
        ];
        read_points(&self.progress(), columns)
    }

    /// The evaluations from `evaluations.csv`: per evaluation, the deterministic policy.
    pub fn evaluation_curve(&self) -> Result<Vec<CurvePoint>, String> {
        let columns = [
            "time/total_timesteps",
            "eval/mean_reward",
            "eval/success_rate",
        ];
        read_points(&self.evaluations(), columns)
    }
}

/// Reads the columns steps, return and success of a CSV log into points; rows whose return
/// is not a number (no episode finished yet) are left out. Errors name the file and row.
fn read_points(path: &Path, columns: [&str; 3]) -> Result<Vec<CurvePoint>, String> {
    let at = |what: String| format!("{}: {what}", path.display());
    let mut reader = csv::Reader::from_path(path).map_err(|e| at(format!("cannot read: {e}")))?;
    let headers = reader.headers().map_err(|e| at(e.to_string()))?.clone();
    let index = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| at(format!("no column {name}")))
    };
    let idx = [index(columns[0])?, index(columns[1])?, index(columns[2])?];
    let mut points = Vec::new();
    for (row, record) in reader.records().enumerate() {
        let record = record.map_err(|e| at(format!("row {}: {e}", row + 2)))?;
        let value = |i: usize| -> Result<f64, String> {
            let text = record.get(idx[i]).unwrap_or("");
            text.parse()
                .map_err(|_| at(format!("row {}, {}: {text:?}", row + 2, columns[i])))
        };
        let point = CurvePoint {
            steps: value(0)?,
            mean_return: value(1)?,
            success: value(2)?,
        };
        if point.mean_return.is_finite() {
            points.push(point);
        }
    }
    Ok(points)
}

/// The policy directory inside `path`: the path itself if it holds a policy, else its
/// `final/`, `best/` or `checkpoint/` (in that order).
pub fn policy_dir(path: &Path) -> Result<PathBuf, std::io::Error> {
    for candidate in [
        path.to_path_buf(),
        path.join("final"),
        path.join("best"),
        path.join("checkpoint"),
    ] {
        if candidate.join(META_FILE).is_file() {
            return Ok(candidate);
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::NotFound,
        format!(
            "{} holds no policy ({META_FILE} not found there, nor in its final/, best/ or checkpoint/)",
            path.display()
        ),
    ))
}

/// A CSV log opened for appending; the header is written if the file is new.
pub struct CsvLog {
    file: std::fs::File,
}

impl CsvLog {
    /// Opens (or creates with `columns` as its header) the log at `path`. A log written by an
    /// earlier version with fewer columns is rewritten (atomically) to `columns` first, its
    /// rows keeping their values and the new columns empty; one with a column this version
    /// does not know is refused.
    pub fn open(path: &Path, columns: &[&str]) -> std::io::Result<Self> {
        let fresh = !path.exists();
        if !fresh {
            use std::io::BufRead;
            let mut header = String::new();
            std::io::BufReader::new(std::fs::File::open(path)?).read_line(&mut header)?;
            let header = header.trim_end();
            if !header.is_empty() && header != columns.join(",") {
                migrate(path, &std::fs::read_to_string(path)?, columns)?;
            }
        }
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)?;
        if fresh {
            writeln!(file, "{}", columns.join(","))?;
        }
        Ok(CsvLog { file })
    }

    /// Appends one row and flushes it, so a killed run loses no row it wrote.
    pub fn row(&mut self, values: &[f64]) -> std::io::Result<()> {
        let line: Vec<String> = values.iter().map(|v| v.to_string()).collect();
        writeln!(self.file, "{}", line.join(","))?;
        self.file.flush()
    }
}

/// Rewrites the log `text` at `path` to `columns`: each old column's values move to where it
/// is now, new columns stay empty. Rows of other columns appended under the old header would
/// corrupt the log, so an unknown old column is an error.
fn migrate(path: &Path, text: &str, columns: &[&str]) -> std::io::Result<()> {
    let mut lines = text.lines();
    let old: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let place: Vec<usize> = old
        .iter()
        .map(|c| columns.iter().position(|n| n == c))
        .collect::<Option<_>>()
        .ok_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!(
                    "its columns ({}) are not this version's ({}); move it aside to continue",
                    old.join(","),
                    columns.join(",")
                ),
            )
        })?;
    let mut out = columns.join(",") + "\n";
    for line in lines.filter(|l| !l.is_empty()) {
        let mut cells = vec![""; columns.len()];
        for (value, &at) in line.split(',').zip(&place) {
            cells[at] = value;
        }
        out += &(cells.join(",") + "\n");
    }
    env::files::write_atomic(path, out.as_bytes())
}

/// Drops the rows of a CSV log whose first column (the step count) is beyond `steps`,
/// rewriting the file atomically; a missing file is left alone.
fn truncate_log(path: &Path, steps: u64) -> std::io::Result<()> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let mut kept = String::with_capacity(text.len());
    for (i, line) in text.lines().enumerate() {
        let first = line.split(',').next().unwrap_or("");
        if i == 0 || first.parse::<f64>().is_ok_and(|s| s <= steps as f64) {
            kept.push_str(line);
            kept.push('\n');
        }
    }
    if kept.len() != text.len() {
        env::files::write_atomic(path, kept.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_of_an_earlier_version_gains_the_new_columns_and_keeps_its_rows() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("progress.csv");
        std::fs::write(&path, "steps,a,c\n100,1,3\n200,4,6\n").unwrap();
        let mut log = CsvLog::open(&path, &["steps", "a", "b", "c"]).unwrap();
        log.row(&[300.0, 7.0, 8.0, 9.0]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text, "steps,a,b,c\n100,1,,3\n200,4,,6\n300,7,8,9\n");
        // A column this version does not write is refused, and the file left alone.
        std::fs::write(&path, "steps,z\n100,1\n").unwrap();
        let err = CsvLog::open(&path, &["steps", "a"]).err().unwrap();
        assert!(err.to_string().contains("move it aside"), "{err}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "steps,z\n100,1\n");
    }

    #[test]
    fn truncation_keeps_the_header_and_the_rows_up_to_the_checkpoint() {
        let dir = tempfile::tempdir().unwrap();
        let run = RunDir::new(dir.path());
        let mut log = CsvLog::open(&run.progress(), &["time/total_timesteps", "x"]).unwrap();
        for steps in [100.0, 200.0, 300.0] {
            log.row(&[steps, steps / 10.0]).unwrap();
        }
        run.truncate_logs(200).unwrap();
        let text = std::fs::read_to_string(run.progress()).unwrap();
        assert_eq!(text, "time/total_timesteps,x\n100,10\n200,20\n");
    }
}
