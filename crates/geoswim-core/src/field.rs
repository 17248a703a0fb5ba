//! Fields over shape space: what a simulation, the optimal coordinates and the optimiser read.
//!
//! A [`ConnectionSource`] gives the local connection A(α) (ξ = −A(α) α̇, rows x, y, θ) and the
//! cost metric M(α) at a shape, and the planes across which they may jump; a [`ShapeField`] is
//! a source that also checks its domain and names itself. The physical [`System`] is both; so
//! are the minimum-perturbation coordinates ([`crate::OptimalCoordinates`]) and a data-defined
//! field (geoswim-datadriven's `EmpiricalField`).

use nalgebra::{DMatrix, Matrix3xX};

use crate::error::Result;
use crate::system::System;

/// A connection and metric provider: the system's body coordinates, or any
/// other coordinates (optimal coordinates supply their own).
pub trait ConnectionSource: Sync {
    /// A and M at α.
    fn connection_and_metric(&self, alpha: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)>;
    /// Shape variables.
    fn n_shapes(&self) -> usize;
    /// Planes αᵢ = c, as (i, c), across which A or M may jump or kink; the
    /// integrator puts a step boundary at every crossing (default: none).
    fn kink_planes(&self) -> Vec<(usize, f64)> {
        Vec::new()
    }
}

impl ConnectionSource for System {
    fn connection_and_metric(&self, alpha: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
        let p = self.evaluate(alpha)?;
        Ok((p.connection, p.metric))
    }
    fn n_shapes(&self) -> usize {
        System::n_shapes(self)
    }
    fn kink_planes(&self) -> Vec<(usize, f64)> {
        System::kink_planes(self)
    }
}

/// A field over shape space that gaits, optimal coordinates and the optimiser can run on: the
/// physical [`System`], or a data-defined connection (an empirical fit). A and M come from
/// [`ConnectionSource::connection_and_metric`]; the metric M is the cost metric of
/// `cost = ∫ √(α̇ᵀ M α̇) dt` (a data-defined field must say which metric it uses).
pub trait ShapeField: ConnectionSource + Send + std::fmt::Debug {
    /// A at α.
    fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        Ok(self.connection_and_metric(alpha)?.0)
    }
    /// M at α.
    fn metric(&self, alpha: &[f64]) -> Result<DMatrix<f64>> {
        Ok(self.connection_and_metric(alpha)?.1)
    }
    /// Err unless α is a shape where the field is defined (dimension, finite, inside its
    /// domain or support).
    fn check_shape(&self, alpha: &[f64]) -> Result<()>;
    /// A name for reports.
    fn field_name(&self) -> String;
}

impl ShapeField for System {
    fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        System::connection(self, alpha)
    }
    fn metric(&self, alpha: &[f64]) -> Result<DMatrix<f64>> {
        System::metric(self, alpha)
    }
    fn check_shape(&self, alpha: &[f64]) -> Result<()> {
        System::check_shape(self, alpha)
    }
    fn field_name(&self) -> String {
        self.name()
    }
}
