//! `optimize`: the gait of maximum efficiency or displacement ([`geoswim_core::optimize_gait`]).

use geoswim_core::{
    BodyOptimizationReport, CostBudget, Direction, GaitOptimizer, HessianModel, Objective,
    OptimizationReport, OptimizeSettings,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::trajectory;
use crate::errors::core_err;
use crate::gait::PyGait;
use crate::optimal::PyOptimalCoordinates;
use crate::simulate::json_text;
use crate::system::interruptible_observed;

/// The objective and direction of a call, parsed once from their text.
fn target(objective: &str, direction: &str) -> PyResult<(Objective, Direction)> {
    Ok((
        objective.parse().map_err(core_err)?,
        direction.parse().map_err(core_err)?,
    ))
}

/// Optimises a gait in the coordinates `coords`; every setting left `None`
/// keeps the core's default (those of `geoswim optimize`). Returns a dict: `report` (JSON
/// text of [`OptimizationReport`]: the CLI's `optimize --json` object, with `support` when
/// given), `gait` (the optimal gait), `sense` and `trajectory_optimal` (see
/// `geoswim.OptimalGaitResult`).
#[pyfunction]
#[pyo3(signature = (coords, objective, direction, *, seed=None, order=None, max_iterations=None,
    gradient_tolerance=None, initial_radius=None, min_radius=None, panels=None,
    amplitude_fraction=None, hessian=None, cost_budget=None, unconstrained=false, simulation_tolerance=None,
    support=None))]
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
    support: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let (objective, direction) = target(&objective, &direction)?;
    let mut s = OptimizeSettings::default();
    set(&mut s.order, order);
    set(&mut s.max_iterations, max_iterations);
    set(&mut s.gradient_tolerance, gradient_tolerance);
    set(&mut s.initial_radius, initial_radius);
    set(&mut s.min_radius, min_radius);
    set(&mut s.panels, panels);
    set(&mut s.amplitude_fraction, amplitude_fraction);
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
    set(&mut s.simulation.tolerance, simulation_tolerance);
    let coords = coords.shared();
    let seed = seed.map(|g| g.inner().clone());
    let (r, report) = interruptible_observed(py, None, move |observer| {
        let r = GaitOptimizer::new(&coords, objective, direction, &s)?
            .run_observed(seed.as_ref(), observer)?;
        let mut report = OptimizationReport::new(coords.field().field_name(), &coords, &r);
        if let Some(support) = support {
            report = report.with_support(support);
        }
        Ok((r, report))
    })?;
    let out = PyDict::new(py);
    out.set_item("report", json_text(&report)?)?;
    out.set_item("gait", PyGait::new(r.gait.clone())?)?;
    out.set_item("sense", r.sense)?;
    out.set_item(
        "trajectory_optimal",
        trajectory(py, &r.simulation.trajectory),
    )?;
    Ok(out)
}

/// Overrides `setting` with `value` when one is given.
fn set<T>(setting: &mut T, value: Option<T>) {
    if let Some(v) = value {
        *setting = v;
    }
}

/// Optimises a gait of `system` (any number m ≥ 2 of shape variables) in its base frame
/// ([`geoswim_core::optimize_gait_body`]: the exact net displacement of one period, per unit
/// cost for `efficiency`) inside the box `range` (one (lo, hi) pair per shape variable, default
/// the system's window). Settings left `None` keep the core's defaults. Returns a dict:
/// `report` (JSON text of [`BodyOptimizationReport`], the CLI's m ≠ 2 `optimize --json`
/// object), `gait`, `sense` and `trajectory` (see `geoswim.BodyOptimalGaitResult`).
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
    let (objective, direction) = target(&objective, &direction)?;
    let mut s = OptimizeSettings::default();
    set(&mut s.order, order);
    set(&mut s.max_iterations, max_iterations);
    set(&mut s.gradient_tolerance, gradient_tolerance);
    set(&mut s.initial_radius, initial_radius);
    set(&mut s.panels, panels);
    set(&mut s.amplitude_fraction, amplitude_fraction);
    if let Some(l) = cost_budget {
        s.cost_budget = CostBudget::Length(l);
    }
    set(&mut s.simulation.tolerance, simulation_tolerance);
    let system = system.inner().clone();
    let ranges = range.unwrap_or_else(|| system.default_range());
    let seed = seed.map(|g| g.inner().clone());
    let (r, report) = interruptible_observed(py, None, move |observer| {
        let r = geoswim_core::BodyGaitOptimizer::new(&system, &ranges, objective, direction, &s)?
            .run_observed(seed.as_ref(), observer)?;
        let report = BodyOptimizationReport::new(system.name(), system.n_shapes(), &ranges, &r);
        Ok((r, report))
    })?;
    let out = PyDict::new(py);
    out.set_item("report", json_text(&report)?)?;
    out.set_item("gait", PyGait::new(r.gait.clone())?)?;
    out.set_item("sense", r.sense)?;
    out.set_item("trajectory", trajectory(py, &r.simulation.trajectory))?;
    Ok(out)
}
