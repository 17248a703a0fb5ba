//! The one error type of geoswim-core.
//!
//! Every variant carries the numbers or names a user needs to find the cause:
//! the field of a configuration, the shape at which a computation failed.

use std::path::PathBuf;

/// Errors of geoswim-core. Bad input is always an `Err`, never a panic.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A preset name that does not exist.
    #[error("unknown system preset '{name}' (known presets: {known})")]
    UnknownPreset {
        /// The name given.
        name: String,
        /// The known names, comma separated.
        known: String,
    },
    /// A parameter outside its domain.
    #[error("invalid value for '{field}': {message}")]
    InvalidParameter {
        /// Dotted path of the field, e.g. `drag_ratio` or `curvature.lengths`.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// A system file that does not parse (unknown key, wrong type, bad version).
    #[error("cannot read system file {}: {message}", path.display())]
    SystemFile {
        /// The file.
        path: PathBuf,
        /// The parser's message, naming the key and line.
        message: String,
    },
    /// A shape with the wrong number of coordinates.
    #[error("shape has {got} coordinates but the system has {expected} shape variables")]
    ShapeDimension {
        /// Shape variables of the system.
        expected: usize,
        /// Coordinates given.
        got: usize,
    },
    /// A shape with a NaN or infinite coordinate.
    #[error("shape {shape:?} is not finite")]
    NonFiniteShape {
        /// The offending shape.
        shape: Vec<f64>,
    },
    /// The body-velocity block ω_ξ of the Pfaffian cannot be inverted.
    #[error(
        "the drag block ω_ξ is singular at shape {shape:?} (reciprocal condition {rcond:.3e}): \
         the body cannot resist some rigid motion (zero drag coefficient or drag ratio?)"
    )]
    SingularPfaffian {
        /// Shape at which it happened.
        shape: Vec<f64>,
        /// Reciprocal condition number of the scaled ω_ξ.
        rcond: f64,
    },
    /// The elongation model gave a non-positive stretch.
    #[error("stretch λ = {lambda} ≤ 0 at curvature κ = {kappa} (shape {shape:?})")]
    NonPositiveStretch {
        /// Shape.
        shape: Vec<f64>,
        /// Local curvature.
        kappa: f64,
        /// Stretch.
        lambda: f64,
    },
    /// A tabulated elongation curve asked outside its table.
    #[error(
        "curvature κ = {kappa} is outside the tabulated elongation curve [{lo}, {hi}] (shape {shape:?})"
    )]
    ElongationOutOfRange {
        /// Shape.
        shape: Vec<f64>,
        /// Local curvature.
        kappa: f64,
        /// Table start.
        lo: f64,
        /// Table end.
        hi: f64,
    },
    /// A shape outside the domain of a field defined on a grid.
    #[error("shape {shape:?} is outside the domain {domain:?} of the optimal coordinates")]
    OutsideDomain {
        /// Shape.
        shape: Vec<f64>,
        /// The domain, one (lo, hi) per shape variable.
        domain: Vec<(f64, f64)>,
    },
    /// A shape outside the support of a data-defined connection (no samples there).
    #[error("shape {shape:?} is outside the support of the empirical connection ({support})")]
    OutsideSupport {
        /// Shape.
        shape: Vec<f64>,
        /// Where the support is, in words (its supported region and bounding box).
        support: String,
    },
    /// A failure at one instant of a gait.
    #[error("along the gait at t = {t:.6}: {source}")]
    AlongGait {
        /// Gait phase (periods).
        t: f64,
        /// What failed there.
        source: Box<Error>,
    },
    /// The computation was stopped by its observer ([`crate::observe`]) before it finished;
    /// nothing of it is returned.
    #[error("cancelled before the computation finished")]
    Cancelled,
    /// An operating-system error on a named file.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done ("cannot read", "cannot write").
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// Result alias of geoswim-core.
pub type Result<T> = std::result::Result<T, Error>;

/// A conversion that cannot fail (e.g. an [`crate::Objective`] passed where its text is also
/// accepted) has no error to convert.
impl From<std::convert::Infallible> for Error {
    fn from(never: std::convert::Infallible) -> Self {
        match never {}
    }
}

impl Error {
    /// `Ok` when `v` is finite and positive, else an [`Error::InvalidParameter`] naming `field`.
    pub fn check_positive(field: &str, v: f64) -> Result<()> {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Self::invalid(
                field,
                format!("must be positive and finite, got {v}"),
            ))
        }
    }

    /// Shorthand for [`Error::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self::InvalidParameter {
            field: field.into(),
            message: message.into(),
        }
    }
}
