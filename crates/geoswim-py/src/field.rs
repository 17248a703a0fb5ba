//! The native `EmpiricalField` class: the empirical connection as a data-defined system
//! ([`geoswim_datadriven::empirical::EmpiricalField`], docs/empirical.md "The empirical
//! connection as a system"), and what runs on it: optimal coordinates and simulation.
//!
//! A(α) is the smooth fit inside its support (Err outside, `ShapeError` naming the shape and
//! the support); DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] from the spline's exact derivatives; the
//! cost metric M is that of a physical system when one is given, else the identity.

use std::sync::Arc;

use geoswim_core::{OptimalCoordinates, ShapeField};
use geoswim_datadriven::empirical::{EmpiricalField, SmoothConnection, SmoothParts};
use numpy::ndarray::{Array1, Array2};
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{DataError, data_err};
use crate::optimal::PyOptimalCoordinates;
use crate::point::{connection_method, metric_method};
use crate::system::{PySystem, at_shape, interruptible, shape_vec};

/// A data-defined system (native class; use `geoswim.System.from_empirical`).
#[pyclass(name = "EmpiricalField", module = "geoswim._geoswim", frozen)]
pub struct PyEmpiricalField {
    inner: Arc<EmpiricalField>,
}

impl PyEmpiricalField {
    /// The shared core field.
    pub fn shared(&self) -> Arc<EmpiricalField> {
        Arc::clone(&self.inner)
    }
}

fn m3x2<'py>(py: Python<'py>, a: &[[f64; 2]; 3]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((3, 2), |(r, c)| a[r][c]).into_pyarray(py)
}

connection_method!(
    PyEmpiricalField,
    "A(α), shape (3, 2): ξ = −A α̇ (ShapeError outside the support)."
);
metric_method!(PyEmpiricalField, "The cost metric M(α), shape (2, 2).");

#[pymethods]
impl PyEmpiricalField {
    /// From the arrays of `empirical.npz` (docs/interfaces.md §9): the grid axes, the support
    /// mask (n₁·n₂ values, row-major), `smooth_basis` (lo₁, h₁, lo₂, h₂, segments),
    /// `smooth_coef` (3·p), `smooth_cov` (3·p·p), `smooth_residual_rms` (3); `metric`: the
    /// system whose power metric is the cost metric (None: the identity).
    #[staticmethod]
    #[pyo3(signature = (alpha1, alpha2, supported, basis, coef, cov, residual_rms, metric=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_parts(
        alpha1: Vec<f64>,
        alpha2: Vec<f64>,
        supported: Vec<bool>,
        basis: Vec<f64>,
        coef: Vec<f64>,
        cov: Vec<f64>,
        residual_rms: Vec<f64>,
        metric: Option<PyRef<'_, PySystem>>,
    ) -> PyResult<Self> {
        let parts = SmoothParts::from_arrays(&basis, &coef, &cov, &residual_rms)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let smooth = SmoothConnection::from_parts(&parts).map_err(data_err)?;
        let field = EmpiricalField::from_parts(
            smooth,
            alpha1,
            alpha2,
            supported,
            metric.map(|m| m.inner().clone()),
        )
        .map_err(data_err)?;
        Ok(Self {
            inner: Arc::new(field),
        })
    }

    /// The name for reports, e.g. "empirical (metric of piecewise)".
    #[getter]
    fn name(&self) -> String {
        self.inner.field_name()
    }

    /// The metric's system, if any.
    #[getter]
    fn metric_system(&self) -> Option<PySystem> {
        self.inner.metric_system().cloned().map(PySystem::from_core)
    }

    /// The support in words (supported nodes, their span, the largest supported rectangle).
    #[getter]
    fn support(&self) -> String {
        self.inner.describe_support()
    }

    /// The largest rectangle of supported cells, [(lo₁, hi₁), (lo₂, hi₂)], or None.
    #[getter]
    fn supported_rectangle(&self) -> Option<Vec<(f64, f64)>> {
        self.inner.supported_rectangle().map(|r| r.to_vec())
    }

    /// Whether α lies inside the support.
    fn inside(&self, alpha: PyArrayLike1<'_, f64, AllowTypeChange>) -> bool {
        let a = shape_vec(&alpha);
        a.len() == 2 && self.inner.inside([a[0], a[1]])
    }

    /// A, its standard errors, DA and its standard errors at α, as a dict of arrays
    /// (`A` (3, 2), `A_stderr` (3, 2), `ccf` (3,), `ccf_stderr` (3,)).
    fn value<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let v = at_shape(py, &alpha, |a| {
            self.inner.check_shape(a)?;
            self.inner.value([a[0], a[1]])
        })?;
        let out = PyDict::new(py);
        out.set_item("A", m3x2(py, &v.a))?;
        out.set_item("A_stderr", m3x2(py, &v.a_stderr))?;
        out.set_item("ccf", Array1::from_vec(v.ccf.to_vec()).into_pyarray(py))?;
        out.set_item(
            "ccf_stderr",
            Array1::from_vec(v.ccf_stderr.to_vec()).into_pyarray(py),
        )?;
        Ok(out)
    }

    /// Minimum-perturbation coordinates of the field over `ranges` (default: the largest
    /// supported rectangle). Honours Ctrl-C.
    #[pyo3(signature = (nodes=31, ranges=None))]
    fn optimal_coordinates(
        &self,
        py: Python<'_>,
        nodes: usize,
        ranges: Option<Vec<(f64, f64)>>,
    ) -> PyResult<PyOptimalCoordinates> {
        let ranges = match ranges {
            Some(r) => r,
            None => match self.inner.supported_rectangle() {
                Some(r) => r.to_vec(),
                None => {
                    return Err(DataError::new_err(format!(
                        "the empirical connection has no supported region ({})",
                        self.inner.describe_support()
                    )));
                }
            },
        };
        let given = ranges.clone();
        let field: Arc<dyn ShapeField> = self.inner.clone();
        let oc = interruptible(py, move || {
            OptimalCoordinates::from_field(field, nodes, &ranges)
        })?;
        Ok(PyOptimalCoordinates::from_shared(Arc::new(oc), given))
    }
}
