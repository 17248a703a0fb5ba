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

pub mod resample;
mod stretched;
mod swimmer;
mod traces;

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

/// A 2-D vector field sampled on a rectangular grid, for [`quiver`].
#[derive(Debug, Clone, Copy)]
pub struct QuiverField<'a> {
    /// Grid coordinates along the horizontal axis (`nx` values, strictly increasing).
    pub x: &'a [f64],
    /// Grid coordinates along the vertical axis (`ny` values, strictly increasing).
    pub y: &'a [f64],
    /// Horizontal components, `nx * ny` values; index `i * ny + j` is at `(x[i], y[j])`.
    pub u: &'a [f64],
    /// Vertical components, laid out like `u`.
    pub v: &'a [f64],
    /// Figure title.
    pub title: &'a str,
    /// Label of the horizontal axis.
    pub x_label: &'a str,
    /// Label of the vertical axis.
    pub y_label: &'a str,
    /// Label of the colour bar (the arrow magnitude).
    pub colour_label: &'a str,
}

/// A scalar field sampled on a rectangular grid, for [`heatmap`].
#[derive(Debug, Clone, Copy)]
pub struct HeatmapField<'a> {
    /// Grid coordinates along the horizontal axis (`nx` values, strictly increasing).
    pub x: &'a [f64],
    /// Grid coordinates along the vertical axis (`ny` values, strictly increasing).
    pub y: &'a [f64],
    /// Field values, `nx * ny` values; index `i * ny + j` is at `(x[i], y[j])`.
    pub values: &'a [f64],
    /// Figure title.
    pub title: &'a str,
    /// Label of the horizontal axis.
    pub x_label: &'a str,
    /// Label of the vertical axis.
    pub y_label: &'a str,
    /// Label of the colour bar (the field value).
    pub colour_label: &'a str,
}

/// Draws a quiver plot of `field` to `path` (`.png` or `.svg`, about 900×800 px).
///
/// Each arrow is centred on its grid point and points along `(u, v)` in data coordinates, so
/// arrows are tangent to the field's integral curves as plotted even when the two axes have
/// different scales. Lengths are proportional to the magnitude, scaled so that the longest
/// arrow spans 0.9 of the smaller grid spacing on screen. Arrows are coloured by magnitude
/// with the viridis colour map (colour-blind safe) on a scale from zero to the largest
/// magnitude, explained by a colour bar. Zero vectors (and arrows too short to show a
/// direction) are drawn as small dots; points where `u` or `v` is not finite are left out.
pub fn quiver(field: &QuiverField, path: &Path) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot draw quiver plot: {e:#}\nFile path: {}",
            path.display()
        )
    };
    check_grid(field.x, field.y, &[("u", field.u), ("v", field.v)]).map_err(fail)?;
    render(
        path,
        |root| draw_quiver(root, field),
        |root| draw_quiver(root, field),
    )
}

/// Draws a heat map of `field` to `path` (`.png` or `.svg`, about 900×800 px).
///
/// Each grid point is drawn as a filled cell reaching halfway to its neighbours, coloured
/// with a diverging blue–white–red map (ColorBrewer RdBu, colour-blind safe) whose limits are
/// symmetric, ±max|value|, so that white is exactly zero. The zero contour (linear marching
/// squares between grid points) is drawn in black and marked on the colour bar. About eight
/// further contour levels (multiples of a step of 1, 2, 2.5 or 5 × 10ᵏ within the data's
/// range) are drawn as thin grey lines, each labelled with its value on its longest pieces
/// (as a filled-contour plot would be). Cells whose value is not finite are grey and take
/// no part in the contours.
pub fn heatmap(field: &HeatmapField, path: &Path) -> Result<()> {
    heatmap_with_paths(field, &[], path)
}

/// A polyline drawn over a heat map by [`heatmap_with_paths`], e.g. a gait loop in shape
/// space.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Curve {
    /// Vertices `[x, y]` in data coordinates, in the direction of travel. Non-finite vertices
    /// are left out and break the line.
    pub points: Vec<[f64; 2]>,
    /// Legend text (may be empty).
    pub label: String,
    /// Whether the last vertex is joined back to the first.
    pub closed: bool,
}

/// Draws the heat map of `field` (see [`heatmap`]) with `paths` drawn over it, to `path`
/// (`.png` or `.svg`).
///
/// Each curve is a 3 px line in its own colour of the Okabe–Ito palette (colour-blind safe:
/// black, orange, sky blue, bluish green, vermillion, blue, reddish purple, yellow, then
/// again from the start), set off from the cells by a white casing. A filled circle marks the
/// first point and an arrowhead about one eighth of the way along the visible line shows the
/// direction of travel. Parts outside the grid's extent are clipped. When there is more than
/// one curve or a curve has a label, a legend names the curves (unlabelled ones read
/// "path 1", "path 2", ...) and the zero contour; it goes into the corner of the plot that
/// hides the least of the curves.
pub fn heatmap_with_paths(field: &HeatmapField, paths: &[Curve], path: &Path) -> Result<()> {
    heatmap_scaled(field, paths, ColourScale::Diverging, path)
}

/// Draws a heat map of a field that has no sign (a count, a condition number, a standard
/// error, a distance) to `path` (`.png` or `.svg`).
///
/// As [`heatmap`], but coloured with the sequential viridis map (perceptually uniform and
/// colour-blind safe, dark to light) from the smallest to the largest finite value, and
/// without a zero contour (a diverging map would suggest a sign and a meaningful middle); the
/// labelled contour levels are drawn as in [`heatmap`].
pub fn heatmap_sequential(field: &HeatmapField, path: &Path) -> Result<()> {
    heatmap_scaled(field, &[], ColourScale::Sequential, path)
}

/// [`heatmap_sequential`] with `paths` drawn over it as in [`heatmap_with_paths`].
pub fn heatmap_sequential_with_paths(
    field: &HeatmapField,
    paths: &[Curve],
    path: &Path,
) -> Result<()> {
    heatmap_scaled(field, paths, ColourScale::Sequential, path)
}

/// How the cells of a heat map are coloured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ColourScale {
    /// RdBu, symmetric about zero, with the zero contour.
    Diverging,
    /// Viridis from the smallest to the largest value.
    Sequential,
}

fn heatmap_scaled(
    field: &HeatmapField,
    paths: &[Curve],
    scale: ColourScale,
    path: &Path,
) -> Result<()> {
    let fail =
        |e: anyhow::Error| anyhow!("cannot draw heat map: {e:#}\nFile path: {}", path.display());
    check_grid(field.x, field.y, &[("values", field.values)]).map_err(fail)?;
    render(
        path,
        |root| draw_heatmap(root, field, paths, true, scale),
        |root| draw_heatmap(root, field, paths, false, scale),
    )
}

/// One line of a [`LinePlot`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Series {
    /// Points `[x, y]` in drawing order. Points with a non-finite coordinate are left out and
    /// break the line.
    pub points: Vec<[f64; 2]>,
    /// Legend text (may be empty).
    pub label: String,
    /// Whether every point is marked with a small dot.
    pub markers: bool,
}

/// Several lines on common axes, for [`line_plot`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinePlot {
    /// The lines, drawn in this order (later ones on top).
    pub series: Vec<Series>,
    /// Figure title.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// Whether one data unit has the same length on both axes (for trajectories in the
    /// plane); the shorter range is then widened to fill the frame.
    pub equal_aspect: bool,
}

/// Draws the line plot `plot` to `path` (`.png` or `.svg`, about 900×800 px).
///
/// The axis ranges cover all finite points with a 5 % margin on each side (with
/// [`LinePlot::equal_aspect`], one range is widened further so that both axes have the same
/// scale). Each series is a 2 px line in its own Okabe–Ito colour (see
/// [`heatmap_with_paths`]), with a filled circle on its first point and a filled square on
/// its last. When there is more than one series or a series has a label, a legend names the
/// series (unlabelled ones read "series 1", ...) and the start and end markers; it goes into
/// the corner of the plot that hides the least of the lines.
pub fn line_plot(plot: &LinePlot, path: &Path) -> Result<()> {
    render(
        path,
        |root| draw_line_plot(root, plot, true),
        |root| draw_line_plot(root, plot, false),
    )
}

/// A field of 2×2 metric tensors on a rectangular grid, for [`metric_ellipses`].
#[derive(Debug, Clone, Copy)]
pub struct EllipseField<'a> {
    /// Grid coordinates along the horizontal axis (`nx` values, strictly increasing).
    pub x: &'a [f64],
    /// Grid coordinates along the vertical axis (`ny` values, strictly increasing).
    pub y: &'a [f64],
    /// The metric, 4 values per grid point (`4 * nx * ny` in all): the row-major entries
    /// `[m00, m01, m10, m11]` of a symmetric positive-definite matrix `M`. Point index
    /// `i * ny + j` (values `4 * (i * ny + j)..4 * (i * ny + j) + 4`) is at `(x[i], y[j])`.
    pub metric: &'a [f64],
    /// Figure title.
    pub title: &'a str,
    /// Label of the horizontal axis.
    pub x_label: &'a str,
    /// Label of the vertical axis.
    pub y_label: &'a str,
}

/// Draws the unit-cost ellipses of a metric field to `path` (`.png` or `.svg`).
///
/// At each grid point (or, on grids finer than 15 points along an axis, at evenly spaced
/// grid points, at most 15 per axis) the ellipse `{d : dᵀ M d = 1}` of the directions of unit
/// cost is drawn centred on the point: its semi-axes lie along the eigenvectors of `M` and
/// have lengths `1/sqrt(eigenvalue)`. All ellipses are scaled by one common factor, chosen so
/// that the widest (or tallest) one spans 0.9 of its grid spacing; the factor is printed
/// under the plot. Only the symmetric part of `M` matters for `dᵀ M d`, so an asymmetric `M`
/// is symmetrised; points whose `M` is not finite or not positive definite are left out (and
/// counted in the caption). Both axes use the same scale, so that a circle means isotropic
/// cost, unless the grid's extents differ by more than a factor of 4.
pub fn metric_ellipses(field: &EllipseField, path: &Path) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot draw metric ellipses: {e:#}\nFile path: {}",
            path.display()
        )
    };
    check_grid(field.x, field.y, &[]).map_err(fail)?;
    let needed = 4 * field.x.len() * field.y.len();
    if field.metric.len() != needed {
        return Err(fail(anyhow!(
            "'metric' has {} values, but the {} x {} grid needs {needed} (4 per point)",
            field.metric.len(),
            field.x.len(),
            field.y.len()
        )));
    }
    render(
        path,
        |root| draw_ellipses(root, field),
        |root| draw_ellipses(root, field),
    )
}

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

/// Checks that the axes are finite and strictly increasing and that every data array has
/// `nx * ny` entries.
fn check_grid(x: &[f64], y: &[f64], arrays: &[(&str, &[f64])]) -> Result<()> {
    for (name, axis) in [("x", x), ("y", y)] {
        if axis.is_empty() {
            bail!("the {name} axis has no grid points");
        }
        if axis.iter().any(|a| !a.is_finite()) {
            bail!("the {name} axis has a non-finite grid coordinate");
        }
        if axis.windows(2).any(|w| w[1] <= w[0]) {
            bail!("the {name} axis grid coordinates are not strictly increasing");
        }
    }
    let n = x.len() * y.len();
    for (name, data) in arrays {
        if data.len() != n {
            bail!(
                "'{name}' has {} values, but the {} x {} grid needs {n}",
                data.len(),
                x.len(),
                y.len()
            );
        }
    }
    Ok(())
}

/// The smallest spacing of a strictly increasing axis (`None` for a single point).
fn min_spacing(axis: &[f64]) -> Option<f64> {
    axis.windows(2).map(|w| w[1] - w[0]).reduce(f64::min)
}

/// Cell edges around grid points: midpoints between neighbours, and half a spacing beyond
/// the first and last point (`fallback` is the cell width when the axis has one point).
fn cell_edges(axis: &[f64], fallback: f64) -> Vec<f64> {
    let n = axis.len();
    let (first, last) = if n > 1 {
        (axis[1] - axis[0], axis[n - 1] - axis[n - 2])
    } else {
        (fallback, fallback)
    };
    let mut edges = Vec::with_capacity(n + 1);
    edges.push(axis[0] - first / 2.0);
    edges.extend(axis.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    edges.push(axis[n - 1] + last / 2.0);
    edges
}

/// Cell edges of both axes; an axis with a single point borrows the other axis' spacing.
fn grid_edges(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (hx, hy) = (min_spacing(x), min_spacing(y));
    let fallback = hx.or(hy).unwrap_or(1.0);
    (
        cell_edges(x, hy.unwrap_or(fallback)),
        cell_edges(y, hx.unwrap_or(fallback)),
    )
}

/// Formats a tick value of an axis spanning `(lo, hi)`: as many decimals as the tick step
/// needs, no trailing zeros (and none of the `0.30000000000000004` noise of plain `{}`), and
/// scientific notation for very large or very small values.
fn tick_label(value: f64, (lo, hi): (f64, f64)) -> String {
    let span = hi - lo;
    if !(value.is_finite() && span.is_finite() && span > 0.0) {
        return format!("{value}");
    }
    // Tick positions carry rounding noise; a tick at zero should read "0".
    if value.abs() < span * 1e-9 {
        return "0".to_string();
    }
    let step_exp = (span / 8.0).log10().floor() as i32;
    let big = lo.abs().max(hi.abs());
    let trim = |text: &str| {
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text.to_string()
        }
    };
    let text = if !(1e-3..1e5).contains(&big) {
        let big_exp = big.log10().floor() as i32;
        let digits = (big_exp - step_exp + 1).clamp(0, 12) as usize;
        let text = format!("{value:.digits$e}");
        match text.split_once('e') {
            Some((mantissa, exp)) => format!("{}e{exp}", trim(mantissa)),
            None => text,
        }
    } else {
        let decimals = (1 - step_exp).clamp(0, 12) as usize;
        trim(&format!("{value:.decimals$}"))
    };
    if text == "-0" { "0".to_string() } else { text }
}

type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Paints the white background and the title; returns the area below the title. A title
/// wider than the area is set in a smaller font (down to the tick size) so that it is not
/// clipped.
fn titled_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<DrawingArea<DB, Shift>> {
    root.fill(&WHITE).map_err(drawing)?;
    let px = title_px(root, title)?;
    root.margin(TITLE_MARGIN_TOP, 0, 0, 0)
        .titled(title, font(px))
        .map_err(drawing)
}

