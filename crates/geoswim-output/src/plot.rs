//! Figures drawn from plain data: a quiver plot of a vector field, a diverging heat map of a
//! scalar field with its zero contour (optionally with paths drawn over it), a sequential heat
//! map of a non-negative field, line plots (also stacked in panels), the unit-cost ellipses of
//! a metric field, the shape space illustrated with small backbones ([`shape_space`]) and the
//! frames of a swimming animation ([`swim_frame_rgb`], [`swim_frame_svg`]).
//!
//! The output format follows the file extension: `.png` (bitmap) or `.svg` (vector). Files
//! are written atomically (see [`crate::atomic`]). Text uses the embedded DejaVu Sans font,
//! so rendering does not depend on fonts installed on the machine.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;
use plotters::style::text_anchor::{HPos, Pos, VPos};

mod comparison;
mod ellipses;
mod frame;
mod geometry;
mod heatmap;
mod holdout;
mod legend;
mod lines;
mod quiver;
pub mod resample;
mod stretched;
mod swimmer;
mod traces;

use frame::*;
use geometry::Rect; // shadows plotters::prelude::Rect
use geometry::*;
use heatmap::*;
use legend::*;
use lines::*;
use quiver::*;

pub use comparison::{
    Panels, ScalarPanel, VectorPanel, heatmap_panels, quiver_panels, shared_limit,
};
pub use ellipses::{EllipseField, metric_ellipses};
pub use heatmap::{
    Curve, HeatmapField, heatmap, heatmap_sequential, heatmap_sequential_with_paths,
    heatmap_with_paths,
};
pub use holdout::holdout_figures;
pub use lines::{LinePlot, Series, StyledLinePlot, StyledSeries, line_plot, styled_line_plot};
pub use quiver::{QuiverField, quiver};

/// Axis labels of a shape plane: joint angles of a link chain (Purcell, `links`) are in
/// radians; curvature amplitudes of continuous bodies in radians per body length.
pub fn shape_axis_labels(system: &geoswim_core::System) -> [&'static str; 2] {
    if joint_angles(system) {
        ["α₁ (rad)", "α₂ (rad)"]
    } else {
        ["α₁ (rad / body length)", "α₂ (rad / body length)"]
    }
}

/// The gait's first two shape variables at n + 1 evenly spaced times of one period, t = 0 and
/// t = 1 included (a closed curve for the shape-space figures).
pub fn gait_points(gait: &geoswim_core::Gait, n: usize) -> Vec<[f64; 2]> {
    (0..=n)
        .map(|k| {
            let (a, _) = gait.sample(k as f64 / n as f64);
            [a[0], a.get(1).copied().unwrap_or(0.0)]
        })
        .collect()
}

/// Whether the shape variables of `system` are joint angles (a chain of rigid links).
pub fn joint_angles(system: &geoswim_core::System) -> bool {
    matches!(
        system.spec().curvature,
        geoswim_core::CurvatureSpec::Links { .. } | geoswim_core::CurvatureSpec::Purcell {}
    )
}

pub use stretched::{StretchedFigure, stretched};
pub use swimmer::{
    ShapeSpaceField, SwimScene, SwimmerTrack, shape_space, swim_frame_rgb, swim_frame_svg,
};
#[cfg(test)]
pub(crate) use swimmer::{circle_frames, circle_track};
pub use traces::stacked_line_plots;

