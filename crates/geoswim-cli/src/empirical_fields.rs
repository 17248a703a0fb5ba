//! `connection`, `ccf`, `coords` and `animate` on a data-defined system (`--system
//! empirical.npz`, docs/empirical.md "The empirical connection as a system"): the smooth fit
//! inside its support, with its standard errors; outside, an error naming the shape and the
//! support.
//!
//! In body coordinates A, DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] and their standard errors come
//! from the spline ([`EmpiricalField::value`]); in optimal coordinates A_opt = Ad_{β⁻¹} A − J_β
//! and DA_opt are those of [`OptimalCoordinates::from_field`] on the same field (their standard
//! errors are not propagated). M is the cost metric of `--metric` (default the identity).

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::{
    Gait, OptimalCoordinates, ShapeField, SimulationSettings, SwimFrame, System, frame_times,
};
use geoswim_datadriven::empirical::EmpiricalField;
use nalgebra::{DVector, Matrix3xX};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::connection::{FigureOptions, HEAT_PNG, HEAT_SVG, arrow_indices};
use crate::npz::NpzWriter;
use crate::plot;

/// A, M, DA and (body coordinates) the standard errors of A and DA at one shape.
#[derive(Debug, Clone)]
pub struct FieldPoint {
    /// A (3 × 2) in the chosen coordinates.
    pub a: Matrix3xX<f64>,
    /// The cost metric M (2 × 2, row-major).
    pub metric: [f64; 4],
    /// DA in the chosen coordinates.
    pub ccf: [f64; 3],
    /// Standard errors of A and DA (body coordinates only).
    pub stderr: Option<([[f64; 2]; 3], [f64; 3])>,
}

/// The field at α: body coordinates when `coords` is None, else optimal coordinates.
pub fn field_point(
    field: &EmpiricalField,
    coords: Option<&OptimalCoordinates>,
    alpha: &[f64],
) -> geoswim_core::Result<FieldPoint> {
    field.check_shape(alpha)?;
    let m = field.metric(alpha)?;
    let metric = [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]];
    match coords {
        None => {
            let v = field.value([alpha[0], alpha[1]])?;
            let mut a = Matrix3xX::zeros(2);
            for i in 0..3 {
                for j in 0..2 {
                    a[(i, j)] = v.a[i][j];
                }
            }
            Ok(FieldPoint {
                a,
                metric,
                ccf: v.ccf,
                stderr: Some((v.a_stderr, v.ccf_stderr)),
            })
        }
        Some(oc) => {
            let d = oc.ccf(alpha)?;
            Ok(FieldPoint {
                a: oc.connection(alpha)?,
                metric,
                ccf: [d.x, d.y, d.z],
                stderr: None,
            })
        }
    }
}

