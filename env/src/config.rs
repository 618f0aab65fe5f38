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
    /// Parses a controller name: `external`, `replay`, `scripted` or `policy`.
    pub fn parse(s: &str) -> Result<ControllerKind, String> {
        match s {
            "external" => Ok(ControllerKind::External),
            "replay" => Ok(ControllerKind::Replay),
            "scripted" => Ok(ControllerKind::Scripted),
            "policy" => Ok(ControllerKind::Policy),
            _ => Err(format!("unknown controller `{s}` (external, replay, scripted, policy)")),
        }
    }
    /// The controller's name, as [`ControllerKind::parse`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            ControllerKind::External => "external",
            ControllerKind::Replay => "replay",
            ControllerKind::Scripted => "scripted",
            ControllerKind::Policy => "policy",
        }
    }
}

/// Physics `dynamic`: what a predicted fighter's history (and the state its next frame is reconstructed
/// from) receives of its simulated body.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum PolicyFeedback {
    /// The simulated pose itself: the policy goes on from where its body is, the motors' lag behind its
    /// target included. The bundled policy does not box on it (docs/dynamic.md).
    Body,
    /// The default. Its target plus what the contacts did to its body: the simulated pose less that of a
    /// contact-free twin of the bout (the same bodies, targets and assist, the fighters passing through each
    /// other; [`ringside_physics::Physics::set_contact_free_twin`]), as it changed since the last frame
    /// ([`crate::contact_view`]). A blow's momentum, a shove or a fall reaches the history; the lag of a body
    /// tracking its own target does not, so it cannot compound from frame to frame. The world (the written
    /// bout, hits, the opponent, observations) sees the simulated bodies. It doubles the simulation's cost.
    #[default]
    Contact,
}

impl PolicyFeedback {
    /// Parses `body` or `contact`.
    pub fn parse(s: &str) -> Result<PolicyFeedback, String> {
        match s {
            "body" => Ok(PolicyFeedback::Body),
            "contact" => Ok(PolicyFeedback::Contact),
            _ => Err(format!("unknown policy feedback `{s}` (body, contact)")),
        }
    }
}

/// How an external fighter's action is read. Every mode takes values in [-1, 1] (values beyond are clipped
/// to it; beyond ±[`crate::env::MAX_ACTION_MAGNITUDE`] they are refused), scaled by [`ActionMode::scale`]
/// into the mode's own units.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ActionMode {
    /// The default: the fighter's own body moved through bounded joint rotations and a root velocity
    /// ([`crate::body`], 66 numbers per step, held for each of its frames). No action can break the body.
    Body,
    /// The next frames' agent features (Eq. 2, 256 numbers a frame), normalised with the action statistics
    /// (in units of [`ActionMode::scale`] = 3 standard deviations), reconstructed into poses as spec §2.8 and
    /// projected onto the fighter's skeleton (rigid, on or above the floor).
    Pose,
    /// One motion latent per policy round (the VQ code size; `frames_per_step` 4), in units of the
    /// codebook's per-dimension mean and spread (`mean + a·std`): the default model's online decoder turns
    /// it into the next 4 frames in place of the diffusion sample (`a` in units of 3 spreads).
    Latent,
    /// One latent offset per round (`frames_per_step` 4), `a·std` added to the default policy's own sample
    /// (`a` in units of 2 spreads): a zero action is the policy itself.
    Residual,
    /// Head and hands targets for the sparse-control model (`assets/models/sparse`), 27 numbers a frame
    /// (normalised with the model's `ctrl_info` statistics): the target of frame f + 4 in the fighter's root
    /// frame at f (spec §2.5); a target steers the round after the one it is given in (`a` in units of 3
    /// standard deviations).
    Sparse,
}

impl ActionMode {
    /// Every mode; the order is the fuzz target's mode numbering (its saved cases keep their meaning), so a
    /// new mode goes last.
    pub const ALL: [ActionMode; 5] = [ActionMode::Pose, ActionMode::Latent, ActionMode::Residual, ActionMode::Sparse, ActionMode::Body];

    /// Parses an action mode name: `body`, `pose`, `latent`, `residual` or `sparse`.
    pub fn parse(s: &str) -> Result<ActionMode, String> {
        Self::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("unknown action mode `{s}` (body, pose, latent, residual, sparse)"))
    }

    /// What an action value of 1 means in the mode's own units: joint ranges and speed limits (body), standard
    /// deviations of the data (pose, sparse), spreads of the codebook (latent, residual).
    pub fn scale(self) -> f32 {
        match self {
            ActionMode::Body => 1.0,
            ActionMode::Pose | ActionMode::Latent | ActionMode::Sparse => 3.0,
            ActionMode::Residual => 2.0,
        }
    }

    /// The mode's name, as [`ActionMode::parse`] takes it.
    pub fn name(self) -> &'static str {
        match self {
            ActionMode::Body => "body",
            ActionMode::Pose => "pose",
            ActionMode::Latent => "latent",
            ActionMode::Residual => "residual",
            ActionMode::Sparse => "sparse",
        }
    }
}

