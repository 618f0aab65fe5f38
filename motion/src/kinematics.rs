//! Forward kinematics on the 21-joint skeleton and the global <-> local conversion.

use glam::{DMat3, DVec3};

use crate::pose::Pose;
use crate::skeleton::{parent, Skeleton, J};

/// Global pose from a root position, local rotations (joint 0's is global) and bone offsets:
/// `R_glob[j] = R_glob[parent] · R_loc[j]`, `p[j] = p[parent] + R_glob[parent] · offset[j]`.
pub fn forward_kinematics(skeleton: &Skeleton, root_position: DVec3, local: &[DMat3; J]) -> Pose {
    let mut pose = Pose::default();
    pose.positions[0] = root_position;
    pose.rotations[0] = local[0];
    for j in 1..J {
        let p = parent(j).expect("non-root joint has a parent");
        pose.rotations[j] = pose.rotations[p] * local[j];
        pose.positions[j] = pose.positions[p] + pose.rotations[p] * skeleton.offsets[j];
    }
    pose
}

/// Local rotations of a global pose: `R_loc[j] = R_glob[parent]ᵀ · R_glob[j]` (joint 0 keeps its global one).
pub fn to_local(pose: &Pose) -> [DMat3; J] {
    let mut local = [DMat3::IDENTITY; J];
    local[0] = pose.rotations[0];
    for (j, l) in local.iter_mut().enumerate().skip(1) {
        let p = parent(j).expect("non-root joint has a parent");
        *l = pose.rotations[p].transpose() * pose.rotations[j];
    }
    local
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_poses::t_pose_skeleton;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn known_arm_pose() {
        let skel = t_pose_skeleton();
        let mut local = [DMat3::IDENTITY; J];
        // Left upper arm (joint 6) rotated -90° about z points the arm down; elbow bent +90° about y
        // points the forearm forward... about the arm's own frame.
        local[6] = DMat3::from_rotation_z(-FRAC_PI_2);
        local[7] = DMat3::from_rotation_y(-FRAC_PI_2);
        let pose = forward_kinematics(&skel, DVec3::new(0.0, 1.0, 0.0), &local);
        let shoulder = DVec3::new(0.0, 1.0, 0.0) + DVec3::new(0.0, 0.3, 0.0) + DVec3::new(0.05, 0.2, 0.0);
        let arm = shoulder + DVec3::new(0.15, 0.0, 0.0);
        assert!((pose.positions[6] - arm).length() < 1e-12);
        // Upper arm points down (-y): elbow 0.3 m below the shoulder joint.
        let elbow = arm + DVec3::new(0.0, -0.3, 0.0);
        assert!((pose.positions[7] - elbow).length() < 1e-12, "{:?}", pose.positions[7]);
        // Forearm: Rz(-90)·Ry(-90)·x = Rz(-90)·(0,0,1) = (0,0,1): points forward.
        let hand = elbow + DVec3::new(0.0, 0.0, 0.25);
        assert!((pose.positions[8] - hand).length() < 1e-12, "{:?}", pose.positions[8]);
        // The right arm is untouched.
        assert!((pose.positions[12].x - (-0.05 - 0.15 - 0.3 - 0.25)).abs() < 1e-12);
    }

    #[test]
    fn global_local_round_trip() {
        let skel = t_pose_skeleton();
        let mut local = [DMat3::IDENTITY; J];
        for (j, l) in local.iter_mut().enumerate() {
            *l = DMat3::from_euler(glam::EulerRot::ZXY, 0.1 * j as f64, -0.05 * j as f64, 0.2);
        }
        let pose = forward_kinematics(&skel, DVec3::new(0.3, 0.9, -0.2), &local);
        let back = to_local(&pose);
        for j in 0..J {
            assert!(back[j].abs_diff_eq(local[j], 1e-12));
        }
        let again = forward_kinematics(&Skeleton::measure(&pose), pose.positions[0], &back);
        for j in 0..J {
            assert!((again.positions[j] - pose.positions[j]).length() < 1e-12);
        }
    }
}
