//! The 21-joint optical-mocap skeleton of the paper's data (spec §1.1).
//!
//! The joint order is topological (every parent precedes its children), so forward kinematics and
//! bone-length alignment can run in index order.

use glam::DVec3;

use crate::pose::Pose;

/// Number of joints of the policy skeleton.
pub const J: usize = 21;

/// Number of bones: one per non-root joint, along the five kinematic chains.
pub const BONES: usize = 20;

/// Joint names in skeleton order, as the paper's data (and BVH files of that skeleton) name them.
pub const JOINT_NAMES: [&str; J] = [
    "Hips",
    "Spine",
    "Spine1",
    "Neck",
    "Head",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
];

/// Parent of each joint; `-1` for the root.
pub const PARENTS: [i8; J] = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19];

/// Index of the root joint, the hips.
pub const HIPS: usize = 0;
/// Index of the head joint.
pub const HEAD: usize = 4;
/// Index of the neck joint.
pub const NECK: usize = 3;
/// Index of the left shoulder joint.
pub const LEFT_SHOULDER: usize = 5;
/// Index of the right shoulder joint.
pub const RIGHT_SHOULDER: usize = 9;
/// Index of the left forearm (elbow) joint.
pub const LEFT_FOREARM: usize = 7;
/// Index of the right forearm (elbow) joint.
pub const RIGHT_FOREARM: usize = 11;
/// Index of the left hand (wrist) joint.
pub const LEFT_HAND: usize = 8;
/// Index of the right hand (wrist) joint.
pub const RIGHT_HAND: usize = 12;
/// Index of the left upper-leg (hip) joint.
pub const LEFT_UP_LEG: usize = 13;
/// Index of the right upper-leg (hip) joint.
pub const RIGHT_UP_LEG: usize = 17;

/// Toe joints: foot sliding is measured on these only (spec §6.4).
pub const TOES: [usize; 2] = [16, 20];
/// Foot joints (defined by the reference, not used by its metrics).
pub const FEET: [usize; 4] = [15, 16, 19, 20];
/// Sparse-control joints: head and both hands (spec §2.5).
pub const VR3: [usize; 3] = [HEAD, LEFT_HAND, RIGHT_HAND];
/// Hands, for contact analysis.
pub const HANDS: [usize; 2] = [LEFT_HAND, RIGHT_HAND];

/// Joints whose bone to their parent has its length enforced at reconstruction (spec §1.1, §2.8).
pub const ALIGNMENT: [bool; J] = {
    let m = [0u8, 0, 1, 0, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1, 0, 1, 1, 1];
    let mut out = [false; J];
    let mut i = 0;
    while i < J {
        out[i] = m[i] == 1;
        i += 1;
    }
    out
};

/// The five kinematic chains used to build bone meshes and capsules (`motive21`).
pub const KINEMATIC_CHAINS: [&[usize]; 5] = [
    &[0, 1, 2, 3, 4],
    &[2, 5, 6, 7, 8],
    &[2, 9, 10, 11, 12],
    &[0, 13, 14, 15, 16],
    &[0, 17, 18, 19, 20],
];

/// The joint each joint takes its value from in a left-right mirror (left ↔ right).
pub const MIRROR_JOINT: [usize; J] = [0, 1, 2, 3, 4, 9, 10, 11, 12, 5, 6, 7, 8, 17, 18, 19, 20, 13, 14, 15, 16];

/// Parent joint of `j`, `None` for the root.
#[inline]
pub fn parent(j: usize) -> Option<usize> {
    let p = PARENTS[j];
    (p >= 0).then_some(p as usize)
}

/// Index of a joint by its name in the policy skeleton.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

/// The 20 bones as (parent joint, child joint), in chain order.
pub fn bones() -> [(usize, usize); BONES] {
    let mut out = [(0, 0); BONES];
    let mut k = 0;
    for chain in KINEMATIC_CHAINS {
        for w in chain.windows(2) {
            out[k] = (w[0], w[1]);
            k += 1;
        }
    }
    out
}

/// Bone offsets of one subject: joint j's position in its parent's frame, in metres.
///
/// None are hard-coded: like the reference (spec §1.1) they are measured from a pose of the data.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// `offsets[j]` = R_parent(j)ᵀ · (p_j − p_parent(j)); zero for the root.
    pub offsets: [DVec3; J],
}

impl Skeleton {
    /// Measures the bone offsets from one global pose.
    pub fn measure(pose: &Pose) -> Self {
        let mut offsets = [DVec3::ZERO; J];
        for (j, off) in offsets.iter_mut().enumerate().skip(1) {
            let p = parent(j).expect("non-root joint has a parent");
            *off = pose.rotations[p].transpose() * (pose.positions[j] - pose.positions[p]);
        }
        Skeleton { offsets }
    }

    /// Length of the bone from joint j to its parent, in metres.
    pub fn bone_length(&self, j: usize) -> f64 {
        self.offsets[j].length()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parents_are_topological_and_chains_cover_all_bones() {
        for j in 1..J {
            assert!((PARENTS[j] as usize) < j, "joint {j} precedes its parent");
        }
        let b = bones();
        let mut children: Vec<usize> = b.iter().map(|&(_, c)| c).collect();
        children.sort();
        assert_eq!(children, (1..J).collect::<Vec<_>>());
        for (p, c) in b {
            assert_eq!(parent(c), Some(p));
        }
    }

    #[test]
    fn alignment_mask_matches_the_reference() {
        let on: Vec<usize> = (0..J).filter(|&j| ALIGNMENT[j]).collect();
        assert_eq!(on, vec![2, 4, 6, 7, 8, 10, 11, 12, 14, 15, 16, 18, 19, 20]);
        assert_eq!(joint_index("LeftToeBase"), Some(16));
    }
}
