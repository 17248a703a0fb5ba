//! Side-by-side figures on ONE colour scale (thesis figs 4.6–4.7): the empirical connection and
//! its CCF next to a model's, in body and in optimal coordinates, as a 2 × 2 grid of panels
//! (rows: coordinate choice; columns: data, model) sharing one colour bar, so that a colour
//! means the same value in every panel.

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::colors::colormaps::ViridisRGB;

use super::{
    ARROW_FILL, BAR_PANEL_PX, VIRIDIS_TOP, axes, check_grid, colour_bar, diverging, draw_arrow,
    draw_cells, drawing, grid_edges, min_spacing, render_sized, titled_body, zero_contour,
};

/// Size of a panel figure in pixels.
const PANELS_SIZE: (u32, u32) = (1500, 1300);

/// One panel of a vector field (arrows −A row, or any (u, v)), for [`quiver_panels`].
#[derive(Debug, Clone, Copy)]
pub struct VectorPanel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Horizontal components, `nx * ny`, index `i * ny + j` at `(x[i], y[j])`; non-finite: no arrow.
    pub u: &'a [f64],
    /// Vertical components, laid out like `u`.
    pub v: &'a [f64],
}

/// One panel of a scalar field, for [`heatmap_panels`].
#[derive(Debug, Clone, Copy)]
pub struct ScalarPanel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Values, `nx * ny`, laid out as in [`VectorPanel::u`]; non-finite: a grey cell.
    pub values: &'a [f64],
}

/// Panels on one grid, drawn row-major in a grid of `columns` columns.
#[derive(Debug, Clone)]
pub struct Panels<'a, P> {
    /// Grid coordinates along the horizontal axis (strictly increasing).
    pub x: &'a [f64],
    /// Grid coordinates along the vertical axis (strictly increasing).
    pub y: &'a [f64],
    /// The panels, row-major.
    pub panels: Vec<P>,
    /// Panels per row.
    pub columns: usize,
    /// Figure title.
    pub title: &'a str,
    /// Label of the horizontal axes.
    pub x_label: &'a str,
    /// Label of the vertical axes.
    pub y_label: &'a str,
    /// Label of the shared colour bar.
    pub colour_label: &'a str,
}

/// The panel areas (row-major) and the colour bar's area.
type Areas<DB> = (Vec<DrawingArea<DB, Shift>>, DrawingArea<DB, Shift>);

fn split<DB: DrawingBackend, P>(
    root: &DrawingArea<DB, Shift>,
    fig: &Panels<'_, P>,
) -> Result<Areas<DB>> {
    if fig.panels.is_empty() || fig.columns == 0 {
        bail!("a panel figure needs at least one panel and one column");
    }
    let rows = fig.panels.len().div_ceil(fig.columns);
    let body = titled_body(root, fig.title)?;
    let (width, _) = body.dim_in_pixel();
    let (main, bar) = body.split_horizontally(width.saturating_sub(BAR_PANEL_PX));
    Ok((main.split_evenly((rows, fig.columns)), bar))
}

/// Draws `fig`'s vector panels to `path` (`.png` or `.svg`): arrows as in [`super::quiver`],
/// but coloured by magnitude on ONE viridis scale from zero to the largest magnitude of all
/// panels and with ONE length scale (the longest arrow of all panels spans 0.9 of a grid
/// spacing), so arrows of equal colour and length mean the same |A row| in every panel.
pub fn quiver_panels(fig: &Panels<'_, VectorPanel<'_>>, path: &Path) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot draw panel quiver plot: {e:#}\nFile path: {}",
            path.display()
        )
    };
    for p in &fig.panels {
        check_grid(fig.x, fig.y, &[("u", p.u), ("v", p.v)]).map_err(fail)?;
    }
    render_sized(
        path,
        PANELS_SIZE,
        |root| draw_quiver_panels(root, fig),
        |root| draw_quiver_panels(root, fig),
    )
}

