//! The extensibility sweep of thesis §3.3–3.4 ([`geoswim_core::run_sweep`]).
//!
//! A configuration crosses the boundary as the dict of its sweep-file
//! layout (the CLI's `"config"` object): `version`, `systems`,
//! `elongations`, `b_max` (`quadratic`, `absolute`), `steps`,
//! `coords_nodes`, `direction`, `order`, the optional `window`
//! (`"preset"` when absent, `"thesis"` or `[lo, hi]`) and the optional
//! `drag_ratio` (the presets' when absent).

use geoswim_core::{
    BMax, SweepConfig, SweepElongation, SweepWindow, rms_length, run_sweep_observed,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::core_err;
use crate::gait::PyGait;
use crate::simulate::json_text;
use crate::system::{PySystem, detached, interruptible_observed};

fn item<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let value = d
        .get_item(key)?
        .ok_or_else(|| PyValueError::new_err(format!("sweep configuration without '{key}'")))?;
    value.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        PyValueError::new_err(format!("sweep configuration '{key}': {e}"))
    })
}

/// The core configuration of a dict in the sweep-file layout (not validated; the names of
/// `elongations` and `direction` are parsed here, ConfigError naming the field).
pub fn config_from(d: &Bound<'_, PyDict>) -> PyResult<SweepConfig> {
    let b_max: Bound<'_, PyDict> = item(d, "b_max")?;
    let elongations: Vec<String> = item(d, "elongations")?;
    let direction: String = item(d, "direction")?;
    Ok(SweepConfig {
        version: item(d, "version")?,
        systems: item(d, "systems")?,
        elongations: elongations
            .iter()
            .map(|k| k.parse::<SweepElongation>())
            .collect::<geoswim_core::Result<_>>()
            .map_err(core_err)?,
        b_max: BMax {
            quadratic: item(&b_max, "quadratic")?,
            absolute: item(&b_max, "absolute")?,
        },
        steps: item(d, "steps")?,
        coords_nodes: item(d, "coords_nodes")?,
        direction: direction.parse().map_err(core_err)?,
        order: item(d, "order")?,
        window: window_from(d)?,
        drag_ratio: match d.get_item("drag_ratio")? {
            Some(v) if !v.is_none() => Some(v.extract::<f64>().map_err(|e| {
                PyValueError::new_err(format!("sweep configuration 'drag_ratio': {e}"))
            })?),
            _ => None,
        },
    })
}

/// The optional `window` of a configuration dict: a name or `[lo, hi]`.
fn window_from(d: &Bound<'_, PyDict>) -> PyResult<SweepWindow> {
    let Some(value) = d.get_item("window")? else {
        return Ok(SweepWindow::Preset);
    };
    let bad = |e: String| {
        crate::errors::ConfigError::new_err(format!("sweep configuration 'window': {e}"))
    };
    if let Ok(name) = value.extract::<String>() {
        return match name.as_str() {
            "preset" => Ok(SweepWindow::Preset),
            "thesis" => Ok(SweepWindow::Thesis),
            _ => Err(bad(format!(
                "unknown name '{name}' (expected \"preset\", \"thesis\" or [lo, hi])"
            ))),
        };
    }
    match value.extract::<Vec<f64>>().ok().as_deref() {
        Some(&[lo, hi]) => Ok(SweepWindow::Fixed { lo, hi }),
        _ => Err(bad(
            "expected \"preset\", \"thesis\" or [lo, hi]".to_string()
        )),
    }
}

fn config_dict<'py>(py: Python<'py>, c: &SweepConfig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let b_max = PyDict::new(py);
    b_max.set_item("quadratic", c.b_max.quadratic)?;
    b_max.set_item("absolute", c.b_max.absolute)?;
    d.set_item("version", c.version)?;
    d.set_item("systems", c.systems.clone())?;
    d.set_item(
        "elongations",
        c.elongations.iter().map(|k| k.name()).collect::<Vec<_>>(),
    )?;
    d.set_item("b_max", b_max)?;
    d.set_item("steps", c.steps)?;
    d.set_item("coords_nodes", c.coords_nodes)?;
    d.set_item("direction", c.direction.name())?;
    d.set_item("order", c.order)?;
    match c.window {
        SweepWindow::Preset => d.set_item("window", "preset")?,
        SweepWindow::Thesis => d.set_item("window", "thesis")?,
        SweepWindow::Fixed { lo, hi } => d.set_item("window", vec![lo, hi])?,
    }
    if let Some(r) = c.drag_ratio {
        d.set_item("drag_ratio", r)?;
    }
    Ok(d)
}

/// The default sweep configuration (the full study), as a dict.
#[pyfunction]
pub fn sweep_config_default(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    config_dict(py, &SweepConfig::default())
}

/// Parses the text of a sweep file (validated) into a dict.
#[pyfunction]
pub fn sweep_config_from_toml(py: Python<'_>, text: String) -> PyResult<Bound<'_, PyDict>> {
    let c = detached(py, || SweepConfig::from_toml_str(&text))?;
    config_dict(py, &c)
}

/// Checks a configuration dict (ConfigError naming the field); returns it as the core
/// writes it (the names of its enums normalised, e.g. direction `θ` as `theta`).
#[pyfunction]
pub fn sweep_config_validate<'py>(
    py: Python<'py>,
    config: Bound<'py, PyDict>,
) -> PyResult<Bound<'py, PyDict>> {
    let c = config_from(&config)?;
    let c = detached(py, || c.validate().map(|()| c))?;
    config_dict(py, &c)
}

/// The b values of an elongation kind: `steps` values from 0 to b_max inclusive.
#[pyfunction]
pub fn sweep_b_values(config: Bound<'_, PyDict>, kind: String) -> PyResult<Vec<f64>> {
    let c = config_from(&config)?;
    let kind: SweepElongation = kind.parse().map_err(core_err)?;
    Ok(c.b_values(kind))
}

/// Runs the sweep of a configuration dict; returns its table as JSON text: the serialisation
/// of [`geoswim_core::SweepTable`], `sweep.json` of the CLI (`config`, `convention`, `rows`,
/// each row with `twin` = {`length_rms`, `optimum`}). Honours Ctrl-C (the abandoned sweep
/// finishes in the background).
#[pyfunction]
pub fn sweep(py: Python<'_>, config: Bound<'_, PyDict>) -> PyResult<String> {
    let c = config_from(&config)?;
    let table = interruptible_observed(py, None, move |observer| run_sweep_observed(&c, observer))?;
    json_text(&table)
}

/// L_rms = √(⟨L(α(t))²⟩) over 200 phases of the gait.
#[pyfunction]
#[pyo3(name = "rms_length")]
pub fn py_rms_length(
    py: Python<'_>,
    system: PyRef<'_, PySystem>,
    gait: PyRef<'_, PyGait>,
) -> PyResult<f64> {
    let (system, gait) = (system.inner(), gait.inner());
    detached(py, || rms_length(system, gait))
}
