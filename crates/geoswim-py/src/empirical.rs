//! Trials and the empirical local connection (docs/interfaces.md §6, docs/physics.md §5),
//! as `geoswim empirical` computes them.
//!
//! Every usable frame gives a sample (α, α̇, ξ) with ξ = (v_x/L, v_y/L, ω).
//! At each grid node α₀ the six-term regression
//! ξ_r ≈ −(A_r1 + ∇A_r1·δ) α̇₁ − (A_r2 + ∇A_r2·δ) α̇₂, δ = α − α₀,
//! is fitted over the k nearest samples, k growing from `k_min` until the
//! shape-velocity Gram matrix G = Σ α̇ α̇ᵀ has rcond = 1/(‖G‖₁‖G⁻¹‖₁) ≥ τ.

use std::path::PathBuf;
use std::sync::Arc;

use geoswim_core::BaseFrame;
use geoswim_datadriven::Result as DataResult;
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalSettings, Neighbourhood, NodeFit, Support,
};
use geoswim_datadriven::empirical_report::{EmpiricalSummary, analyse};
use geoswim_datadriven::markers::MarkerTrajectories;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial as dd_load_trial};
use numpy::ndarray::{Array1, Array2, Array3, Array4, Array5};
use numpy::{
    AllowTypeChange, IntoPyArray, PyArray2, PyArrayLike2, PyReadonlyArray1, PyReadonlyArray2,
    PyReadonlyArray3, PyReadonlyArray4, PyReadonlyArray5,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::errors::core_err;
use crate::logs::{
    clean_report_to_py, markers_from_py, markers_to_py, opt_rig, rig_from_py, rig_to_py,
};
use crate::system::{detached_data, interruptible_data};

/// Where a trial comes from: a file, or a log already in memory.
enum Source {
    Path(PathBuf),
    Parts {
        path: PathBuf,
        markers: Box<MarkerTrajectories>,
        rig: Option<Rig>,
    },
}

/// A path (str / os.PathLike), or the dict of a `geoswim.Log` (`path`, `markers`, `rig`).
fn source(obj: &Bound<'_, PyAny>) -> PyResult<Source> {
    if let Ok(d) = obj.cast::<PyDict>() {
        let path: PathBuf = match d.get_item("path")? {
            Some(p) if !p.is_none() => p.extract()?,
            _ => PathBuf::from("<log>"),
        };
        let markers = match d.get_item("markers")? {
            Some(m) if !m.is_none() => m.cast::<PyDict>().map_err(PyErr::from)?.clone(),
            _ => return Ok(Source::Path(path)),
        };
        let rig = match d.get_item("rig")? {
            Some(r) if !r.is_none() => Some(rig_from_py(r.cast::<PyDict>().map_err(PyErr::from)?)?),
            _ => None,
        };
        return Ok(Source::Parts {
            path,
            markers: Box::new(markers_from_py(&markers)?),
            rig,
        });
    }
    Ok(Source::Path(obj.extract()?))
}

/// `load_trial` for a recording in memory: the rig from the options or the log, then
/// [`geoswim_datadriven::trial::trial_from_markers`], the same steps on the same data.
fn trial_from_parts(
    path: PathBuf,
    raw: &MarkerTrajectories,
    log_rig: Option<Rig>,
    options: &TrialOptions,
) -> DataResult<Trial> {
    let rig =
        geoswim_datadriven::trial::choose_rig(&path, options.rig.as_ref(), log_rig, "rig=...")?;
    geoswim_datadriven::trial::trial_from_markers(&path, raw, &rig, options)
}

fn load(source: &Source, options: &TrialOptions) -> DataResult<Trial> {
    match source {
        Source::Path(p) => dd_load_trial(p, options),
        Source::Parts { path, markers, rig } => {
            trial_from_parts(path.clone(), markers, rig.clone(), options)
        }
    }
}

fn trial_options(
    rig: Option<Rig>,
    base_frame: Option<&str>,
    lenient: bool,
) -> PyResult<TrialOptions> {
    let mut options = TrialOptions {
        rig,
        ..Default::default()
    };
    options.import.lenient = lenient;
    if let Some(f) = base_frame {
        options.motion.base_frame = f.parse::<BaseFrame>().map_err(core_err)?;
    }
    Ok(options)
}

fn trial_to_py<'py>(py: Python<'py>, t: &Trial) -> PyResult<Bound<'py, PyDict>> {
    let m = &t.motion;
    let (n, ms, na) = (m.len(), m.n_shape, m.n_actuators);
    let d = PyDict::new(py);
    d.set_item("path", t.path.display().to_string())?;
    d.set_item("rig", rig_to_py(py, &t.rig)?)?;
    match &t.markers {
        Some(mk) => d.set_item("markers", markers_to_py(py, mk)?)?,
        None => d.set_item("markers", py.None())?,
    }
    d.set_item("clean_report", clean_report_to_py(py, &t.clean_report)?)?;
    d.set_item(
        "stamps_ns",
        Array1::from_vec(m.stamps_ns.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "frame_numbers",
        Array1::from_vec(m.frame_numbers.clone()).into_pyarray(py),
    )?;
    d.set_item("times", Array1::from_vec(m.times_s()).into_pyarray(py))?;
    let rows = |v: &[f64], w: usize| {
        Array2::from_shape_fn((n, w), |(k, i)| {
            v.get(k * w + i).copied().unwrap_or(f64::NAN)
        })
    };
    d.set_item("alpha", rows(&m.alpha, ms).into_pyarray(py))?;
    d.set_item("alpha_dot", rows(&m.alpha_dot, ms).into_pyarray(py))?;
    d.set_item(
        "pose",
        Array2::from_shape_fn((n, 3), |(k, c)| m.pose[k][c]).into_pyarray(py),
    )?;
    d.set_item(
        "body_velocity",
        Array2::from_shape_fn((n, 3), |(k, c)| m.body_velocity[k][c]).into_pyarray(py),
    )?;
    d.set_item(
        "xi",
        Array2::from_shape_fn((n, 3), |(k, c)| m.body_velocity_model(k)[c]).into_pyarray(py),
    )?;
    d.set_item("stretch", rows(&m.stretch, na).into_pyarray(py))?;
    d.set_item("arc_length", rows(&m.arc_length, na).into_pyarray(py))?;
    d.set_item(
        "quality",
        Array1::from_vec(m.quality.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "usable",
        Array1::from_iter((0..n).map(|k| m.usable(k))).into_pyarray(py),
    )?;
    d.set_item("body_length_m", m.body_length_m)?;
    Ok(d)
}

/// `_geoswim.load_trial(source, rig, base_frame, lenient)`: one recording (a path, or
/// the dict of a log) taken to measured motion, as `geoswim empirical` loads it
/// (`lenient`: `--lenient`, see `ImportOptions::lenient`).
#[pyfunction]
#[pyo3(signature = (source, rig=None, base_frame=None, lenient=false))]
pub fn load_trial<'py>(
    py: Python<'py>,
    source: &Bound<'py, PyAny>,
    rig: Option<&Bound<'py, PyDict>>,
    base_frame: Option<String>,
    lenient: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let src = self::source(source)?;
    let options = trial_options(opt_rig(rig)?, base_frame.as_deref(), lenient)?;
    let trial = interruptible_data(py, move || load(&src, &options))?;
    trial_to_py(py, &trial)
}

