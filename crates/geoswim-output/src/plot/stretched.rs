//! Figures in the metric-stretched shape space (`--stretch`, docs/stretch.md): the shape
//! window drawn through the embedding s = Φ(α) of [`geoswim_core::stretch`], as deformed
//! grid lines, with cells coloured by a scalar (the CCF), arrows pushed forward by ∂Φ (the
//! connection rows), the unit-cost ellipses of the metric mapped by ∂Φ (near-circles where
//! the embedding is near-isometric) and curves (gaits) mapped point by point.

use std::path::Path;

use anyhow::{Result, anyhow};
use geoswim_core::StretchEmbedding;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use super::{
    CURVE_PX, Curve, OKABE_ITO, VIRIDIS_TOP, axes, colour_bar, diverging, draw_arrow, drawing,
    equal_aspect, font, plotting_size, render, titled_body,
};

/// Grid lines drawn per axis at most (every k-th node beyond that).
const MAX_LINES: usize = 21;
/// Samples of a grid line per cell.
const SAMPLES_PER_CELL: usize = 4;

/// A shape and a vector (or 1-form components) there.
pub type ShapeVector = ([f64; 2], [f64; 2]);

/// What a stretched figure shows.
#[derive(Debug, Clone, Copy)]
pub struct StretchedFigure<'a> {
    /// The embedding (node grid, map Φ, Jacobian).
    pub embedding: &'a StretchEmbedding,
    /// Title.
    pub title: &'a str,
    /// Values per cell of the embedding's grid, row-major over (n₁ − 1) × (n₂ − 1), drawn
    /// on the deformed cells with the diverging map, symmetric about zero; and the label of
    /// their colour bar.
    pub cells: Option<(&'a [f64], &'a str)>,
    /// A 1-form (a row of the local connection) at the shapes given, drawn by its components
    /// in stretched coordinates ∂Φ⁻ᵀ w (the direction of the shape change that gives the most
    /// of it per unit cost) as arrows coloured by their length; with the label of the colour
    /// bar.
    pub arrows: Option<(&'a [ShapeVector], &'a str)>,
    /// Metric tensors (row-major 2 × 2) at shapes, drawn as the images under ∂Φ of their
    /// unit-cost ellipses {d : dᵀ M d = 1}, all scaled by one factor (printed in the title
    /// area's caption).
    pub ellipses: &'a [([f64; 2], [f64; 4])],
    /// Curves in shape coordinates (gaits), mapped point by point.
    pub curves: &'a [Curve],
    /// Small bodies: a shape and its backbone points (body coordinates), drawn centred on
    /// the shape's stretched position, all scaled by one factor so that the largest spans
    /// 0.8 of the median stretched distance between neighbouring body shapes.
    pub bodies: &'a [([f64; 2], Vec<[f64; 2]>)],
}

/// Draws `fig` to `path` (`.png` or `.svg`).
pub fn stretched(fig: &StretchedFigure, path: &Path) -> Result<()> {
    render(path, |root| draw(root, fig), |root| draw(root, fig))
        .map_err(|e| anyhow!("cannot draw the stretched figure: {e:#}"))
}

