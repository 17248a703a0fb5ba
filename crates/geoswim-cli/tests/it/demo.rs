//! `geoswim demo` (small configuration) and `geoswim animate` end to end: the files the index
//! links, the summary's findings, and animations that decode with the requested frames.
//! The full demo configuration is checked by crates/geoswim-py/tests/test_demo.py.
use crate::common;

use std::path::{Path, PathBuf};

use common::{args_with, geoswim, ok, write_file};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-demo-test", name, false)
}

/// The values of every `href="…"` and `src="…"` attribute of an HTML page.
fn links(html: &str) -> Vec<String> {
    let mut out = Vec::new();
    for attr in ["href=\"", "src=\""] {
        let mut rest = html;
        while let Some(i) = rest.find(attr) {
            rest = &rest[i + attr.len()..];
            if let Some(j) = rest.find('"') {
                out.push(rest[..j].replace("&amp;", "&"));
                rest = &rest[j..];
            }
        }
    }
    out
}

/// The frames of a GIF as RGBA buffers of the whole image, with the logical screen size.
/// Frames after the first may cover only the part that changed (disposal "keep",
/// transparent pixels showing the frame before), so they are composited as a viewer would.
fn gif_frames(path: &Path) -> ((u16, u16), Vec<Vec<u8>>) {
    let mut options = gif::DecodeOptions::new();
    options.set_color_output(gif::ColorOutput::RGBA);
    let file = std::fs::File::open(path).expect("the GIF exists");
    let mut decoder = options.read_info(file).expect("a GIF header");
    let size = (decoder.width(), decoder.height());
    let (w, h) = (usize::from(size.0), usize::from(size.1));
    let mut canvas = vec![0u8; 4 * w * h];
    let mut frames = Vec::new();
    while let Some(frame) = decoder.read_next_frame().expect("a decodable frame") {
        if frames.is_empty() {
            assert_eq!(
                (frame.width, frame.height),
                size,
                "the first frame is whole"
            );
        } else {
            assert_eq!(frame.dispose, gif::DisposalMethod::Keep);
        }
        let (fw, fl, ft) = (
            usize::from(frame.width),
            usize::from(frame.left),
            usize::from(frame.top),
        );
        assert!(
            fl + fw <= w && ft + usize::from(frame.height) <= h,
            "frame inside the image"
        );
        for (i, px) in frame.buffer.chunks_exact(4).enumerate() {
            if px[3] == 0 {
                continue;
            }
            let (x, y) = (fl + i % fw, ft + i / fw);
            canvas[4 * (y * w + x)..4 * (y * w + x) + 4].copy_from_slice(px);
        }
        assert!(
            canvas.chunks(4).all(|p| p[3] == 255),
            "every pixel is painted"
        );
        frames.push(canvas.clone());
    }
    (size, frames)
}

/// A CSV file as a header and rows of numbers.
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    let header = lines
        .next()
        .expect("a header")
        .split(',')
        .map(String::from)
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse::<f64>().expect("a number"))
                .collect()
        })
        .collect();
    (header, rows)
}

