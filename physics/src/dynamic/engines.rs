//! The dynamics cross-check (cargo feature `mujoco`): one bout's targets simulated by both engines on the
//! same bodies, their poses and hit impulses compared.
//!
//! The bout runs through [`Physics`] in mode `dynamic` (Rapier), exactly as the env runs it. On every
//! frame the targets its bodies tracked ([`Physics::dynamic_targets`]) are given to MuJoCo's bodies too,
//! so both engines track the same targets, and differ only in what each integrates. Then:
//! - **per joint**: the distance between the joint as Rapier and as MuJoCo simulated it, mean over
//!   frames; and each engine's own tracking error against the targets;
//! - **hits**: every hit Rapier's bout scored has its impulse (the glove's contact impulse over the hit's
//!   window, [`super::impacts`]) measured in both engines over the same window; MuJoCo's simulated poses
//!   are also run through the same hit detector, to count the hits they score, and the hits both engines
//!   scored have each engine's impulse of its own hit compared. Contacts make two simulations of the same
//!   targets part (a glove that grazes a head in one misses it in the other), so the first comparison
//!   mixes that divergence in; the second is the impulse of the same punch landing.

use std::sync::Arc;

use ringside_motion::skeleton::J;
use ringside_motion::Pose;
use serde::Serialize;

use super::impacts::{HitImpact, ImpactTracker};
use super::mujoco_world::MujocoDynamicWorld;
use crate::body::BodyModel;
use crate::correction::Mode;
use crate::error::Result;
use crate::pipeline::{Physics, PhysicsConfig};

/// One hit's impulse in each engine, N·s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HitImpulses {
    /// The frame the hit was scored on (in Rapier's bout).
    pub frame: u64,
    /// The attacker (0 or 1).
    pub attacker: usize,
    /// Rapier's impulse, N·s.
    pub rapier_ns: f64,
    /// MuJoCo's impulse of the same glove over the same window, N·s.
    pub mujoco_ns: f64,
}

impl HitImpulses {
    /// |MuJoCo − Rapier| / Rapier (infinite when Rapier's is 0 and MuJoCo's is not).
    pub fn relative_difference(&self) -> f64 {
        if self.rapier_ns > 0.0 {
            (self.mujoco_ns - self.rapier_ns).abs() / self.rapier_ns
        } else if self.mujoco_ns > 0.0 {
            f64::INFINITY
        } else {
            0.0
        }
    }
}

/// How the two engines agreed over a bout (or, merged, several).
#[derive(Clone, Debug, Default, Serialize)]
pub struct EngineAgreement {
    /// Frames compared.
    pub frames: usize,
    /// Per joint, the summed distance between Rapier's and MuJoCo's simulated joint over the frames,
    /// metres (see [`EngineAgreement::joint_difference_m`]).
    pub joint_difference_sum_m: Vec<f64>,
    /// Over frames, the largest mean (over joints) distance between the engines' poses, metres.
    pub worst_frame_difference_m: f64,
    /// Summed mean tracking error of each engine (Rapier, MuJoCo) over the frames, metres.
    pub tracking_error_sum_m: [f64; 2],
    /// Hits scored on Rapier's simulated poses (the bout's) and on MuJoCo's, by the same detector.
    pub hits: [usize; 2],
    /// Mean residual force of each engine over the frames and fighters, body weights (summed; see
    /// [`EngineAgreement::assist_bw`]).
    pub assist_bw_sum: [f64; 2],
    /// Frames either fighter was down, per engine.
    pub fallen_frames: [usize; 2],
    /// Every Rapier hit's impulse in both engines, over its window.
    pub impulses: Vec<HitImpulses>,
    /// The hits both engines scored (the same attacker and glove, on frames at most
    /// [`SAME_HIT_FRAMES`] apart): each engine's impulse of its own hit.
    pub same_hits: Vec<HitImpulses>,
}

/// Two engines' hits with the same attacker and glove this many frames apart or less are the same hit.
pub const SAME_HIT_FRAMES: u64 = 2;

impl EngineAgreement {
    /// Per joint, the mean distance between the engines' simulated joint, metres.
    pub fn joint_difference_m(&self) -> Vec<f64> {
        self.joint_difference_sum_m.iter().map(|s| s / self.frames.max(1) as f64).collect()
    }

    /// Mean over joints and frames of the distance between the engines' joints, metres.
    pub fn mean_difference_m(&self) -> f64 {
        self.joint_difference_m().iter().sum::<f64>() / J as f64
    }

    /// Each engine's mean tracking error against the targets, metres (Rapier, MuJoCo).
    pub fn tracking_error_m(&self) -> [f64; 2] {
        self.tracking_error_sum_m.map(|s| s / self.frames.max(1) as f64)
    }

    /// Each engine's mean residual force, body weights (Rapier, MuJoCo).
    pub fn assist_bw(&self) -> [f64; 2] {
        self.assist_bw_sum.map(|s| s / self.frames.max(1) as f64)
    }

    /// Of the hits in `hits` with an impulse in Rapier, the share whose MuJoCo impulse is within
    /// `tolerance` (relative) of it.
    pub fn share_within(hits: &[HitImpulses], tolerance: f64) -> f64 {
        let landed: Vec<&HitImpulses> = hits.iter().filter(|h| h.rapier_ns > 0.0).collect();
        if landed.is_empty() {
            return 0.0;
        }
        landed.iter().filter(|h| h.relative_difference() <= tolerance).count() as f64 / landed.len() as f64
    }

