//! The Python exception hierarchy and the one mapping from [`geoswim_core::Error`].
//!
//! ```text
//! Exception
//! └── GeoswimError          anything geoswim raises that is not an OSError
//!     ├── ConfigError       unknown preset, invalid parameter, unreadable system file
//!     ├── ShapeError        shape of the wrong length, non-finite shape
//!     ├── SingularError     singular Pfaffian drag block ω_ξ
//!     ├── StretchError      non-positive stretch λ, or κ outside a tabulated curve
//!     ├── LogError          a recording that does not follow its format, a channel whose
//!     │                     schema cannot be decoded, a file with nothing geoswim can use
//!     ├── RigError          an incomplete or inconsistent marker rig
//!     └── DataError         measured data that cannot give a result (missing marker,
//!                           duplicate stamps, too few samples)
//! FileNotFoundError / PermissionError / OSError   for `Error::Io`, by `io::ErrorKind`
//! KeyboardInterrupt                                 for `Error::Cancelled` (stopped by an observer)
//! ```
//!
//! # Adding a variant to `geoswim_core::Error`
//!
//! The core enum is `#[non_exhaustive]`, so a new variant compiles here and
//! falls into the final arm of [`core_err`] (a plain `GeoswimError`). To give
//! it a class of its own: add an arm to [`core_err`], and if it needs a new
//! class, add a `create_exception!` below, register it in `lib.rs`
//! ([`register`]), list it in `python/geoswim/_geoswim.pyi` and re-export it
//! from `python/geoswim/__init__.py`. Then add a case to `tests/test_errors.py`.

use std::io::ErrorKind;

use geoswim_core::Error;
use geoswim_datadriven::Error as DataPathError;
use pyo3::exceptions::{PyException, PyFileNotFoundError, PyOSError, PyPermissionError};
use pyo3::prelude::*;

pyo3::create_exception!(
    geoswim,
    GeoswimError,
    PyException,
    "Base class of every error raised by geoswim (other than OSError subclasses for files)."
);
pyo3::create_exception!(
    geoswim,
    ConfigError,
    GeoswimError,
    "An unknown preset, a parameter outside its domain, or a system file that does not parse."
);
pyo3::create_exception!(
    geoswim,
    ShapeError,
    GeoswimError,
    "A shape with the wrong number of coordinates, the wrong dimensions, or a NaN/inf coordinate."
);
pyo3::create_exception!(
    geoswim,
    SingularError,
    GeoswimError,
    "The drag block ω_ξ of the Pfaffian is singular: the body cannot resist some rigid motion."
);
pyo3::create_exception!(
    geoswim,
    StretchError,
    GeoswimError,
    "The elongation law gave a non-positive stretch λ, or κ fell outside a tabulated curve."
);

pyo3::create_exception!(
    geoswim,
    LogError,
    GeoswimError,
    "A recording that does not follow its format (naming the line or byte), a channel whose \
     schema cannot be decoded, or a file that holds nothing geoswim can use."
);
pyo3::create_exception!(
    geoswim,
    RigError,
    GeoswimError,
    "A marker rig (the geoswim.rig record or a rig file) that is incomplete or inconsistent."
);
pyo3::create_exception!(
    geoswim,
    DataError,
    GeoswimError,
    "Measured data that cannot give a result: a missing marker, duplicate stamps, too few samples."
);

/// An `OSError` subclass chosen by the kind of `source`, with errno, message and file name.
fn io_err(source: &std::io::Error, action: &str, path: String, message: String) -> PyErr {
    // (errno, strerror, filename) fills OSError.errno/.strerror/.filename,
    // and OSError picks the subclass of the errno (e.g. IsADirectoryError).
    match (source.kind(), source.raw_os_error()) {
        (ErrorKind::NotFound, Some(errno)) => {
            PyFileNotFoundError::new_err((errno, action.to_string(), path))
        }
        (ErrorKind::NotFound, None) => PyFileNotFoundError::new_err(message),
        (ErrorKind::PermissionDenied, Some(errno)) => {
            PyPermissionError::new_err((errno, action.to_string(), path))
        }
        (ErrorKind::PermissionDenied, None) => PyPermissionError::new_err(message),
        (_, Some(errno)) => PyOSError::new_err((errno, action.to_string(), path)),
        (_, None) => PyOSError::new_err(message),
    }
}

/// Converts a data-path error into the matching Python exception (see the module docs).
///
/// `Io` → FileNotFoundError / PermissionError / OSError by kind (`.filename` is
/// the file); `Format`, `Schema`, `Unsupported` → LogError; `Rig` → RigError;
/// `Data` → DataError; `InvalidParameter` → ConfigError; `Core` → [`core_err`].
/// A message naming the CLI flag `--lenient` names the keyword `lenient=True` instead.
pub fn data_err(err: DataPathError) -> PyErr {
    let message = err.to_string().replace("--lenient", "lenient=True");
    match err {
        DataPathError::Io { path, source } => {
            let action = format!("{source}");
            io_err(&source, &action, path.display().to_string(), message)
        }
        DataPathError::Format { .. }
        | DataPathError::Schema { .. }
        | DataPathError::Unsupported { .. } => LogError::new_err(message),
        DataPathError::Rig { .. } => RigError::new_err(message),
        DataPathError::Data { .. } => DataError::new_err(message),
        DataPathError::InvalidParameter { .. } => ConfigError::new_err(message),
        DataPathError::Core(e) => core_err(e),
        // `Error` is non-exhaustive: future variants land here until they get an arm.
        _ => GeoswimError::new_err(message),
    }
}

