//! The policy features of Ready-to-React (spec §2.2–2.5), computed from global poses.
//!
//! - agent feature, 256 numbers (Eq. 2): per joint, interleaved, [pos 3, rot6D 6, vel 3] in the agent's
//!   root frame, then `r_off` (2) and `r_dir` (2), the root's motion since the previous frame;
//! - opponent feature, 252 (Eq. 3): the opponent's joints in the same layout, in the **agent's** root frame;
//! - root info R, 5 (Eq. 5), ordered as the reference code: [r_dis, r_off^O (2), r_dir^O (2)];
//! - sparse control, 27: head and hands of the **next** frame, [pos 3, rot6D 6] each, in this frame's root.
//!
//! Velocities are backward differences over one model frame, in m/s, rotated into the root frame but
//! not made relative to the root's own motion (spec §8.11). A sequence of T poses gives T − 1 feature rows,
//! for frames 1..T: frame 0 only provides the "previous frame" of frame 1, as the reference's cut does.

use glam::DVec3;

use crate::pose::Pose;
use crate::root::{root_frames, RootFrame};
use crate::rotation::to_6d;
use crate::skeleton::{J, VR3};

/// Numbers per joint: position 3, 6D rotation 6, velocity 3.
pub const JOINT_DIM: usize = 12;
/// Agent feature length (Eq. 2).
pub const AGENT_DIM: usize = J * JOINT_DIM + 4;
/// Opponent feature length (Eq. 3).
pub const OPPONENT_DIM: usize = J * JOINT_DIM;
/// Root info length (Eq. 5).
pub const ROOT_INFO_DIM: usize = 5;
/// Sparse-control feature length: 3 joints × [pos 3, rot6D 6].
pub const SPARSE_DIM: usize = 27;
/// Offset of `r_off` (x, z) in the agent feature; `r_dir` follows it.
pub const ROOT_CTRL_OFFSET: usize = J * JOINT_DIM;

/// One frame's agent feature (Eq. 2): per joint position, 6D rotation and velocity in the agent's root frame,
/// then the root's motion since the previous frame, `r_off` (x, z) and `r_dir` (x, z).
pub type AgentFeature = [f32; AGENT_DIM];
/// One frame's opponent feature (Eq. 3): the opponent's joints (position, 6D rotation, velocity) in the agent's
/// root frame.
pub type OpponentFeature = [f32; OPPONENT_DIM];
/// One frame's root info (Eq. 5): the agent's distance to the centre between the fighters (metres), then the
/// agent's root relative to the opponent's root of the previous frame (see [`root_info`]).
pub type RootInfo = [f32; ROOT_INFO_DIM];
/// One frame's sparse-control feature: head and both hands of the next frame (position 3, 6D rotation 6 each)
/// in the agent's root frame.
pub type SparseFeature = [f32; SPARSE_DIM];

/// Joint velocities (m/s) by backward difference between two consecutive frames.
pub fn velocities(prev: &Pose, cur: &Pose, fps: f64) -> [DVec3; J] {
    let mut v = [DVec3::ZERO; J];
    for (j, vj) in v.iter_mut().enumerate() {
        *vj = (cur.positions[j] - prev.positions[j]) * fps;
    }
    v
}

/// Writes the 21 × [pos, rot6D, vel] blocks of `pose` expressed in `frame` into `out[..252]`.
fn write_joint_blocks(out: &mut [f32], frame: &RootFrame, pose: &Pose, vel: &[DVec3; J]) {
    let inv = frame.rotation.transpose();
    for j in 0..J {
        let b = &mut out[j * JOINT_DIM..(j + 1) * JOINT_DIM];
        let p = frame.to_local_point(pose.positions[j]);
        let r = to_6d(&(inv * pose.rotations[j]));
        let v = frame.to_local_vector(vel[j]);
        b[0] = p.x as f32;
        b[1] = p.y as f32;
        b[2] = p.z as f32;
        for k in 0..6 {
            b[3 + k] = r[k] as f32;
        }
        b[9] = v.x as f32;
        b[10] = v.y as f32;
        b[11] = v.z as f32;
    }
}

/// Motion of root `cur` seen from root `prev`: [off_x, off_z, sin Δyaw, cos Δyaw] (spec §1.4).
pub fn relative_root(prev: &RootFrame, cur: &RootFrame) -> [f64; 4] {
    let off = prev.to_local_point(cur.position);
    let dir = prev.rotation.transpose() * cur.rotation.z_axis;
    [off.x, off.z, dir.x, dir.z]
}

/// Agent feature of one frame (Eq. 2) from its pose, its velocities and the previous and current roots.
pub fn agent_feature(prev_root: &RootFrame, root: &RootFrame, pose: &Pose, vel: &[DVec3; J]) -> AgentFeature {
    let mut out = [0f32; AGENT_DIM];
    write_joint_blocks(&mut out, root, pose, vel);
    for (k, x) in relative_root(prev_root, root).iter().enumerate() {
        out[ROOT_CTRL_OFFSET + k] = *x as f32;
    }
    out
}