fn draw_quiver_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Panels<'_, VectorPanel<'_>>,
) -> Result<()> {
    let (nx, ny) = (fig.x.len(), fig.y.len());
    let (xe, ye) = grid_edges(fig.x, fig.y);
    let (x_range, y_range) = ((xe[0], xe[nx]), (ye[0], ye[ny]));
    let finite = |p: &VectorPanel, k: usize| {
        let m = p.u[k].hypot(p.v[k]);
        (p.u[k].is_finite() && p.v[k].is_finite() && m.is_finite()).then_some(m)
    };
    let top = fig
        .panels
        .iter()
        .flat_map(|p| (0..nx * ny).filter_map(move |k| finite(p, k)))
        .fold(0.0, f64::max);
    let top = if top > 0.0 { top } else { 1.0 };
    let colour = |m: f64| {
        let t = (m / top).clamp(0.0, 1.0);
        ViridisRGB::get_color(if t.is_finite() { t } else { 0.0 } * VIRIDIS_TOP)
    };
    let (areas, bar) = split(root, fig)?;
    let mut scale = None;
    for (p, area) in fig.panels.iter().zip(&areas) {
        let inner = titled_body(area, p.title)?;
        let chart = axes(&inner, fig.x_label, fig.y_label, x_range, y_range, true)?;
        let origin = chart.backend_coord(&(x_range.0, y_range.0));
        let corner = chart.backend_coord(&(x_range.1, y_range.1));
        let px_x = f64::from(corner.0 - origin.0) / (x_range.1 - x_range.0);
        let px_y = f64::from(origin.1 - corner.1) / (y_range.1 - y_range.0);
        // One length scale for all panels (they have the same size): from all panels' arrows.
        let s = *scale.get_or_insert_with(|| {
            let cell = [
                min_spacing(fig.x).map(|h| h * px_x),
                min_spacing(fig.y).map(|h| h * px_y),
            ]
            .into_iter()
            .flatten()
            .reduce(f64::min)
            .unwrap_or((x_range.1 - x_range.0) * px_x);
            let longest = fig
                .panels
                .iter()
                .flat_map(|q| {
                    (0..nx * ny)
                        .filter(move |&k| finite(q, k).is_some())
                        .map(move |k| (q.u[k] * px_x).hypot(q.v[k] * px_y))
                })
                .fold(0.0, f64::max);
            if longest > 0.0 {
                ARROW_FILL * cell / longest
            } else {
                0.0
            }
        });
        for i in 0..nx {
            for j in 0..ny {
                let k = i * ny + j;
                let Some(m) = finite(p, k) else { continue };
                let centre = chart.backend_coord(&(fig.x[i], fig.y[j]));
                // backend_coord is in the root's pixels.
                draw_arrow(
                    root,
                    centre,
                    (s * p.u[k] * px_x, -s * p.v[k] * px_y),
                    colour(m),
                )?;
            }
        }
    }
    colour_bar(&bar, fig.colour_label, (0.0, top), colour, &[])
}

/// Draws `fig`'s scalar panels to `path` (`.png` or `.svg`): cells as in [`super::heatmap`]
/// on ONE diverging RdBu scale, symmetric about zero at ±(largest |value| of all panels), with
/// each panel's zero contour in black; non-finite cells are grey.
pub fn heatmap_panels(fig: &Panels<'_, ScalarPanel<'_>>, path: &Path) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot draw panel heat map: {e:#}\nFile path: {}",
            path.display()
        )
    };
    for p in &fig.panels {
        check_grid(fig.x, fig.y, &[("values", p.values)]).map_err(fail)?;
    }
    render_sized(
        path,
        PANELS_SIZE,
        |root| draw_heatmap_panels(root, fig),
        |root| draw_heatmap_panels(root, fig),
    )
}

