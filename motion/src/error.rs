//! Errors of the motion crate. Each names the file, line or field at fault.

use std::path::PathBuf;

/// An error of the motion crate: reading or writing a file, or a value that the readers and checks refuse.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// A file that could not be opened, read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A text format (BVH, map file) that cannot be parsed; `line` is 1-based.
    #[error("{path}:{line}: {reason}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The line at fault, 1-based.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A binary or container format with a missing or malformed field.
    #[error("{path}: field `{field}`: {reason}")]
    Field {
        /// The file.
        path: PathBuf,
        /// The field (array key, header entry) at fault.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A value that is NaN or infinite where only finite numbers make sense (positions, rotations, fps).
    #[error("{what}: {field} is NaN or infinite")]
    NonFinite {
        /// The thing checked (a clip, a frame of a bout).
        what: String,
        /// The quantity that holds the value.
        field: String,
    },
    /// A value that is finite but not acceptable (a wrong shape, length, frame rate or range).
    #[error("{what}: {reason}")]
    Invalid {
        /// The thing checked.
        what: String,
        /// Why it is refused.
        reason: String,
    },
}

impl MotionError {
    /// An [`MotionError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MotionError::Io { path: path.into(), source }
    }
    /// A [`MotionError::Parse`] at 1-based `line` of `path`.
    pub fn parse(path: impl Into<PathBuf>, line: usize, reason: impl Into<String>) -> Self {
        MotionError::Parse { path: path.into(), line, reason: reason.into() }
    }
    /// A [`MotionError::Field`] for `field` of `path`.
    pub fn field(path: impl Into<PathBuf>, field: impl Into<String>, reason: impl Into<String>) -> Self {
        MotionError::Field { path: path.into(), field: field.into(), reason: reason.into() }
    }
}

/// A result whose error is, by default, a [`MotionError`].
pub type Result<T, E = MotionError> = std::result::Result<T, E>;