/// The title font size that fits `title` into the width of `area` with 12 px to spare on
/// each side: [`TITLE_PX`], or smaller (not below [`TICK_PX`]).
fn title_px<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str) -> Result<f64> {
    let (width, _) = area.dim_in_pixel();
    let room = f64::from(width.saturating_sub(24));
    let (w, _) = area
        .estimate_text_size(title, &font(TITLE_PX))
        .map_err(drawing)?;
    let w = f64::from(w);
    Ok(if w > room && w > 0.0 {
        (TITLE_PX * room / w).floor().max(TICK_PX)
    } else {
        TITLE_PX
    })
}

/// A chart builder on `area` with the common margins and label areas.
fn chart_builder<'a, 'b, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
) -> ChartBuilder<'a, 'b, DB> {
    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(CHART_MARGIN_TOP)
        .margin_bottom(CHART_MARGIN_BOTTOM)
        .margin_left(10)
        .margin_right(25)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX);
    builder
}

/// The size in pixels of the plotting area that a chart on `area` gets (without drawing).
fn plotting_size<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> Result<(u32, u32)> {
    let chart = chart_builder(area)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(drawing)?;
    Ok(chart.plotting_area().dim_in_pixel())
}

/// Builds a chart on `area` and draws its axes, tick labels, axis labels, optional light
/// grid lines and the frame around the plotting area.
fn axes<'a, DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    x_label: &str,
    y_label: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
    light_grid: bool,
) -> Result<Chart<'a, DB>> {
    let mut chart = chart_builder(area)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
        .map_err(drawing)?;
    let x_fmt = |v: &f64| tick_label(*v, x_range);
    let y_fmt = |v: &f64| tick_label(*v, y_range);
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(8)
        .y_labels(8)
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(LABEL_PX))
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_style(BLACK.stroke_width(1))
        .set_all_tick_mark_size(TICK_MARK_PX);
    if light_grid {
        mesh.bold_line_style(RGBColor(228, 228, 228).stroke_width(1))
            .max_light_lines(0);
    } else {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(drawing)?;
    // Frame around the plotting area.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x_range.0, y_range.0), (x_range.1, y_range.1)],
            BLACK.stroke_width(1),
        )))
        .map_err(drawing)?;
    Ok(chart)
}

/// Common layout of the gridded figures: white background, title, main chart with axes
/// (returned) and the panel for the colour bar (returned).
fn layout<'a, DB: DrawingBackend + 'a>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
    light_grid: bool,
) -> Result<(Chart<'a, DB>, DrawingArea<DB, Shift>)> {
    let body = titled_body(root, title)?;
    let (width, _) = body.dim_in_pixel();
    let (main, bar) = body.split_horizontally(width.saturating_sub(BAR_PANEL_PX));
    let chart = axes(&main, x_label, y_label, x_range, y_range, light_grid)?;
    Ok((chart, bar))
}

/// Draws a vertical colour bar on `panel` for values in `[lo, hi]`, coloured by `colour`.
/// `marks` are values drawn as black lines across the bar.
fn colour_bar<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    label: &str,
    (lo, hi): (f64, f64),
    colour: impl Fn(f64) -> RGBColor,
    marks: &[f64],
) -> Result<()> {
    let mut bar = ChartBuilder::on(panel)
        .margin_top(CHART_MARGIN_TOP)
        .margin_bottom(CHART_MARGIN_BOTTOM + X_LABEL_AREA_PX)
        .margin_left(5)
        .margin_right(12)
        .right_y_label_area_size(BAR_LABEL_AREA_PX)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(drawing)?;
    let span = hi - lo;
    let fmt = |v: &f64| tick_label(*v, (lo, hi));
    bar.configure_mesh()
        .disable_x_mesh()
        .disable_y_mesh()
        .disable_x_axis()
        .y_labels(8)
        .y_label_formatter(&fmt)
        .label_style(font(TICK_PX))
        .axis_desc_style(font(LABEL_PX))
        .y_desc(label)
        .axis_style(BLACK.stroke_width(1))
        .set_all_tick_mark_size(TICK_MARK_PX)
        .draw()
        .map_err(drawing)?;
    let steps = 200;
    bar.draw_series((0..steps).map(|k| {
        let a = lo + span * k as f64 / steps as f64;
        let b = lo + span * (k + 1) as f64 / steps as f64;
        Rectangle::new([(0.0, a), (1.0, b)], colour(0.5 * (a + b)).filled())
    }))
    .map_err(drawing)?;
    bar.draw_series(
        marks
            .iter()
            .filter(|m| (lo..=hi).contains(*m))
            .map(|&m| PathElement::new(vec![(0.0, m), (1.0, m)], BLACK.stroke_width(2))),
    )
    .map_err(drawing)?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, lo), (1.0, hi)],
        BLACK.stroke_width(1),
    )))
    .map_err(drawing)?;
    Ok(())
}

/// The quiver figure on any backend.
fn draw_quiver<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, f: &QuiverField) -> Result<()> {
    let (nx, ny) = (f.x.len(), f.y.len());
    let (x_edges, y_edges) = grid_edges(f.x, f.y);
    let x_range = (x_edges[0], x_edges[nx]);
    let y_range = (y_edges[0], y_edges[ny]);

    // The colour scale runs from zero to the largest finite magnitude.
    let magnitude = |k: usize| {
        let m = f.u[k].hypot(f.v[k]);
        (f.u[k].is_finite() && f.v[k].is_finite() && m.is_finite()).then_some(m)
    };
    let max_magnitude = (0..nx * ny).filter_map(magnitude).fold(0.0, f64::max);
    let top = if max_magnitude > 0.0 {
        max_magnitude
    } else {
        1.0
    };
    let colour = |m: f64| {
        let t = (m / top).clamp(0.0, 1.0);
        ViridisRGB::get_color(if t.is_finite() { t } else { 0.0 } * VIRIDIS_TOP)
    };

    let (chart, bar) = layout(root, f.title, f.x_label, f.y_label, x_range, y_range, true)?;

    // Pixels per data unit along each axis (y grows downwards in pixels).
    let origin = chart.backend_coord(&(x_range.0, y_range.0));
    let corner = chart.backend_coord(&(x_range.1, y_range.1));
    let px_x = f64::from(corner.0 - origin.0) / (x_range.1 - x_range.0);
    let px_y = f64::from(origin.1 - corner.1) / (y_range.1 - y_range.0);
    // Arrows follow (u, v) in data coordinates, so they are tangent to the field's integral
    // curves as plotted; they are scaled so that the longest spans ARROW_FILL of the smaller
    // pixel grid spacing.
    let cell_px = [
        min_spacing(f.x).map(|h| h * px_x),
        min_spacing(f.y).map(|h| h * px_y),
    ]
    .into_iter()
    .flatten()
    .reduce(f64::min)
    .unwrap_or((x_range.1 - x_range.0) * px_x);
    let pixel_vector = |k: usize| {
        let (du, dv) = (f.u[k] * px_x, -f.v[k] * px_y);
        (du.is_finite() && dv.is_finite() && du.hypot(dv).is_finite()).then_some((du, dv))
    };
    let longest = (0..nx * ny)
        .filter_map(pixel_vector)
        .map(|(du, dv)| du.hypot(dv))
        .fold(0.0, f64::max);
    let scale = if longest > 0.0 {
        ARROW_FILL * cell_px / longest
    } else {
        0.0
    };

    for i in 0..nx {
        for j in 0..ny {
            let k = i * ny + j;
            let (Some(m), Some((du, dv))) = (magnitude(k), pixel_vector(k)) else {
                continue;
            };
            let centre = chart.backend_coord(&(f.x[i], f.y[j]));
            draw_arrow(root, centre, (scale * du, scale * dv), colour(m))?;
        }
    }
    colour_bar(&bar, f.colour_label, (0.0, top), colour, &[])
}

/// Draws one arrow centred on `centre` spanning `delta` (pixels): a shaft and a filled
/// triangular head, or a dot if the arrow is too short to show a direction.
fn draw_arrow<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    centre: (i32, i32),
    delta: (f64, f64),
    colour: RGBColor,
) -> Result<()> {
    let length = delta.0.hypot(delta.1);
    if length.is_nan() || length < 3.0 {
        area.draw(&Circle::new(centre, 2, colour.filled()))
            .map_err(drawing)?;
        return Ok(());
    }
    let (cx, cy) = (f64::from(centre.0), f64::from(centre.1));
    let (x0, y0) = (cx - 0.5 * delta.0, cy - 0.5 * delta.1);
    let (x1, y1) = (cx + 0.5 * delta.0, cy + 0.5 * delta.1);
    let (ux, uy) = (delta.0 / length, delta.1 / length);
    let head = (0.35 * length).clamp(3.0, 14.0);
    let half_width = 0.5 * head;
    let (bx, by) = (x1 - head * ux, y1 - head * uy);
    let px = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    area.draw(&PathElement::new(
        vec![px(x0, y0), px(bx, by)],
        colour.stroke_width(2),
    ))
    .map_err(drawing)?;
    area.draw(&Polygon::new(
        vec![
            px(x1, y1),
            px(bx - half_width * uy, by + half_width * ux),
            px(bx + half_width * uy, by - half_width * ux),
        ],
        colour.filled(),
    ))
    .map_err(drawing)?;
    Ok(())
}

/// ColorBrewer's 11-class RdBu scheme, from blue (negative) through white to red (positive).
const RDBU: [(u8, u8, u8); 11] = [
    (5, 48, 97),
    (33, 102, 172),
    (67, 147, 195),
    (146, 197, 222),
    (209, 229, 240),
    (247, 247, 247),
    (253, 219, 199),
    (244, 165, 130),
    (214, 96, 77),
    (178, 24, 43),
    (103, 0, 31),
];

/// The diverging map at `t` in `[-1, 1]` (clamped): blue below zero, white at zero, red above.
fn diverging(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let pos = (t + 1.0) * 0.5 * (RDBU.len() - 1) as f64;
    let k = (pos.floor() as usize).min(RDBU.len() - 2);
    let w = pos - k as f64;
    let mix = |a: u8, b: u8| (f64::from(a) * (1.0 - w) + f64::from(b) * w).round() as u8;
    let (a, b) = (RDBU[k], RDBU[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Segments of the zero level set of the grid function `value(i, j)` at `(x[i], y[j])`, by
/// marching squares with linear interpolation along cell edges. Squares with a non-finite
/// corner are skipped; saddles are resolved by the sign of the centre average.
fn zero_contour(x: &[f64], y: &[f64], value: impl Fn(usize, usize) -> f64) -> Vec<[(f64, f64); 2]> {
    let mut segments = Vec::new();
    for i in 0..x.len().saturating_sub(1) {
        for j in 0..y.len().saturating_sub(1) {
            // Corners counter-clockwise from bottom-left.
            let corners = [
                ((x[i], y[j]), value(i, j)),
                ((x[i + 1], y[j]), value(i + 1, j)),
                ((x[i + 1], y[j + 1]), value(i + 1, j + 1)),
                ((x[i], y[j + 1]), value(i, j + 1)),
            ];
            if corners.iter().any(|(_, v)| !v.is_finite()) {
                continue;
            }
            // Crossing point on edge e (from corner e to corner e+1), if the sign changes.
            let crossing = |e: usize| {
                let ((xa, ya), fa) = corners[e];
                let ((xb, yb), fb) = corners[(e + 1) % 4];
                if (fa >= 0.0) == (fb >= 0.0) {
                    return None;
                }
                let t = fa / (fa - fb);
                Some((xa + t * (xb - xa), ya + t * (yb - ya)))
            };
            let points: Vec<(usize, (f64, f64))> =
                (0..4).filter_map(|e| crossing(e).map(|p| (e, p))).collect();
            match points.as_slice() {
                [(_, a), (_, b)] => segments.push([*a, *b]),
                [(_, p0), (_, p1), (_, p2), (_, p3)] => {
                    // Saddle: edges 0..3 all crossed. Pair the crossings so that the centre's
                    // sign region stays connected.
                    let centre = corners.iter().map(|(_, v)| v).sum::<f64>() / 4.0;
                    let bottom_left_positive = corners[0].1 >= 0.0;
                    if (centre >= 0.0) == bottom_left_positive {
                        // Corner 0's region reaches the centre: cut off corners 1 and 3.
                        segments.push([*p0, *p1]);
                        segments.push([*p2, *p3]);
                    } else {
                        // Corner 0 is cut off (together with corner 2).
                        segments.push([*p3, *p0]);
                        segments.push([*p1, *p2]);
                    }
                }
                _ => {}
            }
        }
    }
    segments
}

/// Labelled contour levels of a heat map: multiples of a "nice" step (1, 2, 2.5 or 5 × 10ᵏ)
/// chosen so that about eight levels fall strictly inside `(lo, hi)`; without zero when
/// `skip_zero` (the diverging maps draw the zero contour on their own).
fn contour_levels(lo: f64, hi: f64, skip_zero: bool) -> Vec<f64> {
    let span = hi - lo;
    if !(span.is_finite() && span > 0.0) {
        return Vec::new();
    }
    let raw = span / 8.0;
    let base = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * base)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * base);
    let first = (lo / step).floor() as i64 + 1;
    let last = (hi / step).ceil() as i64 - 1;
    (first..=last)
        .filter(|&k| !(skip_zero && k == 0))
        .map(|k| k as f64 * step)
        .filter(|v| *v > lo && *v < hi)
        .collect()
}

/// Pixel length of a polyline.
fn pixel_length(path: &[(i32, i32)]) -> f64 {
    path.windows(2)
        .map(|w| f64::from(w[1].0 - w[0].0).hypot(f64::from(w[1].1 - w[0].1)))
        .sum()
}

/// Contour lines of `f` at `levels` (thin, dark grey) with their values
/// written on them in a white box, near the middle of every long enough piece of line
/// (at most [`CONTOUR_LABELS_PER_LEVEL`] per level, none overlapping another label or
/// leaving the plot).
fn draw_level_contours<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &PixelMap,
    f: &HeatmapField,
    levels: &[f64],
    segmentwise: bool,
) -> Result<()> {
    let ny = f.y.len();
    let span = match (levels.first(), levels.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        _ => (0.0, 1.0),
    };
    let style = font(CONTOUR_LABEL_PX);
    let mut placed: Vec<Rect> = Vec::new();
    let mut labels = Vec::new();
    for &level in levels {
        let segments = zero_contour(f.x, f.y, |i, j| f.values[i * ny + j] - level);
        let pixel_segments: Vec<[(i32, i32); 2]> = segments
            .iter()
            .map(|&[a, b]| [round_px(map.px([a.0, a.1])), round_px(map.px([b.0, b.1]))])
            .collect();
        let mut chains = chain_segments(&pixel_segments);
        for chain in &chains {
            stroke(root, chain, LEVEL_LINE, 1, segmentwise)?;
        }
        // labels on the longest pieces first
        chains.sort_by(|a, b| pixel_length(b).total_cmp(&pixel_length(a)));
        let text = tick_label(level, span);
        let (w, h) = root
            .estimate_text_size(&text, &style)
            .map_err(drawing)
            .map(|(w, h)| (f64::from(w) + 6.0, f64::from(h) + 2.0))?;
        let mut count = 0;
        for chain in &chains {
            let length = pixel_length(chain);
            if count >= CONTOUR_LABELS_PER_LEVEL || length < 4.0 * w {
                break;
            }
            // the first of these points along the chain (by arc length) where the
            // label fits inside the plot and clear of the other labels
            let spot = [0.5, 0.3, 0.7, 0.15, 0.85].iter().find_map(|&frac| {
                let mut left = frac * length;
                let mut at = chain[0];
                for s in chain.windows(2) {
                    let d = f64::from(s[1].0 - s[0].0).hypot(f64::from(s[1].1 - s[0].1));
                    if d >= left {
                        at = s[0];
                        break;
                    }
                    left -= d;
                }
                let (cx, cy) = (f64::from(at.0), f64::from(at.1));
                let rect = Rect {
                    x0: cx - 0.5 * w,
                    y0: cy - 0.5 * h,
                    x1: cx + 0.5 * w,
                    y1: cy + 0.5 * h,
                };
                let inside = rect.x0 > map.rect.x0 + 2.0
                    && rect.x1 < map.rect.x1 - 2.0
                    && rect.y0 > map.rect.y0 + 2.0
                    && rect.y1 < map.rect.y1 - 2.0;
                let overlaps = placed.iter().any(|p| {
                    rect.x0 < p.x1 + 4.0
                        && p.x0 < rect.x1 + 4.0
                        && rect.y0 < p.y1 + 4.0
                        && p.y0 < rect.y1 + 4.0
                });
                (inside && !overlaps).then_some(rect)
            });
            if let Some(rect) = spot {
                placed.push(rect);
                labels.push((rect, text.clone()));
                count += 1;
            }
        }
    }
    // after every line, so that no line crosses a label
    for (rect, text) in labels {
        let corner = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
        root.draw(&Rectangle::new(
            [corner(rect.x0, rect.y0), corner(rect.x1, rect.y1)],
            WHITE.mix(0.85).filled(),
        ))
        .map_err(drawing)?;
        root.draw(&Text::new(
            text,
            corner(0.5 * (rect.x0 + rect.x1), 0.5 * (rect.y0 + rect.y1)),
            style.clone().pos(Pos::new(HPos::Center, VPos::Center)),
        ))
        .map_err(drawing)?;
    }
    Ok(())
}

