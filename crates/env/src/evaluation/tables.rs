//! The report's result tables in the layout of the thesis' Tables 6.1 and 6.2, with the
//! thesis' own figures as extra rows for comparison.

use super::{Summary, mean_std_cell};

/// One row of a results table.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The approach: a policy's path, the baseline's preset, or a thesis approach.
    pub approach: String,
    /// Where it ran.
    pub env: String,
    /// Success, timeout, fall, collision and blow-up rates; `None` where the source gives
    /// none.
    pub rates: [Option<f64>; 5],
    /// Mean and standard deviation of the success time [s].
    pub time: (f64, f64),
    /// Mean and standard deviation of the success steps.
    pub steps: (f64, f64),
    /// Mean success time over the baseline's in the same environment, if there is one.
    pub time_vs_baseline: Option<f64>,
    /// Whether the row is a baseline's (the others' times are compared with it).
    pub baseline: bool,
    /// Whether the row quotes the thesis.
    pub thesis: bool,
}

impl Row {
    /// A row of ours from an evaluation's summary.
    pub fn measured(approach: &str, env: &str, summary: &Summary, baseline: bool) -> Row {
        Row {
            approach: approach.into(),
            env: env.into(),
            rates: summary.rates.map(Some),
            time: summary.success_time,
            steps: summary.success_steps,
            time_vs_baseline: None,
            baseline,
            thesis: false,
        }
    }
}

/// The thesis' Tables 6.1 and 6.2: (obstacles, noise, approach, rates, time, steps). Its 2D
/// policy ran in the geometric model; its 3D policy and baseline in Webots.
type ThesisFigure = (
    bool,
    bool,
    &'static str,
    [Option<f64>; 4],
    (f64, f64),
    (f64, f64),
);

#[rustfmt::skip]
const THESIS: [ThesisFigure; 12] = [
    (false, false, "2D policy", [Some(1.0), Some(0.0), None, None], (2.27, 0.82), (4.45, 1.62)),
    (false, false, "3D policy", [Some(0.98), Some(0.0), Some(0.02), None], (6.07, 2.13), (11.92, 4.19)),
    (false, false, "baseline", [Some(0.96), Some(0.032), Some(0.008), None], (11.13, 4.95), (21.86, 9.72)),
    (false, true, "2D policy", [Some(1.0), Some(0.0), None, None], (2.92, 1.01), (5.72, 1.98)),
    (false, true, "3D policy", [Some(0.978), Some(0.0), Some(0.022), None], (6.35, 2.23), (12.46, 4.38)),
    (false, true, "baseline", [Some(0.91), Some(0.078), Some(0.012), None], (11.43, 5.11), (22.44, 10.03)),
    (true, false, "2D policy", [Some(0.968), Some(0.014), None, Some(0.018)], (4.43, 2.45), (8.70, 4.81)),
    (true, false, "3D policy", [Some(0.132), Some(0.842), Some(0.026), None], (48.95, 22.79), (96.11, 44.73)),
    (true, false, "baseline", [Some(0.666), Some(0.206), Some(0.128), None], (26.59, 23.04), (52.21, 45.23)),
    (true, true, "2D policy", [Some(0.98), Some(0.014), None, Some(0.006)], (6.54, 4.01), (12.85, 7.87)),
    (true, true, "3D policy", [Some(0.106), Some(0.876), Some(0.018), None], (55.78, 25.46), (109.51, 49.98)),
    (true, true, "baseline", [Some(0.694), Some(0.178), Some(0.128), None], (24.99, 20.65), (49.07, 40.54)),
];

/// The thesis' rows for a scenario kind (thesis §6.2, Tables 6.1 and 6.2), each policy's time
/// compared with the thesis' baseline.
pub fn thesis_rows(obstacles: bool, noise: bool) -> Vec<Row> {
    let figures: Vec<&ThesisFigure> = THESIS
        .iter()
        .filter(|f| f.0 == obstacles && f.1 == noise)
        .collect();
    let baseline_time = figures.iter().find(|f| f.2 == "baseline").map(|f| f.4.0);
    figures
        .into_iter()
        .map(|&(_, _, approach, rates, time, steps)| Row {
            approach: format!("thesis: {approach}"),
            env: if approach == "2D policy" {
                "2D model"
            } else {
                "Webots"
            }
            .into(),
            rates: [rates[0], rates[1], rates[2], rates[3], None],
            time,
            steps,
            time_vs_baseline: baseline_time
                .filter(|_| approach != "baseline")
                .map(|b| time.0 / b),
            baseline: approach == "baseline",
            thesis: true,
        })
        .collect()
}

