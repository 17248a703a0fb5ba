//! Figures of swimmer bodies: the shape space illustrated with small backbones at grid points
//! (as the reference program's "illustrate shape space"), and the frames of a swimming
//! animation (backbone coloured by curvature, thesis §5.2.3, with its trajectory trace).
//!
//! Both colour the backbone with the diverging RdBu map (colour-blind safe), symmetric about
//! zero curvature, over a dark casing so that a straight (white) piece stays visible.

use geoswim_core::{Backbone, SwimFrame};

use super::*;

/// Width of the dark casing under backbones, and of the coloured line on it (pixels), in the
/// shape-space figure and in animation frames.
const SMALL_BODY_PX: (u32, u32) = (6, 4);
const BIG_BODY_PX: (u32, u32) = (10, 6);
/// Casing of backbones and the head marker.
const BODY_CASING: RGBColor = RGBColor(50, 50, 50);
/// Earlier bodies in animations (one per completed period).
const GHOST: RGBColor = RGBColor(205, 205, 205);
/// Extra room above the swimmers of an animation, as a fraction of their height, for the legend.
const LEGEND_ROOM: f64 = 0.3;
/// A small backbone spans this fraction of its grid cell.
const BODY_FILL: f64 = 0.85;

/// Backbones at the points of a rectangular shape grid, for [`shape_space`].
#[derive(Debug, Clone, Copy)]
pub struct ShapeSpaceField<'a> {
    /// Grid coordinates along the horizontal axis (`nx` values, strictly increasing).
    pub x: &'a [f64],
    /// Grid coordinates along the vertical axis (`ny` values, strictly increasing).
    pub y: &'a [f64],
    /// The body at each grid point in its base frame, tail to head; `nx * ny` backbones,
    /// index `i * ny + j` is at `(x[i], y[j])`.
    pub backbones: &'a [Backbone],
    /// Figure title.
    pub title: &'a str,
    /// Label of the horizontal axis.
    pub x_label: &'a str,
    /// Label of the vertical axis.
    pub y_label: &'a str,
    /// Label of the colour bar (the curvature).
    pub colour_label: &'a str,
}

/// Draws the shape space illustrated by small backbones to `path` (`.png` or `.svg`).
///
/// Each grid point gets a drawing of the body at that shape, centred on the point (the centre
/// of its bounding box), with both body axes at one common scale chosen so that the largest
/// body spans 0.85 of a grid cell; the base frame's x axis points to the right. The line is
/// coloured by the curvature κ(u) with the diverging map, symmetric about zero, explained by a
/// colour bar; a black dot marks the head end.
pub fn shape_space(field: &ShapeSpaceField, path: &Path) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot draw the shape-space illustration: {e:#}\nFile path: {}",
            path.display()
        )
    };
    check_grid(field.x, field.y, &[]).map_err(fail)?;
    let n = field.x.len() * field.y.len();
    if field.backbones.len() != n {
        return Err(fail(anyhow!(
            "{} backbones, but the {} x {} grid needs {n}",
            field.backbones.len(),
            field.x.len(),
            field.y.len()
        )));
    }
    render(
        path,
        |root| draw_shape_space(root, field, true),
        |root| draw_shape_space(root, field, false),
    )
}

/// Bounding box `[x0, y0, x1, y1]` of the finite points.
fn bounds(points: impl Iterator<Item = [f64; 2]>) -> Option<[f64; 4]> {
    points
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .fold(None, |acc, p| {
            Some(match acc {
                None => [p[0], p[1], p[0], p[1]],
                Some([a, b, c, d]) => [a.min(p[0]), b.min(p[1]), c.max(p[0]), d.max(p[1])],
            })
        })
}

