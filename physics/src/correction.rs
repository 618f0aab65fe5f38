//! Correction of the proposed poses (mode `resolve`): penetration removed by moving the arms (two-bone IK,
//! or a swing about the shoulder) and by separating the fighters' roots, and a landed hit's push-back.
//!
//! # Penetration
//!
//! Rounds of *fix, re-query* until the deepest pair is within the tolerance (default 1 cm). Each pair
//! deeper than the tolerance is linearised as a constraint on the frame's total moves, "remove the depth
//! down to half the tolerance" (the slack absorbs the linearisation); a pair stays in the set for the rest
//! of the frame and is re-linearised from every new query, so a later move cannot push it back in. The
//! moves that satisfy all the constraints are found by projections onto their half-spaces (Gauss-Seidel),
//! starting from the moves already made. The variables:
//!
//! * **Arm contacts** — a glove, forearm or upper-arm capsule on either side (`BodyPart::is_ik_arm`), "arm
//!   against anything": the arm is moved back out along the contact normal (fighter A's against it, B's
//!   along it; half each when two arms meet). A glove or forearm contact moves the *wrist* (by the missing
//!   depth, divided by the contact's parameter along the forearm, ≥ 0.5, for a forearm contact), solved by
//!   [`solve_arm_ik`]; an upper-arm contact moves the *elbow* (divided by its parameter along the upper
//!   arm, ≥ 0.3) by swinging the whole arm about the shoulder ([`swing_arm`]). At most
//!   [`MAX_ARM_STEP_M`] per round.
//! * **Root separation** — every other contact (torso, pelvis, head, neck, legs), and, from round
//!   [`IK_ITERATIONS`] on, the arm contacts as well (interlocked arms can need both): the fighters are moved
//!   apart horizontally along the horizontal part of the normal, its share floored at
//!   [`MIN_HORIZONTAL_SHARE`] (a vertical normal asks for at most 1/0.35 ≈ 2.9 × the depth sideways). The
//!   relative move is split by mass: A moves by `−Δ · m_B / (m_A + m_B)`, B by `Δ · m_A / (m_A + m_B)`,
//!   except that a fighter leaning on the ropes is not moved out through them: the other takes the whole
//!   move along that axis ([`crate::ropes`]).
//! * After [`MAX_ITERATIONS`] rounds, a last resort for the rare infeasible case: the fighters are pushed
//!   apart along the line between their roots by the remaining depth per round (up to
//!   [`FALLBACK_ITERATIONS`] rounds), which always separates two bounded bodies.
//!
//! The inner rounds re-query with the exact f64 capsule test ([`crate::contacts::exact_contacts`], a few
//! µs cheaper than a Rapier step); once they say "done", Rapier is queried on the final poses and the loop
//! goes on if Rapier disagrees, so the reported `penetration_after` (Rapier's) is within the tolerance
//! whenever the correction converged.
//!
//! # Push-back
//!
//! A hit adds to the defender a horizontal velocity along the hit normal of
//! `min(gain · impulse / m_defender, max_speed)` (defaults: gain 1, i.e. the whole impulse goes into the
//! body; cap 1 m/s; a 10 N·s hit on a 75 kg fighter gives 0.13 m/s). The push velocity is capped at
//! `max_speed` (its part out through a rope the defender leans on is stopped), and decays as
//! `exp(−t / τ)` (τ = 0.2 s): each frame the defender's root (all joints) moves by the exact integral
//! `v τ (1 − e^{−dt/τ})` and `v` is multiplied by `e^{−dt/τ}`, until it falls below [`MIN_PUSH_SPEED_MPS`].
//! A push-back of velocity v moves the defender about `v τ` in total (2.6 cm for the
//! 10 N·s hit), provided the controller continues from the corrected pose (as the bout loop does); a
//! replayed capture that ignores the correction only sees each frame's share. The state is carried between
//! frames.

use glam::DVec3;
use ringside_motion::rotation::shortest_arc;
use ringside_motion::skeleton::HIPS;
use ringside_motion::Pose;
use serde::Serialize;

use crate::body::{BodyModel, Hand, ELBOW_JOINTS, HAND_CAPSULES, SHOULDER_JOINTS, UPPER_ARM_CAPSULES, WRIST_JOINTS};
use crate::contacts::{exact_contacts, Ring};
use crate::hits::Hit;
use crate::ropes::RopeHold;
use crate::world::{Contact, ContactWorld};

