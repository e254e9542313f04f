//! `cli report` on small scenario sets with a tiny trained policy and the baseline: its tables
//! agree with direct `cli eval` runs of the same inputs, a rerun gives the same files, and
//! every figure is a PNG of sensible size.

mod common;

use common::{p, png_size, run_cli, train_tiny};
use std::collections::BTreeMap;
use std::path::Path;

/// The cells of the markdown table row whose first cell is `label`, after `skip` cells.
fn row_cells(text: &str, label: &str, skip: usize) -> Vec<String> {
    let line = text
        .lines()
        .find(|l| l.starts_with(&format!("| {label} |")))
        .unwrap_or_else(|| panic!("no row {label} in\n{text}"));
    line.trim_matches('|')
        .split('|')
        .skip(skip)
        .map(|c| c.trim().to_string())
        .collect()
}

/// The report's section of a set and noise setting: from its heading to the next heading.
fn section<'a>(report: &'a str, set: &str, noise: bool) -> &'a str {
    let start = report
        .find(&format!("obstacles: {set} "))
        .unwrap_or_else(|| panic!("no section for {set}"));
    let rest = &report[start..];
    let heading = if noise {
        "### With noise"
    } else {
        "### Without noise"
    };
    let from = rest.find(heading).unwrap();
    let body = &rest[from + heading.len()..];
    &body[..body.find("\n#").unwrap_or(body.len())]
}

/// `episodes.csv` rows of one evaluation, without the five columns naming the evaluation
/// (approach, environment, set, obstacles, noise): the columns of `cli eval --episodes-csv`.
fn report_episodes(dir: &Path, approach: &str, set: &str, noise: bool) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(dir.join("episodes.csv")).unwrap();
    reader
        .records()
        .map(Result::unwrap)
        .filter(|r| &r[0] == approach && &r[2] == set && r[4] == noise.to_string())
        .map(|r| r.iter().skip(5).map(str::to_string).collect())
        .collect()
}

fn eval_episodes(path: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(path).unwrap();
    reader
        .records()
        .map(|r| r.unwrap().iter().map(str::to_string).collect())
        .collect()
}

#[test]
fn report_tables_match_eval_and_reruns_are_identical() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let (plain, obstacles) = (d.join("plain.json"), d.join("crowded.json"));
    run_cli(&["scenarios", "--n", "10", "--seed", "5", "--out", p(&plain)]).unwrap();
    run_cli(&[
        "scenarios",
        "--n",
        "10",
        "--seed",
        "5",
        "--obstacles",
        "--out",
        p(&obstacles),
    ])
    .unwrap();
    let run = d.join("run");
    train_tiny(d, &run);

    let sets = format!("{},{}", p(&plain), p(&obstacles));
    let report = |out: &Path| {
        run_cli(&[
            "report",
            "--scenarios",
            &sets,
            "--policies",
            p(&run),
            "--baseline",
            "--paths",
            "0,3",
            "--out",
            p(out),
            "--quiet",
        ])
        .unwrap()
    };
    let (first, second) = (d.join("first"), d.join("second"));
    let printed = report(&first);
    // The policy (no obstacles) runs one set, the baseline both, each without and with noise.
    assert!(printed.starts_with("6 evaluations, 9 figures"), "{printed}");
    report(&second);
    let text = std::fs::read_to_string(first.join("report.md")).unwrap();

    let baseline = "baseline (tuned)";
    let policy = run.join("final");
    let cases = [
        (p(&policy), &plain, vec!["--policy", p(&run)]),
        (baseline, &plain, vec!["--controller", "baseline"]),
        (baseline, &obstacles, vec!["--controller", "baseline"]),
    ];
    for (label, set, controller) in &cases {
        for noise in [false, true] {
            let csv = d.join("eval.csv");
            let mut eval = vec!["eval", "--scenarios", p(set), "--episodes-csv", p(&csv)];
            eval.extend(controller);
            if noise {
                eval.push("--noise");
            }
            let table = run_cli(&eval).unwrap();
            let what = format!("{label} on {} (noise {noise})", set.display());
            // eval: approach | episodes | success | timeout | fall | collision | blow-up | time |
            // steps; report: approach | environment | success | timeout | fall | [collision] |
            // time | … (a blow-up column only where a simulation blew up: never in 2D).
            let suffix = if noise { " (noise)" } else { "" };
            let direct = row_cells(&table, &format!("{label} in footstep2d{suffix}"), 2);
            let with_collisions = *set == &obstacles;
            let reported = row_cells(section(&text, p(set), noise), label, 2);
            assert_eq!(reported[..3], direct[..3], "rates of {what}");
            if with_collisions {
                assert_eq!(reported[3], direct[3], "collision rate of {what}");
            }
            let time = if with_collisions { 4 } else { 3 };
            assert_eq!(direct[4], "0.000", "blow-ups of {what}");
            assert_eq!(reported[time], direct[5], "success time of {what}");
            assert_eq!(
                report_episodes(&first, label, p(set), noise),
                eval_episodes(&csv),
                "episodes of {what}"
            );
        }
    }
    // Every section quotes the thesis beside our rows.
    assert!(section(&text, p(&obstacles), true).contains("| *thesis: 2D policy* |"));

    // Determinism: the rerun's files are the same (the report names its own directory).
    for file in ["episodes.csv", "summary.json"] {
        assert_eq!(
            std::fs::read(first.join(file)).unwrap(),
            std::fs::read(second.join(file)).unwrap(),
            "{file} differs between runs"
        );
    }
    let second_text = std::fs::read_to_string(second.join("report.md")).unwrap();
    assert_eq!(
        text.replace(p(&first), "OUT"),
        second_text.replace(p(&second), "OUT")
    );

    let mut figures = BTreeMap::new();
    for entry in std::fs::read_dir(&first).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "png") {
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                text.contains(&format!("]({name})")),
                "{name} not in the report"
            );
            figures.insert(name, png_size(&path));
        }
    }
    let names: Vec<&str> = figures.keys().map(String::as_str).collect();
    assert_eq!(
        names,
        [
            "goals-crowded-noise.png",
            "goals-crowded.png",
            "goals-plain-noise.png",
            "goals-plain.png",
            "learning-no-obstacles.png",
            "paths-crowded-0.png",
            "paths-crowded-3.png",
            "paths-plain-0.png",
            "paths-plain-3.png",
        ]
    );
    for (name, (w, h)) in &figures {
        assert!(*w >= 500 && *h >= 400, "{name} is {w}×{h}");
    }
    // Two approaches run the plain set, one the crowded set: two panels side by side, one.
    assert!(figures["paths-plain-0.png"].0 > figures["paths-crowded-0.png"].0);
}