/// The empirical connection on its grid (native class; use `geoswim.EmpiricalResult`).
#[pyclass(name = "EmpiricalConnection", module = "geoswim._geoswim", frozen)]
pub struct PyEmpiricalConnection {
    inner: Arc<EmpiricalConnection>,
}

/// The support code of `EmpiricalConnection.arrays()['support_code']`.
pub(crate) fn support_code(s: Support) -> u8 {
    match s {
        Support::Supported => 0,
        Support::TooFewSamples => 1,
        Support::LowRcond => 2,
        Support::Singular => 3,
        Support::Imprecise => 4,
    }
}

fn support_of(code: u8) -> PyResult<Support> {
    Ok(match code {
        0 => Support::Supported,
        1 => Support::TooFewSamples,
        2 => Support::LowRcond,
        4 => Support::Imprecise,
        3 => Support::Singular,
        other => {
            return Err(PyValueError::new_err(format!(
                "support code {other} is not 0..=4"
            )));
        }
    })
}

fn settings_to_py<'py>(py: Python<'py>, s: &EmpiricalSettings) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("grid", s.grid)?;
    d.set_item("range", s.range.map(|r| r.to_vec()))?;
    d.set_item("rcond", s.rcond)?;
    d.set_item("k_min", s.k_min)?;
    d.set_item("k_max", s.k_max)?;
    d.set_item("max_radius", s.max_radius)?;
    d.set_item("max_condition", s.max_condition)?;
    match s.neighbourhood {
        Neighbourhood::AdaptiveKnn => {
            d.set_item("method", "knn")?;
            d.set_item("window_factor", py.None())?;
        }
        Neighbourhood::SquareWindow { factor } => {
            d.set_item("method", "window")?;
            d.set_item("window_factor", factor)?;
        }
    }
    Ok(d)
}

