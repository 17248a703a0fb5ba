//! Excitation advice: where a run's support is missing, why, and a gait that would cover it.

use serde_json::{Value, json};

use super::{EmpiricalConnection, Support};

/// Fraction of supported nodes below which the support is called poor.
pub const POOR_SUPPORT: f64 = 0.75;

/// When fewer than [`POOR_SUPPORT`] of the nodes are supported: where the support is missing
/// and why (per reason), and a gait that would cover it — a lawnmower in both directions over
/// the unsupported nodes' bounding box with lanes at most one grid spacing apart (every node
/// then has samples moving in two directions within its radius).
pub fn excitation_advice(fit: &EmpiricalConnection) -> Option<(Value, geoswim_core::Gait)> {
    let (n1, n2) = (fit.alpha1.len(), fit.alpha2.len());
    let total = n1 * n2;
    let supported = fit.n_supported();
    if supported as f64 >= POOR_SUPPORT * total as f64 {
        return None;
    }
    let count = |s: Support| fit.nodes.iter().filter(|n| n.support == s).count();
    let (few, rcond, singular) = (
        count(Support::TooFewSamples),
        count(Support::LowRcond),
        count(Support::Singular),
    );
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for (q, n) in fit.nodes.iter().enumerate() {
        if n.support != Support::Supported {
            let a = [fit.alpha1[q / n2], fit.alpha2[q % n2]];
            for d in 0..2 {
                lo[d] = lo[d].min(a[d]);
                hi[d] = hi[d].max(a[d]);
            }
        }
    }
    let spacing = |v: &[f64]| (v[v.len() - 1] - v[0]) / (v.len() - 1) as f64;
    let h = spacing(&fit.alpha1).min(spacing(&fit.alpha2));
    let lanes = (((hi[0] - lo[0]).max(hi[1] - lo[1]) / h).ceil() as usize + 1).clamp(3, 41);
    let gait = geoswim_core::Gait::lawnmower(lo, hi, lanes);
    let head = if supported == 0 {
        format!("no node of the {n1} × {n2} grid is supported")
    } else {
        format!(
            "support is poor: {supported} of {total} nodes of the {n1} × {n2} grid are supported"
        )
    };
    let message = format!(
        "{head}; missing over [{:.3}, {:.3}] × [{:.3}, {:.3}]: {few} nodes have too few samples \
         within the radius (the logs do not reach them), {rcond} see shape velocities in one \
         direction only (rcond < {}: one lane, or back and forth along one line, cannot \
         identify both columns of A), {singular} are singular; excitation_gait.toml is a \
         lawnmower in both directions over that region with {lanes} lanes each way (record it \
         slowly: the fit needs many frames per node)",
        lo[0], hi[0], lo[1], hi[1], fit.settings.rcond
    );
    Some((
        json!({
            "message": message,
            "supported": supported,
            "nodes": total,
            "unsupported": {"too_few_samples": few, "low_rcond": rcond, "singular": singular},
            "missing_region": [[lo[0], hi[0]], [lo[1], hi[1]]],
            "gait_file": "excitation_gait.toml",
            "lanes": lanes,
        }),
        gait,
    ))
}
