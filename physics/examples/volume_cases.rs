//! Writes 200 random overlapping two-boxer frames, their bone-prism vertices and the Rust penetration volumes,
//! for the Python cross-check against trimesh + manifold3d (`tests/python/test_penetration_volume.py`).
//!
//! Usage: `cargo run --release -q -p ringside-physics --example volume_cases -- OUT.npz [FRAMES] [SEED]`
//!
//! Arrays in OUT.npz (float64): `vertices_a`, `vertices_b` (F, 20, 6, 3) — prism vertices per body, bone order
//! of `skeleton::bones()`, vertex layout of `ringside_physics::prisms` (parent ring 0..3, child ring 3..6);
//! `volume_cm3` (F,) — the penetration volume; `union_volume_a_cm3`, `union_volume_b_cm3` (F,) — each body's
//! own volume; `joints_a`, `joints_b` (F, 21, 3); `time_ms` (F,) — wall time of the volume call.
//! The timing summary goes to stderr.

use std::f64::consts::PI;
use std::time::Instant;

use glam::{DMat3, DQuat, DVec3};
use ndarray::{Array1, Array3, Array4};
use ndarray_npy::NpzWriter;
use ringside_motion::kinematics::forward_kinematics;
use ringside_motion::skeleton::{BONES, J};
use ringside_motion::{Pose, Skeleton};
use ringside_physics::prisms::{BodyPrisms, PRISM_VERTICES};
use ringside_physics::volume::{intersection_volume_cm3, union_volume_m3, CM3_PER_M3};

/// SplitMix64: a tiny deterministic generator (Steele, Lea & Flood 2014).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A boxer's bone offsets (metres), rest pose: standing, facing +z, arms straight out along ±x (left = +x).
fn boxer_skeleton() -> Skeleton {
    let o = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    let offsets = [
        o(0.0, 0.0, 0.0),     // Hips
        o(0.0, 0.10, 0.0),    // Spine
        o(0.0, 0.20, 0.0),    // Spine1
        o(0.0, 0.22, 0.0),    // Neck
        o(0.0, 0.13, 0.0),    // Head
        o(0.04, 0.17, 0.0),   // LeftShoulder
        o(0.14, 0.0, 0.0),    // LeftArm
        o(0.28, 0.0, 0.0),    // LeftForeArm
        o(0.26, 0.0, 0.0),    // LeftHand
        o(-0.04, 0.17, 0.0),  // RightShoulder
        o(-0.14, 0.0, 0.0),   // RightArm
        o(-0.28, 0.0, 0.0),   // RightForeArm
        o(-0.26, 0.0, 0.0),   // RightHand
        o(0.09, -0.06, 0.0),  // LeftUpLeg
        o(0.0, -0.42, 0.0),   // LeftLeg
        o(0.0, -0.42, 0.0),   // LeftFoot
        o(0.0, -0.05, 0.13),  // LeftToeBase
        o(-0.09, -0.06, 0.0), // RightUpLeg
        o(0.0, -0.42, 0.0),   // RightLeg
        o(0.0, -0.42, 0.0),   // RightFoot
        o(0.0, -0.05, 0.13),  // RightToeBase
    ];
    Skeleton { offsets }
}

/// Local rotation of one arm: the upper arm turned from its rest direction (`side`·x) toward an outward,
/// downward/upward and forward mix, and the elbow bent by `bend` about a random axis across the forearm.
fn arm(rng: &mut SplitMix64, side: f64, punching: bool) -> (DMat3, DMat3) {
    let (out, up, fwd) = if punching {
        (rng.uniform(0.0, 0.4), rng.uniform(-0.3, 0.4), 1.0)
    } else {
        (rng.uniform(0.1, 0.9), rng.uniform(-0.9, 0.3), rng.uniform(0.0, 1.2))
    };
    let dir = DVec3::new(side * out, up, fwd).normalize();
    let shoulder = DMat3::from_quat(DQuat::from_rotation_arc(DVec3::X * side, dir));
    let bend = if punching { rng.uniform(0.0, 0.4) } else { rng.uniform(0.2, 2.4) };
    let phi = rng.uniform(0.0, 2.0 * PI);
    let axis = DVec3::new(0.0, phi.cos(), phi.sin());
    (shoulder, DMat3::from_axis_angle(axis, bend))
}

