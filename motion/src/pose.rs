//! Global poses and clips on the 21-joint skeleton.

use glam::{DMat3, DQuat, DVec3};

use crate::error::MotionError;
use crate::formats::limits::{fps_problem, MAX_COORDINATE_M, MAX_ROTATION_ELEMENT};
use crate::skeleton::{J, MIRROR_JOINT};

/// One frame of one fighter: global joint positions (metres, Y-up) and global joint rotations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Global joint positions, metres, Y-up, in skeleton order.
    pub positions: [DVec3; J],
    /// Global joint rotations (joint frame to world), in skeleton order.
    pub rotations: [DMat3; J],
}

impl Default for Pose {
    fn default() -> Self {
        Pose { positions: [DVec3::ZERO; J], rotations: [DMat3::IDENTITY; J] }
    }
}

impl Pose {
    /// Rejects NaN or infinite values, coordinates beyond [`MAX_COORDINATE_M`] and rotation elements beyond
    /// [`MAX_ROTATION_ELEMENT`] (values no metric or f32 file survives); `what` names the source in the error.
    pub fn check_values(&self, what: &str) -> Result<(), MotionError> {
        let out_of_range = |field: String, value: f64, limit: f64| MotionError::Invalid {
            what: what.to_string(),
            reason: format!("{field} has a value {value:e}, beyond the accepted ±{limit:e}"),
        };
        for j in 0..J {
            let (p, r) = (self.positions[j], self.rotations[j]);
            if !p.is_finite() {
                return Err(MotionError::NonFinite { what: what.to_string(), field: format!("position of joint {j}") });
            }
            if !r.is_finite() {
                return Err(MotionError::NonFinite { what: what.to_string(), field: format!("rotation of joint {j}") });
            }
            if p.abs().max_element() > MAX_COORDINATE_M {
                let value = p.to_array().into_iter().fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
                return Err(out_of_range(format!("position of joint {j} (m)"), value, MAX_COORDINATE_M));
            }
            let largest = r.to_cols_array().into_iter().fold(0.0f64, |m, v| if v.abs() > m.abs() { v } else { m });
            if largest.abs() > MAX_ROTATION_ELEMENT {
                return Err(out_of_range(format!("rotation of joint {j}"), largest, MAX_ROTATION_ELEMENT));
            }
        }
        Ok(())
    }

    /// The pose `w` of the way from `self` to `other` (0: self, 1: other): positions lerped, rotations
    /// slerped joint by joint. Bone lengths are not kept exactly between two different poses.
    pub fn blend(&self, other: &Pose, w: f64) -> Pose {
        let mut out = Pose::default();
        for j in 0..J {
            out.positions[j] = self.positions[j].lerp(other.positions[j], w);
            let (qa, qb) = (DQuat::from_mat3(&self.rotations[j]), DQuat::from_mat3(&other.rotations[j]));
            out.rotations[j] = DMat3::from_quat(qa.slerp(qb, w));
        }
        out
    }

    /// The pose moved by `delta` (metres); rotations are unchanged.
    pub fn translated(&self, delta: DVec3) -> Pose {
        let mut out = *self;
        for p in &mut out.positions {
            *p += delta;
        }
        out
    }

    /// The mirror image through the plane x = 0 with left and right swapped: each joint's rotation stays a
    /// proper rotation (M·R·M with M = diag(−1, 1, 1)).
    pub fn mirrored(&self) -> Pose {
        let m = DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0));
        let mut out = *self;
        for j in 0..J {
            let src = MIRROR_JOINT[j];
            out.positions[j] = m * self.positions[src];
            out.rotations[j] = m * self.rotations[src] * m;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::parent;

    #[test]
    fn mirror_swaps_sides_keeps_bones_and_is_an_involution() {
        let mut p = Pose::default();
        for j in 0..J {
            p.positions[j] = DVec3::new(0.1 * j as f64 - 0.5, 0.05 * j as f64, 0.02 * j as f64);
            p.rotations[j] = DMat3::from_euler(glam::EulerRot::ZXY, 0.1 * j as f64, 0.3, -0.2);
        }
        let m = p.mirrored();
        assert_eq!(m.positions[5], DVec3::new(-p.positions[9].x, p.positions[9].y, p.positions[9].z));
        assert!((m.rotations[3].determinant() - 1.0).abs() < 1e-12);
        for j in 1..J {
            let pp = parent(j).unwrap();
            let a = (p.positions[MIRROR_JOINT[j]] - p.positions[MIRROR_JOINT[pp]]).length();
            assert!(((m.positions[j] - m.positions[pp]).length() - a).abs() < 1e-12);
        }
        let back = m.mirrored();
        for j in 0..J {
            assert!((back.positions[j] - p.positions[j]).length() < 1e-12);
            assert!(back.rotations[j].abs_diff_eq(p.rotations[j], 1e-12));
        }
    }
}

/// A sequence of poses of one fighter at a fixed frame rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Clip {
    /// Frames per second.
    pub fps: f64,
    /// The frames, in order.
    pub poses: Vec<Pose>,
}

/// Joint positions of every pose, the layout the metrics take.
pub fn joint_positions(poses: &[Pose]) -> Vec<[DVec3; J]> {
    poses.iter().map(|p| p.positions).collect()
}

impl Clip {
    /// A clip of `poses` at `fps` frames per second (not checked; see [`Clip::check_values`]).
    pub fn new(fps: f64, poses: Vec<Pose>) -> Self {
        Clip { fps, poses }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether the clip has no frames.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }

    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.poses.len() as f64 / self.fps
    }

    /// Joint positions of every frame, for the metrics.
    pub fn positions(&self) -> Vec<[DVec3; J]> {
        joint_positions(&self.poses)
    }

    /// Checks the frame rate and every pose for NaN, infinite or out-of-range values; `what` names the clip in
    /// the error.
    pub fn check_values(&self, what: &str) -> Result<(), MotionError> {
        if let Some(reason) = fps_problem(self.fps) {
            return Err(MotionError::Invalid { what: what.to_string(), reason });
        }
        for (t, p) in self.poses.iter().enumerate() {
            p.check_values(&format!("{what}, frame {t}"))?;
        }
        Ok(())
    }
}
