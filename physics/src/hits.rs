//! Hits and blocks: the onset of a glove's contact with the other fighter, with per-hand cooldown.
//!
//! Definitions (design.md "Physics definitions", made precise here):
//!
//! * A glove is *touching* on a frame when one of the cross-fighter contacts of that frame (before
//!   correction) pairs it, with `depth_m > 0` (with `depth_m > −margin` for simulated bodies, which do
//!   not overlap: [`HitDetector::touch_depth_m`]), with a *target* (a capsule of region Head, Neck or Torso) or
//!   a *guard* capsule (Hand or Forearm) of the other fighter. Its *onset* is a touching frame after a
//!   frame on which it was not touching.
//! * Closing speed of a contact: each capsule's deepest point sits at a parameter `t` along its segment;
//!   its velocity is the finite difference `(seg_now(t) − seg_prev(t)) / dt` between the previous frame's
//!   (corrected) capsules and this frame's; the closing speed is `(v_attacker − v_defender) · n`, `n` the
//!   contact normal from the attacker into the defender.
//! * At onset, if the hand's cooldown has run out: a contact with a guard capsule and a closing speed above
//!   the threshold is a [`Block`] (it takes precedence: the punch met the guard); otherwise the deepest
//!   target contact with a closing speed above the threshold is a [`Hit`]. Either starts the hand's
//!   cooldown (default 0.3 s). Only one event per hand per onset. The first frame of a bout has no previous
//!   frame, so no velocities and no events.
//! * Glove against glove: the attacker is the fighter whose glove approaches faster along the normal
//!   (`v_a · n` against `−v_b · n`); one block is reported for the pair.
//! * Impulse `J = m_eff · closing speed`, `m_eff = m1 m2 / (m1 + m2)` with `m1` the striking segment (the
//!   glove's impact mass: hand and forearm, 2.23 % of the body) and `m2` the impact mass of the capsule
//!   struck (see [`crate::body`]: head and neck for the head, the upper trunk for the chest, and so on).

use glam::DVec3;
use serde::Serialize;

use crate::body::{BodyModel, BodyPart, Hand, Region, Segment, N_CAPSULES};
use crate::world::Contact;

/// Default closing-speed threshold of a hit or a block, m/s.
pub const DEFAULT_HIT_SPEED_MPS: f64 = 1.5;
/// Default per-hand cooldown, s.
pub const DEFAULT_COOLDOWN_S: f64 = 0.3;

/// What a hit landed on.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Target {
    /// The region struck.
    pub region: Region,
    /// The body part of the capsule struck.
    pub part: BodyPart,
    /// Capsule index in the defender's [`BodyModel`].
    pub capsule: usize,
}

/// A landed hit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Hit {
    /// The fighter who hit (0 or 1); the defender is `defender_of(attacker)`.
    pub attacker: usize,
    /// The glove that hit.
    pub hand: Hand,
    /// What it landed on.
    pub target: Target,
    /// Closing speed along the contact normal at onset, m/s.
    pub closing_speed_mps: f64,
    /// Effective mass of the collision, `m1 m2 / (m1 + m2)`, kg.
    pub effective_mass_kg: f64,
    /// Impulse, effective mass times closing speed, N·s.
    pub impulse_ns: f64,
    /// Penetration depth of the contact, metres.
    pub depth_m: f64,
    /// Contact point, world coordinates, metres.
    pub point: DVec3,
    /// Unit normal from the attacker into the defender.
    pub normal: DVec3,
    /// Frame index of the onset.
    pub frame: u64,
}

impl Hit {
    /// The fighter who took the hit.
    pub fn defender(&self) -> usize {
        defender_of(self.attacker)
    }
}