/// The shared limit of [`heatmap_panels`]: the largest finite |value| of all panels (1 if none).
pub fn shared_limit(panels: &[ScalarPanel<'_>]) -> f64 {
    let l = panels
        .iter()
        .flat_map(|p| p.values.iter())
        .filter(|v| v.is_finite())
        .fold(0.0, |a: f64, v| a.max(v.abs()));
    if l > 0.0 { l } else { 1.0 }
}

fn draw_heatmap_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Panels<'_, ScalarPanel<'_>>,
) -> Result<()> {
    let (nx, ny) = (fig.x.len(), fig.y.len());
    let (xe, ye) = grid_edges(fig.x, fig.y);
    let limit = shared_limit(&fig.panels);
    let colour = |v: f64| diverging(v / limit);
    let (areas, bar) = split(root, fig)?;
    for (p, area) in fig.panels.iter().zip(&areas) {
        let inner = titled_body(area, p.title)?;
        let mut chart = axes(
            &inner,
            fig.x_label,
            fig.y_label,
            (xe[0], xe[nx]),
            (ye[0], ye[ny]),
            false,
        )?;
        // missing cells hatched, as in the single heat maps (a plain light cell reads as zero)
        draw_cells(root, &mut chart, &xe, &ye, p.values, colour)?;
        let segments = zero_contour(fig.x, fig.y, |i, j| p.values[i * ny + j]);
        chart
            .draw_series(
                segments
                    .iter()
                    .map(|[a, b]| PathElement::new(vec![*a, *b], BLACK.stroke_width(2))),
            )
            .map_err(drawing)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(xe[0], ye[0]), (xe[nx], ye[ny])],
                BLACK.stroke_width(1),
            )))
            .map_err(drawing)?;
    }
    colour_bar(&bar, fig.colour_label, (-limit, limit), colour, &[0.0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_share_one_scale_and_draw_svg_and_png() {
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0];
        let small = [0.1, -0.1, 0.2, 0.0, f64::NAN, 0.05];
        let large = [1.0, -2.0, 0.5, 0.0, 0.3, -0.4];
        let panels = vec![
            ScalarPanel {
                title: "data",
                values: &small,
            },
            ScalarPanel {
                title: "model",
                values: &large,
            },
        ];
        assert_eq!(shared_limit(&panels), 2.0);
        let dir = std::env::temp_dir().join(format!("geoswim-panels-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let fig = Panels {
            x: &x,
            y: &y,
            panels,
            columns: 2,
            title: "CCF",
            x_label: "α₁",
            y_label: "α₂",
            colour_label: "DA",
        };
        heatmap_panels(&fig, &dir.join("h.svg")).expect("svg");
        let svg = std::fs::read_to_string(dir.join("h.svg")).expect("read");
        let texts: Vec<&str> = svg
            .split("<text")
            .skip(1)
            .filter_map(|t| {
                t.split_once('>')
                    .map(|(_, r)| r.split('<').next().unwrap_or("").trim())
            })
            .collect();
        // The colour bar (the last labels) ends at the shared limit ±2, not the data panel's 0.2.
        let bar = &texts[texts.iter().rposition(|t| *t == "DA").expect("bar label")..];
        assert!(bar.contains(&"-2") && bar.contains(&"2"), "{bar:?}");
        assert!(
            texts.contains(&"data") && texts.contains(&"model"),
            "{texts:?}"
        );
        heatmap_panels(&fig, &dir.join("h.png")).expect("png");
        let q = Panels {
            x: &x,
            y: &y,
            panels: vec![
                VectorPanel {
                    title: "data",
                    u: &small,
                    v: &small,
                },
                VectorPanel {
                    title: "model",
                    u: &large,
                    v: &large,
                },
            ],
            columns: 2,
            title: "A",
            x_label: "α₁",
            y_label: "α₂",
            colour_label: "|A row|",
        };
        quiver_panels(&q, &dir.join("q.png")).expect("png");
        let e = quiver_panels(
            &Panels {
                panels: vec![VectorPanel {
                    title: "bad",
                    u: &small[..2],
                    v: &small[..2],
                }],
                ..q.clone()
            },
            &dir.join("bad.png"),
        )
        .expect_err("short arrays");
        assert!(e.to_string().contains("bad.png"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
