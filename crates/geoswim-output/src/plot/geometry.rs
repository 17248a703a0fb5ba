//! Pixel geometry: the data-to-pixel map, clipping, dashes, glyphs and curves.

use super::*;

/// An axis-aligned rectangle in pixels (`x0 <= x1`, `y0 <= y1`; y grows downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Rect {
    pub(super) x0: f64,
    pub(super) y0: f64,
    pub(super) x1: f64,
    pub(super) y1: f64,
}

impl Rect {
    pub(super) fn contains(&self, [x, y]: [f64; 2]) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }
}

/// Maps the data coordinates of a chart to fractional backend pixels.
#[derive(Debug, Clone, Copy)]
pub(super) struct PixelMap {
    /// The lower-left corner of the data range and its pixel position.
    pub(super) origin: [f64; 2],
    pub(super) origin_px: [f64; 2],
    /// Pixels per data unit along x and y (negative for y, which grows downwards).
    pub(super) scale: [f64; 2],
    /// The plotting area in pixels.
    pub(super) rect: Rect,
}

impl PixelMap {
    pub(super) fn new<DB: DrawingBackend>(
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
    pub(super) fn px(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        [
            self.origin_px[0] + (x - self.origin[0]) * self.scale[0],
            self.origin_px[1] + (y - self.origin[1]) * self.scale[1],
        ]
    }
}

/// Rounds a pixel position to the backend's integer pixels.
pub(super) fn round_px([x, y]: [f64; 2]) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// The parameter interval `(t0, t1)` of the part of segment `a`–`b` inside `rect`
/// (Liang–Barsky), or `None` if the segment misses it.
pub(super) fn clip_segment(a: [f64; 2], b: [f64; 2], rect: Rect) -> Option<(f64, f64)> {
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
pub(super) fn visible_runs(points: &[[f64; 2]], rect: Rect) -> Vec<Vec<[f64; 2]>> {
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
pub(super) fn int_path(run: &[[f64; 2]]) -> Vec<(i32, i32)> {
    let mut path: Vec<(i32, i32)> = run.iter().map(|&p| round_px(p)).collect();
    path.dedup();
    path
}

/// The point at fraction `frac` of the total length of `runs` and the unit direction of
/// travel there, or `None` if the runs are shorter than `min_len` pixels.
pub(super) fn point_along(
    runs: &[Vec<[f64; 2]>],
    frac: f64,
    min_len: f64,
) -> Option<([f64; 2], [f64; 2])> {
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
pub(super) fn densify(runs: &[Vec<[f64; 2]>], ink: &mut Vec<[f64; 2]>) {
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
pub(super) fn stroke<DB: DrawingBackend>(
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
pub(super) fn chain_segments(segments: &[[(i32, i32); 2]]) -> Vec<Vec<(i32, i32)>> {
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
pub(super) fn dashes(path: &[(i32, i32)], (on, off): (f64, f64)) -> Vec<Vec<(i32, i32)>> {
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
pub(super) enum Glyph {
    None,
    Circle,
    Square,
}

/// Draws a filled marker of "radius" `r` pixels centred on `centre`.
pub(super) fn draw_glyph<DB: DrawingBackend>(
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
pub(super) fn arrowhead(centre: [f64; 2], dir: [f64; 2], scale: f64) -> Vec<(i32, i32)> {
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
pub(super) fn draw_curve<DB: DrawingBackend>(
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