fn rows(m: &Matrix3xX<f64>) -> Value {
    json!(
        (0..3)
            .map(|r| m.row(r).iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    )
}

/// The JSON of `connection --at` (docs/interfaces.md §2, §9) on an empirical field.
pub fn point_json(
    field: &EmpiricalField,
    coords: Option<&OptimalCoordinates>,
    alpha: &[f64],
    archive: &Path,
) -> Result<Value> {
    let p = field_point(field, coords, alpha)
        .with_context(|| format!("{}: at shape {alpha:?}", archive.display()))?;
    let (a_se, ccf_se) = match p.stderr {
        Some((a, c)) => (json!(a), json!(c)),
        None => (Value::Null, Value::Null),
    };
    Ok(json!({
        "system": field.field_name(),
        "archive": archive,
        "shape": alpha,
        "coords": if coords.is_some() { "optimal" } else { "body" },
        "base_frame": Value::Null,
        "convention": "xi = -A alpha_dot",
        "local_connection": rows(&p.a),
        "body_velocity_jacobian": rows(&(-&p.a)),
        "metric": [[p.metric[0], p.metric[1]], [p.metric[2], p.metric[3]]],
        "ccf": p.ccf,
        "local_connection_stderr": a_se,
        "ccf_stderr": ccf_se,
        "total_length": Value::Null,
        "kink": false,
        "support": field.describe_support(),
    }))
}

/// The grid's ranges: `range` on both axes, else the optimal coordinates' domain, else the
/// largest supported rectangle.
pub fn grid_ranges(
    field: &EmpiricalField,
    coords: Option<&OptimalCoordinates>,
    range: Option<(f64, f64)>,
    archive: &Path,
) -> Result<Vec<(f64, f64)>> {
    if let Some(r) = range {
        return Ok(vec![r, r]);
    }
    if let Some(oc) = coords {
        return Ok(oc.domain().to_vec());
    }
    match field.supported_rectangle() {
        Some(r) => Ok(r.to_vec()),
        None => bail!(
            "{}: the empirical connection has no supported region ({})",
            archive.display(),
            field.describe_support()
        ),
    }
}

/// Evaluates the N×N grid over `ranges` and writes `connection.npz` (the arrays of
/// docs/interfaces.md §2, and in body coordinates `A_stderr` N×N×3×2 and `ccf_stderr` N×N×3),
/// `connection.csv`, `connection.json` and the figures (quivers of −A, heat maps of DA and,
/// in body coordinates, of its standard error; metric ellipses). A node outside the support
/// is an error naming the shape and the support.
pub fn write_grid(
    field: &EmpiricalField,
    coords: Option<&OptimalCoordinates>,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
    figures: FigureOptions,
    archive: &Path,
) -> Result<Value> {
    let grid = geoswim_core::ShapeGrid::uniform_ranges(n, ranges)?;
    let (ax1, ax2) = (grid.axes()[0].clone(), grid.axes()[1].clone());
    let points: Vec<geoswim_core::Result<FieldPoint>> = (0..grid.len())
        .into_par_iter()
        .map(|p| field_point(field, coords, &grid.point(p)))
        .collect();
    let mut values = Vec::with_capacity(points.len());
    for (p, v) in points.into_iter().enumerate() {
        values.push(v.with_context(|| {
            format!(
                "{}: evaluating the {n}×{n} grid over {ranges:?} at shape {:?}",
                archive.display(),
                grid.point(p)
            )
        })?);
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let body = coords.is_none();
    let mut alpha1 = Vec::with_capacity(n * n);
    let mut alpha2 = Vec::with_capacity(n * n);
    for a1 in &ax1 {
        for a2 in &ax2 {
            alpha1.push(*a1);
            alpha2.push(*a2);
        }
    }
    let connection: Vec<f64> = values
        .iter()
        .flat_map(|v| (0..3).flat_map(move |r| [v.a[(r, 0)], v.a[(r, 1)]]))
        .collect();
    let metric: Vec<f64> = values.iter().flat_map(|v| v.metric).collect();
    let ccf: Vec<f64> = values.iter().flat_map(|v| v.ccf).collect();
    let a_se: Vec<f64> = values
        .iter()
        .flat_map(|v| {
            v.stderr.map_or([f64::NAN; 6], |(a, _)| {
                [a[0][0], a[0][1], a[1][0], a[1][1], a[2][0], a[2][1]]
            })
        })
        .collect();
    let ccf_se: Vec<f64> = values
        .iter()
        .flat_map(|v| v.stderr.map_or([f64::NAN; 3], |(_, c)| c))
        .collect();
    let mut npz = NpzWriter::new();
    npz.add("alpha1", &[n, n], &alpha1)?;
    npz.add("alpha2", &[n, n], &alpha2)?;
    npz.add("A", &[n, n, 3, 2], &connection)?;
    npz.add("metric", &[n, n, 2, 2], &metric)?;
    npz.add("ccf", &[n, n, 3], &ccf)?;
    let mut arrays = json!({"alpha1": [n, n], "alpha2": [n, n], "A": [n, n, 3, 2],
                            "metric": [n, n, 2, 2], "ccf": [n, n, 3]});
    if body {
        npz.add("A_stderr", &[n, n, 3, 2], &a_se)?;
        npz.add("ccf_stderr", &[n, n, 3], &ccf_se)?;
        arrays["A_stderr"] = json!([n, n, 3, 2]);
        arrays["ccf_stderr"] = json!([n, n, 3]);
    }
    npz.write(&dir.join("connection.npz"))?;

    let mut header = crate::commands::connection::GRID_CSV_COLUMNS.to_vec();
    if body {
        header.extend([
            "A_x1_se",
            "A_x2_se",
            "A_y1_se",
            "A_y2_se",
            "A_theta1_se",
            "A_theta2_se",
            "ccf_x_se",
            "ccf_y_se",
            "ccf_theta_se",
        ]);
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(&header)?;
    for p in 0..grid.len() {
        let mut row = vec![alpha1[p], alpha2[p]];
        row.extend_from_slice(&connection[6 * p..6 * p + 6]);
        row.extend_from_slice(&metric[4 * p..4 * p + 4]);
        row.extend_from_slice(&ccf[3 * p..3 * p + 3]);
        if body {
            row.extend_from_slice(&a_se[6 * p..6 * p + 6]);
            row.extend_from_slice(&ccf_se[3 * p..3 * p + 3]);
        }
        csv.write_record(row.iter().map(|v| format!("{v:.17e}")))?;
    }
    let bytes = csv.into_inner().context("cannot finish the CSV table")?;
    write_atomic(&dir.join("connection.csv"), &bytes)?;

    let mut files = vec!["connection.npz".to_string(), "connection.csv".into()];
    let name = field.field_name();
    let labels = ["α₁", "α₂"];
    let exts = figures.plots.extensions();
    let (pick1, pick2) = (
        arrow_indices(ax1.len(), figures.arrows),
        arrow_indices(ax2.len(), figures.arrows),
    );
    let sub1: Vec<f64> = pick1.iter().map(|&i| ax1[i]).collect();
    let sub2: Vec<f64> = pick2.iter().map(|&j| ax2[j]).collect();
    let n2 = ax2.len();
    let sub_points: Vec<usize> = pick1
        .iter()
        .flat_map(|&i| pick2.iter().map(move |&j| i * n2 + j))
        .collect();
    let heat = |values: &[f64], title: &str, colour: &str, stem: &str, signed: bool| {
        let mut out = Vec::new();
        for ext in exts {
            let shade = if *ext == "svg" { HEAT_SVG } else { HEAT_PNG };
            let (sx, sy, sv) = plot::resample::bilinear(&ax1, &ax2, values, shade);
            let h = plot::HeatmapField {
                x: &sx,
                y: &sy,
                values: &sv,
                title,
                x_label: labels[0],
                y_label: labels[1],
                colour_label: colour,
            };
            let file = format!("{stem}.{ext}");
            if signed {
                plot::heatmap(&h, &dir.join(&file))?;
            } else {
                plot::heatmap_sequential(&h, &dir.join(&file))?;
            }
            out.push(file);
        }
        anyhow::Ok(out)
    };
    for (r, (row, sym)) in ["x", "y", "theta"].iter().zip(["x", "y", "θ"]).enumerate() {
        if exts.is_empty() {
            break;
        }
        let u: Vec<f64> = sub_points
            .iter()
            .map(|&p| -connection[6 * p + 2 * r])
            .collect();
        let v: Vec<f64> = sub_points
            .iter()
            .map(|&p| -connection[6 * p + 2 * r + 1])
            .collect();
        let title = format!("{name}: −A_{sym} row (ξ_{sym} = −A_{sym} · dα/dt)");
        let quiver = plot::QuiverField {
            x: &sub1,
            y: &sub2,
            u: &u,
            v: &v,
            title: &title,
            x_label: labels[0],
            y_label: labels[1],
            colour_label: "|A row|",
        };
        for ext in exts {
            let file = format!("connection_{row}.{ext}");
            plot::quiver(&quiver, &dir.join(&file))?;
            files.push(file);
        }
        let d: Vec<f64> = (0..grid.len()).map(|p| ccf[3 * p + r]).collect();
        files.extend(heat(
            &d,
            &format!("{name}: constraint curvature DA_{sym}"),
            &format!("DA_{sym}"),
            &format!("ccf_{row}"),
            true,
        )?);
        if body {
            let s: Vec<f64> = (0..grid.len()).map(|p| ccf_se[3 * p + r]).collect();
            files.extend(heat(
                &s,
                &format!("{name}: standard error of DA_{sym}"),
                &format!("se DA_{sym}"),
                &format!("ccf_stderr_{row}"),
                false,
            )?);
        }
    }
    let ellipses = plot::EllipseField {
        x: &ax1,
        y: &ax2,
        metric: &metric,
        title: &format!("{name}: cost metric (unit-cost shape changes)"),
        x_label: labels[0],
        y_label: labels[1],
    };
    for ext in exts {
        let file = format!("metric.{ext}");
        plot::metric_ellipses(&ellipses, &dir.join(&file))?;
        files.push(file);
    }
    let summary = json!({
        "system": name,
        "archive": archive,
        "coords": if body { "body" } else { "optimal" },
        "base_frame": Value::Null,
        "convention": "xi = -A alpha_dot",
        "grid": {"n": n, "range": ranges.iter().map(|(a, b)| vec![*a, *b]).collect::<Vec<_>>(),
                 "indexing": "ij: A[i, j] is at (alpha1[i, j], alpha2[i, j])"},
        "arrays": arrays,
        "files": files,
        "support": field.describe_support(),
    });
    write_atomic(
        &dir.join("connection.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}

/// The world poses g(t) (`[x, y, θ]`, θ unwrapped) of the base frame of the data swimming
/// `gait` at `times` (periods), g(0) = e: ġ = g ξ̂, ξ = −A(α) α̇ with the field's A, fourth-order
/// Magnus steps at twice the density [`geoswim_core::simulate_with`] accepts for one period
/// (as [`geoswim_core::swim_poses`] does for a physical system).
pub fn swim_poses(field: &EmpiricalField, gait: &Gait, times: &[f64]) -> Result<Vec<[f64; 3]>> {
    let one = SimulationSettings {
        periods: 1,
        trajectory_samples: 1,
        ..Default::default()
    };
    let steps = 2 * geoswim_core::simulate_with(field, gait, &one)?.steps_per_period;
    let xi = |t: f64| -> geoswim_core::Result<nalgebra::Vector3<f64>> {
        let (alpha, rate) = gait.sample(t);
        let a = field
            .connection(&alpha)
            .map_err(|e| geoswim_core::Error::AlongGait {
                t,
                source: Box::new(e),
            })?;
        Ok(-(a * DVector::from_vec(rate)))
    };
    let mut g = nalgebra::Isometry2::identity();
    let (mut t_prev, mut heading) = (0.0, 0.0);
    let mut poses = Vec::with_capacity(times.len());
    for &t in times {
        if t > t_prev {
            let k = ((t - t_prev) * steps as f64).ceil().max(1.0) as usize;
            let dg = geoswim_core::reconstruction::integrate_body_velocity(&xi, t_prev, t, k)?;
            g *= dg;
            heading += dg.rotation.angle();
            t_prev = t;
        }
        poses.push([g.translation.x, g.translation.y, heading]);
    }
    Ok(poses)
}

/// The frames of the data swimming `gait` at `times`: the poses of [`swim_poses`] (the data's
/// A), the backbone of `body` at α(t) (the data measure how the body moves, not its shape).
pub fn swim_frames(
    field: &EmpiricalField,
    body: &System,
    gait: &Gait,
    times: &[f64],
) -> Result<Vec<SwimFrame>> {
    let poses = swim_poses(field, gait, times)?;
    times
        .iter()
        .zip(poses)
        .map(|(&t, pose)| {
            let (alpha, _) = gait.sample(t);
            let b = geoswim_core::body_backbone(body, &alpha)?;
            let g = geoswim_core::se2::pose(pose[0], pose[1], pose[2]);
            Ok(SwimFrame {
                t,
                shape: alpha,
                pose,
                backbone: geoswim_core::animation::place(&b, &g),
            })
        })
        .collect()
}

/// The swimmer tracks of `geoswim animate` on an empirical field (see
/// [`crate::commands::animate::animation_tracks`] for a physical system).
pub fn animation_tracks(
    field: &EmpiricalField,
    body: &System,
    gaits: &[(String, Gait)],
    periods: f64,
    frames: usize,
) -> Result<Vec<crate::plot::SwimmerTrack>> {
    if !(periods.is_finite() && periods > 0.0) {
        bail!("--periods must be positive, got {periods}");
    }
    if frames < 2 {
        bail!("--frames must be at least 2, got {frames}");
    }
    let times = frame_times(periods, frames);
    let all: Vec<Vec<SwimFrame>> = gaits
        .iter()
        .map(|(label, gait)| {
            swim_frames(field, body, gait, &times)
                .with_context(|| format!("swimming the gait '{label}' on '{}'", field.field_name()))
        })
        .collect::<Result<_>>()?;
    let offsets = crate::animation::lane_offsets(&all);
    let fine = frame_times(periods, (periods * 64.0).ceil() as usize + 1);
    let whole: Vec<f64> = (1..=(periods + 1e-9).floor() as usize)
        .map(|p| p as f64)
        .collect();
    let mut tracks = Vec::with_capacity(gaits.len());
    for (((label, gait), frames), offset) in gaits.iter().zip(all).zip(offsets) {
        let poses = swim_poses(field, gait, &fine)?;
        let ghosts = swim_frames(field, body, gait, &whole)?;
        tracks.push(crate::plot::SwimmerTrack {
            label: label.clone(),
            frames,
            trace: fine
                .iter()
                .zip(poses)
                .map(|(&t, p)| (t, [p[0], p[1]]))
                .collect(),
            offset,
            ghosts,
        });
    }
    Ok(tracks)
}
