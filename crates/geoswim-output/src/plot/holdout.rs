//! Figures of a held-out prediction (thesis fig 4.14; [`HoldoutPrediction`]): body velocity and
//! pose against time, predicted against measured with ±2σ intervals, and the trajectory in the
//! plane. A frame without a prediction is a NaN point, which breaks the line: a gap in the
//! support is a gap in the figure, never a straight line across it.

use std::path::Path;

use anyhow::Result;
use geoswim_datadriven::empirical::HoldoutPrediction;

use super::{LinePlot, Series, line_plot};

const ROWS: [&str; 3] = ["x", "y", "theta"];
const SYMBOLS: [&str; 3] = ["x", "y", "θ"];

fn series(
    time: &[f64],
    values: &[[f64; 3]],
    c: usize,
    shift: f64,
    sd: Option<&[[f64; 3]]>,
) -> Vec<[f64; 2]> {
    time.iter()
        .zip(values)
        .enumerate()
        .map(|(k, (&t, v))| {
            let s = sd.map_or(0.0, |s| s[k][c]);
            [t, v[c] + shift * s]
        })
        .collect()
}

fn with_interval(
    time: &[f64],
    measured: &[[f64; 3]],
    predicted: &[[f64; 3]],
    sd: &[[f64; 3]],
    c: usize,
    what: &str,
) -> Vec<Series> {
    vec![
        Series {
            points: series(time, measured, c, 0.0, None),
            label: "measured".into(),
            markers: false,
        },
        Series {
            points: series(time, predicted, c, 0.0, None),
            label: format!("predicted {what} (gaps: no prediction)"),
            markers: false,
        },
        Series {
            points: series(time, predicted, c, -2.0, Some(sd)),
            label: "prediction − 2σ".into(),
            markers: false,
        },
        Series {
            points: series(time, predicted, c, 2.0, Some(sd)),
            label: "prediction + 2σ".into(),
            markers: false,
        },
    ]
}

