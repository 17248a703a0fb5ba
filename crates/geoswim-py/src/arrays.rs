//! Core values as new NumPy arrays, shared by the native classes and functions: every array
//! returned is owned and C-contiguous (never a view of Rust memory).

use nalgebra::{DMatrix, Matrix3xX, Vector3};
use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;

/// A vector (x, y, θ) as shape (3,).
pub(crate) fn v3<'py>(py: Python<'py>, v: &Vector3<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(vec![v.x, v.y, v.z]).into_pyarray(py)
}

/// A 3×m matrix (a connection A, a Jacobian J_β) as shape (3, m).
pub(crate) fn m3x<'py>(py: Python<'py>, a: &Matrix3xX<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((3, a.ncols()), |(r, c)| a[(r, c)]).into_pyarray(py)
}

/// A matrix (a metric M) as shape (rows, columns).
pub(crate) fn matrix<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((m.nrows(), m.ncols()), |(r, c)| m[(r, c)]).into_pyarray(py)
}

/// One (x, y, θ) row per shape pair (the CCF of every pair i < j) as shape (pairs, 3).
pub(crate) fn pairs_array<'py>(py: Python<'py>, d: &[Vector3<f64>]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((d.len(), 3), |(p, k)| d[p][k]).into_pyarray(py)
}

/// A trajectory of (t, x, y, θ) rows as shape (n, 4).
pub(crate) fn trajectory<'py>(py: Python<'py>, t: &[[f64; 4]]) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_fn((t.len(), 4), |(k, c)| t[k][c]).into_pyarray(py)
}

/// The two n×n coordinate arrays of a 2-D grid with indexing 'ij' (`alpha1[i, j] = axis1[i]`,
/// `alpha2[i, j] = axis2[j]`).
pub(crate) fn mesh<'py>(
    py: Python<'py>,
    axis1: &[f64],
    axis2: &[f64],
) -> (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>) {
    let shape = (axis1.len(), axis2.len());
    (
        Array2::from_shape_fn(shape, |(i, _)| axis1[i]).into_pyarray(py),
        Array2::from_shape_fn(shape, |(_, j)| axis2[j]).into_pyarray(py),
    )
}
