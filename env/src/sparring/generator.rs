//! The sparring generator: one bout of two scripted boxers, deterministic by seed, written as a bout `.npz`.

use std::collections::BTreeMap;

use anyhow::Result;
use glam::DVec3;
use ndarray::{Array2, ArrayD};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_motion::formats::bout::Bout;
use ringside_motion::skeleton::J;
use ringside_motion::{Clip, Pose};
use serde::Serialize;

use super::boxer::{Boxer, Outcome, Style, View};
use super::labels::{Action, Stance};
use super::library::Library;
use super::scripted::{contact_events, separate_pair, ContactEvent};
use super::synthesis::{
    fist_of, head_centre, FIST_RADIUS_M, FOREARM_RADIUS_M, HEAD_RADIUS_M, TORSO_RADIUS_M,
};
use super::{FPS, RING_HALF_M};
use ringside_physics::hits::{DEFAULT_COOLDOWN_S, DEFAULT_HIT_SPEED_MPS};
use ringside_physics::{BodyModel, ContactWorld, HitDetector, Segment, N_CAPSULES};
use std::sync::Arc;

/// A hit needs the fist closing on the target faster than this (m/s), like the physics crate's default.
const MIN_CLOSING_MPS: f64 = 1.5;

/// The fighters' names, by index.
pub const FIGHTER_NAMES: [&str; 2] = ["red", "blue"];

/// How punches are decided to land, be blocked or miss.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ContactModel {
    /// The physics crate: capsule bodies in the Rapier contact world and its `HitDetector` (a glove's
    /// contact onset with the head, neck or torso above 1.5 m/s closing speed is a hit; with a glove or
    /// forearm, a block).
    #[default]
    Physics,
    /// A geometric test between the fist and the target: fist sphere against head sphere, torso and glove
    /// capsules ([`contact`]).
    Geometric,
}

impl ContactModel {
    /// The model's name, as `--contacts` takes it.
    pub fn name(self) -> &'static str {
        match self {
            ContactModel::Physics => "physics",
            ContactModel::Geometric => "geometric",
        }
    }
}

/// Options of one bout.
#[derive(Clone, Debug)]
pub struct BoutOptions {
    /// Length of the bout, seconds.
    pub seconds: f64,
    /// Seed of the bout's random draws.
    pub seed: u64,
    /// Stance of both fighters; `None` draws one per bout (both the same, so they face each other square).
    pub stance: Option<Stance>,
    /// How punches are decided to land.
    pub contacts: ContactModel,
    /// Half side, metres, of the square the midpoint between the two starts is drawn from (0: the ring's
    /// centre). Off-centre starts put fighters near the ropes and in the corners, so a set shows them
    /// turning back to the centre, which bouts started in the middle rarely do.
    pub start_offset_m: f64,
}

impl BoutOptions {
    /// Options of a bout of `seconds` seconds drawn from `seed`, with the defaults for the rest.
    pub fn new(seconds: f64, seed: u64) -> BoutOptions {
        BoutOptions {
            seconds,
            seed,
            stance: None,
            contacts: ContactModel::default(),
            start_offset_m: 0.0,
        }
    }
}

/// The physics crate's contact world and hit detector for one bout.
struct PhysicsContacts {
    models: [Arc<BodyModel>; 2],
    world: ContactWorld,
    detector: HitDetector,
    prev: Option<[[Segment; N_CAPSULES]; 2]>,
}

impl PhysicsContacts {
    fn new(lib: &Library) -> PhysicsContacts {
        let model = Arc::new(BodyModel::new(&lib.skeleton));
        PhysicsContacts {
            models: [model.clone(), model.clone()],
            world: ContactWorld::new(model.clone(), model, 0.0),
            detector: HitDetector::new(DEFAULT_HIT_SPEED_MPS, DEFAULT_COOLDOWN_S),
            prev: None,
        }
    }