/// Most query-and-fix rounds per frame.
pub const MAX_ITERATIONS: usize = 12;
/// Rounds on which arm contacts are fixed by moving the arm only (later rounds also separate the roots).
pub const IK_ITERATIONS: usize = 3;
/// Each fix aims at this fraction of the tolerance.
pub const TARGET_FRACTION: f64 = 0.5;
/// A push-back slower than this (m/s) stops (under 0.2 mm per frame at 30 fps).
pub const MIN_PUSH_SPEED_MPS: f64 = 0.005;
/// Least horizontal share of a normal used to turn a depth into a horizontal move.
pub const MIN_HORIZONTAL_SHARE: f64 = 0.35;
/// Most an arm's wrist or elbow is moved per round, metres.
pub const MAX_ARM_STEP_M: f64 = 0.1;
/// Most projection sweeps over the constraints per round.
pub const PROJECTION_SWEEPS: usize = 32;
/// Rounds of the last-resort separation along the line between the roots, after [`MAX_ITERATIONS`].
pub const FALLBACK_ITERATIONS: usize = 20;

/// What the physics does each frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum Mode {
    /// Skip physics: poses pass through, the report is empty.
    Off,
    /// Report contacts, penetration, hits, floor and ring; change nothing.
    Detect,
    /// Report, then correct the poses (the default).
    #[default]
    Resolve,
    /// Simulate: each fighter is an articulated body with mass that tracks its pose with PD motors and a
    /// capped root assist ([`crate::dynamic`]); the simulated poses replace the proposed ones, and the
    /// report is on them.
    Dynamic,
}

impl Mode {
    /// Lower-case name, as the CLI and the config take it.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Off => "off",
            Mode::Detect => "detect",
            Mode::Resolve => "resolve",
            Mode::Dynamic => "dynamic",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "off" => Ok(Mode::Off),
            "detect" => Ok(Mode::Detect),
            "resolve" => Ok(Mode::Resolve),
            "dynamic" => Ok(Mode::Dynamic),
            _ => Err(format!("unknown physics mode `{s}` (expected off, detect, resolve or dynamic)")),
        }
    }
}

/// Result of [`solve_arm_ik`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOutcome {
    /// Whether the wrist reached the target (false: clamped to the arm's reach).
    pub reached: bool,
    /// Distance the wrist moved, metres.
    pub wrist_moved_m: f64,
}

/// Analytic two-bone IK on one arm: moves the wrist (joint 8/12) to `target` (clamped to the arm's reach),
/// the shoulder (joint 6/10) fixed and the elbow (7/11) kept in the plane of shoulder, target and old elbow.
///
/// Positions and global rotations of the upper arm, forearm and hand joints are updated consistently: the
/// upper arm and the forearm are turned by the shortest arcs taking their bones onto the new ones, and the
/// hand keeps its orientation relative to the forearm. Bone lengths are unchanged (to rounding). The pose's
/// other joints are untouched.
pub fn solve_arm_ik(pose: &mut Pose, hand: Hand, target: DVec3) -> IkOutcome {
    let h = hand.index();
    let (sj, ej, wj) = (SHOULDER_JOINTS[h], ELBOW_JOINTS[h], WRIST_JOINTS[h]);
    let s = pose.positions[sj];
    let e = pose.positions[ej];
    let w = pose.positions[wj];
    let l1 = (e - s).length();
    let l2 = (w - e).length();
    if l1 <= 1e-9 || l2 <= 1e-9 {
        return IkOutcome { reached: false, wrist_moved_m: 0.0 };
    }
    let to = target - s;
    let dist = to.length();
    let u = if dist > 1e-12 { to / dist } else { (w - s).try_normalize().unwrap_or(DVec3::Y) };
    // Reach: keep a hair inside the workspace so the elbow angle stays well defined.
    let eps = 1e-6 * (l1 + l2);
    let lo = (l1 - l2).abs() + eps;
    let hi = l1 + l2 - eps;
    let d = dist.clamp(lo, hi);
    let reached = (d - dist).abs() < 1e-12;
    // Bend direction: the old elbow's offset perpendicular to the new shoulder-wrist line; for a (nearly)
    // straight arm, downwards (an elbow drops when a straight arm bends); re-orthogonalised, since a tiny
    // perpendicular part is mostly rounding.
    let perp = |x: DVec3| x - u * x.dot(u);
    let old = perp(e - s);
    let v = if old.length() > 1e-4 * l1 { old } else { perp(DVec3::NEG_Y) };
    let v = v.try_normalize().unwrap_or_else(|| u.any_orthonormal_vector());
    let v = perp(v).normalize();
    let a = (l1 * l1 - l2 * l2 + d * d) / (2.0 * d);
    let hgt = (l1 * l1 - a * a).max(0.0).sqrt();
    let e_new = s + u * a + v * hgt;
    let w_new = s + u * d;
    let q1 = shortest_arc(e - s, e_new - s);
    let q2 = shortest_arc(q1 * (w - e), w_new - e_new);
    let q21 = q2 * q1;
    pose.rotations[sj] = q1 * pose.rotations[sj];
    pose.rotations[ej] = q21 * pose.rotations[ej];
    pose.rotations[wj] = q21 * pose.rotations[wj];
    pose.positions[ej] = e_new;
    pose.positions[wj] = w_new;
    IkOutcome { reached, wrist_moved_m: (w_new - w).length() }
}