/// Image size in pixels (width, height).
const SIZE: (u32, u32) = (900, 800);
/// Font family name under which the embedded font is registered.
const FONT: &str = "sans-serif";
/// Font sizes in pixels (em size, as in CSS `font-size`).
const TITLE_PX: f64 = 26.0;
const LABEL_PX: f64 = 20.0;
const TICK_PX: f64 = 16.0;
/// plotters renders a font of size `s` with an em of `s / 1.24` pixels.
const PLOTTERS_FONT_SCALE: f64 = 1.24;
/// Length of the tick marks on the axes.
const TICK_MARK_PX: u32 = 5;
/// Space above the title.
const TITLE_MARGIN_TOP: u32 = 12;
/// Width of the colour-bar panel at the right of each figure, and of its label area.
const BAR_PANEL_PX: u32 = 155;
const BAR_LABEL_AREA_PX: u32 = 98;
/// Layout of the main chart; the colour bar copies the vertical parts so the two line up.
const CHART_MARGIN_TOP: u32 = 15;
const CHART_MARGIN_BOTTOM: u32 = 10;
const X_LABEL_AREA_PX: u32 = 65;
const Y_LABEL_AREA_PX: u32 = 90;
/// The longest arrow is this fraction of the smallest grid spacing.
const ARROW_FILL: f64 = 0.9;
/// Viridis is used on [0, VIRIDIS_TOP] only: its last, bright yellow part has too little
/// contrast against the white background for thin arrows.
const VIRIDIS_TOP: f64 = 0.9;
/// Colour of cells whose value is not finite.
const MISSING: RGBColor = RGBColor(246, 246, 246);
/// Hatching over [`MISSING`] cells (a light neutral with dark diagonal lines is told apart
/// from every colour of viridis and RdBu, also in grey-scale print).
const MISSING_HATCH: RGBColor = RGBColor(120, 120, 120);
/// Spacing of the hatch lines, pixels along x.
const HATCH_PX: f64 = 9.0;
/// The Okabe–Ito palette (Okabe & Ito 2008), distinguishable with all common kinds of colour
/// blindness: black, orange, sky blue, bluish green, vermillion, blue, reddish purple, yellow.
const OKABE_ITO: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 158, 115),
    RGBColor(213, 94, 0),
    RGBColor(0, 114, 178),
    RGBColor(204, 121, 167),
    RGBColor(240, 228, 66),
];
/// Width of paths drawn over heat maps, and of the white casing that sets them off.
const CURVE_PX: u32 = 3;
const CASING_PX: u32 = 7;
/// Dash and gap lengths (pixels) of the zero contour when paths are drawn over a heat map.
const CONTOUR_DASH: (f64, f64) = (10.0, 6.0);
/// The labelled contour levels of heat maps: line colour, label size (em, pixels) and the
/// most labels per level.
const LEVEL_LINE: RGBColor = RGBColor(60, 60, 60);
const CONTOUR_LABEL_PX: f64 = 14.0;
const CONTOUR_LABELS_PER_LEVEL: usize = 2;
/// Width of the lines of line plots.
const LINE_PX: u32 = 2;
/// Direction arrowheads on paths: length and half width (pixels), position along the path.
const ARROWHEAD_LEN: f64 = 17.0;
const ARROWHEAD_HALF_WIDTH: f64 = 7.0;
const ARROWHEAD_AT: f64 = 0.125;
/// Radius of start markers of paths and of line-plot series, and of line-plot point markers.
const START_PX: i32 = 6;
const SERIES_END_PX: i32 = 5;
const POINT_PX: i32 = 3;
/// Colour of the "start" and "end" legend entries of line plots.
const MARKER_KEY: RGBColor = RGBColor(70, 70, 70);
/// Outline and fill of metric ellipses.
const ELLIPSE_EDGE: RGBColor = RGBColor(8, 48, 107);
const ELLIPSE_FILL: RGBColor = RGBColor(198, 219, 239);
const ELLIPSE_EDGE_PX: f64 = 2.5;
/// At most this many ellipses are drawn along each axis.
const MAX_ELLIPSES_PER_AXIS: usize = 15;
/// The widest ellipse spans this fraction of its grid spacing.
const ELLIPSE_FILL_FRACTION: f64 = 0.9;
/// Ellipse plots use one scale on both axes unless the extents differ by more than this.
const MAX_EQUAL_ASPECT_RATIO: f64 = 4.0;
/// Height of the caption strip under ellipse plots.
const CAPTION_PX: u32 = 26;

/// The embedded font (DejaVu Sans, see `assets/fonts/LICENSE.DejaVu.txt`).
static FONT_BYTES: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../assets/fonts/DejaVuSans.ttf"
));

/// The text style for black text of `px` pixels (em size).
fn font(px: f64) -> TextStyle<'static> {
    (FONT, px * PLOTTERS_FONT_SCALE).into_font().color(&BLACK)
}

/// Registers the embedded font with plotters (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        bail!("the embedded font DejaVuSans.ttf could not be loaded")
    }
}

/// Picks the backend from the extension of `path`, lets the matching `draw` function paint
/// the figure and writes the file atomically. Errors name the path last.
fn render(
    path: &Path,
    draw_png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
    draw_svg: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<()> {
    render_sized(path, SIZE, draw_png, draw_svg)
}

/// [`render`] with an image size other than [`SIZE`].
fn render_sized(
    path: &Path,
    size: (u32, u32),
    draw_png: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> Result<()>,
    draw_svg: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<()>,
) -> Result<()> {
    let fail =
        |e: anyhow::Error| anyhow!("cannot draw figure: {e:#}\nFile path: {}", path.display());
    ensure_font().map_err(fail)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => crate::atomic::write_atomic_with(path, |tmp| {
            let root = BitMapBackend::new(tmp, size).into_drawing_area();
            draw_png(&root)?;
            root.present().map_err(drawing)?;
            Ok(())
        }),
        "svg" => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
                draw_svg(&root).map_err(fail)?;
                root.present().map_err(|e| fail(drawing(e)))?;
            }
            crate::atomic::write_atomic(path, svg.as_bytes())
        }
        _ => Err(fail(anyhow!(
            "unsupported image format '.{ext}' (use .png or .svg)"
        ))),
    }
}

/// Converts a plotters drawing error into an `anyhow` error.
fn drawing<E: std::error::Error + Send + Sync>(e: DrawingAreaErrorKind<E>) -> anyhow::Error {
    anyhow!("plotting failed: {e}")
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failing unwrap is a failing test
mod tests;
