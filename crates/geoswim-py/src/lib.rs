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
//! * `arrays` — core vectors, matrices, trajectories and grids as new NumPy arrays;
//! * [`gait`] — the native `Gait` class and its dict form;
//! * [`optimal`] — the native `OptimalCoordinates` class; [`optimal_nd`] — its m ≠ 2
//!   counterpart `OptimalCoordinatesNd`, `simulate_nd` and `connection_grid_nd`;
//! * [`simulate`], [`optimize`], [`sweep`] — the functions behind
//!   `geoswim.simulate`, `geoswim.optimize` and `geoswim.sweep`;
//! * [`logs`] — reading, writing and converting motion-capture recordings,
//!   and the marker rig ([`geoswim_datadriven`]);
//! * [`synth`] — the simulated robot and recorder behind `geoswim.synth`;
//! * [`empirical`] — trials and the empirical connection (native
//!   `EmpiricalConnection` class); [`empirical_nd`] — its arrays and summary for m ≠ 2;
//! * [`field`] — the empirical connection as a data-defined system (native
//!   `EmpiricalField` class);
//! * [`errors`] — the exception hierarchy, [`errors::core_err`] and
//!   [`errors::data_err`], the mappings from [`geoswim_core::Error`] and
//!   [`geoswim_datadriven::Error`].
//!
//! Build and test with `scripts/test-python`.

mod arrays;
pub mod empirical;
pub mod empirical_nd;
pub mod errors;
pub mod field;
pub mod gait;
pub mod logs;
pub mod optimal;
pub mod optimal_nd;
pub mod optimize;
mod point;
pub mod simulate;
pub mod sweep;
pub mod synth;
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
    m.add_class::<optimal_nd::PyOptimalCoordinatesNd>()?;
    m.add_function(wrap_pyfunction!(optimal_nd::simulate_nd, m)?)?;
    m.add_function(wrap_pyfunction!(optimal_nd::connection_grid_nd, m)?)?;
    m.add_function(wrap_pyfunction!(optimal_nd::coords_nodes_nd, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize, m)?)?;
    m.add_function(wrap_pyfunction!(optimize::optimize_body, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_default, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_config_validate, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_b_values, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::py_rms_length, m)?)?;
    m.add_class::<empirical::PyEmpiricalConnection>()?;
    m.add_class::<empirical::PyDiagnosis>()?;
    m.add_class::<field::PyEmpiricalField>()?;
    m.add_function(wrap_pyfunction!(logs::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_recording, m)?)?;
    m.add_function(wrap_pyfunction!(logs::write_log, m)?)?;
    m.add_function(wrap_pyfunction!(logs::convert, m)?)?;
    m.add_function(wrap_pyfunction!(logs::rig_validate, m)?)?;
    m.add_function(wrap_pyfunction!(logs::rig_from_toml, m)?)?;
    m.add_function(wrap_pyfunction!(logs::rig_piecewise_default, m)?)?;
    m.add_function(wrap_pyfunction!(logs::rig_metadata, m)?)?;
    m.add_function(wrap_pyfunction!(synth::synth, m)?)?;
    m.add_function(wrap_pyfunction!(empirical::load_trial, m)?)?;
    m.add_function(wrap_pyfunction!(empirical::empirical, m)?)?;
    m.add_function(wrap_pyfunction!(empirical::empirical_optimal, m)?)?;
    m.add_function(wrap_pyfunction!(empirical::empirical_holdout, m)?)?;
    m.add_function(wrap_pyfunction!(empirical::diagnose, m)?)?;
    errors::register(m)?;
    Ok(())
}