/// The before/after body velocities: every held-out log's CSV gives back the RMSEs of
/// diagnosis.json (per log, and pooled over the logs as `gap.before/after.rmse`), and its
/// figure decodes.
fn check_velocity_figures(dir: &Path) {
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("diagnosis.json")).expect("diagnosis.json"))
            .expect("JSON");
    let logs = report["gap"]["per_log"].as_array().expect("gap.per_log");
    assert_eq!(logs.len(), 3, "one entry per held-out log");
    let mut pooled = [[0.0f64; 3]; 2];
    let mut frames = 0usize;
    for (i, log) in logs.iter().enumerate() {
        let stem = format!("velocity_{}", i + 1);
        let (header, rows) = read_csv(&dir.join(format!("{stem}.csv")));
        let col = |name: &str| header.iter().position(|h| h == name).expect(name);
        assert_eq!(Some(rows.len() as u64), log["frames"].as_u64());
        for (k, which) in ["nominal", "after"].iter().enumerate() {
            let key = if *which == "nominal" {
                "before"
            } else {
                "after"
            };
            for (c, comp) in ["vx", "vy", "omega"].iter().enumerate() {
                let (m, p) = (
                    col(&format!("{comp}_measured")),
                    col(&format!("{comp}_{which}")),
                );
                let sse: f64 = rows.iter().map(|r| (r[m] - r[p]).powi(2)).sum();
                let rmse = (sse / rows.len() as f64).sqrt();
                let want = log[key]["rmse"][c].as_f64().expect("rmse");
                assert!(
                    (rmse - want).abs() < 1e-9,
                    "{stem} {key} {comp}: {rmse} vs {want}"
                );
                pooled[k][c] += sse;
            }
        }
        frames += rows.len();
        let png = std::fs::read(dir.join(format!("{stem}.png"))).expect("velocity PNG");
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().expect("a PNG header");
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).expect("PNG data");
        assert!(info.width >= 800 && info.height >= 900, "{stem}: {info:?}");
        let dark = buf.chunks(3).filter(|p| p.iter().all(|&v| v < 60)).count();
        assert!(dark > 2000, "{stem}: only {dark} dark pixels");
    }
    for (k, key) in ["before", "after"].iter().enumerate() {
        for c in 0..3 {
            let rmse = (pooled[k][c] / frames as f64).sqrt();
            let want = report["gap"][key]["rmse"][c].as_f64().expect("rmse");
            assert!(
                (rmse - want).abs() < 1e-9,
                "pooled {key}[{c}]: {rmse} vs {want}"
            );
        }
    }
    // the verdict's model predicts the held-out logs far better than the nominal one
    let after = report["gap"]["after"]["rmse"][0].as_f64().expect("rmse");
    let before = report["gap"]["before"]["rmse"][0].as_f64().expect("rmse");
    assert!(after < 0.5 * before, "v_x RMSE {before} -> {after}");
}

/// Not blank: a good share of dark (drawn) pixels and a spread of values.
fn assert_not_blank(rgba: &[u8]) {
    let dark = rgba
        .chunks(4)
        .filter(|p| p[0] < 110 && p[1] < 110 && p[2] < 110)
        .count();
    assert!(dark > 500, "only {dark} dark pixels");
    let mean = rgba.iter().map(|&v| f64::from(v)).sum::<f64>() / rgba.len() as f64;
    let var = rgba
        .iter()
        .map(|&v| (f64::from(v) - mean).powi(2))
        .sum::<f64>()
        / rgba.len() as f64;
    assert!(var.sqrt() > 10.0, "pixel spread {}", var.sqrt());
}

fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{}", path.display());
    assert!(bytes.len() > 5_000, "{} is tiny", path.display());
}