    /// Hits and blocks of this frame as (attacker, hand joint, outcome), into `out`.
    fn step(&mut self, frame: usize, poses: [&Pose; 2], out: &mut Vec<ContactEvent>) {
        let now = [
            self.models[0].placed(poses[0]),
            self.models[1].placed(poses[1]),
        ];
        let contacts = self.world.contacts_of_segments(&now);
        self.detector.detect(
            frame as u64,
            1.0 / FPS,
            [&self.models[0], &self.models[1]],
            self.prev.as_ref(),
            &now,
            contacts,
        );
        self.prev = Some(now);
        contact_events(self.detector.hits(), self.detector.blocks(), out);
    }
}

/// Both boxers, the one at `a` first.
fn pair_mut(boxers: &mut [Boxer], a: usize) -> (&mut Boxer, &mut Boxer) {
    let (x, y) = boxers.split_at_mut(1);
    if a == 0 {
        (&mut x[0], &mut y[0])
    } else {
        (&mut y[0], &mut x[0])
    }
}

/// A punch event of a bout.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PunchEvent {
    /// Frame of the punch's onset.
    pub frame: usize,
    /// Fighter who threw it (0 red, 1 blue).
    pub attacker: usize,
    /// The punch's action label name.
    pub action: &'static str,
    /// How it ended; `None` for a miss.
    pub outcome: Option<Outcome>,
    /// Closest the fist came to the surface of the head sphere over the test window, metres (negative:
    /// overlapping).
    pub closest_head_m: f64,
    /// Length of the aiming correction the IK asked of the wrist at the apex (before the 0.3 m cap), metres.
    pub aim_correction_m: f64,
}

/// A generated bout before it is written.
#[derive(Clone, Debug)]
pub struct SynthBout {
    /// The bout's seed.
    pub seed: u64,
    /// Each fighter's style.
    pub styles: [Style; 2],
    /// The stance both fighters box in.
    pub stance: Stance,
    /// Each fighter's poses, one per frame.
    pub fighters: [Vec<Pose>; 2],
    /// Action label id of each fighter on each frame.
    pub labels: [Vec<i32>; 2],
    /// Whether the fighter began an action on the frame (a new clip or layer; repeated labels count).
    pub onsets: [Vec<bool>; 2],
    /// Every punch thrown, in order.
    pub punches: Vec<PunchEvent>,
    /// Knockdowns of each fighter.
    pub knockdowns: [u32; 2],
    /// How punches were decided to land.
    pub contacts: ContactModel,
}

/// Seed of bout `index` of a set generated with `seed`: independent streams, so bouts can be made in any
/// order or in parallel and each can be regenerated alone.
pub fn bout_seed(seed: u64, index: u64) -> u64 {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5eed_5a1e_0b0c_5e00);
    for _ in 0..index % 7 {
        let _: u64 = rng.random();
    }
    rng.random::<u64>() ^ index.wrapping_mul(0x9e37_79b9_7f4a_7c15)
}

