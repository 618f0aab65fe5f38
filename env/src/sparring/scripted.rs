//! The scripted boxer one frame at a time.
//!
//! The per-frame stages of one boxer, shared by the whole-bout generator ([`super::generator::generate`]) and
//! by [`ScriptedFighter`], the scripted controller of the coupled environment:
//!
//! 1. [`Boxer::step_root_toward`]: the clip's root motion and the heading steered toward the opponent;
//! 2. [`Boxer::keep_in_ring`] and the separation springs ([`separate_pair`], [`separate_from`]);
//! 3. `body.build_pose(lib)`: the pose of the frame;
//! 4. [`Boxer::punch_contact`]: the fate of the punch in flight (landed, blocked, missed), from the physics'
//!    hits and blocks or the geometric test, and the defender's hit reaction (`take_hit`, with
//!    [`Boxer::hit_power`]);
//! 5. `decide` / `track`: the next choice, on the opponent's [`View`].
//!
//! [`ScriptedFighter`] owns its boxer, the shared [`Library`] and its own seeded RNG, and runs the stages
//! against whatever drives the opponent: [`ScriptedFighter::propose`] takes the opponent's corrected pose of
//! the previous frame (and, when the opponent is scripted too, its [`Cues`]: mode and punch onset; any other
//! opponent's punches are perceived from its pose), decides and builds the next pose;
//! [`ScriptedFighter::feedback`] takes what the physics made of it: the corrected pose (the body's root moves
//! by the correction's horizontal displacement of the hips, feet locks with it, and the corrected pose is
//! what the next frame is built from) and the frame's hits and blocks (the fate of its punch; a hit reaction
//! when it is hit).

use std::sync::{Arc, OnceLock};

use glam::DVec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_motion::root::root_frame;
use ringside_motion::skeleton::{HIPS, LEFT_HAND, RIGHT_HAND};
use ringside_motion::Pose;
use ringside_physics::{Block, Hand, Hit, Region};

use super::boxer::{Boxer, Mode, Outcome, Style, View};
use super::generator::{contact, PunchEvent};
use super::labels::{Action, Stance};
use super::library::{labels_path, Library};
use super::synthesis::{fist_of, head_centre, yaw_quat, FIST_RADIUS_M, HEAD_RADIUS_M};
use super::{FPS, MIN_ROOT_DISTANCE_M, RING_HALF_M};

/// Heading control of the boxers: gain (1/s) and the fastest correction (rad/s).
pub const STEER_GAIN: f64 = 3.0;
/// The fastest heading correction, rad/s.
pub const STEER_MAX: f64 = 2.5;
/// Roots are pushed back inside this half-width of the ring.
pub const RING_SOFT_M: f64 = RING_HALF_M - 0.35;

/// A contact of a glove this frame: (attacker, hand joint, outcome).
pub type ContactEvent = (usize, usize, Outcome);

fn hand_joint(h: Hand) -> usize {
    if h == Hand::Left {
        LEFT_HAND
    } else {
        RIGHT_HAND
    }
}

/// The physics' blocks and hits of a frame as [`ContactEvent`]s (blocks first), into `out` (cleared).
pub fn contact_events(hits: &[Hit], blocks: &[Block], out: &mut Vec<ContactEvent>) {
    out.clear();
    out.extend(
        blocks
            .iter()
            .map(|b| (b.attacker, hand_joint(b.hand), Outcome::Blocked)),
    );
    out.extend(hits.iter().map(|h| {
        let o = if matches!(h.target.region, Region::Head | Region::Neck) {
            Outcome::HitHead
        } else {
            Outcome::HitBody
        };
        (h.attacker, hand_joint(h.hand), o)
    }));
}