/// Parameters of the correction (from [`crate::PhysicsConfig`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrectionParams {
    /// Penetration depth left after correction, metres.
    pub tolerance_m: f64,
    /// Fraction of a hit's impulse turned into the defender's push-back momentum (0 disables push-back).
    pub push_back_gain: f64,
    /// Cap of the push-back speed, m/s.
    pub push_back_max_speed_mps: f64,
    /// Decay time constant of the push-back velocity, s.
    pub push_back_tau_s: f64,
    /// The ring whose ropes hold a fighter that leans on them (see [`crate::ropes`]); `None`: no ropes.
    pub ropes: Option<Ring>,
}

/// What the correction did on one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct CorrectionStats {
    /// Query-and-fix rounds run.
    pub iterations: usize,
    /// Whether the deepest pair ended within the tolerance.
    pub converged: bool,
    /// Arm IK solves.
    pub ik_solves: usize,
    /// Total horizontal distance the fighters were moved apart (relative), metres.
    pub separation_m: f64,
    /// Push-back displacement of each fighter this frame, metres.
    pub push_back_m: [f64; 2],
    /// Push-back speed of each fighter after this frame, m/s.
    pub push_speed_mps: [f64; 2],
    /// How far the ropes moved each fighter back inside this frame, metres ([`crate::ropes`]).
    pub rope_m: [f64; 2],
}

/// Correction state carried between frames (the push-back velocities) and its scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct Corrector {
    push_velocity: [DVec3; 2],
    scratch: Vec<Contact>,
    /// The linearised contacts of the current frame.
    constraints: Vec<Constraint>,
}

impl Corrector {
    /// A corrector with no push-back velocity yet (the start of a bout).
    pub fn new() -> Corrector {
        Corrector { push_velocity: [DVec3::ZERO; 2], scratch: Vec::with_capacity(64), constraints: Vec::with_capacity(32) }
    }

    /// Forgets the push-back state.
    pub fn reset(&mut self) {
        self.push_velocity = [DVec3::ZERO; 2];
    }

    /// Current push-back velocity of each fighter.
    pub fn push_velocity(&self) -> [DVec3; 2] {
        self.push_velocity
    }

