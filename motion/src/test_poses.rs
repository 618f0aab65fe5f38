//! Synthetic poses shared by the crate's unit tests.

use glam::{DMat3, DVec3};

use crate::kinematics::forward_kinematics;
use crate::pose::Pose;
use crate::skeleton::{Skeleton, J};

/// A hand-made T-pose skeleton: spine up, arms out along ±x (left = +x), legs down, toes forward (+z).
pub fn t_pose_skeleton() -> Skeleton {
    let mut offsets = [DVec3::ZERO; J];
    offsets[1] = DVec3::new(0.0, 0.1, 0.0);
    offsets[2] = DVec3::new(0.0, 0.2, 0.0);
    offsets[3] = DVec3::new(0.0, 0.2, 0.0);
    offsets[4] = DVec3::new(0.0, 0.1, 0.0);
    offsets[5] = DVec3::new(0.05, 0.2, 0.0);
    offsets[6] = DVec3::new(0.15, 0.0, 0.0);
    offsets[7] = DVec3::new(0.3, 0.0, 0.0);
    offsets[8] = DVec3::new(0.25, 0.0, 0.0);
    for j in 9..=12 {
        offsets[j] = offsets[j - 4] * DVec3::new(-1.0, 1.0, 1.0);
    }
    offsets[13] = DVec3::new(0.1, 0.0, 0.0);
    offsets[14] = DVec3::new(0.0, -0.45, 0.0);
    offsets[15] = DVec3::new(0.0, -0.42, 0.0);
    offsets[16] = DVec3::new(0.0, -0.08, 0.12);
    for j in 17..=20 {
        offsets[j] = offsets[j - 4] * DVec3::new(-1.0, 1.0, 1.0);
    }
    Skeleton { offsets }
}

/// The T-pose with the hips at height 0.95 m above (x, z), facing +z: toes at y = 0.
pub fn t_pose_at(x: f64, z: f64) -> Pose {
    forward_kinematics(&t_pose_skeleton(), DVec3::new(x, 0.95, z), &[DMat3::IDENTITY; J])
}

/// A T-pose with some joints bent, so that joint rotations differ from the root's.
pub fn bent_pose() -> Pose {
    let mut local = [DMat3::IDENTITY; J];
    local[6] = DMat3::from_rotation_z(-1.0);
    local[7] = DMat3::from_rotation_y(-0.7);
    local[10] = DMat3::from_rotation_x(0.4);
    local[14] = DMat3::from_rotation_x(0.3);
    local[2] = DMat3::from_rotation_y(0.2);
    forward_kinematics(&t_pose_skeleton(), DVec3::new(0.1, 0.95, -0.2), &local)
}

/// `pose` yawed by `yaw` radians about the vertical through the origin, then moved by `delta`.
pub fn yawed(pose: &Pose, yaw: f64, delta: DVec3) -> Pose {
    pose.rotated(&DMat3::from_rotation_y(yaw)).translated(delta)
}
