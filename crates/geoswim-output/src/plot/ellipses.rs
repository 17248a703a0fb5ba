//! Unit-cost ellipses of a metric field on a sub-sampled grid.

use super::*;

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

/// The ellipse `{d : dᵀ M d = 1}` of a 2×2 matrix, centred on the origin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct UnitEllipse {
    /// The two semi-axes (along the eigenvectors of `M`, of lengths `1/sqrt(eigenvalue)`):
    /// the ellipse is `cos(t) * axes[0] + sin(t) * axes[1]`.
    pub(super) axes: [[f64; 2]; 2],
    /// Half the width and half the height of its bounding box.
    pub(super) half_extent: [f64; 2],
}

impl UnitEllipse {
    /// The ellipse of the row-major matrix `m` (`[m00, m01, m10, m11]`), or `None` unless `m`
    /// is finite and its symmetric part (the only part `dᵀ M d` sees) positive definite.
    pub(super) fn of(m: &[f64]) -> Option<Self> {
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
    pub(super) fn outline(&self, centre: [f64; 2], scale: f64, n: usize) -> Vec<[f64; 2]> {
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
pub(super) fn subsample(n: usize, max: usize) -> Vec<usize> {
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
pub(super) fn local_spacing(axis: &[f64], picks: &[usize], fallback: f64) -> Vec<f64> {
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
pub(super) fn offset_polygon(
    points: &[[f64; 2]],
    centre: [f64; 2],
    distance: f64,
) -> Vec<(i32, i32)> {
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
pub(super) fn short_number(v: f64) -> String {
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
pub(super) fn place_ellipses(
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
pub(super) fn draw_ellipses<DB: DrawingBackend>(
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