#[test]
fn report_rejects_inputs_it_cannot_use() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set.json");
    run_cli(&["scenarios", "--n", "3", "--out", p(&set)]).unwrap();
    let error = |args: &[&str]| {
        let mut all = vec!["report", "--scenarios", p(&set)];
        all.extend(args);
        format!("{:#}", run_cli(&all).unwrap_err())
    };
    assert!(error(&[]).contains("nothing to report"));
    let paths = error(&["--baseline", "--paths", "5"]);
    assert!(
        paths.contains("--paths 5") && paths.contains("3 scenarios"),
        "{paths}"
    );
    let envs = error(&["--baseline", "--envs", "pendulum"]);
    assert!(envs.contains("--envs pendulum"), "{envs}");
    let twice = error(&["--baseline", "--scenarios", p(&set)]);
    assert!(twice.contains("two sets are named set"), "{twice}");
}

/// `--config` sets the simulated robot of every footstep3d evaluation: its randomisation
/// changes the episodes and the report says what it ran.
#[test]
fn report_runs_footstep3d_with_the_options_of_a_config_file() {
    let dir = tempfile::tempdir().unwrap();
    let set = dir.path().join("set.json");
    run_cli(&["scenarios", "--n", "3", "--out", p(&set)]).unwrap();
    let randomised = dir.path().join("randomised.toml");
    std::fs::write(
        &randomised,
        "[env.footstep3d.randomisation]\nfriction = [0.2, 0.2]\nservo_gain_scale = [0.6, 0.6]\n",
    )
    .unwrap();
    let report = |name: &str, config: Option<&Path>| {
        let out = dir.path().join(name);
        let mut args = vec!["report", "--scenarios", p(&set), "--baseline"];
        args.extend(["--envs", "footstep3d", "--noise", "off", "--max-steps", "4"]);
        args.extend(["--paths", "--quiet", "--out", p(&out)]);
        if let Some(c) = config {
            args.extend(["--config", p(c)]);
        }
        run_cli(&args).unwrap();
        let text = std::fs::read_to_string(out.join("report.md")).unwrap();
        (
            text,
            std::fs::read_to_string(out.join("episodes.csv")).unwrap(),
        )
    };
    let (plain, plain_episodes) = report("plain", None);
    let (text, episodes) = report("randomised", Some(&randomised));
    assert!(!plain.contains("runs with these options"), "{plain}");
    assert!(
        text.contains("runs with these options") && text.contains("\"friction\":[0.2,0.2]"),
        "{text}"
    );
    assert!(text.contains("--config"), "the command line names the file");
    assert_ne!(episodes, plain_episodes, "other physics, other episodes");
}
