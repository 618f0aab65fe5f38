//! `ringside track MOTION`: one fighter's motion as the target of a simulated body (mode `dynamic`'s
//! body, alone on the canvas): how closely the body follows it, how much help it needs to stay up, and
//! whether it falls. A physics tracker's error and residual force measure how physically plausible a
//! motion is (PhysDiff, ICCV 2023); this one is the env's own body, gains and assist.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use anyhow::{bail, Result};
use glam::DVec3;
use ringside_motion::looping::looped_frame_walking_on;
use ringside_motion::resample::resample;
use ringside_motion::skeleton::{JOINT_NAMES, J};
use ringside_motion::Pose;
use ringside_physics::dynamic::{DynamicParams, DynamicWorld, SimulatedBodies, GRAVITY_MPS2};
use ringside_physics::body::FOOT_CAPSULES;
use ringside_physics::{BodyModel, Ring};
use serde::Serialize;

use crate::input::{open, BvhOptions};
use crate::progress::bar;

/// Frame rate of the tracking, the env's.
const FPS: f64 = 30.0;
/// How far away the second (unused) body of the dynamic world stands, metres.
const ELSEWHERE_M: f64 = 100.0;
/// A target whose body (the feet aside) reaches deeper than this into the floor cannot be tracked: the
/// floor holds the simulated body up (the env's penetration tolerance, metres).
const IN_FLOOR_M: f64 = 0.01;

/// How far the deepest capsule of `pose`, the feet aside, reaches below the floor, metres (negative:
/// all of them above it). The feet stand on their soles, which the capsules do not model.
fn depth_in_floor_m(model: &BodyModel, pose: &Pose) -> f64 {
    let segments = model.placed(pose);
    (0..segments.len())
        .filter(|i| !FOOT_CAPSULES.contains(i))
        .map(|i| model.radius(i) - segments[i].a.y.min(segments[i].b.y))
        .fold(f64::NEG_INFINITY, f64::max)
}

/// Arguments of `ringside track`.
#[derive(clap::Args)]
pub struct Args {
    /// A motion file (.bvh, a bout .npz, a DuoBox .npy).
    pub motion: PathBuf,
    /// Which fighter of a two-fighter file to track (0 or 1).
    #[arg(long, default_value_t = 0)]
    pub fighter: usize,
    /// Seconds to track; a motion shorter than this is looped, each pass going on from where the one
    /// before ends on the floor, its seam crossfaded (default: the motion's length).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The cap of the residual root force, as a fraction of body weight (0: pure physics).
    #[arg(long, default_value_t = DynamicParams::default().assist)]
    pub assist: f64,
    /// Physics steps per second.
    #[arg(long, default_value_t = DynamicParams::default().rate_hz)]
    pub rate: f64,
    /// Rapier's solver substeps of each physics step.
    #[arg(long, default_value_t = DynamicParams::default().solver_substeps)]
    pub substeps: u32,
    /// Body mass, kg.
    #[arg(long, default_value_t = ringside_physics::body::DEFAULT_TOTAL_MASS_KG)]
    pub mass: f64,
    /// The engine that simulates the body: Rapier (the env's), or MuJoCo (the cross-check; a build with
    /// the `mujoco` feature).
    #[arg(long, value_enum, default_value_t = Engine::Rapier)]
    pub engine: Engine,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// An engine of the dynamic mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Engine {
    /// Rapier 0.36, the env's.
    Rapier,
    /// MuJoCo 3.17, the cross-check.
    Mujoco,
}

/// The simulated bodies of `engine`.
pub fn simulated_bodies(engine: Engine, models: [Arc<BodyModel>; 2], params: DynamicParams, ring: &Ring, first: &[Pose; 2]) -> Result<Box<dyn SimulatedBodies>> {
    Ok(match engine {
        Engine::Rapier => Box::new(DynamicWorld::new(models, params, ring, first)?),
        #[cfg(feature = "mujoco")]
        Engine::Mujoco => Box::new(ringside_physics::dynamic::mujoco_world::MujocoDynamicWorld::new(models, params, ring, first)?),
        #[cfg(not(feature = "mujoco"))]
        Engine::Mujoco => bail!("this ringside was built without MuJoCo: rebuild with `--features mujoco` (scripts/setup.sh does)"),
    })
}

