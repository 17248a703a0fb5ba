//! The point methods every native field class shares, written once: `connection(alpha)`,
//! `metric(alpha)` and `beta(alpha)` of `System`, `EmpiricalField`, `OptimalCoordinates` and
//! `OptimalCoordinatesNd`. Each macro adds one `#[pymethods]` block to a class (pyo3's
//! `multiple-pymethods` feature), calling the class's `self.inner.<method>(α)` through
//! [`at_shape`](crate::system::at_shape), so α is checked (length, finite) the same way
//! everywhere and a failure is the same `ShapeError`.

/// `connection(alpha)`: `self.inner.connection(α)` (a 3×m matrix) as a (3, m) array.
macro_rules! connection_method {
    ($class:ty, $doc:literal) => {
        #[pyo3::pymethods]
        impl $class {
            #[doc = $doc]
            fn connection<'py>(
                &self,
                py: pyo3::Python<'py>,
                alpha: numpy::PyArrayLike1<'py, f64, numpy::AllowTypeChange>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray2<f64>>> {
                let a = crate::system::at_shape(py, &alpha, |a| self.inner.connection(a))?;
                Ok(crate::arrays::m3x(py, &a))
            }
        }
    };
}

/// `metric(alpha)`: `self.inner.metric(α)` (an m×m matrix) as an (m, m) array.
macro_rules! metric_method {
    ($class:ty, $doc:literal) => {
        #[pyo3::pymethods]
        impl $class {
            #[doc = $doc]
            fn metric<'py>(
                &self,
                py: pyo3::Python<'py>,
                alpha: numpy::PyArrayLike1<'py, f64, numpy::AllowTypeChange>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, numpy::PyArray2<f64>>> {
                let m = crate::system::at_shape(py, &alpha, |a| self.inner.metric(a))?;
                Ok(crate::arrays::matrix(py, &m))
            }
        }
    };
}

/// `beta(alpha)`: `self.inner.beta(α)` = (β, J_β) as the tuple ((x, y, θ), (3, m) array).
macro_rules! beta_method {
    ($class:ty, $doc:literal) => {
        #[pyo3::pymethods]
        impl $class {
            #[doc = $doc]
            fn beta<'py>(
                &self,
                py: pyo3::Python<'py>,
                alpha: numpy::PyArrayLike1<'py, f64, numpy::AllowTypeChange>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, pyo3::types::PyTuple>> {
                use pyo3::IntoPyObject as _;
                let (pose, j) = crate::system::at_shape(py, &alpha, |a| self.inner.beta(a))?;
                let pose = crate::arrays::v3(py, &geoswim_core::se2::coordinates(&pose));
                (pose, crate::arrays::m3x(py, &j)).into_pyobject(py)
            }
        }
    };
}

pub(crate) use {beta_method, connection_method, metric_method};
