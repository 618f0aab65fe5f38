//! Jitter, foot sliding, root orient and APD (spec §6.2–6.5).

use std::f64::consts::FRAC_PI_4;

use glam::DVec3;

use crate::error::{MotionError, Result};
use crate::pose::Pose;
use crate::root::{carried_root_frame, root_frames, RootFrame};
use crate::skeleton::{J, TOES};

/// Jitter is reported in units of 10 m/s³ (GVHMR): the mean third-derivative norm is divided by this.
pub const JITTER_DIVISOR: f64 = 10.0;
/// A toe is in contact below the sequence's lowest toe height plus this margin, in metres.
pub const FOOT_CONTACT_MARGIN_M: f64 = 0.05;
/// Root orient flags a frame whose headings are more than this from exactly opposite, in radians.
pub const ROOT_ORIENT_MAX_ANGLE: f64 = FRAC_PI_4;

/// Jitter per frame, in units of 10 m/s³ (spec §6.2).
///
/// Value n (for n in 0..N−3) is the mean over the 21 joints of `‖(p[n+3] − 3p[n+2] + 3p[n+1] − p[n])·fps³‖`,
/// divided by [`JITTER_DIVISOR`]. `fps` is the frame rate of `positions` (the reference hard-codes 30).
/// Fewer than 4 frames give no values. The third difference is evaluated as `(p[n+3] − p[n]) − 3(p[n+2] − p[n+1])`,
/// equal to the reference's expression up to rounding, but exactly 0 for a still joint.
pub fn jitter(positions: &[[DVec3; J]], fps: f64) -> Vec<f64> {
    let fps3 = fps * fps * fps;
    positions
        .windows(4)
        .map(|w| {
            let sum: f64 = (0..J).map(|j| (((w[3][j] - w[0][j]) - 3.0 * (w[2][j] - w[1][j])) * fps3).length()).sum();
            sum / J as f64 / JITTER_DIVISOR
        })
        .collect()
}

/// Foot sliding of every toe contact, in cm per frame (spec §6.4).
///
/// Toes only ([`TOES`]). A contact is a (frame, toe) whose height is below the minimum toe height over the
/// whole sequence (both toes) plus [`FOOT_CONTACT_MARGIN_M`]; its value is the 3D displacement
/// ‖p_t − p_{t−1}‖·100 since the previous frame (0 at t = 0, where the previous frame is the frame itself).
/// Values are in (frame, toe) order. Return per-contact values so callers can pool them over sequences and
/// agents before taking the [`mean`](super::mean), as the reference does. The unit is per frame of the input,
/// so the reference's numbers need 30-fps input.
pub fn foot_slide(positions: &[[DVec3; J]]) -> Vec<f64> {
    let floor = positions.iter().flat_map(|p| TOES.iter().map(move |&t| p[t].y)).fold(f64::INFINITY, f64::min);
    let threshold = floor + FOOT_CONTACT_MARGIN_M;
    let mut out = Vec::new();
    for (t, frame) in positions.iter().enumerate() {
        let prev = &positions[t.saturating_sub(1)];
        for &toe in &TOES {
            if frame[toe].y < threshold {
                out.push((frame[toe] - prev[toe]).length() * 100.0);
            }
        }
    }
    out
}

/// Whether a relative heading (x, z), agent 2's forward in agent 1's root frame, is flagged by root orient.
///
/// As the reference: normalise (x, z) and take arccos of its dot with (0, −1) without clamping, so a dot
/// slightly out of [−1, 1] (or a zero vector) gives NaN, which compares false and is not flagged.
fn heading_flagged(x: f64, z: f64) -> bool {
    let norm = (x * x + z * z).sqrt();
    let (fx, fz) = (x / norm, z / norm);
    let dot = fx * 0.0 + fz * -1.0;
    dot.acos() > ROOT_ORIENT_MAX_ANGLE
}

