//! The motion library: clips cut from the real capture at the reviewed cut points, resampled to 30 fps, and
//! their left-right mirror, each frame split into a ground root (position, heading) and the pose in that root.

use std::path::Path;

use anyhow::{bail, Context, Result};
use glam::{DMat3, DQuat, DVec3};
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::kinematics::to_local;
use ringside_motion::resample::resample;
use ringside_motion::root::root_frames;
use ringside_motion::skeleton::{
    joint_index, Skeleton, J, JOINT_NAMES, LEFT_HAND, RIGHT_HAND, TOES,
};
use ringside_motion::{Clip, Pose};

use super::labels::{Action, LabelFile, Stance, StanceHand};
use super::FPS;

/// A toe is in contact in a library clip when it is within this height of the capture's lowest toe...
const CONTACT_HEIGHT_M: f64 = 0.05;
/// ...and moves slower than this horizontally.
const CONTACT_SPEED_MPS: f64 = 0.45;

/// One frame of a library clip, relative to its own ground root frame.
#[derive(Clone, Copy, Debug)]
pub struct LibFrame {
    /// Hips position in the root frame (x left, y up, z forward).
    pub hips: DVec3,
    /// Joint 0: the hips rotation in the root frame; others: rotation relative to the parent.
    pub local: [DQuat; J],
    /// Root displacement since the previous frame, in the previous frame's root frame (y = 0).
    pub d_pos: DVec3,
    /// Heading change since the previous frame, radians.
    pub d_yaw: f64,
    /// Ground contact of the two toes (left, right).
    pub contact: [bool; 2],
    /// Key joints ([`MATCH_JOINTS`]) in the root frame, for matching a pose to a clip frame.
    pub key: Key,
}

/// Matching features of a pose: the key joints in the root frame, then their velocities (per frame, ×3,
/// i.e. the motion over 0.1 s) in the same frame.
pub type Key = [DVec3; 2 * MATCH_JOINTS.len()];

/// Joints compared when choosing where to enter a clip: hips, head, hands, toes.
pub const MATCH_JOINTS: [usize; 6] = [0, 4, 8, 12, 16, 20];

/// Squared distance between two sets of key joints.
pub fn key_distance(a: &Key, b: &Key) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).length_squared())
        .sum()
}

/// A clip of the library.
#[derive(Clone, Debug)]
pub struct LibClip {
    /// The clip's action label.
    pub action: Action,
    /// The clip's stance.
    pub stance: Stance,
    /// Source range in capture frames (100 fps), end exclusive.
    pub source: (usize, usize),
    /// The frames, at 30 fps.
    pub frames: Vec<LibFrame>,
    /// Punches: 30-fps frame of full extension.
    pub apex: Option<usize>,
    /// Punches: the hand joint (LEFT_HAND or RIGHT_HAND) after mirroring.
    pub hand: Option<usize>,
    /// Punches: the wrist at the apex, in the root frame of the clip's first frame (the frame the punch is
    /// aimed in), and its forward distance along the stance's opponent direction.
    pub apex_wrist: DVec3,
    /// Punches: heading angle of the apex wrist in that root frame (0 = ahead, + = to the left).
    pub apex_angle: f64,
    /// Punches: horizontal distance of the apex wrist from the root.
    pub reach: f64,
}

impl LibClip {
    /// Root position and heading of frame `k` in the root frame of frame 0 (integrating the root motion).
    pub fn root_at(&self, k: usize) -> (DVec3, f64) {
        let (mut p, mut yaw) = (DVec3::ZERO, 0.0);
        for f in &self.frames[1..=k.min(self.frames.len() - 1)] {
            p += DQuat::from_rotation_y(yaw) * f.d_pos;
            yaw += f.d_yaw;
        }
        (p, yaw)
    }

    /// The apex wrist in the root frame of frame `k`.
    pub fn apex_wrist_from(&self, k: usize) -> DVec3 {
        let (p, yaw) = self.root_at(k);
        DQuat::from_rotation_y(-yaw) * (self.apex_wrist - p)
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }
    /// Whether the clip has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }
    /// Duration in seconds.
    pub fn duration_s(&self) -> f64 {
        self.frames.len() as f64 / FPS
    }
}

/// The whole library, both stances.
#[derive(Clone, Debug)]
pub struct Library {
    /// Bone offsets of the capture (the mirror has the same: the capture's skeleton is symmetric).
    pub skeleton: Skeleton,
    /// Every clip, of both stances.
    pub clips: Vec<LibClip>,
    /// Direction of the opponent in a fighter's root frame, as a heading angle (0 = straight ahead, positive
    /// = to its left), per stance of [`Library::stances`]: the mean direction of the punches' apex wrists.
    pub opponent_bearing: [f64; 2],
    /// `[capture stance, mirrored stance]`.
    pub stances: [Stance; 2],
    /// The capture itself at 30 fps, for the reference metrics.
    pub capture_30fps: Clip,
}