/// The median over the points of the distance to the nearest other point.
fn median_nearest(points: &[[f64; 2]]) -> Option<f64> {
    let mut gaps: Vec<f64> = points
        .iter()
        .enumerate()
        .map(|(k, c)| {
            points
                .iter()
                .enumerate()
                .filter(|(l, _)| *l != k)
                .map(|(_, d)| (c[0] - d[0]).hypot(c[1] - d[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .filter(|g| g.is_finite() && *g > 0.0)
        .collect();
    gaps.sort_by(f64::total_cmp);
    gaps.get(gaps.len() / 2).copied()
}

/// Polylines in the plane.
type Lines = Vec<Vec<[f64; 2]>>;

fn grid_lines(e: &StretchEmbedding) -> (Lines, Lines) {
    let [n1, n2] = e.nodes();
    let r = e.ranges();
    let step = |n: usize| (n - 1).div_ceil(MAX_LINES - 1).max(1);
    let line = |fixed: usize, along: usize, value: f64| {
        let n = [n1, n2][along];
        let (lo, hi) = r[along];
        let m = (n - 1) * SAMPLES_PER_CELL;
        (0..=m)
            .map(|k| {
                let t = lo + (hi - lo) * k as f64 / m as f64;
                let a = if fixed == 0 { [value, t] } else { [t, value] };
                e.map(a)
            })
            .collect::<Vec<_>>()
    };
    let mut a1_lines = Vec::new(); // α₁ fixed
    let s1 = step(n1);
    for i in (0..n1).filter(|i| i % s1 == 0 || *i == n1 - 1) {
        a1_lines.push(line(0, 1, e.node_shape(i, 0)[0]));
    }
    let mut a2_lines = Vec::new();
    let s2 = step(n2);
    for j in (0..n2).filter(|j| j % s2 == 0 || *j == n2 - 1) {
        a2_lines.push(line(1, 0, e.node_shape(0, j)[1]));
    }
    (a1_lines, a2_lines)
}

/// The boundary polygon of cell (i, j), sampled along its four edges.
fn cell_polygon(e: &StretchEmbedding, i: usize, j: usize) -> Vec<[f64; 2]> {
    let a = e.node_shape(i, j);
    let b = e.node_shape(i + 1, j + 1);
    let k = SAMPLES_PER_CELL;
    let mut pts = Vec::with_capacity(4 * k);
    for s in 0..k {
        let t = s as f64 / k as f64;
        pts.push(e.map([a[0] + t * (b[0] - a[0]), a[1]]));
    }
    for s in 0..k {
        let t = s as f64 / k as f64;
        pts.push(e.map([b[0], a[1] + t * (b[1] - a[1])]));
    }
    for s in 0..k {
        let t = s as f64 / k as f64;
        pts.push(e.map([b[0] - t * (b[0] - a[0]), b[1]]));
    }
    for s in 0..k {
        let t = s as f64 / k as f64;
        pts.push(e.map([a[0], b[1] - t * (b[1] - a[1])]));
    }
    pts
}

fn draw<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, fig: &StretchedFigure) -> Result<()> {
    let e = fig.embedding;
    let [n1, n2] = e.nodes();
    let (a1_lines, a2_lines) = grid_lines(e);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in a1_lines.iter().chain(&a2_lines).flatten() {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let pad = 0.05 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let x_range = (lo[0] - pad, hi[0] + pad);
    let y_range = (lo[1] - pad, hi[1] + pad);

    // Ellipse scale: the largest mapped semi-axis spans 0.45 of the median stretched spacing.
    let spacing = {
        let mut d: Vec<f64> = (0..n1 - 1)
            .flat_map(|i| (0..n2).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (p, q) = (e.positions[i * n2 + j], e.positions[(i + 1) * n2 + j]);
                (p[0] - q[0]).hypot(p[1] - q[1])
            })
            .collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied().unwrap_or(1.0)
    };
    let unit_ellipses: Vec<Vec<[f64; 2]>> = fig
        .ellipses
        .iter()
        .filter_map(|(a, m)| {
            let mm = [[m[0], 0.5 * (m[1] + m[2])], [0.5 * (m[1] + m[2]), m[3]]];
            let det = mm[0][0] * mm[1][1] - mm[0][1] * mm[0][1];
            if !(det > 0.0 && mm[0][0] > 0.0) {
                return None;
            }
            // d(φ) = L⁻ᵀ (cos φ, sin φ) with M = L Lᵀ (Cholesky): dᵀ M d = 1
            let l11 = mm[0][0].sqrt();
            let l21 = mm[0][1] / l11;
            let l22 = (mm[1][1] - l21 * l21).sqrt();
            let j = e.jacobian(*a);
            let centre = e.map(*a);
            Some(
                (0..64)
                    .map(|k| {
                        let phi = std::f64::consts::TAU * k as f64 / 64.0;
                        let (c, s) = (phi.cos(), phi.sin());
                        // solve Lᵀ d = (c, s)
                        let d2 = s / l22;
                        let d1 = (c - l21 * d2) / l11;
                        let v = [j[0][0] * d1 + j[0][1] * d2, j[1][0] * d1 + j[1][1] * d2];
                        [centre[0] + v[0], centre[1] + v[1]]
                    })
                    .collect::<Vec<[f64; 2]>>(),
            )
        })
        .collect();
    let ellipse_scale = {
        let largest = fig
            .ellipses
            .iter()
            .zip(&unit_ellipses)
            .map(|((a, _), pts)| {
                let c = e.map(*a);
                pts.iter()
                    .map(|p| (p[0] - c[0]).hypot(p[1] - c[1]))
                    .fold(0.0, f64::max)
            })
            .fold(0.0, f64::max);
        let centres: Vec<[f64; 2]> = fig.ellipses.iter().map(|(a, _)| e.map(*a)).collect();
        let gap = median_nearest(&centres).unwrap_or(spacing);
        if largest > 0.0 {
            0.4 * gap / largest
        } else {
            1.0
        }
    };

    let body = titled_body(root, fig.title)?;
    let (width, _) = body.dim_in_pixel();
    let (main, bar) = body.split_horizontally(width.saturating_sub(super::BAR_PANEL_PX));
    let size = plotting_size(&main)?;
    let (x_range, y_range) = equal_aspect(x_range, y_range, size);
    let mut chart = axes(
        &main,
        "s₁ (stretched: length = √(dαᵀ M dα))",
        "s₂ (stretched)",
        x_range,
        y_range,
        false,
    )?;

    // Cells.
    if let Some((values, label)) = fig.cells {
        let top = values
            .iter()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        let top = if top > 0.0 { top } else { 1.0 };
        for i in 0..n1 - 1 {
            for j in 0..n2 - 1 {
                let v = values.get(i * (n2 - 1) + j).copied().unwrap_or(f64::NAN);
                let colour = if v.is_finite() {
                    diverging(v / top)
                } else {
                    super::MISSING
                };
                let poly: Vec<(f64, f64)> = cell_polygon(e, i, j)
                    .into_iter()
                    .map(|p| (p[0], p[1]))
                    .collect();
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, colour.filled())))
                    .map_err(drawing)?;
            }
        }
        colour_bar(&bar, label, (-top, top), |v| diverging(v / top), &[0.0])?;
    }

    // Deformed grid lines (the window's boundary darker).
    let grey = RGBColor(150, 150, 150);
    for lines in [&a1_lines, &a2_lines] {
        for (k, l) in lines.iter().enumerate() {
            let edge = k == 0 || k + 1 == lines.len();
            let style = if edge {
                BLACK.stroke_width(2)
            } else {
                grey.stroke_width(1)
            };
            chart
                .draw_series(std::iter::once(PathElement::new(
                    l.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                    style,
                )))
                .map_err(drawing)?;
        }
    }
    // Ellipses.
    for (k, pts) in unit_ellipses.iter().enumerate() {
        let c = e.map(fig.ellipses[k].0);
        let poly: Vec<(f64, f64)> = pts
            .iter()
            .map(|p| {
                (
                    c[0] + ellipse_scale * (p[0] - c[0]),
                    c[1] + ellipse_scale * (p[1] - c[1]),
                )
            })
            .collect();
        chart
            .draw_series(std::iter::once(Polygon::new(
                poly.clone(),
                super::ELLIPSE_FILL.filled(),
            )))
            .map_err(drawing)?;
        let mut closed = poly;
        closed.push(closed[0]);
        chart
            .draw_series(std::iter::once(PathElement::new(
                closed,
                super::ELLIPSE_EDGE.stroke_width(2),
            )))
            .map_err(drawing)?;
    }
    if !unit_ellipses.is_empty() && fig.cells.is_none() && fig.arrows.is_none() {
        let lines = [
            "unit-cost".to_string(),
            "ellipses".to_string(),
            format!("× {ellipse_scale:.3}"),
            String::new(),
            "an isometry".to_string(),
            "maps them".to_string(),
            "to circles".to_string(),
        ];
        for (k, line) in lines.iter().enumerate() {
            bar.draw(&Text::new(
                line.clone(),
                (6, 40 + 22 * k as i32),
                font(super::TICK_PX),
            ))
            .map_err(drawing)?;
        }
    }

    // Arrows.
    if let Some((arrows, label)) = fig.arrows {
        let pushed: Vec<([f64; 2], [f64; 2])> = arrows
            .iter()
            .filter_map(|(a, w)| Some((e.map(*a), e.covector(*a, *w)?)))
            .collect();
        let top = pushed
            .iter()
            .map(|(_, v)| v[0].hypot(v[1]))
            .filter(|m| m.is_finite())
            .fold(0.0, f64::max);
        let top = if top > 0.0 { top } else { 1.0 };
        let origin = chart.backend_coord(&(x_range.0, y_range.0));
        let corner = chart.backend_coord(&(x_range.1, y_range.1));
        let px_x = f64::from(corner.0 - origin.0) / (x_range.1 - x_range.0);
        let px_y = f64::from(origin.1 - corner.1) / (y_range.1 - y_range.0);
        let scale = 0.9 * spacing / top;
        let colour = |m: f64| ViridisRGB::get_color((m / top).clamp(0.0, 1.0) * VIRIDIS_TOP);
        for (s, v) in &pushed {
            let m = v[0].hypot(v[1]);
            if !(m.is_finite() && s[0].is_finite() && s[1].is_finite()) {
                continue;
            }
            let c = chart.backend_coord(&(s[0], s[1]));
            draw_arrow(
                root,
                c,
                (scale * v[0] * px_x, -scale * v[1] * px_y),
                colour(m),
            )?;
        }
        if fig.cells.is_none() {
            colour_bar(&bar, label, (0.0, top), colour, &[])?;
        }
    }

    // Bodies.
    if !fig.bodies.is_empty() {
        let centres: Vec<[f64; 2]> = fig.bodies.iter().map(|(a, _)| e.map(*a)).collect();
        let gap = median_nearest(&centres).unwrap_or(spacing);
        let extent = fig
            .bodies
            .iter()
            .map(|(_, pts)| {
                let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
                for p in pts {
                    for k in 0..2 {
                        lo[k] = lo[k].min(p[k]);
                        hi[k] = hi[k].max(p[k]);
                    }
                }
                (hi[0] - lo[0]).max(hi[1] - lo[1])
            })
            .fold(0.0, f64::max);
        let scale = if extent > 0.0 {
            0.8 * gap / extent
        } else {
            1.0
        };
        for ((_, pts), c) in fig.bodies.iter().zip(&centres) {
            let n = pts.len() as f64;
            let mean = pts
                .iter()
                .fold([0.0, 0.0], |s, p| [s[0] + p[0] / n, s[1] + p[1] / n]);
            let line: Vec<(f64, f64)> = pts
                .iter()
                .map(|p| {
                    (
                        c[0] + scale * (p[0] - mean[0]),
                        c[1] + scale * (p[1] - mean[1]),
                    )
                })
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    line,
                    RGBColor(40, 40, 40).stroke_width(3),
                )))
                .map_err(drawing)?;
        }
    }

    // Curves.
    for (k, c) in fig.curves.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .map(|p| {
                let s = e.map(*p);
                (s[0], s[1])
            })
            .collect();
        if c.closed && !pts.is_empty() {
            pts.push(pts[0]);
        }
        let colour = OKABE_ITO[k % OKABE_ITO.len()];
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                WHITE.stroke_width(CURVE_PX + 4),
            )))
            .map_err(drawing)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                pts.clone(),
                colour.stroke_width(CURVE_PX),
            )))
            .map_err(drawing)?;
        if let Some(first) = pts.first() {
            chart
                .draw_series(std::iter::once(Circle::new(*first, 6, colour.filled())))
                .map_err(drawing)?;
        }
        if !c.label.is_empty() {
            // legend in the top-left corner of the plotting area
            let corner = chart.backend_coord(&(x_range.0, y_range.1));
            let y = corner.1 + 10 + 24 * k as i32;
            root.draw(&PathElement::new(
                vec![(corner.0 + 10, y + 9), (corner.0 + 40, y + 9)],
                colour.stroke_width(CURVE_PX),
            ))
            .map_err(drawing)?;
            root.draw(&Text::new(
                c.label.clone(),
                (corner.0 + 46, y),
                font(super::TICK_PX),
            ))
            .map_err(drawing)?;
        }
    }
    // Label the shape axes at the window's edges: α₁ grows along the bottom line.
    if let (Some(first), Some(last)) = (a2_lines.first(), a1_lines.last()) {
        let mid = first[first.len() / 2];
        let p = chart.backend_coord(&(mid[0], mid[1]));
        root.draw(&Text::new("α₁ →", (p.0, p.1 + 6), font(super::TICK_PX)))
            .map_err(drawing)?;
        let mid = last[last.len() / 2];
        let p = chart.backend_coord(&(mid[0], mid[1]));
        root.draw(&Text::new("α₂ →", (p.0 + 6, p.1), font(super::TICK_PX)))
            .map_err(drawing)?;
    }

    Ok(())
}
