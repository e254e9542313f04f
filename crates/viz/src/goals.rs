//! The goal poses of a scenario set coloured by how long each approach took to reach them,
//! one panel per approach (thesis Figures 6.3 and 6.5): successes on a logarithmic colour
//! scale, falls red, timeouts black, collisions cyan, simulation blow-ups magenta.

use crate::{FONT, Result, plot_error, save_png};
use env::Outcome;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;
use walk::Pose2;

const FALL: RGBColor = RGBColor(220, 20, 20);
const TIMEOUT: RGBColor = BLACK;
const COLLISION: RGBColor = RGBColor(0, 200, 220);
/// A goal whose episode ended in a simulation blow-up.
const BLOW_UP: RGBColor = RGBColor(255, 0, 255);

/// One goal and what became of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GoalResult {
    /// The goal pose, in the frame the robot starts in.
    pub goal: Pose2,
    /// How the episode ended.
    pub outcome: Outcome,
    /// The walking time [s].
    pub time: f64,
}

/// One panel: an approach's results on every goal of the set.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalPanel {
    /// The panel's title (the approach and its environment).
    pub title: String,
    /// One entry per scenario.
    pub goals: Vec<GoalResult>,
}

/// The logarithmic colour scale: the range of success times over all panels [s].
fn time_range(panels: &[GoalPanel]) -> (f64, f64) {
    let times = || {
        panels
            .iter()
            .flat_map(|p| &p.goals)
            .filter(|g| g.outcome == Outcome::Success)
            .map(|g| g.time)
    };
    let lo = times().fold(f64::INFINITY, f64::min);
    let hi = times().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() {
        (lo, hi.max(lo * 1.5))
    } else {
        (1.0, 100.0)
    }
}

/// The colour of one goal on the scale `(lo, hi)`.
fn color(goal: &GoalResult, (lo, hi): (f64, f64)) -> RGBColor {
    match goal.outcome {
        Outcome::Success => ViridisRGB::get_color(
            ((goal.time.ln() - lo.ln()) / (hi.ln() - lo.ln())).clamp(0.0, 1.0),
        ),
        Outcome::Fall => FALL,
        Outcome::Timeout => TIMEOUT,
        Outcome::Collision => COLLISION,
        Outcome::BlowUp => BLOW_UP,
    }
}

/// Draws the panels side by side with a shared colour bar into a PNG at `out` (each panel
/// 420 pixels wide).
pub fn draw_goal_times(panels: &[GoalPanel], title: &str, out: &Path) -> Result<()> {
    let scale = time_range(panels);
    let (mut x0, mut x1, mut y0, mut y1) = (-0.5f64, 0.5f64, -0.5f64, 0.5f64);
    for g in panels.iter().flat_map(|p| &p.goals) {
        (x0, x1) = (x0.min(g.goal.x), x1.max(g.goal.x));
        (y0, y1) = (y0.min(g.goal.y), y1.max(g.goal.y));
    }
    // A square view around every goal, padded by an arrow's length.
    let half = 0.5 * (x1 - x0).max(y1 - y0) + 0.25;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (xs, ys) = ((cx - half)..(cx + half), (cy - half)..(cy + half));
    let panel_px = 420u32;
    let bar_px = 110u32;
    let width = panel_px * panels.len().max(1) as u32 + bar_px;
    save_png(out, (width, panel_px + 70), |root| {
        let root = root.titled(title, (FONT, 20)).map_err(plot_error)?;
        let (left, bar) = root.split_horizontally(width - bar_px);
        let areas = left.split_evenly((1, panels.len().max(1)));
        for (panel, area) in panels.iter().zip(&areas) {
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .caption(&panel.title, (FONT, 15))
                .x_label_area_size(28)
                .y_label_area_size(36)
                .build_cartesian_2d(xs.clone(), ys.clone())
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_label_formatter(&|v| format!("{:.1}", v + 0.0))
                .y_label_formatter(&|v| format!("{:.1}", v + 0.0))
                .label_style((FONT, 12))
                .draw()
                .map_err(plot_error)?;
            // Successes first, so that the rarer failures are drawn on top.
            let mut goals: Vec<&GoalResult> = panel.goals.iter().collect();
            goals.sort_by_key(|g| g.outcome != Outcome::Success);
            for g in goals {
                let c = color(g, scale);
                let (s, co) = g.goal.theta.sin_cos();
                let tip = (g.goal.x + 0.15 * co, g.goal.y + 0.15 * s);
                chart
                    .draw_series([
                        PathElement::new(vec![(g.goal.x, g.goal.y), tip], c.stroke_width(2))
                            .into_dyn(),
                        Circle::new(tip, 2, c.filled()).into_dyn(),
                    ])
                    .map_err(plot_error)?;
            }
        }
        draw_color_bar(&bar, scale)
    })
}

/// The colour bar: success time on the logarithmic scale, then the failure colours.
fn draw_color_bar(
    area: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    (lo, hi): (f64, f64),
) -> Result<()> {
    let (l0, l1) = (lo.ln(), hi.ln());
    let mut chart = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(90)
        .margin_right(8)
        .caption("time [s]", (FONT, 13))
        .build_cartesian_2d(0.0..2.4, l0..l1)
        .map_err(plot_error)?;
    // Ticks at 1-2-5 steps of each decade inside the range.
    let ticks: Vec<f64> = (-2..=3)
        .flat_map(|e| [1.0, 2.0, 5.0].map(|m| m * 10f64.powi(e)))
        .filter(|t| (lo..=hi).contains(t))
        .collect();
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .disable_y_axis()
        .draw()
        .map_err(plot_error)?;
    chart
        .draw_series(ticks.iter().flat_map(|t| {
            [
                PathElement::new(vec![(1.0, t.ln()), (1.2, t.ln())], BLACK).into_dyn(),
                Text::new(
                    format!("{t}"),
                    (1.3, t.ln()),
                    TextStyle::from((FONT, 12).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
                )
                .into_dyn(),
            ]
        }))
        .map_err(plot_error)?;
    let steps = 64;
    chart
        .draw_series((0..steps).map(|k| {
            let a = l0 + (l1 - l0) * f64::from(k) / f64::from(steps);
            let b = l0 + (l1 - l0) * f64::from(k + 1) / f64::from(steps);
            let c = ViridisRGB::get_color((f64::from(k) + 0.5) / f64::from(steps));
            Rectangle::new([(0.0, a), (1.0, b)], c.filled())
        }))
        .map_err(plot_error)?;
    let (_, h) = area.dim_in_pixel();
    for (k, (name, c)) in [
        ("fall", FALL),
        ("timeout", TIMEOUT),
        ("collision", COLLISION),
        ("blow-up", BLOW_UP),
    ]
    .into_iter()
    .enumerate()
    {
        let y = h as i32 - 80 + 22 * k as i32;
        area.draw(&Rectangle::new([(8, y), (22, y + 12)], c.filled()))
            .map_err(plot_error)?;
        area.draw(&Text::new(name, (28, y), (FONT, 12)))
            .map_err(plot_error)?;
    }
    Ok(())
}
