//! The SQL storage on SQLite and, when `HPO_TEST_POSTGRES_URL` names a server (`.ci/run` starts
//! one), on PostgreSQL: the same state as the in-memory storage for the same operations, four
//! worker processes on one study with one of them killed mid-trial, heartbeats, and a database
//! Optuna 5.1 wrote, read and extended.
//!
//! Child processes are this test binary re-run on the ignored test `child_entry`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hpo::storage::{Committed, JournalOp, TrialTemplate};
use hpo::{
    Choice, Direction, Distribution, Error, FrozenTrial, InMemoryStorage, JournalStorage,
    RandomSampler, SqlStorage, Storage, Study, TpeSampler, TrialState,
};
use serde_json::json;

/// The PostgreSQL server of the tests, if one is configured.
fn postgres() -> Option<String> {
    let url = std::env::var("HPO_TEST_POSTGRES_URL").ok()?;
    (!url.is_empty()).then_some(url)
}

/// A study name no earlier run of the tests used (a PostgreSQL database outlives a run).
fn unique(name: &str) -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    format!("{name}-{}-{nanos}", std::process::id())
}

/// The databases to test on: a fresh SQLite file in `dir`, and the PostgreSQL server if set.
fn databases(dir: &Path) -> Vec<String> {
    let mut urls = vec![format!("sqlite:///{}", dir.join("study.db").display())];
    match postgres() {
        Some(url) => urls.push(url),
        None => eprintln!("HPO_TEST_POSTGRES_URL is not set: PostgreSQL is not tested"),
    }
    urls
}

/// A trial without its id, which differs between storages.
fn content(t: &FrozenTrial) -> FrozenTrial {
    let mut t = t.clone();
    t.trial_id = 0;
    t
}

fn float(name: &str, low: f64, high: f64, log: bool) -> Distribution {
    Distribution::Float(
        hpo::distributions::FloatDistribution::new(name, low, high, log, None).unwrap(),
    )
}

/// Applies `ops` (trial ids counted from the first trial the storage creates) to `storage`.
fn apply(storage: &dyn Storage, ops: &[JournalOp]) -> Vec<Result<Committed, Error>> {
    let mut study_id = None;
    let mut trial_ids = Vec::new();
    ops.iter()
        .map(|op| {
            let mut op = op.clone();
            match &mut op {
                JournalOp::CreateStudy { .. } => {}
                JournalOp::DeleteStudy { study_id: s }
                | JournalOp::SetStudyUserAttr { study_id: s, .. }
                | JournalOp::SetStudySystemAttr { study_id: s, .. }
                | JournalOp::CreateTrial { study_id: s, .. } => *s = study_id.unwrap(),
                JournalOp::SetParam { trial_id, .. }
                | JournalOp::SetState { trial_id, .. }
                | JournalOp::SetIntermediate { trial_id, .. }
                | JournalOp::SetTrialUserAttr { trial_id, .. }
                | JournalOp::SetTrialSystemAttr { trial_id, .. } => {
                    *trial_id = trial_ids[*trial_id]
                }
            }
            let result = storage.commit(op);
            match result {
                Ok(Committed::Study(id)) => study_id = Some(id),
                Ok(Committed::Trial(id)) => trial_ids.push(id),
                _ => {}
            }
            result
        })
        .collect()
}