/// Root-orient flags per frame (spec §6.3): true where the two fighters' headings are more than 45° from
/// exactly opposite.
///
/// With R_rel = R_root_aᵀ·R_root_b from [`root_frames`], f = the xz of R_rel's z-column (b's forward in a's
/// frame), a frame is flagged when arccos(f̂·(0, −1)) > π/4. Heading only: where the fighters stand is
/// ignored. Errors when the sequences differ in length.
pub fn root_orient_flags(a: &[Pose], b: &[Pose]) -> Result<Vec<bool>> {
    check_same_length(a.len(), b.len(), "root orient")?;
    let ra = root_frames(a);
    let rb = root_frames(b);
    Ok(ra.iter().zip(&rb).map(|(r1, r2)| root_frames_flagged(r1, r2)).collect())
}

/// The root-orient flag of one frame on its own (the first frame of [`root_orient_flags`]), without
/// allocating: what an env checks every frame.
pub fn root_orient_flag(a: &Pose, b: &Pose) -> bool {
    let (mut la, mut lb) = (DVec3::X, DVec3::X);
    root_frames_flagged(&carried_root_frame(a, &mut la), &carried_root_frame(b, &mut lb))
}

fn root_frames_flagged(r1: &RootFrame, r2: &RootFrame) -> bool {
    let rel = r1.rotation.transpose() * r2.rotation;
    heading_flagged(rel.z_axis.x, rel.z_axis.z)
}

/// Root orient of one pair of sequences: the fraction of flagged frames (NaN when empty). To pool over a
/// test set, collect [`root_orient_flags`] and take [`fraction`](super::fraction).
pub fn root_orient(a: &[Pose], b: &[Pose]) -> Result<f64> {
    Ok(super::fraction(&root_orient_flags(a, b)?))
}

/// Average pairwise distance of K samples of one sequence (spec §6.5).
///
/// `samples[k][t]` is sample k's feature at frame t (the per-frame FID feature in the reference: 126
/// numbers, 252 in two-agent mode). Per frame: the sum of L2 distances over the K(K−1) ordered pairs,
/// divided by K(K−1); the result is the mean over frames. Callers average over sequences.
/// Errors on fewer than 2 samples, no frames, or samples that differ in length or feature size.
pub fn apd(samples: &[Vec<Vec<f64>>]) -> Result<f64> {
    let invalid = |reason: String| MotionError::Invalid { what: "APD".into(), reason };
    let k = samples.len();
    if k < 2 {
        return Err(invalid(format!("needs at least 2 samples, got {k}")));
    }
    let frames = samples[0].len();
    if frames == 0 {
        return Err(invalid("samples have no frames".into()));
    }
    for (i, s) in samples.iter().enumerate() {
        if s.len() != frames {
            return Err(invalid(format!("sample {i} has {} frames, sample 0 has {frames}", s.len())));
        }
    }
    let pairs = (k * (k - 1)) as f64;
    let mut total = 0.0;
    for t in 0..frames {
        let dim = samples[0][t].len();
        let mut sum = 0.0;
        for i in 0..k {
            if samples[i][t].len() != dim {
                return Err(invalid(format!(
                    "sample {i}, frame {t}: {} features, sample 0 has {dim}",
                    samples[i][t].len()
                )));
            }
            for j in (i + 1)..k {
                let d2: f64 = samples[i][t].iter().zip(&samples[j][t]).map(|(x, y)| (x - y) * (x - y)).sum();
                // Both orders (i, j) and (j, i).
                sum += 2.0 * d2.sqrt();
            }
        }
        total += sum / pairs;
    }
    Ok(total / frames as f64)
}

