//! Resampling a clip to another frame rate (the models run at 30 fps), with a phase offset.
//!
//! Output frame k sits at source frame `phase + k · src_fps / dst_fps`. For an integer ratio (120 → 30)
//! and an integer phase d this picks frames d, d + 4, d + 8, … exactly as the reference's split (spec §1.5);
//! otherwise (100 → 30) positions are interpolated linearly and rotations spherically between the two
//! neighbouring frames.

use crate::error::MotionError;
use crate::pose::{Clip, Pose};

/// Below this fractional part (in source frames) a sample is taken from the frame itself.
const SNAP: f64 = 1e-9;

/// Resamples `clip` to `fps`, starting `phase` source frames in (0 ≤ phase < src_fps / fps is the useful range).
pub fn resample(clip: &Clip, fps: f64, phase: f64) -> Result<Clip, MotionError> {
    if !(fps.is_finite() && fps > 0.0) {
        return Err(MotionError::Invalid { what: "resample".into(), reason: format!("target frame rate {fps} is not positive") });
    }
    if !(phase.is_finite() && phase >= 0.0) {
        return Err(MotionError::Invalid { what: "resample".into(), reason: format!("phase {phase} is negative or not finite") });
    }
    let step = clip.fps / fps;
    let last = clip.len() as f64 - 1.0;
    let mut poses = Vec::new();
    let mut k = 0usize;
    loop {
        let s = phase + k as f64 * step;
        if s > last + SNAP {
            break;
        }
        poses.push(sample(clip, s));
        k += 1;
    }
    Ok(Clip::new(fps, poses))
}

/// The pose at fractional source frame `s` (0 ≤ s ≤ len − 1).
pub fn sample(clip: &Clip, s: f64) -> Pose {
    let i = s.floor() as usize;
    let frac = s - i as f64;
    if frac < SNAP || i + 1 >= clip.len() {
        return clip.poses[i.min(clip.len() - 1)];
    }
    if 1.0 - frac < SNAP {
        return clip.poses[i + 1];
    }
    clip.poses[i].blend(&clip.poses[i + 1], frac)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::J;
    use glam::{DMat3, DVec3};

    fn ramp(n: usize, fps: f64) -> Clip {
        let poses = (0..n)
            .map(|i| {
                let mut p = Pose::default();
                for j in 0..J {
                    p.positions[j] = DVec3::new(i as f64, j as f64, 0.0);
                    p.rotations[j] = DMat3::from_rotation_y(0.01 * i as f64);
                }
                p
            })
            .collect();
        Clip::new(fps, poses)
    }

    #[test]
    fn integer_ratio_picks_frames_with_phase() {
        let c = ramp(17, 120.0);
        let r = resample(&c, 30.0, 2.0).unwrap();
        let xs: Vec<f64> = r.poses.iter().map(|p| p.positions[0].x).collect();
        assert_eq!(xs, vec![2.0, 6.0, 10.0, 14.0]);
        assert_eq!(r.fps, 30.0);
    }

    #[test]
    fn fractional_ratio_interpolates() {
        let c = ramp(11, 100.0);
        let r = resample(&c, 30.0, 0.0).unwrap();
        // Samples at 0, 3.333, 6.667, 10.
        assert_eq!(r.len(), 4);
        assert!((r.poses[1].positions[3].x - 10.0 / 3.0).abs() < 1e-12);
        let expect = DMat3::from_rotation_y(0.01 * 10.0 / 3.0);
        assert!(r.poses[1].rotations[5].abs_diff_eq(expect, 1e-12));
        assert!((r.poses[3].positions[0].x - 10.0).abs() < 1e-12);
    }

    #[test]
    fn bad_rates_are_rejected() {
        let c = ramp(3, 100.0);
        assert!(resample(&c, 0.0, 0.0).is_err());
        assert!(resample(&c, 30.0, f64::NAN).is_err());
    }
}
