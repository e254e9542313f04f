//! Figures as PNG files (plotters with a bundled font, so no system fonts are needed).
//!
//! - [`learning`]: learning curves of training runs (return and success rate over steps).
//! - [`episode`]: the top view of footstep episodes (thesis Figures 5.1 and 6.4).
//! - [`goals`]: the goals of a scenario set coloured by the time taken (Figures 6.3, 6.5).
//! - [`walk`]: a commanded walk, planned and simulated, from above and from the side.

pub mod episode;
pub mod goals;
pub mod learning;
pub mod walk;

use anyhow::{Context, anyhow};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// The font family every figure uses; registered from the bundled DejaVu Sans.
pub const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/DejaVuSans.ttf"),
        )
        .unwrap_or_else(|_| panic!("the bundled font is a valid TrueType file"));
    });
}

/// A plotting error as an `anyhow` error (plotters' errors are not all `Send + Sync`).
pub fn plot_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

/// Draws a `width` × `height` PNG with `draw` and writes it to `path` atomically (a
/// temporary file beside it, renamed when complete).
pub fn save_png(
    path: &Path,
    (width, height): (u32, u32),
    draw: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    register_font();
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?
        .to_string_lossy();
    let tmp = path.with_file_name(format!(".{name}.partial.png"));
    {
        let root = BitMapBackend::new(&tmp, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        draw(&root)?;
        root.present()
            .map_err(plot_error)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))
}
