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
use ringside_motion::features::{AgentFeature, AGENT_DIM};
use ringside_motion::formats::bout::Bout;
use ringside_motion::metrics;
use ringside_motion::skeleton::HEAD;
use ringside_motion::{Clip, Pose};
use ringside_physics::annotations::Annotations;
use ringside_physics::{BodyModel, Physics};
use serde::Serialize;

use crate::brain::{default_policy, Brain, SharedPolicy};
use crate::config::{ControllerKind, EnvConfig};
use crate::fighter::{seed_frames, starting_fighter, Fighter, Opponent};
use crate::sparring::scripted::bundled_library;
use crate::sparring::{Library, ScriptedFighter, Style};
use crate::observation::{write_observation, StepContact, OBS_DIM};
use crate::start::{Assets, STANDING_FRAMES_30FPS};

/// Frames per second of every bout (the models' rate).
pub const FPS: f64 = 30.0;

/// The reward terms of one fighter over one step (their weighted sum is the reward).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RewardTerms {
    pub hit_landed: f64,
    pub hit_received: f64,
    pub penetration: f64,
    pub out_of_ring: f64,
    pub facing_away: f64,
}

impl RewardTerms {
    pub fn total(&self) -> f64 {
        self.hit_landed + self.hit_received + self.penetration + self.out_of_ring + self.facing_away
    }
}

/// What one step reports besides observations and rewards.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct StepInfo {
    pub frame: usize,
    pub terms: [RewardTerms; 2],
    pub hits: [usize; 2],
    pub blocks: [usize; 2],
    /// Penetrating capsule pairs of the proposed poses (before correction) and of the corrected ones.
    pub penetrating_pairs_before: usize,
    pub penetrating_pairs_after: usize,
    pub max_depth_before_m: f64,
    pub max_depth_after_m: f64,
    /// "knockdown", "out_of_ring" or empty.
    pub termination: &'static str,
}

/// The result of one step: one observation and reward per fighter.
#[derive(Clone, Debug)]
pub struct Step {
    pub obs: [Vec<f32>; 2],
    pub reward: [f64; 2],
    pub terminated: bool,
    pub truncated: bool,
    pub info: StepInfo,
}

