//! The native `Gait` class: a thin shell over [`geoswim_core::Gait`].
//!
//! A gait is a closed shape path α(t) with period 1 (docs/physics.md §4). Its
//! dictionary form ([`gait_dict`]) is the JSON object the CLI prints under
//! `"gait"` (serde's form of the core enum: a `"type"` key in kebab-case and
//! the variant's fields), with every float carried exactly.

use geoswim_core::Gait;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike1};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::errors::core_err;
use crate::system::detached;

/// A closed periodic shape path α(t), t ∈ [0, 1) (native class; use `geoswim.Gait`).
#[pyclass(name = "Gait", module = "geoswim._geoswim", frozen)]
#[derive(Clone)]
pub struct PyGait {
    inner: Gait,
}

impl PyGait {
    /// The wrapped core gait.
    pub fn inner(&self) -> &Gait {
        &self.inner
    }

    /// Wraps a core gait, validating it (an invalid gait is a ConfigError).
    pub fn new(inner: Gait) -> PyResult<Self> {
        inner.validate().map_err(core_err)?;
        Ok(Self { inner })
    }
}

/// The dict of a gait: the CLI's JSON object of it (serde's layout).
pub fn gait_dict<'py>(py: Python<'py>, gait: &Gait) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match gait {
        Gait::Circle { center, radius } => {
            d.set_item("type", "circle")?;
            d.set_item("center", center.to_vec())?;
            d.set_item("radius", radius)?;
        }
        Gait::Ellipse { center, axes, tilt } => {
            d.set_item("type", "ellipse")?;
            d.set_item("center", center.to_vec())?;
            d.set_item("axes", axes.to_vec())?;
            d.set_item("tilt", tilt)?;
        }
        Gait::Polygon { points, order } => {
            d.set_item("type", "polygon")?;
            let pts = PyList::empty(py);
            for p in points {
                pts.append(p.to_vec())?;
            }
            d.set_item("points", pts)?;
            d.set_item("order", order)?;
        }
        Gait::EllipseSweep {
            center,
            axes,
            diagonal_axes,
            loops,
        } => {
            d.set_item("type", "ellipse-sweep")?;
            d.set_item("center", center.to_vec())?;
            d.set_item("axes", axes.to_vec())?;
            d.set_item("diagonal_axes", diagonal_axes.to_vec())?;
            d.set_item("loops", loops)?;
        }
        Gait::Fourier { mean, cos, sin } => {
            d.set_item("type", "fourier")?;
            d.set_item("mean", mean.clone())?;
            d.set_item("cos", cos.clone())?;
            d.set_item("sin", sin.clone())?;
        }
    }
    Ok(d)
}

#[pymethods]
impl PyGait {
    /// α = c + R (cos 2πt, sin 2πt): counter-clockwise from angle 0.
    #[staticmethod]
    fn circle(center: [f64; 2], radius: f64) -> PyResult<Self> {
        Self::new(Gait::circle(center, radius))
    }

    /// α = c + Rot(tilt) (a cos 2πt, b sin 2πt), tilt in radians.
    #[staticmethod]
    fn ellipse(center: [f64; 2], axes: [f64; 2], tilt: f64) -> PyResult<Self> {
        Self::new(Gait::Ellipse { center, axes, tilt })
    }

    /// αᵢ(t) = meanᵢ + Σₙ cos[i][n−1] cos 2πnt + sin[i][n−1] sin 2πnt.
    #[staticmethod]
    fn fourier(mean: Vec<f64>, cos: Vec<Vec<f64>>, sin: Vec<Vec<f64>>) -> PyResult<Self> {
        Self::new(Gait::Fourier { mean, cos, sin })
    }

    /// The closed polygon through `points` (constant speed), or its Fourier
    /// series truncated at `order` harmonics.
    #[staticmethod]
    #[pyo3(signature = (points, order=None))]
    fn polygon(points: Vec<[f64; 2]>, order: Option<usize>) -> PyResult<Self> {
        Self::new(Gait::Polygon { points, order })
    }

    /// The ellipse sweep of thesis §4.1.
    #[staticmethod]
    fn ellipse_sweep(
        center: [f64; 2],
        axes: [f64; 2],
        diagonal_axes: [f64; 2],
        loops: usize,
    ) -> PyResult<Self> {
        Self::new(Gait::EllipseSweep {
            center,
            axes,
            diagonal_axes,
            loops,
        })
    }

    /// A boustrophedon over [lo₁, hi₁] × [lo₂, hi₂] (a polygon).
    #[staticmethod]
    fn lawnmower(lo: [f64; 2], hi: [f64; 2], lanes: usize) -> PyResult<Self> {
        Self::new(Gait::lawnmower(lo, hi, lanes))
    }

    /// Number of shape variables m the gait moves.
    #[getter]
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    /// α(t) and α̇(t) at every t, each of shape (len(t), m).
    fn sample<'py>(
        &self,
        py: Python<'py>,
        t: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let t: Vec<f64> = t.as_array().iter().copied().collect();
        let m = self.inner.dim();
        let (alpha, rate) = detached(py, || {
            let mut alpha = Array2::zeros((t.len(), m));
            let mut rate = Array2::zeros((t.len(), m));
            for (k, &tk) in t.iter().enumerate() {
                let (a, d) = self.inner.sample(tk);
                for i in 0..m {
                    alpha[(k, i)] = a[i];
                    rate[(k, i)] = d[i];
                }
            }
            Ok((alpha, rate))
        })?;
        let alpha: Bound<'py, PyArray2<f64>> = alpha.into_pyarray(py);
        let rate: Bound<'py, PyArray2<f64>> = rate.into_pyarray(py);
        PyTuple::new(py, [alpha.into_any(), rate.into_any()])
    }

    /// The same path run backwards, α'(t) = α(−t), as a Fourier series.
    fn reversed(&self) -> PyResult<Self> {
        Self::new(self.inner.reversed())
    }

    /// The gait as a Fourier series (exact for circles, ellipses, Fourier
    /// series and smoothed polygons; 32 harmonics otherwise).
    fn to_fourier(&self) -> PyResult<Self> {
        Self::new(self.inner.to_fourier())
    }

    /// The CLI's JSON object of the gait, as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        gait_dict(py, &self.inner)
    }

    /// Gaits are equal when their kinds and parameters are equal.
    fn __eq__(&self, other: PyRef<'_, Self>) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!("<geoswim._geoswim.Gait {:?}>", self.inner)
    }
}
