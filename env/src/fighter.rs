//! One fighter of a bout: its controller and the state the next frame is built from.
//!
//! The state is always the **corrected** pose of the last frame (after physics), so a controller reacts to
//! what physically happened: an external fighter's next pose action is reconstructed from it, and a replayed
//! capture is shifted by the correction's accumulated horizontal displacement so it does not walk back into
//! the opponent, and a scripted boxer moves its body's root by the correction and builds its next frame on
//! the corrected pose (and plays a hit reaction when the physics reports a hit on it).

use std::sync::Arc;

use glam::DVec3;
use ringside_motion::features::AgentFeature;
use ringside_motion::reconstruct::{reconstruct_frame, AgentState, ReconstructOptions};
use ringside_motion::rigid::{lift_above_floor, project_onto_skeleton};
use ringside_motion::root::{root_frame, RootFrame};
use ringside_motion::skeleton::HIPS;
use ringside_motion::{Clip, Pose, Skeleton};

use ringside_physics::carry::ArmCarry;
use ringside_physics::{Block, Hit};

use crate::chunk_blend::ChunkBlend;
use crate::config::ControllerKind;
use crate::contact_view::ContactDisplacement;
use crate::sparring::{Cues, ScriptedFighter};
use crate::start::{Assets, Placement, STANDING_FRAMES_30FPS};

/// What drives the fighter.
#[derive(Clone, Debug)]
pub enum Controller {
    /// Pose actions from the caller, reconstructed as spec §2.8.
    External,
    /// A clip replayed from `next`, looping over its first `frames`, placed by `placement`, then moved by
    /// `shift` (the corrections of the root so far) and by the carried corrections of its arms (a capture
    /// does not react to them, so without the carry each frame's arm would snap back into the opponent).
    Replay {
        /// The clip replayed.
        clip: Arc<Clip>,
        /// Frames of the clip in the loop.
        frames: usize,
        /// The clip frame shown next.
        next: usize,
        /// Where the clip is placed in the ring.
        placement: Placement,
        /// The root corrections so far, metres.
        shift: DVec3,
        /// The arm corrections carried from frame to frame.
        arms: ArmCarry,
    },
    /// The scripted boxer (its own seeded generator and state machine).
    Scripted(Box<ScriptedFighter>),
}

/// What a fighter's controller may see of the other fighter when it proposes: its corrected pose of the
/// previous frame and, when it is a scripted boxer, its [`Cues`] (mode, punch onset).
#[derive(Clone, Copy, Debug)]
pub struct Opponent<'a> {
    /// The opponent's pose on the previous frame.
    pub pose: &'a Pose,
    /// What the scripted opponent is doing, when it is one.
    pub cues: Option<Cues>,
}

/// One fighter of the env: its controller and its current state.
#[derive(Clone, Debug)]
pub struct Fighter {
    /// Who proposes its frames.
    pub kind: ControllerKind,
    /// The controller itself and its state.
    pub controller: Controller,
    /// Bone offsets for reconstruction, measured at reset.
    pub skeleton: Skeleton,
    /// The corrected last frame and its integrated root.
    pub state: AgentState,
    /// The corrected frame before it (for velocities).
    pub previous: Pose,
    /// Reconstructed poses are projected onto `skeleton` (see `EnvConfig::rigid_bodies`).
    pub rigid: bool,
    /// The root turns with the corrected pose's heading as well as moving with its hips (physics
    /// `dynamic`, whose simulated body can lag its target's turn; a correction never turns a body).
    pub follow_turn: bool,
    /// The policy's chunks are entered smoothly (a predicted fighter, see `EnvConfig::blend_policy_chunks`).
    pub chunk_blend: Option<ChunkBlend>,
    /// A predicted fighter whose controller does not go on from its simulated body
    /// (`PolicyFeedback::Contact`): what it goes on from instead.
    pub view: Option<ControllerView>,
}

/// What a predicted fighter's controller goes on from under `PolicyFeedback::Contact`
/// ([`crate::contact_view`]): its targets moved by what the contacts did.
#[derive(Clone, Debug)]
pub struct ControllerView {
    /// The last frame shown to the controller and its integrated root.
    pub state: AgentState,
    /// The frame shown before it (for velocities).
    pub previous: Pose,
    /// The body's displacement by contact on the last frame, against its contact-free twin.
    pub displacement: ContactDisplacement,
}

