//! The Python exception hierarchy and the one mapping from [`geoswim_core::Error`].
//!
//! ```text
//! Exception
//! └── GeoswimError          anything geoswim raises that is not an OSError
//!     ├── ConfigError       unknown preset, invalid parameter, unreadable system file
//!     ├── ShapeError        shape of the wrong length, non-finite shape
//!     ├── SingularError     singular Pfaffian drag block ω_ξ
//!     └── StretchError      non-positive stretch λ, or κ outside a tabulated curve
//! FileNotFoundError / PermissionError / OSError   for `Error::Io`, by `io::ErrorKind`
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

/// Converts a core error into the matching Python exception (see the module docs).
pub fn core_err(err: Error) -> PyErr {
    let message = err.to_string();
    match err {
        Error::UnknownPreset { .. } | Error::InvalidParameter { .. } | Error::SystemFile { .. } => {
            ConfigError::new_err(message)
        }
        Error::ShapeDimension { .. } | Error::NonFiniteShape { .. } => ShapeError::new_err(message),
        Error::SingularPfaffian { .. } => SingularError::new_err(message),
        Error::NonPositiveStretch { .. } | Error::ElongationOutOfRange { .. } => {
            StretchError::new_err(message)
        }
        Error::Io {
            action,
            path,
            source,
        } => {
            let path = path.display().to_string();
            // (errno, strerror, filename) fills OSError.errno/.strerror/.filename.
            match (source.kind(), source.raw_os_error()) {
                (ErrorKind::NotFound, Some(errno)) => {
                    PyFileNotFoundError::new_err((errno, action, path))
                }
                (ErrorKind::NotFound, None) => PyFileNotFoundError::new_err(message),
                (ErrorKind::PermissionDenied, Some(errno)) => {
                    PyPermissionError::new_err((errno, action, path))
                }
                (ErrorKind::PermissionDenied, None) => PyPermissionError::new_err(message),
                (_, Some(errno)) => PyOSError::new_err((errno, action, path)),
                (_, None) => PyOSError::new_err(message),
            }
        }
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

/// Adds the exception classes to the native module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("GeoswimError", py.get_type::<GeoswimError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("SingularError", py.get_type::<SingularError>())?;
    m.add("StretchError", py.get_type::<StretchError>())?;
    Ok(())
}
