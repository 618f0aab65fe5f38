//! The physics benchmark and its realistic bout: a real capture against a mirrored, time-shifted copy of
//! itself placed facing it at punching range.
//!
//! [`sparring_bout`] builds the bout from any clip: fighter B at frame k is fighter A's pose at frame
//! `(k + shift) mod n`, mirrored through x = 0 (left and right swapped), then turned about +Y and moved so
//! that its mean facing is opposite to A's and its mean root sits `distance_m` in front of A's mean root
//! (means over the clip; both roots then wander as captured). [`bench`](fn@bench) steps a bout in mode `detect` and
//! in mode `resolve` and reports the mean wall time per frame (one thread; each pass starts a fresh
//! [`Physics`]), with what the resolve pass found and did.

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use glam::{DMat3, DVec3};
use ringside_motion::formats::bvh::{Bvh, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::resample::resample;
use ringside_motion::root::root_frame;
use ringside_motion::{Clip, Pose, Skeleton};
use serde::Serialize;

use crate::body::BodyModel;
use crate::correction::Mode;
use crate::error::{PhysicsError, Result};
use crate::pipeline::{Physics, PhysicsConfig};
use crate::synthetic::mirrored;

/// The bundled capture, relative to the workspace root.
pub const CAPTURE: &str = "assets/mocap/Boxing_Toes.bvh";

/// A two-fighter bout ready to step.
#[derive(Clone, Debug)]
pub struct Bout {
    /// The two fighters' body models, fighter 0 then fighter 1.
    pub models: [Arc<BodyModel>; 2],
    /// Both fighters' poses per frame.
    pub frames: Vec<[Pose; 2]>,
    /// Frames per second of `frames`.
    pub fps: f64,
}

/// Mean horizontal root position and unit facing of a clip.
fn mean_root(poses: &[Pose]) -> (DVec3, DVec3) {
    let mut c = DVec3::ZERO;
    let mut f = DVec3::ZERO;
    for p in poses {
        let r = root_frame(p);
        c += r.position;
        f += r.forward();
    }
    let c = c / poses.len().max(1) as f64;
    (DVec3::new(c.x, 0.0, c.z), DVec3::new(f.x, 0.0, f.z).try_normalize().unwrap_or(DVec3::Z))
}

fn yaw_of(v: DVec3) -> f64 {
    v.x.atan2(v.z)
}

/// The bout of `clip` against its mirrored copy shifted by `shift_s` seconds, `distance_m` apart (see the
/// module doc). Fighter B's body model is measured from its first pose.
pub fn sparring_bout(clip: &Clip, shift_s: f64, distance_m: f64) -> Result<Bout> {
    if clip.is_empty() {
        return Err(PhysicsError::Motion("sparring bout: the clip has no frames".into()));
    }
    for (what, v) in [("shift_s", shift_s), ("distance_m", distance_m)] {
        if !v.is_finite() {
            return Err(PhysicsError::Motion(format!("sparring bout: {what} = {v} is not finite")));
        }
    }
    clip.check_values("sparring bout").map_err(|e| PhysicsError::Motion(e.to_string()))?;
    let n = clip.len();
    let mirror: Vec<Pose> = clip.poses.iter().map(mirrored).collect();
    let (ca, fa) = mean_root(&clip.poses);
    let (cm, fm) = mean_root(&mirror);
    let turn = DMat3::from_rotation_y(yaw_of(-fa) - yaw_of(fm));
    let shift = ca + fa * distance_m - turn * cm;
    let k0 = ((shift_s * clip.fps).round() as i64).rem_euclid(n as i64) as usize;
    let frames: Vec<[Pose; 2]> = (0..n).map(|k| [clip.poses[k], mirror[(k + k0) % n].rotated(&turn).translated(shift)]).collect();
    let models = [Arc::new(BodyModel::from_pose(&frames[0][0])), Arc::new(BodyModel::new(&Skeleton::measure(&frames[0][1])))];
    Ok(Bout { models, frames, fps: clip.fps })
}

/// The bundled capture (or any BVH with a built-in joint map) as a clip at `fps`.
fn capture_clip(path: &Path, fps: f64) -> Result<Clip> {
    let motion = |e: ringside_motion::MotionError| PhysicsError::Motion(e.to_string());
    let bvh = Bvh::read(path).map_err(motion)?;
    let map = JointMap::detect(&bvh)
        .ok_or_else(|| PhysicsError::Motion(format!("{}: no built-in joint map fits this hierarchy", path.display())))?;
    let unit = ringside_motion::formats::bvh::Unit::guess(&bvh);
    let clip = bvh_to_clip(&bvh, &map, unit, UpAxis::Y).map_err(motion)?;
    resample(&clip, fps, 0.0).map_err(motion)
}

/// The bundled capture (or any BVH with a built-in joint map) as a sparring bout at `fps`.
pub fn capture_bout(path: &Path, fps: f64, shift_s: f64, distance_m: f64) -> Result<Bout> {
    sparring_bout(&capture_clip(path, fps)?, shift_s, distance_m)
}

/// [`capture_bout`] for `frames` frames, however long the capture: both fighters replay it in a loop
/// whose seam is crossfaded ([`ringside_motion::looping`]), so no fighter's target jumps.
pub fn looped_capture_bout(path: &Path, fps: f64, shift_s: f64, distance_m: f64, frames: usize) -> Result<Bout> {
    let clip = capture_clip(path, fps)?;
    // Long enough that the shifted copy's index never wraps within `frames`.
    let len = frames + (shift_s * fps).round().max(0.0) as usize + 1;
    let poses = (0..len).map(|k| ringside_motion::looping::looped_frame(&clip, clip.len(), k).0).collect();
    let mut bout = sparring_bout(&Clip { fps: clip.fps, poses }, shift_s, distance_m)?;
    bout.frames.truncate(frames);
    Ok(bout)
}

/// What [`bench`](fn@bench) measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct BenchResult {
    /// Frames of the bout stepped in each repeat.
    pub frames: usize,
    /// How many times the bout was stepped per mode.
    pub repeats: usize,
    /// Mean wall time of one `Physics::step` in mode `detect`, microseconds.
    pub detect_us_per_frame: f64,
    /// Mean wall time of one `Physics::step` in mode `resolve` (detection included), microseconds.
    pub resolve_us_per_frame: f64,
    /// Mean contacts reported per frame (before correction).
    pub contacts_per_frame: f64,
    /// Frames with a pair deeper than the tolerance before correction.
    pub frames_over_tolerance: usize,
    /// Deepest penetration before / after correction over the bout, metres.
    pub max_depth_before_m: f64,
    /// Deepest penetration after correction over the bout, metres.
    pub max_depth_after_m: f64,
    /// Frames where the correction did not reach the tolerance.
    pub unconverged_frames: usize,
    /// Mean (over frames) of the mean joint displacement the correction introduced, metres.
    pub mean_joint_displacement_m: f64,
    /// Largest joint displacement over the bout, metres.
    pub max_joint_displacement_m: f64,
    /// Mean wall time of one `Physics::step` in mode `dynamic` (simulated bodies at the default rate,
    /// contacts and hits of the simulated poses), microseconds; one pass whatever `repeats` says.
    pub dynamic_us_per_frame: f64,
    /// Deepest penetration of the simulated poses, metres.
    pub dynamic_max_depth_m: f64,
    /// Hits on the simulated poses.
    pub dynamic_hits: usize,
    /// Mean collision queries per frame in mode `resolve`.
    pub queries_per_frame: f64,
    /// Hits detected over the bout (mode `resolve`).
    pub hits: usize,
    /// Blocks detected over the bout (mode `resolve`).
    pub blocks: usize,
}

