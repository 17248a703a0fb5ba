//! `optimize`: the gait of maximum efficiency or displacement ([`geoswim_core::optimize_gait`]).

use geoswim_core::{CostBudget, HessianModel, OptimizeSettings, SimulationSettings, optimize_gait};
use numpy::IntoPyArray;
use numpy::ndarray::Array1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::gait::PyGait;
use crate::optimal::PyOptimalCoordinates;
use crate::simulate::{trajectory, v3};
use crate::system::interruptible;

/// Optimises a gait in the coordinates `coords`; every setting left `None`
/// keeps the core's default (those of `geoswim optimize`). Returns a dict
/// (see `geoswim.OptimalGaitResult`).
#[pyfunction]
#[pyo3(signature = (coords, objective, direction, *, seed=None, order=None, max_iterations=None,
    gradient_tolerance=None, initial_radius=None, min_radius=None, panels=None,
    amplitude_fraction=None, hessian=None, cost_budget=None, unconstrained=false, simulation_tolerance=None))]
pub fn optimize<'py>(
    py: Python<'py>,
    coords: PyRef<'py, PyOptimalCoordinates>,
    objective: String,
    direction: String,
    seed: Option<PyRef<'py, PyGait>>,
    order: Option<usize>,
    max_iterations: Option<usize>,
    gradient_tolerance: Option<f64>,
    initial_radius: Option<f64>,
    min_radius: Option<f64>,
    panels: Option<usize>,
    amplitude_fraction: Option<f64>,
    hessian: Option<String>,
    cost_budget: Option<f64>,
    unconstrained: bool,
    simulation_tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut s = OptimizeSettings::default();
    if let Some(v) = order {
        s.order = v;
    }
    if let Some(v) = max_iterations {
        s.max_iterations = v;
    }
    if let Some(v) = gradient_tolerance {
        s.gradient_tolerance = v;
    }
    if let Some(v) = initial_radius {
        s.initial_radius = v;
    }
    if let Some(v) = min_radius {
        s.min_radius = v;
    }
    if let Some(v) = panels {
        s.panels = v;
    }
    if let Some(v) = amplitude_fraction {
        s.amplitude_fraction = v;
    }
    if let Some(h) = hessian {
        s.hessian = match h.trim().to_ascii_lowercase().as_str() {
            "differences" => HessianModel::Differences,
            "bfgs" => HessianModel::Bfgs,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "unknown hessian model '{h}' (known: differences, bfgs)"
                )));
            }
        };
    }
    s.cost_budget = match (cost_budget, unconstrained) {
        (Some(_), true) => {
            return Err(PyValueError::new_err(
                "cost_budget and unconstrained=True exclude each other",
            ));
        }
        (Some(l), false) => CostBudget::Length(l),
        (None, true) => CostBudget::Unconstrained,
        (None, false) => CostBudget::Seed,
    };
    if let Some(t) = simulation_tolerance {
        s.simulation = SimulationSettings {
            tolerance: t,
            ..s.simulation
        };
    }
    let coords = coords.shared();
    let seed = seed.map(|g| g.inner().clone());
    let r = interruptible(py, move || {
        optimize_gait(&coords, &objective, &direction, seed.as_ref(), &s)
    })?;
    let out = PyDict::new(py);
    out.set_item("gait", PyGait::new(r.gait.clone())?)?;
    out.set_item("objective", r.objective.name())?;
    out.set_item("direction", r.direction.name())?;
    out.set_item("sense", r.sense)?;
    out.set_item("cost_budget", r.cost_budget)?;
    out.set_item("unconstrained", r.unconstrained)?;
    out.set_item("status", r.status.name())?;
    out.set_item("iterations", r.iterations)?;
    out.set_item("evaluations", r.evaluations)?;
    out.set_item("gradient_norm", r.gradient_norm)?;
    out.set_item(
        "history",
        Array1::from_vec(r.history.clone()).into_pyarray(py),
    )?;
    out.set_item("surrogate_objective", r.surrogate.objective)?;
    out.set_item("surrogate_cbvi", v3(py, &r.surrogate.displacement))?;
    out.set_item("surrogate_cost", r.surrogate.cost)?;
    out.set_item("displacement_optimal", v3(py, &r.displacement_optimal))?;
    out.set_item("cost", r.cost)?;
    out.set_item("efficiency", v3(py, &r.efficiency))?;
    out.set_item(
        "trajectory_optimal",
        trajectory(py, &r.simulation.trajectory),
    )?;
    Ok(out)
}

