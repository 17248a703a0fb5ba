//! What `geoswim diagnose --out DIR` and Python's `Diagnosis.write_report(dir)` write
//! (docs/interfaces.md §7): `diagnosis.json`, `report.html` (self-contained) and its figures
//! as PNG and SVG, the body velocities behind the before/after figures (`velocity_N.csv`),
//! the separating gaits, the corrected system and, after a re-plan, both gaits.

use std::path::Path;

use anyhow::{Context, Result};
use geoswim_datadriven::diagnose::replan::Replan;
use geoswim_datadriven::diagnose::{Diagnosis, DiagnosisReport, HeldOutVelocity};

use crate::atomic::write_atomic;
use crate::plot;

/// Writes everything of `diagnosis` (and of `replanned`, the re-planned gaits, if any) into
/// `out`, creating it; every file atomically.
pub fn write_diagnosis(
    diagnosis: &Diagnosis,
    replanned: Option<&Replan>,
    out: &Path,
) -> Result<()> {
    let report = &diagnosis.report;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    // The gaits that would separate the verdict from the effects that mimic it.
    for x in &diagnosis.separating {
        write_atomic(
            &out.join(format!("separating_gait_{}.toml", x.rival.label())),
            crate::gait_file::gait_toml(&x.gait)?.as_bytes(),
        )?;
    }
    if let Some(r) = replanned {
        for (name, gait) in [
            ("gait_nominal_optimal.toml", &r.nominal_optimal.gait),
            ("gait_corrected_optimal.toml", &r.corrected_optimal.gait),
        ] {
            write_atomic(
                &out.join(name),
                crate::gait_file::gait_toml(gait)?.as_bytes(),
            )?;
        }
        draw_replan(r, out)?;
    }
    // Close the loop: the nominal model with the fitted effect, usable as `--system FILE`.
    if let Some(spec) = &diagnosis.corrected {
        write_atomic(
            &out.join("corrected_system.toml"),
            spec.to_toml().as_bytes(),
        )?;
    }
    write_atomic(
        &out.join("diagnosis.json"),
        serde_json::to_string_pretty(&report.to_json())?.as_bytes(),
    )?;
    let mut figures = draw(report, out)?;
    figures.extend(draw_velocities(report, &diagnosis.held_out, out)?);
    let html = crate::report::diagnosis_html(report, out, &figures)?;
    write_atomic(&out.join("report.html"), html.as_bytes())?;
    Ok(())
}

/// `replan_gaits.{png,svg}`: the nominal-optimal and the corrected-optimal gait in shape space.
fn draw_replan(r: &Replan, dir: &Path) -> Result<()> {
    let curve = |g: &geoswim_core::Gait| plot::gait_points(g, 200);
    let plot = plot::LinePlot {
        series: vec![
            plot::Series {
                points: curve(&r.nominal_optimal.gait),
                label: "planned on the nominal model".into(),
                markers: false,
            },
            plot::Series {
                points: curve(&r.corrected_optimal.gait),
                label: "re-planned on the corrected model".into(),
                markers: false,
            },
        ],
        title: format!(
            "Gaits of maximum {} along {}",
            r.settings.objective.name(),
            r.settings.direction.name()
        ),
        x_label: "α₁ (rad / body length)".into(),
        y_label: "α₂ (rad / body length)".into(),
        equal_aspect: true,
    };
    for ext in ["png", "svg"] {
        plot::line_plot(&plot, &dir.join(format!("replan_gaits.{ext}")))?;
    }
    Ok(())
}

/// The file name of a fold's name (a log's path, possibly with " (first half)" after it).
pub fn short_name(name: &str) -> String {
    Path::new(name)
        .file_name()
        .map_or_else(|| name.to_string(), |f| f.to_string_lossy().into_owned())
}

/// Columns of `velocity_N.csv`.
pub const VELOCITY_COLUMNS: [&str; 11] = [
    "t",
    "phase",
    "vx_measured",
    "vy_measured",
    "omega_measured",
    "vx_nominal",
    "vy_nominal",
    "omega_nominal",
    "vx_after",
    "vy_after",
    "omega_after",
];

