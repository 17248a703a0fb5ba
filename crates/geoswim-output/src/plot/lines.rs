//! Line plots: plain and styled series (the extensibility sweep's figures), equal-aspect
//! trajectories and their legends.

use super::*;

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

/// The range of the finite `values` widened by 5 % on each side; a single value gets ±5 %
/// of its size (±1 for zero) and no values give `(0, 1)`.
pub(super) fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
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
pub(super) fn equal_aspect(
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
pub(super) fn draw_line_plot<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
    segmentwise: bool,
) -> Result<()> {
    draw_line_plot_in(root, root, plot, segmentwise, true)
}

/// The line-plot figure in the part `area` of the whole drawing `root` (the pixel-level
/// drawing uses backend coordinates, so it goes through `root`); without its legend unless
/// `legend` (e.g. when one legend outside serves several panels).
pub(super) fn draw_line_plot_in<DB: DrawingBackend>(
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
pub(super) struct Line<'a> {
    pub(super) points: &'a [[f64; 2]],
    pub(super) label: &'a str,
    /// Index into the Okabe–Ito palette.
    pub(super) colour: usize,
    pub(super) dashed: bool,
    pub(super) markers: bool,
}

/// Draws `lines` in the chart of `map`: each a 2 px line (dashed if asked, broken at
/// non-finite points and at the plotting area's edge), dots on every point if asked, a filled
/// circle on its first visible point and a filled square on its last. Returns the ink (pixel
/// points along the lines) that a legend must not cover.
pub(super) fn draw_lines<DB: DrawingBackend>(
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
pub(super) fn line_legend(lines: &[Line<'_>]) -> Vec<LegendEntry> {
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

/// Dash pattern (on, off) in pixels of a dashed [`StyledSeries`].
pub(super) const SERIES_DASH: (f64, f64) = (12.0, 7.0);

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
/// that needs the least extension (`legend_room`).
pub fn styled_line_plot(plot: &StyledLinePlot, path: &Path) -> Result<()> {
    render(
        path,
        |root| draw_styled_line_plot(root, plot, true),
        |root| draw_styled_line_plot(root, plot, false),
    )
}

/// The lines of a styled plot, in the form [`draw_lines`] takes.
pub(super) fn styled_lines(plot: &StyledLinePlot) -> Vec<Line<'_>> {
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
pub(super) fn legend_room(ink: &[[f64; 2]], size: (f64, f64), legend: (f64, f64)) -> (f64, f64) {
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

pub(super) fn draw_styled_line_plot<DB: DrawingBackend>(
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
