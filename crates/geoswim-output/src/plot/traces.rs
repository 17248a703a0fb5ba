//! Line plots stacked in panels over a common horizontal quantity (e.g. x(t), y(t), θ(t) of a
//! trajectory, whose units differ).

use super::*;

/// Height of one panel of [`stacked_line_plots`], pixels.
const PANEL_PX: u32 = 330;
/// Height of the legend strip above the panels, pixels.
const LEGEND_STRIP_PX: u32 = 46;
/// At most this many panels.
const MAX_PANELS: usize = 6;

/// Draws `plots` one under the other to `path` (`.png` or `.svg`, 900 px wide, 330 px per
/// panel, at most 6 panels); each panel is a [`line_plot`] with its own title, axes and
/// labels. When every panel has the same series labels (the usual case: the same quantities
/// in several components), one legend in a strip above the panels names them, so that no
/// legend covers a curve; otherwise each panel has its own legend.
pub fn stacked_line_plots(plots: &[LinePlot], path: &Path) -> Result<()> {
    if plots.is_empty() || plots.len() > MAX_PANELS {
        bail!(
            "cannot draw stacked line plots: {} panels (1 to {MAX_PANELS} are possible)\nFile path: {}",
            plots.len(),
            path.display()
        );
    }
    let strip = if shared_labels(plots).is_some() {
        LEGEND_STRIP_PX
    } else {
        0
    };
    let size = (SIZE.0, PANEL_PX * plots.len() as u32 + strip);
    render_sized(
        path,
        size,
        |root| draw_stacked(root, plots, true),
        |root| draw_stacked(root, plots, false),
    )
}

/// The series labels shared by all panels, if they are the same in every panel and say
/// something (more than one series, or a non-empty label).
fn shared_labels(plots: &[LinePlot]) -> Option<Vec<String>> {
    let labels = |p: &LinePlot| p.series.iter().map(|s| s.label.clone()).collect::<Vec<_>>();
    let first = labels(plots.first()?);
    let informative = first.len() > 1 || first.iter().any(|l| !l.is_empty());
    (informative && plots.iter().all(|p| labels(p) == first)).then_some(first)
}

fn draw_stacked<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plots: &[LinePlot],
    segmentwise: bool,
) -> Result<()> {
    root.fill(&WHITE).map_err(drawing)?;
    let shared = shared_labels(plots);
    let panels = match &shared {
        Some(labels) => {
            let (strip, rest) = root.split_vertically(LEGEND_STRIP_PX);
            let markers: Vec<bool> = plots[0].series.iter().map(|s| s.markers).collect();
            legend_row(&strip, labels, &markers, segmentwise)?;
            rest
        }
        None => root.clone(),
    };
    for (area, plot) in panels.split_evenly((plots.len(), 1)).iter().zip(plots) {
        draw_line_plot_in(root, area, plot, segmentwise, shared.is_none())?;
    }
    Ok(())
}

