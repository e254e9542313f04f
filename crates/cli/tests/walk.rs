//! `cli walk` draws the plan in both modes and, with --physics, prints the gap of every step.

mod common;

use common::cli;
use std::path::Path;

fn is_png(path: &Path) -> bool {
    std::fs::read(path).is_ok_and(|b| b.len() > 1000 && b.starts_with(b"\x89PNG"))
}

#[test]
fn walk_draws_both_modes_and_prints_the_gap_per_step_with_physics() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let steps = "0.05,0,0;0.05,0,0;0.05,0.02,0.1;0.05,0,0.1";
    let (ok, out, err) = cli(d, &["walk", "--steps", steps, "--out", "plan.png"]);
    assert!(ok, "{err}");
    assert!(
        is_png(&d.join("plan.png")) && !out.contains("| step |"),
        "{out}"
    );

    let (ok, out, err) = cli(
        d,
        &["walk", "--steps", steps, "--physics", "--out", "sim.png"],
    );
    assert!(ok, "{err}");
    assert!(is_png(&d.join("sim.png")));
    // One row per landing, each with three finite errors within a few centimetres.
    let rows: Vec<Vec<f64>> = out
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| step"))
        .map(|l| {
            l.split('|')
                .skip(4)
                .filter_map(|c| c.trim().parse().ok())
                .collect()
        })
        .collect();
    assert!(rows.len() >= 4, "{out}");
    for r in &rows {
        assert_eq!(r.len(), 3, "{out}");
        assert!(r.iter().all(|v| v.abs() < 0.1), "{out}");
    }

    let (ok, _, err) = cli(
        d,
        &[
            "walk",
            "--velocity",
            "0.1,0,0.2",
            "--seconds",
            "2",
            "--out",
            "v.png",
        ],
    );
    assert!(ok, "{err}");
    assert!(is_png(&d.join("v.png")));

    for (args, expect) in [
        (vec!["walk", "--steps", "0.1,0"], "\"0.1,0\": 2 values"),
        (
            vec!["walk", "--velocity", "0.1,0,0", "--seconds", "-1"],
            "--velocity",
        ),
        (vec!["walk", "--steps", "0.1,0,nan"], "not a finite number"),
    ] {
        let (ok, _, err) = cli(d, &args);
        assert!(
            !ok && err.contains(expect) && !err.contains("panicked"),
            "{args:?}: {err}"
        );
    }
}
