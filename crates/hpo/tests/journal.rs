//! The journal storage: reloading, malformed and cut lines, several writers (threads and
//! processes) and resuming after a kill. Child processes are this test binary re-run on the
//! ignored test `child_entry` with the role in environment variables.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use hpo::storage::JournalOp;
use hpo::{
    Direction, Error, JournalStorage, MedianPruner, RandomSampler, Storage, Study, TpeSampler,
    TrialError, TrialState,
};
use serde_json::json;

fn open_study(path: &Path, name: &str) -> Study {
    Study::builder()
        .name(name)
        .storage(JournalStorage::open(path).unwrap())
        .sampler(RandomSampler::new(7))
        .load_if_exists(true)
        .build()
        .unwrap()
}

fn spawn_child(role: &str, journal: &Path, tag: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args([
            "child_entry",
            "--exact",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("HPO_CHILD_ROLE", role)
        .env("HPO_CHILD_JOURNAL", journal)
        .env("HPO_CHILD_TAG", tag)
        // The child's test harness would print its own summary among the parent's.
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

/// Not a test of its own: the body of the child processes of the tests below.
#[test]
#[ignore = "run by the multi-process tests as a child process"]
fn child_entry() {
    let (Ok(role), Ok(journal)) = (
        std::env::var("HPO_CHILD_ROLE"),
        std::env::var("HPO_CHILD_JOURNAL"),
    ) else {
        return;
    };
    let journal = PathBuf::from(journal);
    let tag = std::env::var("HPO_CHILD_TAG").unwrap_or_default();
    let study = Study::builder()
        .name("shared")
        .storage(JournalStorage::open(&journal).unwrap())
        .sampler(RandomSampler::new(tag.len() as u64 + 100))
        .load_if_exists(true)
        .build()
        .unwrap();
    match role.as_str() {
        "append" => study
            .optimize(
                |t| {
                    let x = t.suggest_float("x", -1.0, 1.0)?;
                    t.set_user_attr("worker", json!(tag))?;
                    Ok(x * x)
                },
                40,
                2,
            )
            .unwrap(),
        "hang" => study
            .optimize(
                |t| {
                    let x = t.suggest_float("x", -1.0, 1.0)?;
                    if t.number() == 3 {
                        t.report(0.5, 0)?;
                        let mut ready = journal.as_os_str().to_owned();
                        ready.push(".ready");
                        std::fs::write(ready, "running").unwrap();
                        std::thread::sleep(Duration::from_secs(120));
                    }
                    Ok(x)
                },
                10,
                1,
            )
            .unwrap(),
        other => panic!("unknown child role {other}"),
    }
}

#[test]
fn two_processes_appending_lose_and_duplicate_no_trial() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("shared.log");
    let children = [
        spawn_child("append", &path, "a"),
        spawn_child("append", &path, "bb"),
    ];
    for mut c in children {
        assert!(c.wait().unwrap().success());
    }
    let study = open_study(&path, "shared");
    let trials = study.trials().unwrap();
    assert_eq!(trials.len(), 80);
    for (i, t) in trials.iter().enumerate() {
        assert_eq!(t.number, i);
        assert_eq!(t.state, TrialState::Complete, "trial {i}");
        assert!(t.params.contains_key("x"));
    }
    let by = |tag: &str| {
        trials
            .iter()
            .filter(|t| t.user_attrs["worker"] == tag)
            .count()
    };
    assert_eq!((by("a"), by("bb")), (40, 40));
    // In the file itself: one trial-creation line (op code 4) per trial and one final state
    // line (op code 6) each, so no worker's write was lost or written twice.
    let text = std::fs::read_to_string(&path).unwrap();
    let ops = |code: u64| {
        text.lines()
            .filter_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
            .filter(|v| v["op_code"] == code)
            .count()
    };
    assert_eq!((ops(4), ops(6)), (80, 80));
}

#[test]
fn threads_with_their_own_storage_objects_share_one_journal() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("threads.log");
    std::thread::scope(|s| {
        for k in 0..4u64 {
            let path = path.clone();
            s.spawn(move || {
                let study = Study::builder()
                    .name("threads")
                    .storage(JournalStorage::open(&path).unwrap())
                    .sampler(RandomSampler::new(k))
                    .load_if_exists(true)
                    .build()
                    .unwrap();
                study
                    .optimize(
                        |t| t.suggest_float("x", 0.0, 1.0).map_err(Into::into),
                        15,
                        1,
                    )
                    .unwrap();
            });
        }
    });
    let trials = open_study(&path, "threads").trials().unwrap();
    assert_eq!(trials.len(), 60);
    assert!(
        trials
            .iter()
            .all(|t| t.state == TrialState::Complete && t.params.len() == 1)
    );
}

#[test]
fn a_study_killed_mid_trial_resumes_with_that_trial_failed() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("killed.log");
    let ready = dir.path().join("killed.log.ready");
    let mut child = spawn_child("hang", &path, "k");
    let start = Instant::now();
    while !ready.exists() {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "child never reached trial 3"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();

    let study = open_study(&path, "shared");
    let trials = study.trials().unwrap();
    assert_eq!(trials.len(), 4);
    for t in &trials[..3] {
        assert_eq!(t.state, TrialState::Complete);
    }
    let killed = &trials[3];
    assert_eq!(killed.state, TrialState::Fail);
    assert!(
        killed.system_attrs["fail_reason"]
            .as_str()
            .unwrap()
            .contains("died")
    );
    assert_eq!(killed.intermediate_values.get(&0), Some(&0.5));
    assert!(killed.params.contains_key("x"));

    study
        .optimize(
            |t| t.suggest_float("x", -1.0, 1.0).map_err(Into::into),
            2,
            1,
        )
        .unwrap();
    let trials = study.trials().unwrap();
    assert_eq!(trials.len(), 6);
    assert_eq!(trials[4].state, TrialState::Complete);
    assert_eq!(trials[5].state, TrialState::Complete);
}

#[test]
fn a_journal_written_here_reloads_to_the_same_study() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.log");
    let study = Study::builder()
        .name("roundtrip")
        .direction(Direction::Maximize)
        .storage(JournalStorage::open(&path).unwrap())
        .sampler(TpeSampler::seeded(3))
        .pruner(MedianPruner {
            n_startup_trials: 2,
            ..MedianPruner::default()
        })
        .build()
        .unwrap();
    study
        .set_user_attr("purpose", json!({"test": [1, 2.5, "x"]}))
        .unwrap();
    study
        .optimize(
            |t| {
                let lr = t.suggest_float_log("lr", 1e-5, 1e-1)?;
                let n = t.suggest_int_step("n", 16, 512, 16)?;
                let act = t.suggest_categorical("act", &["tanh", "relu"])?;
                let g = t.suggest_float_step("g", 0.9, 0.999, 0.001)?;
                t.set_user_attr("note", json!(format!("trial {}", t.number())))?;
                if t.number() % 7 == 6 {
                    return Err(TrialError::failed("deliberate failure"));
                }
                let score = -(lr.log10() + 3.0).powi(2) + n as f64 / 512.0 + g;
                for step in 0..3 {
                    t.report(
                        score - 1.0 + step as f64 * 0.5 + if step == 1 { f64::NAN } else { 0.0 },
                        step,
                    )?;
                    if t.should_prune()? {
                        return Err(TrialError::Pruned);
                    }
                }
                Ok(if act == "relu" { score } else { score - 0.1 })
            },
            20,
            1,
        )
        .unwrap();
    let before = study.trials().unwrap();
    assert!(before.iter().any(|t| t.state == TrialState::Fail));
    assert!(
        before
            .iter()
            .any(|t| t.intermediate_values.values().any(|v| v.is_nan()))
    );

    let reopened: Arc<dyn Storage> = Arc::new(JournalStorage::open(&path).unwrap());
    let again = Study::builder()
        .name("roundtrip")
        .direction(Direction::Maximize)
        .shared_storage(Arc::clone(&reopened))
        .load_if_exists(true)
        .build()
        .unwrap();
    let after = again.trials().unwrap();
    // NaN != NaN, so compare the debug text, which shows NaN as NaN.
    assert_eq!(format!("{after:?}"), format!("{before:?}"));
    assert_eq!(
        format!("{:?}", again.best_trial().unwrap()),
        format!("{:?}", study.best_trial().unwrap())
    );
    assert_eq!(
        reopened.study_user_attrs(again.study_id()).unwrap()["purpose"],
        json!({"test": [1, 2.5, "x"]})
    );
    // Loading under the wrong direction or creating a duplicate is refused.
    let wrong = Study::builder()
        .name("roundtrip")
        .shared_storage(Arc::clone(&reopened))
        .load_if_exists(true)
        .build();
    assert!(matches!(wrong, Err(Error::DirectionMismatch { .. })));
    let dup = Study::builder()
        .name("roundtrip")
        .direction(Direction::Maximize)
        .shared_storage(reopened)
        .build();
    assert!(matches!(dup, Err(Error::StudyExists(_))));
}