    /// Adds this frame's hits to the push-back velocities and moves both fighters by this frame's share.
    /// Returns each fighter's displacement length.
    pub fn push_back(&mut self, hits: &[Hit], models: [&BodyModel; 2], poses: &mut [Pose; 2], dt_s: f64, p: &CorrectionParams) -> [f64; 2] {
        for hit in hits {
            let d = hit.defender();
            let Some(dir) = DVec3::new(hit.normal.x, 0.0, hit.normal.z).try_normalize() else { continue };
            let dv = (p.push_back_gain * hit.impulse_ns / models[d].total_mass_kg).min(p.push_back_max_speed_mps);
            self.push_velocity[d] += dir * dv;
        }
        let decay = (-dt_s / p.push_back_tau_s).exp();
        let mut moved = [0.0; 2];
        let hold = match p.ropes {
            Some(ring) if self.push_velocity != [DVec3::ZERO; 2] => {
                RopeHold::of(&ring, models, &[models[0].placed(&poses[0]), models[1].placed(&poses[1])])
            }
            _ => RopeHold::default(),
        };
        for f in 0..2 {
            // The rope a pushed fighter leans on stops the push's outward part.
            let mut v = hold.clamp(f, self.push_velocity[f]);
            if v == DVec3::ZERO {
                self.push_velocity[f] = v;
                continue;
            }
            let speed = v.length();
            if speed > p.push_back_max_speed_mps {
                v *= p.push_back_max_speed_mps / speed;
            }
            let disp = v * (p.push_back_tau_s * (1.0 - decay));
            translate(&mut poses[f], disp);
            moved[f] = disp.length();
            v *= decay;
            self.push_velocity[f] = if v.length() < MIN_PUSH_SPEED_MPS { DVec3::ZERO } else { v };
        }
        moved
    }