/// Converts a core error into the matching Python exception (see the module docs).
///
/// A wrapped error (`Error::AlongGait`) gets the class of the error it wraps
/// and the full message of the wrapper.
pub fn core_err(err: Error) -> PyErr {
    let message = err.to_string();
    let mut cause = &err;
    while let Error::AlongGait { source, .. } = cause {
        cause = source;
    }
    match cause {
        Error::UnknownPreset { .. } | Error::InvalidParameter { .. } | Error::SystemFile { .. } => {
            ConfigError::new_err(message)
        }
        Error::ShapeDimension { .. }
        | Error::NonFiniteShape { .. }
        | Error::OutsideDomain { .. }
        | Error::OutsideSupport { .. } => ShapeError::new_err(message),
        Error::SingularPfaffian { .. } => SingularError::new_err(message),
        Error::NonPositiveStretch { .. } | Error::ElongationOutOfRange { .. } => {
            StretchError::new_err(message)
        }
        Error::Io {
            action,
            path,
            source,
        } => io_err(source, action, path.display().to_string(), message),
        // stopped by its observer: what Ctrl-C raises in Python
        Error::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err(message),
        // `Error` is non-exhaustive: future variants land here until they get an arm.
        _ => GeoswimError::new_err(message),
    }
}

/// An internal failure (a panic caught at the boundary, an inconsistent array
/// shape): a `GeoswimError` asking for a bug report.
pub fn internal_err(what: impl std::fmt::Display) -> PyErr {
    GeoswimError::new_err(format!(
        "internal error in geoswim (please report it): {what}"
    ))
}

/// One sample of each core error, by name, for the tests of [`core_err`]
/// (`tests/test_errors.py`); `None` for an unknown name.
pub fn sample_error(kind: &str) -> Option<Error> {
    let shape = vec![0.5, -0.3];
    let io = |kind: ErrorKind, errno: i32| Error::Io {
        action: "cannot read system file",
        path: "/nowhere/system.toml".into(),
        source: if errno == 0 {
            std::io::Error::new(kind, "synthetic")
        } else {
            std::io::Error::from_raw_os_error(errno)
        },
    };
    Some(match kind {
        "unknown_preset" => Error::UnknownPreset {
            name: "snail".into(),
            known: geoswim_core::PRESETS.join(", "),
        },
        "invalid_parameter" => Error::invalid("drag_ratio", "must be finite"),
        "system_file" => Error::SystemFile {
            path: "<string>".into(),
            message: "unknown field `drag_ration`".into(),
        },
        "shape_dimension" => Error::ShapeDimension {
            expected: 2,
            got: 3,
        },
        "non_finite_shape" => Error::NonFiniteShape {
            shape: vec![f64::NAN, 0.0],
        },
        "singular_pfaffian" => Error::SingularPfaffian { shape, rcond: 0.0 },
        "non_positive_stretch" => Error::NonPositiveStretch {
            shape,
            kappa: 5.0,
            lambda: -1.5,
        },
        "elongation_out_of_range" => Error::ElongationOutOfRange {
            shape,
            kappa: 3.0,
            lo: -2.0,
            hi: 2.0,
        },
        "along_gait" => Error::AlongGait {
            t: 0.25,
            source: Box::new(Error::AlongGait {
                t: 0.5,
                source: Box::new(Error::SingularPfaffian { shape, rcond: 0.0 }),
            }),
        },
        "io_not_found" => io(ErrorKind::NotFound, 2),
        "io_not_found_no_errno" => io(ErrorKind::NotFound, 0),
        "io_permission_denied" => io(ErrorKind::PermissionDenied, 13),
        "io_permission_denied_no_errno" => io(ErrorKind::PermissionDenied, 0),
        "io_is_a_directory" => io(ErrorKind::IsADirectory, 21),
        "io_other_no_errno" => io(ErrorKind::Other, 0),
        "cancelled" => Error::Cancelled,
        _ => return None,
    })
}

/// `_geoswim._sample_error(kind)`: the Python exception [`core_err`] makes
/// of [`sample_error`]`(kind)` (returned, not raised). For the tests only.
#[pyfunction]
#[pyo3(name = "_sample_error")]
pub fn py_sample_error(py: Python<'_>, kind: &str) -> PyResult<Py<PyAny>> {
    let err = sample_error(kind).ok_or_else(|| {
        pyo3::exceptions::PyValueError::new_err(format!("no sample error named '{kind}'"))
    })?;
    Ok(core_err(err).into_value(py).into_any())
}

/// Adds the exception classes to the native module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GeoswimError", py.get_type::<GeoswimError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("SingularError", py.get_type::<SingularError>())?;
    m.add("StretchError", py.get_type::<StretchError>())?;
    m.add("LogError", py.get_type::<LogError>())?;
    m.add("RigError", py.get_type::<RigError>())?;
    m.add("DataError", py.get_type::<DataError>())?;
    m.add_function(pyo3::wrap_pyfunction!(py_sample_error, m)?)?;
    Ok(())
}

/// An error of writing files (geoswim-output's `anyhow` chain): `OSError` when its root
/// cause is one (with the whole chain, which names the file, as its message), else
/// `GeoswimError`.
pub fn output_err(err: anyhow::Error) -> PyErr {
    let message = format!("{err:#}");
    match err.root_cause().downcast_ref::<std::io::Error>() {
        Some(io) if io.kind() == ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        Some(io) if io.kind() == ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        Some(_) => PyOSError::new_err(message),
        None => GeoswimError::new_err(message),
    }
}