/// Weights of the reward terms (each term is also reported in `info`). The terms a bout's result rests on
/// (hits, knockdowns, leaving the ring) outweigh the shaping (range, glove speed, guard), which only makes
/// the way to them easier to find: a whole bout of perfect shaping (1800 frames) is worth about as much as
/// a few hard hits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RewardWeights {
    /// Per N·s of impulse of hits landed.
    pub hit_landed: f64,
    /// Per N·s of impulse of hits received (subtracted).
    pub hit_received: f64,
    /// Per metre of the deepest penetration of the proposed frame, before correction (subtracted from both
    /// fighters, whoever moved into whom: a small weight, a nudge to keep bodies apart).
    pub penetration: f64,
    /// Per frame whose proposed pose (the fighter's own motion, before the ropes hold it in) reaches
    /// outside the ring (subtracted).
    pub out_of_ring: f64,
    /// Per frame facing more than 45° away from the opponent (subtracted).
    pub facing_away: f64,
    /// Once, when the episode ends in a knockdown: subtracted from the fighter who is down, added to the
    /// other. A knockdown loses the bout, so it costs more than a whole bout of taking punches (ending a
    /// bout early must never pay).
    pub knockdown: f64,
    /// Once, when the episode ends because a fighter's own motion stayed outside the ring (subtracted from that
    /// fighter); as large as a knockdown, for the same reason.
    pub ring_out: f64,
    /// Per frame at punching range: the roots 0.55–1.0 m apart (falling linearly to 0 at 0.25 m and 1.5 m).
    pub range: f64,
    /// Per m/s of each glove's speed toward the nearer of the opponent's head and chest, while that target
    /// is within 0.7 m of the glove (throwing punches that could land).
    pub glove_speed: f64,
    /// Per frame and glove held within 0.3 m of the fighter's own head (the guard).
    pub guard: f64,
    /// A hit whose impulse is below this scores nothing in `hit_landed` and `hit_received`, N·s (default 0:
    /// every hit scores). With the cap, SMPLOlympics' rule for punches (a force threshold and a cap): a
    /// touch is not a punch, and one hard punch is not worth a bout of them.
    pub hit_gate_ns: f64,
    /// A hit's impulse scores up to this, N·s (default 0: no cap).
    pub hit_cap_ns: f64,
}

impl Default for RewardWeights {
    fn default() -> Self {
        RewardWeights {
            hit_landed: 1.0,
            hit_received: 1.0,
            penetration: 1.0,
            out_of_ring: 0.1,
            facing_away: 0.01,
            knockdown: 100.0,
            ring_out: 100.0,
            range: 0.005,
            glove_speed: 0.002,
            guard: 0.001,
            hit_gate_ns: 0.0,
            hit_cap_ns: 0.0,
        }
    }
}

impl RewardWeights {
    /// Every weight by its name (the order of [`crate::env::RewardTerms::named`]).
    pub fn named_mut(&mut self) -> [(&'static str, &mut f64); 10] {
        [
            ("hit_landed", &mut self.hit_landed),
            ("hit_received", &mut self.hit_received),
            ("penetration", &mut self.penetration),
            ("out_of_ring", &mut self.out_of_ring),
            ("facing_away", &mut self.facing_away),
            ("knockdown", &mut self.knockdown),
            ("ring_out", &mut self.ring_out),
            ("range", &mut self.range),
            ("glove_speed", &mut self.glove_speed),
            ("guard", &mut self.guard),
        ]
    }

    /// The impulse a hit of `impulse_ns` scores: none below the gate, at most the cap (when one is set).
    pub fn scored_impulse_ns(&self, impulse_ns: f64) -> f64 {
        if impulse_ns < self.hit_gate_ns {
            0.0
        } else if self.hit_cap_ns > 0.0 {
            impulse_ns.min(self.hit_cap_ns)
        } else {
            impulse_ns
        }
    }

    /// Sets the weight called `name`, or the hits' gate or cap (`hit_gate_ns`, `hit_cap_ns`: N·s, not
    /// negative); the error lists the names.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), String> {
        if let Some(slot) = match name {
            "hit_gate_ns" => Some(&mut self.hit_gate_ns),
            "hit_cap_ns" => Some(&mut self.hit_cap_ns),
            _ => None,
        } {
            if !(value.is_finite() && value >= 0.0) {
                return Err(format!("{name} = {value}: an impulse in N·s, 0 or more"));
            }
            *slot = value;
            return Ok(());
        }
        let mut names = Vec::new();
        for (n, slot) in self.named_mut() {
            if n == name {
                *slot = value;
                return Ok(());
            }
            names.push(n);
        }
        names.extend(["hit_gate_ns", "hit_cap_ns"]);
        Err(format!("unknown reward term {name:?} ({})", names.join(", ")))
    }
}