    /// Removes penetration deeper than the tolerance (see the module doc). `initial` are the contacts of the
    /// current `poses` if already known, as the world's last query found them (saves a query). Leaves the world holding the corrected poses and
    /// their contacts ([`ContactWorld::last_contacts`]).
    pub fn resolve(&mut self, world: &mut ContactWorld, poses: &mut [Pose; 2], initial: Option<&[Contact]>, p: &CorrectionParams) -> CorrectionStats {
        let mut stats = CorrectionStats::default();
        let mut contacts = std::mem::take(&mut self.scratch);
        let mut cons = std::mem::take(&mut self.constraints);
        contacts.clear();
        cons.clear();
        match initial {
            Some(c) => contacts.extend_from_slice(c),
            None => contacts.extend_from_slice(world.contacts(&poses[0], &poses[1])),
        }
        // The world now holds the capsules of `poses` (the caller's query, or the one above).
        let hold = match p.ropes {
            Some(ring) => RopeHold::of(&ring, [&*world.models()[0], &*world.models()[1]], world.segments()),
            None => RopeHold::default(),
        };
        let masses = [world.models()[0].total_mass_kg, world.models()[1].total_mass_kg];
        let share = [masses[1] / (masses[0] + masses[1]), masses[0] / (masses[0] + masses[1])];
        let tol = p.tolerance_m;
        let target = tol * TARGET_FRACTION;
        let origin = [poses[0].positions[HIPS], poses[1].positions[HIPS]];
        // Moves applied so far this frame, per variable (see `Var`).
        let mut applied = [DVec3::ZERO; N_VARS];
        let mut total = [DVec3::ZERO; N_VARS];
        // Whether `contacts` came from the f64 inner query (true) or from Rapier.
        let mut exact = false;
        loop {
            let deepest = contacts.iter().map(|c| c.depth_m).fold(f64::NEG_INFINITY, f64::max);
            if deepest <= tol {
                if exact {
                    // Inner rounds say done: confirm with Rapier (what the report shows), go on if it disagrees.
                    contacts.clear();
                    contacts.extend_from_slice(world.contacts(&poses[0], &poses[1]));
                    exact = false;
                    continue;
                }
                stats.converged = true;
                break;
            }
            if stats.iterations == MAX_ITERATIONS + FALLBACK_ITERATIONS {
                break;
            }
            if stats.iterations >= MAX_ITERATIONS {
                // Fallback: push the fighters apart along the line between their roots until clear.
                let across = horizontal(poses[1].positions[HIPS] - poses[0].positions[HIPS]).try_normalize().unwrap_or(DVec3::Z);
                let [da, db] = hold.split(across * (deepest - target + 0.005), share);
                translate(&mut poses[0], da);
                translate(&mut poses[1], db);
                stats.iterations += 1;
                requery(world, poses, &mut contacts, &mut exact);
                continue;
            }
            let roots_too = stats.iterations >= IK_ITERATIONS;
            let across = horizontal(poses[1].positions[HIPS] - poses[0].positions[HIPS]).try_normalize().unwrap_or(DVec3::Z);
            // (Re)linearise every contact as constraints on the frame's total moves: a pair deeper than the
            // tolerance enters the set, a pair already in it is updated whatever its depth, so a later move
            // cannot push it back in.
            for c in contacts.iter() {
                let key = (c.capsule_a, c.capsule_b);
                let arms = [(0, c.capsule_a, c.param_a, -c.normal), (1, c.capsule_b, c.param_b, c.normal)].map(|(f, capsule, param, dir)| {
                    BodyModel::arm_of(capsule).filter(|_| world.models()[f].part(capsule).is_ik_arm()).map(|hand| {
                        let h = hand.index();
                        let (var, reach) = if capsule == UPPER_ARM_CAPSULES[h] {
                            (Var::elbow(f, h), param.max(0.3))
                        } else if capsule == HAND_CAPSULES[h] {
                            (Var::wrist(f, h), 1.0)
                        } else {
                            (Var::wrist(f, h), param.max(0.5))
                        };
                        (var, dir * reach)
                    })
                });
                let n_arms = arms.iter().flatten().count();
                let mut rows = [None; 3];
                for (k, arm) in arms.iter().enumerate() {
                    if let Some((var, g)) = arm {
                        rows[k] = Some((*var, *g, (c.depth_m - target) / n_arms as f64));
                    }
                }
                if n_arms == 0 || roots_too {
                    let n_h = match horizontal(c.normal) {
                        h if h.length_squared() >= MIN_HORIZONTAL_SHARE * MIN_HORIZONTAL_SHARE => h,
                        h => h.try_normalize().unwrap_or(across) * MIN_HORIZONTAL_SHARE,
                    };
                    rows[2] = Some((Var::ROOT, n_h, c.depth_m - target));
                }
                for (k, row) in rows.iter().enumerate() {
                    let Some((var, g, need)) = *row else { continue };
                    let need = need + applied[var.0].dot(g);
                    match cons.iter_mut().find(|x| x.key == key && x.slot == k as u8) {
                        Some(x) => (x.g, x.need) = (g, need),
                        None if c.depth_m > tol => cons.push(Constraint { key, slot: k as u8, var, g, need }),
                        None => {}
                    }
                }
            }
            // Projections onto the constraints' half-spaces (Gauss-Seidel), from the moves so far.
            total.copy_from_slice(&applied);
            for _ in 0..PROJECTION_SWEEPS {
                let mut worst = 0.0f64;
                for x in cons.iter() {
                    let deficit = x.need - total[x.var.0].dot(x.g);
                    if deficit > 0.0 {
                        total[x.var.0] += x.g * (deficit / x.g.length_squared());
                        worst = worst.max(deficit);
                    }
                }
                if worst < 1e-9 {
                    break;
                }
            }
            // An arm moves at most MAX_ARM_STEP_M per round (a large linearised move would swing it through).
            for v in 1..N_VARS {
                let d = total[v] - applied[v];
                let len = d.length();
                if len > MAX_ARM_STEP_M {
                    total[v] = applied[v] + d * (MAX_ARM_STEP_M / len);
                }
            }
            for (f, pose) in poses.iter_mut().enumerate() {
                for hand in Hand::BOTH {
                    let h = hand.index();
                    let e = Var::elbow(f, h).0;
                    let de = total[e] - applied[e];
                    if de != DVec3::ZERO {
                        swing_arm(pose, hand, de);
                        stats.ik_solves += 1;
                    }
                    let w = Var::wrist(f, h).0;
                    let dw = total[w] - applied[w];
                    if dw != DVec3::ZERO {
                        let wrist = pose.positions[WRIST_JOINTS[h]];
                        solve_arm_ik(pose, hand, wrist + dw);
                        stats.ik_solves += 1;
                    }
                }
            }
            let r = Var::ROOT.0;
            let step = total[r] - applied[r];
            if step != DVec3::ZERO {
                let [da, db] = hold.split(step, share);
                translate(&mut poses[0], da);
                translate(&mut poses[1], db);
            }
            applied.copy_from_slice(&total);
            stats.iterations += 1;
            requery(world, poses, &mut contacts, &mut exact);
        }
        if exact {
            // Out of rounds on an inner query: leave the world (and the report) on the final poses.
            world.contacts(&poses[0], &poses[1]);
        }
        let moved = [poses[0].positions[HIPS] - origin[0], poses[1].positions[HIPS] - origin[1]];
        stats.separation_m = horizontal(moved[1] - moved[0]).length();
        self.scratch = contacts;
        self.constraints = cons;
        stats.push_speed_mps = [self.push_velocity[0].length(), self.push_velocity[1].length()];
        stats
    }
}