/// Errors a caller can cause.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("env config: {0}")]
    Config(String),
    #[error("assets: {0}")]
    Assets(String),
    #[error("action for {fighter}: {reason}")]
    Action { fighter: &'static str, reason: String },
    #[error("the episode has ended: call reset() before step()")]
    Ended,
    #[error("step() before reset()")]
    NotReset,
    #[error("physics: {0}")]
    Physics(#[from] ringside_physics::PhysicsError),
    #[error("{0}")]
    Motion(#[from] ringside_motion::MotionError),
}

pub const FIGHTER_NAMES: [&str; 2] = ["red", "blue"];

pub struct Env {
    config: EnvConfig,
    assets: Arc<Assets>,
    /// The sparring library (loaded once per process), when a fighter is scripted.
    library: Option<Arc<Library>>,
    /// The reaction policy, when a fighter is policy-driven, and its per-bout state.
    policy: Option<SharedPolicy>,
    brain: Option<Brain>,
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
    annotations: Annotations,
}

impl Env {
    pub fn new(config: EnvConfig) -> Result<Env, EnvError> {
        config.validate().map_err(EnvError::Config)?;
        let assets = Assets::bundled().map_err(EnvError::Assets)?;
        let library = if config.controllers.contains(&ControllerKind::Scripted) {
            Some(bundled_library().map_err(EnvError::Assets)?)
        } else {
            None
        };
        let policy = if config.controllers.contains(&ControllerKind::Policy) {
            Some(default_policy().map_err(EnvError::Assets)?)
        } else {
            None
        };
        Ok(Env {
            config,
            assets,
            library,
            policy,
            brain: None,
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
            annotations: Annotations::default(),
        })
    }

    pub fn config(&self) -> &EnvConfig {
        &self.config
    }

    /// Keep every frame (and its physics annotations) for [`Env::save_bout`].
    pub fn set_recording(&mut self, on: bool) {
        self.record = on;
    }

    /// The fighters' current (corrected) state, after a reset.
    pub fn fighters(&self) -> Option<&[Fighter; 2]> {
        self.fighters.as_ref()
    }

    /// Length of an external fighter's action: `frames_per_step` agent features.
    pub fn action_dim(&self) -> usize {
        self.config.frames_per_step * AGENT_DIM
    }

    /// Starts a bout. The same seed gives the same bout, bit for bit: every random choice comes from one
    /// generator seeded here.
    pub fn reset(&mut self, seed: u64) -> Result<([Vec<f32>; 2], StepInfo), EnvError> {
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
        // A policy fighter starts from 4 frames of the capture (its history's seed): k ≥ 3.
        let k = [0, 1].map(|i| if kinds[i] == ControllerKind::Policy { k[i].max(3) } else { k[i] });
        let red = match s0 {
            Some(s) => Fighter::scripted(s),
            None => starting_fighter(kinds[0], &self.assets, false, k[0], at[0], 0.0),
        };
        let blue = match s1 {
            Some(s) => Fighter::scripted(s),
            None => starting_fighter(kinds[1], &self.assets, true, k[1], at[1], std::f64::consts::PI),
        };
        self.brain = match &self.policy {
            Some(policy) => {
                let seeds = [0, 1].map(|i| {
                    let f = if i == 0 { &red } else { &blue };
                    match kinds[i] {
                        ControllerKind::Scripted => vec![*f.pose(); 4],
                        _ => seed_frames(&self.assets, i == 1, k[i], at[i], if i == 0 { 0.0 } else { std::f64::consts::PI }),
                    }
                });
                let drives = kinds.map(|c| c == ControllerKind::Policy);
                Some(Brain::start(policy.clone(), drives, [&seeds[0], &seeds[1]]).map_err(EnvError::Assets)?)
            }
            None => None,
        };
        let models = [Arc::new(BodyModel::from_pose(red.pose())), Arc::new(BodyModel::from_pose(blue.pose()))];
        self.physics = Some(Physics::new(models[0].clone(), models[1].clone(), self.config.physics)?);
        self.centre = (red.root().position + blue.root().position) * 0.5;
        self.frame = 0;
        self.ended = false;
        self.down_frames = [0; 2];
        self.out_frames = [0; 2];
        self.last_contact = [StepContact::default(); 2];
        self.recorded.clear();
        self.annotations = Annotations::default();
        if self.record {
            self.recorded.push([*red.pose(), *blue.pose()]);
        }
        self.fighters = Some([red, blue]);
        Ok((self.observations(), StepInfo::default()))
    }

    fn observations(&self) -> [Vec<f32>; 2] {
        let f = self.fighters.as_ref().expect("reset before observing");
        let t = self.frame as f64 / self.config.max_frames as f64;
        let half = self.config.physics.ring.half_side_m;
        [0, 1].map(|i| {
            let mut o = vec![0f32; OBS_DIM];
            write_observation(&mut o, &f[i], &f[1 - i], self.centre, &self.last_contact[i], half, t, FPS);
            o
        })
    }

    /// De-normalised agent feature of frame `k` of an action (checked for length and finiteness).
    fn action_feature(&self, fighter: usize, action: &[f32], k: usize) -> Result<AgentFeature, EnvError> {
        let name = FIGHTER_NAMES[fighter];
        if action.len() != self.action_dim() {
            return Err(EnvError::Action { fighter: name, reason: format!("expected {} numbers, got {}", self.action_dim(), action.len()) });
        }
        if let Some(i) = action.iter().position(|x| !x.is_finite()) {
            return Err(EnvError::Action { fighter: name, reason: format!("element {i} is {}", action[i]) });
        }
        let mut f = [0f32; AGENT_DIM];
        f.copy_from_slice(&action[k * AGENT_DIM..(k + 1) * AGENT_DIM]);
        self.assets.action_stats.denormalize(&mut f);
        Ok(f)
    }

    /// Advances `frames_per_step` frames. `actions[i]` is required for an external fighter and ignored
    /// otherwise.
    pub fn step(&mut self, actions: [Option<&[f32]>; 2]) -> Result<Step, EnvError> {
        if self.fighters.is_none() {
            return Err(EnvError::NotReset);
        }
        if self.ended {
            return Err(EnvError::Ended);
        }
        for i in 0..2 {
            if self.config.controllers[i] == ControllerKind::External && actions[i].is_none() {
                return Err(EnvError::Action { fighter: FIGHTER_NAMES[i], reason: "an external fighter needs an action".into() });
            }
        }
        let mut info = StepInfo::default();
        let mut contact = [StepContact::default(); 2];
        let mut terms = [RewardTerms::default(); 2];
        let w = self.config.rewards;
        let mut terminated = false;
        for k in 0..self.config.frames_per_step {
            let mut features: [Option<AgentFeature>; 2] = match &mut self.brain {
                Some(b) => b.features(&mut self.rng).map_err(EnvError::Assets)?,
                None => [None, None],
            };
            for (i, f) in features.iter_mut().enumerate() {
                if self.config.controllers[i] == ControllerKind::External {
                    *f = Some(self.action_feature(i, actions[i].expect("checked above"), k)?);
                }
            }
            let fighters = self.fighters.as_mut().expect("checked above");
            // Each proposes on the other's corrected state of the previous frame (and its cues, read before
            // either proposes).
            let [f0, f1] = &mut *fighters;
            let cues = [f0.as_opponent().cues, f1.as_opponent().cues];
            let (p0, r0) = f0.propose(features[0].as_ref(), Opponent { pose: f1.pose(), cues: cues[1] }, FPS);
            let (p1, r1) = f1.propose(features[1].as_ref(), Opponent { pose: f0.pose(), cues: cues[0] }, FPS);
            let mut poses = [p0, p1];
            let physics = self.physics.as_mut().expect("set at reset");
            let report = physics.step(&mut poses, 1.0 / FPS)?;
            if self.record {
                self.annotations.push(self.frame + 1, report);
            }
            info.penetrating_pairs_before += report.penetration_before.count;
            info.penetrating_pairs_after += report.penetration_after.count;
            info.max_depth_before_m = info.max_depth_before_m.max(report.penetration_before.max_depth_m);
            info.max_depth_after_m = info.max_depth_after_m.max(report.penetration_after.max_depth_m);
            let corrected = report.max_joint_displacement_m > 0.0;
            for h in &report.hits {
                let (a, d) = (h.attacker, 1 - h.attacker);
                info.hits[a] += 1;
                contact[a].hits_landed += 1.0;
                contact[d].hits_received += 1.0;
                contact[a].impulse_landed_ns += h.impulse_ns as f32;
                contact[d].impulse_received_ns += h.impulse_ns as f32;
                terms[a].hit_landed += w.hit_landed * h.impulse_ns;
                terms[d].hit_received -= w.hit_received * h.impulse_ns;
            }
            for b in &report.blocks {
                // The glove that met a guard was blocked: the guard's owner made the block.
                let defender = 1 - b.attacker;
                info.blocks[defender] += 1;
                contact[defender].blocks += 1.0;
            }
            for (i, c) in contact.iter_mut().enumerate() {
                c.penetrating_pairs = report.penetration_before.count as f32;
                c.max_depth_m = c.max_depth_m.max(report.penetration_before.max_depth_m as f32);
                c.corrected |= corrected;
                terms[i].penetration -= w.penetration * report.penetration_before.max_depth_m;
                if report.ring.violation[i] {
                    terms[i].out_of_ring -= w.out_of_ring;
                    self.out_frames[i] += 1;
                } else {
                    self.out_frames[i] = 0;
                }
            }
            fighters[0].commit(&p0, r0, poses[0]);
            fighters[1].commit(&p1, r1, poses[1]);
            fighters[0].contacts(&poses[1], &report.hits, &report.blocks);
            fighters[1].contacts(&poses[0], &report.hits, &report.blocks);
            if let Some(b) = &mut self.brain {
                b.observe([fighters[0].pose(), fighters[1].pose()]);
            }
            let facing = metrics::root_orient(&[*fighters[0].pose()], &[*fighters[1].pose()]).unwrap_or(0.0) > 0.5;
            for i in 0..2 {
                if facing {
                    terms[i].facing_away -= w.facing_away;
                }
                let head_y = fighters[i].pose().positions[HEAD].y;
                self.down_frames[i] = if head_y < self.config.knockdown_head_height_m { self.down_frames[i] + 1 } else { 0 };
            }
            self.frame += 1;
            if self.record {
                self.recorded.push([*fighters[0].pose(), *fighters[1].pose()]);
            }
            if self.down_frames.iter().any(|&d| d >= self.config.knockdown_frames) {
                info.termination = "knockdown";
                terminated = true;
            } else if self.out_frames.iter().any(|&o| o >= self.config.out_of_ring_frames) {
                info.termination = "out_of_ring";
                terminated = true;
            }
            if terminated || self.frame >= self.config.max_frames {
                break;
            }
        }
        let truncated = !terminated && self.frame >= self.config.max_frames;
        self.ended = terminated || truncated;
        self.last_contact = contact;
        info.frame = self.frame;
        info.terms = terms;
        Ok(Step { obs: self.observations(), reward: [terms[0].total(), terms[1].total()], terminated, truncated, info })
    }

    /// The frames recorded since the last reset (with recording on), with their physics annotations.
    pub fn bout(&self) -> Bout {
        let clips = [0, 1].map(|i| Clip::new(FPS, self.recorded.iter().map(|p| p[i]).collect()));
        let [red, blue] = clips;
        let mut bout = Bout::single(red);
        bout.fighters.push(blue);
        bout.fighter_names = FIGHTER_NAMES.iter().map(|s| s.to_string()).collect();
        let (floats, ints) = self.annotations.clone().into_arrays();
        bout.arrays = floats;
        bout.int_arrays = ints;
        bout.metadata = serde_json::json!({
            "seed": self.seed,
            "controllers": [self.config.controllers[0].name(), self.config.controllers[1].name()],
            "physics_mode": self.config.physics.mode.name(),
            "frames_per_step": self.config.frames_per_step,
            "ringside_version": env!("CARGO_PKG_VERSION"),
            "annotations_first_frame": 1,
        });
        bout
    }

    /// The policy histories (fed with the corrected poses), when a fighter is policy-driven.
    pub fn brain(&self) -> Option<&Brain> {
        self.brain.as_ref()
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

    pub fn save_bout(&self, path: &Path) -> Result<(), EnvError> {
        Ok(self.bout().write(path)?)
    }
}
