//! Shape spaces of m ≠ 2 dimensions in Python (issue 18): the native `OptimalCoordinatesNd`
//! class ([`geoswim_core::OptimalCoordinatesNd`]), `simulate_nd` (a base-frame simulation and
//! its optimal-coordinate view, [`geoswim_core::OptimalFrameMotion`]) and `connection_grid_nd`
//! (the N^m grid of A, M and every pair's CCF, or a 2-D slice of it, in body or optimal
//! coordinates — the arrays of `geoswim connection --grid N [--slice I,J]`).

use std::sync::Arc;

use geoswim_core::{OptimalCoordinatesNd, ShapeGrid, nodes_within_budget};
use numpy::ndarray::{Array1, ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayDyn, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arrays::{pairs_array, trajectory, v3};
use crate::errors::internal_err;
use crate::gait::PyGait;
use crate::optimal::reduce_coords;
use crate::point::{beta_method, connection_method};
use crate::simulate::settings_of;
use crate::system::{PySystem, at_shape, detached, interruptible};

/// Minimum-perturbation coordinates of m ≠ 2 shape variables (native class; use
/// `geoswim.OptimalCoordinates`).
#[pyclass(name = "OptimalCoordinatesNd", module = "geoswim._geoswim", frozen)]
pub struct PyOptimalCoordinatesNd {
    inner: Arc<OptimalCoordinatesNd>,
    ranges: Vec<(f64, f64)>,
}

impl PyOptimalCoordinatesNd {
    fn system(&self) -> PyResult<&geoswim_core::System> {
        self.inner
            .system()
            .ok_or_else(|| internal_err("m-D optimal coordinates without a system"))
    }
}

beta_method!(
    PyOptimalCoordinatesNd,
    "β(α) as (x, y, θ) (θ wrapped), and J_β (3, m)."
);
connection_method!(
    PyOptimalCoordinatesNd,
    "A_opt(α) = Ad_{β⁻¹} A − J_β, shape (3, m)."
);

#[pymethods]
impl PyOptimalCoordinatesNd {
    /// Solves for β on the n^m finite-element grid over `ranges` (default: the system's
    /// range). Honours Ctrl-C.
    #[new]
    #[pyo3(signature = (system, nodes=31, ranges=None))]
    fn new(
        py: Python<'_>,
        system: PyRef<'_, PySystem>,
        nodes: usize,
        ranges: Option<Vec<(f64, f64)>>,
    ) -> PyResult<Self> {
        let system = system.inner().clone();
        let ranges = ranges.unwrap_or_else(|| system.default_range());
        let given = ranges.clone();
        let inner = interruptible(py, move || {
            OptimalCoordinatesNd::from_system(&system, nodes, &ranges)
        })?;
        Ok(Self {
            inner: Arc::new(inner),
            ranges: given,
        })
    }

    /// The system.
    #[getter(system)]
    fn py_system(&self) -> PyResult<PySystem> {
        Ok(PySystem::from_core(self.system()?.clone()))
    }

    /// Nodes per axis.
    #[getter]
    fn nodes(&self) -> usize {
        self.inner.nodes()
    }

    /// The ranges as given.
    #[getter]
    fn ranges(&self) -> Vec<(f64, f64)> {
        self.ranges.clone()
    }

    /// The box, one (lo, hi) per shape variable.
    #[getter]
    fn domain(&self) -> Vec<(f64, f64)> {
        self.inner.domain()
    }

    /// The shape where β is the identity.
    #[getter]
    fn reference(&self) -> Vec<f64> {
        self.inner.reference().to_vec()
    }

    /// Nodal β, shape (n, …, n, 3) (C order, the first shape variable slowest).
    fn nodal_beta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (n, m) = (self.inner.nodes(), self.inner.n_shapes());
        let nodal = self.inner.nodal_beta();
        let flat: Vec<f64> = (0..nodal[0].len())
            .flat_map(|k| [nodal[0][k], nodal[1][k], nodal[2][k]])
            .collect();
        let dims: Vec<usize> = std::iter::repeat_n(n, m).chain([3]).collect();
        let a = ArrayD::from_shape_vec(IxDyn(&dims), flat).map_err(internal_err)?;
        Ok(a.into_pyarray(py))
    }

    /// DA_opt(α) = Ad_{β⁻¹} DA for every pair, shape (pairs, 3).
    fn ccf<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let d = at_shape(py, &alpha, |a| self.inner.ccf(a))?;
        Ok(pairs_array(py, &d))
    }

    /// Pickle support: solved again from (system, nodes, ranges).
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let me = slf.get();
        reduce_coords::<Self>(slf.py(), me.system()?.clone(), me.inner.nodes(), &me.ranges)
    }

    fn __repr__(&self) -> String {
        format!(
            "<geoswim._geoswim.OptimalCoordinatesNd '{}' ({}^{} nodes over {:?})>",
            self.inner.field().field_name(),
            self.inner.nodes(),
            self.inner.n_shapes(),
            self.ranges
        )
    }
}