/// A correction variable: the relative root move of B against A, or the move of one arm's wrist (IK) or
/// elbow (swing about the shoulder), per fighter and hand.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Var(usize);

const N_VARS: usize = 9;

impl Var {
    const ROOT: Var = Var(0);
    fn wrist(f: usize, h: usize) -> Var {
        Var(1 + 4 * f + h)
    }
    fn elbow(f: usize, h: usize) -> Var {
        Var(3 + 4 * f + h)
    }
}

/// One linearised contact: `total[var] · g ≥ need` (the contact's depth is removed down to the target
/// once the variable's total move this frame satisfies it).
#[derive(Clone, Copy, Debug)]
struct Constraint {
    key: (usize, usize),
    /// 0: fighter A's arm, 1: fighter B's arm, 2: the roots.
    slot: u8,
    var: Var,
    g: DVec3,
    need: f64,
}

/// Swings a whole arm (upper arm, forearm and hand, rigidly: the elbow angle is kept) about the shoulder
/// joint so that the elbow moves by `elbow_delta` (its part perpendicular to the upper arm; the bone keeps
/// its length). Positions and global rotations of joints 7/11 and 8/12 and the rotation of 6/10 are updated.
pub fn swing_arm(pose: &mut Pose, hand: Hand, elbow_delta: DVec3) {
    let h = hand.index();
    let (sj, ej, wj) = (SHOULDER_JOINTS[h], ELBOW_JOINTS[h], WRIST_JOINTS[h]);
    let s = pose.positions[sj];
    let upper = pose.positions[ej] - s;
    let q = shortest_arc(upper, upper + elbow_delta);
    for j in [sj, ej, wj] {
        pose.rotations[j] = q * pose.rotations[j];
    }
    for j in [ej, wj] {
        pose.positions[j] = s + q * (pose.positions[j] - s);
    }
}

/// The contacts of the current poses from the exact f64 query (inner rounds); `exact` records it.
fn requery(world: &ContactWorld, poses: &[Pose; 2], contacts: &mut Vec<Contact>, exact: &mut bool) {
    let models = world.models();
    let segs = [models[0].placed(&poses[0]), models[1].placed(&poses[1])];
    exact_contacts([&*models[0], &*models[1]], &segs, world.margin_m(), contacts);
    *exact = true;
}

#[inline]
fn horizontal(v: DVec3) -> DVec3 {
    DVec3::new(v.x, 0.0, v.z)
}

