//! The binary refuses bad input with a one-line error and a non-zero exit, never a panic.

mod common;

use common::cli;
use std::path::Path;
use std::process::Command;

fn assert_refused(dir: &Path, args: &[&str], expect: &str) {
    let (ok, _, err) = cli(dir, args);
    assert!(!ok, "{args:?} succeeded");
    assert!(!err.contains("panicked"), "{args:?} panicked: {err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("no error line: {err}"));
    assert!(
        line.contains(expect),
        "{args:?}: {line:?} does not mention {expect:?}"
    );
}

#[test]
fn bad_scenario_files_actions_and_arguments_are_refused_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (ok, out, _) = cli(
        d,
        &["scenarios", "--n", "3", "--seed", "4", "--out", "set.json"],
    );
    assert!(ok && out.contains("wrote 3 scenarios"), "{out}");
    std::fs::write(d.join("ok.csv"), "0,0,0,0,0,0\n").unwrap();
    std::fs::write(d.join("short.csv"), "0,0,0,0,0,0\n1,2,3\n").unwrap();
    std::fs::write(d.join("word.csv"), "0,0,0,0,0,0\n0,0,zero,0,0,0\n").unwrap();
    std::fs::write(d.join("nan.csv"), "0,0,NaN,0,0,0\n").unwrap();
    std::fs::write(d.join("empty.csv"), "# nothing\n").unwrap();
    std::fs::write(
        d.join("broken.json"),
        "{\"format\": \"footstep-rl scenarios\",\n \"version\": 1,\n \"scenarios\": [}\n",
    )
    .unwrap();
    std::fs::write(
        d.join("inside.json"),
        r#"{"format": "footstep-rl scenarios", "version": 1, "scenarios": [{"goal": {"x": 1, "y": 0, "theta": 0}, "obstacles": [{"x": 1.1, "y": 0, "radius": 0.2}]}]}"#,
    )
    .unwrap();
    let replay = |set: &str, index: &str, actions: &str| -> Vec<String> {
        [
            "replay",
            "--scenarios",
            set,
            "--index",
            index,
            "--actions",
            actions,
        ]
        .map(String::from)
        .to_vec()
    };
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            replay("set.json", "0", "short.csv"),
            "short.csv: line 2: expected 6 values per row, found 3",
        ),
        (
            replay("set.json", "0", "word.csv"),
            "word.csv: line 2, column 3: \"zero\" is not a number",
        ),
        (
            replay("set.json", "0", "nan.csv"),
            "nan.csv: line 1, column 3: \"NaN\" is not a finite number",
        ),
        (
            replay("set.json", "0", "empty.csv"),
            "empty.csv: no actions",
        ),
        (replay("set.json", "0", "missing.csv"), "missing.csv"),
        (
            replay("set.json", "3", "ok.csv"),
            "holds 3 scenarios (indices 0 to 2); --index 3 is out of range",
        ),
        (
            replay("broken.json", "0", "ok.csv"),
            "broken.json: line 3, column",
        ),
        (
            replay("inside.json", "0", "ok.csv"),
            "inside.json: scenario 0, field obstacles[0]: the goal",
        ),
        (
            replay("nowhere.json", "0", "ok.csv"),
            "nowhere.json: No such file",
        ),
        (
            ["scenarios", "--n", "0", "--out", "x.json"]
                .map(String::from)
                .to_vec(),
            "--n 0",
        ),
        (
            ["scenarios", "--n", "100000000", "--out", "x.json"]
                .map(String::from)
                .to_vec(),
            "1 to 100000 scenarios",
        ),
        (
            ["bench", "footstep3d", "--envs", "1000000000"]
                .map(String::from)
                .to_vec(),
            "from 1 to 1024 environments",
        ),
        (
            [
                "train",
                "--envs",
                "100000000",
                "--steps",
                "10",
                "--out",
                "big",
            ]
            .map(String::from)
            .to_vec(),
            "n_envs",
        ),
    ];
    for (args, expect) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        assert_refused(d, &args, expect);
    }
    // clap's own errors for unknown values also exit non-zero without a panic.
    let (ok, _, err) = cli(
        d,
        &[
            "replay",
            "--env",
            "footstep9d",
            "--scenarios",
            "set.json",
            "--index",
            "0",
            "--actions",
            "ok.csv",
        ],
    );
    assert!(!ok && err.contains("invalid value 'footstep9d'"), "{err}");
}

#[test]
fn a_far_goal_and_an_empty_set_are_refused_and_a_far_but_bounded_goal_runs_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let set = |name: &str, scenarios: &str| {
        let text = format!(
            r#"{{"format": "footstep-rl scenarios", "version": 1, "scenarios": [{scenarios}]}}"#
        );
        std::fs::write(d.join(name), text).unwrap();
    };
    set("far.json", r#"{"goal": {"x": 1e9, "y": 0, "theta": 0}}"#);
    set("empty.json", "");
    set("edge.json", r#"{"goal": {"x": 64, "y": 64, "theta": 0}}"#);
    for (file, expect) in [
        (
            "far.json",
            "far.json: scenario 0, field goal.x: 1000000000 m is beyond the 64 m",
        ),
        (
            "empty.json",
            "empty.json: field scenarios: the set has no scenarios",
        ),
    ] {
        let args = ["eval", "--controller", "baseline", "--scenarios", file];
        assert_refused(d, &args, expect);
    }
    // The farthest goal a set may hold, driven by the baseline for the full 100 s, under an
    // address-space limit of 1 GiB: it times out instead of growing its buffers.
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1048576 && exec {} eval --controller baseline --scenarios edge.json",
            env!("CARGO_BIN_EXE_cli")
        ))
        .current_dir(d)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stdout}\n{stderr}");
    assert!(
        stdout.contains("| 1 | 0.000 | 1.000 |"),
        "one episode, timed out: {stdout}"
    );
}
