//! `synth`: a simulated robot filmed by a simulated recorder
//! ([`geoswim_datadriven::synth::synthesize`]), as `geoswim synth` makes it.
//!
//! The robot follows ξ = −A(α) α̇ (integrated by Magnus steps between
//! frames); markers are rendered from the backbone, then noise, dropouts and
//! stamp jitter are drawn from a seeded generator.

use std::path::PathBuf;

use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, UpAxis, synthesize};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{ConfigError, internal_err};
use crate::gait::PyGait;
use crate::logs::{markers_to_py, opt_rig, rig_to_py, states_to_py};
use crate::system::{PySystem, interruptible_data};

/// `_geoswim.synth(...)`: the markers and the truth of `geoswim synth` with
/// the same flags; writes the same log (byte for byte) when `out` is given.
#[pyfunction]
#[pyo3(signature = (system, gait, *, rig=None, body_length=0.22, period=1.0, periods=4.0, rate=120.0, noise_mm=0.0, dropout_rate=0.0, dropout_frames=3.0, jitter_ms=0.0, up="z", seed=1, out=None))]
pub fn synth<'py>(
    py: Python<'py>,
    system: PyRef<'py, PySystem>,
    gait: PyRef<'py, PyGait>,
    rig: Option<&Bound<'py, PyDict>>,
    body_length: f64,
    period: f64,
    periods: f64,
    rate: f64,
    noise_mm: f64,
    dropout_rate: f64,
    dropout_frames: f64,
    jitter_ms: f64,
    up: &str,
    seed: u64,
    out: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let system = system.inner().clone();
    let gait = gait.inner().clone();
    let rig = match opt_rig(rig)? {
        Some(r) => r,
        None => Rig::piecewise_default(system.n_shapes(), body_length),
    };
    let mut settings = SynthSettings::new(rig);
    settings.period_s = period;
    settings.periods = periods;
    settings.rate_hz = rate;
    settings.noise_m = noise_mm * 1e-3;
    settings.dropout_rate = dropout_rate;
    settings.dropout_mean_frames = dropout_frames;
    settings.jitter_s = jitter_ms * 1e-3;
    settings.seed = seed;
    settings.up_axis = match up {
        "z" => UpAxis::Z,
        "y" => UpAxis::Y,
        other => {
            return Err(ConfigError::new_err(format!(
                "up takes z or y, not '{other}'"
            )));
        }
    };
    let rig_out = settings.rig.clone();
    let (result, summary) = interruptible_data(py, move || {
        let mut result = synthesize(&system, &gait, &settings)?;
        let summary = match &out {
            Some(path) => result.write_log(path, &system, &gait, &settings)?,
            None => result.summary(&system, &settings, None),
        };
        Ok((result, summary))
    })?;
    let d = PyDict::new(py);
    d.set_item("markers", markers_to_py(py, &result.markers)?)?;
    d.set_item("truth", states_to_py(py, &result.truth)?)?;
    d.set_item("rig", rig_to_py(py, &rig_out)?)?;
    d.set_item(
        "summary",
        serde_json::to_string(&summary).map_err(internal_err)?,
    )?;
    Ok(d)
}
