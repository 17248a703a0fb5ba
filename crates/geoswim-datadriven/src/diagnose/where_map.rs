//! Where the gap lies (step 5): the residual of the worst component by gait phase (bin means
//! and the first harmonics), and per shape cell the empirical connection against the nominal
//! one, shown only where they differ by more than their combined uncertainty.
//!
//! **The estimate** is the smooth spline fit of the empirical connection (the default estimator,
//! [`fit_empirical_smooth`] / [`fit_smooth_nd`]: position domain, blocked-CV roughness penalty,
//! block-sandwich standard errors that cover the truth on the independent development logs) on
//! the grid's nodes inside the fit's own support. Its errors are calibrated; the kNN's
//! under-cover on logs with few passes per node (docs/empirical.md), which made the map claim
//! a gap in a quarter to a third of the supported cells of a recording of the nominal robot.
//!
//! **Any number of shape variables.** For m = 2 the cells are the nodes of the `grid`×`grid`
//! grid over the samples' bounding box. For m ≠ 2 they are the nodes of an n^m grid over the
//! samples' bounding box, n = min(`grid`, ⌊[`ND_NODE_BUDGET`]^{1/m}⌋), with the same rule: a
//! node counts where the worst row's gap ‖A_emp,r − A_nom,r‖ (over the m columns) exceeds twice
//! its standard error √(Σ_j se_rj²) (the nominal model is exact). The maps drawn for m > 2 are
//! **projections** onto each coordinate plane (α_i, α_j): per cell, the largest significant
//! gap over the other shape variables, and the CCF difference DA_emp,ij − DA_nom,ij of the
//! supported node of largest |difference| over them (signed); `map` is the (α₁, α₂) one.

use geoswim_core::SystemSpec;

use super::DiagnoseSettings;
use super::report::*;
use super::velocity::Frames;
use crate::empirical::{
    EmpiricalSettings, Samples, SamplesNd, SmoothSettings, Support, default_segments,
    fit_empirical_smooth, fit_smooth_nd,
};
use crate::error::Result;
use crate::trial::Trial;

/// Where the gap lies: per component, per shape cell (empirical vs nominal connection), per phase.
pub(super) fn localise(
    nominal: &SystemSpec,
    frames: &[Frames],
    pred0: &[Vec<[f64; 3]>],
    worst: usize,
    settings: &DiagnoseSettings,
    trials: &[Trial],
) -> Result<WhereMap> {
    let m = geoswim_core::System::new(nominal.clone())?.n_shapes();
    let names = ["x", "y", "theta"];
    // Phase bins of the residual of the worst component.
    let bins = 32;
    let (mut sum, mut cnt) = (vec![0.0; bins], vec![0usize; bins]);
    let mut harm = [[0.0f64; 2]; 3];
    let mut n: f64 = 0.0;
    for (f, p) in frames.iter().zip(pred0) {
        for k in 0..f.len() {
            let e = f.xi[k][worst] - p[k][worst];
            let b = ((f.phase[k] * bins as f64) as usize).min(bins - 1);
            sum[b] += e;
            cnt[b] += 1;
            for (h, hv) in harm.iter_mut().enumerate() {
                let a = std::f64::consts::TAU * (h + 1) as f64 * f.phase[k];
                hv[0] += e * a.cos();
                hv[1] += e * a.sin();
            }
            n += 1.0;
        }
    }
    let means: Vec<f64> = sum
        .iter()
        .zip(&cnt)
        .map(|(s, c)| if *c > 0 { s / *c as f64 } else { f64::NAN })
        .collect();
    let peak = means
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|(i, _)| i);
    let harmonics: Vec<f64> = harm
        .iter()
        .map(|h| 2.0 * (h[0] * h[0] + h[1] * h[1]).sqrt() / n.max(1.0))
        .collect();
    let phase_summary = PhaseSummary {
        component: names[worst],
        phase: peak.map(|b| (b as f64 + 0.5) / bins as f64),
        phase_bins: means,
        harmonics: Harmonics {
            f1: harmonics[0],
            f2: harmonics[1],
            f3: harmonics[2],
        },
    };
    if m == 2 {
        cells_2d(nominal, worst, settings, trials, phase_summary)
    } else {
        cells_nd(nominal, worst, settings, trials, phase_summary)
    }
}

/// The phase part of the where-map (any m).
struct PhaseSummary {
    component: &'static str,
    phase: Option<f64>,
    phase_bins: Vec<f64>,
    harmonics: Harmonics,
}

/// Largest number of nodes of the m-D where-grid (m ≠ 2): n = min(grid, ⌊budget^{1/m}⌋) per axis.
pub const ND_NODE_BUDGET: usize = 4096;