/// Steps `bout` `repeats` times in mode `detect` and in mode `resolve` (a fresh [`Physics`] each pass,
/// `config` otherwise) and reports mean microseconds per frame and the resolve pass's findings.
pub fn bench(bout: &Bout, config: &PhysicsConfig, repeats: usize) -> Result<BenchResult> {
    let repeats = repeats.max(1);
    let dt = 1.0 / bout.fps;
    let mut out = BenchResult { frames: bout.frames.len(), repeats, ..Default::default() };
    for mode in [Mode::Detect, Mode::Resolve, Mode::Dynamic] {
        let cfg = PhysicsConfig { mode, ..*config };
        let mut elapsed = 0.0;
        // A dynamic pass costs about a hundred resolve passes: one is enough to time it.
        let passes = if mode == Mode::Dynamic { 1 } else { repeats };
        for rep in 0..passes {
            let mut physics = Physics::new(bout.models[0].clone(), bout.models[1].clone(), cfg)?;
            let first_queries = physics.world_mut().queries();
            let mut poses_buf = bout.frames.clone();
            let start = Instant::now();
            for poses in poses_buf.iter_mut() {
                let report = physics.step(poses, dt)?;
                if rep == 0 && mode == Mode::Resolve {
                    out.contacts_per_frame += report.contacts.len() as f64;
                    out.frames_over_tolerance += (report.penetration_before.max_depth_m > cfg.tolerance_m) as usize;
                    out.max_depth_before_m = out.max_depth_before_m.max(report.penetration_before.max_depth_m);
                    out.max_depth_after_m = out.max_depth_after_m.max(report.penetration_after.max_depth_m);
                    out.unconverged_frames += (!report.correction.converged) as usize;
                    out.mean_joint_displacement_m += report.mean_joint_displacement_m;
                    out.max_joint_displacement_m = out.max_joint_displacement_m.max(report.max_joint_displacement_m);
                    out.hits += report.hits.len();
                    out.blocks += report.blocks.len();
                }
                if mode == Mode::Dynamic {
                    out.dynamic_max_depth_m = out.dynamic_max_depth_m.max(report.penetration_after.max_depth_m);
                    out.dynamic_hits += report.hits.len();
                }
            }
            elapsed += start.elapsed().as_secs_f64();
            if rep == 0 && mode == Mode::Resolve {
                out.queries_per_frame = (physics.world_mut().queries() - first_queries) as f64 / bout.frames.len().max(1) as f64;
            }
        }
        let us = elapsed * 1e6 / (passes * bout.frames.len().max(1)) as f64;
        match mode {
            Mode::Detect => out.detect_us_per_frame = us,
            Mode::Dynamic => out.dynamic_us_per_frame = us,
            _ => out.resolve_us_per_frame = us,
        }
    }
    let n = bout.frames.len().max(1) as f64;
    out.contacts_per_frame /= n;
    out.mean_joint_displacement_m /= n;
    Ok(out)
}
