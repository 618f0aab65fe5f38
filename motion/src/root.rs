//! The Starke-style character root frame (spec §2.1): the Hips projected to the ground, facing the
//! horizontal direction perpendicular to the hips-and-shoulders across-body vector.

use glam::{DMat3, DVec3};

use crate::pose::Pose;
use crate::rotation::yaw_from_xz;
use crate::skeleton::{HIPS, LEFT_SHOULDER, LEFT_UP_LEG, RIGHT_SHOULDER, RIGHT_UP_LEG};

/// Below this squared horizontal length (m²) the across-body vector is taken from the previous frame.
const DEGENERATE_ACROSS_SQ: f64 = 1e-4;

/// A character's root frame: ground position (y = 0) and a yaw-only rotation whose +Z is forward,
/// +X the character's left and +Y up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootFrame {
    /// Position on the ground (y = 0), metres.
    pub position: DVec3,
    /// Yaw-only rotation: root frame to world.
    pub rotation: DMat3,
}

impl RootFrame {
    /// The world frame itself: origin, no rotation.
    pub const IDENTITY: RootFrame = RootFrame { position: DVec3::ZERO, rotation: DMat3::IDENTITY };

    /// A world point expressed in this frame.
    #[inline]
    pub fn to_local_point(&self, p: DVec3) -> DVec3 {
        self.rotation.transpose() * (p - self.position)
    }

    /// A world vector (velocity, direction) expressed in this frame.
    #[inline]
    pub fn to_local_vector(&self, v: DVec3) -> DVec3 {
        self.rotation.transpose() * v
    }

    /// The forward (+Z) direction in the world.
    #[inline]
    pub fn forward(&self) -> DVec3 {
        self.rotation.z_axis
    }

    /// Yaw angle about +Y, radians (0 = facing +Z).
    pub fn yaw(&self) -> f64 {
        let f = self.forward();
        f.x.atan2(f.z)
    }

    /// Root frame from a horizontal across-body vector (left minus right).
    pub fn from_across(hips: DVec3, across: DVec3) -> RootFrame {
        let x_dir = DVec3::new(across.x, 0.0, across.z).normalize_or(DVec3::X);
        let z_dir = x_dir.cross(DVec3::Y);
        RootFrame { position: DVec3::new(hips.x, 0.0, hips.z), rotation: yaw_from_xz(z_dir.x, z_dir.z) }
    }
}

/// The across-body vector a = (p_LeftUpLeg − p_RightUpLeg) + (p_LeftShoulder − p_RightShoulder).
pub fn across_vector(pose: &Pose) -> DVec3 {
    let p = &pose.positions;
    (p[LEFT_UP_LEG] - p[RIGHT_UP_LEG]) + (p[LEFT_SHOULDER] - p[RIGHT_SHOULDER])
}

/// Root frames of a sequence, carrying the across vector forward over degenerate frames.
pub fn root_frames(poses: &[Pose]) -> Vec<RootFrame> {
    let mut last = DVec3::X;
    poses.iter().map(|pose| carried_root_frame(pose, &mut last)).collect()
}

/// One frame of [`root_frames`]: `last` is the across vector carried over degenerate frames (start with
/// +X).
pub fn carried_root_frame(pose: &Pose, last: &mut DVec3) -> RootFrame {
    let a = across_vector(pose);
    if a.x * a.x + a.z * a.z >= DEGENERATE_ACROSS_SQ {
        *last = a;
    }
    RootFrame::from_across(pose.positions[HIPS], *last)
}

/// Root frame of one pose (no history: a degenerate across vector falls back to facing +Z).
pub fn root_frame(pose: &Pose) -> RootFrame {
    RootFrame::from_across(pose.positions[HIPS], across_vector(pose))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn pose_with_across(left: DVec3) -> Pose {
        let mut pose = Pose::default();
        pose.positions[HIPS] = DVec3::new(1.0, 0.95, 2.0);
        pose.positions[LEFT_UP_LEG] = pose.positions[HIPS] + 0.1 * left;
        pose.positions[RIGHT_UP_LEG] = pose.positions[HIPS] - 0.1 * left;
        pose.positions[LEFT_SHOULDER] = pose.positions[HIPS] + DVec3::Y * 0.5 + 0.15 * left;
        pose.positions[RIGHT_SHOULDER] = pose.positions[HIPS] + DVec3::Y * 0.5 - 0.15 * left;
        pose
    }

    #[test]
    fn identity_facing_and_ground_projection() {
        let r = root_frame(&pose_with_across(DVec3::X));
        assert!(r.rotation.abs_diff_eq(DMat3::IDENTITY, 1e-12));
        assert_eq!(r.position, DVec3::new(1.0, 0.0, 2.0));
    }

    #[test]
    fn ninety_degree_yaw() {
        // Left pointing to -z means the character faces +x: a +90° yaw about +y.
        let r = root_frame(&pose_with_across(-DVec3::Z));
        assert!(r.rotation.abs_diff_eq(DMat3::from_rotation_y(FRAC_PI_2), 1e-12));
        assert!((r.forward() - DVec3::X).length() < 1e-12);
        assert!((r.yaw() - FRAC_PI_2).abs() < 1e-12);
        // A point 1 m in front of the root is at local +z.
        let local = r.to_local_point(r.position + DVec3::X);
        assert!((local - DVec3::Z).length() < 1e-12);
    }

    #[test]
    fn degenerate_frame_keeps_previous_heading() {
        let a = pose_with_across(-DVec3::Z);
        let mut b = a;
        // Collapse the across vector to almost vertical.
        for j in [LEFT_UP_LEG, RIGHT_UP_LEG, LEFT_SHOULDER, RIGHT_SHOULDER] {
            b.positions[j].x = b.positions[HIPS].x;
            b.positions[j].z = b.positions[HIPS].z;
        }
        let frames = root_frames(&[a, b]);
        assert!(frames[1].rotation.abs_diff_eq(frames[0].rotation, 1e-12));
    }
}