/// A glove meeting the other fighter's glove or forearm.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Block {
    /// The fighter whose glove met the guard (0 or 1).
    pub attacker: usize,
    /// That fighter's glove.
    pub hand: Hand,
    /// The defender's guard capsule (a glove or a forearm).
    pub blocker: Target,
    /// Closing speed along the contact normal at onset, m/s.
    pub closing_speed_mps: f64,
    /// Effective mass of the collision, `m1 m2 / (m1 + m2)`, kg.
    pub effective_mass_kg: f64,
    /// Impulse, effective mass times closing speed, N·s.
    pub impulse_ns: f64,
    /// Penetration depth of the contact, metres.
    pub depth_m: f64,
    /// Contact point, world coordinates, metres.
    pub point: DVec3,
    /// Unit normal from the attacker into the defender.
    pub normal: DVec3,
    /// Frame index of the onset.
    pub frame: u64,
}

/// The other fighter of a bout (fighters are 0 and 1): the defender of a hit or block thrown by `attacker`.
/// The one place that says so, so that every per-fighter count (hits taken, blocks made) agrees.
pub fn defender_of(attacker: usize) -> usize {
    debug_assert!(attacker < 2, "fighter index {attacker}");
    1 - attacker
}

impl Block {
    /// The fighter who made the block: the owner of the guard the attacker's glove met. Every per-fighter
    /// count of blocks (the env, `ringside bout`, `ringside physics`, `ringside view`) is this fighter's.
    pub fn defender(&self) -> usize {
        defender_of(self.attacker)
    }
}

/// One contact seen from one fighter's glove.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    other_capsule: usize,
    closing: f64,
    depth: f64,
    point: DVec3,
    normal: DVec3,
    guard: bool,
}

/// Per-fighter, per-hand onset and cooldown state.
#[derive(Clone, Debug)]
pub struct HitDetector {
    /// Closing speed above which an onset counts as a hit or a block, m/s.
    pub speed_threshold_mps: f64,
    /// Per-hand cooldown after a hit or a block, s.
    pub cooldown_s: f64,
    /// A contact touches when its depth exceeds this, metres: 0 for posed bodies (they overlap where they
    /// meet), minus the contact margin for simulated ones (mode `dynamic`: the solver keeps them from
    /// overlapping, so a glove on a head rests at depth 0 or a hair below it).
    pub touch_depth_m: f64,
    /// Seconds of cooldown left, `[fighter][hand]`.
    cooldown_left: [[f64; 2]; 2],
    touching_prev: [[bool; 2]; 2],
    hits: Vec<Hit>,
    blocks: Vec<Block>,
}

impl HitDetector {
    /// A detector with the given threshold (m/s) and cooldown (s), nothing detected yet.
    pub fn new(speed_threshold_mps: f64, cooldown_s: f64) -> HitDetector {
        HitDetector {
            speed_threshold_mps,
            cooldown_s,
            touch_depth_m: 0.0,
            cooldown_left: [[0.0; 2]; 2],
            touching_prev: [[false; 2]; 2],
            hits: Vec::with_capacity(4),
            blocks: Vec::with_capacity(4),
        }
    }

    /// Forgets the onset and cooldown state (a new bout).
    pub fn reset(&mut self) {
        self.cooldown_left = [[0.0; 2]; 2];
        self.touching_prev = [[false; 2]; 2];
        self.hits.clear();
        self.blocks.clear();
    }

    /// Every hit detected since the detector was made or reset.
    pub fn hits(&self) -> &[Hit] {
        &self.hits
    }

    /// Every block detected since the detector was made or reset.
    pub fn blocks(&self) -> &[Block] {
        &self.blocks
    }

    /// Seconds of cooldown left for `fighter`'s `hand`.
    pub fn cooldown_left(&self, fighter: usize, hand: Hand) -> f64 {
        self.cooldown_left[fighter][hand.index()]
    }

