//! Inertialization of the reaction policy's chunks.
//!
//! The policy's decoder writes 4 frames at a time, each chunk from the last 4 frames of the history. Inside a
//! chunk the motion is smooth; across the boundary it kinks: the first frame of a chunk does not continue the
//! velocity the previous chunk ended with, so the third difference of the joint positions (the jitter) is
//! several times larger on the frames that straddle a boundary than on the others. Game animation removes
//! such kinks by inertialization (Bollo, "Inertialization: High-Performance Animation Transitions in Gears of
//! War", GDC 2018): at the transition, the offset between where the shown motion was heading and where the new
//! motion starts is taken, added to the new motion, and faded out over a few frames, so the new motion is
//! kept but entered without a jump.
//!
//! Here the offset of every joint is `2·x(f−1) − x(f−2) − x̃(f)` at the chunk's first frame f (the shown,
//! physics-corrected frames continued at constant velocity, less the policy's frame), limited to
//! [`MAX_OFFSET_M`], and faded with `(1 − t/BLEND_FRAMES)²` over the chunk's frames t = 0.. The blended
//! positions are then projected onto the skeleton by the caller, so every bone keeps its length.

use glam::DVec3;
use ringside_motion::skeleton::J;
use ringside_motion::Pose;

/// Frames over which a chunk's entry offset fades out (a chunk is 4).
pub const BLEND_FRAMES: usize = 4;
/// Largest offset of a joint, metres: a larger gap is a real change (a hit's push-back, a correction), not a
/// kink between chunks, and is left to the policy.
pub const MAX_OFFSET_M: f64 = 0.1;

/// The fading offset of the chunk being played.
#[derive(Clone, Debug)]
pub struct ChunkBlend {
    offsets: [DVec3; J],
    /// Frames of the chunk already played.
    t: usize,
}

impl Default for ChunkBlend {
    fn default() -> Self {
        ChunkBlend { offsets: [DVec3::ZERO; J], t: BLEND_FRAMES }
    }
}

impl ChunkBlend {
    /// Starts a chunk whose first frame is `first`, after the shown frames `before` (f−2) and `last` (f−1).
    pub fn begin(&mut self, before: &Pose, last: &Pose, first: &Pose) {
        for j in 0..J {
            let heading = 2.0 * last.positions[j] - before.positions[j];
            self.offsets[j] = (heading - first.positions[j]).clamp_length_max(MAX_OFFSET_M);
        }
        self.t = 0;
    }

    /// The policy's frame `raw` with the chunk's remaining offset added (positions only; the caller projects
    /// the result onto the skeleton).
    pub fn apply(&mut self, raw: &Pose) -> Pose {
        let mut out = *raw;
        if self.t < BLEND_FRAMES {
            let w = 1.0 - self.t as f64 / BLEND_FRAMES as f64;
            let w = w * w;
            for j in 0..J {
                out.positions[j] += self.offsets[j] * w;
            }
        }
        self.t += 1;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(x: f64) -> Pose {
        let mut p = Pose::default();
        for j in 0..J {
            p.positions[j] = DVec3::new(x, 1.0 + 0.05 * j as f64, 0.0);
        }
        p
    }

    #[test]
    fn a_chunk_enters_on_the_shown_velocity_and_ends_on_its_own_frames() {
        // Shown frames moving +1 cm a frame; the new chunk starts 3 cm behind where that motion was heading.
        let (before, last) = (at(0.00), at(0.01));
        let chunk: Vec<Pose> = (0..4).map(|t| at(-0.01 + 0.01 * t as f64)).collect();
        let mut b = ChunkBlend::default();
        b.begin(&before, &last, &chunk[0]);
        let out: Vec<Pose> = chunk.iter().map(|p| b.apply(p)).collect();
        // The first frame continues the shown motion exactly.
        assert!((out[0].positions[3].x - 0.02).abs() < 1e-12, "{}", out[0].positions[3].x);
        // The offset fades monotonically and is gone after the chunk.
        let gaps: Vec<f64> = (0..4).map(|t| out[t].positions[3].x - chunk[t].positions[3].x).collect();
        assert!(gaps.windows(2).all(|w| w[1] < w[0]), "{gaps:?}");
        let next = b.apply(&at(0.5));
        assert_eq!(next.positions, at(0.5).positions);
    }

    #[test]
    fn a_large_gap_is_limited() {
        let mut b = ChunkBlend::default();
        b.begin(&at(0.0), &at(0.0), &at(1.0));
        let out = b.apply(&at(1.0));
        assert!((out.positions[0].x - (1.0 - MAX_OFFSET_M)).abs() < 1e-12);
    }
}
