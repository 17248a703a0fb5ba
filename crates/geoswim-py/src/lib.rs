//! # geoswim-py
//!
//! The native module `geoswim._geoswim` of the Python package `geoswim`
//! (built by maturin; see `crates/geoswim-py/pyproject.toml`). The public
//! Python API lives in the pure-Python package `python/geoswim/`, whose
//! classes hold the native objects defined here; this crate only converts
//! arrays and errors around [`geoswim_core`].
//!
//! Conventions are the core's: **ξ = −A(α) α̇**, rows (x, y, θ).
//!
//! * [`system`] — the native `System` class and [`system::detached`], the one
//!   helper through which every core call runs (GIL released, panics caught);
//! * [`errors`] — the exception hierarchy and [`errors::core_err`], the one
//!   mapping from [`geoswim_core::Error`].
//!
//! Build and test with `scripts/test-python`.

pub mod errors;
pub mod system;

use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The module initialiser of `geoswim._geoswim`.
#[pymodule]
fn _geoswim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PRESETS", PyTuple::new(m.py(), geoswim_core::PRESETS)?)?;
    m.add_class::<system::PySystem>()?;
    errors::register(m)?;
    Ok(())
}
