//! Layout shared by every chart: grid checks, cell edges, tick labels, the titled chart
//! area, axes and the colour bar.

use super::*;

/// Checks that the axes are finite and strictly increasing and that every data array has
/// `nx * ny` entries.
pub(super) fn check_grid(x: &[f64], y: &[f64], arrays: &[(&str, &[f64])]) -> Result<()> {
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
pub(super) fn min_spacing(axis: &[f64]) -> Option<f64> {
    axis.windows(2).map(|w| w[1] - w[0]).reduce(f64::min)
}

/// Cell edges around grid points: midpoints between neighbours, and half a spacing beyond
/// the first and last point (`fallback` is the cell width when the axis has one point).
pub(super) fn cell_edges(axis: &[f64], fallback: f64) -> Vec<f64> {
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
pub(super) fn grid_edges(x: &[f64], y: &[f64]) -> (Vec<f64>, Vec<f64>) {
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
pub(super) fn tick_label(value: f64, (lo, hi): (f64, f64)) -> String {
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

pub(super) type Chart<'a, DB> = ChartContext<'a, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// Paints the white background and the title; returns the area below the title. A title
/// wider than the area is set in a smaller font (down to the tick size) so that it is not
/// clipped.
pub(super) fn titled_body<DB: DrawingBackend>(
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
pub(super) fn title_px<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<f64> {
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
pub(super) fn chart_builder<'a, 'b, DB: DrawingBackend>(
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
pub(super) fn plotting_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
) -> Result<(u32, u32)> {
    let chart = chart_builder(area)
        .build_cartesian_2d(0.0..1.0, 0.0..1.0)
        .map_err(drawing)?;
    Ok(chart.plotting_area().dim_in_pixel())
}

/// Builds a chart on `area` and draws its axes, tick labels, axis labels, optional light
/// grid lines and the frame around the plotting area.
pub(super) fn axes<'a, DB: DrawingBackend>(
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
pub(super) fn layout<'a, DB: DrawingBackend + 'a>(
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
pub(super) fn colour_bar<DB: DrawingBackend>(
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
