//! The top view of one footstep episode, as in the thesis' Figure 5.1: left and right
//! footsteps in two colours, the navigation poses as arrows, obstacles and ball, the ray
//! measurements from the last pose (with obstacles), the goal (green if reached, red if not) and a 1 m bar.

use crate::{FONT, Result, plot_error, save_png};
use env::Outcome;
use env::footstep::Scenario;
use env::footstep::rays::{NUM_RAYS, RAY_RANGE, cast_rays};
use plotters::coord::Shift;
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;
use walk::{Feet, Pose2};

/// The sole's length and width [m] (the Wolfgang-OP's foot plate).
const SOLE: (f64, f64) = (0.18, 0.106);
const LEFT: RGBColor = RGBColor(31, 119, 180);
const RIGHT: RGBColor = RGBColor(214, 39, 40);
const REACHED: RGBColor = RGBColor(44, 160, 44);
const PATH: RGBColor = RGBColor(148, 103, 189);
const CARROT: RGBColor = RGBColor(227, 119, 194);

/// What a classical planner had in mind at the last step, drawn under the episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanOverlay {
    /// Costmap cells as (x, y, cell size, cost in [0, 1]); zero-cost cells may be left out.
    pub cells: Vec<(f64, f64, f64, f64)>,
    /// The global path, start first.
    pub path: Vec<(f64, f64)>,
    /// The local planner's carrot.
    pub carrot: Option<(f64, f64)>,
}

impl PlanOverlay {
    /// The overlay of a baseline plan: the costmap's cells with a cost (scaled to [0, 1]),
    /// the global path and the carrot.
    pub fn of(view: &baseline::PlanView<'_>) -> Self {
        let map = view.costmap;
        let (nx, ny) = map.size();
        let cells = (0..nx)
            .flat_map(|i| (0..ny).map(move |j| (i, j)))
            .filter(|&c| map.cost(c) > 0)
            .map(|c| {
                let (x, y) = map.cell_centre(c);
                (x, y, map.resolution(), f64::from(map.cost(c)) / 254.0)
            })
            .collect();
        PlanOverlay {
            cells,
            path: view.plan.path.clone(),
            carrot: Some(view.plan.carrot),
        }
    }
}

/// One episode, recorded step by step.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeTrace {
    /// The scenario (goal, obstacles, ball).
    pub scenario: Scenario,
    /// The feet at the start and after every step.
    pub feet: Vec<Feet>,
    /// The navigation pose at the start and after every step.
    pub poses: Vec<Pose2>,
    /// How the episode ended.
    pub outcome: Outcome,
    /// The figure's title.
    pub title: String,
    /// A planner's costmap, path and carrot, if any.
    pub overlay: Option<PlanOverlay>,
}

impl EpisodeTrace {
    /// The figure of a recorded episode of `scenario`, without a plan overlay.
    pub fn new(scenario: Scenario, trace: env::evaluation::trace::Trace, title: String) -> Self {
        EpisodeTrace {
            scenario,
            feet: trace.feet,
            poses: trace.poses,
            outcome: trace.outcome,
            title,
            overlay: None,
        }
    }
}

/// The corners of a rectangle `length` × `width` centred on `pose`, rotated with it.
fn rectangle(pose: &Pose2, length: f64, width: f64) -> Vec<(f64, f64)> {
    let (s, c) = pose.theta.sin_cos();
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .map(|(a, b)| {
            let (dx, dy) = (a * 0.5 * length, b * 0.5 * width);
            (pose.x + c * dx - s * dy, pose.y + s * dx + c * dy)
        })
        .collect()
}

/// A point in the plane [m].
type Point = (f64, f64);

/// An arrow of `length` from `pose` along its heading: the shaft and a head triangle.
fn arrow(pose: &Pose2, length: f64) -> (Vec<Point>, Vec<Point>) {
    let (s, c) = pose.theta.sin_cos();
    let tip = (pose.x + c * length, pose.y + s * length);
    let head = 0.35 * length;
    let side = |sign: f64| {
        let a = pose.theta + sign * 2.6;
        (tip.0 + head * a.cos(), tip.1 + head * a.sin())
    };
    (
        vec![(pose.x, pose.y), tip],
        vec![tip, side(1.0), side(-1.0)],
    )
}

/// A region of the plane [m]: the x range and the y range.
pub type Region = ((f64, f64), (f64, f64));

/// The region that shows the goal, the feet and the obstacles of every trace, padded.
pub fn region(traces: &[&EpisodeTrace]) -> Region {
    let mut xs: Vec<f64> = Vec::new();
    let mut ys: Vec<f64> = Vec::new();
    for trace in traces {
        xs.push(trace.scenario.goal.x);
        ys.push(trace.scenario.goal.y);
        for f in &trace.feet {
            xs.extend([f.left.x, f.right.x]);
            ys.extend([f.left.y, f.right.y]);
        }
        for c in trace.scenario.circles() {
            xs.extend([c.x - c.radius, c.x + c.radius]);
            ys.extend([c.y - c.radius, c.y + c.radius]);
        }
    }
    let bound = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min) - 0.4;
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.4;
        (lo, hi.max(lo + 1.5))
    };
    (bound(&xs), bound(&ys))
}