fn translate(pose: &mut Pose, d: DVec3) {
    for p in &mut pose.positions {
        *p += d;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{guard_pose, jab_pose, test_skeleton};
    use ringside_motion::skeleton::{parent, J};

    fn bone_lengths(p: &Pose) -> [f64; J] {
        let mut out = [0.0; J];
        for j in 1..J {
            out[j] = (p.positions[j] - p.positions[parent(j).unwrap()]).length();
        }
        out
    }

    #[test]
    fn ik_reaches_keeps_lengths_and_stays_a_consistent_pose() {
        let skel = test_skeleton();
        let start = guard_pose(&skel, DVec3::new(0.2, 0.0, -0.1), 0.7);
        let local_hand = start.rotations[7].transpose() * start.rotations[8];
        let s = start.positions[6];
        for (k, off) in [DVec3::new(0.1, -0.2, 0.3), DVec3::new(-0.2, 0.15, 0.25), DVec3::new(0.3, 0.0, 0.35)].into_iter().enumerate() {
            let target = s + off;
            let mut pose = start;
            let out = solve_arm_ik(&mut pose, Hand::Left, target);
            assert!(out.reached, "case {k}");
            let (a, b) = (bone_lengths(&start), bone_lengths(&pose));
            for j in 1..J {
                assert!((a[j] - b[j]).abs() < 1e-9, "case {k}: bone {j} changed by {}", a[j] - b[j]);
            }
            if out.reached {
                assert!((pose.positions[8] - target).length() < 1e-9, "case {k}");
            }
            // Positions follow from the new rotations and the skeleton's offsets (a valid FK pose).
            let again = ringside_motion::Skeleton::measure(&pose);
            for j in 1..J {
                assert!((again.offsets[j] - skel.offsets[j]).length() < 1e-9, "case {k}: offset {j}");
            }
            // The hand keeps its orientation relative to the forearm; rotations stay orthonormal.
            let rel = pose.rotations[7].transpose() * pose.rotations[8];
            assert!(rel.abs_diff_eq(local_hand, 1e-9), "case {k}");
            for j in [6, 7, 8] {
                let r = pose.rotations[j];
                assert!((r.transpose() * r).abs_diff_eq(glam::DMat3::IDENTITY, 1e-9) && (r.determinant() - 1.0).abs() < 1e-9);
            }
            for j in (0..J).filter(|j| ![7, 8].contains(j)) {
                assert_eq!(pose.positions[j], start.positions[j], "case {k}: joint {j} moved");
            }
        }
        // Out of reach: clamped, still valid.
        let mut pose = start;
        let out = solve_arm_ik(&mut pose, Hand::Right, DVec3::new(-3.0, 1.5, 0.0));
        assert!(!out.reached);
        let b = bone_lengths(&pose);
        let a = bone_lengths(&start);
        assert!((11..=12).all(|j| (a[j] - b[j]).abs() < 1e-9));
    }

    #[test]
    fn push_back_decays_and_integrates_to_v_tau() {
        let skel = test_skeleton();
        let model = BodyModel::new(&skel);
        let mut poses = [jab_pose(&skel, DVec3::ZERO, 0.0, DVec3::Z), guard_pose(&skel, DVec3::new(0.0, 0.0, 1.0), std::f64::consts::PI)];
        let start = poses;
        let p = CorrectionParams { tolerance_m: 0.01, push_back_gain: 1.0, push_back_max_speed_mps: 1.0, push_back_tau_s: 0.2, ropes: None };
        let hit = Hit {
            attacker: 0,
            hand: Hand::Left,
            target: crate::hits::Target { region: crate::body::Region::Head, part: crate::body::BodyPart::Head, capsule: 20 },
            closing_speed_mps: 6.0,
            effective_mass_kg: 1.25,
            impulse_ns: 7.5,
            depth_m: 0.01,
            point: DVec3::ZERO,
            normal: DVec3::new(0.0, 0.6, 0.8),
            frame: 0,
        };
        let mut c = Corrector::new();
        let dt = 1.0 / 30.0;
        c.push_back(&[hit], [&model, &model], &mut poses, dt, &p);
        for _ in 0..200 {
            c.push_back(&[], [&model, &model], &mut poses, dt, &p);
        }
        let v0 = 7.5 / 75.0;
        let moved = poses[1].positions[0] - start[1].positions[0];
        // v0 τ, less the tail below the stopping speed (at most MIN_PUSH_SPEED_MPS · τ).
        assert!(moved.x == 0.0 && moved.y == 0.0, "{moved:?}");
        assert!(moved.z <= v0 * 0.2 && moved.z >= (v0 - MIN_PUSH_SPEED_MPS) * 0.2, "{moved:?}");
        assert_eq!(poses[0], start[0]);
        assert_eq!(c.push_velocity()[1], DVec3::ZERO);

        // The same hit on a defender with its back on the +z ropes: the ropes stop the push.
        let mut poses = [jab_pose(&skel, DVec3::new(0.0, 0.0, 1.35), 0.0, DVec3::Z), guard_pose(&skel, DVec3::new(0.0, 0.0, 2.35), std::f64::consts::PI)];
        let start = poses;
        let roped = CorrectionParams { ropes: Some(Ring::default()), ..p };
        let mut c = Corrector::new();
        c.push_back(&[hit], [&model, &model], &mut poses, dt, &roped);
        assert_eq!(poses, start, "a defender on the ropes must not be pushed through them");
        assert_eq!(c.push_velocity()[1], DVec3::ZERO);
    }

    #[test]
    fn mode_parses() {
        assert_eq!("detect".parse::<Mode>(), Ok(Mode::Detect));
        assert_eq!("dynamic".parse::<Mode>(), Ok(Mode::Dynamic));
        let err = "kinematic".parse::<Mode>().unwrap_err();
        assert!(err.contains("kinematic") && err.contains("dynamic"), "{err}");
    }
}