    /// The summed impulse of `hits` in each engine, N·s (Rapier, MuJoCo).
    pub fn total_impulse_ns(hits: &[HitImpulses]) -> [f64; 2] {
        hits.iter().fold([0.0, 0.0], |a, h| [a[0] + h.rapier_ns, a[1] + h.mujoco_ns])
    }

    /// Adds another bout's agreement.
    pub fn merge(&mut self, other: &EngineAgreement) {
        if self.joint_difference_sum_m.is_empty() {
            self.joint_difference_sum_m = vec![0.0; J];
        }
        for (a, b) in self.joint_difference_sum_m.iter_mut().zip(&other.joint_difference_sum_m) {
            *a += b;
        }
        self.frames += other.frames;
        self.worst_frame_difference_m = self.worst_frame_difference_m.max(other.worst_frame_difference_m);
        for e in 0..2 {
            self.tracking_error_sum_m[e] += other.tracking_error_sum_m[e];
            self.hits[e] += other.hits[e];
            self.assist_bw_sum[e] += other.assist_bw_sum[e];
            self.fallen_frames[e] += other.fallen_frames[e];
        }
        self.impulses.extend_from_slice(&other.impulses);
        self.same_hits.extend_from_slice(&other.same_hits);
    }
}

/// Runs the bout `frames` (both fighters' controller poses, at `fps`) in mode `dynamic` under `config`,
/// in Rapier and in MuJoCo, and compares them.
pub fn engine_agreement(models: [Arc<BodyModel>; 2], frames: &[[Pose; 2]], fps: f64, config: PhysicsConfig) -> Result<EngineAgreement> {
    let dt = 1.0 / fps;
    let config = PhysicsConfig { mode: Mode::Dynamic, ..config };
    let mut rapier = Physics::new(models[0].clone(), models[1].clone(), config)?;
    // MuJoCo's poses through the same hit detector as a dynamic bout's (touches within the margin).
    let mut detector = Physics::new(models[0].clone(), models[1].clone(), PhysicsConfig { mode: Mode::Detect, touch_within_margin: true, ..config })?;
    let mut mujoco: Option<MujocoDynamicWorld> = None;
    let mut tracker = ImpactTracker::default();
    let mut own_tracker = ImpactTracker::default();
    let mut own_impacts: Vec<HitImpact> = Vec::new();
    let mut out = EngineAgreement { joint_difference_sum_m: vec![0.0; J], ..Default::default() };
    let mut rapier_impacts: Vec<HitImpact> = Vec::new();
    let mut mujoco_impacts: Vec<HitImpact> = Vec::new();
    for (t, poses) in frames.iter().enumerate() {
        let mut simulated = *poses;
        let report = rapier.step(&mut simulated, dt)?;
        let hits = report.hits.clone();
        rapier_impacts.extend_from_slice(&report.impacts);
        let rapier_frame = report.dynamic.clone().unwrap_or_default();
        let targets = *rapier.dynamic_targets().expect("mode dynamic has targets after a step");
        if mujoco.is_none() {
            mujoco = Some(MujocoDynamicWorld::new(models.clone(), config.dynamic, &config.ring, &targets)?);
        }
        let mj = mujoco.as_mut().expect("built above");
        let mut mj_poses = targets;
        let mj_frame = mj.step(&targets, dt, &mut mj_poses)?.clone();
        tracker.push(t as u64, &hits, &mj_frame, mj.glove_speeds_mps(), &mut mujoco_impacts);
        out.hits[0] += hits.len();
        let mut detected = mj_poses;
        let own_hits = detector.step(&mut detected, dt)?.hits.clone();
        out.hits[1] += own_hits.len();
        own_tracker.push(t as u64, &own_hits, &mj_frame, mj.glove_speeds_mps(), &mut own_impacts);
        let mut frame_sum = 0.0;
        for f in 0..2 {
            for j in 0..J {
                let d = (simulated[f].positions[j] - mj_poses[f].positions[j]).length();
                out.joint_difference_sum_m[j] += d / 2.0;
                frame_sum += d / (2 * J) as f64;
            }
        }
        out.worst_frame_difference_m = out.worst_frame_difference_m.max(frame_sum);
        for (e, fr) in [&rapier_frame, &mj_frame].into_iter().enumerate() {
            out.tracking_error_sum_m[e] += (fr.tracking_error_m[0] + fr.tracking_error_m[1]) / 2.0;
            out.assist_bw_sum[e] += (fr.assist_fraction_bw[0] + fr.assist_fraction_bw[1]) / 2.0;
            out.fallen_frames[e] += (fr.fallen[0] || fr.fallen[1]) as usize;
        }
        out.frames += 1;
    }
    rapier_impacts.extend(rapier.flush_impacts());
    mujoco_impacts.extend(tracker.flush());
    own_impacts.extend(own_tracker.flush());
    for r in &rapier_impacts {
        let same = own_impacts.iter().find(|m| m.attacker == r.attacker && m.hand == r.hand && m.frame.abs_diff(r.frame) <= SAME_HIT_FRAMES);
        if let Some(m) = same {
            out.same_hits.push(HitImpulses { frame: r.frame, attacker: r.attacker, rapier_ns: r.impulse_ns, mujoco_ns: m.impulse_ns });
        }
    }
    for r in &rapier_impacts {
        let m = mujoco_impacts.iter().find(|m| m.frame == r.frame && m.attacker == r.attacker && m.hand == r.hand);
        out.impulses.push(HitImpulses { frame: r.frame, attacker: r.attacker, rapier_ns: r.impulse_ns, mujoco_ns: m.map_or(0.0, |m| m.impulse_ns) });
    }
    Ok(out)
}
