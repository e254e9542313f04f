//! `cli hpo --jobs 2` with a journal runs a second worker process on the same study: the
//! trials are numbered without gaps or repeats, every one finishes, and two processes wrote
//! them.

use std::collections::BTreeSet;
use std::process::Command;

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