/// A random plausible boxer pose with its root at ground position (x, z) and heading `yaw` (0 = facing +z).
fn boxer(rng: &mut SplitMix64, skel: &Skeleton, x: f64, z: f64, yaw: f64, punch: bool) -> Pose {
    let mut local = [DMat3::IDENTITY; J];
    local[0] = DMat3::from_rotation_y(yaw);
    local[1] = DMat3::from_rotation_x(rng.uniform(-0.1, 0.35)) * DMat3::from_rotation_z(rng.uniform(-0.12, 0.12));
    local[2] = DMat3::from_rotation_y(rng.uniform(-0.4, 0.4));
    local[3] = DMat3::from_rotation_x(rng.uniform(-0.3, 0.3));
    let punch_left = punch && rng.uniform(0.0, 1.0) < 0.5;
    let (s, e) = arm(rng, 1.0, punch_left);
    local[6] = s;
    local[7] = e;
    let (s, e) = arm(rng, -1.0, punch && !punch_left);
    local[10] = s;
    local[11] = e;
    for (hip, knee) in [(13, 14), (17, 18)] {
        local[hip] = DMat3::from_rotation_x(rng.uniform(-0.4, 0.3)) * DMat3::from_rotation_z(rng.uniform(-0.1, 0.1));
        local[knee] = DMat3::from_rotation_x(rng.uniform(0.0, 0.6));
    }
    let height = 0.95 - rng.uniform(0.0, 0.08);
    forward_kinematics(skel, DVec3::new(x, height, z), &local)
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args.first().ok_or("usage: volume_cases OUT.npz [FRAMES] [SEED]")?;
    let frames: usize = args.get(1).map_or(Ok(200), |s| s.parse().map_err(|e| format!("FRAMES {s:?}: {e}")))?;
    let seed: u64 = args.get(2).map_or(Ok(20250), |s| s.parse().map_err(|e| format!("SEED {s:?}: {e}")))?;
    let mut rng = SplitMix64(seed);
    let skel = boxer_skeleton();

    let mut va = Array4::<f64>::zeros((frames, BONES, PRISM_VERTICES, 3));
    let mut vb = va.clone();
    let mut ja = Array3::<f64>::zeros((frames, J, 3));
    let mut jb = ja.clone();
    let mut vol = Array1::<f64>::zeros(frames);
    let mut ua = vol.clone();
    let mut ub = vol.clone();
    let mut ms = vol.clone();
    for t in 0..frames {
        // A third clinches (torsos and arms inside each other), the rest trade punches at range.
        let clinch = rng.uniform(0.0, 1.0) < 0.35;
        let dist = if clinch { rng.uniform(0.0, 0.3) } else { rng.uniform(0.3, 0.75) };
        let (yaw_a, yaw_b, side) = (rng.uniform(-0.4, 0.4), PI + rng.uniform(-0.4, 0.4), rng.uniform(-0.15, 0.15));
        let a = boxer(&mut rng, &skel, 0.0, 0.0, yaw_a, !clinch);
        let b = boxer(&mut rng, &skel, side, dist, yaw_b, !clinch);
        let start = Instant::now();
        let pa = BodyPrisms::from_pose(&a).map_err(|e| e.to_string())?;
        let pb = BodyPrisms::from_pose(&b).map_err(|e| e.to_string())?;
        let v = intersection_volume_cm3(&pa, &pb);
        ms[t] = start.elapsed().as_secs_f64() * 1e3;
        vol[t] = v;
        ua[t] = union_volume_m3(&pa) * CM3_PER_M3;
        ub[t] = union_volume_m3(&pb) * CM3_PER_M3;
        for (arr, body) in [(&mut va, &pa), (&mut vb, &pb)] {
            for (i, prism) in body.prisms.iter().enumerate() {
                for (k, v) in prism.vertices.iter().enumerate() {
                    for c in 0..3 {
                        arr[[t, i, k, c]] = v[c];
                    }
                }
            }
        }
        for (arr, pose) in [(&mut ja, &a), (&mut jb, &b)] {
            for (j, p) in pose.positions.iter().enumerate() {
                for c in 0..3 {
                    arr[[t, j, c]] = p[c];
                }
            }
        }
    }

    let tmp = format!("{out}.tmp");
    let write = || -> Result<(), Box<dyn std::error::Error>> {
        let mut npz = NpzWriter::new(std::fs::File::create(&tmp)?);
        npz.add_array("vertices_a", &va)?;
        npz.add_array("vertices_b", &vb)?;
        npz.add_array("volume_cm3", &vol)?;
        npz.add_array("union_volume_a_cm3", &ua)?;
        npz.add_array("union_volume_b_cm3", &ub)?;
        npz.add_array("joints_a", &ja)?;
        npz.add_array("joints_b", &jb)?;
        npz.add_array("time_ms", &ms)?;
        npz.finish()?;
        std::fs::rename(&tmp, out)?;
        Ok(())
    };
    write().map_err(|e| format!("writing {out}: {e}"))?;

    let mut sorted = ms.to_vec();
    sorted.sort_by(f64::total_cmp);
    let overlapping = vol.iter().filter(|&&v| v > 1.0).count();
    eprintln!(
        "volume_cases: {frames} frames, {overlapping} with volume > 1 cm³ (max {:.1} cm³); prisms + volume per frame pair: mean {:.3} ms, median {:.3} ms, max {:.3} ms",
        vol.iter().copied().fold(0.0, f64::max),
        sorted.iter().sum::<f64>() / frames.max(1) as f64,
        sorted.get(frames / 2).copied().unwrap_or(0.0),
        sorted.last().copied().unwrap_or(0.0),
    );
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("volume_cases: {e}");
        std::process::exit(1);
    }
}