const GOOD: [&str; 2] = [
    r#"{"op_code":0,"worker_id":"w","study_name":"s","directions":[1]}"#,
    r#"{"op_code":4,"worker_id":"w","study_id":0,"datetime_start":"2026-01-01T00:00:00.000000"}"#,
];

#[test]
fn malformed_journal_lines_give_an_error_naming_the_line() {
    let dir = tempfile::tempdir().unwrap();
    for (bad, reason) in [
        // (A line cut short, JSON ending early, is a killed writer's fragment and skipped:
        // see the next test.)
        (r#"{"op_code":5,,"worker_id":"w"}"#, "not JSON"),
        (r#"{"op_code":42,"worker_id":"w"}"#, "unknown op_code 42"),
        (
            r#"{"op_code":5,"worker_id":"w","trial_id":0,"param_name":"x","param_value_internal":1.0,"distribution":"{\"name\": \"FloatDistribution\", \"attributes\": {\"step\": null, \"low\": 2.0, \"high\": 1.0, \"log\": false}}"}"#,
            "above high",
        ),
        (
            r#"{"op_code":7,"worker_id":"w","trial_id":0,"step":"one","intermediate_value":1}"#,
            "`step`",
        ),
    ] {
        let path = dir.path().join("bad.log");
        std::fs::write(
            &path,
            format!("{}\n{}\n{bad}\n{}\n", GOOD[0], GOOD[1], GOOD[1]),
        )
        .unwrap();
        let err = JournalStorage::open(&path).unwrap_err();
        let Error::MalformedJournal { line, .. } = &err else {
            panic!("expected a malformed-journal error, got {err}")
        };
        assert_eq!(*line, 3);
        let text = err.to_string();
        assert!(text.contains("line 3") && text.contains(reason), "{text}");
        assert!(text.contains("bad.log"), "{text}");
    }
}

#[test]
fn a_cut_last_line_is_ignored_and_closed_by_the_next_write() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.log");
    let cut = r#"{"op_code":6,"worker_id":"w","trial_id":0,"sta"#;
    std::fs::write(&path, format!("{}\n{}\n{cut}", GOOD[0], GOOD[1])).unwrap();
    let storage = JournalStorage::open(&path).unwrap();
    let as_dyn: &dyn Storage = &storage;
    assert_eq!(as_dyn.trials(0).unwrap()[0].state, TrialState::Running);
    as_dyn
        .commit(JournalOp::SetIntermediate {
            trial_id: 0,
            step: 0,
            value: 1.5,
        })
        .unwrap();
    // Nothing is overwritten: the fragment is closed and kept, the new line follows it.
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains(&format!("{cut}\n")), "{text}");
    assert_eq!(text.lines().count(), 4);
    let reread = JournalStorage::open(&path).unwrap();
    let reread: &dyn Storage = &reread;
    assert_eq!(reread.trials(0).unwrap()[0].intermediate_values[&0], 1.5);
}

