//! `simulate`: a gait in body and optimal coordinates ([`geoswim_core::analyze_gait`]).
//!
//! ξ = −A(α) α̇, ġ = g ξ̂ from g(0) = e; BVI = ∫ ξ dt; cost = ∫ √(α̇ᵀ M α̇) dt;
//! cBVI = ∬ DA_opt dα; efficiency = displacement_optimal / cost.

use geoswim_core::{GaitReport, SimulationSettings, analyze_gait};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::gait::PyGait;
use crate::optimal::PyOptimalCoordinates;
use crate::system::{PySystem, interruptible};

pub(crate) fn v3<'py>(py: Python<'py>, v: &nalgebra::Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(vec![v.x, v.y, v.z]).into_pyarray(py)
}

pub(crate) fn trajectory<'py>(py: Python<'py>, t: &[[f64; 4]]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((t.len(), 4), |(k, c)| t[k][c]).into_pyarray(py)
}

/// Simulates `gait` on `system` (and in the optimal coordinates `coords` of
/// the same system). Returns a dict of arrays (see `geoswim.SimulationResult`).
#[pyfunction]
#[pyo3(signature = (system, gait, coords=None, *, periods, tolerance, min_steps, max_steps, trajectory_samples))]
pub fn simulate<'py>(
    py: Python<'py>,
    system: PyRef<'py, PySystem>,
    gait: PyRef<'py, PyGait>,
    coords: Option<PyRef<'py, PyOptimalCoordinates>>,
    periods: usize,
    tolerance: f64,
    min_steps: usize,
    max_steps: usize,
    trajectory_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let Some(coords) = coords else {
        // m ≠ 2 (or no coordinates wanted): the base frame only, optimal values None
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(PyValueError::new_err(format!(
                "tolerance must be finite and > 0, got {tolerance}"
            )));
        }
        let settings = SimulationSettings {
            tolerance,
            min_steps,
            max_steps,
            periods,
            trajectory_samples,
        };
        let m = system.inner().n_shapes();
        let system = system.inner().clone();
        let gait = gait.inner().clone();
        let r = interruptible(py, move || system.simulate(&gait, &settings))?;
        let efficiency = if r.cost > 0.0 {
            r.displacement / r.cost
        } else {
            nalgebra::Vector3::zeros()
        };
        let out = PyDict::new(py);
        out.set_item("displacement", v3(py, &r.displacement))?;
        out.set_item("displacement_optimal", py.None())?;
        out.set_item("bvi", v3(py, &r.bvi))?;
        out.set_item("bvi_optimal", py.None())?;
        out.set_item("cbvi", py.None())?;
        out.set_item("cost", r.cost)?;
        out.set_item("cost_optimal", py.None())?;
        out.set_item("efficiency", v3(py, &efficiency))?;
        out.set_item("efficiency_frame", "body")?;
        out.set_item(
            "optimal_note",
            format!(
                "simulate_body reports the system's base frame only; this system has {m} shape \
                 variables, and geoswim.simulate also gives the displacement in \
                 minimum-perturbation coordinates"
            ),
        )?;
        out.set_item("trajectory", trajectory(py, &r.trajectory))?;
        out.set_item("trajectory_optimal", py.None())?;
        out.set_item("steps_per_period", r.steps_per_period)?;
        out.set_item("error_estimate", r.error_estimate)?;
        out.set_item("converged", r.converged)?;
        return Ok(out);
    };
    let coords = coords.shared();
    if coords.system().map(|s| s.spec()) != Some(system.inner().spec()) {
        return Err(PyValueError::new_err(format!(
            "the optimal coordinates belong to another system ('{}', not '{}')",
            coords.field().field_name(),
            system.inner().name()
        )));
    }
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(PyValueError::new_err(format!(
            "tolerance must be finite and > 0, got {tolerance}"
        )));
    }
    let settings = SimulationSettings {
        tolerance,
        min_steps,
        max_steps,
        periods,
        trajectory_samples,
    };
    let system = system.inner().clone();
    let gait = gait.inner().clone();
    let r = interruptible(py, move || analyze_gait(&system, &coords, &gait, &settings))?;
    report_dict(py, &r)
}

/// The dict of [`simulate`] for a report.
pub(crate) fn report_dict<'py>(py: Python<'py>, r: &GaitReport) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("displacement", v3(py, &r.body.displacement))?;
    out.set_item("displacement_optimal", v3(py, &r.optimal.displacement))?;
    out.set_item("bvi", v3(py, &r.body.bvi))?;
    out.set_item("bvi_optimal", v3(py, &r.optimal.bvi))?;
    out.set_item("cbvi", v3(py, &r.cbvi))?;
    out.set_item("cost", r.body.cost)?;
    out.set_item("cost_optimal", r.optimal.cost)?;
    out.set_item("efficiency", v3(py, &r.efficiency))?;
    out.set_item("trajectory", trajectory(py, &r.body.trajectory))?;
    out.set_item("trajectory_optimal", trajectory(py, &r.optimal.trajectory))?;
    out.set_item("steps_per_period", r.body.steps_per_period)?;
    out.set_item(
        "error_estimate",
        r.body.error_estimate.max(r.optimal.error_estimate),
    )?;
    out.set_item("converged", r.body.converged && r.optimal.converged)?;
    Ok(out)
}
