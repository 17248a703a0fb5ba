//! Quiver plots of a 2-D vector field.

use super::*;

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

/// The quiver figure on any backend.
pub(super) fn draw_quiver<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    f: &QuiverField,
) -> Result<()> {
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
pub(super) fn draw_arrow<DB: DrawingBackend>(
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