pub(super) fn check_same_length(a: usize, b: usize, what: &str) -> Result<()> {
    if a != b {
        return Err(MotionError::Invalid {
            what: what.to_string(),
            reason: format!("the two sequences have {a} and {b} frames"),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_poses::{bent_pose, t_pose_at, yawed};
    use crate::metrics::{fraction, mean};
    use std::f64::consts::PI;

    use crate::pose::joint_positions as positions;

    #[test]
    fn still_pose_has_zero_jitter_and_zero_foot_slide() {
        let seq = positions(&vec![bent_pose(); 20]);
        let jit = jitter(&seq, 30.0);
        assert_eq!(jit.len(), 17);
        assert!(jit.iter().all(|&v| v == 0.0), "{jit:?}");
        let fs = foot_slide(&seq);
        // The bent knee lifts the left toe by ~1.3 cm, inside the 5 cm band: 2 contacts per frame.
        assert_eq!(fs.len(), 40);
        assert!(fs.iter().all(|&v| v == 0.0));
        assert!(jitter(&seq[..3], 30.0).is_empty());
    }

    #[test]
    fn constant_acceleration_has_zero_jitter() {
        let fps = 30.0;
        let a = DVec3::new(2.0, -1.0, 0.5);
        let v0 = DVec3::new(0.3, 0.0, -0.2);
        let base = t_pose_at(0.0, 0.0);
        let seq: Vec<[DVec3; J]> = (0..12)
            .map(|n| {
                let t = n as f64 / fps;
                base.translated(v0 * t + 0.5 * a * t * t).positions
            })
            .collect();
        for v in jitter(&seq, fps) {
            assert!(v.abs() < 1e-6, "{v}");
        }
    }

    #[test]
    fn cubic_trajectory_gives_six_over_ten() {
        // x = t³ has third derivative 6 m/s³, i.e. 0.6 in units of 10 m/s³, at any frame rate.
        let base = t_pose_at(0.0, 0.0);
        for fps in [30.0, 60.0] {
            let seq: Vec<[DVec3; J]> = (0..10)
                .map(|n| {
                    let t = n as f64 / fps;
                    base.translated(DVec3::new(t * t * t, 0.0, 0.0)).positions
                })
                .collect();
            let jit = jitter(&seq, fps);
            assert_eq!(jit.len(), 7);
            for v in &jit {
                assert!((v - 0.6).abs() < 1e-6, "fps {fps}: {v}");
            }
            // Only one joint moving: the mean over the 21 joints divides by 21.
            let one: Vec<[DVec3; J]> = (0..10)
                .map(|n| {
                    let t = n as f64 / fps;
                    let mut p = base.positions;
                    p[8].z += t * t * t;
                    p
                })
                .collect();
            assert!((mean(&jitter(&one, fps)) - 0.6 / 21.0).abs() < 1e-6);
        }
    }

    #[test]
    fn toes_sliding_on_the_ground_slide_speed_over_fps() {
        let fps = 30.0;
        let speed = 1.5; // m/s along x
        let base = t_pose_at(0.0, 0.0);
        let seq: Vec<[DVec3; J]> =
            (0..10).map(|n| base.translated(DVec3::new(speed * n as f64 / fps, 0.0, 0.0)).positions).collect();
        let fs = foot_slide(&seq);
        assert_eq!(fs.len(), 20);
        assert_eq!(&fs[..2], &[0.0, 0.0]);
        for v in &fs[2..] {
            assert!((v - speed / fps * 100.0).abs() < 1e-9, "{v}");
        }
        assert!((mean(&fs) - 18.0 / 20.0 * 5.0).abs() < 1e-9);

        // The threshold is relative to the sequence minimum, not to y = 0.
        let raised: Vec<[DVec3; J]> = seq.iter().map(|p| p.map(|v| v + DVec3::Y)).collect();
        assert_eq!(foot_slide(&raised).len(), 20);
    }

    #[test]
    fn lifted_toes_are_not_contacts() {
        let base = t_pose_at(0.0, 0.0);
        let seq: Vec<[DVec3; J]> = (0..10)
            .map(|n| {
                let mut p = base.translated(DVec3::new(0.05 * n as f64, 0.0, 0.0)).positions;
                // Left toe lifted 30 cm: never a contact; right toe on the floor.
                p[TOES[0]].y += 0.3;
                p
            })
            .collect();
        let fs = foot_slide(&seq);
        assert_eq!(fs.len(), 10);
        assert_eq!(fs[0], 0.0);
        for v in &fs[1..] {
            assert!((v - 5.0).abs() < 1e-9);
        }
        // Just inside and just outside the 5 cm band.
        let mut two = [base.positions; 2];
        two[0][TOES[0]].y += 0.049;
        two[1][TOES[0]].y += 0.051;
        assert_eq!(foot_slide(&two).len(), 3);
    }

    #[test]
    fn root_orient_flags_follow_relative_heading() {
        let a = vec![t_pose_at(0.0, 0.0); 5];
        let facing = |off_degrees: f64| -> Vec<Pose> {
            let b = yawed(&t_pose_at(0.0, 0.0), PI + off_degrees.to_radians(), DVec3::new(0.0, 0.0, 2.0));
            vec![b; 5]
        };
        assert_eq!(root_orient(&a, &facing(0.0)).unwrap(), 0.0);
        assert_eq!(root_orient(&a, &facing(30.0)).unwrap(), 0.0);
        assert_eq!(root_orient(&a, &facing(-30.0)).unwrap(), 0.0);
        assert_eq!(root_orient(&a, &facing(60.0)).unwrap(), 1.0);
        assert_eq!(root_orient(&a, &facing(-60.0)).unwrap(), 1.0);
        assert_eq!(root_orient(&a, &facing(44.0)).unwrap(), 0.0);
        assert_eq!(root_orient(&a, &facing(46.0)).unwrap(), 1.0);
        // Facing the same way (b yawed 0°, also in front): flagged everywhere.
        let same = vec![yawed(&t_pose_at(0.0, 0.0), 0.0, DVec3::new(0.0, 0.0, 2.0)); 5];
        assert_eq!(root_orient(&a, &same).unwrap(), 1.0);
        // Heading only: b standing behind a, turned away, is still "opposite".
        let behind = vec![yawed(&t_pose_at(0.0, 0.0), PI, DVec3::new(0.0, 0.0, -2.0)); 5];
        assert_eq!(root_orient(&a, &behind).unwrap(), 0.0);
        // Rotating the whole scene changes nothing.
        let ra: Vec<Pose> = a.iter().map(|p| yawed(p, 1.0, DVec3::X)).collect();
        let rb: Vec<Pose> = facing(60.0).iter().map(|p| yawed(p, 1.0, DVec3::X)).collect();
        assert_eq!(root_orient(&ra, &rb).unwrap(), 1.0);
        // Mixed sequence: 2 of 4 frames flagged.
        let mixed = [facing(0.0)[0], facing(90.0)[0], facing(10.0)[0], facing(180.0)[0]];
        let flags = root_orient_flags(&a[..4], &mixed).unwrap();
        assert_eq!(flags, vec![false, true, false, true]);
        assert_eq!(fraction(&flags), 0.5);
        // The one-frame flag is the sequences' flag of that frame.
        let one: Vec<bool> = a[..4].iter().zip(&mixed).map(|(x, y)| root_orient_flag(x, y)).collect();
        assert_eq!(one, flags);
        assert!(root_orient_flags(&a, &mixed).is_err());
    }

    #[test]
    fn root_orient_nan_is_not_flagged() {
        // A zero heading normalises to NaN; NaN compares false, as in the reference.
        assert!(!heading_flagged(0.0, 0.0));
        assert!(!heading_flagged(0.0, -1.0));
        assert!(heading_flagged(0.0, 1.0));
        assert!(heading_flagged(1.0, -0.9));
        assert!(!heading_flagged(0.9, -1.0));
    }

    #[test]
    fn apd_of_identical_samples_is_zero_and_of_two_is_their_distance() {
        let seq: Vec<Vec<f64>> = (0..4).map(|t| vec![t as f64, 1.0, -2.0]).collect();
        assert_eq!(apd(&vec![seq.clone(); 10]).unwrap(), 0.0);
        // Second sample shifted by (3, 4, 0): distance 5 at every frame.
        let shifted: Vec<Vec<f64>> = seq.iter().map(|f| vec![f[0] + 3.0, f[1] + 4.0, f[2]]).collect();
        assert!((apd(&[seq.clone(), shifted.clone()]).unwrap() - 5.0).abs() < 1e-12);
        // Three samples on a line at 0, 5, 10: ordered-pair sum 2·(5 + 10 + 5) / 6 = 20/3.
        let far: Vec<Vec<f64>> = seq.iter().map(|f| vec![f[0] + 6.0, f[1] + 8.0, f[2]]).collect();
        assert!((apd(&[seq.clone(), shifted, far]).unwrap() - 20.0 / 3.0).abs() < 1e-12);
        assert!(apd(&[seq.clone()]).is_err());
        assert!(apd(&[seq.clone(), seq[..2].to_vec()]).is_err());
    }
}
