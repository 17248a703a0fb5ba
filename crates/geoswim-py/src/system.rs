//! The native `System` class: a thin shell over [`geoswim_core::System`].
//!
//! Copy semantics: every input shape is copied out of its array before the
//! GIL is released, and every returned array is a new, owned, C-contiguous
//! float64 array (never a view of Rust memory).

use std::panic::AssertUnwindSafe;
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use geoswim_core::{
    CancelFlag, Event, FieldContents, Flow, Observer, Parallelism, ShapeGrid, System,
    SystemOverrides, SystemSpec, constraint_curvature,
};
use numpy::ndarray::{Array3, Array4};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::arrays::{mesh, pairs_array, v3};
use crate::errors::{core_err, data_err, internal_err};
use crate::point::{connection_method, metric_method};

/// Runs `f` with the GIL released (`py.detach`), converting a core error with
/// [`core_err`] and a panic into an internal `GeoswimError`, so no panic
/// reaches Python. Every fallible call into geoswim-core goes through here
/// (or through [`interruptible`] for calls that may take seconds).
pub fn detached<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> geoswim_core::Result<T> + Send,
{
    settle(
        py.detach(|| std::panic::catch_unwind(AssertUnwindSafe(f))),
        core_err,
    )
}

/// As [`detached`], for calls into geoswim-datadriven (errors mapped by
/// [`crate::errors::data_err`]).
pub fn detached_data<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> geoswim_datadriven::Result<T> + Send,
{
    settle(
        py.detach(|| std::panic::catch_unwind(AssertUnwindSafe(f))),
        data_err,
    )
}

/// The outcome of a call run under `catch_unwind`, as a Python result.
fn settle<T, E>(outcome: std::thread::Result<Result<T, E>>, map: fn(E) -> PyErr) -> PyResult<T> {
    match outcome {
        Ok(Ok(value)) => Ok(value),
        Ok(Err(err)) => Err(map(err)),
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic without a message".to_string());
            Err(internal_err(what))
        }
    }
}

/// How often a caller blocked in [`interruptible`] looks for Ctrl-C (and reports progress).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// How long a cancelled computation may take to notice its raised flag before the caller
/// stops waiting for it (it checks before every unit of work: a grid point, an iteration).
const CANCEL_GRACE: Duration = Duration::from_secs(10);

/// As [`detached`], for long calls (simulation, optimisation, optimal
/// coordinates, the sweep), and honouring Ctrl-C.
///
/// `f` runs on a worker thread of its own; the calling thread waits for it
/// without the GIL and, every 50 ms, takes the GIL to run Python's signal
/// handlers (`py.check_signals()`), so Ctrl-C raises `KeyboardInterrupt` at
/// once. A call that takes no observer cannot be told to stop: the abandoned
/// computation runs to its end on its worker thread and its result is dropped;
/// hence `f` owns its inputs (`'static`). Calls that can stop use
/// [`interruptible_observed`].
pub fn interruptible<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> geoswim_core::Result<T> + Send + 'static,
{
    interruptible_with(py, None, move |_| f(), core_err)
}

/// As [`interruptible`], for calls into geoswim-datadriven (reading and
/// fitting logs, synthesis); errors mapped by [`crate::errors::data_err`].
pub fn interruptible_data<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce() -> geoswim_datadriven::Result<T> + Send + 'static,
{
    interruptible_with(py, None, move |_| f(), data_err)
}

/// As [`interruptible`], for a computation that takes a core [`Observer`] (grids, the
/// optimisers, the sweep): on Ctrl-C — or when `progress` raises — the observer's flag is
/// raised, the computation stops at its next unit of work ([`geoswim_core::Error::Cancelled`])
/// and the worker is waited for, so nothing keeps running behind Python's back.
/// `progress(done, total)`, if given, is called on the calling thread with the latest
/// [`Event::Progress`] at most every 50 ms while the computation runs, and once with the final
/// count when it has finished.
pub fn interruptible_observed<T, F>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    f: F,
) -> PyResult<T>
where
    T: Send + 'static,
    F: FnOnce(&dyn Observer) -> geoswim_core::Result<T> + Send + 'static,
{
    interruptible_with(py, progress, f, core_err)
}

/// What a worker of [`interruptible_with`] reports to the waiting thread: the latest
/// progress, and the flag that thread raises to stop it.
#[derive(Debug, Default)]
struct Relay {
    cancel: CancelFlag,
    done: AtomicU64,
    total: AtomicU64,
}