/// Widens `region` to equal scales at a height / width ratio within [0.4, 1.5]; returns the
/// widened region and the ratio.
pub fn equal_scales(((x0, mut x1), (y0, mut y1)): Region) -> (Region, f64) {
    let ratio = ((y1 - y0) / (x1 - x0)).clamp(0.4, 1.5);
    y1 = y1.max(y0 + ratio * (x1 - x0));
    x1 = x1.max(x0 + (y1 - y0) / ratio);
    (((x0, x1), (y0, y1)), ratio)
}

/// Draws the episode into a PNG at `out` (about 900 pixels wide, axes to scale).
pub fn draw_episode(trace: &EpisodeTrace, out: &Path) -> Result<()> {
    let (shown, ratio) = equal_scales(region(&[trace]));
    let width_px = 900u32;
    let height_px = (f64::from(width_px) * ratio) as u32 + 60;
    save_png(out, (width_px, height_px), |root| {
        draw_episode_on(root, trace, shown, 18)
    })
}

/// Draws a grid of episodes (`rows[r][c]`) on equal, shared axes into a PNG at `out`, each
/// panel about 560 pixels wide, under `title` (thesis Figure 6.4).
pub fn draw_episode_grid(rows: &[Vec<EpisodeTrace>], title: &str, out: &Path) -> Result<()> {
    let all: Vec<&EpisodeTrace> = rows.iter().flatten().collect();
    let (shown, ratio) = equal_scales(region(&all));
    let columns = rows.iter().map(Vec::len).max().unwrap_or(0).max(1);
    let panel_w = 560u32;
    let panel_h = (f64::from(panel_w) * ratio) as u32 + 60;
    let size = (
        panel_w * columns as u32,
        panel_h * rows.len().max(1) as u32 + 40,
    );
    save_png(out, size, |root| {
        let root = root.titled(title, (FONT, 20)).map_err(plot_error)?;
        let areas = root.split_evenly((rows.len().max(1), columns));
        for (r, row) in rows.iter().enumerate() {
            for (c, trace) in row.iter().enumerate() {
                draw_episode_on(&areas[r * columns + c], trace, shown, 14)?;
            }
        }
        Ok(())
    })
}

/// The chart an episode is drawn on: metres on both axes.
type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Draws the episode into `area`, showing `shown`, with a title of `title_size` points.
pub fn draw_episode_on(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    trace: &EpisodeTrace,
    ((x0, x1), (y0, y1)): Region,
    title_size: u32,
) -> Result<()> {
    let mut chart: Chart<'_, '_> = ChartBuilder::on(area)
        .margin(10)
        .caption(&trace.title, (FONT, title_size))
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(plot_error)?;
    // Adding 0.0 turns −0.0 into 0.0 in the labels.
    let metres = |v: &f64| format!("{:.1}", v + 0.0);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_label_formatter(&metres)
        .y_label_formatter(&metres)
        .label_style((FONT, 12))
        .draw()
        .map_err(plot_error)?;

    draw_costmap(&mut chart, trace)?;
    draw_scene(&mut chart, &trace.scenario)?;
    draw_rays(&mut chart, trace)?;
    draw_feet_and_poses(&mut chart, trace)?;
    draw_goal(&mut chart, trace)?;
    draw_plan(&mut chart, trace)?;
    draw_scale_and_legend(&mut chart, x0, y0)
}

/// The planner's costmap under everything else.
fn draw_costmap(chart: &mut Chart<'_, '_>, trace: &EpisodeTrace) -> Result<()> {
    if let Some(overlay) = &trace.overlay {
        chart
            .draw_series(
                overlay
                    .cells
                    .iter()
                    .filter(|c| c.3 > 0.0)
                    .map(|&(x, y, s, cost)| {
                        let shade = (255.0 * (1.0 - 0.6 * cost.clamp(0.0, 1.0))) as u8;
                        Rectangle::new(
                            [(x - 0.5 * s, y - 0.5 * s), (x + 0.5 * s, y + 0.5 * s)],
                            RGBColor(shade, shade, 255).filled(),
                        )
                    }),
            )
            .map_err(plot_error)?;
    }
    Ok(())
}

/// The obstacles and the ball.
fn draw_scene(chart: &mut Chart<'_, '_>, scenario: &Scenario) -> Result<()> {
    let circle = |c: &env::footstep::scenario::Circle, color: RGBColor| {
        Polygon::new(
            (0..48)
                .map(|k| {
                    let a = f64::from(k) * std::f64::consts::TAU / 48.0;
                    (c.x + c.radius * a.cos(), c.y + c.radius * a.sin())
                })
                .collect::<Vec<_>>(),
            color.mix(0.8).filled(),
        )
    };
    chart
        .draw_series(
            scenario
                .obstacles
                .iter()
                .map(|c| circle(c, RGBColor(90, 90, 90))),
        )
        .map_err(plot_error)?;
    chart
        .draw_series(
            scenario
                .ball
                .iter()
                .map(|c| circle(c, RGBColor(255, 165, 0))),
        )
        .map_err(plot_error)?;
    Ok(())
}

