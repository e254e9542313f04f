//! `cli hpo --jobs 2` with a journal runs a second worker process on the same study: the
//! trials are numbered without gaps or repeats, every one finishes, and two processes wrote
//! them. Four `cli hpo` processes on one SQLite or PostgreSQL study share 40 trials, and the
//! trial of one killed mid-trial is failed by the others.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hpo::TrialState;

#[test]
fn two_worker_processes_share_one_journal() {
    let dir = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_cli"))
        .args([
            "hpo",
            "--trials",
            "4",
            "--jobs",
            "2",
            "--budget",
            "512",
            "--evals",
            "1",
            "--eval-episodes",
            "1",
            "--min-batch-size",
            "64",
            "--storage",
            "study.log",
            "--out",
            "best.toml",
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(dir.path().join("best.toml").exists());
    let journal = std::fs::read_to_string(dir.path().join("study.log")).unwrap();
    let lines: Vec<serde_json::Value> = journal
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let created = lines.iter().filter(|l| l["op_code"] == 4).count();
    // Final states: 1 complete, 2 pruned, 3 failed (op code 6 also carries the values).
    let finished = lines
        .iter()
        .filter(|l| l["op_code"] == 6 && l["state"] != 0)
        .count();
    assert_eq!((created, finished), (4, 4), "{journal}");
    // Worker ids are "<process uuid>-<thread>": two processes wrote trials.
    let processes: BTreeSet<String> = lines
        .iter()
        .filter(|l| l["op_code"] == 4)
        .map(|l| {
            let id = l["worker_id"].as_str().unwrap();
            id[..id.rfind('-').unwrap()].to_string()
        })
        .collect();
    assert_eq!(processes.len(), 2, "{journal}");
}

/// A `cli hpo` process on the study `name` at `url` running `trials` trials of `budget` steps
/// (all with the default seed, as workers should: draws are keyed by trial number).
fn worker(dir: &Path, url: &str, name: &str, k: usize, trials: usize, budget: usize) -> Child {
    let (trials, budget) = (trials.to_string(), budget.to_string());
    let out = format!("best-{k}.toml");
    Command::new(env!("CARGO_BIN_EXE_cli"))
        .args([
            "hpo", "--trials", &trials, "--budget", &budget, "--evals", "1",
        ])
        .args(["--eval-episodes", "1", "--min-batch-size", "256"])
        .args(["--storage", url, "--study-name", name, "--out", &out])
        .current_dir(dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Three workers run `each` trials; a fourth is killed with SIGKILL in its only trial (a
/// long one, so that it is surely mid-trial). The study ends with 3 · `each` + 1 trials
/// numbered from 0 without gaps, the killed one FAIL — marked by a surviving worker within
/// seconds, far inside the 120 s heartbeat grace — and the others finished normally.
fn four_workers_share_one_study(dir: &Path, url: &str, name: &str, each: usize) {
    let mut workers: Vec<Child> = (1..=3)
        .map(|k| worker(dir, url, name, k, each, 512))
        .collect();
    let mut victim = worker(dir, url, name, 4, 1, 1_000_000);
    let storage = hpo::storage::open(Some(url)).unwrap();
    let victims_trial = |storage: &dyn hpo::Storage| {
        let (study_id, _) = storage.find_study(name).unwrap()?;
        let trials = storage.trials(study_id).unwrap();
        trials
            .iter()
            .find(|t| {
                t.system_attrs
                    .get(hpo::study::WORKER_ATTR)
                    .and_then(|w| w["pid"].as_u64())
                    == Some(u64::from(victim.id()))
            })
            .cloned()
    };
    let start = Instant::now();
    let trial = loop {
        match victims_trial(storage.as_ref()) {
            Some(t) if t.state == TrialState::Running => break t,
            Some(t) => panic!("the killed worker's trial ended first: {t:?}"),
            None if start.elapsed() < Duration::from_secs(120) => {
                std::thread::sleep(Duration::from_millis(20))
            }
            None => panic!("the fourth worker never started a trial"),
        }
    };
    victim.kill().unwrap(); // SIGKILL: the worker cannot clean up
    victim.wait().unwrap();
    let killed = Instant::now();
    let failed_after = loop {
        let t = storage.trial(trial.trial_id).unwrap();
        if t.state == TrialState::Fail {
            break killed.elapsed();
        }
        assert_eq!(t.state, TrialState::Running, "{t:?}");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert!(
        failed_after < Duration::from_secs(120),
        "failed after {failed_after:?}"
    );
    for w in &mut workers {
        assert!(w.wait().unwrap().success());
    }
    let (study_id, _) = storage.find_study(name).unwrap().unwrap();
    let trials = storage.trials(study_id).unwrap();
    let numbers: Vec<usize> = trials.iter().map(|t| t.number).collect();
    let total = 3 * each + 1;
    assert_eq!(numbers, (0..total).collect::<Vec<_>>());
    let ids: BTreeSet<usize> = trials.iter().map(|t| t.trial_id).collect();
    assert_eq!(ids.len(), total);
    for t in &trials {
        let expected: &[TrialState] = if t.trial_id == trial.trial_id {
            &[TrialState::Fail]
        } else {
            &[TrialState::Complete, TrialState::Pruned]
        };
        assert!(
            expected.contains(&t.state),
            "trial {}: {:?}",
            t.number,
            t.state
        );
    }
}

/// The SQLite database of the study, fresh in a temporary directory.
fn sqlite(dir: &Path) -> String {
    format!("sqlite:///{}", dir.join("study.db").display())
}

/// The PostgreSQL server `.ci/run` starts and a study name no earlier run used, or `None`
/// (saying so) without a server.
fn postgres() -> Option<(String, String)> {
    let Ok(url) = std::env::var("HPO_TEST_POSTGRES_URL") else {
        eprintln!("HPO_TEST_POSTGRES_URL is not set: the PostgreSQL case is skipped");
        return None;
    };
    let stamp = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    Some((url, format!("cli-shared-{stamp}")))
}

#[test]
fn four_cli_workers_share_a_sqlite_study_and_survive_a_kill() {
    let dir = tempfile::tempdir().unwrap();
    four_workers_share_one_study(dir.path(), &sqlite(dir.path()), "shared", 2);
}

#[test]
fn four_cli_workers_share_a_postgresql_study_and_survive_a_kill() {
    let dir = tempfile::tempdir().unwrap();
    if let Some((url, name)) = postgres() {
        four_workers_share_one_study(dir.path(), &url, &name, 2);
    }
}

/// Issue 20's figure: 40 trials, numbers 0–39, on SQLite and on PostgreSQL (1.5 to 8 minutes
/// on 2 cores, by the configurations the trials draw).
#[test]
#[ignore = "long: 40 trainings on each storage"]
fn forty_trials_of_four_cli_workers_on_sqlite_and_postgresql() {
    let dir = tempfile::tempdir().unwrap();
    four_workers_share_one_study(dir.path(), &sqlite(dir.path()), "shared", 13);
    if let Some((url, name)) = postgres() {
        four_workers_share_one_study(dir.path(), &url, &name, 13);
    }
}
