//! Figures and animations of footstep-rl as image files, for the CLI and for library users
//! (plotters with a bundled font, so no system fonts are needed).
//!
//! ```text
//!   cli ──► viz ──► ppo (run directories), env (episodes, films), walk (walk records)
//! ```
//!
//! - [`learning`]: learning curves of training runs (return and success rate over steps).
//! - [`episode`]: the top view of footstep episodes (thesis Figures 5.1 and 6.4).
//! - [`goals`]: the goals of a scenario set coloured by the time taken (Figures 6.3, 6.5).
//! - [`walk`]: a commanded walk, planned and simulated, from above and from the side.
//! - [`report`]: the figures of an evaluation suite's report (`cli report`).
//! - [`robot3d`]: a filmed footstep3d episode drawn as the simulated robot's link boxes from a
//!   camera, as a GIF animation or one PNG frame; [`gltf`]: the same episode as an animated
//!   glTF binary (`.glb`) that 3D viewers open.

pub mod episode;
pub mod gltf;
pub mod goals;
pub mod learning;
pub mod report;
pub mod robot3d;
pub mod walk;

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Once;

/// The font family every figure uses; registered from the bundled DejaVu Sans.
pub const FONT: &str = "sans-serif";

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// plotters failed to draw (its errors are not all `Send + Sync`, so kept as text).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The figure's input could not be read.
    #[error("{0}")]
    Input(String),
    /// The file could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// What the figures return.
pub type Result<T> = std::result::Result<T, PlotError>;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the bundled font is a valid TrueType file"));
    });
}

/// A plotters error as a [`PlotError`].
pub fn plot_error(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Draws a chart's legend as every figure here does: the series labels at `position` in a
/// white, black-bordered box, in `font_size`.
pub(crate) fn draw_legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
    font_size: u32,
) -> Result<()>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .label_font((FONT, font_size))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)
}

/// The temporary file beside `path` that a figure is drawn into before it is renamed; it ends
/// in `extension` because encoders pick the format from it.
fn partial_path(path: &Path, extension: &str) -> Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| PlotError::Write {
        path: path.to_path_buf(),
        message: "not a file name".into(),
    })?;
    Ok(path.with_file_name(format!(".{}.partial.{extension}", name.to_string_lossy())))
}

/// Moves a completed drawing from `tmp` to `path`.
fn finish(tmp: &Path, path: &Path) -> Result<()> {
    std::fs::rename(tmp, path).map_err(|e| PlotError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Draws a `width` × `height` PNG with `draw` and writes it to `path` atomically (a
/// temporary file beside it, renamed when complete).
pub fn save_png(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
) -> Result<()> {
    register_font();
    let tmp = partial_path(path, "png")?;
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        draw(&root)?;
        root.present().map_err(|e| PlotError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    }
    finish(&tmp, path)
}