#[test]
fn a_stale_lock_is_broken_after_the_grace_period() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("locked.log");
    std::fs::write(&path, format!("{}\n", GOOD[0])).unwrap();
    // A writer died holding the lock.
    #[cfg(unix)]
    std::os::unix::fs::symlink(&path, dir.path().join("locked.log.lock")).unwrap();
    let storage = JournalStorage::open(&path)
        .unwrap()
        .with_grace_period(Duration::from_millis(200));
    let s: &dyn Storage = &storage;
    s.commit(JournalOp::CreateTrial {
        study_id: 0,
        datetime_start: None,
        template: None,
        limit: None,
    })
    .unwrap();
    assert_eq!(s.trials(0).unwrap().len(), 1);
    assert!(!dir.path().join("locked.log.lock").exists());
}

/// The committed footstep2d search (`docs/hpo/footstep2d-study.log`, 30 trials of `cli hpo`)
/// replays to the study its best configuration came from, and TPE, multivariate as `cli hpo`
/// runs it and independent, suggests a next trial from that history inside every distribution.
#[test]
fn the_committed_footstep2d_study_replays_and_tpe_continues_it() {
    use hpo::sampler::Context;
    use hpo::sampler::tpe::TpeOptions;
    use hpo::{FrozenTrial, ParamValue, Sampler};

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("study.log");
    // Relative to the package, where cargo runs its tests: an `env!("CARGO_MANIFEST_DIR")`
    // path names the checkout that built the binary, and a target directory shared by two
    // clones hands one's binary to the other (the cause of this test's earlier failures).
    let committed = PathBuf::from("../../docs/hpo/footstep2d-study.log");
    let log = std::fs::read(&committed).unwrap_or_else(|e| panic!("{}: {e}", committed.display()));
    std::fs::write(&path, log).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let study = Study::builder()
        .name("footstep2d-s3")
        .direction(Direction::Maximize)
        .storage(JournalStorage::open(&path).unwrap())
        .sampler(RandomSampler::new(1))
        .load_if_exists(true)
        .build()
        .unwrap();
    let trials = study.trials().unwrap();
    let count = |s: TrialState| trials.iter().filter(|t| t.state == s).count();
    assert_eq!(trials.len(), 30);
    assert_eq!(
        (count(TrialState::Complete), count(TrialState::Pruned)),
        (24, 6)
    );
    let best = study.best_trial().unwrap().unwrap();
    // docs/hpo/footstep2d-best.toml
    assert_eq!(best.number, 22);
    assert_eq!(
        best.param("learning_rate"),
        Some(ParamValue::Float(0.0011703980978303218))
    );

    let space = trials[0].distributions.clone();
    assert_eq!(space.len(), 12);
    let mut history = trials.clone();
    let me = FrozenTrial::new(30, 30, TrialState::Running);
    history.push(Arc::new(me.clone()));
    let ctx = Context {
        direction: Direction::Maximize,
        trials: &history,
    };
    for multivariate in [true, false] {
        let tpe = TpeSampler::new(TpeOptions {
            multivariate,
            seed: Some(3),
            ..TpeOptions::default()
        });
        let relative_space = tpe.infer_relative_search_space(&ctx, &me);
        let relative = tpe.sample_relative(&ctx, &me, &relative_space).unwrap();
        assert_eq!(relative.len(), if multivariate { 12 } else { 0 });
        for (name, d) in &space {
            let v = match relative.get(name) {
                Some(&v) => v,
                None => tpe.sample_independent(&ctx, &me, name, d).unwrap(),
            };
            assert!(d.contains(v), "{name} = {v} outside {d:?}");
        }
    }
}