fn get<'py, T: FromPyObjectOwned<'py>>(d: &Bound<'py, PyDict>, key: &str) -> PyResult<T> {
    let v = d.get_item(key)?.ok_or_else(|| {
        PyValueError::new_err(format!("empirical connection state without '{key}'"))
    })?;
    v.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        PyValueError::new_err(format!("empirical connection state '{key}': {e}"))
    })
}

fn settings_from_py(d: &Bound<'_, PyDict>) -> PyResult<EmpiricalSettings> {
    let method: String = get(d, "method")?;
    let neighbourhood = match method.as_str() {
        "knn" => Neighbourhood::AdaptiveKnn,
        "window" => Neighbourhood::SquareWindow {
            factor: get(d, "window_factor")?,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "method '{other}' is not knn or window"
            )));
        }
    };
    let range: Option<Vec<(f64, f64)>> = get(d, "range")?;
    let range = match range.as_deref() {
        None => None,
        Some([a, b]) => Some([*a, *b]),
        Some(r) => {
            return Err(PyValueError::new_err(format!(
                "range needs two (lo, hi) pairs, got {}",
                r.len()
            )));
        }
    };
    Ok(EmpiricalSettings {
        grid: get(d, "grid")?,
        range,
        rcond: get(d, "rcond")?,
        k_min: get(d, "k_min")?,
        k_max: get(d, "k_max")?,
        max_radius: get(d, "max_radius")?,
        neighbourhood,
        max_condition: get(d, "max_condition")?,
        ..Default::default()
    })
}

fn pairs(points: &PyArrayLike2<'_, f64, AllowTypeChange>, what: &str) -> PyResult<Vec<[f64; 2]>> {
    let a = points.as_array();
    if a.ncols() != 2 {
        return Err(PyValueError::new_err(format!(
            "{what} must have shape (..., 2), got (..., {})",
            a.ncols()
        )));
    }
    Ok(a.outer_iter().map(|r| [r[0], r[1]]).collect())
}