/// Sets each non-baseline row's time ratio against the baseline row of the same environment.
pub fn compare_with_baseline(rows: &mut [Row]) {
    let baselines: Vec<(String, f64)> = rows
        .iter()
        .filter(|r| r.baseline)
        .map(|r| (r.env.clone(), r.time.0))
        .collect();
    for row in rows.iter_mut().filter(|r| !r.baseline) {
        row.time_vs_baseline = baselines
            .iter()
            .find(|(env, _)| *env == row.env)
            .map(|(_, t)| row.time.0 / t)
            .filter(|r| r.is_finite());
    }
}

/// The table as markdown; the collision column only where there are obstacles (as in the
/// thesis), the blow-up column only where a simulation blew up; thesis rows in italics.
pub fn markdown(rows: &[Row], obstacles: bool) -> String {
    let blow_ups = rows.iter().any(|r| r.rates[4].is_some_and(|b| b > 0.0));
    let mut columns = vec![0, 1, 2];
    let mut text = String::from("| approach | environment | success | timeout | fall |");
    if obstacles {
        columns.push(3);
        text += " collision |";
    }
    if blow_ups {
        columns.push(4);
        text += " blow-up |";
    }
    text += " success time [s] | success steps | time / baseline |\n|---|---|";
    text += &"---|".repeat(columns.len() + 3);
    text.push('\n');
    for row in rows {
        let cell = |c: String| {
            if row.thesis {
                format!(" *{c}* |")
            } else {
                format!(" {c} |")
            }
        };
        text.push('|');
        text += &cell(row.approach.clone());
        text += &cell(row.env.clone());
        for &k in &columns {
            text += &cell(row.rates[k].map_or("–".into(), |r| format!("{r:.3}")));
        }
        text += &cell(mean_std_cell(row.time, 2));
        text += &cell(mean_std_cell(row.steps, 2));
        text += &cell(
            row.time_vs_baseline
                .map_or("–".into(), |r| format!("{r:.2}")),
        );
        text.push('\n');
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_ratios_match_the_thesis_text() {
        // §6.2.1: the 3D policy took 54.5 % (no noise) and 55.5 % (noise) of the baseline's time.
        let ratio = |noise| {
            thesis_rows(false, noise)
                .iter()
                .find(|r| r.approach == "thesis: 3D policy")
                .and_then(|r| r.time_vs_baseline)
                .unwrap()
        };
        assert!((ratio(false) - 0.545).abs() < 0.001, "{}", ratio(false));
        assert!((ratio(true) - 0.555).abs() < 0.001, "{}", ratio(true));
    }

    #[test]
    fn the_collision_column_appears_only_with_obstacles() {
        let rows = thesis_rows(true, false);
        let with = markdown(&rows, true);
        let without = markdown(&thesis_rows(false, false), false);
        assert!(with.contains("collision") && !without.contains("collision"));
        let cells = |t: &str| t.lines().nth(2).unwrap().matches('|').count();
        assert_eq!(cells(&with), cells(&without) + 1);
        assert!(
            with.contains("| *0.968* | *0.014* | *–* | *0.018* | *4.43 ± 2.45* |"),
            "{with}"
        );
    }

    #[test]
    fn ratios_pair_rows_with_the_baseline_of_their_environment() {
        let row = |approach: &str, env: &str, time| Row {
            baseline: approach == "b",
            approach: approach.into(),
            env: env.into(),
            rates: [Some(1.0), Some(0.0), Some(0.0), Some(0.0), Some(0.0)],
            time: (time, 1.0),
            steps: (time * 2.0, 1.0),
            time_vs_baseline: None,
            thesis: false,
        };
        let mut rows = vec![
            row("p", "footstep2d", 2.0),
            row("p", "footstep3d", 6.0),
            row("b", "footstep2d", 8.0),
            row("b", "footstep3d", 12.0),
        ];
        compare_with_baseline(&mut rows);
        let ratios: Vec<Option<f64>> = rows.iter().map(|r| r.time_vs_baseline).collect();
        assert_eq!(ratios, [Some(0.25), Some(0.5), None, None]);
    }
}