/// Opponent feature of one frame (Eq. 3): the opponent's pose and velocities in the agent's root frame.
pub fn opponent_feature(agent_root: &RootFrame, opponent: &Pose, opponent_vel: &[DVec3; J]) -> OpponentFeature {
    let mut out = [0f32; OPPONENT_DIM];
    write_joint_blocks(&mut out, agent_root, opponent, opponent_vel);
    out
}

/// Root info R of one frame (Eq. 5): [distance of the agent's root to `centre`, then the agent's root
/// relative to the opponent's root of the **previous** frame (offset x, z; direction x, z)].
pub fn root_info(agent_root: &RootFrame, opponent_prev_root: &RootFrame, centre: DVec3) -> RootInfo {
    let d = agent_root.position - centre;
    let rel = relative_root(opponent_prev_root, agent_root);
    [(d.x * d.x + d.z * d.z).sqrt() as f32, rel[0] as f32, rel[1] as f32, rel[2] as f32, rel[3] as f32]
}

/// Sparse-control feature of frame i: head and hands of `next_pose` (frame i + 1) in root frame i.
pub fn sparse_control(root: &RootFrame, next_pose: &Pose) -> SparseFeature {
    let mut out = [0f32; SPARSE_DIM];
    let inv = root.rotation.transpose();
    for (k, &j) in VR3.iter().enumerate() {
        let p = root.to_local_point(next_pose.positions[j]);
        let r = to_6d(&(inv * next_pose.rotations[j]));
        let b = &mut out[k * 9..(k + 1) * 9];
        b[0] = p.x as f32;
        b[1] = p.y as f32;
        b[2] = p.z as f32;
        for m in 0..6 {
            b[3 + m] = r[m] as f32;
        }
    }
    out
}

/// The midpoint of two roots on the ground: the reference's "centre" for r_dis (spec §2.4).
pub fn centre_between(a: &RootFrame, b: &RootFrame) -> DVec3 {
    (a.position + b.position) * 0.5
}

/// Agent features of frames 1..T of one fighter's sequence.
pub fn agent_series(poses: &[Pose], fps: f64) -> Vec<AgentFeature> {
    let roots = root_frames(poses);
    (1..poses.len())
        .map(|i| agent_feature(&roots[i - 1], &roots[i], &poses[i], &velocities(&poses[i - 1], &poses[i], fps)))
        .collect()
}

/// Sparse-control features of frames 1..T; the last frame repeats itself as its own "next" (the
/// reference pads the end of the data with copies of the last frame).
pub fn sparse_series(poses: &[Pose]) -> Vec<SparseFeature> {
    let roots = root_frames(poses);
    (1..poses.len()).map(|i| sparse_control(&roots[i], &poses[(i + 1).min(poses.len() - 1)])).collect()
}

/// All features of one fighter (the agent) against another, for frames 1..T.
#[derive(Clone, Debug, Default)]
pub struct PairFeatures {
    /// Agent features (Eq. 2), one per frame 1..T.
    pub agent: Vec<AgentFeature>,
    /// Opponent features (Eq. 3), one per frame 1..T.
    pub opponent: Vec<OpponentFeature>,
    /// Root info (Eq. 5), one per frame 1..T.
    pub root_info: Vec<RootInfo>,
    /// Sparse-control features, one per frame 1..T.
    pub sparse: Vec<SparseFeature>,
}

/// Features of `agent` against `opponent` (same length, same fps). The r_dis centre is the midpoint of the
/// two roots at the first feature frame (frame 1), as the reference uses the first frame after its cut.
pub fn pair_series(agent: &[Pose], opponent: &[Pose], fps: f64) -> PairFeatures {
    let n = agent.len().min(opponent.len());
    if n < 2 {
        return PairFeatures::default();
    }
    let (agent, opponent) = (&agent[..n], &opponent[..n]);
    let ra = root_frames(agent);
    let ro = root_frames(opponent);
    let centre = centre_between(&ra[1], &ro[1]);
    let mut out = PairFeatures { agent: agent_series(agent, fps), sparse: sparse_series(agent), ..Default::default() };
    for i in 1..n {
        out.opponent.push(opponent_feature(&ra[i], &opponent[i], &velocities(&opponent[i - 1], &opponent[i], fps)));
        out.root_info.push(root_info(&ra[i], &ro[i - 1], centre));
    }
    out
}

/// Half side of the project's ring (m): the physics crate's default ring and the sparring set's.
pub const RING_HALF_SIDE_M: f64 = 2.45;

/// Length of the ring condition (beyond the paper; see [`ring_feature`]).
pub const RING_DIM: usize = 5;
/// One frame's ring condition: where the ropes are, seen from the agent (see [`ring_feature`]).
pub type RingFeature = [f32; RING_DIM];

