//! `ringside physics BOUT --mode detect|resolve --out OUT`: annotate (and correct) a two-fighter bout.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{bail, Result};
use ringside_motion::formats::bout::Bout;
use glam::DVec3;
use ringside_motion::{Pose, Skeleton};
use ringside_physics::carry::ArmCarry;
use ringside_physics::stored::{StoredDetector, STORED_KEYS};
use ringside_physics::annotations::Annotations;
use ringside_physics::correction::Mode;
use ringside_physics::impact::{contact_impact, ground_root, ImpactConfig, ImpactReport};
use ringside_physics::volume::{penetration_volumes_cm3, summarize_penetration, PenetrationVolumeSummary};
use ringside_physics::{BodyModel, Physics, PhysicsConfig};
use serde::Serialize;
use serde_json::json;

use crate::input::{open, BvhOptions};
use crate::progress::bar;

/// Arguments of `ringside physics`.
#[derive(clap::Args)]
pub struct Args {
    /// A two-fighter bout (.npz, or a DuoBox .npy).
    pub bout: PathBuf,
    /// detect: report only; resolve: report and correct; dynamic: the poses as targets of simulated
    /// bodies (a tracker); off: pass through.
    #[arg(long, default_value = "resolve", value_parser = parse_mode)]
    pub mode: Mode,
    /// Write the (corrected) bout with its physics annotations here (.npz).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Penetration tolerance of `resolve`, metres.
    #[arg(long, default_value_t = PhysicsConfig::default().tolerance_m)]
    pub tolerance: f64,
    /// Also compute the paper's penetration volume (prisms of 5 cm) before and after, and the
    /// contact-impact analysis (slower: milliseconds per frame).
    #[arg(long)]
    pub volume: bool,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// How fast the offline correction gives back a root separation it no longer needs, metres per frame (slow,
/// so that it does not read as sliding feet).
pub const EASE_OUT_M_PER_FRAME: f64 = 0.002;

/// Whether a bout was made by physics `dynamic` (its metadata says so). A simulated bout's gloves rest on
/// what they hit rather than overlapping it: re-detected, they touch within the contact margin
/// ([`PhysicsConfig::touch_within_margin`]), as the simulation counted them.
pub fn simulated(bout: &Bout) -> bool {
    bout.metadata.get("physics_mode").and_then(|m| m.as_str()) == Some("dynamic")
}

/// Physics mode from the command line (the physics crate's own parser).
pub fn parse_mode(s: &str) -> Result<Mode, String> {
    s.parse()
}

/// What the physics found over a bout, before and after its correction (`--json` prints it).
#[derive(Serialize)]
pub struct Summary {
    /// Frames of the bout run through the physics.
    pub frames: usize,
    /// Frame rate of the bout, frames per second.
    pub fps: f64,
    /// The physics mode's name (`detect`, `resolve`, `dynamic`, `off`).
    pub mode: &'static str,
    /// Frames of the input with at least one penetrating capsule pair.
    pub penetrating_frames_before: usize,
    /// Frames of the output with at least one penetrating capsule pair.
    pub penetrating_frames_after: usize,
    /// Deepest capsule penetration of the input over the bout, metres.
    pub max_depth_before_m: f64,
    /// Deepest capsule penetration of the output over the bout, metres.
    pub max_depth_after_m: f64,
    /// Frames of the output still penetrating deeper than the tolerance.
    pub frames_over_tolerance_after: usize,
    /// Hits landed by each fighter (red, blue) over the bout.
    pub hits: [usize; 2],
    /// Blocks made by each fighter (red, blue), counted for the defender.
    pub blocks: [usize; 2],
    /// Mean over frames of the mean joint displacement the correction introduced, metres.
    pub mean_joint_displacement_m: f64,
    /// Largest joint displacement the correction introduced over the bout, metres.
    pub max_joint_displacement_m: f64,
    /// Frames each fighter (red, blue) had its root or a capsule outside the ring.
    pub ring_violation_frames: [usize; 2],
    /// Penetration volume of the input, with `--volume`.
    pub volume_before: Option<PenetrationVolumeSummary>,
    /// Penetration volume of the output, with `--volume`.
    pub volume_after: Option<PenetrationVolumeSummary>,
    /// Contact-impact analysis of the output, with `--volume`.
    pub impact_after: Option<ImpactReport>,
    /// Per-frame series of the input motion, for plots.
    #[serde(skip)]
    pub timeline: Timeline,
}

/// Per-frame series of a bout as it was read (before any correction).
#[derive(Clone, Debug, Default)]
pub struct Timeline {
    /// Deepest capsule penetration, metres.
    pub depth_m: Vec<f64>,
    /// Capsule pairs in contact.
    pub contacts: Vec<usize>,
    /// Hits landed this frame, per fighter.
    pub hits: Vec<[usize; 2]>,
    /// Distance between the two roots on the ground, metres.
    pub root_distance_m: Vec<f64>,
    /// Penetration volume (prisms of 5 cm), cm³, when the volume was asked for.
    pub volume_cm3: Vec<f64>,
    /// The contacts of each frame: world point and depth (metres; > 0 penetrating, <= 0 within the margin).
    pub contact_points: Vec<Vec<([f64; 3], f64)>>,
    /// The hits of each frame: attacker and world point.
    pub hit_points: Vec<Vec<(usize, [f64; 3], [f64; 3])>>,
}

/// Runs the physics over every frame of a two-fighter bout: the corrected frames, the annotations, a summary.
pub fn run_bout(bout: &Bout, config: PhysicsConfig, volume: bool) -> Result<(Vec<[Pose; 2]>, Annotations, Summary)> {
    if bout.fighters.len() != 2 {
        bail!("physics needs a two-fighter bout; this one has {} (make one with `ringside convert A B OUT.npz`)", bout.fighters.len());
    }
    let [a, b] = [&bout.fighters[0], &bout.fighters[1]];
    let models = [Arc::new(BodyModel::from_pose(&a.poses[0])), Arc::new(BodyModel::from_pose(&b.poses[0]))];
    let tolerance = config.tolerance_m;
    let mode = config.mode;
    let mut physics = Physics::new(models[0].clone(), models[1].clone(), config)?;
    let dt = 1.0 / bout.fps;
    let n = bout.frames();
    let mut out = Vec::with_capacity(n);
    let mut ann = Annotations::default();
    let mut s = Summary {
        frames: n,
        fps: bout.fps,
        mode: mode.name(),
        penetrating_frames_before: 0,
        penetrating_frames_after: 0,
        max_depth_before_m: 0.0,
        max_depth_after_m: 0.0,
        frames_over_tolerance_after: 0,
        hits: [0; 2],
        blocks: [0; 2],
        mean_joint_displacement_m: 0.0,
        max_joint_displacement_m: 0.0,
        ring_violation_frames: [0; 2],
        volume_before: None,
        volume_after: None,
        impact_after: None,
        timeline: Timeline::default(),
    };
    let progress = bar(n as u64, "physics");
    // A fixed bout does not react to its corrections, so each frame would be corrected alone and snap back
    // the next (roots jumping tens of centimetres, arms flicking in and out). The correction's state is
    // carried instead: the roots' separation and the arms' moves of a frame are applied to the next frame's
    // poses before it is corrected, and given back slowly (see the constants) once no longer needed.
    let coherent = mode == Mode::Resolve;
    let mut input_physics = if coherent {
        Some(Physics::new(models[0].clone(), models[1].clone(), PhysicsConfig { mode: Mode::Detect, ..config })?)
    } else {
        None
    };
    let mut carried = [DVec3::ZERO; 2];
    let mut arm_carry = [ArmCarry::default(); 2];
    let skeletons = [Skeleton::measure(&a.poses[0]), Skeleton::measure(&b.poses[0])];
    for t in 0..n {
        let mut poses = [a.poses[t], b.poses[t]];
        s.timeline.root_distance_m.push((ground_root(&poses[0]) - ground_root(&poses[1])).length());
        if coherent {
            for k in 0..2 {
                let len = carried[k].length();
                if len > 0.0 {
                    carried[k] *= (len - EASE_OUT_M_PER_FRAME.min(len)) / len;
                }
                for q in poses[k].positions.iter_mut() {
                    *q += carried[k];
                }
                arm_carry[k].apply(&skeletons[k], &mut poses[k]);
            }
        }
        let proposed = poses;
        // What the input itself penetrates, whatever the carried state moved.
        let input_before = match input_physics.as_mut() {
            Some(p) => Some(p.step(&mut [a.poses[t], b.poses[t]], dt)?.penetration_before),
            None => None,
        };
        let r = physics.step(&mut poses, dt)?;
        let before = input_before.unwrap_or(r.penetration_before);
        if coherent {
            for k in 0..2 {
                let d = poses[k].positions[0] - proposed[k].positions[0];
                carried[k] += DVec3::new(d.x, 0.0, d.z);
                arm_carry[k].absorb(&proposed[k], &poses[k]);
            }
        }
        s.timeline.depth_m.push(before.max_depth_m);
        s.timeline.contacts.push(r.contacts.len());
        s.timeline.contact_points.push(r.contacts.iter().map(|c| (c.point.to_array(), c.depth_m)).collect());
        s.timeline.hit_points.push(r.hits.iter().map(|h| (h.attacker, h.point.to_array(), h.normal.to_array())).collect());
        let mut landed = [0; 2];
        for h in &r.hits {
            landed[h.attacker] += 1;
        }
        s.timeline.hits.push(landed);
        ann.push(t, r);
        s.penetrating_frames_before += (before.count > 0) as usize;
        s.penetrating_frames_after += (r.penetration_after.count > 0) as usize;
        s.max_depth_before_m = s.max_depth_before_m.max(before.max_depth_m);
        s.max_depth_after_m = s.max_depth_after_m.max(r.penetration_after.max_depth_m);
        s.frames_over_tolerance_after += (r.penetration_after.max_depth_m > tolerance + 1e-9) as usize;
        for h in &r.hits {
            s.hits[h.attacker] += 1;
        }
        for k in &r.blocks {
            s.blocks[k.defender()] += 1;
        }
        for f in 0..2 {
            s.ring_violation_frames[f] += r.ring.violation[f] as usize;
        }
        s.mean_joint_displacement_m += r.mean_joint_displacement_m / n as f64;
        s.max_joint_displacement_m = s.max_joint_displacement_m.max(r.max_joint_displacement_m);
        out.push(poses);
        progress.inc(1);
    }
    progress.finish_and_clear();
    if volume {
        let (b0, b1): (Vec<Pose>, Vec<Pose>) = (a.poses[..n].to_vec(), b.poses[..n].to_vec());
        let (c0, c1): (Vec<Pose>, Vec<Pose>) = out.iter().map(|p| (p[0], p[1])).unzip();
        s.timeline.volume_cm3 = penetration_volumes_cm3(&b0, &b1)?;
        s.volume_before = Some(summarize_penetration(&s.timeline.volume_cm3, 0.0));
        s.volume_after = Some(summarize_penetration(&penetration_volumes_cm3(&c0, &c1)?, 0.0));
        s.impact_after = Some(contact_impact(&c0, &c1, &ImpactConfig::default())?);
    }
    Ok((out, ann, s))
}

/// Runs `ringside physics`: the physics over the bout, the summary printed, the bout written with `--out`.
pub fn run(args: Args) -> Result<()> {
    let bout = open(&args.bout, &args.bvh)?.bout;
    let config = PhysicsConfig { mode: args.mode, tolerance_m: args.tolerance, touch_within_margin: simulated(&bout), ..PhysicsConfig::default() };
    let (frames, ann, summary) = run_bout(&bout, config, args.volume)?;
    if let Some(out) = &args.out {
        let mut written = bout.clone();
        for (f, clip) in written.fighters.iter_mut().enumerate() {
            clip.poses = frames.iter().map(|p| p[f]).collect();
        }
        // The input's physics annotations described its own poses; the new ones describe these rows, from
        // frame 0. With `off` nothing is measured, so none are written and the metadata says so.
        let (floats, ints) = ann.into_arrays();
        for k in floats.keys() {
            written.arrays.remove(k);
        }
        for k in ints.keys() {
            written.int_arrays.remove(k);
        }
        for k in STORED_KEYS {
            written.arrays.remove(&format!("stored_{k}"));
        }
        let computed = args.mode != Mode::Off;
        if computed {
            written.arrays.extend(floats);
            written.int_arrays.extend(ints);
        }
        if matches!(args.mode, Mode::Resolve | Mode::Dynamic) && !frames.is_empty() {
            // The corrected (or simulated) rows moved: their own detection, as a re-read of this file finds it.
            let mut d = StoredDetector::new(&frames[0], bout.fps, args.mode == Mode::Dynamic)?;
            for f in &frames[1..] {
                d.push(f)?;
            }
            written.arrays.extend(d.arrays());
        }
        if !written.metadata.is_object() {
            written.metadata = json!({});
        }
        if let serde_json::Value::Object(m) = &mut written.metadata {
            m.insert("physics".into(), json!({"mode": summary.mode, "tolerance_m": args.tolerance, "source": args.bout.display().to_string()}));
            m.insert("physics_mode".into(), json!(summary.mode));
            m.insert("physics_computed".into(), json!(computed));
            m.insert("annotations_first_frame".into(), json!(0));
        }
        written.write(out)?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_summary(&summary);
    }
    Ok(())
}

/// Prints the summary as text, depths and displacements in centimetres.
pub fn print_summary(s: &Summary) {
    println!("physics ({}) on {} frames at {} fps", s.mode, s.frames, s.fps);
    println!("  penetrating frames  before {:>6}   after {:>6}", s.penetrating_frames_before, s.penetrating_frames_after);
    println!("  max depth           before {:>6.2} cm after {:>6.2} cm", 100.0 * s.max_depth_before_m, 100.0 * s.max_depth_after_m);
    println!("  frames over tolerance after correction: {}", s.frames_over_tolerance_after);
    println!("  hits                red {:>4}   blue {:>4}", s.hits[0], s.hits[1]);
    println!("  blocks              red {:>4}   blue {:>4}", s.blocks[0], s.blocks[1]);
    println!("  joint displacement  mean {:.2} cm, max {:.2} cm", 100.0 * s.mean_joint_displacement_m, 100.0 * s.max_joint_displacement_m);
    println!("  ring violations     red {:>4}   blue {:>4} frames", s.ring_violation_frames[0], s.ring_violation_frames[1]);
    if let (Some(b), Some(a)) = (&s.volume_before, &s.volume_after) {
        println!(
            "  penetration volume  before: {} frames, mean {:.1} cm3/frame; after: {} frames, mean {:.1} cm3/frame",
            b.penetrating_frames, b.mean_volume_cm3_all_frames, a.penetrating_frames, a.mean_volume_cm3_all_frames
        );
    }
}
