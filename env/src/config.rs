//! The configuration of an environment: who drives each fighter, how actions are read, the physics, the
//! episode's limits and the reward weights. `Default` is documented field by field.

use std::path::PathBuf;

use ringside_physics::PhysicsConfig;
use serde::Serialize;

use crate::brain::{bundled_model_dir, DEFAULT_MODEL, SPARSE_MODEL};

/// Who proposes a fighter's next frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ControllerKind {
    /// The caller, through `step`'s actions.
    External,
    /// The bundled capture (or a given clip), replayed from a seeded start frame.
    Replay,
    /// The scripted boxer of [`crate::sparring`] (a seeded style; it reacts to the opponent's corrected
    /// pose, whatever drives the opponent).
    Scripted,
    /// The reaction policy (the bundled default model), reacting to the corrected state of both fighters.
    Policy,
}

impl ControllerKind {
    pub fn parse(s: &str) -> Result<ControllerKind, String> {
        match s {
            "external" => Ok(ControllerKind::External),
            "replay" => Ok(ControllerKind::Replay),
            "scripted" => Ok(ControllerKind::Scripted),
            "policy" => Ok(ControllerKind::Policy),
            _ => Err(format!("unknown controller `{s}` (external, replay, scripted, policy)")),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::External => "external",
            ControllerKind::Replay => "replay",
            ControllerKind::Scripted => "scripted",
            ControllerKind::Policy => "policy",
        }
    }
}

/// How an external fighter's action is read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ActionMode {
    /// The next frames' agent features (Eq. 2, 256 numbers a frame), normalised with the action statistics,
    /// reconstructed into poses as spec §2.8.
    Pose,
    /// One motion latent per policy round (the VQ code size; `frames_per_step` 4), in units of the
    /// codebook's per-dimension mean and spread (`mean + a·std`): the default model's online decoder turns
    /// it into the next 4 frames in place of the diffusion sample.
    Latent,
    /// One latent offset per round (`frames_per_step` 4), `a·std` added to the default policy's own sample.
    Residual,
    /// Head and hands targets for the sparse-control model (`assets/models/sparse`), 27 numbers a frame
    /// (normalised with the model's `ctrl_info` statistics): the target of frame f + 4 in the fighter's root
    /// frame at f (spec §2.5); a target steers the round after the one it is given in.
    Sparse,
}

impl ActionMode {
    pub const ALL: [ActionMode; 4] = [ActionMode::Pose, ActionMode::Latent, ActionMode::Residual, ActionMode::Sparse];

    pub fn parse(s: &str) -> Result<ActionMode, String> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("unknown action mode `{s}` (pose, latent, residual, sparse)"))
    }

    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Pose => "pose",
            ActionMode::Latent => "latent",
            ActionMode::Residual => "residual",
            ActionMode::Sparse => "sparse",
        }
    }
}

/// Weights of the reward terms (each term is also reported in `info`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RewardWeights {
    /// Per N·s of impulse of hits landed.
    pub hit_landed: f64,
    /// Per N·s of impulse of hits received (subtracted).
    pub hit_received: f64,
    /// Per metre of the deepest penetration of the proposed frame, before correction (subtracted).
    pub penetration: f64,
    /// Per frame spent outside the ring (subtracted).
    pub out_of_ring: f64,
    /// Per frame facing more than 45° away from the opponent (subtracted).
    pub facing_away: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights { hit_landed: 1.0, hit_received: 1.0, penetration: 10.0, out_of_ring: 0.1, facing_away: 0.01 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnvConfig {
    /// Controllers of red (fighter 0) and blue (fighter 1).
    pub controllers: [ControllerKind; 2],
    pub action_mode: ActionMode,
    /// Frames each `step` advances: 1 or 4 (one policy round).
    pub frames_per_step: usize,
    pub physics: PhysicsConfig,
    /// Episode length before truncation, frames at 30 fps (default 1800 = 60 s).
    pub max_frames: usize,
    /// Distance between the two roots at reset, metres (default 1.2).
    pub start_distance_m: f64,
    /// A fighter whose head stays below this height (m) for `knockdown_frames` is down: terminated.
    pub knockdown_head_height_m: f64,
    pub knockdown_frames: usize,
    /// A fighter outside the ring for this many consecutive frames ends the episode: terminated.
    pub out_of_ring_frames: usize,
    pub rewards: RewardWeights,
    /// The reaction policy's model directory (policy fighters, latent and residual actions; default the
    /// bundled `assets/models/default`).
    pub policy_model: PathBuf,
    /// The sparse-control model's directory (sparse actions; default the bundled `assets/models/sparse`).
    pub sparse_model: PathBuf,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            controllers: [ControllerKind::External, ControllerKind::Replay],
            action_mode: ActionMode::Pose,
            frames_per_step: 1,
            physics: PhysicsConfig::default(),
            max_frames: 1800,
            start_distance_m: 1.2,
            knockdown_head_height_m: 0.8,
            knockdown_frames: 30,
            out_of_ring_frames: 60,
            rewards: RewardWeights::default(),
            policy_model: bundled_model_dir(DEFAULT_MODEL),
            sparse_model: bundled_model_dir(SPARSE_MODEL),
        }
    }
}

impl EnvConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), String> {
        if self.frames_per_step != 1 && self.frames_per_step != 4 {
            return Err(format!("frames_per_step = {}: must be 1 or 4", self.frames_per_step));
        }
        if matches!(self.action_mode, ActionMode::Latent | ActionMode::Residual) && self.frames_per_step != 4 {
            return Err(format!(
                "frames_per_step = {}: action mode `{}` takes one latent per policy round, so frames_per_step must be 4",
                self.frames_per_step,
                self.action_mode.name()
            ));
        }
        if self.max_frames == 0 {
            return Err("max_frames = 0: must be at least 1".into());
        }
        let positive = [
            ("start_distance_m", self.start_distance_m),
            ("knockdown_head_height_m", self.knockdown_head_height_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v}: must be finite and positive"));
            }
        }
        let w = &self.rewards;
        for (name, v) in [
            ("rewards.hit_landed", w.hit_landed),
            ("rewards.hit_received", w.hit_received),
            ("rewards.penetration", w.penetration),
            ("rewards.out_of_ring", w.out_of_ring),
            ("rewards.facing_away", w.facing_away),
        ] {
            if !v.is_finite() {
                return Err(format!("{name} = {v}: must be finite"));
            }
        }
        self.physics.validate().map_err(|e| e.to_string())
    }
}