#[test]
fn quick_demo_runs_the_whole_story() {
    let dir = temp_dir("quick");
    let out = dir.to_string_lossy().to_string();
    let o = geoswim(&args_with("demo --out {} --grid 7 --quick --json", &[&out]));
    ok(&o);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("found the withheld elongation"), "{stderr}");
    assert!(stderr.contains("index.html"), "prints where to look");
    let summary: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("demo.json")).expect("demo.json"))
            .expect("JSON");
    assert_eq!(summary, saved, "--json prints demo.json");
    // the findings
    let d = &summary["diagnosis"];
    assert_eq!(d["effect"], "elongation", "{d}");
    let b = d["b"].as_f64().expect("b");
    assert!((b - 0.05).abs() < 0.3 * 0.05, "b = {b}");
    assert_eq!(d["found_withheld"], true);
    let e = summary["optimal_gait"]["efficiency"]
        .as_f64()
        .expect("efficiency");
    assert!(e != 0.0 && e.is_finite(), "efficiency {e}");
    // one sign everywhere: `efficiency` is the signed efficiency along x, `travel` its direction
    assert_eq!(summary["optimal_gait"]["efficiency_x"].as_f64(), Some(e));
    let travel = if e < 0.0 { "-x" } else { "+x" };
    assert_eq!(summary["optimal_gait"]["travel"], travel);
    // every link of the index exists, relative to the folder
    let index = std::fs::read_to_string(dir.join("index.html")).expect("index.html");
    let files: Vec<String> = links(&index)
        .into_iter()
        .filter(|l| !l.starts_with('#'))
        .collect();
    assert!(files.len() > 40, "{} links", files.len());
    for l in &files {
        assert!(
            !l.starts_with('/') && !l.contains("://"),
            "not relative: {l}"
        );
        assert!(dir.join(l).is_file(), "index.html links a missing file {l}");
    }
    for kind in ["npz", "csv", "json", "mcap", "toml", "gif", "html"] {
        assert!(
            files.iter().any(|l| l.ends_with(&format!(".{kind}"))),
            "no .{kind} linked"
        );
    }
    // the old layout still holds (README, cli.rs)
    for p in ["purcell", "serpenoid", "piecewise"] {
        for kind in ["connection", "ccf"] {
            for row in ["x", "y", "theta"] {
                let rel = format!("{p}/{kind}_{row}.png");
                assert!(files.contains(&rel), "index links {rel}");
            }
        }
    }
    for png in files.iter().filter(|l| l.ends_with(".png")) {
        check_png(&dir.join(png));
    }
    assert!(
        files.iter().any(|l| l.starts_with("diagnosis/velocity_")),
        "the index shows the before/after body velocities"
    );
    check_velocity_figures(&dir.join("diagnosis"));
    let report = std::fs::read_to_string(dir.join("diagnosis/report.html")).expect("report");
    assert!(report.contains("id=\"velocity_1\"") && report.contains("id=\"before-after\""));
    for gif in ["optimal/swim.gif", "optimal/race.gif"] {
        let (_, frames) = gif_frames(&dir.join(gif));
        assert_eq!(frames.len(), 5, "{gif}: the quick demo draws 5 frames");
        assert_ne!(frames[0], frames[4], "{gif}: the swimmer moves");
        assert_not_blank(&frames[2]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn animate_writes_the_requested_frames_and_races_two_gaits() {
    let dir = temp_dir("animate");
    let gait_file = write_file(
        &dir,
        "circle.toml",
        "version = 1\n[gait]\ntype = \"circle\"\ncenter = [0.0, 0.0]\nradius = 1.5\n",
    );
    let gif = dir.join("race.gif");
    let svg = dir.join("svg");
    let o = geoswim(&args_with(
        "animate --system piecewise --gait ellipse --axes 2.5,1.5 --tilt 45 \
         --race {} --periods 2 --frames 7 --size 480,360 --svg-frames {} --out {} \
         --json",
        &[
            &gait_file.to_string_lossy(),
            &svg.to_string_lossy(),
            &gif.to_string_lossy(),
        ],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["frames"], 7);
    assert_eq!(v["swimmers"].as_array().map(Vec::len), Some(2));
    let (size, frames) = gif_frames(&gif);
    assert_eq!(size, (480, 360));
    assert_eq!(frames.len(), 7);
    for w in frames.windows(2) {
        assert_ne!(w[0], w[1], "consecutive frames differ");
    }
    for f in &frames {
        assert_not_blank(f);
    }
    let svgs = std::fs::read_dir(&svg).expect("svg dir").count();
    assert_eq!(svgs, 7);
    let first = std::fs::read_to_string(svg.join("frame_0000.svg")).expect("svg");
    assert!(first.starts_with("<svg") && first.contains("t = 0.00 periods"));
    // the frames' data: 2 swimmers × 7 frames × the backbone points, plus a header
    let csv = std::fs::read_to_string(dir.join("race.csv")).expect("csv");
    let rows = csv.lines().count() - 1;
    assert!(rows > 2 * 7 * 50 && rows.is_multiple_of(14), "{rows} rows");
    // bad requests: clear errors, exit code 1
    for (args, needle) in [
        (vec!["--out", "x.png"], "GIF"),
        (vec!["--frames", "1", "--out", "x.gif"], "--frames"),
        (vec!["--periods", "0", "--out", "x.gif"], "--periods"),
    ] {
        let mut all = vec![
            "animate",
            "--system",
            "piecewise",
            "--gait",
            "circle",
            "--radius",
            "1",
        ];
        all.extend(args);
        let o = geoswim(&all);
        assert_eq!(o.status.code(), Some(1));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(needle), "{err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