/// Where the ropes are, seen from the agent (beyond the paper, whose inputs are all relative to the
/// fighters and so cannot say where the ring ends): the ring centre in the agent's root frame (x, z), the
/// distance to the nearest rope, and that rope's outward normal in the root frame (x, z). Lengths are in
/// units of the half side, so the numbers are O(1) without fitted statistics. The ring is the project's:
/// a square of half side `half_side_m` centred on the world origin, axis-aligned in x and z.
pub fn ring_feature(agent_root: &RootFrame, half_side_m: f64) -> RingFeature {
    let p = agent_root.position;
    let c = agent_root.to_local_point(DVec3::new(0.0, p.y, 0.0));
    let normal = if p.x.abs() >= p.z.abs() { DVec3::new(p.x.signum(), 0.0, 0.0) } else { DVec3::new(0.0, 0.0, p.z.signum()) };
    let n = agent_root.to_local_vector(normal);
    let to_rope = half_side_m - p.x.abs().max(p.z.abs());
    let s = 1.0 / half_side_m;
    [(c.x * s) as f32, (c.z * s) as f32, (to_rope * s) as f32, n.x as f32, n.z as f32]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rotation::yaw_from_xz;
    use glam::DMat3;

    #[test]
    fn ring_feature_points_at_the_centre_and_the_nearest_rope() {
        // Facing +Z (identity frame) 0.45 m from the +x rope: the centre is at local -x, the rope at +x.
        let at = |x: f64, z: f64, yaw_dir: (f64, f64)| RootFrame { position: DVec3::new(x, 0.0, z), rotation: yaw_from_xz(yaw_dir.0, yaw_dir.1) };
        let f = ring_feature(&at(2.0, 0.5, (0.0, 1.0)), 2.5);
        let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-6;
        assert!(close(f[0], -0.8) && close(f[1], -0.2), "{f:?}");
        assert!(close(f[2], 0.2) && close(f[3], 1.0) && close(f[4], 0.0), "{f:?}");
        // Turned to face +x (the rope): the rope is straight ahead, the centre behind.
        let g = ring_feature(&at(2.0, 0.5, (1.0, 0.0)), 2.5);
        assert!(close(g[4], 1.0) && g[3].abs() < 1e-6 && g[1] < 0.0, "{g:?}");
        // Outside the ring the distance goes negative; the nearest rope is the one of the larger coordinate.
        let h = ring_feature(&at(-0.5, -2.7, (0.0, 1.0)), 2.5);
        assert!(close(h[2], -0.08) && close(h[4], -1.0), "{h:?}");
    }

    #[test]
    fn layout_sizes() {
        assert_eq!(AGENT_DIM, 256);
        assert_eq!(OPPONENT_DIM, 252);
        assert_eq!(ROOT_CTRL_OFFSET, 252);
    }

    #[test]
    fn relative_root_of_a_quarter_turn_step() {
        let prev = RootFrame { position: DVec3::new(1.0, 0.0, 1.0), rotation: yaw_from_xz(1.0, 0.0) };
        // One metre forward of prev (prev faces +x) and turned a further 90°.
        let cur = RootFrame { position: DVec3::new(2.0, 0.0, 1.0), rotation: yaw_from_xz(0.0, -1.0) };
        let r = relative_root(&prev, &cur);
        let expect = [0.0, 1.0, 1.0, 0.0];
        for (a, b) in r.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn features_are_invariant_to_a_world_yaw_and_shift() {
        let mut a = Pose::default();
        let mut b = Pose::default();
        for j in 0..J {
            a.positions[j] = DVec3::new(0.1 * j as f64, 1.0 + 0.01 * j as f64, (j % 3) as f64 * 0.05);
            a.rotations[j] = DMat3::from_rotation_y(0.05 * j as f64) * DMat3::from_rotation_x(0.1);
            b.positions[j] = a.positions[j] + DVec3::new(0.02, 0.0, 0.03);
            b.rotations[j] = DMat3::from_rotation_y(0.1) * a.rotations[j];
        }
        // Keep the across vector well defined.
        a.positions[13] = DVec3::new(0.1, 0.9, 0.0);
        a.positions[17] = DVec3::new(-0.1, 0.9, 0.0);
        b.positions[13] = a.positions[13] + DVec3::new(0.02, 0.0, 0.05);
        b.positions[17] = a.positions[17] + DVec3::new(0.02, 0.0, 0.01);
        let f1 = agent_series(&[a, b], 30.0);
        let w = DMat3::from_rotation_y(1.2);
        let shift = DVec3::new(3.0, 0.0, -2.0);
        let f2 = agent_series(&[a.rotated(&w).translated(shift), b.rotated(&w).translated(shift)], 30.0);
        for (x, y) in f1[0].iter().zip(f2[0].iter()) {
            assert!((x - y).abs() < 1e-5, "{x} vs {y}");
        }
    }
}