/// A study with every kind of value Optuna's tables hold, and refused operations among them.
fn operations(name: &str) -> Vec<JournalOp> {
    let t = "2026-12-20T10:00:00.250000+00:00";
    let set_param = |trial_id, name: &str, internal, d: &Distribution| JournalOp::SetParam {
        trial_id,
        name: name.into(),
        internal,
        distribution: d.clone(),
    };
    let x = float("x", -1.0, 1.0, false);
    let lr = float("lr", 1e-5, 1e-1, true);
    let c = Distribution::Categorical(
        hpo::distributions::CategoricalDistribution::new(
            "c",
            vec![Choice::Str("a".into()), Choice::Int(1), Choice::Null],
        )
        .unwrap(),
    );
    let mut template = TrialTemplate {
        state: TrialState::Waiting,
        values: None,
        params: [("x".to_string(), 0.25)].into(),
        distributions: [("x".to_string(), x.clone())].into(),
        intermediate_values: Default::default(),
        user_attrs: Default::default(),
        system_attrs: [("fixed_params".to_string(), json!({"x": 0.25}))]
            .into_iter()
            .collect(),
        datetime_complete: None,
    };
    let waiting = JournalOp::CreateTrial {
        study_id: 0,
        datetime_start: None,
        template: Some(Box::new(template.clone())),
        limit: None,
    };
    template.state = TrialState::Complete;
    template.values = Some(vec![f64::NEG_INFINITY]);
    template.intermediate_values = [(0, 1.0), (3, f64::NAN)].into();
    template.datetime_complete = Some(t.into());
    let added = JournalOp::CreateTrial {
        study_id: 0,
        datetime_start: Some(t.into()),
        template: Some(Box::new(template)),
        limit: None,
    };
    let create = JournalOp::CreateTrial {
        study_id: 0,
        datetime_start: Some(t.into()),
        template: None,
        limit: None,
    };
    let finish = |trial_id, state, values| JournalOp::SetState {
        trial_id,
        state,
        values,
        datetime: Some("2026-12-20T10:00:01.000001+00:00".into()),
    };
    vec![
        JournalOp::CreateStudy {
            name: name.into(),
            directions: vec![Direction::Maximize],
        },
        JournalOp::CreateStudy {
            name: name.into(),
            directions: vec![Direction::Minimize],
        },
        JournalOp::SetStudyUserAttr {
            study_id: 0,
            key: "env".into(),
            value: json!({"name": "footstep2d", "obstacles": false}),
        },
        JournalOp::SetStudyUserAttr {
            study_id: 0,
            key: "env".into(),
            value: json!("replaced"),
        },
        JournalOp::SetStudySystemAttr {
            study_id: 0,
            key: "sys".into(),
            value: json!([1, 2.5, "three"]),
        },
        create.clone(),
        set_param(0, "x", 0.5, &x),
        set_param(0, "lr", 1e-3, &lr),
        set_param(0, "c", 2.0, &c),
        set_param(0, "x", 7.0, &x),
        JournalOp::SetIntermediate {
            trial_id: 0,
            step: 0,
            value: 0.125,
        },
        JournalOp::SetIntermediate {
            trial_id: 0,
            step: 0,
            value: f64::INFINITY,
        },
        JournalOp::SetIntermediate {
            trial_id: 0,
            step: 5,
            value: -2.0,
        },
        JournalOp::SetTrialUserAttr {
            trial_id: 0,
            key: "note".into(),
            value: json!("ünïcode ✓"),
        },
        JournalOp::SetTrialSystemAttr {
            trial_id: 0,
            key: "hpo:worker".into(),
            value: json!({"host": "h", "pid": 3}),
        },
        finish(0, TrialState::Complete, Some(vec![0.75])),
        set_param(0, "x", 0.1, &x),
        finish(0, TrialState::Fail, None),
        create.clone(),
        set_param(1, "x", 0.0, &lr),
        JournalOp::SetIntermediate {
            trial_id: 1,
            step: 2,
            value: 3.0,
        },
        finish(1, TrialState::Pruned, None),
        create.clone(),
        finish(2, TrialState::Fail, None),
        waiting,
        added,
        create.clone(),
        // Refused: the study holds 6 trials, a worker capped at 6 creates no 7th.
        JournalOp::CreateTrial {
            study_id: 0,
            datetime_start: Some(t.into()),
            template: None,
            limit: Some(6),
        },
        finish(3, TrialState::Running, None),
        finish(3, TrialState::Running, None),
        set_param(5, "x", -0.5, &x),
    ]
}

