//! A commanded walk: the planned trunk and feet (thin, light) and, if simulated, the
//! simulated ones (thick) from above (x–y) and from the side (x–z), with the planned and the
//! simulated footholds marked.

use crate::{FONT, Result, plot_error, save_png};
use plotters::prelude::*;
use std::path::Path;
use walk::record::{BodySample, WalkRecord};

const TRUNK: RGBColor = RGBColor(60, 60, 60);
const LEFT: RGBColor = RGBColor(31, 119, 180);
const RIGHT: RGBColor = RGBColor(214, 39, 40);

/// The range of `values`, padded, at least `min` wide.
fn span(values: impl Iterator<Item = f64>, pad: f64, min: f64) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let (lo, hi) = (lo - pad, hi + pad);
    let centre = 0.5 * (lo + hi);
    (lo.min(centre - 0.5 * min), hi.max(centre + 0.5 * min))
}

/// Draws `record` into a PNG at `out` under `title`: the top view above, the side view below.
pub fn draw_walk(record: &WalkRecord, title: &str, out: &Path) -> Result<()> {
    let samples = || record.planned.iter().chain(&record.simulated);
    let points = |s: &BodySample| [s.trunk, s.left, s.right];
    let xs = span(samples().flat_map(|s| points(s).map(|p| p.x)), 0.1, 0.6);
    let ys = span(samples().flat_map(|s| points(s).map(|p| p.y)), 0.1, 0.4);
    let zs = (
        -0.02,
        samples().map(|s| s.trunk.z).fold(0.45, f64::max) + 0.03,
    );
    let width = 1000u32;
    let top_height = ((ys.1 - ys.0) / (xs.1 - xs.0) * f64::from(width)).clamp(250.0, 700.0) as u32;
    save_png(out, (width, top_height + 340), |root| {
        let root = root.titled(title, (FONT, 20)).map_err(plot_error)?;
        let (top, side) = root.split_vertically(top_height);
        let views: [(&_, &str, (f64, f64), usize); 2] = [
            (&top, "top view: y [m]", ys, 1),
            (&side, "side view: z [m]", zs, 2),
        ];
        for (area, axis, range, coordinate) in views {
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(50)
                .build_cartesian_2d(xs.0..xs.1, range.0..range.1)
                .map_err(plot_error)?;
            chart
                .configure_mesh()
                .x_desc("x [m]")
                .y_desc(axis)
                .label_style((FONT, 12))
                .draw()
                .map_err(plot_error)?;
            let at = |p: &nalgebra::Vector3<f64>| (p.x, p[coordinate]);
            for (trace, simulated) in [(&record.planned, false), (&record.simulated, true)] {
                for (name, color, pick) in [
                    ("trunk", TRUNK, 0usize),
                    ("left sole", LEFT, 1),
                    ("right sole", RIGHT, 2),
                ] {
                    let style = if simulated {
                        color.stroke_width(2)
                    } else {
                        color.mix(0.35).stroke_width(1)
                    };
                    chart
                        .draw_series(LineSeries::new(
                            trace.iter().map(|s| at(&points(s)[pick])),
                            style,
                        ))
                        .map_err(plot_error)?
                        .label(format!(
                            "{name} ({})",
                            if simulated { "simulated" } else { "planned" }
                        ))
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                }
            }
            if coordinate == 1 {
                draw_landings(&mut chart, record)?;
                crate::draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 12)?;
            }
        }
        Ok(())
    })
}

/// The chart of one view: metres on both axes.
type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    plotters::coord::cartesian::Cartesian2d<
        plotters::coord::types::RangedCoordf64,
        plotters::coord::types::RangedCoordf64,
    >,
>;

/// The planned footholds (crosses) and the simulated ones (dots) on the top view.
fn draw_landings(chart: &mut Chart<'_, '_>, record: &WalkRecord) -> Result<()> {
    for l in &record.landings {
        let color = if l.foot == walk::Foot::Left {
            LEFT
        } else {
            RIGHT
        };
        let planned = (l.planned[0].x, l.planned[0].y);
        chart
            .draw_series([Cross::new(planned, 5, color.mix(0.6).stroke_width(1))])
            .map_err(plot_error)?;
        if let Some([landed, _]) = l.simulated {
            chart
                .draw_series([Circle::new((landed.x, landed.y), 4, color.filled())])
                .map_err(plot_error)?;
        }
    }
    Ok(())
}