/// The largest |κ| over the backbones, or `None` when every backbone is straight between
/// joints (rigid links: the curvature sits in the joints and there is nothing to colour).
fn curvature_limit<'a>(backbones: impl Iterator<Item = &'a Backbone>) -> Option<f64> {
    let limit = backbones
        .flat_map(|b| b.curvature.iter())
        .filter(|k| k.is_finite())
        .fold(0.0_f64, |m, k| m.max(k.abs()));
    (limit > 0.0).then_some(limit)
}

/// Colour of bodies without curvature to show (rigid links).
const PLAIN_BODY: RGBColor = RGBColor(0, 114, 178);

/// The colour bar of the curvature, or a note when there is no curvature to colour.
fn curvature_bar<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    limit: Option<f64>,
) -> Result<()> {
    match limit {
        Some(limit) => colour_bar(
            panel,
            "curvature κ (rad / body length)",
            (-limit, limit),
            |v| diverging(v / limit),
            &[0.0],
        ),
        None => {
            let (w, h) = panel.dim_in_pixel();
            for (k, line) in ["rigid links:", "curvature", "only in", "the joints"]
                .iter()
                .enumerate()
            {
                panel
                    .draw(&Text::new(
                        *line,
                        (
                            i32::try_from(w / 2).unwrap_or(0),
                            i32::try_from(h / 2).unwrap_or(0) + 22 * k as i32 - 33,
                        ),
                        font(TICK_PX).pos(Pos::new(HPos::Center, VPos::Center)),
                    ))
                    .map_err(drawing)?;
            }
            Ok(())
        }
    }
}

/// Draws one backbone given in pixels (`points[k]` with curvature `curvature[k]`): the dark
/// casing, then each segment in the colour of its mean curvature, then the head dot.
fn draw_body<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    points: &[[f64; 2]],
    curvature: &[f64],
    limit: Option<f64>,
    (casing_px, line_px): (u32, u32),
    segmentwise: bool,
) -> Result<()> {
    // Thin the polyline to steps of at least ~1.5 px, keeping the curvature of each kept point.
    let mut kept: Vec<((i32, i32), f64)> = Vec::with_capacity(points.len());
    let mut last: Option<[f64; 2]> = None;
    for (k, p) in points.iter().enumerate() {
        if !(p[0].is_finite() && p[1].is_finite()) {
            continue;
        }
        let far = last.is_none_or(|q| (p[0] - q[0]).hypot(p[1] - q[1]) >= 1.5);
        if far || k + 1 == points.len() {
            kept.push((round_px(*p), curvature.get(k).copied().unwrap_or(0.0)));
            last = Some(*p);
        }
    }
    if kept.len() < 2 {
        return Ok(());
    }
    let path: Vec<(i32, i32)> = kept.iter().map(|(p, _)| *p).collect();
    let Some(limit) = limit else {
        stroke(root, &path, PLAIN_BODY, line_px, segmentwise)?;
        let head = path[path.len() - 1];
        draw_glyph(root, Glyph::Circle, head, (casing_px / 2 + 1) as i32, BLACK)?;
        return Ok(());
    };
    stroke(root, &path, BODY_CASING, casing_px, segmentwise)?;
    for w in kept.windows(2) {
        let colour = diverging(0.5 * (w[0].1 + w[1].1) / limit);
        stroke(root, &[w[0].0, w[1].0], colour, line_px, segmentwise)?;
        if segmentwise && line_px > 2 {
            // round joints (the segments are drawn one by one)
            root.draw(&Circle::new(w[1].0, (line_px - 1) / 2, colour.filled()))
                .map_err(drawing)?;
        }
    }
    let head = path[path.len() - 1];
    draw_glyph(root, Glyph::Circle, head, (casing_px / 2 + 1) as i32, BLACK)?;
    Ok(())
}