#[test]
fn operations_leave_the_same_study_as_in_memory_and_survive_a_reopen() {
    let dir = tempfile::tempdir().unwrap();
    for url in databases(dir.path()) {
        let name = unique("ops");
        let ops = operations(&name);
        let memory = InMemoryStorage::new();
        let sql = SqlStorage::open(&url).unwrap();
        let want = apply(&memory, &ops);
        let got = apply(&sql, &ops);
        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
            assert_eq!(w.is_ok(), g.is_ok(), "{url}: operation {i}: {w:?} vs {g:?}");
        }
        let refused = got.iter().filter(|r| r.is_err()).count();
        assert_eq!(refused, 7, "{url}: {got:?}");
        assert!(
            matches!(got[got.len() - 4], Err(Error::TrialLimit(6))),
            "{url}"
        );
        let memory: &dyn Storage = &memory;
        let want = memory.trials(0).unwrap();
        for storage in [sql, SqlStorage::open(&url).unwrap()] {
            let storage: &dyn Storage = &storage;
            let (study_id, direction) = storage.find_study(&name).unwrap().unwrap();
            assert_eq!(direction, Direction::Maximize);
            assert_eq!(
                storage.study_user_attrs(study_id).unwrap(),
                memory.study_user_attrs(0).unwrap()
            );
            let got = storage.trials(study_id).unwrap();
            assert_eq!(got.len(), 6, "{url}");
            for (w, g) in want.iter().zip(&got) {
                let (w, g) = (content(w), content(g));
                // NaN is never equal to itself: compare intermediate values as text.
                assert_eq!(format!("{w:?}"), format!("{g:?}"), "{url}");
            }
        }
    }
}