#[pymethods]
impl PyEmpiricalConnection {
    /// All node arrays by name (new arrays), indexed `[i, j]` at (alpha1[i], alpha2[j]).
    fn arrays<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = &self.inner;
        let (n1, n2) = (f.alpha1.len(), f.alpha2.len());
        let node = |i: usize, j: usize| &f.nodes[i * n2 + j];
        let d = PyDict::new(py);
        d.set_item(
            "alpha1",
            Array1::from_vec(f.alpha1.clone()).into_pyarray(py),
        )?;
        d.set_item(
            "alpha2",
            Array1::from_vec(f.alpha2.clone()).into_pyarray(py),
        )?;
        d.set_item(
            "A",
            Array4::from_shape_fn((n1, n2, 3, 2), |(i, j, r, c)| node(i, j).a[r][c])
                .into_pyarray(py),
        )?;
        d.set_item(
            "gradient",
            Array5::from_shape_fn((n1, n2, 3, 2, 2), |(i, j, r, c, l)| {
                node(i, j).gradient[r][c][l]
            })
            .into_pyarray(py),
        )?;
        d.set_item(
            "stderr",
            Array4::from_shape_fn((n1, n2, 3, 2), |(i, j, r, c)| node(i, j).stderr[r][c])
                .into_pyarray(py),
        )?;
        d.set_item(
            "residual_rms",
            Array3::from_shape_fn((n1, n2, 3), |(i, j, r)| node(i, j).residual_rms[r])
                .into_pyarray(py),
        )?;
        d.set_item(
            "ccf",
            Array3::from_shape_fn((n1, n2, 3), |(i, j, r)| node(i, j).ccf()[r]).into_pyarray(py),
        )?;
        d.set_item(
            "supported",
            Array2::from_shape_fn((n1, n2), |(i, j)| node(i, j).support == Support::Supported)
                .into_pyarray(py),
        )?;
        d.set_item(
            "support_code",
            Array2::from_shape_fn((n1, n2), |(i, j)| support_code(node(i, j).support))
                .into_pyarray(py),
        )?;
        d.set_item(
            "k",
            Array2::from_shape_fn((n1, n2), |(i, j)| node(i, j).k as i64).into_pyarray(py),
        )?;
        d.set_item(
            "radius",
            Array2::from_shape_fn((n1, n2), |(i, j)| node(i, j).radius).into_pyarray(py),
        )?;
        d.set_item(
            "rcond",
            Array2::from_shape_fn((n1, n2), |(i, j)| node(i, j).rcond).into_pyarray(py),
        )?;
        d.set_item("n_samples", f.n_samples)?;
        d.set_item("settings", settings_to_py(py, &f.settings)?)?;
        Ok(d)
    }

    /// Rebuilds the connection from `arrays()` (pickling).
    #[staticmethod]
    fn from_arrays(d: &Bound<'_, PyDict>) -> PyResult<Self> {
        let alpha1: Vec<f64> = get::<PyReadonlyArray1<'_, f64>>(d, "alpha1")?
            .as_array()
            .to_vec();
        let alpha2: Vec<f64> = get::<PyReadonlyArray1<'_, f64>>(d, "alpha2")?
            .as_array()
            .to_vec();
        let (n1, n2) = (alpha1.len(), alpha2.len());
        let a = get::<PyReadonlyArray4<'_, f64>>(d, "A")?;
        let g = get::<PyReadonlyArray5<'_, f64>>(d, "gradient")?;
        let se = get::<PyReadonlyArray4<'_, f64>>(d, "stderr")?;
        let rr = get::<PyReadonlyArray3<'_, f64>>(d, "residual_rms")?;
        let sc = get::<PyReadonlyArray2<'_, u8>>(d, "support_code")?;
        let k = get::<PyReadonlyArray2<'_, i64>>(d, "k")?;
        let radius = get::<PyReadonlyArray2<'_, f64>>(d, "radius")?;
        let rcond = get::<PyReadonlyArray2<'_, f64>>(d, "rcond")?;
        let (a, g, se, rr) = (a.as_array(), g.as_array(), se.as_array(), rr.as_array());
        let (sc, k, radius, rcond) = (
            sc.as_array(),
            k.as_array(),
            radius.as_array(),
            rcond.as_array(),
        );
        if a.shape() != [n1, n2, 3, 2]
            || g.shape() != [n1, n2, 3, 2, 2]
            || se.shape() != [n1, n2, 3, 2]
            || rr.shape() != [n1, n2, 3]
            || [sc.shape(), k.shape(), radius.shape(), rcond.shape()]
                .iter()
                .any(|s| *s != [n1, n2])
        {
            return Err(PyValueError::new_err(
                "empirical connection state: arrays of inconsistent shapes",
            ));
        }
        let mut nodes = Vec::with_capacity(n1 * n2);
        for i in 0..n1 {
            for j in 0..n2 {
                nodes.push(NodeFit {
                    a: [0, 1, 2].map(|r| [a[[i, j, r, 0]], a[[i, j, r, 1]]]),
                    gradient: [0, 1, 2]
                        .map(|r| [0, 1].map(|c| [g[[i, j, r, c, 0]], g[[i, j, r, c, 1]]])),
                    stderr: [0, 1, 2].map(|r| [se[[i, j, r, 0]], se[[i, j, r, 1]]]),
                    residual_rms: [0, 1, 2].map(|r| rr[[i, j, r]]),
                    // Not part of the pickled state.
                    n_eff: [f64::NAN; 3],
                    ccf_stderr: [f64::NAN; 3],
                    k: usize::try_from(k[[i, j]])
                        .map_err(|e| PyValueError::new_err(e.to_string()))?,
                    radius: radius[[i, j]],
                    rcond: rcond[[i, j]],
                    support: support_of(sc[[i, j]])?,
                });
            }
        }
        let settings: Bound<'_, PyDict> = get(d, "settings")?;
        Ok(Self {
            inner: Arc::new(EmpiricalConnection {
                alpha1,
                alpha2,
                nodes,
                settings: settings_from_py(&settings)?,
                n_samples: get(d, "n_samples")?,
            }),
        })
    }

    /// ξ = −A(α) α̇ for each row of `alpha` and `alpha_dot` (both (K, 2)),
    /// A bilinear between the four nodes of α's cell; NaN rows outside the support.
    fn predict<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike2<'py, f64, AllowTypeChange>,
        alpha_dot: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let a = pairs(&alpha, "alpha")?;
        let d = pairs(&alpha_dot, "alpha_dot")?;
        if a.len() != d.len() {
            return Err(PyValueError::new_err(format!(
                "{} shapes and {} shape velocities",
                a.len(),
                d.len()
            )));
        }
        let f = &self.inner;
        let rows = detached_data(py, || {
            Ok(a.iter()
                .zip(&d)
                .map(|(a, d)| f.predict(*a, *d).unwrap_or([f64::NAN; 3]))
                .collect::<Vec<_>>())
        })?;
        Ok(Array2::from_shape_fn((rows.len(), 3), |(k, c)| rows[k][c]).into_pyarray(py))
    }

    /// A(α) (K, 3, 2) for each row of `alpha` (K, 2), bilinear; NaN outside the support.
    fn connection_at<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike2<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f64>>> {
        let a = pairs(&alpha, "alpha")?;
        let f = &self.inner;
        let out: Vec<[[f64; 2]; 3]> = a
            .iter()
            .map(|a| f.connection_at(*a).unwrap_or([[f64::NAN; 2]; 3]))
            .collect();
        Ok(Array3::from_shape_fn((out.len(), 3, 2), |(k, r, c)| out[k][r][c]).into_pyarray(py))
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let ctor = py
            .get_type::<PyEmpiricalConnection>()
            .getattr(pyo3::intern!(py, "from_arrays"))?;
        let state = slf.get().arrays(py)?;
        PyTuple::new(py, [ctor, PyTuple::new(py, [state])?.into_any()])
    }
}