    /// Processes one frame: `contacts` of this frame (before correction), the capsules of the previous
    /// frame (`None` on the first frame) and of this one, `dt_s` since the previous frame.
    pub fn detect(
        &mut self,
        frame: u64,
        dt_s: f64,
        models: [&BodyModel; 2],
        prev: Option<&[[Segment; N_CAPSULES]; 2]>,
        now: &[[Segment; N_CAPSULES]; 2],
        contacts: &[Contact],
    ) {
        self.hits.clear();
        self.blocks.clear();
        for f in 0..2 {
            for h in 0..2 {
                self.cooldown_left[f][h] = (self.cooldown_left[f][h] - dt_s).max(0.0);
            }
        }
        for attacker in 0..2 {
            for hand in Hand::BOTH {
                let glove = hand.capsule();
                let mut touching = false;
                let mut best_block: Option<Candidate> = None;
                let mut best_hit: Option<Candidate> = None;
                for c in contacts.iter().filter(|c| c.depth_m > self.touch_depth_m) {
                    let (mine, other, t_mine, t_other, n) = if attacker == 0 {
                        (c.capsule_a, c.capsule_b, c.param_a, c.param_b, c.normal)
                    } else {
                        (c.capsule_b, c.capsule_a, c.param_b, c.param_a, -c.normal)
                    };
                    if mine != glove {
                        continue;
                    }
                    let defender = defender_of(attacker);
                    let part = models[defender].part(other);
                    let guard = part.is_guard();
                    if !guard && !part.region().is_target() {
                        continue;
                    }
                    touching = true;
                    let Some(prev) = prev else { continue };
                    let v_mine = (now[attacker][mine].at(t_mine) - prev[attacker][mine].at(t_mine)) / dt_s;
                    let v_other = (now[defender][other].at(t_other) - prev[defender][other].at(t_other)) / dt_s;
                    if part == BodyPart::Hand {
                        // Glove against glove: the glove that approaches faster is the attacker's (ties: A).
                        let (mine_in, other_in) = (v_mine.dot(n), -v_other.dot(n));
                        if other_in > mine_in || (other_in == mine_in && attacker == 1) {
                            continue;
                        }
                    }
                    let cand = Candidate { other_capsule: other, closing: (v_mine - v_other).dot(n), depth: c.depth_m, point: c.point, normal: n, guard };
                    if cand.closing <= self.speed_threshold_mps {
                        continue;
                    }
                    if guard {
                        if best_block.is_none_or(|b| cand.closing > b.closing) {
                            best_block = Some(cand);
                        }
                    } else if best_hit.is_none_or(|b| cand.depth > b.depth) {
                        best_hit = Some(cand);
                    }
                }
                let h = hand.index();
                let onset = touching && !self.touching_prev[attacker][h];
                self.touching_prev[attacker][h] = touching;
                if !onset || self.cooldown_left[attacker][h] > 0.0 {
                    continue;
                }
                let Some(ev) = best_block.or(best_hit) else { continue };
                let defender = defender_of(attacker);
                let m1 = models[attacker].capsule(glove).impact_mass_kg;
                let m2 = models[defender].capsule(ev.other_capsule).impact_mass_kg;
                let m_eff = m1 * m2 / (m1 + m2);
                let part = models[defender].part(ev.other_capsule);
                let target = Target { region: part.region(), part, capsule: ev.other_capsule };
                self.cooldown_left[attacker][h] = self.cooldown_s;
                if ev.guard {
                    self.blocks.push(Block {
                        attacker,
                        hand,
                        blocker: target,
                        closing_speed_mps: ev.closing,
                        effective_mass_kg: m_eff,
                        impulse_ns: m_eff * ev.closing,
                        depth_m: ev.depth,
                        point: ev.point,
                        normal: ev.normal,
                        frame,
                    });
                } else {
                    self.hits.push(Hit {
                        attacker,
                        hand,
                        target,
                        closing_speed_mps: ev.closing,
                        effective_mass_kg: m_eff,
                        impulse_ns: m_eff * ev.closing,
                        depth_m: ev.depth,
                        point: ev.point,
                        normal: ev.normal,
                        frame,
                    });
                }
            }
        }
    }
}
