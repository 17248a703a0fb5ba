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
//! * [`system`] — the native `System` class, and [`system::detached`] /
//!   [`system::interruptible`], the helpers through which every core call
//!   runs (GIL released, panics caught, Ctrl-C honoured by long calls);
//! * [`gait`] — the native `Gait` class and its dict form;
//! * [`optimal`] — the native `OptimalCoordinates` class;
//! * [`simulate`], [`optimize`], [`sweep`] — the functions behind
//!   `geoswim.simulate`, `geoswim.optimize` and `geoswim.sweep`;
//! * [`errors`] — the exception hierarchy and [`errors::core_err`], the one
//!   mapping from [`geoswim_core::Error`].
//!
//! Build and test with `scripts/test-python`.

pub mod errors;
pub mod gait;
pub mod optimal;
pub mod optimize;
pub mod simulate;
pub mod sweep;
pub mod system;

use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// The module initialiser of `geoswim._geoswim`.
#[pymodule]
fn _geoswim(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("PRESETS", PyTuple::new(m.py(), geoswim_core::PRESETS)?)?;
    m.add_class::<system::PySystem>()?;
    m.add_class::<gait::PyGait>()?;
    m.add_class::<optimal::PyOptimalCoordinates>()?;
    m.add_function(wrap_pyfunction!(simulate::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_default, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_validate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_b_values, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::py_rms_length, m)?)?;
    errors::register(m)?;
    Ok(())
}
