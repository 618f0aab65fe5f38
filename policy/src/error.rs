//! Errors of the policy crate: every message names the file, field or value at fault.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    #[error("policy config: {0}")]
    Config(String),
    #[error("{path}: {reason}")]
    Checkpoint { path: PathBuf, reason: String },
    #[error("feature size: {what} has {got} numbers per frame, expected {expected}")]
    FeatureSize { what: String, expected: usize, got: usize },
    #[error("{0}")]
    Input(String),
    #[error("data: {0}")]
    Data(String),
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
    #[error(transparent)]
    Motion(#[from] ringside_motion::MotionError),
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
}

impl PolicyError {
    pub fn checkpoint(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        PolicyError::Checkpoint { path: path.into(), reason: reason.into() }
    }
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        PolicyError::Io { path: path.into(), source }
    }
}

pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