/// The body velocities of each held-out fold as `velocity_N.csv` (columns
/// [`VELOCITY_COLUMNS`], v in body lengths per second, ω in rad/s) and the before/after
/// figure `velocity_N.png`/`.svg` drawn from the same numbers: v_x, v_y and ω against time,
/// measured, predicted by the nominal model, and predicted by the verdict's model fitted
/// without that log. Returns the figures' stems and captions.
fn draw_velocities(
    report: &DiagnosisReport,
    held_out: &[HeldOutVelocity],
    dir: &Path,
) -> Result<Vec<(String, String)>> {
    let after_label = match report.effect.as_str() {
        "none" | "unknown" => "nominal model (no effect found)".to_string(),
        e => format!("with {e}"),
    };
    let mut out = Vec::new();
    for (i, v) in held_out.iter().enumerate() {
        let stem = format!("velocity_{}", i + 1);
        let mut csv = csv::Writer::from_writer(Vec::new());
        csv.write_record(VELOCITY_COLUMNS)?;
        for k in 0..v.t.len() {
            let row = [v.t[k], v.phase[k]]
                .into_iter()
                .chain(v.measured[k])
                .chain(v.nominal[k])
                .chain(v.after[k]);
            csv.write_record(row.map(|x| format!("{x:.17e}")))?;
        }
        write_atomic(
            &dir.join(format!("{stem}.csv")),
            &csv.into_inner()
                .context("cannot finish the body-velocity table")?,
        )?;
        let rms = |pred: &[[f64; 3]], c: usize| {
            let n = v.t.len().max(1) as f64;
            (v.measured
                .iter()
                .zip(pred)
                .map(|(m, p)| (m[c] - p[c]).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        };
        let name = short_name(&v.name);
        let panels: Vec<plot::LinePlot> = [
            ("v_x", "v_x (body lengths / s)"),
            ("v_y", "v_y (body lengths / s)"),
            ("ω", "ω (rad / s)"),
        ]
        .iter()
        .enumerate()
        .map(|(c, (sym, axis))| {
            let series = |label: &str, xi: &[[f64; 3]]| plot::Series {
                points: v.t.iter().zip(xi).map(|(t, x)| [*t, x[c]]).collect(),
                label: label.to_string(),
                markers: false,
            };
            plot::LinePlot {
                series: vec![
                    series("measured", &v.measured),
                    series("nominal model", &v.nominal),
                    series(&after_label, &v.after),
                ],
                title: format!(
                    "held-out {name}: {sym}, RMSE {} → {}",
                    short_number(rms(&v.nominal, c)),
                    short_number(rms(&v.after, c))
                ),
                x_label: "t (s)".into(),
                y_label: (*axis).into(),
                equal_aspect: false,
            }
        })
        .collect();
        for ext in ["png", "svg"] {
            plot::stacked_line_plots(&panels, &dir.join(format!("{stem}.{ext}")))?;
        }
        out.push((
            stem,
            format!(
                "Body velocity of the held-out log {name}: measured, predicted by the nominal \
                 model (before) and by the model {after_label} fitted without this log (after); \
                 the panel titles give the RMSE before → after"
            ),
        ));
    }
    Ok(out)
}

/// Three significant digits, plain or in scientific notation for very small or large values.
fn short_number(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e4) {
        format!("{v:.2e}")
    } else {
        let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
        format!("{v:.digits$}")
    }
}

/// A coordinate plane of the where-maps: its shape variables (from 1), the figure stems'
/// suffix, and whether the map is a projection over further shape variables (m > 2).
struct Plane {
    pair: [usize; 2],
    suffix: String,
    projected: bool,
}

/// `where_connection{suffix}` and `where_ccf{suffix}` of one plane (`x`·`y` values each).
#[allow(clippy::too_many_arguments)]
fn draw_where_plane(
    plane: &Plane,
    a1: &[f64],
    a2: &[f64],
    connection_gap: &[f64],
    ccf_gap: &[f64],
    sym: &str,
    out_unit: &str,
    dir: &Path,
) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    if a1.len() < 2 || a2.len() < 2 {
        return Ok(out);
    }
    let [i, j] = plane.pair;
    let (xi, xj) = (crate::report::subscript(i), crate::report::subscript(j));
    let over = if plane.projected {
        format!(", projected onto (α{xi}, α{xj})")
    } else {
        String::new()
    };
    let x_label = format!("α{xi} (rad / body length)");
    let y_label = format!("α{xj} (rad / body length)");
    for (key, values, stem, title, label) in [
        (
            "connection_gap",
            connection_gap,
            format!("where_connection{}", plane.suffix),
            format!("|A_emp − A_nominal|, {sym} row{over} (hatched: not identifiable)"),
            format!("|ΔA| ({out_unit} / (rad / body length))"),
        ),
        (
            "ccf_gap",
            ccf_gap,
            format!("where_ccf{}", plane.suffix),
            if plane.projected {
                format!(
                    "DA{xi}{xj}_emp − DA{xi}{xj}_nominal, {sym}{over} (hatched: not identifiable)"
                )
            } else {
                format!("DA_emp − DA_nominal, {sym} (hatched: not identifiable)")
            },
            format!("ΔDA ({out_unit} / (rad / body length)²)"),
        ),
    ] {
        if values.len() != a1.len() * a2.len() {
            continue;
        }
        let heat = plot::HeatmapField {
            x: a1,
            y: a2,
            values,
            title: &title,
            x_label: &x_label,
            y_label: &y_label,
            colour_label: &label,
        };
        for ext in ["png", "svg"] {
            let file = dir.join(format!("{stem}.{ext}"));
            if key == "connection_gap" {
                // a distance: no sign, so a sequential map
                plot::heatmap_sequential(&heat, &file)?;
            } else {
                plot::heatmap(&heat, &file)?;
            }
        }
        let mut caption = if key == "connection_gap" {
            format!(
                "{title}. Each cell compares the connection fitted to the robot's data with \
                 the nominal model's; bright cells are the shapes where the model is most \
                 wrong, hatched cells had too few independent samples to tell"
            )
        } else {
            format!(
                "{title}. The difference of the constraint curvatures: where loops of the \
                 robot gain more (red) or less (blue) net motion than the model predicts"
            )
        };
        if plane.projected {
            caption.push_str(if key == "connection_gap" {
                "; each cell shows the largest significant gap over the other shape variables"
            } else {
                "; each cell shows the supported node of largest |difference| over the other \
                 shape variables"
            });
        }
        out.push((stem, caption));
    }
    Ok(out)
}

