//! Heat maps of a scalar field: diverging and sequential colour scales, labelled contour
//! levels, the zero contour, hatched missing cells, and paths drawn over the map.

use super::*;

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
pub(super) enum ColourScale {
    /// RdBu, symmetric about zero, with the zero contour.
    Diverging,
    /// Viridis from the smallest to the largest value.
    Sequential,
}

pub(super) fn heatmap_scaled(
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

/// ColorBrewer's 11-class RdBu scheme, from blue (negative) through white to red (positive).
pub(super) const RDBU: [(u8, u8, u8); 11] = [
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
pub(super) fn diverging(t: f64) -> RGBColor {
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
pub(super) fn zero_contour(
    x: &[f64],
    y: &[f64],
    value: impl Fn(usize, usize) -> f64,
) -> Vec<[(f64, f64); 2]> {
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
pub(super) fn contour_levels(lo: f64, hi: f64, skip_zero: bool) -> Vec<f64> {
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
pub(super) fn pixel_length(path: &[(i32, i32)]) -> f64 {
    path.windows(2)
        .map(|w| f64::from(w[1].0 - w[0].0).hypot(f64::from(w[1].1 - w[0].1)))
        .sum()
}

/// Contour lines of `f` at `levels` (thin, dark grey) with their values
/// written on them in a white box, near the middle of every long enough piece of line
/// (at most [`CONTOUR_LABELS_PER_LEVEL`] per level, none overlapping another label or
/// leaving the plot).
pub(super) fn draw_level_contours<DB: DrawingBackend>(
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
pub(super) fn draw_heatmap<DB: DrawingBackend>(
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
    let any_missing = draw_cells(root, &mut chart, &x_edges, &y_edges, f.values, colour)?;
    let map = PixelMap::new(&chart, (x_edges[0], x_edges[nx]), (y_edges[0], y_edges[ny]));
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
pub(super) fn hatch_lines(cell: Rect, anchor: f64, spacing: f64) -> Vec<[[f64; 2]; 2]> {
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
pub(super) fn missing_key<DB: DrawingBackend>(panel: &DrawingArea<DB, Shift>) -> Result<()> {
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

/// Fills cell (i, j) of the grid with edges `xe` × `ye` with `colour(values[i·ny + j])`;
/// cells whose value is not finite are drawn light grey and hatched, the hatch lines anchored
/// to the plot so that they continue across cells. Returns whether any cell was missing.
pub(super) fn draw_cells<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    chart: &mut Chart<'_, DB>,
    xe: &[f64],
    ye: &[f64],
    values: &[f64],
    colour: impl Fn(f64) -> RGBColor,
) -> Result<bool> {
    let (nx, ny) = (xe.len() - 1, ye.len() - 1);
    chart
        .draw_series((0..nx).flat_map(|i| {
            let colour = &colour;
            (0..ny).map(move |j| {
                let v = values[i * ny + j];
                let fill = if v.is_finite() { colour(v) } else { MISSING };
                Rectangle::new([(xe[i], ye[j]), (xe[i + 1], ye[j + 1])], fill.filled())
            })
        }))
        .map_err(drawing)?;
    let map = PixelMap::new(chart, (xe[0], xe[nx]), (ye[0], ye[ny]));
    let mut any_missing = false;
    for i in 0..nx {
        for j in 0..ny {
            if values[i * ny + j].is_finite() {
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
            for [p, q] in hatch_lines(cell, map.rect.x0 + map.rect.y1, HATCH_PX) {
                stroke(root, &[round_px(p), round_px(q)], MISSING_HATCH, 1, true)?;
            }
        }
    }
    Ok(any_missing)
}
