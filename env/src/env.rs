//! The coupled bout loop: `reset(seed)` and `step(actions)`.
//!
//! One frame: each fighter's controller proposes its next pose → both poses go through the physics
//! (contacts, penetration, hits; correction in mode `resolve`) → the corrected poses become both fighters'
//! state → observations and rewards are built from the corrected state. A `step` advances
//! `frames_per_step` frames; an external fighter's action holds one agent feature per frame.

use std::path::Path;
use std::sync::Arc;

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_motion::features::{AgentFeature, AGENT_DIM, SPARSE_DIM};
use ringside_motion::formats::bout::Bout;
use ringside_motion::metrics;
use ringside_motion::reconstruct::AgentState;
use ringside_motion::root::root_frame;
use ringside_motion::skeleton::HEAD;
use ringside_motion::{Clip, Pose};
use ringside_physics::annotations::Annotations;
use ringside_physics::stored::StoredDetector;
use ringside_physics::correction::Mode;
use ringside_physics::{BodyModel, Physics};
use serde::Serialize;

use crate::body::{BodyController, BODY_DIM};
use crate::chunk_blend::ChunkBlend;
use crate::brain::{load_policy, Brain, Role, SharedPolicy};
use crate::shaping::shaping_terms;
use crate::config::{ActionMode, ControllerKind, EnvConfig, PolicyFeedback};
use crate::contact_view::ContactDisplacement;
use crate::fighter::{seed_frames, starting_fighter, ControllerView, Fighter, Opponent};
use crate::sparring::scripted::bundled_library;
use crate::sparring::{Library, ScriptedFighter, Style};
use crate::body_observation::{dynamic_observation_stats, write_body_observation, BODY_STATE_DIM};
use crate::observation::{observation_stats, write_observation, StepContact, OBS_DIM};
use crate::start::{Assets, STANDING_FRAMES_30FPS};

/// Frames per second of every bout (the models' rate).
pub const FPS: f64 = 30.0;

/// The weighted reward terms of one fighter over one step (their sum is the reward; see
/// [`crate::RewardWeights`] for what each pays).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    /// Impulse of the hits landed, weighted.
    pub hit_landed: f64,
    /// Impulse of the hits received, weighted (≤ 0).
    pub hit_received: f64,
    /// Deepest penetration before correction, weighted (≤ 0).
    pub penetration: f64,
    /// The own motion reaching outside the ring, weighted (≤ 0).
    pub out_of_ring: f64,
    /// Facing away from the opponent, weighted (≤ 0).
    pub facing_away: f64,
    /// The knockdown that ended the episode, weighted (won or lost).
    pub knockdown: f64,
    /// The ring-out that ended the episode, weighted (≤ 0).
    pub ring_out: f64,
    /// Staying at punching range, weighted.
    pub range: f64,
    /// Glove speed toward a reachable target, weighted.
    pub glove_speed: f64,
    /// Gloves held at the guard, weighted.
    pub guard: f64,
}

impl RewardTerms {
    /// Every term by its name (the names of [`crate::RewardWeights::named_mut`]).
    pub fn named(&self) -> [(&'static str, f64); 10] {
        [
            ("hit_landed", self.hit_landed),
            ("hit_received", self.hit_received),
            ("penetration", self.penetration),
            ("out_of_ring", self.out_of_ring),
            ("facing_away", self.facing_away),
            ("knockdown", self.knockdown),
            ("ring_out", self.ring_out),
            ("range", self.range),
            ("glove_speed", self.glove_speed),
            ("guard", self.guard),
        ]
    }

    /// Sum of the terms: the fighter's reward.
    pub fn total(&self) -> f64 {
        self.named().iter().map(|(_, v)| v).sum()
    }
}

/// What one step reports besides observations and rewards.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StepInfo {
    /// Frames elapsed in the episode.
    pub frame: usize,
    /// Reward terms of each fighter (red, blue).
    pub terms: [RewardTerms; 2],
    /// Hits landed by each fighter this step.
    pub hits: [usize; 2],
    /// Blocks made by each fighter this step.
    pub blocks: [usize; 2],
    /// Penetrating capsule pairs of the proposed poses (before correction) and of the corrected ones.
    pub penetrating_pairs_before: usize,
    /// Penetrating capsule pairs after correction.
    pub penetrating_pairs_after: usize,
    /// Deepest penetration before correction, metres.
    pub max_depth_before_m: f64,
    /// Deepest penetration after correction, metres.
    pub max_depth_after_m: f64,
    /// "knockdown", "out_of_ring" or empty.
    pub termination: &'static str,
}

/// The result of one step: one observation and reward per fighter.
#[derive(Clone, Debug)]
pub struct Step {
    /// Each fighter's observation (red, blue), [`crate::OBS_DIM`] numbers.
    pub obs: [Vec<f32>; 2],
    /// Each fighter's reward.
    pub reward: [f64; 2],
    /// The episode ended (a knockdown or a ring-out).
    pub terminated: bool,
    /// The episode reached `max_frames`.
    pub truncated: bool,
    /// What else the step found.
    pub info: StepInfo,
}