impl Fighter {
    /// A fighter standing at `pose` (already placed); a replay continues the clip from `next`. A scripted
    /// fighter is made by [`Fighter::scripted`].
    pub fn new(kind: ControllerKind, pose: Pose, replay: Option<(Arc<Clip>, usize, Placement)>) -> Fighter {
        debug_assert!(kind != ControllerKind::Scripted, "a scripted fighter is made by Fighter::scripted");
        let controller = match (kind, replay) {
            (ControllerKind::Replay, Some((clip, next, placement))) => {
                let frames = STANDING_FRAMES_30FPS.min(clip.len());
                Controller::Replay { clip, frames, next, placement, shift: DVec3::ZERO, arms: ArmCarry::default() }
            }
            _ => Controller::External,
        };
        Fighter {
            kind,
            controller,
            skeleton: Skeleton::measure(&pose),
            state: AgentState { root: root_frame(&pose), pose },
            previous: pose,
            rigid: true,
            follow_turn: false,
            chunk_blend: None,
            view: None,
        }
    }

    /// A scripted boxer standing at its first frame (the boxer is built at its start position, facing the
    /// opponent: see `Env::reset`).
    pub fn scripted(scripted: ScriptedFighter) -> Fighter {
        let pose = *scripted.pose();
        Fighter {
            kind: ControllerKind::Scripted,
            controller: Controller::Scripted(Box::new(scripted)),
            skeleton: Skeleton::measure(&pose),
            state: AgentState { root: root_frame(&pose), pose },
            previous: pose,
            rigid: true,
            follow_turn: false,
            chunk_blend: None,
            view: None,
        }
    }