/// What [`empirical`] fitted: the planar connection (m = 2) with the summary of
/// `empirical.json` ([`analyse`]), or the m-D arrays and summary.
enum Fitted {
    Planar(Box<(EmpiricalConnection, EmpiricalSummary)>),
    Nd(Box<crate::empirical_nd::FittedNd>),
}

/// `_geoswim.empirical(sources, ...)`: the trials of `sources` (paths or log
/// dicts) and the empirical connection fitted to their usable frames.
/// Returns `(fitted, [trial summary dicts])`: for a planar recording `fitted` is
/// `{"connection": EmpiricalConnection, "summary": dict}` (the primary estimate and
/// `empirical.json` without `files` and `holdout`, [`analyse`]), for m ≠ 2 shape variables
/// `{"arrays": {name: ndarray}, "summary": dict, …}` (`crate::empirical_nd`). `range`: none,
/// one (lo, hi) for every axis, or one per axis. `method`: `knn`, `window` (2-D) or `smooth`
/// (the spline fit with the kNN beside it). With `system` the summary compares with that
/// model, and the body frame measured is its base frame unless `base_frame` says otherwise.
#[pyfunction]
#[pyo3(signature = (sources, *, grid=21, range=None, rcond=0.7, k_min=6, max_radius=None, method="knn", rig=None, base_frame=None, lenient=false, system=None))]
pub fn empirical<'py>(
    py: Python<'py>,
    sources: Vec<Bound<'py, PyAny>>,
    grid: usize,
    range: Option<Vec<(f64, f64)>>,
    rcond: f64,
    k_min: usize,
    max_radius: Option<f64>,
    method: &str,
    rig: Option<&Bound<'py, PyDict>>,
    base_frame: Option<String>,
    lenient: bool,
    system: Option<PyRef<'py, crate::system::PySystem>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let system: Option<geoswim_core::System> = system.map(|s| s.inner().clone());
    let (neighbourhood, smooth) = match method {
        "knn" => (Neighbourhood::AdaptiveKnn, false),
        "smooth" => (Neighbourhood::AdaptiveKnn, true),
        "window" => (Neighbourhood::SquareWindow { factor: 0.9 }, false),
        other => {
            return Err(crate::errors::ConfigError::new_err(format!(
                "method takes knn, window or smooth, not '{other}'"
            )));
        }
    };
    let settings = EmpiricalSettings {
        grid,
        range: None,
        rcond,
        k_min,
        max_radius,
        neighbourhood,
        ..Default::default()
    };
    let sources: Vec<Source> = sources.iter().map(source).collect::<PyResult<_>>()?;
    if sources.is_empty() {
        return Err(PyValueError::new_err("empirical needs at least one log"));
    }
    let mut options = trial_options(opt_rig(rig)?, base_frame.as_deref(), lenient)?;
    if let (Some(s), None) = (&system, &base_frame) {
        // as `geoswim empirical --system`: the model's base frame is the body frame measured
        options.motion.base_frame = s.spec().base_frame;
    }
    let (fit, logs) = interruptible_data(py, move || {
        let trials: Vec<Trial> = sources
            .iter()
            .map(|s| load(s, &options))
            .collect::<DataResult<_>>()?;
        let logs: Vec<(String, usize, usize, String, usize)> = trials
            .iter()
            .map(|t| {
                (
                    t.path.display().to_string(),
                    t.motion.len(),
                    t.motion.n_usable(),
                    t.clean_report.axis_map.clone(),
                    t.clean_report.filled,
                )
            })
            .collect();
        let m = trials.first().map_or(2, |t| t.motion.n_shape);
        if m != 2 {
            let f = crate::empirical_nd::fit(
                &trials,
                &settings,
                smooth,
                range.as_deref(),
                system.as_ref(),
            )?;
            return Ok((Fitted::Nd(Box::new(f)), logs));
        }
        let mut settings = settings;
        settings.range = match range.as_deref() {
            None => None,
            Some([r]) => Some([*r, *r]),
            Some([a, b]) => Some([*a, *b]),
            Some(r) => {
                return Err(geoswim_datadriven::Error::invalid(
                    "range",
                    format!(
                        "{} (lo, hi) pairs for 2 shape variables: give one pair for both axes, or \
                         two",
                        r.len()
                    ),
                ));
            }
        };
        // the CLI's analysis: with `smooth` the spline fit on the grid (its `A`, `stderr`,
        // `ccf`, …), the kNN beside it and the data's optimal coordinates
        let a = analyse(&trials, &settings, smooth, system.as_ref())?;
        Ok((Fitted::Planar(Box::new((a.fit, a.summary))), logs))
    })?;
    let list = PyList::empty(py);
    for (path, frames, usable, axis_map, filled) in logs {
        let d = PyDict::new(py);
        d.set_item("path", path)?;
        d.set_item("frames", frames)?;
        d.set_item("usable_frames", usable)?;
        d.set_item("axis_map", axis_map)?;
        d.set_item("filled", filled)?;
        list.append(d)?;
    }
    let conn = match fit {
        Fitted::Planar(planar) => {
            let (fit, summary) = *planar;
            let d = PyDict::new(py);
            let conn = PyEmpiricalConnection {
                inner: Arc::new(fit),
            };
            d.set_item("connection", Bound::new(py, conn)?)?;
            d.set_item("summary", crate::empirical_nd::json_to_py(py, &summary)?)?;
            d.into_any()
        }
        Fitted::Nd(f) => crate::empirical_nd::to_py(py, *f)?.into_any(),
    };
    PyTuple::new(py, [conn, list.into_any()])
}