/// The rays from the last pose, up to where they hit (or their range), if there is anything
/// to see.
fn draw_rays(chart: &mut Chart<'_, '_>, trace: &EpisodeTrace) -> Result<()> {
    let scenario = &trace.scenario;
    if let Some(last) = trace
        .poses
        .last()
        .filter(|_| scenario.circles().next().is_some())
    {
        let mut rays = [0.0f32; NUM_RAYS];
        cast_rays(last, scenario.circles(), &mut rays);
        chart
            .draw_series(rays.iter().enumerate().map(|(k, &d)| {
                let a = last.theta + k as f64 * std::f64::consts::TAU / NUM_RAYS as f64;
                let color = if d < RAY_RANGE {
                    RGBColor(255, 127, 14).mix(0.6)
                } else {
                    RGBColor(180, 180, 180).mix(0.4)
                };
                PathElement::new(
                    vec![
                        (last.x, last.y),
                        (
                            last.x + f64::from(d) * a.cos(),
                            last.y + f64::from(d) * a.sin(),
                        ),
                    ],
                    color,
                )
            }))
            .map_err(plot_error)?;
    }
    Ok(())
}

/// Every footstep of both feet, and the navigation pose after every step.
fn draw_feet_and_poses(chart: &mut Chart<'_, '_>, trace: &EpisodeTrace) -> Result<()> {
    for (feet, color) in [(true, LEFT), (false, RIGHT)] {
        chart
            .draw_series(trace.feet.iter().map(|f| {
                let pose = if feet { &f.left } else { &f.right };
                Polygon::new(rectangle(pose, SOLE.0, SOLE.1), color.mix(0.35).filled())
            }))
            .map_err(plot_error)?
            .label(if feet { "left foot" } else { "right foot" })
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], color.filled()));
    }
    for pose in &trace.poses {
        let (shaft, head) = arrow(pose, 0.12);
        chart
            .draw_series([
                PathElement::new(shaft, BLACK.stroke_width(1)).into_dyn(),
                Polygon::new(head, BLACK.filled()).into_dyn(),
            ])
            .map_err(plot_error)?;
    }
    Ok(())
}

/// The goal, green if it was reached.
fn draw_goal(chart: &mut Chart<'_, '_>, trace: &EpisodeTrace) -> Result<()> {
    let scenario = &trace.scenario;
    let goal_color = if trace.outcome == Outcome::Success {
        REACHED
    } else {
        RIGHT
    };
    let (shaft, head) = arrow(&scenario.goal, 0.25);
    chart
        .draw_series([
            PathElement::new(shaft, goal_color.stroke_width(3)).into_dyn(),
            Polygon::new(head, goal_color.filled()).into_dyn(),
        ])
        .map_err(plot_error)?
        .label(format!("goal ({:?})", trace.outcome).to_lowercase())
        .legend(move |(x, y)| Rectangle::new([(x, y - 2), (x + 15, y + 2)], goal_color.filled()));
    Ok(())
}

/// The planner's path and carrot on top of the footsteps.
fn draw_plan(chart: &mut Chart<'_, '_>, trace: &EpisodeTrace) -> Result<()> {
    if let Some(overlay) = &trace.overlay {
        chart
            .draw_series(std::iter::once(PathElement::new(
                overlay.path.clone(),
                PATH.stroke_width(3),
            )))
            .map_err(plot_error)?
            .label("global path")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], PATH.stroke_width(3)));
        if let Some(carrot) = overlay.carrot {
            chart
                .draw_series(std::iter::once(Circle::new(carrot, 6, CARROT.filled())))
                .map_err(plot_error)?
                .label("carrot")
                .legend(|(x, y)| Circle::new((x + 7, y), 5, CARROT.filled()));
        }
    }
    Ok(())
}

/// The 1 m scale bar in the lower left corner, and the legend.
fn draw_scale_and_legend<'a, 'b: 'a>(chart: &mut Chart<'a, 'b>, x0: f64, y0: f64) -> Result<()> {
    let (bx, by) = (x0 + 0.15, y0 + 0.15);
    chart
        .draw_series([
            PathElement::new(vec![(bx, by), (bx + 1.0, by)], BLACK.stroke_width(3)).into_dyn(),
            Text::new("1 m", (bx + 0.4, by + 0.05), (FONT, 14)).into_dyn(),
        ])
        .map_err(plot_error)?;
    crate::draw_legend(chart, SeriesLabelPosition::UpperRight, 13)?;
    Ok(())
}