impl Observer for Relay {
    fn observe(&self, event: Event<'_>) -> Flow {
        if let Event::Progress { done, total } = event {
            self.total.store(total, Ordering::Relaxed);
            self.done.fetch_max(done, Ordering::Relaxed);
        }
        self.cancel.observe(event)
    }
}

fn interruptible_with<T, E, F>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    f: F,
    map: fn(E) -> PyErr,
) -> PyResult<T>
where
    T: Send + 'static,
    E: Send + 'static,
    F: FnOnce(&dyn Observer) -> Result<T, E> + Send + 'static,
{
    let relay = Arc::new(Relay::default());
    let (tx, rx) = mpsc::channel();
    let worker_relay = Arc::clone(&relay);
    std::thread::Builder::new()
        .name("geoswim-call".into())
        .spawn(move || {
            let observer: &dyn Observer = &*worker_relay;
            // the receiver is gone only after a stop that outlived CANCEL_GRACE: drop it
            let _ = tx.send(std::panic::catch_unwind(AssertUnwindSafe(|| f(observer))));
        })
        .map_err(|e| internal_err(format!("cannot start a worker thread: {e}")))?;
    let mut rx = rx;
    let mut reported = 0;
    let report = |reported: &mut u64| -> PyResult<()> {
        let done = relay.done.load(Ordering::Relaxed);
        match progress {
            Some(callback) if done > *reported => {
                *reported = done;
                callback.call1((done, relay.total.load(Ordering::Relaxed)))?;
                Ok(())
            }
            _ => Ok(()),
        }
    };
    loop {
        // the receiver is not Sync: move it into the GIL-free closure and back
        let (received, back) = py.detach(move || (rx.recv_timeout(SIGNAL_POLL), rx));
        rx = back;
        match received {
            Ok(outcome) => {
                let value = settle(outcome, map)?;
                report(&mut reported)?;
                return Ok(value);
            }
            Err(RecvTimeoutError::Timeout) => {
                if let Err(stop) = report(&mut reported).and_then(|_| py.check_signals()) {
                    // stop the computation and wait for it: its result (Cancelled) is dropped
                    relay.cancel.cancel();
                    let _ = py.detach(move || rx.recv_timeout(CANCEL_GRACE));
                    return Err(stop);
                }
            }
            Err(RecvTimeoutError::Disconnected) => {
                return Err(internal_err("the worker thread ended without a result"));
            }
        }
    }
}

/// The keyword overrides of every constructor (`geoswim.System.preset(name, elongation=…,
/// …)`), passed by the Python layer as a dict with every key; parsed into the one
/// [`SystemOverrides`] type the CLI's flags also fill.
#[derive(FromPyObject)]
#[pyo3(from_item_all)]
struct OverridesArg {
    elongation: Option<String>,
    drag_ratio: Option<f64>,
    drag_coefficient: Option<f64>,
    base_frame: Option<String>,
    length: Option<f64>,
    head_drag: Option<f64>,
}

impl OverridesArg {
    fn parse(&self) -> geoswim_core::Result<SystemOverrides> {
        SystemOverrides::parse(
            self.elongation.as_deref(),
            self.drag_ratio,
            self.drag_coefficient,
            self.base_frame.as_deref(),
            self.length,
            self.head_drag,
        )
    }
}

/// A drag-dominated swimmer (native class; use `geoswim.System`).
///
/// Conventions: body velocity ξ = (x, y, θ) = −A(α) α̇; rows of A are
/// (x, y, θ), columns are shape variables.
#[pyclass(name = "System", module = "geoswim._geoswim", frozen)]
pub struct PySystem {
    inner: System,
}

impl PySystem {
    /// The wrapped core system.
    pub fn inner(&self) -> &System {
        &self.inner
    }

    /// Wraps a core system.
    pub fn from_core(inner: System) -> Self {
        Self { inner }
    }
}

pub(crate) fn shape_vec(alpha: &PyArrayLike1<'_, f64, AllowTypeChange>) -> Vec<f64> {
    alpha.as_array().iter().copied().collect()
}

