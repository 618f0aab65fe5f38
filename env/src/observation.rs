//! The observation of one fighter: a flat float32 vector, everything in the fighter's own root frame.
//!
//! | offset | length | content |
//! |---|---|---|
//! | 0 | 256 | own agent feature of the last frame (Eq. 2: 21 × [pos, rot6D, vel], r_off, r_dir), raw units (m, m/s) |
//! | 256 | 252 | opponent feature (Eq. 3) in the own root frame |
//! | 508 | 5 | root info R (Eq. 5): [distance to the ring centre, own root in the opponent's previous root frame (x, z, sin, cos)] |
//! | 513 | 8 | contact and hit summary of the last step: penetrating pairs, max depth (m), hits landed, hits received, blocks made, impulse landed (N·s), impulse received (N·s), 1 if corrected |
//! | 521 | 4 | ring: own root x and z over the ring's half side, distance to the nearest rope (m), 1 if outside |
//! | 525 | 1 | time: frames elapsed over max_frames |
//!
//! By default (`EnvConfig::normalize_observations`) each element is then standardised with the bundled
//! statistics, `(x − mean) / std`, and clipped to ±[`OBS_CLIP`]. The statistics
//! (`assets/observation_stats.json`, compiled in) are the mean and standard deviation of every element over
//! the bouts listed in that file's `fitted_on` (both fighters' raw observations), each standard deviation
//! floored at [`STD_FLOOR`]; `cargo run --release -p ringside-env --example fit_observation_stats` fits them
//! again. The raw values stay available (`Env::raw_observations`, or `normalize_observations` off).

use std::sync::OnceLock;

use glam::DVec3;
use serde::{Deserialize, Serialize};
use ringside_motion::features::{agent_feature, opponent_feature, root_info, velocities, AGENT_DIM, OPPONENT_DIM, ROOT_INFO_DIM};
use ringside_motion::root::root_frame;

use crate::fighter::Fighter;

/// Offset of the contact and hit summary in an observation.
pub const CONTACT_OFFSET: usize = AGENT_DIM + OPPONENT_DIM + ROOT_INFO_DIM;
/// Length of the contact and hit summary.
pub const CONTACT_DIM: usize = 8;
/// Offset of the ring block in an observation.
pub const RING_OFFSET: usize = CONTACT_OFFSET + CONTACT_DIM;
/// Length of the ring block.
pub const RING_DIM: usize = 4;
/// Offset of the time element in an observation.
pub const TIME_OFFSET: usize = RING_OFFSET + RING_DIM;
/// Length of one fighter's observation.
pub const OBS_DIM: usize = TIME_OFFSET + 1;

/// Normalised observations are clipped to ±this (a raw value this many standard deviations out is as
/// informative clipped, and a policy's input stays bounded).
pub const OBS_CLIP: f32 = 10.0;
/// The smallest standard deviation an element is divided by.
pub const STD_FLOOR: f32 = 1e-3;

/// Per-element statistics of raw observations (length [`OBS_DIM`] each).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObservationStats {
    /// What the statistics were measured on (bouts, controllers, frames).
    pub fitted_on: String,
    /// Mean of each observation element.
    pub mean: Vec<f32>,
    /// Standard deviation of each observation element, floored at [`STD_FLOOR`].
    pub std: Vec<f32>,
}

impl ObservationStats {
    /// Mean and floored standard deviation of `rows` (each of length `dim`), in f64.
    pub fn fit<'a>(rows: impl Iterator<Item = &'a [f32]>, dim: usize, fitted_on: String) -> ObservationStats {
        let (mut n, mut sum, mut sq) = (0usize, vec![0f64; dim], vec![0f64; dim]);
        for r in rows {
            n += 1;
            for k in 0..dim {
                sum[k] += r[k] as f64;
                sq[k] += (r[k] as f64) * (r[k] as f64);
            }
        }
        let n = n.max(1) as f64;
        let mean: Vec<f32> = sum.iter().map(|s| (s / n) as f32).collect();
        let std = sum.iter().zip(&sq).map(|(s, q)| (((q / n) - (s / n) * (s / n)).max(0.0).sqrt() as f32).max(STD_FLOOR)).collect();
        ObservationStats { fitted_on, mean, std }
    }

    /// Standardises and clips one observation in place.
    pub fn normalize(&self, obs: &mut [f32]) {
        for ((x, m), s) in obs.iter_mut().zip(&self.mean).zip(&self.std) {
            *x = ((*x - m) / s).clamp(-OBS_CLIP, OBS_CLIP);
        }
    }
}

