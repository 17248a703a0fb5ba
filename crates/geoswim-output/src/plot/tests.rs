//! Unit tests of the chart primitives.

use super::ellipses::*;
use super::*;
use std::path::PathBuf;

fn scratch_dir(tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "geoswim-plot-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}

/// Checks the PNG signature, the IHDR image size and that the file is not trivially small.
fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert_eq!((width, height), SIZE);
    assert!(bytes.len() > 10_000, "PNG only {} bytes", bytes.len());
    assert_eq!(&bytes[bytes.len() - 8..bytes.len() - 4], b"IEND");
}

fn check_svg(path: &Path, shape: &str) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.starts_with("<svg"), "{}", &text[..text.len().min(80)]);
    assert!(text.trim_end().ends_with("</svg>"));
    assert!(text.contains("<text"));
    assert!(text.contains(shape), "no {shape} in SVG");
}

fn no_leftovers(dir: &Path, expected: usize) {
    let names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), expected, "{names:?}");
    assert!(names.iter().all(|n| !n.starts_with('.')), "{names:?}");
}

#[test]
fn quiver_png_and_svg() {
    let x = linspace(-2.0, 2.0, 9);
    let y = linspace(-1.5, 1.5, 7);
    let (mut u, mut v) = (Vec::new(), Vec::new());
    for &xi in &x {
        for &yj in &y {
            u.push(-yj);
            v.push(xi);
        }
    }
    u[3] = f64::NAN; // skipped
    v[10] = f64::INFINITY; // skipped
    let field = QuiverField {
        x: &x,
        y: &y,
        u: &u,
        v: &v,
        title: "Rotation field",
        x_label: "x",
        y_label: "y",
        colour_label: "|v|",
    };
    let dir = scratch_dir("quiver");
    quiver(&field, &dir.join("q.png")).unwrap();
    quiver(&field, &dir.join("q.svg")).unwrap();
    check_png(&dir.join("q.png"));
    check_svg(&dir.join("q.svg"), "<polygon");
    no_leftovers(&dir, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn heatmap_png_and_svg() {
    let x = linspace(-1.0, 1.0, 12);
    let y = linspace(0.0, 2.0, 10);
    let mut values = Vec::new();
    for &xi in &x {
        for &yj in &y {
            values.push(xi * xi + (yj - 1.0).powi(2) - 0.5);
        }
    }
    values[5] = f64::NAN;
    let field = HeatmapField {
        x: &x,
        y: &y,
        values: &values,
        title: "Curvature",
        x_label: "x",
        y_label: "y",
        colour_label: "value",
    };
    let dir = scratch_dir("heatmap");
    heatmap(&field, &dir.join("h.png")).unwrap();
    heatmap(&field, &dir.join("h.svg")).unwrap();
    check_png(&dir.join("h.png"));
    check_svg(&dir.join("h.svg"), "<rect");
    let svg = std::fs::read_to_string(dir.join("h.svg")).unwrap();
    assert!(svg.contains("<polyline") || svg.contains("<path"));
    no_leftovers(&dir, 2);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn contour_levels_are_nice_multiples_inside_the_range() {
    assert_eq!(
        contour_levels(-0.0027, 0.0009, true)
            .iter()
            .map(|v| (v * 1e4).round() as i64)
            .collect::<Vec<_>>(),
        vec![-25, -20, -15, -10, -5, 5]
    );
    assert_eq!(
        contour_levels(0.0, 8.0, false),
        vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    );
    // span/8 = 0.125: step 0.2
    assert_eq!(contour_levels(1.0, 2.0, false).len(), 4);
    assert!(contour_levels(1.0, 1.0, false).is_empty());
    assert!(contour_levels(f64::NAN, 1.0, false).is_empty());
}

#[test]
fn heat_maps_label_their_contour_levels() {
    let x = linspace(-1.0, 1.0, 41);
    let y = linspace(-1.0, 1.0, 41);
    let mut values = Vec::new();
    for &xi in &x {
        for &yj in &y {
            values.push(10.0 * (xi + 0.2 * yj));
        }
    }
    let field = HeatmapField {
        x: &x,
        y: &y,
        values: &values,
        title: "ramp",
        x_label: "x",
        y_label: "y",
        colour_label: "value",
    };
    let dir = scratch_dir("levels");
    heatmap(&field, &dir.join("l.svg")).unwrap();
    heatmap_sequential(&field, &dir.join("s.svg")).unwrap();
    heatmap(&field, &dir.join("l.png")).unwrap();
    check_png(&dir.join("l.png"));
    // range ±12: step 5 (the smallest nice step ≥ 24/8); the long levels ±5 are
    // labelled on the map as well as on the colour bar
    // (the SVG backend writes each text on a line of its own)
    let count = |svg: &str, text: &str| svg.lines().filter(|l| l.trim() == text).count();
    let svg = std::fs::read_to_string(dir.join("l.svg")).unwrap();
    for label in ["-5", "5"] {
        assert!(count(&svg, label) >= 2, "no contour label {label}");
    }
    let svg = std::fs::read_to_string(dir.join("s.svg")).unwrap();
    for label in ["-5", "5"] {
        assert!(
            count(&svg, label) >= 2,
            "sequential map: no contour label {label}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn degenerate_inputs_do_not_panic() {
    let dir = scratch_dir("degenerate");
    let one = [0.0];
    let zero = [0.0];
    let nan = [f64::NAN];
    for (u, v) in [(&zero, &zero), (&nan, &nan)] {
        let field = QuiverField {
            x: &one,
            y: &one,
            u,
            v,
            title: "",
            x_label: "",
            y_label: "",
            colour_label: "",
        };
        quiver(&field, &dir.join("single.png")).unwrap();
    }
    let x = [0.0, 1.0];
    let all_nan = [f64::NAN; 4];
    let zeros = [0.0; 4];
    for values in [&all_nan, &zeros] {
        let field = HeatmapField {
            x: &x,
            y: &x,
            values,
            title: "t",
            x_label: "x",
            y_label: "y",
            colour_label: "c",
        };
        heatmap(&field, &dir.join("flat.svg")).unwrap();
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_inputs_are_errors_naming_the_path() {
    let dir = scratch_dir("bad");
    let x = [0.0, 1.0];
    let field = QuiverField {
        x: &x,
        y: &x,
        u: &[1.0; 3],
        v: &[1.0; 4],
        title: "",
        x_label: "",
        y_label: "",
        colour_label: "",
    };
    let path = dir.join("bad.png");
    let msg = format!("{:#}", quiver(&field, &path).unwrap_err());
    assert!(msg.contains("'u' has 3 values"), "{msg}");
    assert!(
        msg.ends_with(&format!("File path: {}", path.display())),
        "{msg}"
    );

    let field = HeatmapField {
        x: &[1.0, 0.0],
        y: &x,
        values: &[0.0; 4],
        title: "",
        x_label: "",
        y_label: "",
        colour_label: "",
    };
    let msg = format!("{:#}", heatmap(&field, &path).unwrap_err());
    assert!(msg.contains("strictly increasing"), "{msg}");

    let field = HeatmapField { x: &x, ..field };
    let jpg = dir.join("bad.jpg");
    let msg = format!("{:#}", heatmap(&field, &jpg).unwrap_err());
    assert!(msg.contains("unsupported image format"), "{msg}");
    assert!(
        msg.ends_with(&format!("File path: {}", jpg.display())),
        "{msg}"
    );
    no_leftovers(&dir, 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn diverging_map_is_centred() {
    assert_eq!(diverging(0.0), RGBColor(247, 247, 247));
    assert_eq!(diverging(-1.0), RGBColor(5, 48, 97));
    assert_eq!(diverging(1.0), RGBColor(103, 0, 31));
    assert_eq!(diverging(5.0), diverging(1.0));
    assert_eq!(diverging(f64::NAN), diverging(0.0));
}

#[test]
fn zero_contour_of_a_plane_is_a_line() {
    // f = x - 0.25 on [0, 1]^2: the contour is the vertical line x = 0.25.
    let g = linspace(0.0, 1.0, 5);
    let segments = zero_contour(&g, &g, |i, _| g[i] - 0.25);
    assert_eq!(segments.len(), 4);
    for [a, b] in segments {
        assert!((a.0 - 0.25).abs() < 1e-12 && (b.0 - 0.25).abs() < 1e-12);
    }
    // Saddle f = x * y on [-1, 1]^2 (one square): two segments, no panic.
    let s = [-1.0, 1.0];
    assert_eq!(zero_contour(&s, &s, |i, j| s[i] * s[j] + 0.1).len(), 2);
}

#[test]
fn tick_labels_are_tidy() {
    let unit = (0.0, 1.0);
    assert_eq!(tick_label(0.30000000000000004, unit), "0.3");
    assert_eq!(tick_label(-0.0, unit), "0");
    assert_eq!(tick_label(1e-17, (-1.0, 1.0)), "0");
    assert_eq!(tick_label(1e-22, (-1e-6, 1e-6)), "0");
    assert_eq!(tick_label(2.0, (0.0, 4.0)), "2");
    assert_eq!(tick_label(0.25, (0.0, 2.0)), "0.25");
    assert_eq!(tick_label(150.0, (0.0, 400.0)), "150");
    assert_eq!(tick_label(2e-7, (0.0, 1.4e-6)), "2e-7");
    assert_eq!(tick_label(1.2e-6, (0.0, 1.4e-6)), "1.2e-6");
    assert_eq!(tick_label(2.5e5, (0.0, 1e6)), "2.5e5");
    assert_eq!(tick_label(1.00002, (1.0, 1.00005)), "1.00002");
}

/// Three curves over a heat map: a labelled closed loop, a closed figure eight and an
/// open unlabelled curve with a gap that leaves the grid.
fn sample_curves() -> Vec<Curve> {
    let loop_points = (0..80)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 80.0;
            [0.5 * t.cos(), 1.0 + 0.5 * t.sin()]
        })
        .collect();
    let eight = (0..120)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / 120.0;
            [0.8 * t.sin(), 1.0 + 0.4 * (2.0 * t).sin()]
        })
        .collect();
    let mut open: Vec<[f64; 2]> = (0..40)
        .map(|k| {
            let t = k as f64 / 39.0;
            [-0.9 + 3.0 * t, 0.2 + 0.5 * t]
        })
        .collect();
    open[10] = [f64::NAN, 0.0];
    vec![
        Curve {
            points: loop_points,
            label: "circle gait".to_string(),
            closed: true,
        },
        Curve {
            points: eight,
            label: String::new(),
            closed: true,
        },
        Curve {
            points: open,
            label: String::new(),
            closed: false,
        },
    ]
}

fn sample_heatmap_values(x: &[f64], y: &[f64]) -> Vec<f64> {
    x.iter()
        .flat_map(|&xi| y.iter().map(move |&yj| xi * xi + (yj - 1.0).powi(2) - 0.5))
        .collect()
}

#[test]
fn heatmap_with_paths_png_and_svg() {
    let x = linspace(-1.0, 1.0, 21);
    let y = linspace(0.0, 2.0, 19);
    let values = sample_heatmap_values(&x, &y);
    let field = HeatmapField {
        x: &x,
        y: &y,
        values: &values,
        title: "Curvature with gaits",
        x_label: "α₁",
        y_label: "α₂",
        colour_label: "curvature",
    };
    let curves = sample_curves();
    let dir = scratch_dir("paths");
    heatmap_with_paths(&field, &curves, &dir.join("p.png")).unwrap();
    heatmap_with_paths(&field, &curves, &dir.join("p.svg")).unwrap();
    check_png(&dir.join("p.png"));
    check_svg(&dir.join("p.svg"), "<polyline");
    let svg = std::fs::read_to_string(dir.join("p.svg")).unwrap();
    for label in ["circle gait", "path 2", "path 3", "zero contour"] {
        assert!(svg.contains(label), "no legend entry {label}");
    }
    assert!(svg.contains("<polygon"), "no arrowheads");
    assert!(svg.contains("<circle"), "no start markers");
    assert!(svg.contains("#E69F00"), "second curve not Okabe-Ito orange");

    // One unlabelled curve: no legend. No curves: the plain heat map.
    heatmap_with_paths(&field, &curves[1..2], &dir.join("one.svg")).unwrap();
    let svg = std::fs::read_to_string(dir.join("one.svg")).unwrap();
    assert!(!svg.contains("path 1") && !svg.contains("zero contour"));
    heatmap_with_paths(&field, &[], &dir.join("none.svg")).unwrap();
    heatmap(&field, &dir.join("plain.svg")).unwrap();
    assert_eq!(
        std::fs::read(dir.join("none.svg")).unwrap(),
        std::fs::read(dir.join("plain.svg")).unwrap()
    );
    no_leftovers(&dir, 5);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn sample_line_plot(equal_aspect: bool) -> LinePlot {
    let swim = |drift: f64, r: f64, n: usize| -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let t = 0.1 * k as f64;
                [
                    drift * t + r * (3.0 * t).sin(),
                    0.3 * t + r * (3.0 * t).cos(),
                ]
            })
            .collect()
    };
    let mut gap = swim(0.5, 0.2, 60);
    gap[30] = [f64::NAN, 1.0];
    gap[31] = [2.0, f64::INFINITY];
    LinePlot {
        series: vec![
            Series {
                points: swim(1.0, 0.1, 100),
                label: "circle gait".to_string(),
                markers: false,
            },
            Series {
                points: gap,
                label: String::new(),
                markers: true,
            },
            Series {
                points: vec![[1.0, 1.0]],
                label: "one point".to_string(),
                markers: false,
            },
        ],
        title: "Swimmer trajectory".to_string(),
        x_label: "x (body lengths)".to_string(),
        y_label: "y (body lengths)".to_string(),
        equal_aspect,
    }
}

#[test]
fn line_plot_png_and_svg() {
    let dir = scratch_dir("lines");
    for equal_aspect in [false, true] {
        let plot = sample_line_plot(equal_aspect);
        let stem = if equal_aspect { "equal" } else { "free" };
        line_plot(&plot, &dir.join(format!("{stem}.png"))).unwrap();
        line_plot(&plot, &dir.join(format!("{stem}.svg"))).unwrap();
        check_png(&dir.join(format!("{stem}.png")));
        check_svg(&dir.join(format!("{stem}.svg")), "<polyline");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        for label in ["circle gait", "series 2", "one point", "start", "end"] {
            assert!(svg.contains(label), "no legend entry {label}");
        }
        assert!(svg.contains("<circle") && svg.contains("<rect"));
    }
    // A single unlabelled series has no legend; empty and all-NaN plots still draw.
    let mut plot = sample_line_plot(false);
    plot.series.truncate(1);
    plot.series[0].label.clear();
    line_plot(&plot, &dir.join("single.svg")).unwrap();
    let svg = std::fs::read_to_string(dir.join("single.svg")).unwrap();
    assert!(!svg.contains("series 1") && !svg.contains(">start"));
    let empty = LinePlot::default();
    line_plot(&empty, &dir.join("empty.png")).unwrap();
    let nan = LinePlot {
        series: vec![Series {
            points: vec![[f64::NAN, 0.0]; 3],
            ..Series::default()
        }],
        equal_aspect: true,
        ..LinePlot::default()
    };
    line_plot(&nan, &dir.join("nan.png")).unwrap();
    no_leftovers(&dir, 7);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A metric on a 31 x 25 grid (thinned out to 11 x 13 ellipses) with two bad points.
fn sample_metric(x: &[f64], y: &[f64]) -> Vec<f64> {
    let mut metric: Vec<f64> = x
        .iter()
        .flat_map(|&a| {
            y.iter().flat_map(move |&b| {
                let off = 0.8 * (a + b).sin();
                [2.0 + b.cos(), off, off, 1.0 + 0.8 * a * a]
            })
        })
        .collect();
    let ny = y.len();
    metric[4 * (15 * ny + 12)] = f64::NAN; // drawn point, skipped
    metric[4 * (3 * ny + 3) + 3] = -1.0; // not drawn anyway
    metric
}

#[test]
fn metric_ellipses_png_and_svg() {
    let x = linspace(-1.5, 1.5, 31);
    let y = linspace(-1.5, 1.5, 25);
    let metric = sample_metric(&x, &y);
    let field = EllipseField {
        x: &x,
        y: &y,
        metric: &metric,
        title: "Metric",
        x_label: "α₁",
        y_label: "α₂",
    };
    let dir = scratch_dir("ellipses");
    metric_ellipses(&field, &dir.join("e.png")).unwrap();
    metric_ellipses(&field, &dir.join("e.svg")).unwrap();
    check_png(&dir.join("e.png"));
    check_svg(&dir.join("e.svg"), "<polygon");
    let svg = std::fs::read_to_string(dir.join("e.svg")).unwrap();
    assert!(svg.contains("scaled by"), "no caption");
    assert!(svg.contains("1 point with M not pos. definite"));
    // 11 x 13 drawn points, one skipped, two polygons each.
    assert_eq!(svg.matches("<polygon").count(), 2 * (11 * 13 - 1));

    // Degenerate grids: a single point, and no valid metric at all.
    let one = [0.0];
    let single = EllipseField {
        x: &one,
        y: &one,
        metric: &[1.0, 0.0, 0.0, 2.0],
        ..field
    };
    metric_ellipses(&single, &dir.join("single.png")).unwrap();
    let bad = [f64::NAN, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 1.0];
    let invalid = EllipseField {
        x: &[0.0, 1.0],
        y: &one,
        metric: &bad,
        ..field
    };
    metric_ellipses(&invalid, &dir.join("invalid.svg")).unwrap();
    let svg = std::fs::read_to_string(dir.join("invalid.svg")).unwrap();
    assert!(svg.contains("no grid point has"));
    no_leftovers(&dir, 4);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_inputs_of_the_new_figures_are_errors_naming_the_path() {
    let dir = scratch_dir("bad-new");
    let ends_with_path = |msg: &str, path: &Path| {
        assert!(
            msg.ends_with(&format!("File path: {}", path.display())),
            "{msg}"
        );
    };
    let x = [0.0, 1.0];
    let png = dir.join("bad.png");
    let jpg = dir.join("bad.jpg");

    let field = HeatmapField {
        x: &x,
        y: &x,
        values: &[0.0; 3],
        title: "",
        x_label: "",
        y_label: "",
        colour_label: "",
    };
    let curves = sample_curves();
    let msg = format!(
        "{:#}",
        heatmap_with_paths(&field, &curves, &png).unwrap_err()
    );
    assert!(msg.contains("'values' has 3 values"), "{msg}");
    ends_with_path(&msg, &png);
    let field = HeatmapField {
        values: &[0.0; 4],
        ..field
    };
    let msg = format!(
        "{:#}",
        heatmap_with_paths(&field, &curves, &jpg).unwrap_err()
    );
    assert!(msg.contains("unsupported image format"), "{msg}");
    ends_with_path(&msg, &jpg);

    let plot = sample_line_plot(true);
    let msg = format!("{:#}", line_plot(&plot, &jpg).unwrap_err());
    assert!(msg.contains("unsupported image format '.jpg'"), "{msg}");
    ends_with_path(&msg, &jpg);
    let no_ext = dir.join("plot");
    let msg = format!("{:#}", line_plot(&plot, &no_ext).unwrap_err());
    ends_with_path(&msg, &no_ext);

    let field = EllipseField {
        x: &x,
        y: &x,
        metric: &[1.0; 15],
        title: "",
        x_label: "",
        y_label: "",
    };
    let msg = format!("{:#}", metric_ellipses(&field, &png).unwrap_err());
    assert!(msg.contains("'metric' has 15 values"), "{msg}");
    assert!(msg.contains("needs 16"), "{msg}");
    ends_with_path(&msg, &png);
    let metric = [1.0, 0.0, 0.0, 1.0].repeat(4);
    let field = EllipseField {
        y: &[1.0, 1.0],
        metric: &metric,
        ..field
    };
    let msg = format!("{:#}", metric_ellipses(&field, &png).unwrap_err());
    assert!(msg.contains("y axis grid coordinates are not strictly increasing"));
    ends_with_path(&msg, &png);
    let field = EllipseField { y: &x, ..field };
    let msg = format!("{:#}", metric_ellipses(&field, &jpg).unwrap_err());
    assert!(msg.contains("unsupported image format"), "{msg}");
    ends_with_path(&msg, &jpg);
    no_leftovers(&dir, 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * (1.0 + a.abs().max(b.abs()))
}

#[test]
fn polylines_are_clipped_and_broken_at_gaps() {
    let rect = Rect {
        x0: 0.0,
        y0: 0.0,
        x1: 10.0,
        y1: 10.0,
    };
    // In, out through the right edge, back in, a gap, then a last piece.
    let points = [
        [1.0, 1.0],
        [5.0, 1.0],
        [15.0, 1.0],
        [15.0, 5.0],
        [5.0, 5.0],
        [f64::NAN, 5.0],
        [2.0, 8.0],
        [3.0, 8.0],
    ];
    let runs = visible_runs(&points, rect);
    assert_eq!(
        runs,
        vec![
            vec![[1.0, 1.0], [5.0, 1.0], [10.0, 1.0]],
            vec![[10.0, 5.0], [5.0, 5.0]],
            vec![[2.0, 8.0], [3.0, 8.0]],
        ]
    );
    assert_eq!(clip_segment([-5.0, 20.0], [20.0, 20.0], rect), None);
    let (t0, t1) = clip_segment([-5.0, 5.0], [15.0, 5.0], rect).unwrap();
    assert!(close(t0, 0.25) && close(t1, 0.75));
    assert!(visible_runs(&[[1.0, 1.0]], rect).is_empty());
    assert!(visible_runs(&[], rect).is_empty());
}

#[test]
fn arrow_position_along_runs() {
    // Two runs of length 10 and 30: one eighth of 40 is 5, halfway along the first.
    let runs = vec![vec![[0.0, 0.0], [10.0, 0.0]], vec![[0.0, 5.0], [0.0, 35.0]]];
    let (p, dir) = point_along(&runs, 0.125, 0.0).unwrap();
    assert_eq!((p, dir), ([5.0, 0.0], [1.0, 0.0]));
    let (p, dir) = point_along(&runs, 0.5, 0.0).unwrap();
    assert!(close(p[0], 0.0) && close(p[1], 15.0) && dir == [0.0, 1.0]);
    assert_eq!(point_along(&runs, 0.5, 100.0), None);
    assert_eq!(point_along(&[], 0.5, 0.0), None);
}

#[test]
fn contour_segments_chain_and_dash() {
    let segments = [
        [(10, 0), (20, 0)],
        [(0, 0), (10, 0)],
        [(20, 0), (20, 10)],
        [(50, 50), (60, 50)],
    ];
    let mut chains = chain_segments(&segments);
    chains.sort();
    assert_eq!(
        chains,
        vec![
            vec![(0, 0), (10, 0), (20, 0), (20, 10)],
            vec![(50, 50), (60, 50)],
        ]
    );
    // Dashes follow corners; gaps do too.
    let pieces = dashes(&[(0, 0), (5, 0), (5, 20), (9, 20)], (10.0, 6.0));
    assert_eq!(
        pieces,
        vec![
            vec![(0, 0), (5, 0), (5, 5)],
            vec![(5, 11), (5, 20), (6, 20)],
        ]
    );
}

#[test]
fn ranges_and_equal_aspect() {
    assert_eq!(
        padded_range([0.0, 10.0, f64::NAN].into_iter()),
        (-0.5, 10.5)
    );
    assert_eq!(padded_range([2.0, 2.0].into_iter()), (1.9, 2.1));
    assert_eq!(padded_range([0.0].into_iter()), (-1.0, 1.0));
    assert_eq!(padded_range(std::iter::empty()), (0.0, 1.0));
    // 200 x 100 pixels: x (0, 4) and y (0, 1) need 0.02 units per pixel on both axes.
    let (x, y) = equal_aspect((0.0, 4.0), (0.0, 1.0), (200, 100));
    assert_eq!(x, (0.0, 4.0));
    assert!(close(y.0, -0.5) && close(y.1, 1.5));
    let (x, y) = equal_aspect((0.0, 1.0), (0.0, 4.0), (200, 100));
    assert!(close(x.0, -3.5) && close(x.1, 4.5) && y == (0.0, 4.0));
}

#[test]
fn unit_ellipses_have_unit_cost() {
    // Asymmetric input: only the symmetric part [[3, 1], [1, 2]] matters.
    let m = [3.0, 0.5, 1.5, 2.0];
    let e = UnitEllipse::of(&m).unwrap();
    let cost = |d: [f64; 2]| 3.0 * d[0] * d[0] + 2.0 * d[0] * d[1] + 2.0 * d[1] * d[1];
    let outline = e.outline([0.0, 0.0], 1.0, 64);
    for &d in &outline {
        assert!(close(cost(d), 1.0), "cost {}", cost(d));
    }
    // The bounding box is sqrt(diag(M⁻¹)): det = 5, M⁻¹ = [[2, -1], [-1, 3]] / 5.
    let max_x = outline.iter().map(|d| d[0].abs()).fold(0.0, f64::max);
    let max_y = outline.iter().map(|d| d[1].abs()).fold(0.0, f64::max);
    assert!(close(e.half_extent[0], (2.0_f64 / 5.0).sqrt()));
    assert!(close(e.half_extent[1], (3.0_f64 / 5.0).sqrt()));
    assert!(max_x <= e.half_extent[0] + 1e-12 && max_x > 0.99 * e.half_extent[0]);
    assert!(max_y <= e.half_extent[1] + 1e-12 && max_y > 0.99 * e.half_extent[1]);
    // The long semi-axis belongs to the small eigenvalue.
    let len = |v: [f64; 2]| v[0].hypot(v[1]);
    let (l1, l2) = (2.5 + 1.25_f64.sqrt(), 2.5 - 1.25_f64.sqrt());
    assert!(close(len(e.axes[0]), 1.0 / l1.sqrt()));
    assert!(close(len(e.axes[1]), 1.0 / l2.sqrt()));
    // Diagonal and isotropic cases.
    let e = UnitEllipse::of(&[4.0, 0.0, 0.0, 1.0]).unwrap();
    assert!(close(e.half_extent[0], 0.5) && close(e.half_extent[1], 1.0));
    assert!(UnitEllipse::of(&[2.0, 0.0, 0.0, 2.0]).is_some());
    // Not positive definite, not finite, wrong size.
    for bad in [
        [1.0, 2.0, 2.0, 1.0],
        [-1.0, 0.0, 0.0, -1.0],
        [0.0, 0.0, 0.0, 1.0],
        [1.0, f64::NAN, 0.0, 1.0],
        [f64::INFINITY, 0.0, 0.0, 1.0],
    ] {
        assert_eq!(UnitEllipse::of(&bad), None, "{bad:?}");
    }
    assert_eq!(UnitEllipse::of(&[1.0, 0.0, 1.0]), None);
}

#[test]
fn ellipses_are_thinned_out_and_fit_their_cells() {
    assert_eq!(subsample(5, 15), vec![0, 1, 2, 3, 4]);
    let picks = subsample(31, 15);
    assert_eq!(picks, (0..=30).step_by(3).collect::<Vec<_>>());
    let picks = subsample(100, 15);
    assert!(picks.len() <= 15 && picks.len() >= 10, "{picks:?}");
    let strides: Vec<usize> = picks.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(strides.iter().all(|&s| s == strides[0]));
    // Centred: equal space left at both ends (up to one).
    let (head, tail) = (picks[0], 99 - picks[picks.len() - 1]);
    assert!(head.abs_diff(tail) <= 1, "{head} {tail}");
    assert_eq!(
        local_spacing(&[0.0, 1.0, 3.0, 4.0], &[0, 1, 2, 3], 9.0),
        vec![1.0, 1.0, 1.0, 1.0]
    );
    assert_eq!(local_spacing(&[0.0, 1.0, 3.0], &[1], 9.0), vec![9.0]);

    // Spacing 1 in x and 0.5 in y; the identity metric at the origin is the tallest
    // (half height 1), so the scale is 0.45 * 0.5 / 1.
    let x = [0.0, 1.0, 2.0];
    let y = [0.0, 0.5];
    let mut metric = Vec::new();
    for i in 0..3 {
        for j in 0..2 {
            let k = (i * 2 + j) as f64;
            metric.extend([1.0 + k, 0.0, 0.0, 1.0 + k]);
        }
    }
    metric[4] = f64::NAN;
    let field = EllipseField {
        x: &x,
        y: &y,
        metric: &metric,
        title: "",
        x_label: "",
        y_label: "",
    };
    let (ellipses, skipped, scale) = place_ellipses(&field, &[0, 1, 2], &[0, 1], (3.0, 1.0));
    assert_eq!((ellipses.len(), skipped), (5, 1));
    assert!(close(scale, 0.225), "{scale}");
    for (_, e) in &ellipses {
        assert!(scale * e.half_extent[1] <= 0.225 + 1e-12);
    }
}

#[test]
fn short_numbers() {
    assert_eq!(short_number(0.09713), "0.0971");
    assert_eq!(short_number(1.0), "1");
    assert_eq!(short_number(123.456), "123");
    assert_eq!(short_number(2.5e-7), "2.5e-7");
    assert_eq!(short_number(3.0e6), "3e6");
    assert_eq!(short_number(0.0), "0");
}