/// Writes `holdout_velocity_{x,y,theta}.png`, `holdout_pose_{x,y,theta}.png` and
/// `holdout_trajectory.png` (with extension `ext`, `png` or `svg`) into `dir`; returns the
/// file names.
pub fn holdout_figures(p: &HoldoutPrediction, dir: &Path, ext: &str) -> Result<Vec<String>> {
    let s = &p.summary;
    let mut files = Vec::new();
    for (c, row) in ROWS.iter().enumerate() {
        let unit = if c < 2 { "body lengths / s" } else { "rad / s" };
        let lp = LinePlot {
            series: with_interval(
                &p.time,
                &p.measured_velocity,
                &p.predicted_velocity,
                &p.velocity_sd,
                c,
                "−A(α) α̇",
            ),
            title: format!(
                "held-out body velocity ξ_{}: RMSE {:.3e} ({:.1} % of RMS)",
                SYMBOLS[c],
                s.rmse[c],
                100.0 * s.rmse_relative[c]
            ),
            x_label: "t (s)".into(),
            y_label: format!("ξ_{} ({unit})", SYMBOLS[c]),
            equal_aspect: false,
        };
        let name = format!("holdout_velocity_{row}.{ext}");
        line_plot(&lp, &dir.join(&name))?;
        files.push(name);
        let unit = if c < 2 { "body lengths" } else { "rad" };
        let lp = LinePlot {
            series: with_interval(
                &p.time,
                &p.measured_pose,
                &p.predicted_pose,
                &p.pose_sd,
                c,
                "pose",
            ),
            title: format!(
                "held-out pose {}: RMS error {:.3e}, {:.0} % within ±2σ",
                SYMBOLS[c],
                s.trajectory_rmse[c],
                100.0 * s.trajectory_coverage_2sigma[c]
            ),
            x_label: "t (s)".into(),
            y_label: format!("{} ({unit}, world frame)", SYMBOLS[c]),
            equal_aspect: false,
        };
        let name = format!("holdout_pose_{row}.{ext}");
        line_plot(&lp, &dir.join(&name))?;
        files.push(name);
    }
    let plane = |v: &[[f64; 3]]| v.iter().map(|g| [g[0], g[1]]).collect::<Vec<_>>();
    let lp = LinePlot {
        series: vec![
            Series {
                points: plane(&p.measured_pose),
                label: "measured".into(),
                markers: false,
            },
            Series {
                points: plane(&p.predicted_pose),
                label: format!(
                    "predicted from the measured start of each of {} runs",
                    s.runs
                ),
                markers: false,
            },
        ],
        title: format!(
            "held-out trajectory: {} of {} frames predicted",
            s.frames_predicted, s.frames
        ),
        x_label: "x (body lengths)".into(),
        y_label: "y (body lengths)".into(),
        equal_aspect: true,
    };
    let name = format!("holdout_trajectory.{ext}");
    line_plot(&lp, &dir.join(&name))?;
    files.push(name);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;
    use geoswim_datadriven::empirical::{HoldoutSettings, HoldoutSummary};

    /// Polylines of an SVG as pixel points.
    fn polylines(svg: &str) -> Vec<Vec<(f64, f64)>> {
        svg.split("<polyline")
            .skip(1)
            .filter_map(|el| {
                let start = el.find("points=\"")? + 8;
                let end = start + el[start..].find('"')?;
                Some(
                    el[start..end]
                        .split_whitespace()
                        .filter_map(|xy| {
                            let (x, y) = xy.split_once(',')?;
                            Some((x.parse().ok()?, y.parse().ok()?))
                        })
                        .collect(),
                )
            })
            .collect()
    }

    #[test]
    fn a_gap_without_prediction_is_not_bridged_by_a_line() {
        // 4 s at 10 Hz; no prediction in [1.5, 2.5) s.
        let n = 40;
        let time: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
        let nan = [f64::NAN; 3];
        let pose: Vec<[f64; 3]> = time.iter().map(|&t| [t, 0.2 * t, 0.1 * t]).collect();
        let gap = |k: usize| (15..25).contains(&k);
        let pred: Vec<[f64; 3]> = (0..n)
            .map(|k| {
                if gap(k) {
                    nan
                } else {
                    [pose[k][0] + 0.01, pose[k][1], pose[k][2]]
                }
            })
            .collect();
        let sd: Vec<[f64; 3]> = (0..n)
            .map(|k| if gap(k) { nan } else { [0.02; 3] })
            .collect();
        let p = HoldoutPrediction {
            time: time.clone(),
            measured_velocity: vec![[1.0, 0.2, 0.1]; n],
            predicted_velocity: pred
                .iter()
                .map(|v| if v[0].is_nan() { nan } else { [1.0, 0.2, 0.1] })
                .collect(),
            velocity_sd: sd.clone(),
            measured_pose: pose,
            predicted_pose: pred,
            pose_sd: sd,
            run: (0..n)
                .map(|k| {
                    if gap(k) {
                        -1
                    } else if k < 15 {
                        0
                    } else {
                        1
                    }
                })
                .collect(),
            summary: HoldoutSummary {
                frames: n,
                frames_predicted: 30,
                runs: 2,
                rmse: [0.0; 3],
                rmse_relative: [0.0; 3],
                interval_coverage_2sigma: [1.0; 3],
                trajectory_rmse: [0.01; 3],
                trajectory_max_error: [0.01; 3],
                trajectory_coverage_2sigma: [1.0; 3],
                trajectory_interval: "monte-carlo".into(),
                measured_travel: [4.0, 4.0, 0.4],
            },
            settings: HoldoutSettings::default(),
        };
        let dir = std::env::temp_dir().join(format!("geoswim-holdout-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let files = holdout_figures(&p, &dir, "svg").expect("figures");
        assert_eq!(files.len(), 7);
        let svg = std::fs::read_to_string(dir.join("holdout_pose_x.svg")).expect("svg");
        let lines = polylines(&svg);
        assert!(!lines.is_empty());
        // The plot spans 4 s over several hundred pixels: one frame step is a few pixels, the
        // 1 s gap about a quarter of the width. No drawn segment may be longer than 3 steps.
        let xs: Vec<f64> = lines.iter().flatten().map(|p| p.0).collect();
        let width = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - xs.iter().cloned().fold(f64::INFINITY, f64::min);
        let step = width / 40.0;
        for l in &lines {
            // Axes, ticks and frames are horizontal or vertical; the data are diagonal.
            for w in l
                .windows(2)
                .filter(|w| w[1].0 != w[0].0 && w[1].1 != w[0].1)
            {
                assert!(
                    (w[1].0 - w[0].0).abs() < 3.0 * step,
                    "a segment {:?} → {:?} bridges the gap",
                    w[0],
                    w[1]
                );
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }
}
