//! The physics of each hit in mode `dynamic`: peak contact force, impulse, glove speed, effective mass and
//! the struck head's accelerations, gathered over the hit's contact window.
//!
//! A hit is scored on the frame its glove meets the target ([`crate::hits`]); a glove's contact lasts about
//! 15 ms but can start within that frame's physics steps or carry on into the next. So a hit's window is
//! its own frame and the next [`IMPACT_WINDOW_FRAMES`] − 1, and over it:
//! - **peak force** (N): the largest normal contact force of one physics step between the attacker's
//!   glove and any capsule of the defender;
//! - **impulse** (N·s): the sum of those contact impulses;
//! - **glove speed** (m/s): the glove's speed at the end of the frame before the hit (before contact);
//! - **effective mass** (kg): impulse / glove speed, the mass that would stop the glove dead;
//! - **head accelerations**: the defender's head link's largest linear (g) and rotational (rad/s²)
//!   acceleration of one physics step.

use serde::Serialize;

use super::world::DynamicFrame;
use crate::body::{Hand, HAND_CAPSULES};
use crate::hits::{Hit, Target};

/// Frames of a hit's contact window, its own included (100 ms at 30 fps).
pub const IMPACT_WINDOW_FRAMES: u64 = 3;

/// The physics of one hit (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HitImpact {
    /// The frame the hit was scored on.
    pub frame: u64,
    /// The fighter who hit (0 or 1).
    pub attacker: usize,
    /// The hitting hand.
    pub hand: Hand,
    /// What it hit.
    pub target: Target,
    /// Largest glove contact force of one physics step, N.
    pub peak_force_n: f64,
    /// Glove contact impulse over the window, N·s.
    pub impulse_ns: f64,
    /// The glove's speed before contact, m/s.
    pub glove_speed_mps: f64,
    /// `impulse_ns / glove_speed_mps`, kg (0 when the glove was still).
    pub effective_mass_kg: f64,
    /// The defender's largest head acceleration, g (9.81 m/s²).
    pub head_accel_g: f64,
    /// The defender's largest head rotational acceleration, rad/s².
    pub head_rot_accel_radps2: f64,
}

/// Hits whose window is open, and the gloves' speeds of the last frame.
#[derive(Clone, Debug, Default)]
pub struct ImpactTracker {
    open: Vec<HitImpact>,
    last_glove_speeds: Option<[[f64; 2]; 2]>,
}

impl ImpactTracker {
    /// Adds this frame's hits, accumulates this frame's contacts into every open window, and moves the
    /// windows that close with this frame into `closed`. `glove_speeds[f][hand]` are this frame's end.
    pub fn push(&mut self, frame: u64, hits: &[Hit], sim: &DynamicFrame, glove_speeds: [[f64; 2]; 2], closed: &mut Vec<HitImpact>) {
        let before = self.last_glove_speeds.unwrap_or(glove_speeds);
        for h in hits {
            let speed = before[h.attacker][h.hand.index()];
            self.open.push(HitImpact {
                frame,
                attacker: h.attacker,
                hand: h.hand,
                target: h.target,
                peak_force_n: 0.0,
                impulse_ns: 0.0,
                glove_speed_mps: speed,
                effective_mass_kg: 0.0,
                head_accel_g: 0.0,
                head_rot_accel_radps2: 0.0,
            });
        }
        for imp in &mut self.open {
            let glove = HAND_CAPSULES[imp.hand.index()];
            for p in &sim.pairs {
                let mine = if imp.attacker == 0 { p.capsule_a } else { p.capsule_b };
                if mine == glove {
                    imp.impulse_ns += p.impulse_ns;
                    imp.peak_force_n = imp.peak_force_n.max(p.peak_force_n);
                }
            }
            let d = 1 - imp.attacker;
            imp.head_accel_g = imp.head_accel_g.max(sim.head_peak_accel_g[d]);
            imp.head_rot_accel_radps2 = imp.head_rot_accel_radps2.max(sim.head_peak_rot_accel_radps2[d]);
        }
        self.last_glove_speeds = Some(glove_speeds);
        let (done, open): (Vec<HitImpact>, Vec<HitImpact>) =
            self.open.drain(..).partition(|i| frame + 1 >= i.frame + IMPACT_WINDOW_FRAMES);
        self.open = open;
        closed.extend(done.into_iter().map(finish));
    }

    /// Closes every open window as it stands (the bout ended).
    pub fn flush(&mut self) -> Vec<HitImpact> {
        self.open.drain(..).map(finish).collect()
    }
}

fn finish(mut i: HitImpact) -> HitImpact {
    i.effective_mass_kg = if i.glove_speed_mps > 1e-6 { i.impulse_ns / i.glove_speed_mps } else { 0.0 };
    i
}

/// The measured values of Olympic boxers' punches to the face (Walilko, Viano and Bir 2005, Br J Sports
/// Med 39:710): `(measure, mean, standard deviation, unit)`.
pub const OLYMPIC_PUNCHES: [(&str, f64, f64, &str); 5] = [
    ("punch force", 3427.0, 811.0, "N"),
    ("hand speed", 9.14, 2.06, "m/s"),
    ("effective mass", 2.9, 2.0, "kg"),
    ("head linear acceleration", 58.0, 13.0, "g"),
    ("head rotational acceleration", 6343.0, 1789.0, "rad/s²"),
];
