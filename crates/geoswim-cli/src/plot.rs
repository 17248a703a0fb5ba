//! Figures drawn from plain gridded data: a quiver plot of a vector field and a diverging
//! heat map of a scalar field with its zero contour.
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
const MISSING: RGBColor = RGBColor(160, 160, 160);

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
/// squares between grid points) is drawn in black and marked on the colour bar. Cells whose
/// value is not finite are grey and take no part in the contour.
pub fn heatmap(field: &HeatmapField, path: &Path) -> Result<()> {
    let fail =
        |e: anyhow::Error| anyhow!("cannot draw heat map: {e:#}\nFile path: {}", path.display());
    check_grid(field.x, field.y, &[("values", field.values)]).map_err(fail)?;
    render(
        path,
        |root| draw_heatmap(root, field),
        |root| draw_heatmap(root, field),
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
    let fail =
        |e: anyhow::Error| anyhow!("cannot draw figure: {e:#}\nFile path: {}", path.display());
    ensure_font().map_err(fail)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "png" => crate::atomic::write_atomic_with(path, |tmp| {
            let root = BitMapBackend::new(tmp, SIZE).into_drawing_area();
            draw_png(&root)?;
            root.present().map_err(drawing)?;
            Ok(())
        }),
        "svg" => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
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

/// Common layout: white background, title, main chart with axes (returned) and the panel for
/// the colour bar (returned).
fn layout<'a, DB: DrawingBackend + 'a>(
    root: &'a DrawingArea<DB, Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    x_range: (f64, f64),
    y_range: (f64, f64),
    light_grid: bool,
) -> Result<(Chart<'a, DB>, DrawingArea<DB, Shift>)> {
    root.fill(&WHITE).map_err(drawing)?;
    let body = root
        .margin(TITLE_MARGIN_TOP, 0, 0, 0)
        .titled(title, font(TITLE_PX))
        .map_err(drawing)?;
    let (width, _) = body.dim_in_pixel();
    let (main, bar) = body.split_horizontally(width.saturating_sub(BAR_PANEL_PX));
    let mut chart = ChartBuilder::on(&main)
        .margin_top(CHART_MARGIN_TOP)
        .margin_bottom(CHART_MARGIN_BOTTOM)
        .margin_left(10)
        .margin_right(25)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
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

/// The heat-map figure on any backend.
fn draw_heatmap<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, f: &HeatmapField) -> Result<()> {
    let (nx, ny) = (f.x.len(), f.y.len());
    let (x_edges, y_edges) = grid_edges(f.x, f.y);
    let limit = f
        .values
        .iter()
        .filter(|v| v.is_finite())
        .fold(0.0, |acc: f64, v| acc.max(v.abs()));
    let limit = if limit > 0.0 { limit } else { 1.0 };
    let colour = |v: f64| diverging(v / limit);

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
    let segments = zero_contour(f.x, f.y, |i, j| f.values[i * ny + j]);
    chart
        .draw_series(
            segments
                .iter()
                .map(|[a, b]| PathElement::new(vec![*a, *b], BLACK.stroke_width(2))),
        )
        .map_err(drawing)?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(x_edges[0], y_edges[0]), (x_edges[nx], y_edges[ny])],
            BLACK.stroke_width(1),
        )))
        .map_err(drawing)?;
    colour_bar(&bar, f.colour_label, (-limit, limit), colour, &[0.0])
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
}