/// The heat-map figure on any backend.
///
/// `curves` are drawn over the cells; `segmentwise` selects the bitmap-safe way of stroking
/// thick lines (see [`stroke`]).
fn draw_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    f: &HeatmapField,
    curves: &[Curve],
    segmentwise: bool,
    scale: ColourScale,
) -> Result<()> {
    let (nx, ny) = (f.x.len(), f.y.len());
    let (x_edges, y_edges) = grid_edges(f.x, f.y);
    let limit = f
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0, |acc: f64, v| acc.max(v.abs()));
    let limit = if limit > 0.0 { limit } else { 1.0 };
    let (lo, hi) = f
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    let (lo, hi) = if lo < hi {
        (lo, hi)
    } else if lo.is_finite() {
        (lo - 0.5 * lo.abs().max(1.0), lo + 0.5 * lo.abs().max(1.0))
    } else {
        (0.0, 1.0)
    };
    let colour = |v: f64| match scale {
        ColourScale::Diverging => diverging(v / limit),
        ColourScale::Sequential => {
            let t = ((v - lo) / (hi - lo)).clamp(0.0, 1.0);
            ViridisRGB::get_color(if t.is_finite() { t } else { 0.0 })
        }
    };

    let (mut chart, bar) = layout(
        root,
        f.title,
        f.x_label,
        f.y_label,
        (x_edges[0], x_edges[nx]),
        (y_edges[0], y_edges[ny]),
        false,
    )?;
    let (xe, ye) = (&x_edges, &y_edges);
    chart
        .draw_series((0..nx).flat_map(|i| {
            (0..ny).map(move |j| {
                let v = f.values[i * ny + j];
                let fill = if v.is_finite() { colour(v) } else { MISSING };
                Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], fill.filled())
            })
        }))
        .map_err(drawing)?;
    let map = PixelMap::new(&chart, (x_edges[0], x_edges[nx]), (y_edges[0], y_edges[ny]));
    let mut any_missing = false;
    for i in 0..nx {
        for j in 0..ny {
            if f.values[i * ny + j].is_finite() {
                continue;
            }
            any_missing = true;
            let (a, b) = (map.px([xe[i], ye[j]]), map.px([xe[i + 1], ye[j + 1]]));
            let cell = Rect {
                x0: a[0].min(b[0]),
                y0: a[1].min(b[1]),
                x1: a[0].max(b[0]),
                y1: a[1].max(b[1]),
            };
            // hatch lines anchored to the plot, so that they continue across cells
            for [p, q] in hatch_lines(cell, map.rect.x0 + map.rect.y1, HATCH_PX) {
                stroke(root, &[round_px(p), round_px(q)], MISSING_HATCH, 1, true)?;
            }
        }
    }
    let segments = match scale {
        ColourScale::Diverging => zero_contour(f.x, f.y, |i, j| f.values[i * ny + j]),
        ColourScale::Sequential => Vec::new(),
    };
    if curves.is_empty() {
        chart
            .draw_series(
                segments
                    .iter()
                    .map(|[a, b]| PathElement::new(vec![*a, *b], BLACK.stroke_width(2))),
            )
            .map_err(drawing)?;
    } else {
        // Dashed, so that it is not mistaken for a black path.
        let pixel_segments: Vec<[(i32, i32); 2]> = segments
            .iter()
            .map(|&[a, b]| [round_px(map.px([a.0, a.1])), round_px(map.px([b.0, b.1]))])
            .collect();
        for chain in chain_segments(&pixel_segments) {
            for dash in dashes(&chain, CONTOUR_DASH) {
                stroke(root, &dash, BLACK, 2, segmentwise)?;
            }
        }
    }
    let levels = match scale {
        ColourScale::Diverging => contour_levels(lo, hi, true),
        ColourScale::Sequential => contour_levels(lo, hi, false),
    };
    draw_level_contours(root, &map, f, &levels, segmentwise)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x_edges[0], y_edges[0]), (x_edges[nx], y_edges[ny])],
            BLACK.stroke_width(1),
        )))
        .map_err(drawing)?;
    if !curves.is_empty() {
        let mut ink = Vec::new();
        for (k, curve) in curves.iter().enumerate() {
            draw_curve(root, &map, curve, palette(k), segmentwise, &mut ink)?;
        }
        if curves.len() > 1 || curves.iter().any(|c| !c.label.is_empty()) {
            let mut entries: Vec<LegendEntry> = curves
                .iter()
                .enumerate()
                .map(|(k, c)| LegendEntry {
                    label: entry_label(&c.label, "path", k),
                    colour: palette(k),
                    line_px: CURVE_PX,
                    dashed: false,
                    arrow: true,
                    dots: false,
                    glyph: Glyph::Circle,
                })
                .collect();
            if !segments.is_empty() {
                entries.push(LegendEntry {
                    label: "zero contour".to_string(),
                    colour: BLACK,
                    line_px: 2,
                    dashed: true,
                    arrow: false,
                    dots: false,
                    glyph: Glyph::None,
                });
            }
            draw_legend(root, map.rect, &entries, &ink)?;
        }
    }
    match scale {
        ColourScale::Diverging => {
            colour_bar(&bar, f.colour_label, (-limit, limit), colour, &[0.0])?
        }
        ColourScale::Sequential => colour_bar(&bar, f.colour_label, (lo, hi), colour, &[])?,
    }
    if any_missing {
        missing_key(&bar)?;
    }
    Ok(())
}

/// Segments of the lines x + y = c (pixels, y down: "/" on screen) for c = `anchor` + k
/// `spacing`, clipped to `cell`.
fn hatch_lines(cell: Rect, anchor: f64, spacing: f64) -> Vec<[[f64; 2]; 2]> {
    let mut out = Vec::new();
    if spacing.is_nan() || spacing <= 0.0 || cell.x1 <= cell.x0 || cell.y1 <= cell.y0 {
        return out;
    }
    let first = ((cell.x0 + cell.y0 - anchor) / spacing).ceil() as i64;
    let last = ((cell.x1 + cell.y1 - anchor) / spacing).floor() as i64;
    for k in first..=last {
        let c = anchor + k as f64 * spacing;
        let (xa, xb) = ((c - cell.y1).max(cell.x0), (c - cell.y0).min(cell.x1));
        if xb > xa {
            out.push([[xa, c - xa], [xb, c - xb]]);
        }
    }
    out
}

/// The key of the hatched cells under the colour bar in `panel`: a hatched swatch and
/// "no estimate".
fn missing_key<DB: DrawingBackend>(panel: &DrawingArea<DB, Shift>) -> Result<()> {
    let (_, h) = panel.dim_in_pixel();
    let top = f64::from(h.saturating_sub(X_LABEL_AREA_PX)) + 14.0;
    let swatch = Rect {
        x0: 6.0,
        y0: top,
        x1: 40.0,
        y1: top + 22.0,
    };
    let corner = |x: f64, y: f64| (x.round() as i32, y.round() as i32);
    panel
        .draw(&Rectangle::new(
            [corner(swatch.x0, swatch.y0), corner(swatch.x1, swatch.y1)],
            MISSING.filled(),
        ))
        .map_err(drawing)?;
    for [p, q] in hatch_lines(swatch, swatch.x0 + swatch.y1, HATCH_PX) {
        panel
            .draw(&PathElement::new(
                vec![corner(p[0], p[1]), corner(q[0], q[1])],
                MISSING_HATCH.stroke_width(1),
            ))
            .map_err(drawing)?;
    }
    panel
        .draw(&Rectangle::new(
            [corner(swatch.x0, swatch.y0), corner(swatch.x1, swatch.y1)],
            MISSING_HATCH.stroke_width(1),
        ))
        .map_err(drawing)?;
    panel
        .draw(&Text::new(
            "no estimate",
            corner(swatch.x1 + 6.0, 0.5 * (swatch.y0 + swatch.y1)),
            font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    Ok(())
}

/// The `k`-th colour of the Okabe–Ito palette, cycling.
fn palette(k: usize) -> RGBColor {
    OKABE_ITO[k % OKABE_ITO.len()]
}

/// The legend text of item `k`: its label, or `"<kind> <k + 1>"` if that is empty.
fn entry_label(label: &str, kind: &str, k: usize) -> String {
    if label.is_empty() {
        format!("{kind} {}", k + 1)
    } else {
        label.to_string()
    }
}

/// An axis-aligned rectangle in pixels (`x0 <= x1`, `y0 <= y1`; y grows downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
}

impl Rect {
    fn contains(&self, [x, y]: [f64; 2]) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }
}

/// Maps the data coordinates of a chart to fractional backend pixels.
#[derive(Debug, Clone, Copy)]
struct PixelMap {
    /// The lower-left corner of the data range and its pixel position.
    origin: [f64; 2],
    origin_px: [f64; 2],
    /// Pixels per data unit along x and y (negative for y, which grows downwards).
    scale: [f64; 2],
    /// The plotting area in pixels.
    rect: Rect,
}

impl PixelMap {
    fn new<DB: DrawingBackend>(
        chart: &Chart<'_, DB>,
        x_range: (f64, f64),
        y_range: (f64, f64),
    ) -> Self {
        let (left, bottom) = chart.backend_coord(&(x_range.0, y_range.0));
        let (right, top) = chart.backend_coord(&(x_range.1, y_range.1));
        let (left, bottom) = (f64::from(left), f64::from(bottom));
        let (right, top) = (f64::from(right), f64::from(top));
        Self {
            origin: [x_range.0, y_range.0],
            origin_px: [left, bottom],
            scale: [
                (right - left) / (x_range.1 - x_range.0),
                (top - bottom) / (y_range.1 - y_range.0),
            ],
            rect: Rect {
                x0: left.min(right),
                y0: top.min(bottom),
                x1: left.max(right),
                y1: top.max(bottom),
            },
        }
    }

    /// The pixel position of a data point (not finite if the point is not).
    fn px(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        [
            self.origin_px[0] + (x - self.origin[0]) * self.scale[0],
            self.origin_px[1] + (y - self.origin[1]) * self.scale[1],
        ]
    }
}

/// Rounds a pixel position to the backend's integer pixels.
fn round_px([x, y]: [f64; 2]) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// The parameter interval `(t0, t1)` of the part of segment `a`–`b` inside `rect`
/// (Liang–Barsky), or `None` if the segment misses it.
fn clip_segment(a: [f64; 2], b: [f64; 2], rect: Rect) -> Option<(f64, f64)> {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a[0] - rect.x0),
        (dx, rect.x1 - a[0]),
        (-dy, a[1] - rect.y0),
        (dy, rect.y1 - a[1]),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
            continue;
        }
        let r = q / p;
        if p < 0.0 {
            if r > t1 {
                return None;
            }
            t0 = t0.max(r);
        } else {
            if r < t0 {
                return None;
            }
            t1 = t1.min(r);
        }
    }
    Some((t0, t1))
}