/// Nodes per axis of the m-D coordinates that `simulate` builds (the CLI's rule,
/// [`nodes_within_budget`]).
#[pyfunction]
pub fn coords_nodes_nd(requested: usize, m: usize) -> usize {
    nodes_within_budget(requested, m)
}

/// The base-frame simulation of `gait` on `coords`' system and its optimal-coordinate view.
/// Returns a dict: the keys of `simulate` without coordinates, `displacement_optimal`,
/// `trajectory_optimal`, `optimal_note`.
#[pyfunction]
#[pyo3(signature = (gait, coords, *, periods, tolerance, min_steps, max_steps, trajectory_samples))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_nd<'py>(
    py: Python<'py>,
    gait: PyRef<'py, PyGait>,
    coords: PyRef<'py, PyOptimalCoordinatesNd>,
    periods: usize,
    tolerance: f64,
    min_steps: usize,
    max_steps: usize,
    trajectory_samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = settings_of(periods, tolerance, min_steps, max_steps, trajectory_samples)?;
    let system = coords.system()?.clone();
    let m = system.n_shapes();
    let oc = Arc::clone(&coords.inner);
    let gait = gait.inner().clone();
    let (r, motion) = interruptible(py, move || {
        let r = system.simulate(&gait, &settings)?;
        let motion = oc.motion(&gait, &r)?;
        Ok((r, motion))
    })?;
    let efficiency = if r.cost > 0.0 {
        r.displacement / r.cost
    } else {
        nalgebra::Vector3::zeros()
    };
    let out = PyDict::new(py);
    out.set_item("displacement", v3(py, &r.displacement))?;
    out.set_item(
        "displacement_optimal",
        Array1::from_vec(motion.displacement.to_vec()).into_pyarray(py),
    )?;
    out.set_item("bvi", v3(py, &r.bvi))?;
    out.set_item("cost", r.cost)?;
    out.set_item("efficiency", v3(py, &efficiency))?;
    out.set_item("trajectory", trajectory(py, &r.trajectory))?;
    out.set_item("trajectory_optimal", trajectory(py, &motion.trajectory))?;
    out.set_item("steps_per_period", r.steps_per_period)?;
    out.set_item("error_estimate", r.error_estimate)?;
    out.set_item("converged", r.converged)?;
    out.set_item("optimal_note", geoswim_core::optimal_nd_note(m))?;
    Ok(out)
}