impl Boxer {
    /// Stage 1: shows the next frame of the clips; the heading is steered toward `opponent_root` (unless the
    /// boxer is down or punching).
    pub fn step_root_toward(&mut self, lib: &Library, opponent_root: DVec3) {
        let target = self.steers().then(|| self.facing_yaw(opponent_root));
        self.body.step_root(lib, target, STEER_GAIN, STEER_MAX);
    }

    /// Stage 2: a soft spring (a fraction of the overshoot per frame) keeps the root inside
    /// [`RING_SOFT_M`], and a hard limit 0.2 m inside the ring behind it.
    pub fn keep_in_ring(&mut self) {
        for k in [0usize, 2] {
            let v = self.body.root[k];
            if v.abs() > RING_SOFT_M {
                self.body.root[k] = v.signum() * (RING_SOFT_M + (v.abs() - RING_SOFT_M) * 0.75);
            }
            self.body.root[k] = self.body.root[k].clamp(-RING_HALF_M + 0.2, RING_HALF_M - 0.2);
        }
    }

    /// Probability that a landed punch of this boxer's current action causes a heavy hit reaction.
    pub fn hit_power(&self) -> f64 {
        let p = self.style.power * if self.action == Action::Jab { 0.4 } else { 1.0 };
        p.clamp(0.0, 1.0)
    }

    /// Stage 4 for this boxer's punch in flight (this boxer is fighter `me`, on frame `frame`): tracks how
    /// close the fist came to the defender's head and decides the punch's fate. `physics` holds the frame's
    /// glove contacts from the physics (any contact onset of the punching glove during the punch decides);
    /// without it the geometric test decides around the apex. Returns the punch's event once it is decided
    /// (outcome `None`: a miss, the contact window closed).
    pub fn punch_contact(
        &mut self,
        me: usize,
        frame: usize,
        defender: &Pose,
        physics: Option<&[ContactEvent]>,
    ) -> Option<PunchEvent> {
        let mut p = self.punch?;
        if p.resolved {
            return None;
        }
        let k = self.body.shown;
        if k + 4 < p.apex && physics.is_none() {
            return None;
        }
        let gap = (self.body.fist(p.hand) - head_centre(&defender.positions)).length()
            - HEAD_RADIUS_M
            - FIST_RADIUS_M;
        p.closest_head_m = p.closest_head_m.min(gap);
        self.punch = Some(p);
        let event = |b: &Boxer, outcome: Option<Outcome>| PunchEvent {
            frame,
            attacker: me,
            action: b.action.name(),
            outcome,
            closest_head_m: p.closest_head_m,
            aim_correction_m: b
                .body
                .aim
                .map_or(0.0, |m| (m.target_wrist - m.nominal_apex).length()),
        };
        if k > p.apex + 3 {
            p.resolved = true;
            self.punch = Some(p);
            return Some(event(self, None));
        }
        let outcome = match physics {
            Some(events) => events
                .iter()
                .find(|e| e.0 == me && e.1 == p.hand)
                .map(|e| e.2),
            None => contact(&self.body.prev_pose, &self.body.pose, p.hand, defender),
        };
        let o = outcome?;
        p.resolved = true;
        self.punch = Some(p);
        Some(event(self, Some(o)))
    }

    /// Punches cut short this frame, as missed [`PunchEvent`]s appended to `out`.
    pub fn drain_abandoned(
        &mut self,
        lib: &Library,
        me: usize,
        frame: usize,
        out: &mut Vec<PunchEvent>,
    ) {
        for p in self.abandoned.drain(..) {
            out.push(PunchEvent {
                frame,
                attacker: me,
                action: lib.clips[p.clip].action.name(),
                outcome: None,
                closest_head_m: p.closest_head_m,
                aim_correction_m: f64::NAN,
            });
        }
    }
}

fn separation_dir(d: DVec3) -> DVec3 {
    d.try_normalize().unwrap_or(DVec3::X)
}