/// A [`Step`] without its observations (which a vector env writes straight into its batch).
#[derive(Clone, Debug, Default)]
pub(crate) struct StepOutcome {
    pub reward: [f64; 2],
    pub terminated: bool,
    pub truncated: bool,
    pub info: StepInfo,
}

/// Errors a caller can cause.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    /// The configuration is invalid.
    #[error("env config: {0}")]
    Config(String),
    /// The bundled assets (capture, statistics, models) could not be loaded.
    #[error("assets: {0}")]
    Assets(String),
    /// An action of the wrong length, or with NaN, infinite or out-of-range elements.
    #[error("action for {fighter}: {reason}")]
    Action {
        /// The fighter's name (`red` or `blue`).
        fighter: &'static str,
        /// What is wrong with the action.
        reason: String,
    },
    /// `step` after the episode ended.
    #[error("the episode has ended: call reset() before step()")]
    Ended,
    /// `step` before the first `reset`.
    #[error("step() before reset()")]
    NotReset,
    /// `save_bout` of an env that does not record.
    #[error("save_bout: recording is off (build the env with record=True), so there is nothing to save")]
    NotRecording,
    /// The physics refused a pose or its configuration.
    #[error("physics: {0}")]
    Physics(#[from] ringside_physics::PhysicsError),
    /// Motion could not be read or written.
    #[error("{0}")]
    Motion(#[from] ringside_motion::MotionError),
}

/// The fighters' names, by index: red is fighter 0, blue fighter 1.
pub const FIGHTER_NAMES: [&str; 2] = ["red", "blue"];

/// The largest action element `step` accepts. Every action mode is in units of the data's spread (the
/// action spaces are a few units wide); a value past this means nothing to any mode, and values near
/// f32's limit (found by fuzzing) made the reconstructed pose, and so the observations, overflow.
pub const MAX_ACTION_MAGNITUDE: f32 = 1000.0;

/// What a step gathers frame by frame.
#[derive(Clone, Debug, Default)]
struct StepAcc {
    info: StepInfo,
    contact: [StepContact; 2],
    terms: [RewardTerms; 2],
    terminated: bool,
}

/// A two-fighter bout environment: `reset`, then `step` with each external fighter's action.
pub struct Env {
    config: EnvConfig,
    assets: Arc<Assets>,
    /// The sparring library (loaded once per process), when a fighter is scripted.
    library: Option<Arc<Library>>,
    /// The model predicting each fighter (the default policy, or the sparse-control model for sparse
    /// actions) and each fighter's role; the per-bout policy state.
    models: [Option<SharedPolicy>; 2],
    roles: [Role; 2],
    /// Numbers of an external fighter's action.
    action_dim: usize,
    /// The step's actions, clipped to [-1, 1] and scaled into their mode's units (external fighters only).
    actions: [Vec<f32>; 2],
    /// The body controllers of external fighters in the body action mode (set at reset).
    body: [Option<BodyController>; 2],
    brain: Option<Brain>,
    /// What the step in progress has gathered so far.
    acc: StepAcc,
    rng: Pcg64Mcg,
    fighters: Option<[Fighter; 2]>,
    physics: Option<Physics>,
    centre: DVec3,
    frame: usize,
    ended: bool,
    down_frames: [usize; 2],
    out_frames: [usize; 2],
    last_contact: [StepContact; 2],
    seed: u64,
    record: bool,
    recorded: Vec<[Pose; 2]>,
    /// Whether the next reset's bout also keeps the controllers' proposals ([`Env::set_recording_targets`]).
    record_targets: bool,
    /// The controllers' proposals of every recorded frame since the last reset (frame 0: the starting
    /// poses), when that reset kept them.
    recorded_targets: Option<Vec<[Pose; 2]>>,
    /// The last frame's proposed poses, before the physics corrected or simulated them.
    proposed: Option<[Pose; 2]>,
    annotations: Annotations,
    /// Detection on the recorded (stored) poses, when recording with physics on.
    stored: Option<StoredDetector>,
}

/// Physics `dynamic` with a contact-free twin: each fighter's contact displacement on the frame just
/// simulated (`simulated`, the bodies' poses), and the targets its bodies tracked.
fn contact_displacements(physics: &Physics, simulated: &[Pose; 2]) -> Option<([ContactDisplacement; 2], [Pose; 2])> {
    let (targets, untouched) = (physics.dynamic_targets()?, physics.contact_free_poses()?);
    Some(([0, 1].map(|i| ContactDisplacement::between(&simulated[i], &untouched[i])), *targets))
}

/// Hands `config`'s agent assist, if any, to the external fighters' simulated bodies.
fn give_agent_assist(physics: &mut Physics, config: &EnvConfig) {
    let Some(a) = config.agent_assist else { return };
    for f in 0..2 {
        if config.controllers[f] == ControllerKind::External {
            physics.set_assist(f, a).expect("validated with the config");
        }
    }
}

/// Length of one fighter's observation under `config` (see [`Env::obs_dim`]).
pub fn obs_dim(config: &EnvConfig) -> usize {
    OBS_DIM + if config.physics.mode == Mode::Dynamic { BODY_STATE_DIM } else { 0 }
}

impl Env {
    /// An environment of `config` with the bundled assets; call `reset` before stepping.
    pub fn new(config: EnvConfig) -> Result<Env, EnvError> {
        config.validate().map_err(EnvError::Config)?;
        let assets = Assets::bundled().map_err(EnvError::Assets)?;
        let library = if config.controllers.contains(&ControllerKind::Scripted) {
            Some(bundled_library().map_err(EnvError::Assets)?)
        } else {
            None
        };
        let roles = config.controllers.map(|c| match (c, config.action_mode) {
            (ControllerKind::Policy, _) => Role::Policy,
            (ControllerKind::External, ActionMode::Latent) => Role::Latent,
            (ControllerKind::External, ActionMode::Residual) => Role::Residual,
            (ControllerKind::External, ActionMode::Sparse) => Role::Sparse,
            _ => Role::None,
        });
        let mut models: [Option<SharedPolicy>; 2] = [None, None];
        for i in 0..2 {
            models[i] = match roles[i] {
                Role::None => None,
                Role::Sparse => Some(load_policy(&config.sparse_model).map_err(|e| EnvError::Config(format!("sparse_model: {e}")))?),
                _ => Some(load_policy(&config.policy_model).map_err(|e| EnvError::Config(format!("policy_model: {e}")))?),
            };
        }
        for i in 0..2 {
            if let Some(m) = &models[i] {
                let sparse = m.lock().expect("policy lock").cfg.stage2.ctrl_dim.is_some();
                let (want, dir) = if roles[i] == Role::Sparse { (true, &config.sparse_model) } else { (false, &config.policy_model) };
                if sparse != want {
                    let kind = |s: bool| if s { "a sparse-control model" } else { "a reactive model (no control input)" };
                    return Err(EnvError::Config(format!("{}: {} is {}, {} needs {}", FIGHTER_NAMES[i], dir.display(), kind(sparse), if want { "sparse actions" } else { "this controller" }, kind(want))));
                }
            }
        }
        let code_dim = |m: &SharedPolicy| m.lock().expect("policy lock").cfg.vq.code_dim;
        let action_dim = match config.action_mode {
            ActionMode::Body => BODY_DIM,
            ActionMode::Pose => config.frames_per_step * AGENT_DIM,
            ActionMode::Sparse => config.frames_per_step * SPARSE_DIM,
            ActionMode::Latent | ActionMode::Residual => match models.iter().flatten().next() {
                Some(m) => code_dim(m),
                None => load_policy(&config.policy_model).map(|m| code_dim(&m)).map_err(|e| EnvError::Config(format!("policy_model: {e}")))?,
            },
        };
        Ok(Env {
            config,
            assets,
            library,
            models,
            roles,
            action_dim,
            actions: [Vec::new(), Vec::new()],
            body: [None, None],
            brain: None,
            acc: StepAcc::default(),
            rng: Pcg64Mcg::seed_from_u64(0),
            fighters: None,
            physics: None,
            centre: DVec3::ZERO,
            frame: 0,
            ended: false,
            down_frames: [0; 2],
            out_frames: [0; 2],
            last_contact: [StepContact::default(); 2],
            seed: 0,
            record: false,
            recorded: Vec::new(),
            record_targets: false,
            recorded_targets: None,
            proposed: None,
            annotations: Annotations::default(),
            stored: None,
        })
    }

    /// The configuration the env was built with.
    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Whether predicted fighters go on from a contact view of their bodies (physics `dynamic` with
    /// [`PolicyFeedback::Contact`]).
    fn viewed_feedback(&self) -> bool {
        self.config.physics.mode == Mode::Dynamic && self.config.policy_feedback == PolicyFeedback::Contact
    }

    /// Keep every frame (and its physics annotations) for [`Env::save_bout`].
    pub fn set_recording(&mut self, on: bool) {
        self.record = on;
    }

    /// With recording on, also keep what the controllers proposed on every frame, before the physics
    /// corrected or simulated it, from the next reset on: the bout then carries `target_positions` and
    /// `target_rotations`. In physics `dynamic` these are the targets the bodies tracked, and a training
    /// pair of a simulated history and the motion its controller meant next (`ringside train policy`).
    pub fn set_recording_targets(&mut self, on: bool) {
        self.record_targets = on;
    }

    /// The fighters' current (corrected) state, after a reset.
    pub fn fighters(&self) -> Option<&[Fighter; 2]> {
        self.fighters.as_ref()
    }

    /// Length of an external fighter's action: one body action (body, held for the step's frames),
    /// `frames_per_step` agent features (pose), one latent of the code size (latent, residual), or
    /// `frames_per_step` control signals of 27 numbers (sparse).
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Length of one fighter's observation: [`OBS_DIM`], and [`BODY_STATE_DIM`] more in physics `dynamic` (the
    /// simulated body's block, [`crate::body_observation`]).
    pub fn obs_dim(&self) -> usize {
        obs_dim(&self.config)
    }

    /// Changes the external fighters' assist ([`EnvConfig::agent_assist`]: body weights, 0 to 10; physics
    /// `dynamic` only) from the next frame on, and for the bouts after: a curriculum anneals it while an
    /// agent trains.
    pub fn set_assist(&mut self, assist: f64) -> Result<(), EnvError> {
        self.config.check_agent_assist(assist).map_err(EnvError::Config)?;
        self.config.agent_assist = Some(assist);
        if let Some(physics) = self.physics.as_mut() {
            give_agent_assist(physics, &self.config);
        }
        Ok(())
    }

    /// Starts a bout. The same seed gives the same bout, bit for bit: every random choice comes from one
    /// generator seeded here.
    pub fn reset(&mut self, seed: u64) -> Result<([Vec<f32>; 2], StepInfo), EnvError> {
        self.start(seed)?;
        Ok((self.observations(), StepInfo::default()))
    }

    /// [`Env::reset`] without building the observations (see [`Env::write_observations`]).
    pub(crate) fn start(&mut self, seed: u64) -> Result<(), EnvError> {
        self.rng = Pcg64Mcg::seed_from_u64(seed);
        self.seed = seed;
        let n = STANDING_FRAMES_30FPS.min(self.assets.capture.len());
        let k: [usize; 2] = [self.rng.random_range(0..n), self.rng.random_range(0..n)];
        let d = self.config.start_distance_m;
        let jitter = self.rng.random_range(-0.1..0.1);
        let at = [DVec3::new(jitter, 0.0, -d / 2.0), DVec3::new(-jitter, 0.0, d / 2.0)];
        let kinds = self.config.controllers;
        let mut scripted: [Option<ScriptedFighter>; 2] = [None, None];
        if let Some(lib) = &self.library {
            // One stance for both (the library's punches leave the root frame to one side: fighters of
            // opposite stances would stand turned away from each other); against a capture, the capture's
            // (red plays it as captured, blue mirrored).
            let stance = match kinds {
                [ControllerKind::Scripted, ControllerKind::Scripted] => lib.stances[self.rng.random_range(0..2usize)],
                [ControllerKind::Scripted, _] => lib.stances[1],
                _ => lib.stances[0],
            };
            for i in 0..2 {
                if kinds[i] == ControllerKind::Scripted {
                    let style = Style::sample(&mut self.rng);
                    let seed: u64 = self.rng.random();
                    scripted[i] = Some(ScriptedFighter::new(lib.clone(), i, style, stance, at[i], at[1 - i], seed));
                }
            }
        }
        let [s0, s1] = scripted;
        // A predicted fighter starts from 4 frames of the capture (its history's seed): k ≥ 3.
        let predicted = self.roles.map(|r| r != Role::None);
        let k = [0, 1].map(|i| if predicted[i] { k[i].max(3) } else { k[i] });
        let mut red = match s0 {
            Some(s) => Fighter::scripted(s),
            None => starting_fighter(kinds[0], &self.assets, false, k[0], at[0], 0.0),
        };
        let mut blue = match s1 {
            Some(s) => Fighter::scripted(s),
            None => starting_fighter(kinds[1], &self.assets, true, k[1], at[1], std::f64::consts::PI),
        };
        red.rigid = self.config.rigid_bodies;
        blue.rigid = self.config.rigid_bodies;
        red.follow_turn = self.config.physics.mode == Mode::Dynamic;
        blue.follow_turn = self.config.physics.mode == Mode::Dynamic;
        let blend = |i: usize| (predicted[i] && self.config.blend_policy_chunks).then(ChunkBlend::default);
        red.chunk_blend = blend(0);
        blue.chunk_blend = blend(1);
        let models = [Arc::new(BodyModel::from_pose(red.pose())), Arc::new(BodyModel::from_pose(blue.pose()))];
        let mut physics = Physics::new(models[0].clone(), models[1].clone(), self.config.physics)?;
        give_agent_assist(&mut physics, &self.config);
        let viewed = [0, 1].map(|i| predicted[i] && self.viewed_feedback());
        physics.set_contact_free_twin(viewed.contains(&true));
        if matches!(self.config.physics.mode, Mode::Resolve | Mode::Dynamic) {
            // The starting frame goes through the correction (or the simulation) too (close starts
            // overlap): every frame of a bout, the first included, is a corrected one.
            let proposed = [*red.pose(), *blue.pose()];
            let mut poses = proposed;
            physics.step(&mut poses, 1.0 / FPS)?;
            let contact = contact_displacements(&physics, &poses);
            for (f, i) in [&mut red, &mut blue].into_iter().zip(0..2) {
                let root = *f.root();
                f.commit(&proposed[i], root, poses[i]);
                f.previous = poses[i];
                if let (true, Some((d, targets))) = (viewed[i], contact) {
                    // The history starts from the first target, so a start in contact is shown too.
                    f.view = Some(ControllerView { state: AgentState { root, pose: proposed[i] }, previous: proposed[i], displacement: ContactDisplacement::NONE });
                    f.commit_view(&proposed[i], root, &targets[i], d[i]);
                    let v = f.view.as_mut().expect("just set");
                    v.previous = v.state.pose;
                }
            }
        }
        self.brain = if predicted.contains(&true) {
            let seeds = [0, 1].map(|i| {
                let f = if i == 0 { &red } else { &blue };
                match kinds[i] {
                    ControllerKind::Scripted => vec![*f.pose(); 4],
                    _ => {
                        let mut s = seed_frames(&self.assets, i == 1, k[i], at[i], if i == 0 { 0.0 } else { std::f64::consts::PI });
                        // The history ends with the fighter's (corrected) starting frame.
                        *s.last_mut().expect("4 seed frames") = *f.controller_pose();
                        s
                    }
                }
            });
            Some(Brain::start(self.models.clone(), self.roles, [&seeds[0], &seeds[1]]).map_err(EnvError::Assets)?)
        } else {
            None
        };
        self.body = [0, 1].map(|i| {
            let f = if i == 0 { &red } else { &blue };
            (kinds[i] == ControllerKind::External && self.config.action_mode == ActionMode::Body).then(|| BodyController::new(&f.state))
        });
        self.physics = Some(physics);
        self.centre = (red.root().position + blue.root().position) * 0.5;
        self.frame = 0;
        self.ended = false;
        self.down_frames = [0; 2];
        self.out_frames = [0; 2];
        self.last_contact = [StepContact::default(); 2];
        self.recorded.clear();
        self.recorded_targets = (self.record && self.record_targets).then(Vec::new);
        self.proposed = None;
        self.annotations = Annotations::default();
        self.stored = None;
        if self.record {
            self.recorded.push([*red.pose(), *blue.pose()]);
            if let Some(t) = &mut self.recorded_targets {
                t.push([*red.pose(), *blue.pose()]);
            }
            if self.config.physics.mode != Mode::Off {
                self.stored = Some(StoredDetector::new(&[*red.pose(), *blue.pose()], FPS, self.config.physics.mode == Mode::Dynamic)?);
            }
        }
        self.fighters = Some([red, blue]);
        Ok(())
    }

    fn observations(&self) -> [Vec<f32>; 2] {
        let dim = self.obs_dim();
        let mut both = vec![0f32; 2 * dim];
        self.write_observations(&mut both);
        let blue = both.split_off(dim);
        [both, blue]
    }

    /// Writes both fighters' observations into `out`, red's then blue's (length `2 · obs_dim()`):
    /// normalised and clipped unless the config says raw.
    pub(crate) fn write_observations(&self, out: &mut [f32]) {
        self.write_raw_observations(out);
        if self.config.normalize_observations {
            let stats = if self.config.physics.mode == Mode::Dynamic { dynamic_observation_stats() } else { observation_stats() };
            for o in out.chunks_mut(self.obs_dim()) {
                stats.normalize(o);
            }
        }
    }

    /// Both fighters' raw observations (metres, m/s, counts: [`crate::observation`]'s table), whatever the
    /// config's normalisation.
    pub fn raw_observations(&self) -> Option<[Vec<f32>; 2]> {
        self.fighters.as_ref()?;
        let dim = self.obs_dim();
        let mut both = vec![0f32; 2 * dim];
        self.write_raw_observations(&mut both);
        let blue = both.split_off(dim);
        Some([both, blue])
    }

    fn write_raw_observations(&self, out: &mut [f32]) {
        let f = self.fighters.as_ref().expect("reset before observing");
        let t = self.frame as f64 / self.config.max_frames as f64;
        let half = self.config.physics.ring.half_side_m;
        let world = self.physics.as_ref().and_then(|p| p.dynamic_world());
        for (i, o) in out.chunks_mut(self.obs_dim()).enumerate() {
            write_observation(&mut o[..OBS_DIM], &f[i], &f[1 - i], self.centre, &self.last_contact[i], half, t, FPS);
            if let Some(w) = world {
                write_body_observation(&mut o[OBS_DIM..], w, i, &root_frame(f[i].pose()).rotation, 1.0 / FPS);
            }
        }
    }

    /// Checks an external fighter's action for length, finiteness and magnitude ([`MAX_ACTION_MAGNITUDE`]).
    fn check_action(&self, fighter: usize, action: &[f32]) -> Result<(), EnvError> {
        let name = FIGHTER_NAMES[fighter];
        if action.len() != self.action_dim() {
            return Err(EnvError::Action { fighter: name, reason: format!("expected {} numbers, got {}", self.action_dim(), action.len()) });
        }
        if let Some(i) = action.iter().position(|x| !x.is_finite()) {
            return Err(EnvError::Action { fighter: name, reason: format!("element {i} is {}", action[i]) });
        }
        if let Some(i) = action.iter().position(|x| x.abs() > MAX_ACTION_MAGNITUDE) {
            return Err(EnvError::Action {
                fighter: name,
                reason: format!("element {i} is {:e}, beyond the accepted ±{MAX_ACTION_MAGNITUDE}", action[i]),
            });
        }
        Ok(())
    }

    /// De-normalised agent feature of frame `k` of a (checked, scaled) pose action.
    fn action_feature(&self, action: &[f32], k: usize) -> AgentFeature {
        let mut f = [0f32; AGENT_DIM];
        f.copy_from_slice(&action[k * AGENT_DIM..(k + 1) * AGENT_DIM]);
        self.assets.action_stats.denormalize(&mut f);
        f
    }

    /// Advances `frames_per_step` frames. `actions[i]` is required for an external fighter and ignored
    /// otherwise.
    pub fn step(&mut self, actions: [Option<&[f32]>; 2]) -> Result<Step, EnvError> {
        self.begin_step(actions)?;
        for k in 0..self.config.frames_per_step {
            if self.prepare_frame(k)? {
                self.brain.as_mut().expect("a round needs a brain").predict().map_err(EnvError::Assets)?;
            }
            if self.run_frame(k)? {
                break;
            }
        }
        Ok(self.end_step())
    }

    /// Checks a step's actions, clips them to [-1, 1], scales them into their mode's units and starts
    /// gathering the step's results.
    pub(crate) fn begin_step(&mut self, actions: [Option<&[f32]>; 2]) -> Result<(), EnvError> {
        if self.fighters.is_none() {
            return Err(EnvError::NotReset);
        }
        if self.ended {
            return Err(EnvError::Ended);
        }
        let scale = self.config.action_mode.scale();
        for i in 0..2 {
            if self.config.controllers[i] == ControllerKind::External {
                let a = actions[i].ok_or_else(|| EnvError::Action { fighter: FIGHTER_NAMES[i], reason: "an external fighter needs an action".into() })?;
                self.check_action(i, a)?;
                self.actions[i].clear();
                self.actions[i].extend(a.iter().map(|x| x.clamp(-1.0, 1.0) * scale));
            }
        }
        self.acc = StepAcc::default();
        Ok(())
    }

    /// Hands frame `k`'s actions to the policy state; true when a round starts and the predictions of
    /// [`Env::brain_mut`]'s queries are needed before [`Env::run_frame`].
    pub(crate) fn prepare_frame(&mut self, k: usize) -> Result<bool, EnvError> {
        let Some(b) = &mut self.brain else { return Ok(false) };
        let round = b.at_round_start();
        if round {
            b.begin_round(&mut self.rng);
        }
        for i in 0..2 {
            if self.config.controllers[i] != ControllerKind::External {
                continue;
            }
            let a = &self.actions[i];
            let err = |reason: String| EnvError::Action { fighter: FIGHTER_NAMES[i], reason };
            match self.roles[i] {
                Role::Latent | Role::Residual if round => b.set_latent_action(i, a).map_err(err)?,
                Role::Sparse => b.push_signal(i, &a[k * SPARSE_DIM..(k + 1) * SPARSE_DIM]).map_err(err)?,
                _ => {}
            }
        }
        Ok(round)
    }

    /// Runs frame `k` of the step (its predictions made); true when the step ends here (termination or
    /// truncation).
    pub(crate) fn run_frame(&mut self, k: usize) -> Result<bool, EnvError> {
        let mut features: [Option<AgentFeature>; 2] = match &self.brain {
            Some(b) => b.features().map_err(EnvError::Assets)?,
            None => [None, None],
        };
        let pose_mode = self.config.action_mode == ActionMode::Pose;
        for (i, f) in features.iter_mut().enumerate() {
            if self.config.controllers[i] == ControllerKind::External && self.roles[i] == Role::None && pose_mode {
                *f = Some(self.action_feature(&self.actions[i], k));
            }
        }
        let w = self.config.rewards;
        let StepAcc { info, contact, terms, terminated } = &mut self.acc;
        let fighters = self.fighters.as_mut().expect("checked by begin_step");
        // Each proposes on the other's corrected state of the previous frame (and its cues, read before
        // either proposes).
        let [f0, f1] = &mut *fighters;
        let cues = [f0.as_opponent().cues, f1.as_opponent().cues];
        let chunk_start = self.brain.as_ref().is_some_and(|b| b.at_round_start());
        let (p0, r0) = match &self.body[0] {
            Some(b) => b.propose(&f0.skeleton, &f0.state, &self.actions[0], FPS),
            None => f0.propose(features[0].as_ref(), chunk_start, Opponent { pose: f1.pose(), cues: cues[1] }, FPS),
        };
        let (p1, r1) = match &self.body[1] {
            Some(b) => b.propose(&f1.skeleton, &f1.state, &self.actions[1], FPS),
            None => f1.propose(features[1].as_ref(), chunk_start, Opponent { pose: f0.pose(), cues: cues[0] }, FPS),
        };
        let mut poses = [p0, p1];
        self.proposed = Some(poses);
        let physics = self.physics.as_mut().expect("set at reset");
        physics.step(&mut poses, 1.0 / FPS)?;
        let displaced = contact_displacements(physics, &poses);
        let report = physics.report();
        if self.record {
            self.annotations.push(self.frame + 1, report);
        }
        info.penetrating_pairs_before += report.penetration_before.count;
        info.penetrating_pairs_after += report.penetration_after.count;
        info.max_depth_before_m = info.max_depth_before_m.max(report.penetration_before.max_depth_m);
        info.max_depth_after_m = info.max_depth_after_m.max(report.penetration_after.max_depth_m);
        let corrected = report.max_joint_displacement_m > 0.0;
        for h in &report.hits {
            let (a, d) = (h.attacker, h.defender());
            info.hits[a] += 1;
            contact[a].hits_landed += 1.0;
            contact[d].hits_received += 1.0;
            contact[a].impulse_landed_ns += h.impulse_ns as f32;
            contact[d].impulse_received_ns += h.impulse_ns as f32;
            let scored = w.scored_impulse_ns(h.impulse_ns);
            terms[a].hit_landed += w.hit_landed * scored;
            terms[d].hit_received -= w.hit_received * scored;
        }
        for b in &report.blocks {
            let defender = b.defender();
            info.blocks[defender] += 1;
            contact[defender].blocks += 1.0;
        }
        for (i, c) in contact.iter_mut().enumerate() {
            c.penetrating_pairs = report.penetration_before.count as f32;
            c.max_depth_m = c.max_depth_m.max(report.penetration_before.max_depth_m as f32);
            c.corrected |= corrected;
            terms[i].penetration -= w.penetration * report.penetration_before.max_depth_m;
            if report.ring_proposed.violation[i] {
                terms[i].out_of_ring -= w.out_of_ring;
                self.out_frames[i] += 1;
            } else {
                self.out_frames[i] = 0;
            }
        }
        if let Some((d, targets)) = displaced {
            fighters[0].commit_view(&p0, r0, &targets[0], d[0]);
            fighters[1].commit_view(&p1, r1, &targets[1], d[1]);
        }
        fighters[0].commit(&p0, r0, poses[0]);
        fighters[1].commit(&p1, r1, poses[1]);
        fighters[0].contacts(&poses[1], &report.hits, &report.blocks);
        fighters[1].contacts(&poses[0], &report.hits, &report.blocks);
        if let Some(b) = &mut self.brain {
            b.observe([fighters[0].controller_pose(), fighters[1].controller_pose()], [fighters[0].controller_root(), fighters[1].controller_root()]);
        }
        let facing_away = metrics::root_orient_flag(fighters[0].pose(), fighters[1].pose());
        for i in 0..2 {
            if facing_away {
                terms[i].facing_away -= w.facing_away;
            }
            shaping_terms(&w, &fighters[i], &fighters[1 - i], FPS, &mut terms[i]);
            // Down: the head low, in every mode; in physics dynamic also fallen as the simulation defines
            // it (down where its target is not: a body knocked off its target's feet). A body-mode agent's
            // targets follow its own state down, so the head rule is the one that sees it on the floor.
            let head_low = fighters[i].pose().positions[HEAD].y < self.config.knockdown_head_height_m;
            let down = head_low || physics.dynamic_world().is_some_and(|w| w.frame().fallen[i]);
            self.down_frames[i] = if down { self.down_frames[i] + 1 } else { 0 };
        }
        self.frame += 1;
        if self.record {
            let stored = [*fighters[0].pose(), *fighters[1].pose()];
            if let Some(d) = &mut self.stored {
                d.push(&stored)?;
            }
            self.recorded.push(stored);
            if let Some(t) = &mut self.recorded_targets {
                t.push([p0, p1]);
            }
        }
        let down = self.down_frames.map(|d| d >= self.config.knockdown_frames);
        let out = self.out_frames.map(|o| o >= self.config.out_of_ring_frames);
        if down.contains(&true) {
            info.termination = "knockdown";
            *terminated = true;
            for i in 0..2 {
                if down[i] {
                    terms[i].knockdown -= w.knockdown;
                    terms[1 - i].knockdown += w.knockdown;
                }
            }
        } else if out.contains(&true) {
            info.termination = "out_of_ring";
            *terminated = true;
            for i in 0..2 {
                if out[i] {
                    terms[i].ring_out -= w.ring_out;
                }
            }
        }
        Ok(*terminated || self.frame >= self.config.max_frames)
    }

    /// The step's observations, rewards and flags.
    pub(crate) fn end_step(&mut self) -> Step {
        let o = self.finish_step();
        Step { obs: self.observations(), reward: o.reward, terminated: o.terminated, truncated: o.truncated, info: o.info }
    }

    /// The step's rewards and flags; its observations are then [`Env::write_observations`]'s.
    pub(crate) fn finish_step(&mut self) -> StepOutcome {
        let StepAcc { mut info, contact, terms, terminated } = std::mem::take(&mut self.acc);
        let truncated = !terminated && self.frame >= self.config.max_frames;
        self.ended = terminated || truncated;
        self.last_contact = contact;
        info.frame = self.frame;
        info.terms = terms;
        StepOutcome { reward: [terms[0].total(), terms[1].total()], terminated, truncated, info }
    }

    /// The per-bout policy state (for a vector env that batches the predictions of many bouts).
    pub(crate) fn brain_mut(&mut self) -> Option<&mut Brain> {
        self.brain.as_mut()
    }

    /// The frames recorded since the last reset (with recording on), with their physics annotations.
    pub fn bout(&self) -> Bout {
        let clips = [0, 1].map(|i| Clip::new(FPS, self.recorded.iter().map(|p| p[i]).collect()));
        let [red, blue] = clips;
        let mut bout = Bout::single(red);
        bout.fighters.push(blue);
        bout.fighter_names = FIGHTER_NAMES.iter().map(|s| s.to_string()).collect();
        // With physics off nothing was measured: the file carries no physics arrays (all-zero ones would read
        // as "no contact"), and says so.
        let computed = self.config.physics.mode != Mode::Off;
        if computed {
            let mut annotations = self.annotations.clone();
            if let Some(p) = &self.physics {
                // Hits of the last frames, whose contact windows the bout's end cut short.
                annotations.push_impacts(&p.pending_impacts());
            }
            let (floats, ints) = annotations.into_arrays();
            bout.arrays = floats;
            bout.int_arrays = ints;
            if let Some(d) = &self.stored {
                bout.arrays.extend(d.arrays());
            }
        }
        if let Some(t) = &self.recorded_targets {
            let targets = [0, 1].map(|i| Clip::new(FPS, t.iter().map(|p| p[i]).collect()));
            bout.set_targets(&targets).expect("a reset that keeps targets keeps one with every recorded frame");
        }
        bout.metadata = serde_json::json!({
            "seed": self.seed,
            "controllers": [self.config.controllers[0].name(), self.config.controllers[1].name()],
            "physics_mode": self.config.physics.mode.name(),
            "physics_computed": computed,
            "frames_per_step": self.config.frames_per_step,
            "ringside_version": env!("CARGO_PKG_VERSION"),
            "annotations_first_frame": 1,
        });
        if self.brain.is_some() {
            let n = ringside_policy::numerics::pin();
            bout.metadata["numerics"] = serde_json::json!({ "mode": n.mode, "reference": n.reference });
        }
        bout
    }

    /// The policy histories (fed with the corrected poses), when a fighter is policy-driven.
    pub fn brain(&self) -> Option<&Brain> {
        self.brain.as_ref()
    }

    /// The last frame's poses as the controllers proposed them, before the physics corrected (or, in
    /// `dynamic`, simulated) them: a policy fighter's prediction, a scripted boxer's intention.
    pub fn proposed(&self) -> Option<&[Pose; 2]> {
        self.proposed.as_ref()
    }

    /// The bout's physics (after a reset), to look into or ablate it: for instance
    /// [`ringside_physics::dynamic::DynamicWorld::set_fighters_collide`].
    pub fn physics_mut(&mut self) -> Option<&mut Physics> {
        self.physics.as_mut()
    }

    /// The two fighters' body models (after a reset).
    pub fn models(&self) -> Option<&[Arc<BodyModel>; 2]> {
        self.physics.as_ref().map(|p| p.models())
    }

    /// An RGB picture of the current frame (see [`crate::render`]).
    pub fn render(&self, width: usize, height: usize) -> Option<crate::render::Image> {
        let f = self.fighters.as_ref()?;
        let p = self.physics.as_ref()?;
        let m = p.models();
        Some(crate::render::render([&m[0], &m[1]], [f[0].pose(), f[1].pose()], width, height))
    }

    /// Writes the recorded bout (poses and physics annotations) to `path` as a bout `.npz`.
    pub fn save_bout(&self, path: &Path) -> Result<(), EnvError> {
        if !self.record {
            return Err(EnvError::NotRecording);
        }
        Ok(self.bout().write(path)?)
    }
}