/// A, M and every pair's CCF on the N^m grid over `ranges` — or, with `pair` (0-based i < j),
/// on its 2-D slice with the other variables at `fixed` ((k, value) pairs, 0-based; default the
/// full grid's middle node) — in body coordinates, or in `coords` (A_opt, DA_opt). Returns a
/// dict: `alpha` (P, m), `A` (…, 3, m), `metric` (…, m, m), `ccf` (…, pairs, 3), `ccf_pairs`
/// (pairs, 2; 1-based), `fixed` (m,).
#[pyfunction]
#[pyo3(signature = (system, n, ranges, pair=None, fixed=None, coords=None))]
pub fn connection_grid_nd<'py>(
    py: Python<'py>,
    system: PyRef<'py, PySystem>,
    n: usize,
    ranges: Vec<(f64, f64)>,
    pair: Option<(usize, usize)>,
    fixed: Option<Vec<(usize, f64)>>,
    coords: Option<PyRef<'py, PyOptimalCoordinatesNd>>,
) -> PyResult<Bound<'py, PyDict>> {
    let system = system.inner().clone();
    let m = system.n_shapes();
    if ranges.len() != m {
        return Err(PyValueError::new_err(format!(
            "range needs one (lo, hi) per shape variable ({m}), got {}",
            ranges.len()
        )));
    }
    let oc = coords.map(|c| Arc::clone(&c.inner));
    let full = detached(py, || ShapeGrid::uniform_ranges(n, &ranges))?;
    let mut held: Vec<f64> = full.axes().iter().map(|a| a[n / 2]).collect();
    let grid = match pair {
        None => {
            if fixed.is_some() {
                return Err(PyValueError::new_err("fixed needs a slice (pair)"));
            }
            let points = (0..m).try_fold(1usize, |a, _| a.checked_mul(n));
            if points.is_none_or(|p| p > 4_000_000) {
                return Err(PyValueError::new_err(format!(
                    "{n}^{m} points is more than 4,000,000; use a smaller n or a slice"
                )));
            }
            full
        }
        Some((i, j)) => {
            if m < 3 || !(i < j && j < m) {
                return Err(PyValueError::new_err(format!(
                    "a slice needs 3 or more shape variables and 0 <= i < j < {m}, got \
                     ({i}, {j}) for m = {m}"
                )));
            }
            for (k, v) in fixed.unwrap_or_default() {
                if k >= m || k == i || k == j || !v.is_finite() {
                    return Err(PyValueError::new_err(format!(
                        "fixed: shape variable {k} = {v} is not a held variable of the slice \
                         ({i}, {j}) of {m} with a finite value"
                    )));
                }
                held[k] = v;
            }
            let h = held.clone();
            detached(py, move || ShapeGrid::plane_slice(n, &ranges, (i, j), &h))?
        }
    };
    let g = grid.clone();
    let field = interruptible(py, move || match &oc {
        None => system.field(
            &g,
            geoswim_core::FieldContents {
                metric: true,
                ccf: true,
            },
            geoswim_core::Parallelism::Rayon,
            None,
        ),
        Some(oc) => oc.field_on(&g, None),
    })?;
    let points = grid.len();
    let np = m * m.saturating_sub(1) / 2;
    let dims: Vec<usize> = match pair {
        Some(_) => vec![n, n],
        None => vec![n; m],
    };
    let with = |tail: &[usize]| -> Vec<usize> { dims.iter().chain(tail).copied().collect() };
    let mut alpha = Vec::with_capacity(points * m);
    for p in 0..points {
        alpha.extend(grid.point(p));
    }
    let arr = |shape: Vec<usize>, v: Vec<f64>| -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        Ok(ArrayD::from_shape_vec(IxDyn(&shape), v)
            .map_err(internal_err)?
            .into_pyarray(py))
    };
    let mut pair_numbers = Vec::with_capacity(2 * np);
    for i in 0..m {
        for j in i + 1..m {
            pair_numbers.extend([(i + 1) as f64, (j + 1) as f64]);
        }
    }
    let out = PyDict::new(py);
    out.set_item("alpha", arr(vec![points, m], alpha)?)?;
    out.set_item("A", arr(with(&[3, m]), field.connection)?)?;
    out.set_item("metric", arr(with(&[m, m]), field.metric)?)?;
    out.set_item("ccf", arr(with(&[np, 3]), field.ccf)?)?;
    out.set_item("ccf_pairs", arr(vec![np, 2], pair_numbers)?)?;
    out.set_item("fixed", Array1::from_vec(held).into_pyarray(py))?;
    Ok(out)
}
