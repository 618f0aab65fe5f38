//! A clip played in a loop without a seam: where a replayed capture crosses back from its end to its
//! start, the clip's last frames are crossfaded into its first (a hard wrap is a jump of a hand of tens
//! of centimetres).

use glam::DVec3;

use crate::pose::{Clip, Pose};
use crate::skeleton::HIPS;

/// Frames over which a replay's loop crosses back to the clip's start.
pub const LOOP_SEAM_FRAMES: usize = 15;

/// Frames over which a body walking on ([`looped_frame_walking_on`]) crosses from the clip's end into its
/// start where it stands: twice the bout's seam, since the two stances it joins are not the same and the
/// feet need the time to step from one to the other (a 15-frame seam was the worst stretch of a tracked
/// 60 s replay of the bundled capture).
pub const WALK_ON_SEAM_FRAMES: usize = 30;

/// Where frame `next` of a loop over a clip's first `frames` falls, its seam `seam_frames` long.
struct LoopPoint {
    /// The pass: 0 for the first, which is the clip itself up to the first seam.
    pass: usize,
    /// The clip's frame.
    frame: usize,
    /// Inside a seam: the frame of the pass before that this one is crossfaded from, and the weight of
    /// `frame`.
    blend_from: Option<(usize, f64)>,
    /// The clip's frames the seams join: `period + k` into `k`, for k in 0..seam.
    period: usize,
    seam: usize,
}

fn loop_point(frames: usize, seam_frames: usize, next: usize) -> LoopPoint {
    let seam = seam_frames.min(frames / 3);
    let period = frames - seam;
    if seam == 0 || next < period {
        return LoopPoint { pass: 0, frame: next % frames, blend_from: None, period, seam };
    }
    let k = (next - period) % period;
    let blend_from = (k < seam).then(|| (period + k, (k + 1) as f64 / (seam + 1) as f64));
    LoopPoint { pass: (next - period) / period + 1, frame: k, blend_from, period, seam }
}

/// Frame `next` of `clip` played in a loop over its first `frames`, seamless: the first pass runs up to
/// `frames − LOOP_SEAM_FRAMES`; from there every pass starts by crossfading the clip's last
/// `LOOP_SEAM_FRAMES` into its first ones, so the frame after the last of a pass is a neighbour of it
/// (a hard wrap from the last frame to the first is a jump of up to 63 cm of a hand in the bundled capture).
/// Also says whether the frame is a crossfade.
pub fn looped_frame(clip: &Clip, frames: usize, next: usize) -> (Pose, bool) {
    let at = loop_point(frames.min(clip.len()), LOOP_SEAM_FRAMES, next);
    match at.blend_from {
        None => (clip.poses[at.frame], false),
        Some((from, w)) => (clip.poses[from].blend(&clip.poses[at.frame], w), true),
    }
}

/// [`looped_frame`] for a body alone on an open floor, which walks on across its loops: every pass after
/// the first is moved on the floor so that its crossfade joins the pass before where that one ends, instead
/// of carrying the body back to where the clip starts. (The bundled capture ends 65 cm from its start: the
/// plain loop slides the body back that far over the seam's half second, feet and all.) A bout keeps
/// [`looped_frame`], whose fighters stay where the ring's geometry puts them.
pub fn looped_frame_walking_on(clip: &Clip, frames: usize, next: usize) -> (Pose, bool) {
    let at = loop_point(frames.min(clip.len()), WALK_ON_SEAM_FRAMES, next);
    if at.pass == 0 {
        return (clip.poses[at.frame], false);
    }
    let on_floor = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
    // How far a pass moves the body on the floor: the mean gap between the frames the seam blends.
    let gaps = (0..at.seam).map(|k| on_floor(clip.poses[at.period + k].positions[HIPS] - clip.poses[k].positions[HIPS]));
    let step = gaps.sum::<DVec3>() / at.seam as f64;
    let pass = at.pass as f64;
    let here = clip.poses[at.frame].translated(step * pass);
    match at.blend_from {
        None => (here, false),
        Some((from, w)) => (clip.poses[from].translated(step * (pass - 1.0)).blend(&here, w), true),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 100 frames of every joint walking 1 cm a frame along x, 1 m up.
    fn walk() -> Clip {
        let poses: Vec<Pose> = (0..100)
            .map(|i| {
                let mut p = Pose::default();
                p.positions = [DVec3::new(0.01 * i as f64, 1.0, 0.0); crate::skeleton::J];
                p
            })
            .collect();
        Clip::new(30.0, poses)
    }

    #[test]
    fn a_looped_replay_has_no_seam() {
        // Every joint walks 1 cm per frame: the hard wrap from frame 99 to 0 would be a 99 cm jump.
        let clip = walk();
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

    #[test]
    fn a_body_alone_walks_on_across_its_loops() {
        // The same walk, 1 cm a frame: walking on, no frame steps back or further than the walk's own 1 cm.
        let clip = walk();
        let seq: Vec<(Pose, bool)> = (0..400).map(|n| looped_frame_walking_on(&clip, 100, n)).collect();
        assert!((0..100 - WALK_ON_SEAM_FRAMES).all(|n| seq[n].0 == clip.poses[n] && !seq[n].1));
        for (n, w) in seq.windows(2).enumerate() {
            let dx = w[1].0.positions[0].x - w[0].0.positions[0].x;
            assert!((dx - 0.01).abs() < 1e-9, "frame {n}: the body moved {dx} m");
        }
        assert!(seq.iter().filter(|f| f.1).count() >= 3 * WALK_ON_SEAM_FRAMES);
        // Height is never moved.
        assert!(seq.iter().all(|f| (f.0.positions[0].y - 1.0).abs() < 1e-12));
    }
}