/// Stage 2 of both boxers of one bout: roots closer than [`MIN_ROOT_DISTANCE_M`] + 0.3 m are pushed apart
/// by a fraction of the overlap each (a soft spring), with a harder one at + 0.05 m.
pub fn separate_pair(a: &mut DVec3, b: &mut DVec3) {
    let soft = MIN_ROOT_DISTANCE_M + 0.3;
    let d = *b - *a;
    let dist = d.length();
    let u = separation_dir(d);
    if dist < soft {
        let push = u * (soft - dist) * 0.2;
        *a -= push;
        *b += push;
    }
    let hard = MIN_ROOT_DISTANCE_M + 0.05;
    let dist = (*b - *a).length();
    if dist < hard {
        let push = u * (hard - dist) * 0.5;
        *a -= push;
        *b += push;
    }
}

/// Stage 2 against an opponent this boxer cannot move: its own share of [`separate_pair`]'s pushes.
pub fn separate_from(me: &mut DVec3, other: DVec3) {
    let soft = MIN_ROOT_DISTANCE_M + 0.3;
    let d = *me - other;
    let flat = DVec3::new(d.x, 0.0, d.z);
    let dist = flat.length();
    let u = separation_dir(flat);
    if dist < soft {
        *me += u * (soft - dist) * 0.2;
    }
    let hard = MIN_ROOT_DISTANCE_M + 0.05;
    let dist = DVec3::new(me.x - other.x, 0.0, me.z - other.z).length();
    if dist < hard {
        *me += u * (hard - dist) * 0.5;
    }
}

/// What a scripted boxer shows of its intent to the other (the generator's [`View`] carries the same): its
/// mode and the hand of a punch it began this frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cues {
    /// The boxer's mode.
    pub mode: Mode,
    /// The hand joint of a punch the boxer began this frame.
    pub attack_onset: Option<usize>,
}

/// A glove closing on the boxer's head faster than this (m/s) from within [`PERCEIVE_RANGE_M`] is seen as
/// a punch (an opponent that is not scripted).
pub const PERCEIVE_SPEED_MPS: f64 = 2.0;
/// Range within which a glove closing fast is seen as a punch, metres.
pub const PERCEIVE_RANGE_M: f64 = 1.3;
/// Frames a perceived punch counts as an attack after its glove last closed fast (0.5 s).
pub const PERCEIVE_HOLD_FRAMES: usize = 15;

/// Landed-hit impulse (N·s) at which a hit reaction is heavy with probability 1/2 (0 at half of it, 1 at
/// 1.5 times it).
pub const HEAVY_IMPULSE_NS: f64 = 5.0;

/// The sparring library of the bundled capture (`assets/mocap/Boxing_Toes.bvh` and its labels), built once
/// per process.
pub fn bundled_library() -> Result<Arc<Library>, String> {
    static CELL: OnceLock<Result<Arc<Library>, String>> = OnceLock::new();
    CELL.get_or_init(|| {
        let bvh = ringside_motion::assets::path(crate::start::CAPTURE)?;
        Library::load(&bvh, &labels_path(&bvh))
            .map(Arc::new)
            .map_err(|e| format!("{e:#}"))
    })
    .clone()
}

/// The scripted boxer as a controller of one fighter of the coupled environment (see the module doc).
#[derive(Clone)]
pub struct ScriptedFighter {
    lib: Arc<Library>,
    /// The boxer: its style, body and behaviour state.
    pub boxer: Boxer,
    rng: Pcg64Mcg,
    /// Fighter index (0 red, 1 blue).
    me: usize,
    /// Frame shown by the last proposal (0 at the start).
    frame: usize,
    events: Vec<ContactEvent>,
    /// Punches decided on the last frame (landed, blocked or missed).
    pub punches: Vec<PunchEvent>,
    /// Perception of an opponent that is not scripted: its fists on the previous frame, each glove's
    /// closing speed then, and the frames its attack still counts.
    opponent_fists: Option<[DVec3; 2]>,
    closing: [f64; 2],
    attack_hold: usize,
}