/// The visible pieces of the polyline through `points` (pixels): the line is broken at
/// non-finite points and clipped to `rect`. Each piece has at least two points.
fn visible_runs(points: &[[f64; 2]], rect: Rect) -> Vec<Vec<[f64; 2]>> {
    let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let lerp =
        |a: [f64; 2], b: [f64; 2], t: f64| [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
    let mut runs = Vec::new();
    let mut run: Vec<[f64; 2]> = Vec::new();
    let mut flush = |run: &mut Vec<[f64; 2]>| {
        if run.len() >= 2 {
            runs.push(std::mem::take(run));
        } else {
            run.clear();
        }
    };
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        if !(finite(&a) && finite(&b)) {
            flush(&mut run);
            continue;
        }
        let Some((t0, t1)) = clip_segment(a, b, rect) else {
            flush(&mut run);
            continue;
        };
        if t0 > 0.0 || run.is_empty() {
            flush(&mut run);
            run.push(lerp(a, b, t0));
        }
        run.push(lerp(a, b, t1));
        if t1 < 1.0 {
            flush(&mut run);
        }
    }
    flush(&mut run);
    runs
}

/// Integer pixel path of a run, without repeated consecutive points.
fn int_path(run: &[[f64; 2]]) -> Vec<(i32, i32)> {
    let mut path: Vec<(i32, i32)> = run.iter().map(|&p| round_px(p)).collect();
    path.dedup();
    path
}

/// The point at fraction `frac` of the total length of `runs` and the unit direction of
/// travel there, or `None` if the runs are shorter than `min_len` pixels.
fn point_along(runs: &[Vec<[f64; 2]>], frac: f64, min_len: f64) -> Option<([f64; 2], [f64; 2])> {
    let length = |a: [f64; 2], b: [f64; 2]| (b[0] - a[0]).hypot(b[1] - a[1]);
    let segments = || runs.iter().flat_map(|r| r.windows(2)).map(|w| (w[0], w[1]));
    let total: f64 = segments().map(|(a, b)| length(a, b)).sum();
    if !(total.is_finite() && total >= min_len && total > 0.0) {
        return None;
    }
    let mut left = frac.clamp(0.0, 1.0) * total;
    let mut last = None;
    for (a, b) in segments() {
        let l = length(a, b);
        if l <= 0.0 {
            continue;
        }
        let dir = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
        if left <= l {
            let t = left / l;
            return Some(([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])], dir));
        }
        left -= l;
        last = Some((b, dir));
    }
    last
}

/// Points every few pixels along `runs`, used to keep the legend off the lines.
fn densify(runs: &[Vec<[f64; 2]>], ink: &mut Vec<[f64; 2]>) {
    const STEP_PX: f64 = 6.0;
    for run in runs {
        ink.extend(run.first());
        for w in run.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = ((b[0] - a[0]).hypot(b[1] - a[1]) / STEP_PX)
                .ceil()
                .clamp(1.0, 1e4) as usize;
            ink.extend((1..=n).map(|k| {
                let t = k as f64 / n as f64;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            }));
        }
    }
}

/// Strokes the pixel path `path` with a line of `width` pixels.
///
/// plotters fills a thick path as one polygon around its outline, which leaves holes where
/// the line crosses itself or turns back sharply. With `segmentwise` (for the bitmap
/// backend), each segment is filled on its own and the joints are rounded with discs; the SVG
/// backend strokes paths properly and gets the path as one `<polyline>`.
fn stroke<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    path: &[(i32, i32)],
    colour: RGBColor,
    width: u32,
    segmentwise: bool,
) -> Result<()> {
    if path.len() < 2 {
        return Ok(());
    }
    let style = colour.stroke_width(width);
    if segmentwise && width > 1 {
        for w in path.windows(2) {
            area.draw(&PathElement::new(vec![w[0], w[1]], style))
                .map_err(drawing)?;
        }
        // A disc of radius 1 is a plus sign that pokes out of a 2 px line.
        let radius = (width - 1) / 2;
        if radius > 0 {
            for &p in &path[1..path.len() - 1] {
                area.draw(&Circle::new(p, radius, colour.filled()))
                    .map_err(drawing)?;
            }
        }
    } else {
        area.draw(&PathElement::new(path.to_vec(), style))
            .map_err(drawing)?;
    }
    Ok(())
}

/// Joins segments (pixels) that share endpoints into polylines.
fn chain_segments(segments: &[[(i32, i32); 2]]) -> Vec<Vec<(i32, i32)>> {
    use std::collections::{HashMap, VecDeque};
    let mut at: HashMap<(i32, i32), Vec<usize>> = HashMap::new();
    for (k, segment) in segments.iter().enumerate() {
        for &p in segment {
            at.entry(p).or_default().push(k);
        }
    }
    let mut used = vec![false; segments.len()];
    let mut chains = Vec::new();
    for first in 0..segments.len() {
        if used[first] {
            continue;
        }
        used[first] = true;
        let mut chain: VecDeque<(i32, i32)> = segments[first].into_iter().collect();
        for forward in [true, false] {
            loop {
                let end = if forward { chain.back() } else { chain.front() };
                let Some(&end) = end else { break };
                let next = at
                    .get(&end)
                    .and_then(|ks| ks.iter().copied().find(|&k| !used[k]));
                let Some(k) = next else { break };
                used[k] = true;
                let [a, b] = segments[k];
                let other = if a == end { b } else { a };
                if forward {
                    chain.push_back(other);
                } else {
                    chain.push_front(other);
                }
            }
        }
        let mut chain: Vec<(i32, i32)> = chain.into();
        chain.dedup();
        chains.push(chain);
    }
    chains
}

/// Splits the pixel polyline `path` into dashes: `(on, off)` pixels of line and of gap.
fn dashes(path: &[(i32, i32)], (on, off): (f64, f64)) -> Vec<Vec<(i32, i32)>> {
    let point = |p: (i32, i32)| [f64::from(p.0), f64::from(p.1)];
    let mut result = Vec::new();
    let Some(&first) = path.first() else {
        return result;
    };
    let mut dash = vec![first];
    let (mut drawing_dash, mut left) = (true, on);
    for w in path.windows(2) {
        let (a, b) = (point(w[0]), point(w[1]));
        let length = (b[0] - a[0]).hypot(b[1] - a[1]);
        let mut pos = 0.0;
        while pos < length {
            let step = left.min(length - pos);
            pos += step;
            left -= step;
            let t = pos / length;
            let here = round_px([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            if drawing_dash {
                dash.push(here);
            }
            if left <= 0.0 {
                if drawing_dash {
                    dash.dedup();
                    if dash.len() > 1 {
                        result.push(std::mem::take(&mut dash));
                    }
                    dash.clear();
                    left = off;
                } else {
                    dash = vec![here];
                    left = on;
                }
                drawing_dash = !drawing_dash;
            }
        }
    }
    dash.dedup();
    if drawing_dash && dash.len() > 1 {
        result.push(dash);
    }
    result
}

/// Marker shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Glyph {
    None,
    Circle,
    Square,
}

/// Draws a filled marker of "radius" `r` pixels centred on `centre`.
fn draw_glyph<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    glyph: Glyph,
    centre: (i32, i32),
    r: i32,
    colour: RGBColor,
) -> Result<()> {
    let r = r.max(1);
    match glyph {
        Glyph::None => Ok(()),
        Glyph::Circle => area
            .draw(&Circle::new(centre, r.unsigned_abs(), colour.filled()))
            .map_err(drawing),
        Glyph::Square => {
            // A square looks larger than a circle of the same radius.
            let h = (f64::from(r) * 0.9).round() as i32;
            area.draw(&Rectangle::new(
                [(centre.0 - h, centre.1 - h), (centre.0 + h, centre.1 + h)],
                colour.filled(),
            ))
            .map_err(drawing)
        }
    }
}

/// The corners (pixels) of an arrowhead centred on `centre` pointing along the unit vector
/// `dir`, `scale` times the standard size.
fn arrowhead(centre: [f64; 2], dir: [f64; 2], scale: f64) -> Vec<(i32, i32)> {
    let half_len = 0.5 * ARROWHEAD_LEN * scale;
    let half_width = ARROWHEAD_HALF_WIDTH * scale;
    let [ux, uy] = dir;
    let (nx, ny) = (-uy, ux);
    let [cx, cy] = centre;
    let base = [cx - half_len * ux, cy - half_len * uy];
    vec![
        round_px([cx + half_len * ux, cy + half_len * uy]),
        round_px([base[0] + half_width * nx, base[1] + half_width * ny]),
        round_px([base[0] - half_width * nx, base[1] - half_width * ny]),
    ]
}

/// Draws one path over a heat map in `colour`: casing, line, direction arrowhead and start
/// marker. Appends points along the visible line to `ink`.
fn draw_curve<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &PixelMap,
    curve: &Curve,
    colour: RGBColor,
    segmentwise: bool,
    ink: &mut Vec<[f64; 2]>,
) -> Result<()> {
    let finite = |p: &&[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut points: Vec<[f64; 2]> = curve.points.iter().map(|&p| map.px(p)).collect();
    if curve.closed
        && let (Some(&first), Some(&last)) = (curve.points.first(), curve.points.last())
        && finite(&&first)
        && finite(&&last)
        && first != last
    {
        points.push(map.px(first));
    }
    let runs = visible_runs(&points, map.rect);
    let paths: Vec<Vec<(i32, i32)>> = runs.iter().map(|r| int_path(r)).collect();
    let arrow = point_along(&runs, ARROWHEAD_AT, 3.0 * ARROWHEAD_LEN);
    let start = points
        .iter()
        .find(finite)
        .filter(|&&p| map.rect.contains(p))
        .map(|&p| round_px(p));
    let head = arrow.map(|(centre, dir)| arrowhead(centre, dir, 1.0));
    // The white casing of everything first, so that it only shows around the outside.
    let casing_grow = (CASING_PX - CURVE_PX) / 2;
    for path in &paths {
        stroke(root, path, WHITE, CASING_PX, segmentwise)?;
    }
    if let Some(head) = &head {
        // Around once and on to the second corner, so that every corner is a joint.
        let mut outline = head.clone();
        outline.extend_from_slice(&head[..2]);
        stroke(root, &outline, WHITE, 2 * casing_grow + 1, segmentwise)?;
    }
    if let Some(start) = start {
        let r = START_PX + casing_grow as i32;
        draw_glyph(root, Glyph::Circle, start, r, WHITE)?;
    }
    for path in &paths {
        stroke(root, path, colour, CURVE_PX, segmentwise)?;
    }
    if let Some(head) = head {
        root.draw(&Polygon::new(head, colour.filled()))
            .map_err(drawing)?;
    }
    if let Some(start) = start {
        draw_glyph(root, Glyph::Circle, start, START_PX, colour)?;
    }
    densify(&runs, ink);
    Ok(())
}

/// One line of a legend: a sample of the line (if `line_px > 0`) with its decorations, and
/// the label.
#[derive(Debug, Clone, PartialEq)]
struct LegendEntry {
    label: String,
    colour: RGBColor,
    line_px: u32,
    /// Whether the line is dashed.
    dashed: bool,
    /// An arrowhead in the middle of the sample.
    arrow: bool,
    /// Point markers along the sample.
    dots: bool,
    /// A marker at the start of the sample (or in its middle if there is no line).
    glyph: Glyph,
}

/// Legend box geometry (pixels): padding, row height, line sample length, gap before the
/// label, and the inset of the box from the plotting area's edges.
const LEGEND_PAD: i32 = 10;
const LEGEND_ROW: i32 = 26;
const LEGEND_SAMPLE: i32 = 46;
const LEGEND_GAP: i32 = 10;
const LEGEND_INSET: f64 = 10.0;

/// The size (width, height) in pixels of the legend box [`draw_legend`] draws for `entries`.
fn legend_size<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<(f64, f64)> {
    let style = font(TICK_PX);
    let mut text_width = 0;
    for entry in entries {
        let (w, _) = root
            .estimate_text_size(&entry.label, &style)
            .map_err(drawing)?;
        text_width = text_width.max(i32::try_from(w).unwrap_or(i32::MAX / 4));
    }
    Ok((
        f64::from(2 * LEGEND_PAD + LEGEND_SAMPLE + LEGEND_GAP + text_width),
        f64::from(LEGEND_PAD + LEGEND_ROW * entries.len() as i32),
    ))
}

/// Draws a legend box inside `rect` (pixels), in the corner that covers the fewest `ink`
/// points (upper right, upper left, lower right, lower left on ties).
fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    entries: &[LegendEntry],
    ink: &[[f64; 2]],
) -> Result<()> {
    const PAD: i32 = LEGEND_PAD;
    const ROW: i32 = LEGEND_ROW;
    const SAMPLE: i32 = LEGEND_SAMPLE;
    const GAP: i32 = LEGEND_GAP;
    const INSET: f64 = LEGEND_INSET;
    if entries.is_empty() {
        return Ok(());
    }
    let style = font(TICK_PX);
    let (width, height) = legend_size(root, entries)?;
    let corners = [
        (rect.x1 - INSET - width, rect.y0 + INSET),
        (rect.x0 + INSET, rect.y0 + INSET),
        (rect.x1 - INSET - width, rect.y1 - INSET - height),
        (rect.x0 + INSET, rect.y1 - INSET - height),
    ];
    let covered = |&(x, y): &(f64, f64)| {
        let margin = 4.0;
        let area = Rect {
            x0: x - margin,
            y0: y - margin,
            x1: x + width + margin,
            y1: y + height + margin,
        };
        ink.iter().filter(|&&p| area.contains(p)).count()
    };
    let mut best = corners[0];
    let mut best_count = covered(&best);
    for corner in &corners[1..] {
        let count = covered(corner);
        if count < best_count {
            (best, best_count) = (*corner, count);
        }
    }
    let (left, top) = (best.0.round() as i32, best.1.round() as i32);
    let (right, bottom) = (left + width.round() as i32, top + height.round() as i32);
    root.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        WHITE.mix(0.88).filled(),
    ))
    .map_err(drawing)?;
    root.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        RGBColor(130, 130, 130).stroke_width(1),
    ))
    .map_err(drawing)?;
    for (k, entry) in entries.iter().enumerate() {
        let y = top + PAD / 2 + ROW * k as i32 + ROW / 2;
        let (x0, x1) = (left + PAD, left + PAD + SAMPLE);
        let middle = (x0 + x1) / 2;
        if entry.line_px > 0 {
            let line = [(x0, y), (x1, y)];
            let pieces = if entry.dashed {
                dashes(&line, CONTOUR_DASH)
            } else {
                vec![line.to_vec()]
            };
            for piece in pieces {
                stroke(root, &piece, entry.colour, entry.line_px, true)?;
            }
        }
        if entry.dots {
            for x in [x0 + 6, middle, x1 - 6] {
                draw_glyph(root, Glyph::Circle, (x, y), POINT_PX, entry.colour)?;
            }
        }
        if entry.arrow {
            let centre = [f64::from(middle + 4), f64::from(y)];
            let head = arrowhead(centre, [1.0, 0.0], 0.8);
            root.draw(&Polygon::new(head, entry.colour.filled()))
                .map_err(drawing)?;
        }
        let glyph_x = if entry.line_px > 0 { x0 + 4 } else { middle };
        draw_glyph(root, entry.glyph, (glyph_x, y), START_PX - 1, entry.colour)?;
        root.draw(&Text::new(
            entry.label.as_str(),
            (x1 + GAP, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    }
    Ok(())
}

/// The range of the finite `values` widened by 5 % on each side; a single value gets ±5 %
/// of its size (±1 for zero) and no values give `(0, 1)`.
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let margin = if span > 0.0 {
        0.05 * span
    } else if lo != 0.0 {
        0.05 * lo.abs()
    } else {
        1.0
    };
    let range = (lo - margin, hi + margin);
    if (range.1 - range.0).is_finite() && range.1 > range.0 {
        range
    } else if span.is_finite() && span > 0.0 {
        (lo, hi)
    } else {
        (-1.0, 1.0)
    }
}

/// Widens one of the ranges so that a plotting area of `size` pixels shows both axes at the
/// same scale, keeping the centres.
fn equal_aspect(
    x_range: (f64, f64),
    y_range: (f64, f64),
    (width, height): (u32, u32),
) -> ((f64, f64), (f64, f64)) {
    if width == 0 || height == 0 {
        return (x_range, y_range);
    }
    let (w, h) = (f64::from(width), f64::from(height));
    let per_px = ((x_range.1 - x_range.0) / w).max((y_range.1 - y_range.0) / h);
    let widen = |(lo, hi): (f64, f64), px: f64| {
        let (centre, half) = (0.5 * (lo + hi), 0.5 * per_px * px);
        let range = (centre - half, centre + half);
        if range.0.is_finite() && range.1.is_finite() && range.1 > range.0 {
            range
        } else {
            (lo, hi)
        }
    };
    (widen(x_range, w), widen(y_range, h))
}

/// The line-plot figure on any backend.
fn draw_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
    segmentwise: bool,
) -> Result<()> {
    draw_line_plot_in(root, root, plot, segmentwise, true)
}