/// Nodes per axis of the m-D where-grid (module docs).
pub(super) fn nd_nodes_per_axis(grid: usize, m: usize) -> usize {
    let mut n = grid.max(2);
    while n > 2 && n.checked_pow(m as u32).is_none_or(|p| p > ND_NODE_BUDGET) {
        n -= 1;
    }
    n
}

/// Fewest samples near a node for it to be mapped.
const WHERE_K_MIN: usize = 20;

/// The shape cells of two shape variables: the 2-D smooth fit against the nominal.
fn cells_2d(
    nominal: &SystemSpec,
    worst: usize,
    settings: &DiagnoseSettings,
    trials: &[Trial],
    p: PhaseSummary,
) -> Result<WhereMap> {
    let samples = Samples::from_motions(trials.iter().map(|t| &t.motion))?;
    let (emp, _) = fit_empirical_smooth(
        &samples,
        &EmpiricalSettings {
            grid: settings.grid,
            k_min: WHERE_K_MIN,
            ..Default::default()
        },
        &SmoothSettings::default(),
    )?;
    let system = geoswim_core::System::new(nominal.clone())?;
    let mut cells = Vec::new();
    let mut identifiable = 0;
    let mut gap_map = vec![f64::NAN; emp.nodes.len()];
    let mut ccf_map = vec![f64::NAN; emp.nodes.len()];
    for (i, &a1) in emp.alpha1.iter().enumerate() {
        for (j, &a2) in emp.alpha2.iter().enumerate() {
            let node = emp.node(i, j);
            if node.support != Support::Supported {
                continue;
            }
            identifiable += 1;
            let a = system.connection(&[a1, a2])?;
            let gap = ((node.a[worst][0] - a[(worst, 0)]).powi(2)
                + (node.a[worst][1] - a[(worst, 1)]).powi(2))
            .sqrt();
            let se = node.stderr[worst][0].hypot(node.stderr[worst][1]);
            // Only a difference beyond the estimate's uncertainty (2 se; the model is exact)
            // is a place where the gap lies.
            if gap > 2.0 * se {
                cells.push((a1, a2, gap, se, node.rcond));
                gap_map[i * emp.alpha2.len() + j] = gap;
            }
            let dm = geoswim_core::constraint_curvature(&system, &[a1, a2])?;
            ccf_map[i * emp.alpha2.len() + j] = node.ccf()[worst] - dm[0][worst];
        }
    }
    cells.sort_by(|a, b| b.2.total_cmp(&a.2));
    Ok(WhereMap {
        component: p.component,
        shape_cells: cells.iter().take(10).map(|c| vec![c.0, c.1, c.2]).collect(),
        shape_cells_detail: cells
            .iter()
            .take(10)
            .map(|c| GapCell {
                alpha: vec![c.0, c.1],
                gap: c.2,
                stderr: c.3,
                rcond: c.4,
            })
            .collect(),
        identifiable_cells: identifiable,
        significant_cells: cells.len(),
        cells: emp.nodes.len(),
        phase: p.phase,
        phase_bins: p.phase_bins,
        harmonics: p.harmonics,
        projections: Vec::new(),
        nd: None,
        map: GapMap {
            alpha1: emp.alpha1.clone(),
            alpha2: emp.alpha2.clone(),
            connection_gap: gap_map,
            ccf_gap: ccf_map,
        },
    })
}

/// One significant node of the m-D grid: (node, gap, se, rcond).
type NdCell = (usize, f64, f64, f64);

