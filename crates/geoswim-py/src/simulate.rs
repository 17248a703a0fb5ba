//! `simulate`: a gait in body and optimal coordinates ([`geoswim_core::analyze_gait`]).
//!
//! ξ = −A(α) α̇, ġ = g ξ̂ from g(0) = e; BVI = ∫ ξ dt; cost = ∫ √(α̇ᵀ M α̇) dt;
//! cBVI = ∬ DA_opt dα; efficiency = displacement_optimal / cost.

use geoswim_core::{
    BodySimulationReport, ShapeField, SimulationReport, SimulationSettings, analyze_gait,
    analyze_gait_with,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::trajectory;
use crate::field::PyEmpiricalField;
use crate::gait::PyGait;
use crate::optimal::PyOptimalCoordinates;
use crate::system::{PySystem, interruptible};

/// The serialisation of a typed result as JSON text: the CLI's `--json` object (keys sorted,
/// floats in their shortest round-trip form, so `json.loads` gives back the same numbers).
pub(crate) fn json_text<T: serde::Serialize>(value: &T) -> PyResult<String> {
    serde_json::to_value(value)
        .and_then(|v| serde_json::to_string(&v))
        .map_err(crate::errors::internal_err)
}

/// The simulation settings of the Python keywords (Err: a tolerance that is not finite and
/// positive).
pub(crate) fn settings_of(
    periods: usize,
    tolerance: f64,
    min_steps: usize,
    max_steps: usize,
    trajectory_samples: usize,
) -> PyResult<SimulationSettings> {
    if !(tolerance.is_finite() && tolerance > 0.0) {
        return Err(PyValueError::new_err(format!(
            "tolerance must be finite and > 0, got {tolerance}"
        )));
    }
    Ok(SimulationSettings {
        tolerance,
        min_steps,
        max_steps,
        periods,
        trajectory_samples,
    })
}

/// Simulates `gait` on `system` (a `System`, or an `EmpiricalField` with its optimal
/// coordinates) in its optimal coordinates `coords` ([`geoswim_core::SimulationReport`]), or,
/// without `coords`, in the system's base frame only ([`geoswim_core::BodySimulationReport`],
/// any m). Returns a dict: `report` (JSON text: the CLI's `simulate --json` object, the source
/// of every value of `geoswim.SimulationResult`), `trajectory` and `trajectory_optimal`
/// ((n, 4) arrays of (t, x, y, θ); the latter `None` without `coords`).
#[pyfunction]
#[pyo3(signature = (system, gait, coords=None, *, periods, tolerance, min_steps, max_steps, trajectory_samples))]
#[allow(clippy::too_many_arguments)]
pub fn simulate<'py>(
    py: Python<'py>,
    system: &Bound<'py, PyAny>,
    gait: PyRef<'py, PyGait>,
    coords: Option<PyRef<'py, PyOptimalCoordinates>>,
    periods: usize,
    tolerance: f64,
    min_steps: usize,
    max_steps: usize,
    trajectory_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = settings_of(periods, tolerance, min_steps, max_steps, trajectory_samples)?;
    let gait = gait.inner().clone();
    let out = PyDict::new(py);
    if let Ok(field) = system.extract::<PyRef<'py, PyEmpiricalField>>() {
        let Some(coords) = coords else {
            return Err(PyValueError::new_err(
                "a data-defined system is simulated in its optimal coordinates: pass coords",
            ));
        };
        let (field, coords) = (field.shared(), coords.shared());
        let support = field.describe_support();
        let name = field.field_name();
        let (r, report) = interruptible(py, move || {
            let r = analyze_gait_with(field.as_ref(), &coords, &gait, &settings)?;
            let report =
                SimulationReport::new(name, &gait, &r, &coords, periods).with_support(support);
            Ok((r, report))
        })?;
        out.set_item("report", json_text(&report)?)?;
        out.set_item("trajectory", trajectory(py, &r.body.trajectory))?;
        out.set_item("trajectory_optimal", trajectory(py, &r.optimal.trajectory))?;
        return Ok(out);
    }
    let system: PyRef<'py, PySystem> = system.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err("system must be a native System or EmpiricalField")
    })?;
    let Some(coords) = coords else {
        // any m: the base frame only, optimal values None
        let m = system.inner().n_shapes();
        let system = system.inner().clone();
        let (body, report) = interruptible(py, move || {
            let body = system.simulate(&gait, &settings)?;
            let report = BodySimulationReport::new(system.name(), m, &gait, &body, periods);
            Ok((body, report))
        })?;
        out.set_item("report", json_text(&report)?)?;
        out.set_item("trajectory", trajectory(py, &body.trajectory))?;
        out.set_item("trajectory_optimal", py.None())?;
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
    let system = system.inner().clone();
    let (r, report) = interruptible(py, move || {
        let r = analyze_gait(&system, &coords, &gait, &settings)?;
        let report = SimulationReport::new(system.name(), &gait, &r, &coords, periods);
        Ok((r, report))
    })?;
    out.set_item("report", json_text(&report)?)?;
    out.set_item("trajectory", trajectory(py, &r.body.trajectory))?;
    out.set_item("trajectory_optimal", trajectory(py, &r.optimal.trajectory))?;
    Ok(out)
}
