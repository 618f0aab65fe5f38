//! The per-fighter history buffer (spec §5): the last W = 60 frames (plus a small margin) of global poses,
//! integrated roots, velocities and agent features, and the latents (capped at the block size, 15).
//! Buffers are ring buffers allocated once; a full record of the poses is kept only when asked for.

use std::collections::VecDeque;

use glam::DVec3;
use ringside_motion::features::{agent_feature, opponent_feature, root_info, velocities, AgentFeature, OpponentFeature, RootInfo, ROOT_CTRL_OFFSET};
use ringside_motion::reconstruct::{reconstruct_frame, AgentState, ReconstructOptions};
use ringside_motion::root::{across_vector, RootFrame};
use ringside_motion::skeleton::{Skeleton, J};
use ringside_motion::Pose;

/// One stored frame.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// The global pose.
    pub pose: Pose,
    /// The root frame.
    pub root: RootFrame,
    /// Joint velocities, m/s.
    pub vel: [DVec3; J],
    /// The agent feature of this frame (raw, not normalised): `ctrl_series` of the reference.
    pub agent: AgentFeature,
}

/// One fighter's past: its recent frames and latents, what the policy conditions on.
#[derive(Clone, Debug)]
pub struct History {
    frames: VecDeque<Frame>,
    /// Absolute index of `frames[0]`.
    first: usize,
    cap: usize,
    /// The most recent latents, oldest first (at most `block`).
    pub latents: VecDeque<Vec<f32>>,
    /// Latents the condition transformer sees (its block size).
    pub block: usize,
    /// The fighter's skeleton (bone lengths), for reconstruction.
    pub skeleton: Skeleton,
    /// r_dis centre: midpoint of both roots at the first frame.
    pub centre: DVec3,
    /// Frame rate, frames per second.
    pub fps: f64,
    /// How frames are reconstructed from predicted features.
    pub options: ReconstructOptions,
    /// Every pose since the start, when recording.
    pub record: Option<Vec<Pose>>,
    last_across: DVec3,
}

impl History {
    /// An empty history for `block` latents (W = 4·block frames kept, plus 8).
    pub fn new(block: usize, skeleton: Skeleton, centre: DVec3, fps: f64) -> Self {
        let cap = 4 * block + 8;
        History {
            frames: VecDeque::with_capacity(cap),
            first: 0,
            cap,
            latents: VecDeque::with_capacity(block + 1),
            block,
            skeleton,
            centre,
            fps,
            options: ReconstructOptions::default(),
            record: None,
            last_across: DVec3::X,
        }
    }

    /// Frames seen so far (absolute count).
    pub fn len(&self) -> usize {
        self.first + self.frames.len()
    }

    /// Whether no frame has been seen.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `f` (absolute), clamped to the oldest one kept.
    pub fn frame(&self, f: usize) -> &Frame {
        let i = f.saturating_sub(self.first).min(self.frames.len() - 1);
        &self.frames[i]
    }

    /// The most recent frame.
    pub fn last(&self) -> &Frame {
        self.frames.back().expect("history has frames")
    }

    fn push(&mut self, fr: Frame) {
        if self.frames.len() == self.cap {
            self.frames.pop_front();
            self.first += 1;
        }
        if let Some(r) = &mut self.record {
            r.push(fr.pose);
        }
        self.frames.push_back(fr);
    }

    /// Appends an observed (recorded, corrected or replayed) pose: root, velocity and feature computed from it.
    pub fn push_observed(&mut self, pose: Pose) {
        let a = across_vector(&pose);
        if a.x * a.x + a.z * a.z >= 1e-4 {
            self.last_across = a;
        }
        let root = RootFrame::from_across(pose.positions[0], self.last_across);
        let (prev_pose, prev_root) = match self.frames.back() {
            Some(p) => (p.pose, p.root),
            None => (pose, root),
        };
        let vel = velocities(&prev_pose, &pose, self.fps);
        let agent = agent_feature(&prev_root, &root, &pose, &vel);
        self.push(Frame { pose, root, vel, agent });
    }

    /// Appends a predicted frame (de-normalised agent feature): §2.8 reconstruction, then the stored feature
    /// is recomputed from the reconstructed pose, keeping the predicted velocities and root motion.
    pub fn push_predicted(&mut self, feature: &AgentFeature) -> Pose {
        let (state, vel) = self.reconstruct_next(feature);
        self.push_moved(feature, &state, vel, state.pose, state.root);
        state.pose
    }

    /// Appends a predicted frame as the physics corrected it: `feature` is the prediction (de-normalised),
    /// `pose` and `root` the corrected frame and its root (the integrated root moved with the correction).
    /// Without a correction (`pose` and `root` equal to the reconstruction) this is exactly
    /// [`History::push_predicted`]; with one, the velocities carry the correction's displacement and the root
    /// motion of the feature is recomputed from the moved root, so the next policy call sees what
    /// physically happened in the representation it was trained on.
    pub fn push_corrected(&mut self, feature: &AgentFeature, pose: Pose, root: RootFrame) {
        let (state, vel) = self.reconstruct_next(feature);
        self.push_moved(feature, &state, vel, pose, root);
    }

    /// §2.8 reconstruction of the frame after the last one.
    fn reconstruct_next(&self, feature: &AgentFeature) -> (AgentState, [DVec3; J]) {
        let prev = self.last();
        reconstruct_frame(self.options, &self.skeleton, self.fps, &AgentState { root: prev.root, pose: prev.pose }, feature)
    }

    /// Pushes the frame `pose`/`root` that the reconstruction `state` (with velocities `vel`) of `feature`
    /// became: the displacement from the reconstruction joins the velocities, and the feature's own root
    /// motion is kept while the root is the reconstructed one.
    fn push_moved(&mut self, feature: &AgentFeature, state: &AgentState, mut vel: [DVec3; J], pose: Pose, root: RootFrame) {
        if pose.positions != state.pose.positions {
            for (j, v) in vel.iter_mut().enumerate() {
                *v += (pose.positions[j] - state.pose.positions[j]) * self.fps;
            }
        }
        let mut agent = agent_feature(&self.last().root, &root, &pose, &vel);
        if root.position == state.root.position && root.rotation == state.root.rotation {
            agent[ROOT_CTRL_OFFSET..ROOT_CTRL_OFFSET + 4].copy_from_slice(&feature[ROOT_CTRL_OFFSET..ROOT_CTRL_OFFSET + 4]);
        }
        self.last_across = root.rotation.x_axis;
        self.push(Frame { pose, root, vel, agent });
    }

    /// Appends a latent, dropping the oldest when `block` are kept.
    pub fn push_latent(&mut self, z: Vec<f32>) {
        if self.latents.len() == self.block {
            self.latents.pop_front();
        }
        self.latents.push_back(z);
    }

    /// Opponent feature at frame `f`: the opponent's pose at f in this fighter's root frame at f.
    pub fn opponent_at(&self, opp: &History, f: usize) -> OpponentFeature {
        let o = opp.frame(f);
        opponent_feature(&self.frame(f).root, &o.pose, &o.vel)
    }

    /// Root info at frame `f`: this fighter's root at f against the opponent's root at f − 1.
    pub fn root_info_at(&self, opp: &History, f: usize) -> RootInfo {
        root_info(&self.frame(f).root, &opp.frame(f.saturating_sub(1)).root, self.centre)
    }
}
