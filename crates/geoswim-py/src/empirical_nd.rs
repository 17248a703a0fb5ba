//! The empirical connection of m ≠ 2 shape variables (issue 18) for `geoswim.empirical`: the
//! fits, arrays and summary of [`geoswim_datadriven::empirical_nd`], the ones `geoswim
//! empirical` writes into `empirical.npz` and `empirical.json` (without `files`, `holdout`).

use geoswim_datadriven::empirical::{EmpiricalSettings, SamplesNd};
use geoswim_datadriven::empirical_nd::{NamedArray, fit_nd, ranges_for};
use geoswim_datadriven::empirical_report::EmpiricalSummary;
use geoswim_datadriven::trial::Trial;
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Per node: support code, radius, residual RMS per component, rcond, ∂A_rj/∂α_l (3·m·m).
pub type NodeExtras = (u8, f64, [f64; 3], f64, Vec<f64>);

/// What the m-D fit hands to Python: the named arrays and the summary (JSON).
pub struct FittedNd {
    /// The arrays of `empirical.npz`.
    pub arrays: Vec<NamedArray>,
    /// The summary of `empirical.json`.
    pub summary: EmpiricalSummary,
    /// Per node of the primary estimate (C order): support code (as `EmpiricalConnection`'s),
    /// neighbourhood radius, residual RMS per component, rcond, ∂A_rj/∂α_l (3·m·m).
    pub nodes: Vec<NodeExtras>,
    /// Nodes per axis.
    pub n: usize,
    /// Shape variables.
    pub m: usize,
}

/// Fits the m-D empirical connection of `trials` (the kNN, and with `smooth` the spline fit)
/// on the grid of `settings` over `range` (none, one (lo, hi) for all axes, or one per axis).
pub fn fit(
    trials: &[Trial],
    settings: &EmpiricalSettings,
    smooth: bool,
    range: Option<&[(f64, f64)]>,
    system: Option<&geoswim_core::System>,
) -> geoswim_datadriven::Result<FittedNd> {
    let samples = SamplesNd::from_motions(trials.iter().map(|t| &t.motion))?;
    let ranges = ranges_for(range, samples.m)?;
    let fit = fit_nd(&samples, settings, smooth, ranges.as_deref())?;
    let nodes = fit
        .primary()
        .nodes
        .iter()
        .map(|q| {
            (
                crate::empirical::support_code(q.support),
                q.radius,
                q.residual_rms,
                q.rcond,
                q.gradient.clone(),
            )
        })
        .collect();
    Ok(FittedNd {
        arrays: fit.arrays(system)?,
        summary: fit.summary(trials, settings, system)?,
        nodes,
        n: fit.nodes_per_axis(),
        m: fit.m,
    })
}

/// `{"arrays": {name: ndarray}, "summary": dict, "support_code", "radius", "residual_rms",
/// "rcond", "gradient"}` of a fit (the last five per node of the primary estimate, shaped
/// (n, …, n), (n, …, n, 3) and (n, …, n, 3, m, m)).
pub fn to_py<'py>(py: Python<'py>, f: FittedNd) -> PyResult<Bound<'py, PyDict>> {
    let dims = vec![f.n; f.m];
    let with3: Vec<usize> = dims.iter().copied().chain([3]).collect();
    let shaped = |v: Vec<f64>, shape: &[usize]| {
        ArrayD::from_shape_vec(IxDyn(shape), v)
            .map_err(|e| crate::errors::internal_err(format!("node arrays: {e}")))
    };
    let code: Vec<u8> = f.nodes.iter().map(|q| q.0).collect();
    let code = ArrayD::from_shape_vec(IxDyn(&dims), code)
        .map_err(|e| crate::errors::internal_err(format!("node arrays: {e}")))?;
    let radius = shaped(f.nodes.iter().map(|q| q.1).collect(), &dims)?;
    let rms = shaped(f.nodes.iter().flat_map(|q| q.2).collect(), &with3)?;
    let rcond = shaped(f.nodes.iter().map(|q| q.3).collect(), &dims)?;
    let grad_dims: Vec<usize> = dims.iter().copied().chain([3, f.m, f.m]).collect();
    let gradient = shaped(
        f.nodes.iter().flat_map(|q| q.4.iter().copied()).collect(),
        &grad_dims,
    )?;
    let arrays = PyDict::new(py);
    for (name, shape, data) in f.arrays {
        let a = ArrayD::from_shape_vec(IxDyn(&shape), data)
            .map_err(|e| crate::errors::internal_err(format!("array {name}: {e}")))?;
        arrays.set_item(name, a.into_pyarray(py))?;
    }
    let d = PyDict::new(py);
    d.set_item("arrays", arrays)?;
    d.set_item("support_code", code.into_pyarray(py))?;
    d.set_item("radius", radius.into_pyarray(py))?;
    d.set_item("residual_rms", rms.into_pyarray(py))?;
    d.set_item("rcond", rcond.into_pyarray(py))?;
    d.set_item("gradient", gradient.into_pyarray(py))?;
    d.set_item("summary", json_to_py(py, &f.summary)?)?;
    Ok(d)
}

/// `value` serialised (its JSON, e.g. a summary of `empirical.json`) as Python objects.
pub fn json_to_py<'py, T: serde::Serialize>(
    py: Python<'py>,
    value: &T,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| crate::errors::internal_err(format!("the summary: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}
