//! Global poses reconstructed from predicted agent features (spec §2.8): root integration, the 0.5
//! velocity interpolation, and bone-length alignment that rotates parents.

use glam::{DMat3, DVec3};

use crate::features::{AgentFeature, JOINT_DIM, ROOT_CTRL_OFFSET};
use crate::pose::Pose;
use crate::root::RootFrame;
use crate::rotation::{from_6d, shortest_arc, yaw_from_xz};
use crate::skeleton::{parent, Skeleton, ALIGNMENT, J};

/// The two switches of the reconstruction; both are on in the reference configs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReconstructOptions {
    /// p ← 0.5·p + 0.5·(p_prev + v/fps).
    pub interpolate: bool,
    /// Enforce the measured bone lengths by rotating each aligned joint's parent.
    pub align: bool,
}

impl Default for ReconstructOptions {
    fn default() -> Self {
        ReconstructOptions { interpolate: true, align: true }
    }
}

/// What a fighter's reconstruction carries from one frame to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AgentState {
    /// The integrated root (not re-derived from the joints, as in the reference).
    pub root: RootFrame,
    /// The global pose of the last reconstructed frame.
    pub pose: Pose,
}

/// The global pose of the next frame from its predicted (de-normalised) agent feature.
///
/// Returns the new state and the world-frame joint velocities the feature predicted (m/s).
pub fn reconstruct_frame(
    options: ReconstructOptions,
    skeleton: &Skeleton,
    fps: f64,
    prev: &AgentState,
    feature: &AgentFeature,
) -> (AgentState, [DVec3; J]) {
    let c = &feature[ROOT_CTRL_OFFSET..ROOT_CTRL_OFFSET + 4];
    let r0 = prev.root.rotation;
    let root = RootFrame {
        position: prev.root.position + r0 * DVec3::new(c[0] as f64, 0.0, c[1] as f64),
        rotation: r0 * yaw_from_xz(c[2] as f64, c[3] as f64),
    };
    let mut pose = Pose::default();
    let mut vel = [DVec3::ZERO; J];
    for j in 0..J {
        let b = &feature[j * JOINT_DIM..(j + 1) * JOINT_DIM];
        let v3 = |k: usize| DVec3::new(b[k] as f64, b[k + 1] as f64, b[k + 2] as f64);
        let six: [f64; 6] = std::array::from_fn(|k| b[3 + k] as f64);
        pose.positions[j] = root.rotation * v3(0) + root.position;
        pose.rotations[j] = root.rotation * from_6d(&six);
        vel[j] = root.rotation * v3(9);
    }
    if options.interpolate {
        for j in 0..J {
            pose.positions[j] = 0.5 * pose.positions[j] + 0.5 * (prev.pose.positions[j] + vel[j] / fps);
        }
    }
    if options.align {
        align_bones(skeleton, &mut pose);
    }
    (AgentState { root, pose }, vel)
}

/// Bone-length alignment in joint order: each aligned joint keeps its direction from its parent, takes its
/// measured length, and the parent's rotation is turned so that it maps the offset onto that direction.
pub fn align_bones(skeleton: &Skeleton, pose: &mut Pose) {
    for j in 0..J {
        if !ALIGNMENT[j] {
            continue;
        }
        let p = parent(j).expect("aligned joints are not the root");
        let target = pose.positions[j] - pose.positions[p];
        let offset = skeleton.offsets[j];
        let Some(dir) = target.try_normalize() else { continue };
        let current = pose.rotations[p] * offset;
        let fix: DMat3 = shortest_arc(current, target);
        pose.rotations[p] = fix * pose.rotations[p];
        pose.positions[j] = pose.positions[p] + offset.length() * dir;
    }
}

/// Replays a sequence of agent features from a known first state, one frame at a time, as the policy's
/// inference loop does; returns the reconstructed poses of the frames after `first`.
pub fn replay_features(
    options: ReconstructOptions,
    skeleton: &Skeleton,
    fps: f64,
    first: AgentState,
    features: &[AgentFeature],
) -> Vec<Pose> {
    let mut state = first;
    features
        .iter()
        .map(|f| {
            state = reconstruct_frame(options, skeleton, fps, &state, f).0;
            state.pose
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::features::{agent_feature, velocities};
    use crate::kinematics::forward_kinematics;
    use crate::root::{root_frame, root_frames};

    fn skeleton() -> Skeleton {
        let mut offsets = [DVec3::ZERO; J];
        for (j, o) in offsets.iter_mut().enumerate().skip(1) {
            *o = DVec3::new(0.02 * (j % 3) as f64, 0.1 + 0.01 * j as f64, 0.01);
        }
        offsets[13] = DVec3::new(0.1, -0.05, 0.0);
        offsets[17] = DVec3::new(-0.1, -0.05, 0.0);
        offsets[5] = DVec3::new(0.08, 0.2, 0.0);
        offsets[9] = DVec3::new(-0.08, 0.2, 0.0);
        Skeleton { offsets }
    }

    fn pose_at(skel: &Skeleton, t: f64) -> Pose {
        let local: [DMat3; J] = std::array::from_fn(|j| {
            DMat3::from_euler(glam::EulerRot::ZXY, 0.1 * (t + j as f64).sin(), 0.2 * (0.5 * t).cos(), 0.05 * j as f64)
        });
        let mut root_local = local;
        root_local[0] = DMat3::from_rotation_y(0.3 * t);
        forward_kinematics(skel, DVec3::new(0.5 * t, 0.95, 0.2 * t), &root_local)
    }

    #[test]
    fn exact_features_reconstruct_the_motion() {
        let skel = skeleton();
        let fps = 30.0;
        let poses: Vec<Pose> = (0..40).map(|i| pose_at(&skel, i as f64 / fps)).collect();
        let roots = root_frames(&poses);
        let mut state = AgentState { root: roots[0], pose: poses[0] };
        for i in 1..poses.len() {
            let f = agent_feature(&roots[i - 1], &roots[i], &poses[i], &velocities(&poses[i - 1], &poses[i], fps));
            state = reconstruct_frame(ReconstructOptions::default(), &skel, fps, &state, &f).0;
            for j in 0..J {
                let e = (state.pose.positions[j] - poses[i].positions[j]).length();
                assert!(e < 1e-4, "frame {i} joint {j}: {e}");
            }
        }
        // The integrated root agrees with the root derived from the pose.
        let derived = root_frame(&state.pose);
        assert!((derived.position - state.root.position).length() < 1e-4);
    }

    #[test]
    fn alignment_restores_bone_lengths_by_rotating_parents() {
        let skel = skeleton();
        let mut pose = pose_at(&skel, 0.3);
        let hand = pose.rotations[8];
        pose.positions[8] += DVec3::new(0.05, -0.02, 0.03);
        align_bones(&skel, &mut pose);
        let len = (pose.positions[8] - pose.positions[7]).length();
        assert!((len - skel.offsets[8].length()).abs() < 1e-12);
        // The forearm (parent) now points at the hand; the hand keeps its rotation.
        let dir = (pose.rotations[7] * skel.offsets[8]).normalize();
        assert!((dir - (pose.positions[8] - pose.positions[7]).normalize()).length() < 1e-9);
        assert_eq!(pose.rotations[8], hand);
    }
}