/// Optimises a gait of `system` (any number m ≥ 2 of shape variables) in its base frame
/// ([`geoswim_core::optimize_gait_body`]: the exact net displacement of one period, per unit
/// cost for `efficiency`) inside the box `range` (one (lo, hi) pair per shape variable, default
/// the system's window). Settings left `None` keep the core's defaults. Returns a dict (see
/// `geoswim.BodyOptimalGaitResult`).
#[pyfunction]
#[pyo3(signature = (system, objective, direction, *, seed=None, range=None, order=None,
    max_iterations=None, gradient_tolerance=None, initial_radius=None, panels=None,
    amplitude_fraction=None, cost_budget=None, simulation_tolerance=None))]
pub fn optimize_body<'py>(
    py: Python<'py>,
    system: PyRef<'py, crate::system::PySystem>,
    objective: String,
    direction: String,
    seed: Option<PyRef<'py, PyGait>>,
    range: Option<Vec<(f64, f64)>>,
    order: Option<usize>,
    max_iterations: Option<usize>,
    gradient_tolerance: Option<f64>,
    initial_radius: Option<f64>,
    panels: Option<usize>,
    amplitude_fraction: Option<f64>,
    cost_budget: Option<f64>,
    simulation_tolerance: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut s = OptimizeSettings::default();
    if let Some(v) = order {
        s.order = v;
    }
    if let Some(v) = max_iterations {
        s.max_iterations = v;
    }
    if let Some(v) = gradient_tolerance {
        s.gradient_tolerance = v;
    }
    if let Some(v) = initial_radius {
        s.initial_radius = v;
    }
    if let Some(v) = panels {
        s.panels = v;
    }
    if let Some(v) = amplitude_fraction {
        s.amplitude_fraction = v;
    }
    if let Some(l) = cost_budget {
        s.cost_budget = CostBudget::Length(l);
    }
    if let Some(t) = simulation_tolerance {
        s.simulation = SimulationSettings {
            tolerance: t,
            ..s.simulation
        };
    }
    let objective: geoswim_core::Objective = objective.parse().map_err(crate::errors::core_err)?;
    let direction: geoswim_core::Direction = direction.parse().map_err(crate::errors::core_err)?;
    let system = system.inner().clone();
    let ranges = range.unwrap_or_else(|| system.default_range());
    let seed = seed.map(|g| g.inner().clone());
    let r = interruptible(py, move || {
        geoswim_core::optimize_gait_body(&system, &ranges, objective, direction, &s, seed.as_ref())
    })?;
    let out = PyDict::new(py);
    out.set_item("gait", PyGait::new(r.gait.clone())?)?;
    out.set_item("objective", r.objective.name())?;
    out.set_item("direction", r.direction.name())?;
    out.set_item("sense", r.sense)?;
    out.set_item("cost_budget", r.cost_budget)?;
    out.set_item("status", r.status.name())?;
    out.set_item("iterations", r.iterations)?;
    out.set_item("evaluations", r.evaluations)?;
    out.set_item("gradient_norm", r.gradient_norm)?;
    out.set_item("relative_gradient", r.relative_gradient)?;
    out.set_item("bound_active", r.bound_active)?;
    out.set_item(
        "history",
        Array1::from_vec(r.history.clone()).into_pyarray(py),
    )?;
    out.set_item("steps", r.steps)?;
    out.set_item("objective_fixed_steps", r.objective_fixed_steps)?;
    out.set_item("displacement", v3(py, &r.displacement))?;
    out.set_item("cost", r.cost)?;
    out.set_item("efficiency", v3(py, &r.efficiency))?;
    out.set_item("trajectory", trajectory(py, &r.simulation.trajectory))?;
    Ok(out)
}
