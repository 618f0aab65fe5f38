//! A clip played in a loop without a seam: where a replayed capture crosses back from its end to its
//! start, the clip's last frames are crossfaded into its first (a hard wrap is a jump of a hand of tens
//! of centimetres).

use crate::pose::{Clip, Pose};

/// Frames over which a replay's loop crosses back to the clip's start.
pub const LOOP_SEAM_FRAMES: usize = 15;

/// Frame `next` of `clip` played in a loop over its first `frames`, seamless: the first pass runs up to
/// `frames − LOOP_SEAM_FRAMES`; from there every pass starts by crossfading the clip's last
/// `LOOP_SEAM_FRAMES` into its first ones, so the frame after the last of a pass is a neighbour of it
/// (a hard wrap from the last frame to the first is a jump of up to 63 cm of a hand in the bundled capture).
/// Also says whether the frame is a crossfade.
pub fn looped_frame(clip: &Clip, frames: usize, next: usize) -> (Pose, bool) {
    let frames = frames.min(clip.len());
    let seam = LOOP_SEAM_FRAMES.min(frames / 3);
    let period = frames - seam;
    if seam == 0 || next < period {
        return (clip.poses[next % frames], false);
    }
    let k = (next - period) % period;
    if k >= seam {
        return (clip.poses[k], false);
    }
    let w = (k + 1) as f64 / (seam + 1) as f64;
    (clip.poses[period + k].blend(&clip.poses[k], w), true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    #[test]
    fn a_looped_replay_has_no_seam() {
        // Every joint walks 1 cm per frame: the hard wrap from frame 99 to 0 would be a 99 cm jump.
        let poses: Vec<Pose> = (0..100)
            .map(|i| {
                let mut p = Pose::default();
                p.positions = [DVec3::new(0.01 * i as f64, 1.0, 0.0); crate::skeleton::J];
                p
            })
            .collect();
        let clip = Clip::new(30.0, poses);
        let seq: Vec<(Pose, bool)> = (0..400).map(|n| looped_frame(&clip, 100, n)).collect();
        // The first pass is the clip itself.
        assert!((0..100 - LOOP_SEAM_FRAMES).all(|n| seq[n].0 == clip.poses[n] && !seq[n].1));
        let step = |a: &Pose, b: &Pose| (a.positions[0] - b.positions[0]).length();
        let largest = seq.windows(2).map(|w| step(&w[0].0, &w[1].0)).fold(0.0, f64::max);
        // The crossfade spreads the way back over LOOP_SEAM_FRAMES + 1 frames.
        let bound = 0.01 * (100 - LOOP_SEAM_FRAMES) as f64 / (LOOP_SEAM_FRAMES + 1) as f64 + 1e-9;
        assert!(largest <= bound, "largest step {largest} m > {bound}");
        assert!(seq.iter().filter(|f| f.1).count() >= 3 * LOOP_SEAM_FRAMES);
        // A hard wrap for comparison.
        assert!(step(&clip.poses[99], &clip.poses[0]) > 0.9);
    }
}
