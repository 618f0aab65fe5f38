//! Errors of the policy crate: every message names the file, field or value at fault.

use std::path::PathBuf;

/// An error of the policy crate.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// A model configuration that is inconsistent or out of range.
    #[error("policy config: {0}")]
    Config(String),
    /// A model directory or weights file that is missing, unreadable or does not match its config.
    #[error("{path}: {reason}")]
    Checkpoint {
        /// The file or directory at fault.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A feature of the wrong length for the model.
    #[error("feature size: {what} has {got} numbers per frame, expected {expected}")]
    FeatureSize {
        /// The feature at fault.
        what: String,
        /// Numbers per frame the model takes.
        expected: usize,
        /// Numbers per frame given.
        got: usize,
    },
    /// An argument or input the policy cannot use (e.g. a bad model average, a failed benchmark peer).
    #[error("{0}")]
    Input(String),
    /// Training or evaluation data that cannot be used (too short, empty, inconsistent).
    #[error("data: {0}")]
    Data(String),
    /// An error raised by libtorch.
    #[error("torch: {0}")]
    Torch(#[from] tch::TchError),
    /// An error of the motion crate (reading motion, features, statistics).
    #[error(transparent)]
    Motion(#[from] ringside_motion::MotionError),
    /// A file that could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

impl PolicyError {
    /// A [`PolicyError::Checkpoint`] for `path`.
    pub fn checkpoint(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        PolicyError::Checkpoint { path: path.into(), reason: reason.into() }
    }
    /// A [`PolicyError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        PolicyError::Io { path: path.into(), source }
    }
}

/// A result whose error is, by default, a [`PolicyError`].
pub type Result<T, E = PolicyError> = std::result::Result<T, E>;