/// The shape-space figure on any backend.
fn draw_shape_space<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    f: &ShapeSpaceField,
    segmentwise: bool,
) -> Result<()> {
    let (nx, ny) = (f.x.len(), f.y.len());
    let (x_edges, y_edges) = grid_edges(f.x, f.y);
    let x_range = (x_edges[0], x_edges[nx]);
    let y_range = (y_edges[0], y_edges[ny]);
    let body = titled_body(root, f.title)?;
    let (_, body_height) = body.dim_in_pixel();
    let (main, caption) = body.split_vertically(body_height.saturating_sub(CAPTION_PX));
    let (width, _) = main.dim_in_pixel();
    let (main, bar) = main.split_horizontally(width.saturating_sub(BAR_PANEL_PX));
    let chart = axes(&main, f.x_label, f.y_label, x_range, y_range, true)?;
    let map = PixelMap::new(&chart, x_range, y_range);
    let cell_px = [
        min_spacing(f.x).map(|h| h * map.scale[0].abs()),
        min_spacing(f.y).map(|h| h * map.scale[1].abs()),
    ]
    .into_iter()
    .flatten()
    .reduce(f64::min)
    .unwrap_or(map.rect.x1 - map.rect.x0);
    let boxes: Vec<Option<[f64; 4]>> = f
        .backbones
        .iter()
        .map(|b| bounds(b.points.iter().copied()))
        .collect();
    let extent = boxes
        .iter()
        .flatten()
        .map(|b| (b[2] - b[0]).max(b[3] - b[1]))
        .fold(0.0_f64, f64::max);
    let scale = if extent > 0.0 {
        BODY_FILL * cell_px / extent
    } else {
        0.0
    };
    let limit = curvature_limit(f.backbones.iter());
    for i in 0..nx {
        for j in 0..ny {
            let k = i * ny + j;
            let Some(bb) = boxes[k] else { continue };
            let centre = map.px([f.x[i], f.y[j]]);
            let mid = [0.5 * (bb[0] + bb[2]), 0.5 * (bb[1] + bb[3])];
            let pixels: Vec<[f64; 2]> = f.backbones[k]
                .points
                .iter()
                .map(|p| {
                    [
                        centre[0] + scale * (p[0] - mid[0]),
                        centre[1] - scale * (p[1] - mid[1]),
                    ]
                })
                .collect();
            draw_body(
                root,
                &pixels,
                &f.backbones[k].curvature,
                limit,
                SMALL_BODY_PX,
                segmentwise,
            )?;
        }
    }
    let (_, caption_height) = caption.dim_in_pixel();
    let x = (map.rect.x0.round() as i32).max(0);
    caption
        .draw(&Text::new(
            "body at each shape in its base frame (x to the right); black dot: head",
            (x, i32::try_from(caption_height / 2).unwrap_or(0)),
            font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    match limit {
        Some(limit) => colour_bar(
            &bar,
            f.colour_label,
            (-limit, limit),
            |v| diverging(v / limit),
            &[0.0],
        ),
        None => curvature_bar(&bar, None),
    }
}

/// One swimmer of an animation: its frames (world coordinates) and a label.
#[derive(Debug, Clone, PartialEq)]
pub struct SwimmerTrack {
    /// Legend text, e.g. the gait's name.
    pub label: String,
    /// The frames, all tracks of a scene having the same number.
    pub frames: Vec<SwimFrame>,
    /// The base frame's world position `(t, [x, y])` at times finer than the frames, for the
    /// trace (the frames' own poses are used when this is empty).
    pub trace: Vec<(f64, [f64; 2])>,
    /// Added to every world point of this swimmer (to run two swimmers in separate lanes).
    pub offset: [f64; 2],
    /// The body at each whole period t = 1, 2, … (grey once the animation reaches it),
    /// computed on its own because the frame times rarely fall on whole periods; when
    /// empty, the frames that do fall on whole periods are used.
    pub ghosts: Vec<SwimFrame>,
}

/// The swimmers of an animation and how the frames look, for [`swim_frame_rgb`] and
/// [`swim_frame_svg`].
#[derive(Debug, Clone, Copy)]
pub struct SwimScene<'a> {
    /// The swimmers (one, or two racing).
    pub swimmers: &'a [SwimmerTrack],
    /// Figure title.
    pub title: &'a str,
    /// Image size in pixels.
    pub size: (u32, u32),
}

impl SwimScene<'_> {
    fn n_frames(&self) -> usize {
        self.swimmers
            .iter()
            .map(|s| s.frames.len())
            .min()
            .unwrap_or(0)
    }

    fn shifted(s: &SwimmerTrack, p: [f64; 2]) -> [f64; 2] {
        [p[0] + s.offset[0], p[1] + s.offset[1]]
    }

    /// The data ranges that hold every frame of every swimmer.
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let all = || {
            self.swimmers.iter().flat_map(|s| {
                s.frames.iter().flat_map(move |f| {
                    f.backbone
                        .points
                        .iter()
                        .map(move |&p| Self::shifted(s, p))
                        .chain(std::iter::once(Self::shifted(s, [f.pose[0], f.pose[1]])))
                })
            })
        };
        (
            padded_range(all().map(|p| p[0])),
            padded_range(all().map(|p| p[1])),
        )
    }

    fn check(&self, k: usize) -> Result<()> {
        if self.swimmers.is_empty() {
            bail!("an animation needs at least one swimmer");
        }
        if self
            .swimmers
            .iter()
            .any(|s| s.frames.len() != self.n_frames())
        {
            bail!("the swimmers of an animation must have the same number of frames");
        }
        if k >= self.n_frames() {
            bail!(
                "frame {k} asked for, but there are {} frames",
                self.n_frames()
            );
        }
        Ok(())
    }
}