/// Runs the point evaluation `f` at the shape `alpha` (copied out of its array first) with
/// the GIL released ([`detached`]).
pub(crate) fn at_shape<T, F>(
    py: Python<'_>,
    alpha: &PyArrayLike1<'_, f64, AllowTypeChange>,
    f: F,
) -> PyResult<T>
where
    T: Send,
    F: FnOnce(&[f64]) -> geoswim_core::Result<T> + Send,
{
    let alpha = shape_vec(alpha);
    detached(py, || f(&alpha))
}

connection_method!(
    PySystem,
    "The local connection A(α), shape (3, m): ξ = −A(α) α̇, rows (x, y, θ)."
);
metric_method!(
    PySystem,
    "The power metric M(α), shape (m, m): the Schur complement M = M_αα − ω_αᵀ ω_ξ⁻¹ ω_α of the dissipation matrix [[ω_ξ, ω_α], [ω_αᵀ, M_αα]], so the dissipated power is α̇ᵀ M α̇."
);

#[pymethods]
impl PySystem {
    /// A system from `source` — `"preset"` (`value` is `purcell`, `serpenoid`, `piecewise`,
    /// …), `"file"` (a system file's path, TOML `version = 1`) or `"text"` (the text of a
    /// system file; errors name it `<string>`) — with `overrides` (a dict with the keys
    /// `elongation` (`"none"`, `"quadratic:B"`: λ = 1 + Bκ², `"absolute:B"`: λ = 1 + B|κ|),
    /// `drag_ratio`, `drag_coefficient`, `base_frame` (`"center"`, `"com-mean"`, `"tail"`,
    /// `"head"`), `length`, `head_drag` (c_head ≥ 0 of an isotropic point drag F = −c_head v
    /// at the head tip, docs/physics.md §6), each None or a value) applied before
    /// validation. Raises ConfigError, or FileNotFoundError / PermissionError / OSError for a
    /// file that cannot be read.
    #[staticmethod]
    fn build(
        py: Python<'_>,
        source: &str,
        value: String,
        overrides: OverridesArg,
    ) -> PyResult<Self> {
        let read = match source {
            "preset" | "file" | "text" => source.to_string(),
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown system source '{other}' (preset, file, text)"
                )));
            }
        };
        let inner = detached(py, move || {
            let mut spec = match read.as_str() {
                "preset" => SystemSpec::preset(&value)?,
                "file" => SystemSpec::from_toml_file(Path::new(&value))?,
                _ => SystemSpec::from_toml_str(&value, Path::new("<string>"))?,
            };
            overrides.parse()?.apply(&mut spec);
            System::new(spec)
        })?;
        Ok(PySystem { inner })
    }

    /// The name used in outputs.
    #[getter]
    fn name(&self) -> String {
        self.inner.name()
    }

    /// Number of shape variables m.
    #[getter]
    fn n_shapes(&self) -> usize {
        self.inner.n_shapes()
    }

    /// The default shape window: one (lo, hi) per shape variable.
    #[getter]
    fn default_range(&self) -> Vec<(f64, f64)> {
        self.inner.default_range()
    }

    /// The constraint curvature DA_ij = −(∂A_j/∂α_i − ∂A_i/∂α_j) + [A_i, A_j].
    ///
    /// Shape (3,) for m = 2; for any other m, shape (pairs, 3) with one row
    /// per pair (i, j), i < j, in lexicographic order ((0, 3) for m = 1).
    fn ccf<'py>(
        &self,
        py: Python<'py>,
        alpha: PyArrayLike1<'py, f64, AllowTypeChange>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let d = at_shape(py, &alpha, |a| constraint_curvature(&self.inner, a))?;
        Ok(if self.inner.n_shapes() == 2 && d.len() == 1 {
            v3(py, &d[0]).to_dyn().clone()
        } else {
            pairs_array(py, &d).to_dyn().clone()
        })
    }

    /// Total physical length L ∫₀¹ λ(κ(α, u)) du.
    fn total_length(
        &self,
        py: Python<'_>,
        alpha: PyArrayLike1<'_, f64, AllowTypeChange>,
    ) -> PyResult<f64> {
        at_shape(py, &alpha, |a| self.inner.total_length(a))
    }

    /// A, M and the CCF on an n×n uniform grid (systems with m = 2 only).
    ///
    /// `ranges` is one (lo, hi) per shape variable (default: `default_range`).
    /// Returns a dict of new arrays: `alpha1`, `alpha2` (n, n) with indexing
    /// 'ij'; `A` (n, n, 3, m); `metric` (n, n, m, m); `ccf` (n, n, 3). Points
    /// are computed in parallel without the GIL, bit-identical to point
    /// evaluations; Ctrl-C stops the grid within one point
    /// ([`interruptible_observed`]). `progress`, if given, is called as
    /// `progress(points_done, points_total)` at most every 50 ms and once at
    /// the end; an exception it raises stops the grid and ends the call.
    #[pyo3(signature = (n, ranges=None, progress=None))]
    fn connection_grid<'py>(
        &self,
        py: Python<'py>,
        n: usize,
        ranges: Option<Vec<(f64, f64)>>,
        progress: Option<Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let m = self.inner.n_shapes();
        if m != 2 {
            return Err(PyValueError::new_err(format!(
                "connection_grid needs a system with 2 shape variables; '{}' has {m} \
                 (evaluate connection/metric/ccf point by point instead)",
                self.inner.name()
            )));
        }
        if n < 2 {
            return Err(PyValueError::new_err(format!(
                "connection_grid needs n >= 2 points per axis, got {n}"
            )));
        }
        let ranges = ranges.unwrap_or_else(|| self.inner.default_range());
        if ranges.len() != m {
            return Err(PyValueError::new_err(format!(
                "range needs one (lo, hi) per shape variable ({m}), got {}",
                ranges.len()
            )));
        }
        if let Some((lo, hi)) = ranges
            .iter()
            .find(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo < hi))
        {
            return Err(PyValueError::new_err(format!(
                "range needs finite lo < hi, got ({lo}, {hi})"
            )));
        }
        let grid = detached(py, || ShapeGrid::uniform_ranges(n, &ranges))?;
        let (axis1, axis2) = match grid.axes() {
            [a1, a2] => (a1.clone(), a2.clone()),
            _ => return Err(internal_err("a 2-D grid without two axes")),
        };
        let contents = FieldContents {
            metric: true,
            ccf: true,
        };
        // every point is computed independently, whatever the observer, so the field equals
        // the point evaluations bit for bit
        let system = self.inner.clone();
        let field = interruptible_observed(py, progress.as_ref(), move |observer| {
            system.field_observed(&grid, contents, Parallelism::Rayon, observer)
        })?;
        let (connection, metric, ccf) = (field.connection, field.metric, field.ccf);
        let (alpha1, alpha2) = mesh(py, &axis1, &axis2);
        let a = Array4::from_shape_vec((n, n, 3, m), connection).map_err(internal_err)?;
        let metric = Array4::from_shape_vec((n, n, m, m), metric).map_err(internal_err)?;
        let ccf = Array3::from_shape_vec((n, n, 3), ccf).map_err(internal_err)?;
        let out = PyDict::new(py);
        out.set_item("alpha1", alpha1)?;
        out.set_item("alpha2", alpha2)?;
        out.set_item("A", a.into_pyarray(py))?;
        out.set_item("metric", metric.into_pyarray(py))?;
        out.set_item("ccf", ccf.into_pyarray(py))?;
        Ok(out)
    }

    /// The system as a TOML system file (`version = 1`), overrides included.
    fn to_toml(&self) -> String {
        self.inner.spec().to_toml()
    }

    /// Pickle support: rebuilt from `to_toml()` by `build("text", …)` without overrides.
    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyTuple>> {
        let py = slf.py();
        let ctor = py
            .get_type::<PySystem>()
            .getattr(pyo3::intern!(py, "build"))?;
        let text = slf.get().inner.spec().to_toml();
        let overrides = PyDict::new(py);
        for key in [
            "elongation",
            "drag_ratio",
            "drag_coefficient",
            "base_frame",
            "length",
            "head_drag",
        ] {
            overrides.set_item(key, py.None())?;
        }
        let args = PyTuple::new(
            py,
            [
                "text".into_pyobject(py)?.into_any(),
                text.into_pyobject(py)?.into_any(),
                overrides.into_any(),
            ],
        )?;
        PyTuple::new(py, [ctor, args.into_any()])
    }

    /// Systems are equal when their definitions (specs) are equal.
    fn __eq__(&self, other: PyRef<'_, Self>) -> bool {
        self.inner.spec() == other.inner.spec()
    }

    fn __repr__(&self) -> String {
        format!(
            "<geoswim._geoswim.System '{}' ({} shape variables)>",
            self.inner.name(),
            self.inner.n_shapes()
        )
    }
}