/// The line-plot figure in the part `area` of the whole drawing `root` (the pixel-level
/// drawing uses backend coordinates, so it goes through `root`); without its legend unless
/// `legend` (e.g. when one legend outside serves several panels).
fn draw_line_plot_in<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    area: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
    segmentwise: bool,
    legend: bool,
) -> Result<()> {
    let finite = |p: &&[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let all = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(finite)
    };
    let mut x_range = padded_range(all().map(|p| p[0]));
    let mut y_range = padded_range(all().map(|p| p[1]));
    let body = titled_body(area, &plot.title)?;
    if plot.equal_aspect {
        (x_range, y_range) = equal_aspect(x_range, y_range, plotting_size(&body)?);
    }
    let chart = axes(&body, &plot.x_label, &plot.y_label, x_range, y_range, true)?;
    let map = PixelMap::new(&chart, x_range, y_range);
    let lines: Vec<Line<'_>> = plot
        .series
        .iter()
        .enumerate()
        .map(|(k, s)| Line {
            points: &s.points,
            label: &s.label,
            colour: k,
            dashed: false,
            markers: s.markers,
        })
        .collect();
    let ink = draw_lines(root, &map, &lines, segmentwise)?;
    if legend {
        draw_legend(root, map.rect, &line_legend(&lines), &ink)?;
    }
    Ok(())
}

/// A line as drawn by [`line_plot`] and [`styled_line_plot`].
struct Line<'a> {
    points: &'a [[f64; 2]],
    label: &'a str,
    /// Index into the Okabe–Ito palette.
    colour: usize,
    dashed: bool,
    markers: bool,
}

/// Draws `lines` in the chart of `map`: each a 2 px line (dashed if asked, broken at
/// non-finite points and at the plotting area's edge), dots on every point if asked, a filled
/// circle on its first visible point and a filled square on its last. Returns the ink (pixel
/// points along the lines) that a legend must not cover.
fn draw_lines<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &PixelMap,
    lines: &[Line<'_>],
    segmentwise: bool,
) -> Result<Vec<[f64; 2]>> {
    let finite = |p: &&[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let mut ink = Vec::new();
    for line in lines {
        let colour = palette(line.colour);
        let points: Vec<[f64; 2]> = line.points.iter().map(|&p| map.px(p)).collect();
        let runs = visible_runs(&points, map.rect);
        for run in &runs {
            let path = int_path(run);
            if line.dashed {
                for dash in dashes(&path, SERIES_DASH) {
                    stroke(root, &dash, colour, LINE_PX, segmentwise)?;
                }
            } else {
                stroke(root, &path, colour, LINE_PX, segmentwise)?;
            }
        }
        let visible: Vec<(i32, i32)> = points
            .iter()
            .filter(finite)
            .filter(|&&p| map.rect.contains(p))
            .map(|&p| round_px(p))
            .collect();
        if line.markers {
            for &p in &visible {
                draw_glyph(root, Glyph::Circle, p, POINT_PX, colour)?;
            }
        }
        if let Some(&last) = visible.last()
            && visible.len() > 1
        {
            draw_glyph(root, Glyph::Square, last, SERIES_END_PX + 1, colour)?;
        }
        if let Some(&first) = visible.first() {
            draw_glyph(root, Glyph::Circle, first, SERIES_END_PX, colour)?;
        }
        densify(&runs, &mut ink);
        ink.extend(
            points
                .iter()
                .filter(finite)
                .filter(|&&p| map.rect.contains(p)),
        );
    }
    Ok(ink)
}

/// The legend of `lines`: one entry per line (unlabelled ones read "series 1", ...), then
/// the start and end markers; none for a single unlabelled line.
fn line_legend(lines: &[Line<'_>]) -> Vec<LegendEntry> {
    if lines.len() <= 1 && lines.iter().all(|l| l.label.is_empty()) {
        return Vec::new();
    }
    let mut entries: Vec<LegendEntry> = lines
        .iter()
        .enumerate()
        .map(|(k, l)| LegendEntry {
            label: entry_label(l.label, "series", k),
            colour: palette(l.colour),
            line_px: LINE_PX,
            dashed: l.dashed,
            arrow: false,
            dots: l.markers,
            glyph: Glyph::None,
        })
        .collect();
    for (label, glyph) in [("start", Glyph::Circle), ("end", Glyph::Square)] {
        entries.push(LegendEntry {
            label: label.to_string(),
            colour: MARKER_KEY,
            line_px: 0,
            dashed: false,
            arrow: false,
            dots: false,
            glyph,
        });
    }
    entries
}

/// The ellipse `{d : dᵀ M d = 1}` of a 2×2 matrix, centred on the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
struct UnitEllipse {
    /// The two semi-axes (along the eigenvectors of `M`, of lengths `1/sqrt(eigenvalue)`):
    /// the ellipse is `cos(t) * axes[0] + sin(t) * axes[1]`.
    axes: [[f64; 2]; 2],
    /// Half the width and half the height of its bounding box.
    half_extent: [f64; 2],
}

impl UnitEllipse {
    /// The ellipse of the row-major matrix `m` (`[m00, m01, m10, m11]`), or `None` unless `m`
    /// is finite and its symmetric part (the only part `dᵀ M d` sees) positive definite.
    fn of(m: &[f64]) -> Option<Self> {
        let &[m00, m01, m10, m11] = m else {
            return None;
        };
        if ![m00, m01, m10, m11].iter().all(|v| v.is_finite()) {
            return None;
        }
        let (a, b, c) = (m00, 0.5 * (m01 + m10), m11);
        let det = a * c - b * b;
        if !(a > 0.0 && det > 0.0 && det.is_finite()) {
            return None;
        }
        // Eigenvalues l1 >= l2 > 0; the eigenvector of l1 is at angle phi.
        let l1 = 0.5 * (a + c) + (0.5 * (a - c)).hypot(b);
        let l2 = det / l1;
        let phi = 0.5 * (2.0 * b).atan2(a - c);
        let (sin, cos) = phi.sin_cos();
        let (r1, r2) = (l1.sqrt().recip(), l2.sqrt().recip());
        let ellipse = Self {
            axes: [[cos * r1, sin * r1], [-sin * r2, cos * r2]],
            // Half extents of {d : dᵀ M d = 1} are sqrt of the diagonal of M⁻¹.
            half_extent: [(c / det).sqrt(), (a / det).sqrt()],
        };
        let values = ellipse.axes.iter().flatten().chain(&ellipse.half_extent);
        values.clone().all(|v| v.is_finite()).then_some(ellipse)
    }

    /// `n` points around the ellipse scaled by `scale` and centred on `centre`.
    fn outline(&self, centre: [f64; 2], scale: f64, n: usize) -> Vec<[f64; 2]> {
        let [[ax, ay], [bx, by]] = self.axes;
        (0..n)
            .map(|k| {
                let (s, c) = (std::f64::consts::TAU * k as f64 / n as f64).sin_cos();
                [
                    centre[0] + scale * (c * ax + s * bx),
                    centre[1] + scale * (c * ay + s * by),
                ]
            })
            .collect()
    }
}

/// At most `max` evenly spaced indices out of `0..n`, centred in the range (all of them if
/// `n <= max`).
fn subsample(n: usize, max: usize) -> Vec<usize> {
    if n <= max || max < 2 {
        return (0..n.min(max.max(1))).collect();
    }
    let stride = (n - 1).div_ceil(max - 1);
    let count = (n - 1) / stride + 1;
    let offset = (n - 1 - (count - 1) * stride) / 2;
    (0..count).map(|k| offset + k * stride).collect()
}

/// For each picked index, the distance to the nearest other picked grid coordinate
/// (`fallback` if only one index is picked).
fn local_spacing(axis: &[f64], picks: &[usize], fallback: f64) -> Vec<f64> {
    (0..picks.len())
        .map(|p| {
            let before = p.checked_sub(1).map(|q| axis[picks[p]] - axis[picks[q]]);
            let after = picks.get(p + 1).map(|&q| axis[q] - axis[picks[p]]);
            match (before, after) {
                (Some(a), Some(b)) => a.min(b),
                (Some(h), None) | (None, Some(h)) => h,
                (None, None) => fallback,
            }
        })
        .collect()
}

/// The closed polygon `points` (pixels, star-shaped around `centre`) with every vertex moved
/// `distance` pixels outwards (inwards if negative) along the normal there.
fn offset_polygon(points: &[[f64; 2]], centre: [f64; 2], distance: f64) -> Vec<(i32, i32)> {
    let n = points.len();
    let mut result: Vec<(i32, i32)> = (0..n)
        .map(|k| {
            let p = points[k];
            let (prev, next) = (points[(k + n - 1) % n], points[(k + 1) % n]);
            let (tx, ty) = (next[0] - prev[0], next[1] - prev[1]);
            let length = tx.hypot(ty);
            if !(length.is_finite() && length > 0.0) {
                return round_px(p);
            }
            let (mut nx, mut ny) = (ty / length, -tx / length);
            if nx * (p[0] - centre[0]) + ny * (p[1] - centre[1]) < 0.0 {
                (nx, ny) = (-nx, -ny);
            }
            round_px([p[0] + distance * nx, p[1] + distance * ny])
        })
        .collect();
    result.dedup();
    result
}

/// A number with about three significant digits, for captions.
fn short_number(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{v}");
    }
    let exp = v.abs().log10().floor() as i32;
    if (-3..5).contains(&exp) {
        let decimals = (2 - exp).clamp(0, 6) as usize;
        let text = format!("{v:.decimals$}");
        if text.contains('.') {
            text.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            text
        }
    } else {
        let text = format!("{v:.2e}");
        match text.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => text,
        }
    }
}

/// The unit-cost ellipses of `f` at the grid points `is` × `js`, with their centres, the
/// number of points left out (no positive-definite metric) and the common scale factor that
/// makes the widest or tallest ellipse span [`ELLIPSE_FILL_FRACTION`] of its local grid
/// spacing. `fallback` is the spacing along an axis with a single point.
fn place_ellipses(
    f: &EllipseField,
    is: &[usize],
    js: &[usize],
    fallback: (f64, f64),
) -> (Vec<([f64; 2], UnitEllipse)>, usize, f64) {
    let ny = f.y.len();
    let (hx, hy) = (
        local_spacing(f.x, is, fallback.0),
        local_spacing(f.y, js, fallback.1),
    );
    let mut ellipses = Vec::new();
    let mut skipped = 0;
    let mut scale = f64::INFINITY;
    for (p, &i) in is.iter().enumerate() {
        for (q, &j) in js.iter().enumerate() {
            let k = 4 * (i * ny + j);
            let Some(ellipse) = f.metric.get(k..k + 4).and_then(UnitEllipse::of) else {
                skipped += 1;
                continue;
            };
            let fit = 0.5 * ELLIPSE_FILL_FRACTION;
            scale = scale
                .min(fit * hx[p] / ellipse.half_extent[0])
                .min(fit * hy[q] / ellipse.half_extent[1]);
            ellipses.push(([f.x[i], f.y[j]], ellipse));
        }
    }
    (ellipses, skipped, scale)
}

