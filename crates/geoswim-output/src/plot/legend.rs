//! Legends: the Okabe–Ito palette, entry labels and legend boxes placed away from the ink.

use super::*;

/// The `k`-th colour of the Okabe–Ito palette, cycling.
pub(super) fn palette(k: usize) -> RGBColor {
    OKABE_ITO[k % OKABE_ITO.len()]
}

/// The legend text of item `k`: its label, or `"<kind> <k + 1>"` if that is empty.
pub(super) fn entry_label(label: &str, kind: &str, k: usize) -> String {
    if label.is_empty() {
        format!("{kind} {}", k + 1)
    } else {
        label.to_string()
    }
}

/// One line of a legend: a sample of the line (if `line_px > 0`) with its decorations, and
/// the label.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LegendEntry {
    pub(super) label: String,
    pub(super) colour: RGBColor,
    pub(super) line_px: u32,
    /// Whether the line is dashed.
    pub(super) dashed: bool,
    /// An arrowhead in the middle of the sample.
    pub(super) arrow: bool,
    /// Point markers along the sample.
    pub(super) dots: bool,
    /// A marker at the start of the sample (or in its middle if there is no line).
    pub(super) glyph: Glyph,
}

/// Legend box geometry (pixels): padding, row height, line sample length, gap before the
/// label, and the inset of the box from the plotting area's edges.
pub(super) const LEGEND_PAD: i32 = 10;
pub(super) const LEGEND_ROW: i32 = 26;
pub(super) const LEGEND_SAMPLE: i32 = 46;
pub(super) const LEGEND_GAP: i32 = 10;
pub(super) const LEGEND_INSET: f64 = 10.0;

/// The size (width, height) in pixels of the legend box [`draw_legend`] draws for `entries`.
pub(super) fn legend_size<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    entries: &[LegendEntry],
) -> Result<(f64, f64)> {
    let style = font(TICK_PX);
    let mut text_width = 0;
    for entry in entries {
        let (w, _) = root
            .estimate_text_size(&entry.label, &style)
            .map_err(drawing)?;
        text_width = text_width.max(i32::try_from(w).unwrap_or(i32::MAX / 4));
    }
    Ok((
        f64::from(2 * LEGEND_PAD + LEGEND_SAMPLE + LEGEND_GAP + text_width),
        f64::from(LEGEND_PAD + LEGEND_ROW * entries.len() as i32),
    ))
}

/// Draws a legend box inside `rect` (pixels), in the corner that covers the fewest `ink`
/// points (upper right, upper left, lower right, lower left on ties).
pub(super) fn draw_legend<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    rect: Rect,
    entries: &[LegendEntry],
    ink: &[[f64; 2]],
) -> Result<()> {
    const PAD: i32 = LEGEND_PAD;
    const ROW: i32 = LEGEND_ROW;
    const SAMPLE: i32 = LEGEND_SAMPLE;
    const GAP: i32 = LEGEND_GAP;
    const INSET: f64 = LEGEND_INSET;
    if entries.is_empty() {
        return Ok(());
    }
    let style = font(TICK_PX);
    let (width, height) = legend_size(root, entries)?;
    let corners = [
        (rect.x1 - INSET - width, rect.y0 + INSET),
        (rect.x0 + INSET, rect.y0 + INSET),
        (rect.x1 - INSET - width, rect.y1 - INSET - height),
        (rect.x0 + INSET, rect.y1 - INSET - height),
    ];
    let covered = |&(x, y): &(f64, f64)| {
        let margin = 4.0;
        let area = Rect {
            x0: x - margin,
            y0: y - margin,
            x1: x + width + margin,
            y1: y + height + margin,
        };
        ink.iter().filter(|&&p| area.contains(p)).count()
    };
    let mut best = corners[0];
    let mut best_count = covered(&best);
    for corner in &corners[1..] {
        let count = covered(corner);
        if count < best_count {
            (best, best_count) = (*corner, count);
        }
    }
    let (left, top) = (best.0.round() as i32, best.1.round() as i32);
    let (right, bottom) = (left + width.round() as i32, top + height.round() as i32);
    root.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        WHITE.mix(0.88).filled(),
    ))
    .map_err(drawing)?;
    root.draw(&Rectangle::new(
        [(left, top), (right, bottom)],
        RGBColor(130, 130, 130).stroke_width(1),
    ))
    .map_err(drawing)?;
    for (k, entry) in entries.iter().enumerate() {
        let y = top + PAD / 2 + ROW * k as i32 + ROW / 2;
        let (x0, x1) = (left + PAD, left + PAD + SAMPLE);
        let middle = (x0 + x1) / 2;
        if entry.line_px > 0 {
            let line = [(x0, y), (x1, y)];
            let pieces = if entry.dashed {
                dashes(&line, CONTOUR_DASH)
            } else {
                vec![line.to_vec()]
            };
            for piece in pieces {
                stroke(root, &piece, entry.colour, entry.line_px, true)?;
            }
        }
        if entry.dots {
            for x in [x0 + 6, middle, x1 - 6] {
                draw_glyph(root, Glyph::Circle, (x, y), POINT_PX, entry.colour)?;
            }
        }
        if entry.arrow {
            let centre = [f64::from(middle + 4), f64::from(y)];
            let head = arrowhead(centre, [1.0, 0.0], 0.8);
            root.draw(&Polygon::new(head, entry.colour.filled()))
                .map_err(drawing)?;
        }
        let glyph_x = if entry.line_px > 0 { x0 + 4 } else { middle };
        draw_glyph(root, entry.glyph, (glyph_x, y), START_PX - 1, entry.colour)?;
        root.draw(&Text::new(
            entry.label.as_str(),
            (x1 + GAP, y),
            style.pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    }
    Ok(())
}