/// `_geoswim.diagnose(system, sources, ...)`: the sim-to-real diagnosis of
/// `geoswim diagnose` (docs/interfaces.md §7) as its JSON text. The body frame measured
/// is the nominal system's base frame.
#[pyfunction]
#[pyo3(signature = (system, sources, *, rig=None, bootstrap=2, max_effects=2, seed=1, lenient=false))]
pub fn diagnose<'py>(
    py: Python<'py>,
    system: &crate::system::PySystem,
    sources: Vec<Bound<'py, PyAny>>,
    rig: Option<&Bound<'py, PyDict>>,
    bootstrap: usize,
    max_effects: usize,
    seed: u64,
    lenient: bool,
) -> PyResult<PyDiagnosis> {
    let sources: Vec<Source> = sources.iter().map(source).collect::<PyResult<_>>()?;
    if sources.is_empty() {
        return Err(PyValueError::new_err("diagnose needs at least one log"));
    }
    let spec = system.inner().spec().clone();
    let mut options = trial_options(opt_rig(rig)?, None, lenient)?;
    options.motion.base_frame = spec.base_frame;
    let settings = geoswim_datadriven::diagnose::DiagnoseSettings {
        bootstrap,
        max_effects,
        seed,
        ..Default::default()
    };
    interruptible_data(py, move || {
        let trials: Vec<Trial> = sources
            .iter()
            .map(|s| load(s, &options))
            .collect::<DataResult<_>>()?;
        let d = geoswim_datadriven::diagnose::diagnose(&spec, &trials, &settings)?;
        Ok(PyDiagnosis { inner: Arc::new(d) })
    })
}

