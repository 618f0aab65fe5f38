//! Errors of the motion crate. Each names the file, line or field at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    /// A text format (BVH, map file) that cannot be parsed; `line` is 1-based.
    #[error("{path}:{line}: {reason}")]
    Parse { path: PathBuf, line: usize, reason: String },
    /// A binary or container format with a missing or malformed field.
    #[error("{path}: field `{field}`: {reason}")]
    Field { path: PathBuf, field: String, reason: String },
    #[error("{what}: {field} is NaN or infinite")]
    NonFinite { what: String, field: String },
    #[error("{what}: {reason}")]
    Invalid { what: String, reason: String },
}

impl MotionError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        MotionError::Io { path: path.into(), source }
    }
    pub fn parse(path: impl Into<PathBuf>, line: usize, reason: impl Into<String>) -> Self {
        MotionError::Parse { path: path.into(), line, reason: reason.into() }
    }
    pub fn field(path: impl Into<PathBuf>, field: impl Into<String>, reason: impl Into<String>) -> Self {
        MotionError::Field { path: path.into(), field: field.into(), reason: reason.into() }
    }
}

pub type Result<T, E = MotionError> = std::result::Result<T, E>;