/// Runs one bout.
#[allow(clippy::needless_range_loop)] // both fighters are indexed together
pub fn generate(lib: &Library, opts: &BoutOptions) -> SynthBout {
    let mut rng = Pcg64Mcg::seed_from_u64(opts.seed);
    let frames = (opts.seconds * FPS).round().max(1.0) as usize;
    let stance = opts.stance.unwrap_or(if rng.random_bool(0.5) {
        lib.stances[0]
    } else {
        lib.stances[1]
    });
    let styles = [Style::sample(&mut rng), Style::sample(&mut rng)];
    // Start facing each other across the centre, at a random angle and a little out of range.
    let angle = rng.random_range(0.0..std::f64::consts::TAU);
    let half = rng.random_range(0.7..0.9);
    let axis = DVec3::new(angle.sin(), 0.0, angle.cos());
    // Drawn only when asked for, so that centred sets keep the random stream (and the bouts) they had.
    let mid = if opts.start_offset_m > 0.0 {
        let o = opts.start_offset_m.min(RING_HALF_M - 1.0);
        DVec3::new(rng.random_range(-o..=o), 0.0, rng.random_range(-o..=o))
    } else {
        DVec3::ZERO
    };
    let starts = [mid - axis * half, mid + axis * half].map(|p| {
        // Both starts inside the ropes by at least a body's width.
        let lim = RING_HALF_M - 0.4;
        DVec3::new(p.x.clamp(-lim, lim), 0.0, p.z.clamp(-lim, lim))
    });
    let mut boxers: Vec<Boxer> = (0..2)
        .map(|i| {
            let other = starts[1 - i];
            let d = other - starts[i];
            let bearing = lib.opponent_bearing[lib.stance_index(stance)];
            Boxer::new(
                lib,
                styles[i].clone(),
                stance,
                starts[i],
                d.x.atan2(d.z) - bearing,
                &mut rng,
            )
        })
        .collect();
    let mut out = SynthBout {
        seed: opts.seed,
        styles: [styles[0].clone(), styles[1].clone()],
        stance,
        fighters: [Vec::with_capacity(frames), Vec::with_capacity(frames)],
        labels: [Vec::with_capacity(frames), Vec::with_capacity(frames)],
        onsets: [Vec::with_capacity(frames), Vec::with_capacity(frames)],
        punches: Vec::new(),
        knockdowns: [0, 0],
        contacts: opts.contacts,
    };
    let mut physics = (opts.contacts == ContactModel::Physics).then(|| PhysicsContacts::new(lib));
    let mut events: Vec<ContactEvent> = Vec::with_capacity(8);
    for f in 0..frames {
        // 1. Roots: clip motion and heading toward the opponent.
        for i in 0..2 {
            let opp = boxers[i ^ 1].body.root;
            boxers[i].step_root_toward(lib, opp);
        }
        // 2. Ring and separation.
        // Soft springs (a fraction of the overshoot per frame) keep the motion smooth; the hard limits
        // behind them are never reached in practice (see the statistics).
        for b in boxers.iter_mut() {
            b.keep_in_ring();
        }
        {
            let (a, b) = boxers.split_at_mut(1);
            separate_pair(&mut a[0].body.root, &mut b[0].body.root);
        }
        // 3. Poses.
        for b in boxers.iter_mut() {
            b.body.build_pose(lib);
        }
        // 4. Contacts of every punch near its apex: the physics crate's hit detection, or the geometric test.
        let physics_events = match physics.as_mut() {
            Some(p) => {
                p.step(f, [&boxers[0].body.pose, &boxers[1].body.pose], &mut events);
                Some(&events[..])
            }
            None => None,
        };
        for a in 0..2 {
            let (attacker, defender) = pair_mut(&mut boxers, a);
            let Some(event) = attacker.punch_contact(a, f, &defender.body.pose, physics_events)
            else {
                continue;
            };
            out.punches.push(event);
            if matches!(event.outcome, Some(Outcome::HitHead | Outcome::HitBody)) {
                let heavy = rng.random_bool(attacker.hit_power());
                let from = attacker.body.root;
                defender.take_hit(lib, heavy, from, &mut rng);
            }
        }
        for (a, b) in boxers.iter_mut().enumerate() {
            b.drain_abandoned(lib, a, f, &mut out.punches);
        }
        // 5. Record.
        for i in 0..2 {
            out.fighters[i].push(boxers[i].body.pose);
            out.labels[i].push(boxers[i].action.id());
            out.onsets[i].push(std::mem::take(&mut boxers[i].began));
        }
        // 6. Decisions for the next frame, each on what the other showed this frame.
        let views: Vec<View> = (0..2)
            .map(|i| boxers[i].view_for(boxers[1 - i].body.root, boxers[1 - i].body.yaw))
            .collect();
        let onsets: Vec<bool> = (0..2).map(|i| boxers[i].attack_onset.is_some()).collect();
        for i in 0..2 {
            let mut v = views[1 - i];
            if !onsets[1 - i] {
                v.attack_onset = None;
            }
            let b = &mut boxers[i];
            b.decide(lib, f, &v, &mut rng);
            b.track(&v);
        }
    }
    out.knockdowns = [boxers[0].knockdowns, boxers[1].knockdowns];
    out
}

/// Distance from point `p` to the segment `a`–`b`.
fn segment_distance(p: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
    (p - (a + ab * t)).length()
}