/// With heartbeats on, a running trial beats while its objective runs; a trial of another
/// host whose last beat is older than the grace period is failed when the next trial starts,
/// one with a fresh beat is left running, and one of a dead process on this machine is failed
/// at once, beat or not — unless it ran in another process-id space (a container with the
/// same host name), where its pid means nothing here.
#[test]
fn heartbeats_let_any_worker_fail_a_dead_workers_trial() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("beats.log");
    let study = || {
        Study::builder()
            .name("beats")
            .storage(JournalStorage::open(&path).unwrap())
            .heartbeat(Duration::from_millis(50), Duration::from_secs(5))
            .load_if_exists(true)
            .build()
            .unwrap()
    };
    let first = study();
    first
        .optimize(
            |t| {
                std::thread::sleep(Duration::from_millis(260));
                Ok(t.suggest_float("x", 0.0, 1.0)?)
            },
            1,
            1,
        )
        .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let beats = text.lines().filter(|l| l.contains("hpo:heartbeat")).count();
    assert!((4..=8).contains(&beats), "{beats} beats in 260 ms at 50 ms");

    // Two running trials of a worker on another host, one silent for a minute and one
    // beating; a beating one of a process on this machine that no longer exists; and a
    // beating one of a process with that host name in another container.
    let storage: &dyn hpo::Storage = &JournalStorage::open(&path).unwrap();
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    let here = std::fs::read_to_string("/proc/sys/kernel/hostname")
        .or_else(|_| std::fs::read_to_string("/etc/hostname"))
        .unwrap_or_default()
        .trim()
        .to_string();
    for (trial_id, last, worker) in [
        (1, now - 60.0, json!({"host": "elsewhere", "pid": 1})),
        (2, now, json!({"host": "elsewhere", "pid": 1})),
        (3, now, json!({"host": here, "pid": 999_999_999})),
        (
            4,
            now,
            json!({"host": here, "pid": 999_999_999, "pid_space": "b/pid:[1]"}),
        ),
    ] {
        storage
            .commit(JournalOp::CreateTrial {
                study_id: 0,
                datetime_start: None,
                template: None,
                limit: None,
            })
            .unwrap();
        for (key, value) in [
            ("hpo:worker", worker.clone()),
            ("hpo:heartbeat", serde_json::json!(last)),
        ] {
            storage
                .commit(JournalOp::SetTrialSystemAttr {
                    trial_id,
                    key: key.into(),
                    value,
                })
                .unwrap();
        }
    }
    let second = study();
    second
        .optimize(|t| Ok(t.suggest_float("x", 0.0, 1.0)?), 1, 1)
        .unwrap();
    let states: Vec<TrialState> = second.trials().unwrap().iter().map(|t| t.state).collect();
    assert_eq!(
        states,
        [
            TrialState::Complete,
            TrialState::Fail,
            TrialState::Running,
            TrialState::Fail,
            TrialState::Running,
            TrialState::Complete
        ]
    );
}

/// Workers capped at one total fill the study to exactly that many trials between them, each
/// taking trials as it frees up (two study handles on one journal, two threads each, up to
/// 5 trials per thread against a cap of 7); lifting the cap lets the study grow again.
#[test]
fn workers_capped_at_a_total_stop_there_together() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cap.log");
    let (a, b) = (open_study(&path, "cap"), open_study(&path, "cap"));
    let objective = |t: &mut hpo::Trial| {
        std::thread::sleep(Duration::from_millis(5));
        Ok(t.suggest_float("x", 0.0, 1.0)?)
    };
    std::thread::scope(|s| {
        for study in [&a, &b] {
            study.limit_trials(Some(7));
            s.spawn(move || study.optimize(objective, 5, 2).unwrap());
        }
    });
    let trials = a.trials().unwrap();
    assert_eq!(trials.len(), 7);
    assert!(trials.iter().all(|t| t.state == TrialState::Complete));
    assert!(matches!(a.ask(), Err(Error::TrialLimit(7))));
    a.limit_trials(None);
    a.optimize(objective, 2, 1).unwrap();
    assert_eq!(b.trials().unwrap().len(), 9);
}