/// Frame `k` of `scene` as RGB bytes (row-major, 3 per pixel, `scene.size`).
///
/// Each swimmer's current backbone is drawn in world coordinates, coloured by curvature (see
/// [`shape_space`]) with a black dot at the head; the bodies at completed whole periods stay
/// as light grey ghosts; the trace of the base frame's origin so far is a line in the
/// swimmer's Okabe–Ito colour. Axes have equal scales and hold every frame, so the view does
/// not move; the time (in periods) is printed in the corner, the colour bar explains κ.
pub fn swim_frame_rgb(scene: &SwimScene, k: usize) -> Result<Vec<u8>> {
    scene.check(k)?;
    ensure_font()?;
    let (w, h) = scene.size;
    let mut buffer = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, scene.size).into_drawing_area();
        draw_swim_frame(&root, scene, k, true)?;
        root.present().map_err(drawing)?;
    }
    Ok(buffer)
}

/// Frame `k` of `scene` as an SVG file at `path` (written atomically).
pub fn swim_frame_svg(scene: &SwimScene, k: usize, path: &Path) -> Result<()> {
    scene.check(k)?;
    render_sized(
        path,
        scene.size,
        |root| draw_swim_frame(root, scene, k, true),
        |root| draw_swim_frame(root, scene, k, false),
    )
}