/// What tracking a motion measured.
#[derive(Debug, Serialize)]
pub struct TrackReport {
    /// Frames tracked (30 fps).
    pub frames: usize,
    /// The engine.
    pub engine: Engine,
    /// Physics steps per second.
    pub rate_hz: f64,
    /// The assist's cap, body weights.
    pub assist: f64,
    /// Body mass with the gloves, kg.
    pub mass_kg: f64,
    /// Mean over frames of the mean joint error (simulated joint against target), mm.
    pub mean_error_mm: f64,
    /// The worst frame's mean joint error, mm.
    pub worst_frame_error_mm: f64,
    /// The frame of that worst frame.
    pub worst_frame: usize,
    /// Frames whose target puts a body part other than the feet more than 1 cm into the floor (a capture
    /// sitting or lying on the canvas, inside a capsule body's pelvis): the floor holds the simulated body
    /// up there, so they are an error no tracker of these bodies can remove.
    pub target_in_floor_frames: usize,
    /// The worst frame's mean joint error among the other frames, mm.
    pub worst_frame_above_floor_error_mm: f64,
    /// The frame of that worst frame.
    pub worst_frame_above_floor: usize,
    /// Mean error of each joint over the frames, mm, by joint name.
    pub joint_error_mm: Vec<(&'static str, f64)>,
    /// Every frame's mean joint error, mm, in order (to plot, or to find where a body lost its target).
    pub frame_error_mm: Vec<f64>,
    /// Mean residual root force over body weight.
    pub assist_fraction_bw: f64,
    /// Mean residual root force, N.
    pub assist_force_n: f64,
    /// Mean residual root torque, N·m.
    pub assist_torque_nm: f64,
    /// Residual work, J.
    pub assist_work_j: f64,
    /// Frames with the residual at its cap.
    pub assist_capped_frames: usize,
    /// Seconds until the first fall (`None`: no fall).
    pub first_fall_s: Option<f64>,
    /// Frames spent down.
    pub fallen_frames: usize,
    /// Wall time per frame, microseconds (the world simulates two bodies; the other stands far away).
    pub us_per_frame: f64,
}

/// Runs `ringside track`: the chosen fighter's motion tracked by a simulated body, the report printed.
pub fn run(args: Args) -> Result<()> {
    let opened = open(&args.motion, &args.bvh)?;
    let bout = opened.bout;
    let Some(clip) = bout.fighters.get(args.fighter) else {
        bail!("{}: no fighter {} (the file has {})", args.motion.display(), args.fighter, bout.fighters.len());
    };
    if clip.is_empty() {
        bail!("{}: fighter {} has no frames", args.motion.display(), args.fighter);
    }
    if !(args.mass.is_finite() && args.mass > 0.0) {
        bail!("--mass {} must be a positive number of kilograms", args.mass);
    }
    let clip = resample(clip, FPS, 0.0)?;
    let seconds = args.seconds.unwrap_or(clip.duration_s());
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 3600.0) {
        bail!("--seconds {seconds} must be in (0, 3600]");
    }
    let params = DynamicParams { assist: args.assist, rate_hz: args.rate, solver_substeps: args.substeps, ..DynamicParams::default() };
    params.validate()?;
    let frames = ((seconds * FPS).round() as usize).max(1);
    let away = DVec3::new(ELSEWHERE_M, 0.0, 0.0);
    let target = |k: usize| -> [Pose; 2] {
        let p = looped_frame_walking_on(&clip, clip.len(), k).0;
        [p, p.translated(away)]
    };
    let first = target(0);
    let skeleton_body = |p: &Pose| -> Result<Arc<BodyModel>> {
        let params = ringside_physics::body::BodyParams { total_mass_kg: args.mass, ..Default::default() };
        Ok(Arc::new(BodyModel::with_params(&ringside_motion::Skeleton::measure(p), &params)?))
    };
    let model = skeleton_body(&first[0])?;
    // The ring's ropes far beyond both bodies: a tracker on an empty canvas.
    let ring = Ring { half_side_m: 2.0 * ELSEWHERE_M };
    let mut world = simulated_bodies(args.engine, [model.clone(), model.clone()], params, &ring, &first)?;
    let mut out = first;
    let weight = world.mass_kg()[0] * GRAVITY_MPS2;
    let mut r = TrackReport {
        frames,
        engine: args.engine,
        rate_hz: params.rate_hz,
        assist: params.assist,
        mass_kg: world.mass_kg()[0],
        mean_error_mm: 0.0,
        worst_frame_error_mm: 0.0,
        worst_frame: 0,
        target_in_floor_frames: 0,
        worst_frame_above_floor_error_mm: 0.0,
        worst_frame_above_floor: 0,
        joint_error_mm: Vec::new(),
        frame_error_mm: Vec::with_capacity(frames),
        assist_fraction_bw: 0.0,
        assist_force_n: 0.0,
        assist_torque_nm: 0.0,
        assist_work_j: 0.0,
        assist_capped_frames: 0,
        first_fall_s: None,
        fallen_frames: 0,
        us_per_frame: 0.0,
    };
    let mut per_joint = [0.0f64; J];
    let progress = bar(frames as u64, "track");
    let start = Instant::now();
    for k in 0..frames {
        let t = target(k);
        let f = world.step(&t, 1.0 / FPS, &mut out)?;
        let e = f.tracking_error_m[0] * 1e3;
        r.mean_error_mm += e / frames as f64;
        r.frame_error_mm.push(e);
        if e > r.worst_frame_error_mm {
            r.worst_frame_error_mm = e;
            r.worst_frame = k;
        }
        if depth_in_floor_m(&model, &t[0]) > IN_FLOOR_M {
            r.target_in_floor_frames += 1;
        } else if e > r.worst_frame_above_floor_error_mm {
            r.worst_frame_above_floor_error_mm = e;
            r.worst_frame_above_floor = k;
        }
        for (j, v) in per_joint.iter_mut().enumerate() {
            *v += f.joint_error_m[0][j] * 1e3 / frames as f64;
        }
        r.assist_force_n += f.assist_force_n[0] / frames as f64;
        r.assist_torque_nm += f.assist_torque_nm[0] / frames as f64;
        r.assist_work_j += f.assist_work_j[0];
        r.assist_capped_frames += f.assist_capped[0] as usize;
        r.fallen_frames += f.fallen[0] as usize;
        if f.fallen[0] && r.first_fall_s.is_none() {
            r.first_fall_s = Some(k as f64 / FPS);
        }
        progress.inc(1);
    }
    progress.finish_and_clear();
    r.us_per_frame = start.elapsed().as_secs_f64() / frames as f64 * 1e6;
    r.assist_fraction_bw = r.assist_force_n / weight;
    r.joint_error_mm = JOINT_NAMES.iter().copied().zip(per_joint).collect();
    if args.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "track: {} fighter {}, {} frames ({:.1} s at 30 fps), {:?}, {} Hz, assist {} body weights, {:.1} kg",
        args.motion.display(),
        args.fighter,
        r.frames,
        r.frames as f64 / FPS,
        r.engine,
        r.rate_hz,
        r.assist,
        r.mass_kg
    );
    println!("  joint error   mean {:.1} mm   worst frame {:.1} mm (frame {})", r.mean_error_mm, r.worst_frame_error_mm, r.worst_frame);
    if r.target_in_floor_frames > 0 {
        println!(
            "  in the floor  {} frames put the target's body more than 1 cm into the floor; of the others, the worst {:.1} mm (frame {})",
            r.target_in_floor_frames, r.worst_frame_above_floor_error_mm, r.worst_frame_above_floor
        );
    }
    let mut worst: Vec<_> = r.joint_error_mm.clone();
    worst.sort_by(|a, b| b.1.total_cmp(&a.1));
    let list: Vec<String> = worst.iter().take(4).map(|(n, e)| format!("{n} {e:.0}")).collect();
    println!("  worst joints  {} mm", list.join(", "));
    println!(
        "  assist        {:.3} body weights on average ({:.0} N, {:.0} N m), {:.0} J of work, at its cap on {} frames",
        r.assist_fraction_bw, r.assist_force_n, r.assist_torque_nm, r.assist_work_j, r.assist_capped_frames
    );
    match r.first_fall_s {
        Some(t) => println!("  falls         first after {t:.2} s; down on {} frames", r.fallen_frames),
        None => println!("  falls         none"),
    }
    println!("  speed         {:.0} us per frame", r.us_per_frame);
    Ok(())
}
