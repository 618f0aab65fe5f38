//! The dense reward terms that make boxing easier to find (see [`crate::RewardWeights`]): keeping punching
//! range, throwing gloves at a target within reach, and holding the guard. Each is computed on the
//! corrected frame just committed, from the fighter's own last two frames and the opponent's pose.

use glam::DVec3;
use ringside_motion::skeleton::{HANDS, HEAD, HIPS};

use crate::config::RewardWeights;
use crate::env::RewardTerms;
use crate::fighter::Fighter;

/// The opponent's chest joint (Spine1), the other target a glove may be thrown at besides the head.
const CHEST: usize = 2;
/// Root distances (m) that pay the full range term, and where it falls to zero.
const RANGE_FULL_M: (f64, f64) = (0.55, 1.0);
const RANGE_ZERO_M: (f64, f64) = (0.25, 1.5);
/// A glove's speed toward a target counts while the target is this close to it (m): a punch in reach.
const REACH_M: f64 = 0.7;
/// A glove this close to its own head (m) is up in guard.
const GUARD_M: f64 = 0.3;

/// How much of the range term a root distance `d` (m) earns, 0 to 1.
pub fn range_share(d: f64) -> f64 {
    let ((lo, hi), (lo0, hi0)) = (RANGE_FULL_M, RANGE_ZERO_M);
    if d < lo {
        ((d - lo0) / (lo - lo0)).clamp(0.0, 1.0)
    } else if d > hi {
        ((hi0 - d) / (hi0 - hi)).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

fn horizontal(v: DVec3) -> DVec3 {
    DVec3::new(v.x, 0.0, v.z)
}

/// Adds this frame's shaping terms of `own` against `opp` (both committed) to `terms`.
pub fn shaping_terms(w: &RewardWeights, own: &Fighter, opp: &Fighter, fps: f64, terms: &mut RewardTerms) {
    let (me, before, them) = (own.pose(), &own.previous, opp.pose());
    let d = horizontal(them.positions[HIPS] - me.positions[HIPS]).length();
    terms.range += w.range * range_share(d);
    let mut toward = 0.0;
    let mut guard = 0.0;
    for &h in &HANDS {
        let glove = me.positions[h];
        let velocity = (glove - before.positions[h]) * fps;
        let target = [them.positions[HEAD], them.positions[CHEST]]
            .into_iter()
            .min_by(|a, b| (*a - glove).length().total_cmp(&(*b - glove).length()))
            .expect("two targets");
        let to_target = target - glove;
        if to_target.length() < REACH_M {
            if let Some(dir) = to_target.try_normalize() {
                toward += velocity.dot(dir).max(0.0);
            }
        }
        if (glove - me.positions[HEAD]).length() < GUARD_M {
            guard += 1.0;
        }
    }
    terms.glove_speed += w.glove_speed * toward;
    terms.guard += w.guard * guard;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn range_is_full_inside_the_band_and_zero_far_outside() {
        assert_eq!(range_share(0.8), 1.0);
        assert_eq!(range_share(0.1), 0.0);
        assert_eq!(range_share(3.0), 0.0);
        assert!((range_share(1.25) - 0.5).abs() < 1e-12);
        assert!((range_share(0.4) - 0.5).abs() < 1e-12);
    }
}