fn spawn_child(role: &str, url: &str, study: &str, tag: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args([
            "child_entry",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("HPO_SQL_CHILD_ROLE", role)
        .env("HPO_SQL_CHILD_URL", url)
        .env("HPO_SQL_CHILD_STUDY", study)
        .env("HPO_SQL_CHILD_TAG", tag)
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

fn shared_study(url: &str, name: &str, seed: u64) -> Study {
    Study::builder()
        .name(name)
        .direction(Direction::Minimize)
        .storage(SqlStorage::open(url).unwrap())
        .sampler(RandomSampler::new(seed))
        .heartbeat(Duration::from_millis(200), Duration::from_secs(3))
        .load_if_exists(true)
        .build()
        .unwrap()
}

/// Not a test of its own: the body of the child processes of the tests below.
#[test]
#[ignore = "run by the multi-process tests as a child process"]
fn child_entry() {
    let (Ok(role), Ok(url), Ok(name)) = (
        std::env::var("HPO_SQL_CHILD_ROLE"),
        std::env::var("HPO_SQL_CHILD_URL"),
        std::env::var("HPO_SQL_CHILD_STUDY"),
    ) else {
        return;
    };
    let tag = std::env::var("HPO_SQL_CHILD_TAG").unwrap_or_default();
    let study = shared_study(&url, &name, tag.len() as u64 + 100);
    let trials = match role.as_str() {
        "work" => 10,
        "hang" => 3,
        other => panic!("unknown child role {other}"),
    };
    let own = std::sync::atomic::AtomicUsize::new(0);
    study
        .optimize(
            |t| {
                let x = t.suggest_float("x", -1.0, 1.0)?;
                t.set_user_attr("worker", json!(tag))?;
                let nth = own.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if role == "hang" && nth == 2 {
                    t.report(0.5, 0)?;
                    std::fs::write(PathBuf::from(&tag), "running").unwrap();
                    std::thread::sleep(Duration::from_secs(300));
                }
                std::thread::sleep(Duration::from_millis(30));
                Ok(x * x)
            },
            trials,
            1,
        )
        .unwrap();
}

#[test]
fn four_worker_processes_share_a_study_and_a_killed_ones_trial_fails() {
    let dir = tempfile::tempdir().unwrap();
    for url in databases(dir.path()) {
        let name = unique("shared");
        // Creates the study (and, in an empty database, the schema) before the workers race.
        drop(shared_study(&url, &name, 1));
        let ready = dir.path().join(format!("{name}.ready"));
        let mut hang = spawn_child("hang", &url, &name, ready.to_str().unwrap());
        let workers: Vec<Child> = ["a", "bb", "ccc"]
            .iter()
            .map(|tag| spawn_child("work", &url, &name, tag))
            .collect();
        let start = Instant::now();
        while !ready.exists() {
            assert!(start.elapsed() < Duration::from_secs(120), "{url}: no hang");
            std::thread::sleep(Duration::from_millis(20));
        }
        hang.kill().unwrap(); // SIGKILL: no chance to clean up
        hang.wait().unwrap();
        let killed_at = Instant::now();
        // The others go on: a new worker fails the dead one's trial and runs the rest.
        let mut rest = spawn_child("work", &url, &name, "dddd");
        for mut w in workers {
            assert!(w.wait().unwrap().success(), "{url}");
        }
        assert!(rest.wait().unwrap().success(), "{url}");
        let study = shared_study(&url, &name, 2);
        let trials = study.trials().unwrap();
        assert_eq!(trials.len(), 43, "{url}");
        let numbers: Vec<usize> = trials.iter().map(|t| t.number).collect();
        assert_eq!(numbers, (0..43).collect::<Vec<_>>(), "{url}");
        let failed: Vec<&Arc<FrozenTrial>> = trials
            .iter()
            .filter(|t| t.state == TrialState::Fail)
            .collect();
        assert_eq!(failed.len(), 1, "{url}: {failed:?}");
        assert_eq!(failed[0].user_attrs["worker"], ready.to_str().unwrap());
        let complete = trials
            .iter()
            .filter(|t| t.state == TrialState::Complete)
            .count();
        assert_eq!(complete, 42, "{url}");
        let by = |tag: &str| {
            trials
                .iter()
                .filter(|t| t.user_attrs["worker"] == tag)
                .count()
        };
        assert_eq!((by("a"), by("bb"), by("ccc"), by("dddd")), (10, 10, 10, 10));
        // Failed by the next trial of a live worker, well within the grace period.
        assert!(killed_at.elapsed() < Duration::from_secs(60), "{url}");
    }
}

#[test]
fn a_trial_whose_heartbeat_stopped_is_failed_by_the_next_worker_anywhere() {
    let dir = tempfile::tempdir().unwrap();
    for url in databases(dir.path()) {
        let name = unique("beats");
        let study = || {
            Study::builder()
                .name(&name)
                .storage(SqlStorage::open(&url).unwrap())
                .heartbeat(Duration::from_millis(100), Duration::from_millis(1500))
                .load_if_exists(true)
                .build()
                .unwrap()
        };
        let first = study();
        let storage = first.storage();
        // Two running trials of workers on another host: one beat once, long ago; the other
        // keeps beating.
        let mut ids = Vec::new();
        for _ in 0..2 {
            let Committed::Trial(id) = storage
                .commit(JournalOp::CreateTrial {
                    study_id: first.study_id(),
                    datetime_start: None,
                    template: None,
                    limit: None,
                })
                .unwrap()
            else {
                panic!("no trial")
            };
            storage
                .commit(JournalOp::SetTrialSystemAttr {
                    trial_id: id,
                    key: "hpo:worker".into(),
                    value: json!({"host": "elsewhere", "pid": 1}),
                })
                .unwrap();
            storage.record_heartbeat(id).unwrap();
            ids.push(id);
        }
        std::thread::sleep(Duration::from_millis(2600));
        storage.record_heartbeat(ids[1]).unwrap();
        let silent = storage.heartbeat_silences(first.study_id()).unwrap();
        assert!(silent[&ids[0]] > 1.5, "{url}: {silent:?}");
        assert!(silent[&ids[1]] < 1.5, "{url}: {silent:?}");
        study()
            .optimize(|t| Ok(t.suggest_float("x", 0.0, 1.0)?), 1, 1)
            .unwrap();
        let states: Vec<TrialState> = first.trials().unwrap().iter().map(|t| t.state).collect();
        assert_eq!(
            states,
            [TrialState::Fail, TrialState::Running, TrialState::Complete],
            "{url}"
        );
    }
}

fn optuna_file(name: &str) -> PathBuf {
    PathBuf::from("tests/data/optuna").join(name)
}

#[test]
fn a_database_optuna_wrote_reads_as_its_journal_and_takes_new_trials() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("optuna.db");
    std::fs::copy(optuna_file("optuna_rdb_example_v5.1.0.db"), &db).unwrap();
    let url = format!("sqlite:///{}", db.display());
    let journal = JournalStorage::open(optuna_file("optuna_journal_example_v5.1.0.log")).unwrap();
    let journal: &dyn Storage = &journal;
    let sql = SqlStorage::open(&url).unwrap();
    let sql: &dyn Storage = &sql;
    let (id, direction) = sql.find_study("tiny-ppo").unwrap().unwrap();
    assert_eq!(direction, Direction::Maximize);
    assert_eq!(
        sql.study_user_attrs(id).unwrap(),
        journal.study_user_attrs(0).unwrap()
    );
    let want = journal.trials(0).unwrap();
    let got = sql.trials(id).unwrap();
    assert_eq!(got.len(), want.len());
    for (w, g) in want.iter().zip(&got) {
        assert_eq!(content(g), content(w), "trial {}", w.number);
    }
    // Extended by a TPE search of ours, which the next reader sees in order.
    let study = Study::builder()
        .name("tiny-ppo")
        .direction(Direction::Maximize)
        .storage(SqlStorage::open(&url).unwrap())
        .sampler(TpeSampler::seeded(3))
        .load_if_exists(true)
        .build()
        .unwrap();
    study
        .optimize(
            |t| {
                let x = t.suggest_float("x", -10.0, 10.0)?;
                Ok(-x * x)
            },
            5,
            1,
        )
        .unwrap();
    let reread = SqlStorage::open(&url).unwrap();
    let reread: &dyn Storage = &reread;
    let trials = reread.trials(id).unwrap();
    // Five trials run: the one Optuna enqueued, then four new ones.
    assert_eq!(trials.len(), want.len() + 4);
    let numbers: Vec<usize> = trials.iter().map(|t| t.number).collect();
    assert_eq!(numbers, (0..want.len() + 4).collect::<Vec<_>>());
    assert!(trials.iter().all(|t| t.state != TrialState::Waiting));
    // The waiting trial Optuna enqueued is the first our study ran, with its fixed parameter.
    let waiting = want
        .iter()
        .find(|t| t.state == TrialState::Waiting)
        .unwrap();
    let ran = &trials[waiting.number];
    assert_eq!(ran.state, TrialState::Complete);
    assert_eq!(
        json!(ran.params["x"]),
        waiting.system_attrs["fixed_params"]["x"]
    );
}

#[test]
fn bad_addresses_and_foreign_databases_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/a.db");
    let cases = [
        (format!("sqlite:///{}", missing.display()), "does not exist"),
        ("mysql://u:secret@h/db".to_string(), "not supported"),
        ("sqlite://study.db".to_string(), "three slashes"),
        ("postgresql://u:secret@127.0.0.1:1/db".to_string(), "u:***@"),
    ];
    for (url, reason) in cases {
        let e = SqlStorage::open(&url).unwrap_err().to_string();
        assert!(e.contains(reason), "{url}: {e}");
        assert!(!e.contains("secret"), "{e}");
    }
    // A file that is no database, and a database of something else.
    let text = dir.path().join("notes.db");
    std::fs::write(
        &text,
        "not a database, just text that is long enough to be a header",
    )
    .unwrap();
    let e = SqlStorage::open(&format!("sqlite:///{}", text.display())).unwrap_err();
    assert!(e.to_string().contains("notes.db"), "{e}");
    let other = dir.path().join("other.db");
    let c = rusqlite::Connection::open(&other).unwrap();
    c.execute_batch("CREATE TABLE studies (id INTEGER)")
        .unwrap();
    drop(c);
    let e = SqlStorage::open(&format!("sqlite:///{}", other.display())).unwrap_err();
    assert!(e.to_string().contains("no Optuna schema"), "{e}");
}