/// The metric-ellipse figure on any backend.
fn draw_ellipses<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    f: &EllipseField,
) -> Result<()> {
    let (nx, ny) = (f.x.len(), f.y.len());
    let (is, js) = (
        subsample(nx, MAX_ELLIPSES_PER_AXIS),
        subsample(ny, MAX_ELLIPSES_PER_AXIS),
    );
    // The plot shows the whole grid and the cells of the drawn points (larger when the grid
    // is thinned out), so that no ellipse crosses the frame.
    let (x_edges, y_edges) = grid_edges(f.x, f.y);
    let picked_x: Vec<f64> = is.iter().map(|&i| f.x[i]).collect();
    let picked_y: Vec<f64> = js.iter().map(|&j| f.y[j]).collect();
    let (picked_x_edges, picked_y_edges) = grid_edges(&picked_x, &picked_y);
    let hull = |full: &[f64], picked: &[f64]| {
        let (a, b) = (full[0], full[full.len() - 1]);
        let (c, d) = (picked[0], picked[picked.len() - 1]);
        (a.min(c), b.max(d))
    };
    let mut x_range = hull(&x_edges, &picked_x_edges);
    let mut y_range = hull(&y_edges, &picked_y_edges);
    let (x_span, y_span) = (x_range.1 - x_range.0, y_range.1 - y_range.0);

    let body = titled_body(root, f.title)?;
    let (_, body_height) = body.dim_in_pixel();
    let (main, caption) = body.split_vertically(body_height.saturating_sub(CAPTION_PX));
    let ratio = x_span / y_span;
    if (1.0 / MAX_EQUAL_ASPECT_RATIO..=MAX_EQUAL_ASPECT_RATIO).contains(&ratio) {
        (x_range, y_range) = equal_aspect(x_range, y_range, plotting_size(&main)?);
    }
    let chart = axes(&main, f.x_label, f.y_label, x_range, y_range, true)?;
    let map = PixelMap::new(&chart, x_range, y_range);

    let (ellipses, skipped, scale) = place_ellipses(f, &is, &js, (x_span, y_span));
    for (centre, ellipse) in &ellipses {
        // The outline is a 2 px ring between two filled polygons: plotters' thick strokes
        // come out ragged on bitmaps, but its polygon fills of convex shapes are clean.
        let [w, h] = [
            scale * ellipse.half_extent[0] * map.scale[0].abs(),
            scale * ellipse.half_extent[1] * map.scale[1].abs(),
        ];
        let perimeter = std::f64::consts::PI * (w + h);
        let n = (perimeter / 2.0).clamp(24.0, 160.0) as usize;
        let outline: Vec<[f64; 2]> = ellipse
            .outline(*centre, scale, n)
            .into_iter()
            .map(|p| map.px(p))
            .collect();
        let centre_px = map.px(*centre);
        let ring = ELLIPSE_EDGE_PX / 2.0;
        root.draw(&Polygon::new(
            offset_polygon(&outline, centre_px, ring),
            ELLIPSE_EDGE.filled(),
        ))
        .map_err(drawing)?;
        if w.min(h) > 2.0 * ring + 1.0 {
            root.draw(&Polygon::new(
                offset_polygon(&outline, centre_px, -ring),
                ELLIPSE_FILL.filled(),
            ))
            .map_err(drawing)?;
        }
        let dot = round_px(map.px(*centre));
        draw_glyph(root, Glyph::Circle, dot, 2, ELLIPSE_EDGE)?;
    }

    let mut text = if ellipses.is_empty() {
        "no grid point has a finite, positive-definite metric".to_string()
    } else {
        format!(
            "unit-cost ellipses dᵀ M d = 1, scaled by {}",
            short_number(scale)
        )
    };
    if skipped > 0 && !ellipses.is_empty() {
        let s = if skipped == 1 { "" } else { "s" };
        text.push_str(&format!("; {skipped} point{s} with M not pos. definite"));
    }
    let (_, caption_height) = caption.dim_in_pixel();
    let x = (map.rect.x0.round() as i32).max(0);
    caption
        .draw(&Text::new(
            text,
            (x, i32::try_from(caption_height / 2).unwrap_or(0)),
            font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failing unwrap is a failing test
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn scratch_dir(tag: &str) -> PathBuf {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "geoswim-plot-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
            .collect()
    }

    /// Checks the PNG signature, the IHDR image size and that the file is not trivially small.
    fn check_png(path: &Path) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        assert_eq!(&bytes[12..16], b"IHDR");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!((width, height), SIZE);
        assert!(bytes.len() > 10_000, "PNG only {} bytes", bytes.len());
        assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
    }

    fn check_svg(path: &Path, shape: &str) {
        let text = std::fs::read_to_string(path).unwrap();
        assert!(text.starts_with("<svg"), "{}", &text[..text.len().min(80)]);
        assert!(text.trim_end().ends_with("</svg>"));
        assert!(text.contains("<text"));
        assert!(text.contains(shape), "no {shape} in SVG");
    }

    fn no_leftovers(dir: &Path, expected: usize) {
        let names: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), expected, "{names:?}");
        assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
    }

    #[test]
    fn quiver_png_and_svg() {
        let x = linspace(-2.0, 2.0, 9);
        let y = linspace(-1.5, 1.5, 7);
        let (mut u, mut v) = (Vec::new(), Vec::new());
        for &xi in &x {
            for &yj in &y {
                u.push(-yj);
                v.push(xi);
            }
        }
        u[3] = f64::NAN; // skipped
        v[10] = f64::INFINITY; // skipped
        let field = QuiverField {
            x: &x,
            y: &y,
            u: &u,
            v: &v,
            title: "Rotation field",
            x_label: "x",
            y_label: "y",
            colour_label: "|v|",
        };
        let dir = scratch_dir("quiver");
        quiver(&field, &dir.join("q.png")).unwrap();
        quiver(&field, &dir.join("q.svg")).unwrap();
        check_png(&dir.join("q.png"));
        check_svg(&dir.join("q.svg"), "<polygon");
        no_leftovers(&dir, 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn heatmap_png_and_svg() {
        let x = linspace(-1.0, 1.0, 12);
        let y = linspace(0.0, 2.0, 10);
        let mut values = Vec::new();
        for &xi in &x {
            for &yj in &y {
                values.push(xi * xi + (yj - 1.0).powi(2) - 0.5);
            }
        }
        values[5] = f64::NAN;
        let field = HeatmapField {
            x: &x,
            y: &y,
            values: &values,
            title: "Curvature",
            x_label: "x",
            y_label: "y",
            colour_label: "value",
        };
        let dir = scratch_dir("heatmap");
        heatmap(&field, &dir.join("h.png")).unwrap();
        heatmap(&field, &dir.join("h.svg")).unwrap();
        check_png(&dir.join("h.png"));
        check_svg(&dir.join("h.svg"), "<rect");
        let svg = std::fs::read_to_string(dir.join("h.svg")).unwrap();
        assert!(svg.contains("<polyline") || svg.contains("<path"));
        no_leftovers(&dir, 2);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn contour_levels_are_nice_multiples_inside_the_range() {
        assert_eq!(
            contour_levels(-0.0027, 0.0009, true)
                .iter()
                .map(|v| (v * 1e4).round() as i64)
                .collect::<Vec<_>>(),
            vec![-25, -20, -15, -10, -5, 5]
        );
        assert_eq!(
            contour_levels(0.0, 8.0, false),
            vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
        );
        // span/8 = 0.125: step 0.2
        assert_eq!(contour_levels(1.0, 2.0, false).len(), 4);
        assert!(contour_levels(1.0, 1.0, false).is_empty());
        assert!(contour_levels(f64::NAN, 1.0, false).is_empty());
    }

    #[test]
    fn heat_maps_label_their_contour_levels() {
        let x = linspace(-1.0, 1.0, 41);
        let y = linspace(-1.0, 1.0, 41);
        let mut values = Vec::new();
        for &xi in &x {
            for &yj in &y {
                values.push(10.0 * (xi + 0.2 * yj));
            }
        }
        let field = HeatmapField {
            x: &x,
            y: &y,
            values: &values,
            title: "ramp",
            x_label: "x",
            y_label: "y",
            colour_label: "value",
        };
        let dir = scratch_dir("levels");
        heatmap(&field, &dir.join("l.svg")).unwrap();
        heatmap_sequential(&field, &dir.join("s.svg")).unwrap();
        heatmap(&field, &dir.join("l.png")).unwrap();
        check_png(&dir.join("l.png"));
        // range ±12: step 5 (the smallest nice step ≥ 24/8); the long levels ±5 are
        // labelled on the map as well as on the colour bar
        // (the SVG backend writes each text on a line of its own)
        let count = |svg: &str, text: &str| svg.lines().filter(|l| l.trim() == text).count();
        let svg = std::fs::read_to_string(dir.join("l.svg")).unwrap();
        for label in ["-5", "5"] {
            assert!(count(&svg, label) >= 2, "no contour label {label}");
        }
        let svg = std::fs::read_to_string(dir.join("s.svg")).unwrap();
        for label in ["-5", "5"] {
            assert!(
                count(&svg, label) >= 2,
                "sequential map: no contour label {label}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn degenerate_inputs_do_not_panic() {
        let dir = scratch_dir("degenerate");
        let one = [0.0];
        let zero = [0.0];
        let nan = [f64::NAN];
        for (u, v) in [(&zero, &zero), (&nan, &nan)] {
            let field = QuiverField {
                x: &one,
                y: &one,
                u,
                v,
                title: "",
                x_label: "",
                y_label: "",
                colour_label: "",
            };
            quiver(&field, &dir.join("single.png")).unwrap();
        }
        let x = [0.0, 1.0];
        let all_nan = [f64::NAN; 4];
        let zeros = [0.0; 4];
        for values in [&all_nan, &zeros] {
            let field = HeatmapField {
                x: &x,
                y: &x,
                values,
                title: "t",
                x_label: "x",
                y_label: "y",
                colour_label: "c",
            };
            heatmap(&field, &dir.join("flat.svg")).unwrap();
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_inputs_are_errors_naming_the_path() {
        let dir = scratch_dir("bad");
        let x = [0.0, 1.0];
        let field = QuiverField {
            x: &x,
            y: &x,
            u: &[1.0; 3],
            v: &[1.0; 4],
            title: "",
            x_label: "",
            y_label: "",
            colour_label: "",
        };
        let path = dir.join("bad.png");
        let msg = format!("{:#}", quiver(&field, &path).unwrap_err());
        assert!(msg.contains("'u' has 3 values"), "{msg}");
        assert!(
            msg.ends_with(&format!("File path: {}", path.display())),
            "{msg}"
        );

        let field = HeatmapField {
            x: &[1.0, 0.0],
            y: &x,
            values: &[0.0; 4],
            title: "",
            x_label: "",
            y_label: "",
            colour_label: "",
        };
        let msg = format!("{:#}", heatmap(&field, &path).unwrap_err());
        assert!(msg.contains("strictly increasing"), "{msg}");

        let field = HeatmapField { x: &x, ..field };
        let jpg = dir.join("bad.jpg");
        let msg = format!("{:#}", heatmap(&field, &jpg).unwrap_err());
        assert!(msg.contains("unsupported image format"), "{msg}");
        assert!(
            msg.ends_with(&format!("File path: {}", jpg.display())),
            "{msg}"
        );
        no_leftovers(&dir, 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn diverging_map_is_centred() {
        assert_eq!(diverging(0.0), RGBColor(247, 247, 247));
        assert_eq!(diverging(-1.0), RGBColor(5, 48, 97));
        assert_eq!(diverging(1.0), RGBColor(103, 0, 31));
        assert_eq!(diverging(5.0), diverging(1.0));
        assert_eq!(diverging(f64::NAN), diverging(0.0));
    }

    #[test]
    fn zero_contour_of_a_plane_is_a_line() {
        // f = x - 0.25 on [0, 1]^2: the contour is the vertical line x = 0.25.
        let g = linspace(0.0, 1.0, 5);
        let segments = zero_contour(&g, &g, |i, _| g[i] - 0.25);
        assert_eq!(segments.len(), 4);
        for [a, b] in segments {
            assert!((a.0 - 0.25).abs() < 1e-12 && (b.0 - 0.25).abs() < 1e-12);
        }
        // Saddle f = x * y on [-1, 1]^2 (one square): two segments, no panic.
        let s = [-1.0, 1.0];
        assert_eq!(zero_contour(&s, &s, |i, j| s[i] * s[j] + 0.1).len(), 2);
    }

    #[test]
    fn tick_labels_are_tidy() {
        let unit = (0.0, 1.0);
        assert_eq!(tick_label(0.30000000000000004, unit), "0.3");
        assert_eq!(tick_label(-0.0, unit), "0");
        assert_eq!(tick_label(1e-17, (-1.0, 1.0)), "0");
        assert_eq!(tick_label(1e-22, (-1e-6, 1e-6)), "0");
        assert_eq!(tick_label(2.0, (0.0, 4.0)), "2");
        assert_eq!(tick_label(0.25, (0.0, 2.0)), "0.25");
        assert_eq!(tick_label(150.0, (0.0, 400.0)), "150");
        assert_eq!(tick_label(2e-7, (0.0, 1.4e-6)), "2e-7");
        assert_eq!(tick_label(1.2e-6, (0.0, 1.4e-6)), "1.2e-6");
        assert_eq!(tick_label(2.5e5, (0.0, 1e6)), "2.5e5");
        assert_eq!(tick_label(1.00002, (1.0, 1.00005)), "1.00002");
    }

    /// Three curves over a heat map: a labelled closed loop, a closed figure eight and an
    /// open unlabelled curve with a gap that leaves the grid.
    fn sample_curves() -> Vec<Curve> {
        let loop_points = (0..80)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 80.0;
                [0.5 * t.cos(), 1.0 + 0.5 * t.sin()]
            })
            .collect();
        let eight = (0..120)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 120.0;
                [0.8 * t.sin(), 1.0 + 0.4 * (2.0 * t).sin()]
            })
            .collect();
        let mut open: Vec<[f64; 2]> = (0..40)
            .map(|k| {
                let t = k as f64 / 39.0;
                [-0.9 + 3.0 * t, 0.2 + 0.5 * t]
            })
            .collect();
        open[10] = [f64::NAN, 0.0];
        vec![
            Curve {
                points: loop_points,
                label: "circle gait".to_string(),
                closed: true,
            },
            Curve {
                points: eight,
                label: String::new(),
                closed: true,
            },
            Curve {
                points: open,
                label: String::new(),
                closed: false,
            },
        ]
    }

    fn sample_heatmap_values(x: &[f64], y: &[f64]) -> Vec<f64> {
        x.iter()
            .flat_map(|&xi| y.iter().map(move |&yj| xi * xi + (yj - 1.0).powi(2) - 0.5))
            .collect()
    }

    #[test]
    fn heatmap_with_paths_png_and_svg() {
        let x = linspace(-1.0, 1.0, 21);
        let y = linspace(0.0, 2.0, 19);
        let values = sample_heatmap_values(&x, &y);
        let field = HeatmapField {
            x: &x,
            y: &y,
            values: &values,
            title: "Curvature with gaits",
            x_label: "α₁",
            y_label: "α₂",
            colour_label: "curvature",
        };
        let curves = sample_curves();
        let dir = scratch_dir("paths");
        heatmap_with_paths(&field, &curves, &dir.join("p.png")).unwrap();
        heatmap_with_paths(&field, &curves, &dir.join("p.svg")).unwrap();
        check_png(&dir.join("p.png"));
        check_svg(&dir.join("p.svg"), "<polyline");
        let svg = std::fs::read_to_string(dir.join("p.svg")).unwrap();
        for label in ["circle gait", "path 2", "path 3", "zero contour"] {
            assert!(svg.contains(label), "no legend entry {label}");
        }
        assert!(svg.contains("<polygon"), "no arrowheads");
        assert!(svg.contains("<circle"), "no start markers");
        assert!(svg.contains("#E69F00"), "second curve not Okabe-Ito orange");

        // One unlabelled curve: no legend. No curves: the plain heat map.
        heatmap_with_paths(&field, &curves[1..2], &dir.join("one.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("one.svg")).unwrap();
        assert!(!svg.contains("path 1") && !svg.contains("zero contour"));
        heatmap_with_paths(&field, &[], &dir.join("none.svg")).unwrap();
        heatmap(&field, &dir.join("plain.svg")).unwrap();
        assert_eq!(
            std::fs::read(dir.join("none.svg")).unwrap(),
            std::fs::read(dir.join("plain.svg")).unwrap()
        );
        no_leftovers(&dir, 5);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn sample_line_plot(equal_aspect: bool) -> LinePlot {
        let swim = |drift: f64, r: f64, n: usize| -> Vec<[f64; 2]> {
            (0..n)
                .map(|k| {
                    let t = 0.1 * k as f64;
                    [
                        drift * t + r * (3.0 * t).sin(),
                        0.3 * t + r * (3.0 * t).cos(),
                    ]
                })
                .collect()
        };
        let mut gap = swim(0.5, 0.2, 60);
        gap[30] = [f64::NAN, 1.0];
        gap[31] = [2.0, f64::INFINITY];
        LinePlot {
            series: vec![
                Series {
                    points: swim(1.0, 0.1, 100),
                    label: "circle gait".to_string(),
                    markers: false,
                },
                Series {
                    points: gap,
                    label: String::new(),
                    markers: true,
                },
                Series {
                    points: vec![[1.0, 1.0]],
                    label: "one point".to_string(),
                    markers: false,
                },
            ],
            title: "Swimmer trajectory".to_string(),
            x_label: "x (body lengths)".to_string(),
            y_label: "y (body lengths)".to_string(),
            equal_aspect,
        }
    }

    #[test]
    fn line_plot_png_and_svg() {
        let dir = scratch_dir("lines");
        for equal_aspect in [false, true] {
            let plot = sample_line_plot(equal_aspect);
            let stem = if equal_aspect { "equal" } else { "free" };
            line_plot(&plot, &dir.join(format!("{stem}.png"))).unwrap();
            line_plot(&plot, &dir.join(format!("{stem}.svg"))).unwrap();
            check_png(&dir.join(format!("{stem}.png")));
            check_svg(&dir.join(format!("{stem}.svg")), "<polyline");
            let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
            for label in ["circle gait", "series 2", "one point", "start", "end"] {
                assert!(svg.contains(label), "no legend entry {label}");
            }
            assert!(svg.contains("<circle") && svg.contains("<rect"));
        }
        // A single unlabelled series has no legend; empty and all-NaN plots still draw.
        let mut plot = sample_line_plot(false);
        plot.series.truncate(1);
        plot.series[0].label.clear();
        line_plot(&plot, &dir.join("single.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("single.svg")).unwrap();
        assert!(!svg.contains("series 1") && !svg.contains(">start"));
        let empty = LinePlot::default();
        line_plot(&empty, &dir.join("empty.png")).unwrap();
        let nan = LinePlot {
            series: vec![Series {
                points: vec![[f64::NAN, 0.0]; 3],
                ..Series::default()
            }],
            equal_aspect: true,
            ..LinePlot::default()
        };
        line_plot(&nan, &dir.join("nan.png")).unwrap();
        no_leftovers(&dir, 7);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A metric on a 31 x 25 grid (thinned out to 11 x 13 ellipses) with two bad points.
    fn sample_metric(x: &[f64], y: &[f64]) -> Vec<f64> {
        let mut metric: Vec<f64> = x
            .iter()
            .flat_map(|&a| {
                y.iter().flat_map(move |&b| {
                    let off = 0.8 * (a + b).sin();
                    [2.0 + b.cos(), off, off, 1.0 + 0.8 * a * a]
                })
            })
            .collect();
        let ny = y.len();
        metric[4 * (15 * ny + 12)] = f64::NAN; // drawn point, skipped
        metric[4 * (3 * ny + 3) + 3] = -1.0; // not drawn anyway
        metric
    }

    #[test]
    fn metric_ellipses_png_and_svg() {
        let x = linspace(-1.5, 1.5, 31);
        let y = linspace(-1.5, 1.5, 25);
        let metric = sample_metric(&x, &y);
        let field = EllipseField {
            x: &x,
            y: &y,
            metric: &metric,
            title: "Metric",
            x_label: "α₁",
            y_label: "α₂",
        };
        let dir = scratch_dir("ellipses");
        metric_ellipses(&field, &dir.join("e.png")).unwrap();
        metric_ellipses(&field, &dir.join("e.svg")).unwrap();
        check_png(&dir.join("e.png"));
        check_svg(&dir.join("e.svg"), "<polygon");
        let svg = std::fs::read_to_string(dir.join("e.svg")).unwrap();
        assert!(svg.contains("scaled by"), "no caption");
        assert!(svg.contains("1 point with M not pos. definite"));
        // 11 x 13 drawn points, one skipped, two polygons each.
        assert_eq!(svg.matches("<polygon").count(), 2 * (11 * 13 - 1));

        // Degenerate grids: a single point, and no valid metric at all.
        let one = [0.0];
        let single = EllipseField {
            x: &one,
            y: &one,
            metric: &[1.0, 0.0, 0.0, 2.0],
            ..field
        };
        metric_ellipses(&single, &dir.join("single.png")).unwrap();
        let bad = [f64::NAN, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0];
        let invalid = EllipseField {
            x: &[0.0, 1.0],
            y: &one,
            metric: &bad,
            ..field
        };
        metric_ellipses(&invalid, &dir.join("invalid.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("invalid.svg")).unwrap();
        assert!(svg.contains("no grid point has"));
        no_leftovers(&dir, 4);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_inputs_of_the_new_figures_are_errors_naming_the_path() {
        let dir = scratch_dir("bad-new");
        let ends_with_path = |msg: &str, path: &Path| {
            assert!(
                msg.ends_with(&format!("File path: {}", path.display())),
                "{msg}"
            );
        };
        let x = [0.0, 1.0];
        let png = dir.join("bad.png");
        let jpg = dir.join("bad.jpg");

        let field = HeatmapField {
            x: &x,
            y: &x,
            values: &[0.0; 3],
            title: "",
            x_label: "",
            y_label: "",
            colour_label: "",
        };
        let curves = sample_curves();
        let msg = format!(
            "{:#}",
            heatmap_with_paths(&field, &curves, &png).unwrap_err()
        );
        assert!(msg.contains("'values' has 3 values"), "{msg}");
        ends_with_path(&msg, &png);
        let field = HeatmapField {
            values: &[0.0; 4],
            ..field
        };
        let msg = format!(
            "{:#}",
            heatmap_with_paths(&field, &curves, &jpg).unwrap_err()
        );
        assert!(msg.contains("unsupported image format"), "{msg}");
        ends_with_path(&msg, &jpg);

        let plot = sample_line_plot(true);
        let msg = format!("{:#}", line_plot(&plot, &jpg).unwrap_err());
        assert!(msg.contains("unsupported image format '.jpg'"), "{msg}");
        ends_with_path(&msg, &jpg);
        let no_ext = dir.join("plot");
        let msg = format!("{:#}", line_plot(&plot, &no_ext).unwrap_err());
        ends_with_path(&msg, &no_ext);

        let field = EllipseField {
            x: &x,
            y: &x,
            metric: &[1.0; 15],
            title: "",
            x_label: "",
            y_label: "",
        };
        let msg = format!("{:#}", metric_ellipses(&field, &png).unwrap_err());
        assert!(msg.contains("'metric' has 15 values"), "{msg}");
        assert!(msg.contains("needs 16"), "{msg}");
        ends_with_path(&msg, &png);
        let metric = [1.0, 0.0, 0.0, 1.0].repeat(4);
        let field = EllipseField {
            y: &[1.0, 1.0],
            metric: &metric,
            ..field
        };
        let msg = format!("{:#}", metric_ellipses(&field, &png).unwrap_err());
        assert!(msg.contains("y axis grid coordinates are not strictly increasing"));
        ends_with_path(&msg, &png);
        let field = EllipseField { y: &x, ..field };
        let msg = format!("{:#}", metric_ellipses(&field, &jpg).unwrap_err());
        assert!(msg.contains("unsupported image format"), "{msg}");
        ends_with_path(&msg, &jpg);
        no_leftovers(&dir, 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
    }

    #[test]
    fn polylines_are_clipped_and_broken_at_gaps() {
        let rect = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        // In, out through the right edge, back in, a gap, then a last piece.
        let points = [
            [1.0, 1.0],
            [5.0, 1.0],
            [15.0, 1.0],
            [15.0, 5.0],
            [5.0, 5.0],
            [f64::NAN, 5.0],
            [2.0, 8.0],
            [3.0, 8.0],
        ];
        let runs = visible_runs(&points, rect);
        assert_eq!(
            runs,
            vec![
                vec![[1.0, 1.0], [5.0, 1.0], [10.0, 1.0]],
                vec![[10.0, 5.0], [5.0, 5.0]],
                vec![[2.0, 8.0], [3.0, 8.0]],
            ]
        );
        assert_eq!(clip_segment([-5.0, 20.0], [20.0, 20.0], rect), None);
        let (t0, t1) = clip_segment([-5.0, 5.0], [15.0, 5.0], rect).unwrap();
        assert!(close(t0, 0.25) && close(t1, 0.75));
        assert!(visible_runs(&[[1.0, 1.0]], rect).is_empty());
        assert!(visible_runs(&[], rect).is_empty());
    }

    #[test]
    fn arrow_position_along_runs() {
        // Two runs of length 10 and 30: one eighth of 40 is 5, halfway along the first.
        let runs = vec![vec![[0.0, 0.0], [10.0, 0.0]], vec![[0.0, 5.0], [0.0, 35.0]]];
        let (p, dir) = point_along(&runs, 0.125, 0.0).unwrap();
        assert_eq!((p, dir), ([5.0, 0.0], [1.0, 0.0]));
        let (p, dir) = point_along(&runs, 0.5, 0.0).unwrap();
        assert!(close(p[0], 0.0) && close(p[1], 15.0) && dir == [0.0, 1.0]);
        assert_eq!(point_along(&runs, 0.5, 100.0), None);
        assert_eq!(point_along(&[], 0.5, 0.0), None);
    }

    #[test]
    fn contour_segments_chain_and_dash() {
        let segments = [
            [(10, 0), (20, 0)],
            [(0, 0), (10, 0)],
            [(20, 0), (20, 10)],
            [(50, 50), (60, 50)],
        ];
        let mut chains = chain_segments(&segments);
        chains.sort();
        assert_eq!(
            chains,
            vec![
                vec![(0, 0), (10, 0), (20, 0), (20, 10)],
                vec![(50, 50), (60, 50)],
            ]
        );
        // Dashes follow corners; gaps do too.
        let pieces = dashes(&[(0, 0), (5, 0), (5, 20), (9, 20)], (10.0, 6.0));
        assert_eq!(
            pieces,
            vec![
                vec![(0, 0), (5, 0), (5, 5)],
                vec![(5, 11), (5, 20), (6, 20)],
            ]
        );
    }

    #[test]
    fn ranges_and_equal_aspect() {
        assert_eq!(
            padded_range([0.0, 10.0, f64::NAN].into_iter()),
            (-0.5, 10.5)
        );
        assert_eq!(padded_range([2.0, 2.0].into_iter()), (1.9, 2.1));
        assert_eq!(padded_range([0.0].into_iter()), (-1.0, 1.0));
        assert_eq!(padded_range(std::iter::empty()), (0.0, 1.0));
        // 200 x 100 pixels: x (0, 4) and y (0, 1) need 0.02 units per pixel on both axes.
        let (x, y) = equal_aspect((0.0, 4.0), (0.0, 1.0), (200, 100));
        assert_eq!(x, (0.0, 4.0));
        assert!(close(y.0, -0.5) && close(y.1, 1.5));
        let (x, y) = equal_aspect((0.0, 1.0), (0.0, 4.0), (200, 100));
        assert!(close(x.0, -3.5) && close(x.1, 4.5) && y == (0.0, 4.0));
    }

    #[test]
    fn unit_ellipses_have_unit_cost() {
        // Asymmetric input: only the symmetric part [[3, 1], [1, 2]] matters.
        let m = [3.0, 0.5, 1.5, 2.0];
        let e = UnitEllipse::of(&m).unwrap();
        let cost = |d: [f64; 2]| 3.0 * d[0] * d[0] + 2.0 * d[0] * d[1] + 2.0 * d[1] * d[1];
        let outline = e.outline([0.0, 0.0], 1.0, 64);
        for &d in &outline {
            assert!(close(cost(d), 1.0), "cost {}", cost(d));
        }
        // The bounding box is sqrt(diag(M⁻¹)): det = 5, M⁻¹ = [[2, -1], [-1, 3]] / 5.
        let max_x = outline.iter().map(|d| d[0].abs()).fold(0.0, f64::max);
        let max_y = outline.iter().map(|d| d[1].abs()).fold(0.0, f64::max);
        assert!(close(e.half_extent[0], (2.0_f64 / 5.0).sqrt()));
        assert!(close(e.half_extent[1], (3.0_f64 / 5.0).sqrt()));
        assert!(max_x <= e.half_extent[0] + 1e-12 && max_x > 0.99 * e.half_extent[0]);
        assert!(max_y <= e.half_extent[1] + 1e-12 && max_y > 0.99 * e.half_extent[1]);
        // The long semi-axis belongs to the small eigenvalue.
        let len = |v: [f64; 2]| v[0].hypot(v[1]);
        let (l1, l2) = (2.5 + 1.25_f64.sqrt(), 2.5 - 1.25_f64.sqrt());
        assert!(close(len(e.axes[0]), 1.0 / l1.sqrt()));
        assert!(close(len(e.axes[1]), 1.0 / l2.sqrt()));
        // Diagonal and isotropic cases.
        let e = UnitEllipse::of(&[4.0, 0.0, 0.0, 1.0]).unwrap();
        assert!(close(e.half_extent[0], 0.5) && close(e.half_extent[1], 1.0));
        assert!(UnitEllipse::of(&[2.0, 0.0, 0.0, 2.0]).is_some());
        // Not positive definite, not finite, wrong size.
        for bad in [
            [1.0, 2.0, 2.0, 1.0],
            [-1.0, 0.0, 0.0, -1.0],
            [0.0, 0.0, 0.0, 1.0],
            [1.0, f64::NAN, 0.0, 1.0],
            [f64::INFINITY, 0.0, 0.0, 1.0],
        ] {
            assert_eq!(UnitEllipse::of(&bad), None, "{bad:?}");
        }
        assert_eq!(UnitEllipse::of(&[1.0, 0.0, 1.0]), None);
    }

    #[test]
    fn ellipses_are_thinned_out_and_fit_their_cells() {
        assert_eq!(subsample(5, 15), vec![0, 1, 2, 3, 4]);
        let picks = subsample(31, 15);
        assert_eq!(picks, (0..=30).step_by(3).collect::<Vec<_>>());
        let picks = subsample(100, 15);
        assert!(picks.len() <= 15 && picks.len() >= 10, "{picks:?}");
        let strides: Vec<usize> = picks.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(strides.iter().all(|&s| s == strides[0]));
        // Centred: equal space left at both ends (up to one).
        let (head, tail) = (picks[0], 99 - picks[picks.len() - 1]);
        assert!(head.abs_diff(tail) <= 1, "{head} {tail}");
        assert_eq!(
            local_spacing(&[0.0, 1.0, 3.0, 4.0], &[0, 1, 2, 3], 9.0),
            vec![1.0, 1.0, 1.0, 1.0]
        );
        assert_eq!(local_spacing(&[0.0, 1.0, 3.0], &[1], 9.0), vec![9.0]);

        // Spacing 1 in x and 0.5 in y; the identity metric at the origin is the tallest
        // (half height 1), so the scale is 0.45 * 0.5 / 1.
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 0.5];
        let mut metric = Vec::new();
        for i in 0..3 {
            for j in 0..2 {
                let k = (i * 2 + j) as f64;
                metric.extend([1.0 + k, 0.0, 0.0, 1.0 + k]);
            }
        }
        metric[4] = f64::NAN;
        let field = EllipseField {
            x: &x,
            y: &y,
            metric: &metric,
            title: "",
            x_label: "",
            y_label: "",
        };
        let (ellipses, skipped, scale) = place_ellipses(&field, &[0, 1, 2], &[0, 1], (3.0, 1.0));
        assert_eq!((ellipses.len(), skipped), (5, 1));
        assert!(close(scale, 0.225), "{scale}");
        for (_, e) in &ellipses {
            assert!(scale * e.half_extent[1] <= 0.225 + 1e-12);
        }
    }

    #[test]
    fn short_numbers() {
        assert_eq!(short_number(0.09713), "0.0971");
        assert_eq!(short_number(1.0), "1");
        assert_eq!(short_number(123.456), "123");
        assert_eq!(short_number(2.5e-7), "2.5e-7");
        assert_eq!(short_number(3.0e6), "3e6");
        assert_eq!(short_number(0.0), "0");
    }
}

// ===========================================================================
// Styled line plots (the extensibility sweep's figures): series with a chosen
// colour, dashed or solid lines and per-point markers. Kept together here.
// ===========================================================================

/// Dash pattern (on, off) in pixels of a dashed [`StyledSeries`].
const SERIES_DASH: (f64, f64) = (12.0, 7.0);

/// One line of a [`StyledLinePlot`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StyledSeries {
    /// Points `[x, y]` in drawing order. Points with a non-finite coordinate are left out and
    /// break the line.
    pub points: Vec<[f64; 2]>,
    /// Legend text (may be empty).
    pub label: String,
    /// Index into the Okabe–Ito palette (cycling), so that related series can share a colour.
    pub colour: usize,
    /// Whether the line is dashed.
    pub dashed: bool,
    /// Whether every point is marked with a small dot.
    pub markers: bool,
}

/// Several styled lines on common axes, for [`styled_line_plot`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StyledLinePlot {
    /// The lines, drawn in this order (later ones on top).
    pub series: Vec<StyledSeries>,
    /// Figure title.
    pub title: String,
    /// Label of the horizontal axis.
    pub x_label: String,
    /// Label of the vertical axis.
    pub y_label: String,
    /// Whether the vertical range reaches down to zero (for quantities whose ratio to the
    /// origin is read off the plot, such as displacement against cost).
    pub y_from_zero: bool,
    /// Whether the horizontal range reaches down to zero.
    pub x_from_zero: bool,
}

/// Draws `plot` to `path` (`.png` or `.svg`, about 900×800 px).
///
/// As [`line_plot`], except that each series has its own palette colour
/// ([`StyledSeries::colour`]) and may be dashed, and that either axis may be extended to
/// include zero. Every series starts with a filled circle and ends with a filled square; the
/// legend names the series and the two markers. The legend never covers a line or a marker:
/// if no corner of the plotting area is free, the vertical range is extended at the corner
/// that needs the least extension ([`legend_room`]).
pub fn styled_line_plot(plot: &StyledLinePlot, path: &Path) -> Result<()> {
    render(
        path,
        |root| draw_styled_line_plot(root, plot, true),
        |root| draw_styled_line_plot(root, plot, false),
    )
}

/// The lines of a styled plot, in the form [`draw_lines`] takes.
fn styled_lines(plot: &StyledLinePlot) -> Vec<Line<'_>> {
    plot.series
        .iter()
        .map(|s| Line {
            points: &s.points,
            label: &s.label,
            colour: s.colour,
            dashed: s.dashed,
            markers: s.markers,
        })
        .collect()
}

/// How far to extend a vertical range so that a legend box fits in a corner without
/// covering `ink`.
///
/// `ink` are points `[u, v]` in pixels of a plotting area `size` = (w, h) measured from its
/// lower-left corner (v up); `legend` is the box's (width, height) including its inset and
/// clearance. For the upper corners, the largest v of the ink under the box's horizontal
/// span, m, must come down to h − H (H the box height): the range's top grows by
/// c = m h / (h − H) − h pixels of the present scale. For the lower corners, the smallest v,
/// m, must come up to H: the bottom grows by a = (H − m) h / (h − H). Returns
/// (pixels added below, pixels added above) of the corner needing the least (corners in the
/// order upper right, upper left, lower right, lower left on ties), or (0, 0) if the box is
/// taller than the area.
fn legend_room(ink: &[[f64; 2]], size: (f64, f64), legend: (f64, f64)) -> (f64, f64) {
    let (w, h) = size;
    let (lw, lh) = legend;
    if lh >= h || lw >= w {
        return (0.0, 0.0);
    }
    let spans = [(w - lw, w), (0.0, lw)];
    let in_span = |(a, b): (f64, f64)| {
        ink.iter()
            .filter(move |p| p[0] >= a && p[0] <= b)
            .map(|p| p[1])
    };
    let mut options = Vec::with_capacity(4);
    for &span in &spans {
        let top = in_span(span).fold(f64::NEG_INFINITY, f64::max);
        let above = if top > h - lh {
            top * h / (h - lh) - h
        } else {
            0.0
        };
        options.push((0.0, above));
    }
    for &span in &spans {
        let bottom = in_span(span).fold(f64::INFINITY, f64::min);
        let below = if bottom < lh {
            (lh - bottom) * h / (h - lh)
        } else {
            0.0
        };
        options.push((below, 0.0));
    }
    options
        .into_iter()
        .fold((f64::INFINITY, f64::INFINITY), |best, o| {
            if o.0 + o.1 < best.0 + best.1 { o } else { best }
        })
}

fn draw_styled_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &StyledLinePlot,
    segmentwise: bool,
) -> Result<()> {
    let finite = |p: &&[f64; 2]| p[0].is_finite() && p[1].is_finite();
    let all = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(finite)
    };
    let zero = |from_zero: bool| from_zero.then_some(0.0);
    let x_range = padded_range(all().map(|p| p[0]).chain(zero(plot.x_from_zero)));
    let mut y_range = padded_range(all().map(|p| p[1]).chain(zero(plot.y_from_zero)));
    let body = titled_body(root, &plot.title)?;
    let lines = styled_lines(plot);
    let entries = line_legend(&lines);
    if !entries.is_empty() {
        // Room for the legend: the data's lines and markers in pixels of the plotting area
        // (v up from its bottom), and the box with its inset and a marker's clearance.
        let (w, h) = plotting_size(&body)?;
        let (w, h) = (f64::from(w), f64::from(h));
        let to_px = |p: &[f64; 2]| {
            [
                (p[0] - x_range.0) / (x_range.1 - x_range.0) * w,
                (p[1] - y_range.0) / (y_range.1 - y_range.0) * h,
            ]
        };
        let runs: Vec<Vec<[f64; 2]>> = plot
            .series
            .iter()
            .map(|s| s.points.iter().filter(finite).map(to_px).collect())
            .collect();
        let mut ink = Vec::new();
        densify(&runs, &mut ink);
        let (lw, lh) = legend_size(root, &entries)?;
        let clearance = LEGEND_INSET + f64::from(SERIES_END_PX + 1) + 4.0;
        let (below, above) = legend_room(&ink, (w, h), (lw + clearance, lh + clearance));
        let per_px = (y_range.1 - y_range.0) / h;
        y_range = (y_range.0 - below * per_px, y_range.1 + above * per_px);
    }
    let chart = axes(&body, &plot.x_label, &plot.y_label, x_range, y_range, true)?;
    let map = PixelMap::new(&chart, x_range, y_range);
    let ink = draw_lines(root, &map, &lines, segmentwise)?;
    draw_legend(root, map.rect, &entries, &ink)
}

#[cfg(test)]
mod styled_tests {
    use super::legend_room;

    /// Whether a box (lw, lh) in some corner of the area (w, h) is free of `ink` once the
    /// range is extended by (below, above) pixels: v' = (v + below) h / (h + below + above).
    fn some_corner_free(
        ink: &[[f64; 2]],
        (w, h): (f64, f64),
        (lw, lh): (f64, f64),
        (below, above): (f64, f64),
    ) -> bool {
        let v = |p: &[f64; 2]| (p[1] + below) * h / (h + below + above);
        let tol = 1e-9;
        let corners = [
            ((w - lw, w), (h - lh, h)),
            ((0.0, lw), (h - lh, h)),
            ((w - lw, w), (0.0, lh)),
            ((0.0, lw), (0.0, lh)),
        ];
        corners.iter().any(|&((x0, x1), (y0, y1))| {
            ink.iter()
                .all(|p| !(p[0] >= x0 && p[0] <= x1 && v(p) > y0 + tol && v(p) < y1 - tol))
        })
    }

    fn line(a: [f64; 2], b: [f64; 2]) -> Vec<[f64; 2]> {
        (0..=200)
            .map(|k| {
                let t = k as f64 / 200.0;
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            })
            .collect()
    }

    #[test]
    fn a_free_corner_needs_no_room() {
        // a rising diagonal leaves the upper left and lower right free
        let ink = line([0.0, 0.0], [100.0, 100.0]);
        assert_eq!(legend_room(&ink, (100.0, 100.0), (30.0, 20.0)), (0.0, 0.0));
    }

    #[test]
    fn lines_near_top_and_bottom_get_the_least_extension() {
        let size = (100.0, 100.0);
        let legend = (30.0, 20.0);
        // lines at v = 90 and v = 6 across the whole width: the top needs
        // c = 90·100/80 − 100 = 12.5, the bottom a = (20 − 6)·100/80 = 17.5
        let mut ink = line([0.0, 90.0], [100.0, 90.0]);
        ink.extend(line([0.0, 6.0], [100.0, 6.0]));
        let room = legend_room(&ink, size, legend);
        assert!(
            (room.0 - 0.0).abs() < 1e-12 && (room.1 - 12.5).abs() < 1e-9,
            "{room:?}"
        );
        assert!(some_corner_free(&ink, size, legend, room));
        assert!(!some_corner_free(&ink, size, legend, (0.0, 0.0)));
        // swapped (v = 94 and v = 10): the bottom is cheaper
        let mut ink = line([0.0, 94.0], [100.0, 94.0]);
        ink.extend(line([0.0, 10.0], [100.0, 10.0]));
        let room = legend_room(&ink, size, legend);
        assert!((room.0 - 12.5).abs() < 1e-9 && room.1 == 0.0, "{room:?}");
        assert!(some_corner_free(&ink, size, legend, room));
    }

    #[test]
    fn crossing_curves_fill_every_corner_and_get_room() {
        // the piecewise efficiency plot's pattern: curves through all four corners
        let size = (770.0, 640.0);
        let legend = (450.0, 190.0);
        let mut ink = line([0.0, 320.0], [200.0, 600.0]);
        ink.extend(line([200.0, 600.0], [770.0, 630.0]));
        ink.extend(line([0.0, 320.0], [770.0, 10.0]));
        ink.extend(line([0.0, 320.0], [770.0, 400.0]));
        assert!(!some_corner_free(&ink, size, legend, (0.0, 0.0)));
        let room = legend_room(&ink, size, legend);
        assert!(room.0 + room.1 > 0.0);
        assert!(some_corner_free(&ink, size, legend, room), "{room:?}");
    }
}
