//! What `geoswim empirical` reports and Python's `geoswim.empirical(...)` returns, as typed
//! results (docs/interfaces.md §6): the planar analysis ([`analyse`]: the fits, the data's
//! optimal coordinates, the comparison with a model, the arrays of `empirical.npz`), the
//! comparisons ([`ModelComparison`], [`OptimalComparison`]) and the summary of
//! `empirical.json` ([`EmpiricalSummary`], planar and m-D: [`crate::empirical_nd`] fits the
//! latter).
//!
//! The summaries' fields are declared in alphabetical order: `empirical.json` has always had
//! its keys sorted, and a summary's `Serialize` is that file byte for byte (nested results of
//! other modules, e.g. [`crate::empirical::HoldoutSummary`], are serialised through
//! [`serde_json::Value`], which sorts their keys too).

mod compare;
mod planar;
mod summary;

pub use compare::{ModelComparison, ModelFields, OptimalComparison, median_finite};
pub use planar::{EmpiricalAnalysis, SmoothAnalysis, analyse};
pub use summary::{
    CostOfDimension, EmpiricalSummary, GridSummary, HoldoutReport, KnnSummary, LogSummary,
    OptimalReport, OptimalSummary, SettingsSummary, SmoothSummary, UnsupportedSummary, method_name,
};

use serde::{Serialize, Serializer};

/// Serialises `v` through [`serde_json::Value`]: every object's keys sorted, as
/// `empirical.json` has them.
pub(crate) fn sorted<T: Serialize, S: Serializer>(v: &T, s: S) -> Result<S::Ok, S::Error> {
    serde_json::to_value(v)
        .map_err(serde::ser::Error::custom)?
        .serialize(s)
}

/// The data of one array of `empirical.npz`.
#[derive(Debug, Clone, PartialEq)]
pub enum ArrayData {
    /// 64-bit floats.
    F64(Vec<f64>),
    /// Booleans (NumPy `bool`).
    Bool(Vec<bool>),
}

/// One array of `empirical.npz`: name, shape and row-major data.
#[derive(Debug, Clone, PartialEq)]
pub struct NpzArray {
    /// The array's name in the archive.
    pub name: String,
    /// Its shape.
    pub shape: Vec<usize>,
    /// Its data (C order).
    pub data: ArrayData,
}

impl NpzArray {
    /// A float array.
    pub fn f64(name: impl Into<String>, shape: &[usize], data: Vec<f64>) -> Self {
        NpzArray {
            name: name.into(),
            shape: shape.to_vec(),
            data: ArrayData::F64(data),
        }
    }

    /// A boolean array.
    pub fn bool(name: impl Into<String>, shape: &[usize], data: Vec<bool>) -> Self {
        NpzArray {
            name: name.into(),
            shape: shape.to_vec(),
            data: ArrayData::Bool(data),
        }
    }
}
