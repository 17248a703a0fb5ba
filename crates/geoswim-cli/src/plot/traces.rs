//! Line plots stacked in panels over a common horizontal quantity (e.g. x(t), y(t), θ(t) of a
//! trajectory, whose units differ).

use super::*;

/// Height of one panel of [`stacked_line_plots`], pixels.
const PANEL_PX: u32 = 330;
/// At most this many panels.
const MAX_PANELS: usize = 6;

/// Draws `plots` one under the other to `path` (`.png` or `.svg`, 900 px wide, 330 px per
/// panel, at most 6 panels); each panel is a [`line_plot`] with its own title, axes, labels
/// and legend.
pub fn stacked_line_plots(plots: &[LinePlot], path: &Path) -> Result<()> {
    if plots.is_empty() || plots.len() > MAX_PANELS {
        bail!(
            "cannot draw stacked line plots: {} panels (1 to {MAX_PANELS} are possible)\nFile path: {}",
            plots.len(),
            path.display()
        );
    }
    let size = (SIZE.0, PANEL_PX * plots.len() as u32);
    render_sized(
        path,
        size,
        |root| draw_stacked(root, plots, true),
        |root| draw_stacked(root, plots, false),
    )
}

fn draw_stacked<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plots: &[LinePlot],
    segmentwise: bool,
) -> Result<()> {
    root.fill(&WHITE).map_err(drawing)?;
    for (area, plot) in root.split_evenly((plots.len(), 1)).iter().zip(plots) {
        draw_line_plot_in(root, area, plot, segmentwise)?;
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
        assert!(has(MISSING));
        // and none of the diverging map's ends, although the values have both signs
        assert!(!has(diverging(1.0)) && !has(diverging(-1.0)));
        let dir = std::env::temp_dir().join(format!("geoswim-seq-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        heatmap_sequential(&field, &dir.join("k.svg")).unwrap();
        heatmap_sequential_with_paths(&field, &[], &dir.join("k.png")).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
