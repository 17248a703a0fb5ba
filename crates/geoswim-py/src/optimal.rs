//! The native `OptimalCoordinates` class: minimum-perturbation coordinates
//! β(α) of a two-shape system ([`geoswim_core::OptimalCoordinates`]).
//!
//! g_opt = g β(α); A_opt = Ad_{β⁻¹} A − J_β (J_β column i = β⁻¹ ∂β/∂αᵢ).

use std::sync::Arc;

use geoswim_core::se2::coordinates;
use geoswim_core::{OptimalCoordinates, ShapeGrid};
use numpy::ndarray::{Array3, Array4};
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray3, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use rayon::prelude::*;

use crate::arrays::{mesh, v3};
use crate::errors::internal_err;
use crate::gait::PyGait;
use crate::point::{beta_method, connection_method};
use crate::system::{PySystem, at_shape, interruptible};

/// Minimum-perturbation coordinates (native class; use `geoswim.OptimalCoordinates`).
#[pyclass(name = "OptimalCoordinates", module = "geoswim._geoswim", frozen)]
pub struct PyOptimalCoordinates {
    inner: Arc<OptimalCoordinates>,
    /// The ranges as given (the domain is rebuilt from them when unpickled).
    ranges: Vec<(f64, f64)>,
}

impl PyOptimalCoordinates {
    /// The shared core coordinates.
    pub fn shared(&self) -> Arc<OptimalCoordinates> {
        Arc::clone(&self.inner)
    }

    /// Wraps solved coordinates (`ranges` as given, for pickling).
    pub(crate) fn from_shared(inner: Arc<OptimalCoordinates>, ranges: Vec<(f64, f64)>) -> Self {
        Self { inner, ranges }
    }

    /// The physical system of the coordinates (a data-defined field has none).
    pub fn core_system(&self) -> PyResult<geoswim_core::System> {
        self.inner.system().cloned().ok_or_else(|| {
            pyo3::exceptions::PyValueError::new_err(format!(
                "these optimal coordinates belong to the data-defined field '{}', not to a system",
                self.inner.field().field_name()
            ))
        })
    }
}

beta_method!(
    PyOptimalCoordinates,
    "β(α) as (x, y, θ), and its body-velocity Jacobian J_β (3, 2)."
);
connection_method!(
    PyOptimalCoordinates,
    "A_opt(α) = Ad_{β⁻¹} A − J_β, shape (3, 2)."
);