/// `_geoswim.Diagnosis`: the whole result of [`diagnose`] — the report of docs/interfaces.md
/// §7 and what its files are drawn from (held-out velocities, separating gaits, the
/// corrected system) — so that Python writes the same directory as `geoswim diagnose --out`.
#[pyclass(name = "Diagnosis", module = "geoswim._geoswim", frozen)]
pub struct PyDiagnosis {
    inner: Arc<geoswim_datadriven::diagnose::Diagnosis>,
}

#[pymethods]
impl PyDiagnosis {
    /// The report as JSON text (the `--json` output of `geoswim diagnose`).
    fn json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.report.to_json()).map_err(|e| {
            crate::errors::GeoswimError::new_err(format!("cannot serialise the report: {e}"))
        })
    }

    /// The verdict's parameters from the typed report (not through its JSON): one tuple
    /// `(name, value, (ci_lo, ci_hi), stderr, source, at_bound, folds, direct, dynamic,
    /// agreement_z)` per parameter, `direct`/`dynamic` as `(value, stderr)` or None.
    #[allow(clippy::type_complexity)]
    fn estimates(
        &self,
    ) -> Vec<(
        &'static str,
        f64,
        (f64, f64),
        f64,
        &'static str,
        bool,
        Vec<f64>,
        Option<(f64, f64)>,
        Option<(f64, f64)>,
        Option<f64>,
    )> {
        self.inner
            .report
            .parameters
            .estimates
            .iter()
            .map(|p| {
                (
                    p.name,
                    p.value,
                    (p.ci95[0], p.ci95[1]),
                    p.stderr,
                    p.source.name(),
                    p.at_bound,
                    p.folds.clone(),
                    p.direct.map(|d| (d.value, d.stderr)),
                    p.dynamic.map(|d| (d.value, d.stderr)),
                    p.agreement_z,
                )
            })
            .collect()
    }

    /// The elongation law of the verdict (`quadratic`, `absolute`) or None.
    fn elongation_kind(&self) -> Option<&'static str> {
        self.inner.report.parameters.kind
    }

    /// Writes `diagnosis.json`, `report.html`, the figures (PNG and SVG), `velocity_N.csv`,
    /// the separating gaits and `corrected_system.toml` into `dir` (created if missing),
    /// exactly as `geoswim diagnose --out DIR` does ([`geoswim_output::diagnosis`]).
    fn write_report(&self, py: Python<'_>, dir: PathBuf) -> PyResult<()> {
        let inner = Arc::clone(&self.inner);
        py.detach(move || geoswim_output::diagnosis::write_diagnosis(&inner, None, &dir))
            .map_err(crate::errors::output_err)
    }
}

/// (n₁, n₂, 3, 2) array of per-node 3 × 2 matrices.
fn nodes_3x2<'py>(py: Python<'py>, n: (usize, usize), v: &[[[f64; 2]; 3]]) -> Bound<'py, PyAny> {
    Array4::from_shape_fn((n.0, n.1, 3, 2), |(i, j, r, c)| v[i * n.1 + j][r][c])
        .into_pyarray(py)
        .into_any()
}

/// (n₁, n₂, 3) array of per-node 3-vectors.
fn nodes_3<'py>(py: Python<'py>, n: (usize, usize), v: &[[f64; 3]]) -> Bound<'py, PyAny> {
    Array3::from_shape_fn((n.0, n.1, 3), |(i, j, r)| v[i * n.1 + j][r])
        .into_pyarray(py)
        .into_any()
}

/// (frames, 3) array.
fn frames_3<'py>(py: Python<'py>, v: &[[f64; 3]]) -> Bound<'py, PyAny> {
    Array2::from_shape_fn((v.len(), 3), |(k, c)| v[k][c])
        .into_pyarray(py)
        .into_any()
}