impl std::fmt::Debug for ScriptedFighter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScriptedFighter")
            .field("me", &self.me)
            .field("frame", &self.frame)
            .field("style", &self.boxer.style.name)
            .field("stance", &self.boxer.stance)
            .field("mode", &self.boxer.mode)
            .field("action", &self.boxer.action)
            .field("root", &self.boxer.body.root)
            .finish()
    }
}

impl ScriptedFighter {
    /// Fighter `me` standing at `root` (on the ground) and facing `opponent_root`, in `stance`, with its
    /// own generator seeded `seed` (the guard clip and its start frame, and every later choice, come from it).
    pub fn new(
        lib: Arc<Library>,
        me: usize,
        style: Style,
        stance: Stance,
        root: DVec3,
        opponent_root: DVec3,
        seed: u64,
    ) -> ScriptedFighter {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let root = DVec3::new(root.x, 0.0, root.z);
        let d = opponent_root - root;
        let bearing = lib.opponent_bearing[lib.stance_index(stance)];
        let boxer = Boxer::new(
            &lib,
            style,
            stance,
            root,
            d.x.atan2(d.z) - bearing,
            &mut rng,
        );
        ScriptedFighter {
            lib,
            boxer,
            rng,
            me,
            frame: 0,
            events: Vec::with_capacity(8),
            punches: Vec::with_capacity(4),
            opponent_fists: None,
            closing: [0.0; 2],
            attack_hold: 0,
        }
    }

    /// The current pose (the corrected one once [`ScriptedFighter::feedback`] has run).
    pub fn pose(&self) -> &Pose {
        &self.boxer.body.pose
    }

    /// The clip library the boxer plays from.
    pub fn library(&self) -> &Arc<Library> {
        &self.lib
    }

    /// What the opponent sees of this boxer's intent (read before either fighter proposes).
    pub fn cues(&self) -> Cues {
        Cues {
            mode: self.boxer.mode,
            attack_onset: self.boxer.attack_onset,
        }
    }

    /// The opponent as this boxer sees it: root, head, chest from its pose; mode and punch onset from its
    /// cues, or perceived from its gloves' motion toward this boxer's head ([`ScriptedFighter::perceive`]).
    fn view(&mut self, opponent: &Pose, cues: Option<Cues>) -> View {
        let p = &opponent.positions;
        let root = root_frame(opponent).position;
        let (mode, onset) = match cues {
            Some(c) => (c.mode, c.attack_onset),
            None => self.perceive(opponent),
        };
        let hand_lateral = onset.map_or(0.0, |h| {
            (yaw_quat(self.boxer.body.yaw).inverse() * (p[h] - self.boxer.body.root)).x
        });
        View {
            root,
            mode,
            attack_onset: onset,
            head: head_centre(p),
            chest: p[2],
            hand_lateral,
        }
    }

    /// Mode and punch onset of an opponent without cues, from its gloves: a glove closing on this boxer's
    /// head faster than [`PERCEIVE_SPEED_MPS`] from within [`PERCEIVE_RANGE_M`] begins a punch (the frame
    /// it first does), and the opponent attacks while a glove closes at half that speed and for
    /// [`PERCEIVE_HOLD_FRAMES`] after (a scripted boxer's punch is an attack for its whole clip).
    fn perceive(&mut self, opponent: &Pose) -> (Mode, Option<usize>) {
        let my_head = head_centre(&self.boxer.body.pose.positions);
        let fists = [fist_of(opponent, LEFT_HAND), fist_of(opponent, RIGHT_HAND)];
        let mut closing = [0.0; 2];
        if let Some(prev) = self.opponent_fists {
            for k in 0..2 {
                let v = (fists[k] - prev[k]) * FPS;
                let to_me = my_head - fists[k];
                if to_me.length() < PERCEIVE_RANGE_M {
                    closing[k] = v.dot(to_me.normalize_or_zero());
                }
            }
        }
        let mut onset = None;
        for (k, h) in [LEFT_HAND, RIGHT_HAND].into_iter().enumerate() {
            if closing[k] > PERCEIVE_SPEED_MPS && self.closing[k] <= PERCEIVE_SPEED_MPS {
                onset = Some(h);
            }
        }
        if closing.iter().any(|&c| c > 0.5 * PERCEIVE_SPEED_MPS) {
            self.attack_hold = PERCEIVE_HOLD_FRAMES;
        } else {
            self.attack_hold = self.attack_hold.saturating_sub(1);
        }
        self.closing = closing;
        self.opponent_fists = Some(fists);
        let mode = if self.attack_hold > 0 {
            Mode::Attack
        } else {
            Mode::Idle
        };
        (mode, onset)
    }