fn draw_swim_frame<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    scene: &SwimScene,
    k: usize,
    segmentwise: bool,
) -> Result<()> {
    let t = scene.swimmers[0].frames[k].t;
    let body = titled_body(root, &format!("{}   t = {t:.2} periods", scene.title))?;
    let (_, body_height) = body.dim_in_pixel();
    let (main, caption) = body.split_vertically(body_height.saturating_sub(CAPTION_PX));
    let (width, _) = main.dim_in_pixel();
    let (main, bar) = main.split_horizontally(width.saturating_sub(BAR_PANEL_PX));
    let (x_range, y_range) = scene.ranges();
    // room above the swimmers for the legend
    let y_range = (y_range.0, y_range.1 + LEGEND_ROOM * (y_range.1 - y_range.0));
    let (x_range, y_range) = equal_aspect(x_range, y_range, plotting_size(&main)?);
    let chart = axes(
        &main,
        "x (body lengths)",
        "y (body lengths)",
        x_range,
        y_range,
        true,
    )?;
    let map = PixelMap::new(&chart, x_range, y_range);
    let limit = curvature_limit(
        scene
            .swimmers
            .iter()
            .flat_map(|s| s.frames.iter().map(|f| &f.backbone)),
    );
    // The legend keeps one place in every frame: clear of all bodies and traces of all frames.
    let mut ink: Vec<[f64; 2]> = Vec::new();
    for s in scene.swimmers {
        for f in &s.frames {
            let px: Vec<[f64; 2]> = f
                .backbone
                .points
                .iter()
                .map(|&p| map.px(SwimScene::shifted(s, p)))
                .collect();
            densify(&visible_runs(&px, map.rect), &mut ink);
        }
        let trace: Vec<[f64; 2]> = s
            .trace
            .iter()
            .map(|(_, p)| map.px(SwimScene::shifted(s, *p)))
            .collect();
        densify(&visible_runs(&trace, map.rect), &mut ink);
    }
    // ghosts first, then traces, then the bodies on top
    for s in scene.swimmers {
        let now = s.frames[k].t;
        let ghosts: Vec<&SwimFrame> = if s.ghosts.is_empty() {
            s.frames[..k]
                .iter()
                .filter(|f| f.t > 0.5 && (f.t - f.t.round()).abs() < 1e-9)
                .collect()
        } else {
            s.ghosts
                .iter()
                .filter(|g| g.t > 0.5 && g.t <= now + 1e-9)
                .collect()
        };
        for f in ghosts {
            let px: Vec<(i32, i32)> = f
                .backbone
                .points
                .iter()
                .map(|&p| round_px(map.px(SwimScene::shifted(s, p))))
                .collect();
            stroke(root, &px, GHOST, SMALL_BODY_PX.1, segmentwise)?;
        }
    }
    for (n, s) in scene.swimmers.iter().enumerate() {
        let now = &s.frames[k];
        let mut trace: Vec<[f64; 2]> = if s.trace.is_empty() {
            s.frames[..k]
                .iter()
                .map(|f| [f.pose[0], f.pose[1]])
                .collect()
        } else {
            s.trace
                .iter()
                .take_while(|(t, _)| *t < now.t)
                .map(|(_, p)| *p)
                .collect()
        };
        trace.push([now.pose[0], now.pose[1]]);
        let trace: Vec<[f64; 2]> = trace
            .into_iter()
            .map(|p| map.px(SwimScene::shifted(s, p)))
            .collect();
        for run in &visible_runs(&trace, map.rect) {
            stroke(
                root,
                &int_path(run),
                trace_colour(n),
                LINE_PX + 1,
                segmentwise,
            )?;
        }
    }
    for (n, s) in scene.swimmers.iter().enumerate() {
        let f = &s.frames[k];
        let px: Vec<[f64; 2]> = f
            .backbone
            .points
            .iter()
            .map(|&p| map.px(SwimScene::shifted(s, p)))
            .collect();
        draw_body(
            root,
            &px,
            &f.backbone.curvature,
            limit,
            BIG_BODY_PX,
            segmentwise,
        )?;
        let origin = round_px(map.px(SwimScene::shifted(s, [f.pose[0], f.pose[1]])));
        draw_glyph(root, Glyph::Square, origin, 4, WHITE)?;
        draw_glyph(root, Glyph::Square, origin, 3, trace_colour(n))?;
    }
    let entries: Vec<LegendEntry> = scene
        .swimmers
        .iter()
        .enumerate()
        .map(|(n, s)| LegendEntry {
            label: s.label.clone(),
            colour: trace_colour(n),
            line_px: LINE_PX + 1,
            dashed: false,
            arrow: false,
            dots: false,
            glyph: Glyph::Square,
        })
        .collect();
    draw_legend(root, map.rect, &entries, &ink)?;
    let (_, caption_height) = caption.dim_in_pixel();
    caption
        .draw(&Text::new(
            "trace: base-frame origin (square) · black dot: head · grey: each whole period",
            (
                (map.rect.x0.round() as i32).max(0),
                i32::try_from(caption_height / 2).unwrap_or(0),
            ),
            font(TICK_PX).pos(Pos::new(HPos::Left, VPos::Center)),
        ))
        .map_err(drawing)?;
    curvature_bar(&bar, limit)
}

