//! Learning curves: a run's training return and success rate (from `progress.csv`) and its
//! deterministic evaluations (from `evaluations.csv`) over environment steps (Figure 6.8);
//! a staged run's success and fall rates over steps and wall time.

use crate::{FONT, PlotError, Result, plot_error, save_png};
use plotters::prelude::*;
use ppo::RunDir;
use ppo::learning_curve::{StagePoint, StagedCurves};
use ppo::recipe::StagedRun;
use ppo::run_dir::CurvePoint;
use std::path::Path;

/// A run's learning curves.
#[derive(Clone, Debug, PartialEq)]
pub struct RunCurves {
    /// The legend label.
    pub label: String,
    /// Per update: the last 100 training episodes.
    pub training: Vec<CurvePoint>,
    /// Per evaluation: the deterministic policy.
    pub evaluation: Vec<CurvePoint>,
}

impl RunCurves {
    /// Reads a run directory's `progress.csv` and `evaluations.csv`.
    pub fn read(run: &Path, label: &str) -> Result<RunCurves> {
        let run = RunDir::new(run);
        Ok(RunCurves {
            label: label.into(),
            training: run.training_curve().map_err(PlotError::Input)?,
            evaluation: run.evaluation_curve().map_err(PlotError::Input)?,
        })
    }
}

/// Draws the runs' curves — return above, success rate below; training as lines,
/// evaluations as dots — into a PNG at `out`.
pub fn draw_learning_curves(runs: &[RunCurves], out: &Path) -> Result<()> {
    let all = || {
        runs.iter()
            .flat_map(|r| r.training.iter().chain(&r.evaluation))
    };
    let max_steps = all().map(|p| p.steps).fold(1.0, f64::max);
    let (mut lo, mut hi) = all().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
        (lo.min(p.mean_return), hi.max(p.mean_return))
    });
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3);
    save_png(out, (1000, 700), |root| {
        let (upper, lower) = root.split_vertically(370);
        let panels = [
            (&upper, "mean episode return", lo - pad, hi + pad),
            (&lower, "success rate", -0.02, 1.02),
        ];
        for (k, (area, title, y0, y1)) in panels.into_iter().enumerate() {
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .caption(title, (FONT, 20))
                .x_label_area_size(40)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..max_steps, y0..y1)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc("environment steps")
                .x_label_formatter(&|v| format!("{:.0}k", v / 1000.0))
                .label_style((FONT, 14))
                .draw()
                .map_err(plot_error)?;
            let value = |p: &CurvePoint| if k == 0 { p.mean_return } else { p.success };
            for (i, run) in runs.iter().enumerate() {
                let color = Palette99::pick(i).to_rgba();
                chart
                    .draw_series(LineSeries::new(
                        run.training.iter().map(|p| (p.steps, value(p))),
                        color.stroke_width(2),
                    ))
                    .map_err(plot_error)?
                    .label(format!("{} (training)", run.label))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                chart
                    .draw_series(
                        run.evaluation
                            .iter()
                            .map(|p| Circle::new((p.steps, value(p)), 4, color.filled())),
                    )
                    .map_err(plot_error)?
                    .label(format!("{} (evaluation)", run.label))
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
            }
            crate::draw_legend(&mut chart, SeriesLabelPosition::LowerRight, 13)?;
        }
        Ok(())
    })
}

/// Draws [`draw_staged_curves`] of a staged run's logs.
pub fn draw_staged_run(run: &StagedRun, out: &Path) -> Result<()> {
    draw_staged_curves(&run.curves().map_err(PlotError::Input)?, out)
}

/// Draws a staged run's success and fall rates (rows) against environment steps and wall
/// time (columns) into a PNG at `out`: the training episodes as lines, the evaluations as
/// dots, a thick vertical line where each stage after the first begins.
pub fn draw_staged_curves(curves: &StagedCurves, out: &Path) -> Result<()> {
    let points = || curves.training.iter().chain(&curves.evaluation);
    let max_steps = points().map(|p| p.steps).fold(1.0, f64::max);
    // Wall time in minutes for runs under two hours, else in hours.
    let max_wall = points()
        .map(|p| p.wall_s)
        .filter(|s| s.is_finite())
        .fold(1.0, f64::max);
    let (unit, unit_name) = if max_wall < 7200.0 {
        (60.0, "minutes on 2 cores")
    } else {
        (3600.0, "hours on 2 cores")
    };
    let millions = max_steps >= 1e6;
    let starts: Vec<&StagePoint> = (1..curves.stages.len())
        .filter_map(|s| curves.training.iter().find(|p| p.stage == s))
        .collect();
    save_png(out, (1200, 800), |root| {
        let panels = root.split_evenly((2, 2));
        for (k, area) in panels.iter().enumerate() {
            let (fall, wall) = (k >= 2, k % 2 == 1);
            let x = |p: &StagePoint| if wall { p.wall_s / unit } else { p.steps };
            let y = |p: &StagePoint| if fall { p.fall } else { p.success };
            let title = match (fall, wall) {
                (false, false) => "success rate against steps",
                (false, true) => "success rate against wall time",
                (true, false) => "fall rate against steps",
                (true, true) => "fall rate against wall time",
            };
            let x_max = if wall { max_wall / unit } else { max_steps };
            let mut chart = ChartBuilder::on(area)
                .margin(12)
                .caption(title, (FONT, 18))
                .x_label_area_size(36)
                .y_label_area_size(50)
                .build_cartesian_2d(0.0..x_max, -0.02..1.02)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc(if wall { unit_name } else { "environment steps" })
                .x_label_formatter(&|v| match (wall, millions) {
                    (true, _) if max_wall / unit >= 10.0 => format!("{v:.0}"),
                    (true, _) => format!("{v:.2}"),
                    (false, true) => format!("{:.1}M", v / 1e6),
                    (false, false) => format!("{:.0}k", v / 1e3),
                })
                .label_style((FONT, 13))
                .draw()
                .map_err(plot_error)?;
            for start in &starts {
                let line = [(x(start), -0.02), (x(start), 1.02)];
                chart
                    .draw_series(LineSeries::new(line, BLACK.stroke_width(2)))
                    .map_err(plot_error)?;
            }
            let finite = |p: &&StagePoint| x(p).is_finite() && y(p).is_finite();
            let training = curves.training.iter().filter(finite);
            chart
                .draw_series(LineSeries::new(training.map(|p| (x(p), y(p))), BLUE))
                .map_err(plot_error)?
                .label("training episodes (last 100)")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
            let evaluations = curves.evaluation.iter().filter(finite);
            chart
                .draw_series(evaluations.map(|p| Circle::new((x(p), y(p)), 3, RED.filled())))
                .map_err(plot_error)?
                .label("evaluations (deterministic)")
                .legend(|(x, y)| Circle::new((x + 10, y), 3, RED.filled()));
            // Success rises and falls drop as a run learns: the legend goes where the late data is not.
            let corner = match fall {
                true => SeriesLabelPosition::UpperRight,
                false => SeriesLabelPosition::LowerRight,
            };
            crate::draw_legend(&mut chart, corner, 12)?;
        }
        Ok(())
    })
}
