//! Fast punches: how often a fighter's hand closes on the opponent's head quickly (beyond the paper).
//!
//! Hits count what lands; this counts what is thrown fast, so a bout with few hits says whether the fighters
//! did not punch or punched and missed.

use glam::DVec3;

use crate::error::{MotionError, Result};
use crate::skeleton::{HANDS, HEAD, J};

/// A punch counts as fast when its hand closes on the opponent's head faster than this, in m/s.
pub const FAST_PUNCH_SPEED_MPS: f64 = 3.0;

/// Fast punches of `attacker` at `defender` (joint positions per frame, same length, at `fps`): for each
/// hand, the closing speed on the defender's Head joint, −d‖hand − head‖/dt between consecutive frames; a
/// punch is a local maximum of that speed (strictly above the next frame's, at least the previous frame's)
/// above `min_speed_mps`. Both hands summed. Errors when the sequences differ in length or `fps` or
/// `min_speed_mps` is not finite and positive.
pub fn fast_punches(attacker: &[[DVec3; J]], defender: &[[DVec3; J]], fps: f64, min_speed_mps: f64) -> Result<usize> {
    let invalid = |reason: String| MotionError::Invalid { what: "fast punches".into(), reason };
    if attacker.len() != defender.len() {
        return Err(invalid(format!("attacker has {} frames, defender {}", attacker.len(), defender.len())));
    }
    if !(fps.is_finite() && fps > 0.0) {
        return Err(invalid(format!("fps {fps} must be finite and positive")));
    }
    if !(min_speed_mps.is_finite() && min_speed_mps > 0.0) {
        return Err(invalid(format!("min_speed_mps {min_speed_mps} must be finite and positive")));
    }
    let mut count = 0;
    for hand in HANDS {
        count += closing_speeds(attacker, defender, hand, fps)
            .windows(3)
            .filter(|w| w[1] > min_speed_mps && w[1] >= w[0] && w[1] > w[2])
            .count();
    }
    Ok(count)
}

/// The closing speed (m/s) of `attacker`'s joint `hand` on `defender`'s Head joint between each pair of
/// consecutive frames, −d‖hand − head‖/dt: one value fewer than the shorter sequence has frames; positive
/// while the hand approaches.
pub fn closing_speeds(attacker: &[[DVec3; J]], defender: &[[DVec3; J]], hand: usize, fps: f64) -> Vec<f64> {
    let gap: Vec<f64> = attacker.iter().zip(defender).map(|(a, d)| (a[hand] - d[HEAD]).length()).collect();
    gap.windows(2).map(|w| (w[0] - w[1]) * fps).collect()
}

/// Fast punches per minute of a sequence with `punches` of them over `frames` frames at `fps` (NaN for
/// fewer than 2 frames).
pub fn per_minute(punches: usize, frames: usize, fps: f64) -> f64 {
    if frames < 2 {
        return f64::NAN;
    }
    punches as f64 * 60.0 * fps / (frames - 1) as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A defender standing still with its head 1 m in front of the attacker's hands, and an attacker whose
    /// left hand moves along x with the given speed profile (m/s per frame interval, toward the head when
    /// positive); the right hand stays put.
    fn bout(speeds: &[f64], fps: f64) -> (Vec<[DVec3; J]>, Vec<[DVec3; J]>) {
        let mut a = vec![[DVec3::ZERO; J]; speeds.len() + 1];
        let mut x = 0.0;
        for (t, v) in speeds.iter().enumerate() {
            x += v / fps;
            a[t + 1][HANDS[0]] = DVec3::new(x, 0.0, 0.0);
        }
        let mut head = [DVec3::ZERO; J];
        head[HEAD] = DVec3::new(10.0, 0.0, 0.0);
        (a, vec![head; speeds.len() + 1])
    }

    #[test]
    fn counts_each_fast_approach_once_and_ignores_slow_ones_and_retreats() {
        // A 5 m/s punch, a 2 m/s push, a fast retreat (−6 m/s) and a 4 m/s punch with a two-frame plateau.
        let speeds = [0.0, 2.0, 5.0, 2.0, 0.0, 1.0, 2.0, 1.0, 0.0, -6.0, 0.0, 1.0, 4.0, 4.0, 1.0, 0.0];
        let (a, d) = bout(&speeds, 30.0);
        assert_eq!(fast_punches(&a, &d, 30.0, FAST_PUNCH_SPEED_MPS).unwrap(), 2);
        assert_eq!(fast_punches(&a, &d, 30.0, 1.5).unwrap(), 3);
        assert_eq!(fast_punches(&a, &d, 30.0, 4.5).unwrap(), 1);
        // The same motion seen from the defender's side: its hands stay away from the attacker's head.
        assert_eq!(fast_punches(&d, &a, 30.0, FAST_PUNCH_SPEED_MPS).unwrap(), 0);
    }

    #[test]
    fn rejects_mismatched_lengths_and_bad_rates() {
        let (a, d) = bout(&[0.0, 5.0, 0.0], 30.0);
        assert!(fast_punches(&a[..3], &d, 30.0, 3.0).unwrap_err().to_string().contains("3 frames, defender 4"));
        assert!(fast_punches(&a, &d, f64::NAN, 3.0).unwrap_err().to_string().contains("fps"));
        assert!(fast_punches(&a, &d, 30.0, 0.0).unwrap_err().to_string().contains("min_speed_mps"));
        assert_eq!(fast_punches(&a, &d, 30.0, 3.0).unwrap(), 1);
    }

    #[test]
    fn per_minute_uses_the_sequence_duration() {
        assert_eq!(per_minute(6, 1801, 30.0), 6.0);
        assert!(per_minute(1, 1, 30.0).is_nan());
    }
}
