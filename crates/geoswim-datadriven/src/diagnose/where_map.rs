//! Where the gap lies (step 5): the residual of the worst component by gait phase (bin means
//! and the first harmonics), and per shape cell the empirical connection against the nominal
//! one, shown only where they differ by more than their combined uncertainty.

use geoswim_core::SystemSpec;

use super::DiagnoseSettings;
use super::report::*;
use super::velocity::Frames;
use crate::empirical::{EmpiricalSettings, Samples, Support, fit_empirical};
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
    // Shape cells: the empirical connection against the nominal.
    let samples = Samples::from_motions(trials.iter().map(|t| &t.motion))?;
    let emp = fit_empirical(
        &samples,
        &EmpiricalSettings {
            grid: settings.grid,
            k_min: 20,
            ..Default::default()
        },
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
        component: names[worst],
        shape_cells: cells.iter().take(10).map(|c| [c.0, c.1, c.2]).collect(),
        shape_cells_detail: cells
            .iter()
            .take(10)
            .map(|c| GapCell {
                alpha: [c.0, c.1],
                gap: c.2,
                stderr: c.3,
                rcond: c.4,
            })
            .collect(),
        identifiable_cells: identifiable,
        significant_cells: cells.len(),
        cells: emp.nodes.len(),
        phase: peak.map(|b| (b as f64 + 0.5) / bins as f64),
        phase_bins: means,
        harmonics: Harmonics {
            f1: harmonics[0],
            f2: harmonics[1],
            f3: harmonics[2],
        },
        map: GapMap {
            alpha1: emp.alpha1.clone(),
            alpha2: emp.alpha2.clone(),
            connection_gap: gap_map,
            ccf_gap: ccf_map,
        },
    })
}