/// The geometric contact test of one fist against the defender: a fist touching the defender's gloves (wrist
/// to fist centre, radius [`FOREARM_RADIUS_M`]) is a block; touching the head sphere or the torso capsule
/// while closing faster than `MIN_CLOSING_MPS` (1.5 m/s) is a hit.
pub fn contact(prev: &Pose, pose: &Pose, hand: usize, defender: &Pose) -> Option<Outcome> {
    let fist = fist_of(pose, hand);
    let velocity = (fist - fist_of(prev, hand)) * FPS;
    let dp = &defender.positions;
    for hand in [8usize, 12] {
        // The glove: from the wrist to the fist centre.
        if segment_distance(fist, dp[hand], fist_of(defender, hand))
            < FIST_RADIUS_M + FOREARM_RADIUS_M
        {
            return Some(Outcome::Blocked);
        }
    }
    let head = head_centre(dp);
    let closing =
        |centre: DVec3| velocity.dot((centre - fist).normalize_or_zero()) > MIN_CLOSING_MPS;
    if (fist - head).length() < FIST_RADIUS_M + HEAD_RADIUS_M && closing(head) {
        return Some(Outcome::HitHead);
    }
    if segment_distance(fist, dp[1], dp[3]) < FIST_RADIUS_M + TORSO_RADIUS_M {
        let closest = {
            let ab = dp[3] - dp[1];
            let t = ((fist - dp[1]).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
            dp[1] + ab * t
        };
        if closing(closest) {
            return Some(Outcome::HitBody);
        }
    }
    None
}

impl SynthBout {
    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.labels[0].len()
    }

    /// Landed punches (head or body) of fighter `i`.
    pub fn landed(&self, i: usize) -> usize {
        self.punches
            .iter()
            .filter(|p| {
                p.attacker == i && matches!(p.outcome, Some(Outcome::HitHead | Outcome::HitBody))
            })
            .count()
    }

    /// The bout file: both fighters at 30 fps, `action_labels` (2, T) int32, `action_onsets` (2, T) int32
    /// (1 where a fighter begins an action), `hits_landed` / `hits_blocked`
    /// (2, T) int32 (1 on the frame a fighter's punch lands / is blocked), and metadata with the seed,
    /// styles, stance and label names.
    pub fn to_bout(&self, extra: serde_json::Value) -> Bout {
        let t = self.frames();
        let clips: Vec<Clip> = self
            .fighters
            .iter()
            .map(|p| Clip::new(FPS, p.clone()))
            .collect();
        let mut int_arrays: BTreeMap<String, ArrayD<i32>> = BTreeMap::new();
        let labels = Array2::from_shape_fn((2, t), |(i, k)| self.labels[i][k]);
        int_arrays.insert("action_labels".into(), labels.into_dyn());
        let mut landed = Array2::<i32>::zeros((2, t));
        let mut blocked = Array2::<i32>::zeros((2, t));
        for p in &self.punches {
            match p.outcome {
                Some(Outcome::HitHead | Outcome::HitBody) => landed[(p.attacker, p.frame)] = 1,
                Some(Outcome::Blocked) => blocked[(p.attacker, p.frame)] = 1,
                None => {}
            }
        }
        let onsets = Array2::from_shape_fn((2, t), |(i, k)| i32::from(self.onsets[i][k]));
        int_arrays.insert("action_onsets".into(), onsets.into_dyn());
        int_arrays.insert("hits_landed".into(), landed.into_dyn());
        int_arrays.insert("hits_blocked".into(), blocked.into_dyn());
        let mut metadata = serde_json::json!({
            "generator": "ringside-env sparring",
            "version": env!("CARGO_PKG_VERSION"),
            "seed": self.seed,
            "stance": self.stance.name(),
            "styles": self.styles,
            "action_label_names": Action::names(),
            "knockdowns": self.knockdowns,
            "contacts": self.contacts.name(),
        });
        if let (Some(m), serde_json::Value::Object(e)) = (metadata.as_object_mut(), extra) {
            m.extend(e);
        }
        Bout {
            fps: FPS,
            fighters: clips,
            fighter_names: FIGHTER_NAMES.iter().map(|s| s.to_string()).collect(),
            arrays: BTreeMap::new(),
            int_arrays,
            metadata,
        }
    }

    /// Writes the bout `.npz`.
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        self.to_bout(serde_json::json!({})).write(path)?;
        Ok(())
    }
}

/// Joint count, re-exported for the statistics.
pub const JOINTS: usize = J;