#[pymethods]
impl PyOptimalCoordinates {
    /// Solves for β on an n×n finite-element grid over `ranges` (default:
    /// the system's default range). Honours Ctrl-C.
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
        let inner = interruptible(py, move || OptimalCoordinates::new(&system, nodes, &ranges))?;
        Ok(Self {
            inner: Arc::new(inner),
            ranges: given,
        })
    }

    /// The system.
    #[getter]
    fn system(&self) -> PyResult<PySystem> {
        Ok(PySystem::from_core(self.core_system()?))
    }

    /// Nodes per axis of the finite-element grid.
    #[getter]
    fn nodes(&self) -> usize {
        self.inner.nodes()
    }

    /// The ranges the coordinates were solved over, as given.
    #[getter]
    fn ranges(&self) -> Vec<(f64, f64)> {
        self.ranges.clone()
    }

    /// The domain, one (lo, hi) per shape variable (lo + h (n − 1) for hi).
    #[getter]
    fn domain(&self) -> Vec<(f64, f64)> {
        self.inner.domain().to_vec()
    }

    /// The shape where β is the identity.
    #[getter]
    fn reference(&self) -> (f64, f64) {
        let r = self.inner.reference();
        (r[0], r[1])
    }

    /// Nodal values of β, shape (n, n, 3): [i, j] at (axis1[i], axis2[j]), last axis (x, y, θ).
    fn nodal_beta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let n = self.inner.nodes();
        let nodal = self.inner.nodal_beta();
        Array3::from_shape_fn((n, n, 3), |(i, j, c)| nodal[c][i * n + j]).into_pyarray(py)
    }

    /// DA_opt(α), shape (3,).
    fn ccf<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let d = at_shape(py, &alpha, |a| self.inner.ccf(a))?;
        Ok(v3(py, &d))
    }

    /// The corrected BVI ∬ w(α) DA_opt dα (w the winding number of the gait), shape (3,).
    fn corrected_bvi<'py>(
        &self,
        py: Python<'py>,
        gait: PyRef<'py, PyGait>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let gait = gait.inner().clone();
        let coords = self.shared();
        let d = interruptible(py, move || coords.corrected_bvi(&gait))?;
        Ok(v3(py, &d))
    }

    /// β, A_opt and DA_opt on an n×n uniform grid over `ranges` (default:
    /// the domain), every point computed independently in parallel.
    ///
    /// Returns a dict: `alpha1`, `alpha2` (n, n), `beta` (n, n, 3),
    /// `A` (n, n, 3, 2), `ccf` (n, n, 3).
    #[pyo3(signature = (n, ranges=None))]
    fn grid<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        ranges: Option<Vec<(f64, f64)>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        if n < 2 {
            return Err(PyValueError::new_err(format!(
                "a grid needs n >= 2 points per axis, got {n}"
            )));
        }
        let ranges = ranges.unwrap_or_else(|| self.inner.domain().to_vec());
        if ranges.len() != 2 {
            return Err(PyValueError::new_err(format!(
                "range needs one (lo, hi) per shape variable (2), got {}",
                ranges.len()
            )));
        }
        let coords = self.shared();
        let (ax1, ax2, points) = interruptible(py, move || {
            let grid = ShapeGrid::uniform_ranges(n, &ranges)?;
            let (ax1, ax2) = (grid.axes()[0].clone(), grid.axes()[1].clone());
            let points: Vec<geoswim_core::Result<_>> = (0..n * n)
                .into_par_iter()
                .map(|k| {
                    let alpha = [ax1[k / n], ax2[k % n]];
                    let (pose, _) = coords.beta(&alpha)?;
                    let a = coords.connection(&alpha)?;
                    let d = coords.ccf(&alpha)?;
                    Ok((coordinates(&pose), a, d))
                })
                .collect();
            let points = points
                .into_iter()
                .collect::<geoswim_core::Result<Vec<_>>>()?;
            Ok((ax1, ax2, points))
        })?;
        let mut beta = Array3::zeros((n, n, 3));
        let mut a = Array4::zeros((n, n, 3, 2));
        let mut ccf = Array3::zeros((n, n, 3));
        for (k, (b, ak, d)) in points.iter().enumerate() {
            let (i, j) = (k / n, k % n);
            for r in 0..3 {
                beta[(i, j, r)] = b[r];
                ccf[(i, j, r)] = d[r];
                if ak.ncols() != 2 {
                    return Err(internal_err("A_opt without two columns"));
                }
                for c in 0..2 {
                    a[(i, j, r, c)] = ak[(r, c)];
                }
            }
        }
        let (alpha1, alpha2) = mesh(py, &ax1, &ax2);
        let out = PyDict::new(py);
        out.set_item("alpha1", alpha1)?;
        out.set_item("alpha2", alpha2)?;
        out.set_item("beta", beta.into_pyarray(py))?;
        out.set_item("A", a.into_pyarray(py))?;
        out.set_item("ccf", ccf.into_pyarray(py))?;
        Ok(out)
    }

    /// Pickle support: solved again from (system, nodes, ranges) — the
    /// solution is deterministic, so the copy is equal bit for bit.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let me = slf.get();
        reduce_coords::<Self>(slf.py(), me.core_system()?, me.inner.nodes(), &me.ranges)
    }

    fn __repr__(&self) -> String {
        format!(
            "<geoswim._geoswim.OptimalCoordinates '{}' ({n}×{n} nodes over {:?})>",
            self.inner.field().field_name(),
            self.ranges,
            n = self.inner.nodes()
        )
    }
}

/// Pickle support of both coordinate classes: `(cls, (system, nodes, ranges))`, so unpickling
/// solves the coordinates again (deterministic, so the copy is equal bit for bit).
pub(crate) fn reduce_coords<'py, T: pyo3::PyTypeInfo>(
    py: Python<'py>,
    system: geoswim_core::System,
    nodes: usize,
    ranges: &[(f64, f64)],
) -> PyResult<Bound<'py, PyTuple>> {
    let system = Bound::new(py, PySystem::from_core(system))?;
    let args = PyTuple::new(
        py,
        [
            system.into_any(),
            nodes.into_pyobject(py)?.into_any(),
            ranges.to_vec().into_pyobject(py)?.into_any(),
        ],
    )?;
    PyTuple::new(py, [py.get_type::<T>().into_any(), args.into_any()])
}