/// One row of legend entries centred in `strip`: a line sample in each series' colour with its
/// label (dots if the series has markers), then the start and end markers.
fn legend_row<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    labels: &[String],
    markers: &[bool],
    segmentwise: bool,
) -> Result<()> {
    const SAMPLE: i32 = 40;
    const GAP: i32 = 8;
    const SPACE: i32 = 30;
    let style = font(TICK_PX);
    let mut items: Vec<(String, Option<RGBColor>, Glyph, bool)> = labels
        .iter()
        .enumerate()
        .map(|(k, l)| {
            let dots = markers.get(k).copied().unwrap_or(false);
            (
                entry_label(l, "series", k),
                Some(palette(k)),
                Glyph::None,
                dots,
            )
        })
        .collect();
    items.push(("start".into(), None, Glyph::Circle, false));
    items.push(("end".into(), None, Glyph::Square, false));
    let mut widths = Vec::with_capacity(items.len());
    for (label, colour, _, _) in &items {
        let (w, _) = strip.estimate_text_size(label, &style).map_err(drawing)?;
        let sample = if colour.is_some() { SAMPLE } else { 12 };
        widths.push(sample + GAP + i32::try_from(w).unwrap_or(0));
    }
    let total: i32 = widths.iter().sum::<i32>() + SPACE * (widths.len() as i32 - 1);
    let (w, h) = strip.dim_in_pixel();
    let mut x = ((i32::try_from(w).unwrap_or(0) - total) / 2).max(4);
    let y = i32::try_from(h).unwrap_or(0) / 2 + 4;
    for ((label, colour, glyph, dots), width) in items.iter().zip(&widths) {
        let text_x = match colour {
            Some(c) => {
                stroke(
                    strip,
                    &[(x, y), (x + SAMPLE, y)],
                    *c,
                    LINE_PX + 1,
                    segmentwise,
                )?;
                if *dots {
                    for px in [x + 6, x + SAMPLE / 2, x + SAMPLE - 6] {
                        draw_glyph(strip, Glyph::Circle, (px, y), POINT_PX, *c)?;
                    }
                }
                x + SAMPLE + GAP
            }
            None => {
                draw_glyph(strip, *glyph, (x + 6, y), SERIES_END_PX, MARKER_KEY)?;
                x + 12 + GAP
            }
        };
        strip
            .draw(&Text::new(
                label.as_str(),
                (text_x, y),
                style.pos(Pos::new(HPos::Left, VPos::Center)),
            ))
            .map_err(drawing)?;
        x += width + SPACE;
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn panel(offset: f64) -> LinePlot {
        LinePlot {
            series: vec![Series {
                points: (0..50)
                    .map(|k| [k as f64, offset + (k as f64 * 0.3).sin()])
                    .collect(),
                label: String::new(),
                markers: false,
            }],
            title: "p".into(),
            x_label: "t".into(),
            y_label: "v".into(),
            equal_aspect: false,
        }
    }

    /// Pixels of the first series' colour (Okabe–Ito black is shared with text, so count
    /// dark pixels inside each panel's plotting area, away from the axes and titles).
    #[test]
    fn every_panel_gets_its_own_lines() {
        let plots = [panel(0.0), panel(10.0), panel(-5.0)];
        let size = (SIZE.0, PANEL_PX * 3);
        let mut buffer = vec![0u8; 3 * (size.0 * size.1) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
            ensure_font().unwrap();
            draw_stacked(&root, &plots, true).unwrap();
            root.present().unwrap();
        }
        for k in 0..3u32 {
            // the middle of panel k: between its axes, below its title
            let (y0, y1) = (PANEL_PX * k + 110, PANEL_PX * k + 220);
            let dark = (y0..y1)
                .flat_map(|y| (250..750).map(move |x| (x, y)))
                .filter(|&(x, y)| {
                    let i = 3 * (y * size.0 + x) as usize;
                    buffer[i..i + 3].iter().all(|&c| c < 60)
                })
                .count();
            assert!(dark > 100, "panel {k}: {dark} dark pixels");
        }
    }

    /// Panels with the same labelled series share one legend above them: no legend box
    /// (its grey border) inside any panel, the series' colours in the strip.
    #[test]
    fn shared_legend_sits_above_the_panels() {
        let labelled = |offset: f64| {
            let mut p = panel(offset);
            p.series[0].label = "measured".into();
            let mut second = p.series[0].clone();
            second.label = "model".into();
            second.points.iter_mut().for_each(|q| q[1] += 0.1);
            p.series.push(second);
            p
        };
        let plots = [labelled(0.0), labelled(3.0)];
        assert!(shared_labels(&plots).is_some());
        assert!(shared_labels(&[panel(0.0), panel(1.0)]).is_none());
        let size = (SIZE.0, PANEL_PX * 2 + LEGEND_STRIP_PX);
        let mut buffer = vec![0u8; 3 * (size.0 * size.1) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
            ensure_font().unwrap();
            draw_stacked(&root, &plots, true).unwrap();
            root.present().unwrap();
        }
        let pixel = |x: u32, y: u32| {
            let i = 3 * (y * size.0 + x) as usize;
            RGBColor(buffer[i], buffer[i + 1], buffer[i + 2])
        };
        let count = |c: RGBColor, rows: std::ops::Range<u32>| {
            rows.flat_map(|y| (0..size.0).map(move |x| (x, y)))
                .filter(|&(x, y)| pixel(x, y) == c)
                .count()
        };
        assert!(count(palette(1), 0..LEGEND_STRIP_PX) > 20);
        assert_eq!(count(RGBColor(130, 130, 130), LEGEND_STRIP_PX..size.1), 0);
        let dir = std::env::temp_dir().join(format!("geoswim-shared-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        stacked_line_plots(&plots, &dir.join("s.png")).unwrap();
        let bytes = std::fs::read(dir.join("s.png")).unwrap();
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!(height, 2 * PANEL_PX + LEGEND_STRIP_PX);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn stacked_png_svg_and_bad_counts() {
        let dir = std::env::temp_dir().join(format!("geoswim-stacked-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let plots = [panel(0.0), panel(1.0)];
        stacked_line_plots(&plots, &dir.join("s.png")).unwrap();
        let bytes = std::fs::read(dir.join("s.png")).unwrap();
        let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!(height, 2 * PANEL_PX);
        stacked_line_plots(&plots, &dir.join("s.svg")).unwrap();
        assert!(stacked_line_plots(&[], &dir.join("none.png")).is_err());
        let many: Vec<LinePlot> = (0..7).map(|k| panel(k as f64)).collect();
        let e = stacked_line_plots(&many, &dir.join("many.png")).unwrap_err();
        assert!(format!("{e}").contains("many.png"));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Hatch lines lie in their cell, on x + y = anchor + k·spacing, and reach its edges.
    #[test]
    fn hatch_lines_fill_the_cell() {
        let cell = Rect {
            x0: 10.0,
            y0: 20.0,
            x1: 40.0,
            y1: 35.0,
        };
        let lines = hatch_lines(cell, 3.0, 9.0);
        // c over [30, 75] ∩ {3 + 9k} is 30, 39, ..., 75; the two corners (30, 75) give no line
        assert_eq!(lines.len(), 4);
        for [p, q] in &lines {
            for r in [p, q] {
                assert!(cell.contains(*r), "{r:?}");
            }
            let c = p[0] + p[1];
            assert!((q[0] + q[1] - c).abs() < 1e-9);
            assert!(((c - 3.0) / 9.0 - ((c - 3.0) / 9.0).round()).abs() < 1e-9);
            let on_edge = |r: &[f64; 2]| {
                [
                    r[0] - cell.x0,
                    cell.x1 - r[0],
                    r[1] - cell.y0,
                    cell.y1 - r[1],
                ]
                .iter()
                .any(|d| d.abs() < 1e-9)
            };
            assert!(on_edge(p) && on_edge(q));
        }
        assert!(hatch_lines(cell, 0.0, 0.0).is_empty());
    }

    #[test]
    fn sequential_heat_map_uses_viridis_without_a_zero_contour() {
        let x = [0.0, 1.0, 2.0];
        let y = [0.0, 1.0];
        let values = [-2.0, -1.0, 0.0, 1.0, 2.0, f64::NAN];
        let field = HeatmapField {
            x: &x,
            y: &y,
            values: &values,
            title: "k",
            x_label: "a",
            y_label: "b",
            colour_label: "k",
        };
        let size = SIZE;
        let mut buffer = vec![0u8; 3 * (size.0 * size.1) as usize];
        {
            let root = BitMapBackend::with_buffer(&mut buffer, size).into_drawing_area();
            ensure_font().unwrap();
            draw_heatmap(&root, &field, &[], true, ColourScale::Sequential).unwrap();
            root.present().unwrap();
        }
        let has = |c: RGBColor| {
            buffer
                .chunks(3)
                .any(|p| p[0] == c.0 && p[1] == c.1 && p[2] == c.2)
        };
        // the smallest value is viridis' dark end, the largest its yellow end
        assert!(has(ViridisRGB::get_color(0.0)));
        assert!(has(ViridisRGB::get_color(1.0)));
        assert!(has(MISSING) && has(MISSING_HATCH));
        // the missing cell's neutral is far from every viridis colour
        let far = (0..=100).all(|k| {
            let c = ViridisRGB::get_color(f64::from(k) / 100.0);
            let d = |a: u8, b: u8| (f64::from(a) - f64::from(b)).abs();
            d(c.0, MISSING.0) + d(c.1, MISSING.1) + d(c.2, MISSING.2) > 150.0
        });
        assert!(far);
        // and none of the diverging map's ends, although the values have both signs
        assert!(!has(diverging(1.0)) && !has(diverging(-1.0)));
        let dir = std::env::temp_dir().join(format!("geoswim-seq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        heatmap_sequential(&field, &dir.join("k.svg")).unwrap();
        heatmap_sequential_with_paths(&field, &[], &dir.join("k.png")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