    /// This fighter as its opponent's controller sees it.
    pub fn as_opponent(&self) -> Opponent<'_> {
        let cues = match &self.controller {
            Controller::Scripted(s) => Some(s.cues()),
            _ => None,
        };
        Opponent { pose: &self.state.pose, cues }
    }

    /// The scripted boxer, when this fighter is one.
    pub fn scripted_boxer(&self) -> Option<&ScriptedFighter> {
        match &self.controller {
            Controller::Scripted(s) => Some(s),
            _ => None,
        }
    }

    /// The current root frame.
    pub fn root(&self) -> &RootFrame {
        &self.state.root
    }

    /// The current global pose.
    pub fn pose(&self) -> &Pose {
        &self.state.pose
    }

    /// The proposed next frame and its root: from a de-normalised agent feature (external: the integrated
    /// root of §2.8), the clip (replay: the pose's own root frame) or the scripted boxer (reacting to
    /// `opponent`; the pose's own root frame). Without a feature an external fighter holds its pose.
    /// `chunk_start`: the feature is the first frame of a new policy prediction.
    pub fn propose(&mut self, feature: Option<&AgentFeature>, chunk_start: bool, opponent: Opponent<'_>, fps: f64) -> (Pose, RootFrame) {
        match (&mut self.controller, feature) {
            (Controller::Scripted(s), _) => {
                let pose = s.propose(opponent.pose, opponent.cues);
                (pose, root_frame(&pose))
            }
            (Controller::External, Some(f)) => {
                let (state, previous) = self.view.as_ref().map_or((&self.state, &self.previous), |v| (&v.state, &v.previous));
                let (mut next, _) = reconstruct_frame(ReconstructOptions::default(), &self.skeleton, fps, state, f);
                if let Some(b) = &mut self.chunk_blend {
                    if chunk_start {
                        b.begin(previous, &state.pose, &next.pose);
                    }
                    let raw_hips = next.pose.positions[HIPS];
                    next.pose = b.apply(&next.pose);
                    // The integrated root follows the hips, as it does a correction's move.
                    let d = next.pose.positions[HIPS] - raw_hips;
                    next.root.position += DVec3::new(d.x, 0.0, d.z);
                }
                if self.rigid {
                    next.pose = project_onto_skeleton(&self.skeleton, &next.pose);
                    lift_above_floor(&mut next.pose);
                }
                (next.pose, next.root)
            }
            (Controller::External, None) => (self.state.pose, self.state.root),
            (Controller::Replay { clip, frames, next, placement, shift, arms }, _) => {
                let (frame, blended) = looped_frame(clip, *frames, *next);
                let mut pose = placement.apply(&frame).translated(*shift);
                // The clip's own frames are rigid already; a crossfade of two of them is not quite.
                if self.rigid && blended {
                    pose = project_onto_skeleton(&self.skeleton, &pose);
                    lift_above_floor(&mut pose);
                }
                arms.apply(&self.skeleton, &mut pose);
                *next += 1;
                (pose, root_frame(&pose))
            }
        }
    }

    /// The pose the fighter's controller goes on from and its history shows: its view where it has one
    /// ([`Fighter::view`]), else its corrected (or simulated) pose.
    pub fn controller_pose(&self) -> &Pose {
        self.view.as_ref().map_or(&self.state.pose, |v| &v.state.pose)
    }

    /// The root that goes with [`Fighter::controller_pose`].
    pub fn controller_root(&self) -> &RootFrame {
        self.view.as_ref().map_or(&self.state.root, |v| &v.state.root)
    }

    /// `root` moved as the correction (or simulation) moved the proposed pose into `corrected`: by the
    /// hips' horizontal displacement, and turned with the heading in physics `dynamic`.
    fn moved_root(&self, proposed: &Pose, mut root: RootFrame, corrected: &Pose) -> RootFrame {
        let d = corrected.positions[HIPS] - proposed.positions[HIPS];
        root.position += DVec3::new(d.x, 0.0, d.z);
        if self.follow_turn {
            let turn = root_frame(corrected).yaw() - root_frame(proposed).yaw();
            let turn = (turn + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
            root.rotation = glam::DMat3::from_rotation_y(turn) * root.rotation;
        }
        root
    }

    /// A fighter with a view ([`Fighter::view`]): its controller goes on from `target` (what its body
    /// tracked) moved by what `displacement` adds to the last frame's, its root moved from `root` as
    /// [`Fighter::commit`] moves it. Without a view, nothing.
    pub fn commit_view(&mut self, proposed: &Pose, root: RootFrame, target: &Pose, displacement: ContactDisplacement) {
        let Some(v) = &self.view else { return };
        let mut pose = displacement.applied_since(&v.displacement, target);
        if self.rigid {
            pose = project_onto_skeleton(&self.skeleton, &pose);
            lift_above_floor(&mut pose);
        }
        let root = self.moved_root(proposed, root, &pose);
        let previous = v.state.pose;
        self.view = Some(ControllerView { state: AgentState { root, pose }, previous, displacement });
    }

    /// Takes the corrected frame as the new state: the root moves with the correction's horizontal
    /// displacement of the hips, and a replay keeps that displacement for the rest of the clip.
    pub fn commit(&mut self, proposed: &Pose, root: RootFrame, corrected: Pose) {
        let d = corrected.positions[HIPS] - proposed.positions[HIPS];
        let delta = DVec3::new(d.x, 0.0, d.z);
        let root = self.moved_root(proposed, root, &corrected);
        match &mut self.controller {
            Controller::Replay { shift, arms, .. } => {
                *shift += delta;
                arms.absorb(proposed, &corrected);
            }
            Controller::Scripted(s) => s.correct(proposed, &corrected),
            Controller::External => {}
        }
        self.previous = self.state.pose;
        self.state = AgentState { root, pose: corrected };
    }

    /// The frame's hits and blocks (after [`Fighter::commit`] of both fighters; `opponent` is the
    /// opponent's corrected pose): a scripted boxer learns the fate of its punch and reacts to hits.
    pub fn contacts(&mut self, opponent: &Pose, hits: &[Hit], blocks: &[Block]) {
        if let Controller::Scripted(s) = &mut self.controller {
            s.contacts(opponent, hits, blocks);
        }
    }
}

pub use ringside_motion::looping::{looped_frame, LOOP_SEAM_FRAMES};

/// The starting frame of a fighter from the assets: frame `k` of the capture (red) or of its mirror (blue),
/// placed at `at` facing `yaw`; a replay continues from frame k + 1.
pub fn starting_fighter(kind: ControllerKind, assets: &Assets, mirror: bool, k: usize, at: DVec3, yaw: f64) -> Fighter {
    let clip = if mirror { &assets.mirror } else { &assets.capture };
    let placement = Placement::putting(&clip.poses[k], at, yaw);
    let pose = placement.apply(&clip.poses[k]);
    let replay = (kind == ControllerKind::Replay).then(|| (Arc::clone(clip), k + 1, placement));
    Fighter::new(kind, pose, replay)
}

/// The 4 frames k − 3 ..= k of the capture (red) or its mirror (blue), placed as [`starting_fighter`] places
/// frame k: a policy history's seed.
pub fn seed_frames(assets: &Assets, mirror: bool, k: usize, at: DVec3, yaw: f64) -> Vec<Pose> {
    let clip = if mirror { &assets.mirror } else { &assets.capture };
    let k = k.max(3);
    let placement = Placement::putting(&clip.poses[k], at, yaw);
    clip.poses[k - 3..=k].iter().map(|p| placement.apply(p)).collect()
}