/// Everything an [`crate::Env`] is built from: the controllers, the action mode, the physics, the episode's
/// rules and the rewards.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EnvConfig {
    /// Controllers of red (fighter 0) and blue (fighter 1).
    pub controllers: [ControllerKind; 2],
    /// What the external fighters' actions are.
    pub action_mode: ActionMode,
    /// Frames each `step` advances: 1 or 4 (one policy round).
    pub frames_per_step: usize,
    /// The physics settings (mode, tolerance, hits, ring, push-back).
    pub physics: PhysicsConfig,
    /// Episode length before truncation, frames at 30 fps (default 1800 = 60 s).
    pub max_frames: usize,
    /// Distance between the two roots at reset, metres (default 1.2).
    pub start_distance_m: f64,
    /// A fighter whose head stays below this height (m) for `knockdown_frames` is down: terminated.
    pub knockdown_head_height_m: f64,
    /// Frames the head must stay below `knockdown_head_height_m` for a knockdown.
    pub knockdown_frames: usize,
    /// A fighter whose own motion takes it outside the ring (its proposed pose, before the ropes hold it in)
    /// for this many consecutive frames ends the episode: terminated.
    pub out_of_ring_frames: usize,
    /// Weights of the reward terms.
    pub rewards: RewardWeights,
    /// Observations divided by the bundled statistics and clipped (see [`crate::observation`]); off, the
    /// raw values.
    pub normalize_observations: bool,
    /// Every pose a predicted or pose-action fighter proposes is projected onto its skeleton (all 20 bones
    /// at their lengths, positions the forward kinematics of the rotations, nothing under the floor). Off,
    /// the spec's reconstruction alone (§2.8, which aligns only some bones), for paper fidelity.
    pub rigid_bodies: bool,
    /// A predicted fighter enters each of the policy's 4-frame chunks on the velocity its shown motion had,
    /// the gap fading out over the chunk ([`crate::chunk_blend`]), instead of kinking at every chunk boundary.
    /// Off, the policy's frames as predicted (paper fidelity).
    pub blend_policy_chunks: bool,
    /// Physics `dynamic`: what a predicted fighter's history receives of its simulated body.
    pub policy_feedback: PolicyFeedback,
    /// Physics `dynamic`: the external fighters' (the agents') assist, body weights (0 to 10); `None` gives
    /// them `physics.dynamic.assist`, as the other fighters always have. An agent's curriculum anneals its
    /// own help; the scripted boxer, the policy and the capture track motion that a body cannot stand on
    /// without it (docs/dynamic.md).
    pub agent_assist: Option<f64>,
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
            action_mode: ActionMode::Body,
            frames_per_step: 1,
            physics: PhysicsConfig::default(),
            max_frames: 1800,
            start_distance_m: 1.2,
            knockdown_head_height_m: 0.8,
            knockdown_frames: 30,
            out_of_ring_frames: 60,
            rewards: RewardWeights::default(),
            normalize_observations: true,
            rigid_bodies: true,
            blend_policy_chunks: true,
            policy_feedback: PolicyFeedback::default(),
            agent_assist: None,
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
        let mut w = self.rewards;
        for (name, v) in w.named_mut() {
            if !v.is_finite() {
                return Err(format!("rewards.{name} = {v}: must be finite"));
            }
        }
        if let Some(a) = self.agent_assist {
            self.check_agent_assist(a)?;
        }
        self.physics.validate().map_err(|e| e.to_string())
    }

    /// Whether `assist` may be this config's agent assist: physics dynamic, and a cap the dynamic mode
    /// takes (its own check of `assist`, so the range is written once).
    pub fn check_agent_assist(&self, assist: f64) -> Result<(), String> {
        if self.physics.mode != ringside_physics::correction::Mode::Dynamic {
            return Err(format!("agent_assist = {assist}: applies to physics dynamic only (this env runs {})", self.physics.mode.name()));
        }
        ringside_physics::dynamic::DynamicParams { assist, ..self.physics.dynamic }.validate().map_err(|e| format!("agent_assist: {e}"))
    }
}