/// The shape cells of m ≠ 2 shape variables: the m-D smooth fit against the nominal (module
/// docs).
fn cells_nd(
    nominal: &SystemSpec,
    worst: usize,
    settings: &DiagnoseSettings,
    trials: &[Trial],
    p: PhaseSummary,
) -> Result<WhereMap> {
    let samples = SamplesNd::from_motions(trials.iter().map(|t| &t.motion))?;
    let m = samples.m;
    let n = nd_nodes_per_axis(settings.grid, m);
    let smooth = SmoothSettings {
        segments: default_segments(m),
        ..Default::default()
    };
    let emp = fit_smooth_nd(&samples, &smooth, None)?.to_grid(
        &samples,
        &EmpiricalSettings {
            grid: n,
            k_min: WHERE_K_MIN,
            ..Default::default()
        },
        None,
    )?;
    let system = geoswim_core::System::new(nominal.clone())?;
    let pairs: Vec<(usize, usize)> = (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .collect();
    // per node: the significant gap (NaN if not), and per pair the CCF difference (NaN if the
    // node is not supported)
    let evaluated: Vec<Option<(f64, f64, Vec<f64>)>> = emp
        .nodes
        .iter()
        .enumerate()
        .map(|(q, node)| -> Result<Option<(f64, f64, Vec<f64>)>> {
            if node.support != Support::Supported {
                return Ok(None);
            }
            let alpha = emp.point(q);
            let a = system.connection(&alpha)?;
            let gap = (0..m)
                .map(|j| (node.a[worst * m + j] - a[(worst, j)]).powi(2))
                .sum::<f64>()
                .sqrt();
            let se = (0..m)
                .map(|j| node.stderr[worst * m + j].powi(2))
                .sum::<f64>()
                .sqrt();
            let dm = if pairs.is_empty() {
                Vec::new()
            } else {
                geoswim_core::constraint_curvature(&system, &alpha)?
            };
            let ccf: Vec<f64> = (0..pairs.len())
                .map(|k| node.ccf[k][worst] - dm[k][worst])
                .collect();
            Ok(Some((gap, se, ccf)))
        })
        .collect::<Result<_>>()?;
    let mut cells: Vec<NdCell> = Vec::new();
    for (q, e) in evaluated.iter().enumerate() {
        if let Some((gap, se, _)) = e
            && *gap > 2.0 * se
        {
            cells.push((q, *gap, *se, emp.nodes[q].rcond));
        }
    }
    let identifiable = evaluated.iter().filter(|e| e.is_some()).count();
    cells.sort_by(|a, b| b.1.total_cmp(&a.1));
    let significant: Vec<bool> = (0..emp.nodes.len())
        .map(|q| cells.iter().any(|c| c.0 == q))
        .collect();
    // the index of node q along axis d (C order: the first shape variable slowest)
    let index = |q: usize, d: usize| (q / n.pow((m - 1 - d) as u32)) % n;
    let projections: Vec<GapProjection> = pairs
        .iter()
        .enumerate()
        .map(|(k, &(i, j))| {
            let mut connection_gap = vec![f64::NAN; n * n];
            let mut ccf_gap = vec![f64::NAN; n * n];
            for (q, e) in evaluated.iter().enumerate() {
                let Some((gap, _, ccf)) = e else { continue };
                let cell = index(q, i) * n + index(q, j);
                if significant[q] && (connection_gap[cell].is_nan() || *gap > connection_gap[cell])
                {
                    connection_gap[cell] = *gap;
                }
                if ccf_gap[cell].is_nan() || ccf[k].abs() > ccf_gap[cell].abs() {
                    ccf_gap[cell] = ccf[k];
                }
            }
            GapProjection {
                pair: [i + 1, j + 1],
                alpha_i: emp.axes[i].clone(),
                alpha_j: emp.axes[j].clone(),
                connection_gap,
                ccf_gap,
            }
        })
        .collect();
    let map = match projections.first() {
        Some(pr) => GapMap {
            alpha1: pr.alpha_i.clone(),
            alpha2: pr.alpha_j.clone(),
            connection_gap: pr.connection_gap.clone(),
            ccf_gap: pr.ccf_gap.clone(),
        },
        // one shape variable: the profile along α₁ (no plane, no CCF)
        None => GapMap {
            alpha1: emp.axes[0].clone(),
            alpha2: Vec::new(),
            connection_gap: (0..emp.nodes.len())
                .map(|q| match &evaluated[q] {
                    Some((gap, _, _)) if significant[q] => *gap,
                    _ => f64::NAN,
                })
                .collect(),
            ccf_gap: Vec::new(),
        },
    };
    let top: Vec<&NdCell> = cells.iter().take(10).collect();
    Ok(WhereMap {
        component: p.component,
        shape_cells: top
            .iter()
            .map(|c| {
                let mut v = emp.point(c.0);
                v.push(c.1);
                v
            })
            .collect(),
        shape_cells_detail: top
            .iter()
            .map(|c| GapCell {
                alpha: emp.point(c.0),
                gap: c.1,
                stderr: c.2,
                rcond: c.3,
            })
            .collect(),
        identifiable_cells: identifiable,
        significant_cells: cells.len(),
        cells: emp.nodes.len(),
        phase: p.phase,
        phase_bins: p.phase_bins,
        harmonics: p.harmonics,
        map,
        projections: if m > 2 { projections } else { Vec::new() },
        nd: Some(WhereGridNd {
            shape_variables: m,
            nodes_per_axis: n,
            node_budget: ND_NODE_BUDGET,
            projection: if m > 2 {
                "max over the other shape variables (connection_gap); the supported node of \
                 largest |difference| over them (ccf_gap)"
            } else {
                "none (one shape variable: map is the profile along alpha1)"
            },
        }),
    })
}