/// `_geoswim.empirical_optimal(field, fe_nodes, draws, seed, ranges)`: A_opt, DA_opt and β of a
/// data-defined system on its grid, with bootstrap standard errors
/// ([`geoswim_datadriven::empirical::optimal_with_uncertainty`]); the arrays `geoswim
/// empirical` writes as `A_opt`, `A_opt_stderr`, ... into empirical.npz.
#[pyfunction]
#[pyo3(signature = (field, *, fe_nodes=21, draws=48, seed=13, ranges=None))]
pub fn empirical_optimal<'py>(
    py: Python<'py>,
    field: PyRef<'py, crate::field::PyEmpiricalField>,
    fe_nodes: usize,
    draws: usize,
    seed: u64,
    ranges: Option<[(f64, f64); 2]>,
) -> PyResult<Bound<'py, PyDict>> {
    let settings = geoswim_datadriven::empirical::OptimalSettings {
        fe_nodes,
        draws,
        seed,
        domain: ranges,
    };
    let field = field.shared();
    let o = interruptible_data(py, move || {
        geoswim_datadriven::empirical::optimal_with_uncertainty(&field, &settings)
    })?;
    let n = (o.alpha1.len(), o.alpha2.len());
    let d = PyDict::new(py);
    d.set_item(
        "alpha1",
        Array1::from_vec(o.alpha1.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "alpha2",
        Array1::from_vec(o.alpha2.clone()).into_pyarray(py),
    )?;
    d.set_item("domain", o.domain.to_vec())?;
    d.set_item("reference", o.reference.to_vec())?;
    d.set_item("draws_used", o.draws_used)?;
    d.set_item(
        "inside",
        Array2::from_shape_fn(n, |(i, j)| o.inside[i * n.1 + j]).into_pyarray(py),
    )?;
    d.set_item("A_opt", nodes_3x2(py, n, &o.a))?;
    d.set_item("A_opt_stderr", nodes_3x2(py, n, &o.a_stderr))?;
    d.set_item("ccf_opt", nodes_3(py, n, &o.ccf))?;
    d.set_item("ccf_opt_stderr", nodes_3(py, n, &o.ccf_stderr))?;
    d.set_item("beta_opt", nodes_3(py, n, &o.beta))?;
    d.set_item("beta_opt_stderr", nodes_3(py, n, &o.beta_stderr))?;
    d.set_item(
        "ccf_stderr_bootstrap",
        nodes_3(py, n, &o.ccf_body_stderr_bootstrap),
    )?;
    Ok(d)
}

/// `_geoswim.empirical_holdout(field, source, rig, base_frame, lenient, draws, seed)`: the
/// held-out log `source` (a path or a log dict) predicted by a data-defined system: body
/// velocity with ±2σ intervals and the trajectory through SE(2) with its Monte Carlo
/// interval ([`geoswim_datadriven::empirical::predict_holdout_field`]); the arrays of
/// holdout.npz and the summary of empirical.json's `holdout`.
#[pyfunction]
#[pyo3(signature = (field, source, *, rig=None, base_frame=None, lenient=false, draws=200, seed=14))]
#[allow(clippy::too_many_arguments)]
pub fn empirical_holdout<'py>(
    py: Python<'py>,
    field: PyRef<'py, crate::field::PyEmpiricalField>,
    source: &Bound<'py, PyAny>,
    rig: Option<&Bound<'py, PyDict>>,
    base_frame: Option<String>,
    lenient: bool,
    draws: usize,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let src = self::source(source)?;
    let options = trial_options(opt_rig(rig)?, base_frame.as_deref(), lenient)?;
    let settings = geoswim_datadriven::empirical::HoldoutSettings { draws, seed };
    let field = field.shared();
    let p = interruptible_data(py, move || {
        let trial = load(&src, &options)?;
        geoswim_datadriven::empirical::predict_holdout_field(&field, &trial.motion, &settings)
    })?;
    let d = PyDict::new(py);
    d.set_item("time", Array1::from_vec(p.time.clone()).into_pyarray(py))?;
    d.set_item("measured_velocity", frames_3(py, &p.measured_velocity))?;
    d.set_item("predicted_velocity", frames_3(py, &p.predicted_velocity))?;
    d.set_item("velocity_sd", frames_3(py, &p.velocity_sd))?;
    d.set_item("measured_pose", frames_3(py, &p.measured_pose))?;
    d.set_item("predicted_pose", frames_3(py, &p.predicted_pose))?;
    d.set_item("pose_sd", frames_3(py, &p.pose_sd))?;
    d.set_item("run", Array1::from_vec(p.run.clone()).into_pyarray(py))?;
    let summary = serde_json::to_string(&p.summary)
        .map_err(|e| PyValueError::new_err(format!("holdout summary: {e}")))?;
    let json = py.import("json")?;
    d.set_item("summary", json.call_method1("loads", (summary,))?)?;
    Ok(d)
}