/// Trace colours: bluish green and orange (Okabe–Ito), clear of the blue–red body colours.
fn trace_colour(n: usize) -> RGBColor {
    [OKABE_ITO[3], OKABE_ITO[1], OKABE_ITO[6], OKABE_ITO[0]][n % 4]
}

/// Test support: the piecewise swimmer's frames at `times` on the circle of radius `r` about
/// `center`.
#[cfg(test)]
#[allow(clippy::unwrap_used)]
pub(crate) fn circle_frames(center: [f64; 2], r: f64, times: &[f64]) -> Vec<SwimFrame> {
    let s = geoswim_core::System::preset("piecewise").unwrap();
    let settings = geoswim_core::SimulationSettings::default();
    geoswim_core::swim_frames(&s, &geoswim_core::Gait::circle(center, r), times, &settings).unwrap()
}

/// Test support: `frames` as the one track "circle" of a scene (no trace, offset or ghosts).
#[cfg(test)]
pub(crate) fn circle_track(frames: Vec<SwimFrame>) -> [SwimmerTrack; 1] {
    [SwimmerTrack {
        label: "circle".into(),
        frames,
        trace: Vec::new(),
        offset: [0.0, 0.0],
        ghosts: Vec::new(),
    }]
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn body(alpha: [f64; 2]) -> Backbone {
        let s = geoswim_core::System::preset("piecewise").unwrap();
        geoswim_core::body_backbone(&s, &alpha).unwrap()
    }

    #[test]
    fn shape_space_writes_png_and_svg_and_refuses_a_wrong_count() {
        let dir = std::env::temp_dir().join(format!("geoswim-shape-space-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let x = [-2.0, 0.0, 2.0];
        let y = [-2.0, 0.0, 2.0];
        let bodies: Vec<Backbone> = x
            .iter()
            .flat_map(|&a| y.iter().map(move |&b| body([a, b])))
            .collect();
        let field = ShapeSpaceField {
            x: &x,
            y: &y,
            backbones: &bodies,
            title: "t",
            x_label: "a",
            y_label: "b",
            colour_label: "k",
        };
        shape_space(&field, &dir.join("s.png")).unwrap();
        shape_space(&field, &dir.join("s.svg")).unwrap();
        let svg = std::fs::read_to_string(dir.join("s.svg")).unwrap();
        assert!(svg.contains("<polyline") || svg.contains("<path"));
        let short = ShapeSpaceField {
            backbones: &bodies[..4],
            ..field
        };
        let e = shape_space(&short, &dir.join("bad.png")).unwrap_err();
        assert!(format!("{e:#}").contains("backbones"), "{e:#}");
        assert!(!dir.join("bad.png").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn frames_differ_and_bad_frame_numbers_are_errors() {
        let tracks = circle_track(circle_frames([0.0, 0.0], 2.0, &[0.0, 0.5, 1.0]));
        let scene = SwimScene {
            swimmers: &tracks,
            title: "swim",
            size: (400, 300),
        };
        let a = swim_frame_rgb(&scene, 0).unwrap();
        let b = swim_frame_rgb(&scene, 1).unwrap();
        assert_eq!(a.len(), 400 * 300 * 3);
        assert_ne!(a, b);
        // not blank: some pixels are far from white
        assert!(a.chunks(3).filter(|p| p.iter().all(|&c| c < 100)).count() > 100);
        assert!(swim_frame_rgb(&scene, 3).is_err());
    }
}
