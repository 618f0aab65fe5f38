//! Global poses and clips on the 21-joint skeleton.

use glam::{DMat3, DVec3};

use crate::error::MotionError;
use crate::skeleton::J;

/// One frame of one fighter: global joint positions (metres, Y-up) and global joint rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub positions: [DVec3; J],
    pub rotations: [DMat3; J],
}

impl Default for Pose {
    fn default() -> Self {
        Pose { positions: [DVec3::ZERO; J], rotations: [DMat3::IDENTITY; J] }
    }
}

impl Pose {
    /// Rejects NaN or infinite values; `what` names the source in the error.
    pub fn check_finite(&self, what: &str) -> Result<(), MotionError> {
        for j in 0..J {
            if !self.positions[j].is_finite() {
                return Err(MotionError::NonFinite { what: what.to_string(), field: format!("position of joint {j}") });
            }
            if !self.rotations[j].is_finite() {
                return Err(MotionError::NonFinite { what: what.to_string(), field: format!("rotation of joint {j}") });
            }
        }
        Ok(())
    }

    /// The same pose moved by `delta` (metres).
    pub fn translated(&self, delta: DVec3) -> Pose {
        let mut out = *self;
        for p in &mut out.positions {
            *p += delta;
        }
        out
    }

    /// The same pose rotated by `rot` about the world origin.
    pub fn rotated(&self, rot: &DMat3) -> Pose {
        let mut out = *self;
        for j in 0..J {
            out.positions[j] = *rot * self.positions[j];
            out.rotations[j] = *rot * self.rotations[j];
        }
        out
    }
}

/// A sequence of poses of one fighter at a fixed frame rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Frames per second.
    pub fps: f64,
    pub poses: Vec<Pose>,
}

impl Clip {
    pub fn new(fps: f64, poses: Vec<Pose>) -> Self {
        Clip { fps, poses }
    }

    pub fn len(&self) -> usize {
        self.poses.len()
    }

    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.poses.len() as f64 / self.fps
    }

    /// Joint positions of every frame, for the metrics.
    pub fn positions(&self) -> Vec<[DVec3; J]> {
        self.poses.iter().map(|p| p.positions).collect()
    }

    pub fn check_finite(&self, what: &str) -> Result<(), MotionError> {
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(MotionError::Invalid { what: what.to_string(), reason: format!("frame rate {} is not positive", self.fps) });
        }
        for (t, p) in self.poses.iter().enumerate() {
            p.check_finite(&format!("{what}, frame {t}"))?;
        }
        Ok(())
    }
}
