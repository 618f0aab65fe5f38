//! Errors of the physics crate. Each names the fighter, joint, field or value at fault.

use ringside_motion::skeleton::JOINT_NAMES;

/// An error of the physics crate: a bad pose, configuration or body parameter, or a failure of the motion
/// loader or of the cross-check engine.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PhysicsError {
    /// A pose handed to the physics holds NaN or an infinite value.
    #[error("fighter {fighter}: {field} of joint {joint} ({}) is NaN or infinite", JOINT_NAMES[*joint])]
    NonFinitePose {
        /// 0 or 1.
        fighter: usize,
        /// Joint index, 0..21.
        joint: usize,
        /// `"position"` or `"rotation"`.
        field: &'static str,
    },
    /// A configuration field out of its range.
    #[error("physics config: `{field}` = {value}: {reason}")]
    Config {
        /// The field's name, e.g. `"tolerance_m"`.
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// The range it must lie in.
        reason: String,
    },
    /// A body-model parameter out of its range.
    #[error("body model: `{field}` = {value}: {reason}")]
    Body {
        /// The field's name, e.g. `"tolerance_m"`.
        field: &'static str,
        /// The value given, as text.
        value: String,
        /// The range it must lie in.
        reason: String,
    },
    /// Loading or converting motion (a BVH for the benchmark bout).
    #[error("{0}")]
    Motion(String),
    /// The time step of a physics step.
    #[error("physics step: dt_s = {0} must be finite and positive")]
    TimeStep(f64),
    /// The cross-check engine (MuJoCo) refused the model or failed.
    #[error("{0}")]
    Engine(String),
}

impl PhysicsError {
    pub(crate) fn config(field: &'static str, value: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        PhysicsError::Config { field, value: value.to_string(), reason: reason.into() }
    }
    pub(crate) fn body(field: &'static str, value: impl std::fmt::Display, reason: impl Into<String>) -> Self {
        PhysicsError::Body { field, value: value.to_string(), reason: reason.into() }
    }
}

/// Checks that every joint position and rotation of `pose` is finite; the error names `fighter` and the joint.
pub fn check_pose(fighter: usize, pose: &ringside_motion::Pose) -> Result<(), PhysicsError> {
    for j in 0..ringside_motion::J {
        if !pose.positions[j].is_finite() {
            return Err(PhysicsError::NonFinitePose { fighter, joint: j, field: "position" });
        }
        if !pose.rotations[j].is_finite() {
            return Err(PhysicsError::NonFinitePose { fighter, joint: j, field: "rotation" });
        }
    }
    Ok(())
}

/// A result whose error is, by default, a [`PhysicsError`].
pub type Result<T, E = PhysicsError> = std::result::Result<T, E>;
