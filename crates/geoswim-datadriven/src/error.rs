//! The one error type of geoswim-datadriven.
//!
//! Every variant names where the problem is: the file, and inside it the
//! line, byte offset, channel, field or time stamp. Bad input is always an
//! `Err`, never a panic and never a silently wrong number.

use std::path::PathBuf;

/// Errors of the data path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// The operating system refused to read or write a file.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A file whose content does not follow its format.
    #[error("{}: {position}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// Where in the file: `line 7`, `byte 1234`, `record 12 (chunk at byte 880)`.
        position: String,
        /// What is wrong.
        message: String,
    },
    /// A channel whose schema cannot be decoded or lacks a field geoswim needs.
    #[error("{}: channel '{channel}' (schema '{schema}'): {message}", path.display())]
    Schema {
        /// The file.
        path: PathBuf,
        /// The channel's topic.
        channel: String,
        /// The schema name.
        schema: String,
        /// What is missing or wrong, naming the field.
        message: String,
    },
    /// A file that is valid but holds nothing geoswim can use, or a format variant it does not read.
    #[error("{}: {message}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is missing or unsupported.
        message: String,
    },
    /// A rig description (the `geoswim.rig` record or a `--rig` file) that is incomplete or inconsistent.
    #[error("rig description ({origin}): field '{field}': {message}")]
    Rig {
        /// Where the rig came from (file name or `metadata record geoswim.rig`).
        origin: String,
        /// The field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Measured data that cannot give a result (a missing marker, duplicate stamps, too few samples).
    #[error("{context}: {message}")]
    Data {
        /// The recording and, where known, the frame or time stamp.
        context: String,
        /// What is wrong.
        message: String,
    },
    /// An invalid setting (fit options, cleaning options).
    #[error("invalid value for '{field}': {message}")]
    InvalidParameter {
        /// The option.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// An error of the model layer.
    #[error(transparent)]
    Core(#[from] geoswim_core::Error),
}

/// Result alias of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A [`Error::Format`] error.
    pub fn format(
        path: impl Into<PathBuf>,
        position: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Format {
            path: path.into(),
            position: position.into(),
            message: message.into(),
        }
    }

    /// A [`Error::Io`] error.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A [`Error::Data`] error.
    pub fn data(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Data {
            context: context.into(),
            message: message.into(),
        }
    }

    /// A [`Error::InvalidParameter`] error.
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidParameter {
            field: field.into(),
            message: message.into(),
        }
    }
}