    /// The next frame: decides on the opponent's corrected pose of the previous frame (and its cues when it
    /// is scripted), then steps the root toward it, keeps ring and distance and builds the pose.
    pub fn propose(&mut self, opponent: &Pose, cues: Option<Cues>) -> Pose {
        let view = self.view(opponent, cues);
        self.boxer
            .decide(&self.lib, self.frame, &view, &mut self.rng);
        self.boxer.track(&view);
        self.frame += 1;
        self.boxer.step_root_toward(&self.lib, view.root);
        self.boxer.keep_in_ring();
        separate_from(&mut self.boxer.body.root, view.root);
        self.boxer.body.build_pose(&self.lib);
        self.boxer.body.pose
    }

    /// The physics' correction of the last proposal: the root (and the feet's locks) move by the
    /// horizontal displacement of the hips, and the corrected pose becomes the body's pose.
    pub fn correct(&mut self, proposed: &Pose, corrected: &Pose) {
        let d = corrected.positions[HIPS] - proposed.positions[HIPS];
        self.boxer.body.translate(DVec3::new(d.x, 0.0, d.z));
        self.boxer.body.pose = *corrected;
    }

    /// The frame's hits and blocks (both fighters'): the fate of this boxer's punch, and a hit reaction
    /// when one of the opponent's gloves landed (heavy with a probability growing with the impulse, see
    /// [`HEAVY_IMPULSE_NS`]). `opponent` is the opponent's corrected pose of this frame.
    pub fn contacts(&mut self, opponent: &Pose, hits: &[Hit], blocks: &[Block]) {
        self.punches.clear();
        contact_events(hits, blocks, &mut self.events);
        let events = std::mem::take(&mut self.events);
        if let Some(e) = self
            .boxer
            .punch_contact(self.me, self.frame, opponent, Some(&events))
        {
            self.punches.push(e);
        }
        self.events = events;
        let landed = hits
            .iter()
            .filter(|h| h.attacker != self.me)
            .map(|h| h.impulse_ns)
            .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))));
        if let Some(impulse) = landed {
            let p = ((impulse / HEAVY_IMPULSE_NS) - 0.5).clamp(0.0, 1.0);
            let heavy = self.rng.random_bool(p);
            let from = root_frame(opponent).position;
            self.boxer.take_hit(&self.lib, heavy, from, &mut self.rng);
        }
        self.boxer
            .drain_abandoned(&self.lib, self.me, self.frame, &mut self.punches);
    }

    /// [`ScriptedFighter::correct`] then [`ScriptedFighter::contacts`].
    pub fn feedback(
        &mut self,
        proposed: &Pose,
        corrected: &Pose,
        opponent: &Pose,
        hits: &[Hit],
        blocks: &[Block],
    ) {
        self.correct(proposed, corrected);
        self.contacts(opponent, hits, blocks);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn separation_pushes_close_roots_apart_and_leaves_far_ones() {
        let (mut a, mut b) = (DVec3::ZERO, DVec3::new(0.0, 0.0, 0.4));
        separate_pair(&mut a, &mut b);
        assert!((b - a).length() > 0.55 - 1e-9, "{a:?} {b:?}");
        assert!(a.z < 0.0 && b.z > 0.4, "both move, along the line between them");
        let mut me = DVec3::new(0.0, 0.0, 0.4);
        separate_from(&mut me, DVec3::ZERO);
        assert!(me.z > 0.4 && me.x == 0.0, "{me:?}");
        let (mut a, mut b) = (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0));
        separate_pair(&mut a, &mut b);
        assert_eq!((a, b), (DVec3::ZERO, DVec3::new(1.0, 0.0, 0.0)));
    }

    #[test]
    fn perception_sees_a_glove_closing_on_the_head_as_a_punch_and_holds_the_attack() {
        let lib = bundled_library().expect("the bundled library builds");
        let stance = lib.stances[0];
        let style = Style::preset("counter").unwrap();
        let mut me = ScriptedFighter::new(
            lib.clone(),
            1,
            style,
            stance,
            DVec3::new(0.0, 0.0, 0.5),
            DVec3::new(0.0, 0.0, -0.5),
            7,
        );
        let head = head_centre(&me.pose().positions);
        // An opponent whose left glove is at rest 0.8 m from the head, then moves 0.15 m toward it in one
        // frame (4.5 m/s).
        let mut opp = Pose::default();
        let toward = |pose: &mut Pose, d: f64| {
            let elbow = head + DVec3::new(0.0, 0.0, -1.2 + d);
            pose.positions[LEFT_HAND - 1] = elbow;
            pose.positions[LEFT_HAND] = elbow + DVec3::new(0.0, 0.0, 0.3);
            pose.positions[RIGHT_HAND - 1] = DVec3::new(3.0, 1.0, -3.0);
            pose.positions[RIGHT_HAND] = DVec3::new(3.0, 1.0, -3.1);
        };
        toward(&mut opp, 0.0);
        assert_eq!(me.perceive(&opp), (Mode::Idle, None));
        toward(&mut opp, 0.15);
        assert_eq!(me.perceive(&opp), (Mode::Attack, Some(LEFT_HAND)));
        // Still moving in: an attack, no new onset; then at rest: the attack holds, then ends.
        toward(&mut opp, 0.3);
        assert_eq!(me.perceive(&opp), (Mode::Attack, None));
        for _ in 0..PERCEIVE_HOLD_FRAMES - 1 {
            assert_eq!(me.perceive(&opp).0, Mode::Attack);
        }
        assert_eq!(me.perceive(&opp), (Mode::Idle, None));
    }

    #[test]
    fn a_correction_moves_the_root_and_the_next_frame_starts_from_it() {
        let lib = bundled_library().expect("the bundled library builds");
        let style = Style::preset("outboxer").unwrap();
        let at = [DVec3::new(0.0, 0.0, -0.6), DVec3::new(0.0, 0.0, 0.6)];
        let mut a = ScriptedFighter::new(lib.clone(), 0, style.clone(), lib.stances[0], at[0], at[1], 1);
        let b = ScriptedFighter::new(lib.clone(), 1, style, lib.stances[0], at[1], at[0], 2);
        let proposed = a.propose(b.pose(), Some(b.cues()));
        let root = a.boxer.body.root;
        let shift = DVec3::new(-0.05, 0.0, -0.1);
        let corrected = proposed.translated(shift);
        a.feedback(&proposed, &corrected, b.pose(), &[], &[]);
        assert!((a.boxer.body.root - (root + shift)).length() < 1e-12);
        assert!(a.pose() == &corrected);
        let next = a.propose(b.pose(), Some(b.cues()));
        assert!(a.boxer.body.prev_pose == corrected);
        // The next frame is built around the moved root: the hips stay near the corrected ones.
        let moved = (next.positions[HIPS] - corrected.positions[HIPS]).length();
        assert!(moved < 0.1, "the hips jumped {moved} m");
    }
}