/// The bundled statistics (compiled in, so they travel with the library).
pub fn observation_stats() -> &'static ObservationStats {
    static STATS: OnceLock<ObservationStats> = OnceLock::new();
    STATS.get_or_init(|| {
        let stats: ObservationStats =
            serde_json::from_str(include_str!("../../assets/observation_stats.json")).expect("assets/observation_stats.json is valid (a unit test checks it)");
        stats
    })
}

/// The per-fighter figures of the last step that enter the observation and the reward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepContact {
    /// Penetrating capsule pairs the fighter is in.
    pub penetrating_pairs: f32,
    /// Deepest penetration of those pairs, metres.
    pub max_depth_m: f32,
    /// Hits the fighter landed.
    pub hits_landed: f32,
    /// Hits the fighter received.
    pub hits_received: f32,
    /// Blocks the fighter made.
    pub blocks: f32,
    /// Impulse of the hits landed, N·s.
    pub impulse_landed_ns: f32,
    /// Impulse of the hits received, N·s.
    pub impulse_received_ns: f32,
    /// Whether the physics corrected the fighter's pose.
    pub corrected: bool,
}

/// Writes fighter `own`'s observation against `opp` into `out` (length [`OBS_DIM`]).
#[allow(clippy::too_many_arguments)]
pub fn write_observation(
    out: &mut [f32],
    own: &Fighter,
    opp: &Fighter,
    centre: DVec3,
    contact: &StepContact,
    ring_half_m: f64,
    time_fraction: f64,
    fps: f64,
) {
    // Root frames derived from the corrected poses, as the training features are (spec §2.1).
    let own_root = root_frame(own.pose());
    let own_vel = velocities(&own.previous, own.pose(), fps);
    out[..AGENT_DIM].copy_from_slice(&agent_feature(&root_frame(&own.previous), &own_root, own.pose(), &own_vel));
    let opp_vel = velocities(&opp.previous, opp.pose(), fps);
    out[AGENT_DIM..AGENT_DIM + OPPONENT_DIM].copy_from_slice(&opponent_feature(&own_root, opp.pose(), &opp_vel));
    out[AGENT_DIM + OPPONENT_DIM..CONTACT_OFFSET].copy_from_slice(&root_info(&own_root, &root_frame(&opp.previous), centre));
    let c = contact;
    out[CONTACT_OFFSET..RING_OFFSET].copy_from_slice(&[
        c.penetrating_pairs,
        c.max_depth_m,
        c.hits_landed,
        c.hits_received,
        c.blocks,
        c.impulse_landed_ns,
        c.impulse_received_ns,
        c.corrected as u8 as f32,
    ]);
    let p = own_root.position;
    let to_rope = ring_half_m - p.x.abs().max(p.z.abs());
    out[RING_OFFSET..TIME_OFFSET].copy_from_slice(&[
        (p.x / ring_half_m) as f32,
        (p.z / ring_half_m) as f32,
        to_rope as f32,
        (to_rope < 0.0) as u8 as f32,
    ]);
    out[TIME_OFFSET] = time_fraction as f32;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_statistics_fit_the_layout() {
        let s = observation_stats();
        assert_eq!(s.mean.len(), OBS_DIM);
        assert_eq!(s.std.len(), OBS_DIM);
        assert!(s.mean.iter().all(|m| m.is_finite()));
        assert!(s.std.iter().all(|d| d.is_finite() && *d >= STD_FLOOR));
    }

    #[test]
    fn normalising_standardises_and_clips() {
        let rows: Vec<Vec<f32>> = (0..4).map(|i| vec![i as f32; OBS_DIM]).collect();
        let s = ObservationStats::fit(rows.iter().map(|r| r.as_slice()), OBS_DIM, "test".into());
        assert!((s.mean[0] - 1.5).abs() < 1e-6);
        let mut o = vec![1.5 + s.std[0]; OBS_DIM];
        s.normalize(&mut o);
        assert!((o[0] - 1.0).abs() < 1e-5);
        let mut far = vec![1e6; OBS_DIM];
        s.normalize(&mut far);
        assert_eq!(far[0], OBS_CLIP);
    }
}