/// Left-right mirror of a pose: reflect x and swap Left*/Right* joints (R' = M R M, p' = M p).
pub fn mirror_pose(pose: &Pose) -> Pose {
    let m = DMat3::from_diagonal(DVec3::new(-1.0, 1.0, 1.0));
    let mut out = *pose;
    for j in 0..J {
        let k = mirror_joint(j);
        out.positions[k] = m * pose.positions[j];
        out.rotations[k] = m * pose.rotations[j] * m;
    }
    out
}

/// The joint's left-right counterpart (itself on the spine).
pub fn mirror_joint(j: usize) -> usize {
    let name = JOINT_NAMES[j];
    let other = if let Some(rest) = name.strip_prefix("Left") {
        format!("Right{rest}")
    } else if let Some(rest) = name.strip_prefix("Right") {
        format!("Left{rest}")
    } else {
        return j;
    };
    joint_index(&other).expect("every Left joint has a Right twin")
}

/// Reads the capture as a 21-joint clip at its own rate (100 fps).
pub fn load_capture(path: &Path) -> Result<Clip> {
    let bvh = Bvh::read(path)?;
    let map = JointMap::detect(&bvh)
        .with_context(|| format!("{}: joints do not map onto the skeleton", path.display()))?;
    Ok(bvh_to_clip(&bvh, &map, Unit::Centimetre, UpAxis::Y)?)
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

impl Library {
    /// Builds the library from the capture and its reviewed labels.
    pub fn build(capture: &Clip, labels: &LabelFile) -> Result<Library> {
        labels.validate(capture.len(), capture.fps, "labels")?;
        let skeleton = Skeleton::measure(&capture.poses[0]);
        let mirrored = Clip::new(capture.fps, capture.poses.iter().map(mirror_pose).collect());
        let stances = [labels.stance, labels.stance.mirrored()];
        // Ground contacts on the full-rate capture (the mirror swaps them).
        let floor = capture
            .poses
            .iter()
            .flat_map(|p| TOES.map(|t| p.positions[t].y))
            .fold(f64::INFINITY, f64::min);
        let contact_at = |clip: &Clip, t: usize, toe: usize| -> bool {
            let p = clip.poses[t].positions[toe];
            let q = clip.poses[t.saturating_sub(1)].positions[toe];
            let v = DVec3::new(p.x - q.x, 0.0, p.z - q.z).length() * clip.fps;
            p.y < floor + CONTACT_HEIGHT_M && v < CONTACT_SPEED_MPS
        };
        let mut clips = Vec::new();
        let mut bearing = [Vec::new(), Vec::new()];
        for (si, source) in [capture, &mirrored].into_iter().enumerate() {
            for seg in &labels.segments {
                let action = Action::from_name(&seg.label).expect("validated");
                let sub = Clip::new(source.fps, source.poses[seg.start..seg.end].to_vec());
                let at30 = resample(&sub, FPS, 0.0)?;
                let ratio = FPS / source.fps;
                let src_frame =
                    |k: usize| (seg.start + (k as f64 / ratio).round() as usize).min(seg.end - 1);
                let frames = decompose(&at30.poses, |k, toe| contact_at(source, src_frame(k), toe));
                let mut clip = LibClip {
                    action,
                    stance: stances[si],
                    source: (seg.start, seg.end),
                    frames,
                    apex: None,
                    hand: None,
                    apex_wrist: DVec3::ZERO,
                    apex_angle: 0.0,
                    reach: 0.0,
                };
                if let (Some(apex), Some(hand)) = (seg.apex, seg.hand) {
                    // The capture is southpaw or orthodox; the lead hand is the lead foot's side.
                    let lead_is_right = stances[si] == Stance::Southpaw;
                    let right = (hand == StanceHand::Lead) == lead_is_right;
                    let joint = if right { RIGHT_HAND } else { LEFT_HAND };
                    let k = (((apex - seg.start) as f64) * ratio).round() as usize;
                    let k = k.min(clip.frames.len() - 1);
                    let root0 = root_frames(&at30.poses[..1])[0];
                    let wrist = root0.to_local_point(at30.poses[k].positions[joint]);
                    clip.apex = Some(k);
                    clip.hand = Some(joint);
                    clip.apex_wrist = wrist;
                    clip.apex_angle = wrist.x.atan2(wrist.z);
                    bearing[si].push(clip.apex_angle);
                    clips.push(clip);
                } else {
                    clips.push(clip);
                }
            }
        }
        let mean_angle = |v: &[f64]| -> f64 {
            let (s, c) = v
                .iter()
                .fold((0.0, 0.0), |(s, c), a| (s + a.sin(), c + a.cos()));
            s.atan2(c)
        };
        let opponent_bearing = [mean_angle(&bearing[0]), mean_angle(&bearing[1])];
        for clip in &mut clips {
            if clip.apex.is_some() {
                clip.reach = DVec3::new(clip.apex_wrist.x, 0.0, clip.apex_wrist.z).length();
            }
        }
        if opponent_bearing.iter().any(|b| !b.is_finite()) {
            bail!("labels: no punch to measure the opponent direction from");
        }
        let capture_30fps = resample(capture, FPS, 0.0)?;
        Ok(Library {
            skeleton,
            clips,
            opponent_bearing,
            stances,
            capture_30fps,
        })
    }

    /// Loads the capture and its labels file and builds the library.
    pub fn load(bvh: &Path, labels: &Path) -> Result<Library> {
        let capture = load_capture(bvh)?;
        let labels = LabelFile::read(labels)?;
        Library::build(&capture, &labels).with_context(|| labels_name(bvh))
    }

    /// Index into `stances`/`opponent_bearing` of a stance.
    pub fn stance_index(&self, stance: Stance) -> usize {
        if stance == self.stances[0] {
            0
        } else {
            1
        }
    }

    /// The clip of `action` and the frame, leaving at least `min_remaining` frames to play, closest to the
    /// key joints `key` (a pose in its root frame): where to enter with the least visible transition.
    pub fn best_entry(
        &self,
        action: Action,
        stance: Stance,
        key: &Key,
        min_remaining: usize,
    ) -> (usize, usize) {
        let mut best = (f64::INFINITY, 0, 0);
        for c in self.clips_of(action, stance) {
            let clip = &self.clips[c];
            let last = clip
                .len()
                .saturating_sub(min_remaining)
                .clamp(1, clip.len());
            for (k, f) in clip.frames[..last].iter().enumerate() {
                let d = key_distance(&f.key, key);
                if d < best.0 {
                    best = (d, c, k);
                }
            }
        }
        (best.1, best.2)
    }

    /// The frame among the first `last` of clip `c` closest to `key`.
    pub fn best_frame(&self, c: usize, key: &Key, last: usize) -> usize {
        let clip = &self.clips[c];
        let last = last.clamp(1, clip.len());
        (0..last)
            .min_by(|&a, &b| {
                key_distance(&clip.frames[a].key, key)
                    .total_cmp(&key_distance(&clip.frames[b].key, key))
            })
            .unwrap_or(0)
    }

    /// Clips of one action in one stance.
    pub fn clips_of(&self, action: Action, stance: Stance) -> Vec<usize> {
        (0..self.clips.len())
            .filter(|&i| self.clips[i].action == action && self.clips[i].stance == stance)
            .collect()
    }
}

fn labels_name(bvh: &Path) -> String {
    format!("sparring library of {}", bvh.display())
}

/// The labels file beside a capture: `X.bvh` -> `X.labels.json`.
pub fn labels_path(bvh: &Path) -> std::path::PathBuf {
    bvh.with_extension("labels.json")
}

/// Splits global poses into ground roots and root-relative poses.
fn decompose(poses: &[Pose], contact: impl Fn(usize, usize) -> bool) -> Vec<LibFrame> {
    let roots = root_frames(poses);
    let mut out = Vec::with_capacity(poses.len());
    for (k, pose) in poses.iter().enumerate() {
        let r = &roots[k];
        let mut local = to_local(pose).map(|m| DQuat::from_mat3(&m).normalize());
        local[0] = DQuat::from_mat3(&(r.rotation.transpose() * pose.rotations[0])).normalize();
        let (d_pos, d_yaw) = if k == 0 {
            (DVec3::ZERO, 0.0)
        } else {
            let prev = &roots[k - 1];
            (
                prev.to_local_vector(r.position - prev.position),
                wrap(r.yaw() - prev.yaw()),
            )
        };
        out.push(LibFrame {
            hips: r.to_local_point(pose.positions[0]),
            local,
            d_pos,
            d_yaw,
            contact: [contact(k, TOES[0]), contact(k, TOES[1])],
            key: {
                let prev = &poses[k.saturating_sub(1)];
                let mut key = [DVec3::ZERO; 2 * MATCH_JOINTS.len()];
                for (i, &j) in MATCH_JOINTS.iter().enumerate() {
                    key[i] = r.to_local_point(pose.positions[j]);
                    key[MATCH_JOINTS.len() + i] =
                        r.to_local_vector(pose.positions[j] - prev.positions[j]) * 3.0;
                }
                key
            },
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use ringside_motion::skeleton::PARENTS;

    #[test]
    fn mirror_swaps_sides_and_is_an_involution() {
        for j in 0..J {
            assert_eq!(mirror_joint(mirror_joint(j)), j);
            let p = PARENTS[j];
            if p >= 0 {
                assert_eq!(mirror_joint(p as usize) as i8, PARENTS[mirror_joint(j)]);
            }
        }
        let mut pose = Pose::default();
        for j in 0..J {
            pose.positions[j] = DVec3::new(j as f64 * 0.1, 1.0, -0.3 * j as f64);
            pose.rotations[j] = DMat3::from_euler(glam::EulerRot::ZXY, 0.1 * j as f64, 0.2, -0.3);
        }
        let m = mirror_pose(&pose);
        assert!((m.positions[RIGHT_HAND].x + pose.positions[LEFT_HAND].x).abs() < 1e-12);
        assert!((m.rotations[3].determinant() - 1.0).abs() < 1e-12);
        let back = mirror_pose(&m);
        for j in 0..J {
            assert!((back.positions[j] - pose.positions[j]).length() < 1e-12);
            assert!(back.rotations[j].abs_diff_eq(pose.rotations[j], 1e-12));
        }
    }
}