/// The report's figures, each as PNG and SVG; returns their stems.
fn draw(report: &DiagnosisReport, dir: &Path) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    let w = &report.where_;
    let sym = match w.component {
        "theta" => "θ",
        other => other,
    }
    .to_string();
    // the row's output unit: the body moves in body lengths along x, y and in rad about θ
    let out_unit = if sym == "θ" { "rad" } else { "body lengths" };
    // m > 2: the (α₁, α₂) map and one panel pair per further coordinate plane, projected
    let projected = !w.projections.is_empty();
    for (k, (pair, x, y, conn, ccf)) in std::iter::once((
        [1, 2],
        &w.map.alpha1,
        &w.map.alpha2,
        &w.map.connection_gap,
        &w.map.ccf_gap,
    ))
    .chain(w.projections.iter().skip(1).map(|p| {
        (
            p.pair,
            &p.alpha_i,
            &p.alpha_j,
            &p.connection_gap,
            &p.ccf_gap,
        )
    }))
    .enumerate()
    {
        let plane = Plane {
            pair,
            suffix: if k == 0 {
                String::new()
            } else {
                format!("_{}_{}", pair[0], pair[1])
            },
            projected,
        };
        out.extend(draw_where_plane(
            &plane, x, y, conn, ccf, &sym, out_unit, dir,
        )?);
    }
    let bins = &w.phase_bins;
    if !bins.is_empty() {
        let n = bins.len() as f64;
        let lp = plot::LinePlot {
            series: vec![plot::Series {
                points: bins
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, v)| [(i as f64 + 0.5) / n, *v])
                    .collect(),
                label: format!("mean residual ξ_{sym} (nominal)"),
                markers: true,
            }],
            title: format!("residual of the nominal model by gait phase, component {sym}"),
            x_label: "gait phase (cycles)".into(),
            y_label: format!(
                "ξ_{sym} residual ({})",
                if sym == "θ" {
                    "rad / s"
                } else {
                    "body lengths / s"
                }
            ),
            equal_aspect: false,
        };
        for ext in ["png", "svg"] {
            plot::line_plot(&lp, &dir.join(format!("where_phase.{ext}")))?;
        }
        out.push((
            "where_phase".into(),
            format!(
                "{}. The nominal model's error averaged in 32 bins of the gait phase: a smooth \
                 curve well above the noise means a systematic, shape-dependent error",
                lp.title
            ),
        ));
    }
    {
        for (i, t) in report.trajectories.iter().enumerate().take(3) {
            let lp = plot::LinePlot {
                series: vec![
                    plot::Series {
                        points: t.measured.clone(),
                        label: "measured".into(),
                        markers: false,
                    },
                    plot::Series {
                        points: t.nominal.clone(),
                        label: "nominal model".into(),
                        markers: false,
                    },
                    plot::Series {
                        points: t.after.clone(),
                        label: format!("with {}", report.effect),
                        markers: false,
                    },
                ],
                title: format!("held-out trajectory: {}", short_name(&t.name)),
                x_label: "x (body lengths)".into(),
                y_label: "y (body lengths)".into(),
                equal_aspect: true,
            };
            let stem = format!("trajectory_{}", i + 1);
            for ext in ["png", "svg"] {
                plot::line_plot(&lp, &dir.join(format!("{stem}.{ext}")))?;
            }
            out.push((
                stem,
                format!(
                    "{}: the base frame's path integrated from the measured body velocity, from \
                     the nominal model's prediction and from the model with the verdict",
                    lp.title
                ),
            ));
        }
    }
    Ok(out)
}
