//! `ringside crosscheck [BOUT...]`: Rapier's contacts against MuJoCo's on the same capsules.

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::Result;
use ringside_motion::formats::atomic_write::write_file_atomically;
use ringside_motion::Pose;
use ringside_physics::bench::capture_bout;
use ringside_physics::crosscheck::{pairs_of_contacts, Agreement, DEFAULT_MIN_DEPTH_M};
use ringside_physics::{BodyModel, ContactWorld};
use serde_json::json;

use crate::input::{asset, open, BvhOptions};

/// Arguments of `ringside crosscheck`.
#[derive(clap::Args)]
pub struct Args {
    /// Two-fighter bouts to check; without any, the bundled capture against mirrored, time-shifted
    /// copies of itself at punching range (10 bouts at 30 fps).
    pub bouts: Vec<PathBuf>,
    /// Pairs shallower than this (metres) need not agree.
    #[arg(long, default_value_t = DEFAULT_MIN_DEPTH_M)]
    pub min_depth: f64,
    /// Also write every `--dump-every`-th frame's capsules (segments, radii) and Rapier's pair depths as
    /// JSON, for an independent check (tests/python/test_mujoco_crosscheck.py runs MuJoCo's Python package
    /// on it).
    #[arg(long)]
    pub dump: Option<PathBuf>,
    /// With --dump, write every this many-th frame of each bout (1: all of them).
    #[arg(long, default_value_t = 30)]
    pub dump_every: usize,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
    /// Cross-check the dynamics instead: the bundled capture against mirrored, time-shifted copies of
    /// itself (replay vs replay, `--count` bouts of `--frames` frames) in mode `dynamic`, simulated by Rapier
    /// and by MuJoCo on the same bodies and targets; per-joint differences and hit impulses compared.
    #[arg(long)]
    pub dynamic: bool,
    /// With --dynamic: bouts to run.
    #[arg(long, default_value_t = 10)]
    pub count: usize,
    /// With --dynamic: the distance between the fighters' roots, metres, in every bout (default: 0.55 to
    /// 1.0 m, the contact cross-check's spread; 2.2 m keeps them apart, each tracking alone).
    #[arg(long)]
    pub distance: Option<f64>,
    /// With --dynamic: frames of each bout (30 fps; the capture loops, its seam crossfaded).
    #[arg(long, default_value_t = 1800)]
    pub frames: usize,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The default cross-check set: shifts of 0..27 s and distances of 0.55..1.0 m between the roots.
pub fn capture_bouts() -> Result<Vec<(String, Arc<BodyModel>, Arc<BodyModel>, Vec<[Pose; 2]>)>> {
    let path = asset(ringside_motion::assets::CAPTURE)?;
    (0..10)
        .map(|k| {
            let shift = 3.0 * k as f64 + 1.0;
            let distance = 0.55 + 0.05 * k as f64;
            let b = capture_bout(&path, 30.0, shift, distance)?;
            let [m0, m1] = b.models;
            Ok((format!("capture vs mirror, shift {shift} s, {distance:.2} m"), m0, m1, b.frames))
        })
        .collect()
}

#[cfg(feature = "mujoco")]
fn agreement(m0: &Arc<BodyModel>, m1: &Arc<BodyModel>, frames: &[[Pose; 2]], min_depth: f64) -> Result<Agreement> {
    use ringside_physics::mujoco::MujocoWorld;
    let mut rapier = ContactWorld::new(m0.clone(), m1.clone(), 0.0);
    // Rapier's step on every frame: the cross-check compares the two engines, not the test in front.
    rapier.set_skip_when_apart(false);
    let mut mujoco = MujocoWorld::new([m0, m1], ringside_physics::Ring::default().half_side_m)?;
    let mut agreement = Agreement::default();
    for [a, b] in frames {
        let r = pairs_of_contacts(rapier.contacts(a, b));
        let m = mujoco.contacts_of_segments(rapier.segments());
        agreement.add_frame(&r, m, min_depth);
    }
    Ok(agreement)
}

#[cfg(not(feature = "mujoco"))]
fn agreement(_: &Arc<BodyModel>, _: &Arc<BodyModel>, _: &[[Pose; 2]], _: f64) -> Result<Agreement> {
    anyhow::bail!("this ringside was built without MuJoCo: rebuild with `--features mujoco` (scripts/setup.sh does)")
}

/// Runs `ringside crosscheck`: each bout's contacts in both engines, agreement per bout and over all.
pub fn run(args: Args) -> Result<()> {
    if args.dynamic {
        return crate::cli::crosscheck_dynamic::run(&args);
    }
    let mut sets: Vec<BoutSet> = Vec::new();
    if args.bouts.is_empty() {
        sets = capture_bouts()?;
    }
    for p in &args.bouts {
        let bout = open(p, &args.bvh)?.bout;
        anyhow::ensure!(bout.fighters.len() == 2, "{}: needs two fighters, has {}", p.display(), bout.fighters.len());
        let frames: Vec<[Pose; 2]> = (0..bout.frames()).map(|t| [bout.fighters[0].poses[t], bout.fighters[1].poses[t]]).collect();
        let m0 = Arc::new(BodyModel::from_pose(&frames[0][0]));
        let m1 = Arc::new(BodyModel::from_pose(&frames[0][1]));
        sets.push((p.display().to_string(), m0, m1, frames));
    }
    if let Some(path) = &args.dump {
        dump(path, &sets, args.dump_every.max(1))?;
    }
    let mut total = Agreement::default();
    let mut rows = Vec::new();
    for (name, m0, m1, frames) in &sets {
        let a = agreement(m0, m1, frames, args.min_depth)?;
        rows.push(json!({"bout": name, "frames": a.frames, "pairs_rapier": a.rapier_pairs, "pairs_mujoco": a.mujoco_pairs,
            "precision": a.precision(), "recall": a.recall(), "max_depth_diff_m": a.max_depth_diff_m}));
        total.merge(&a);
    }
    let summary = json!({
        "bouts": rows, "frames": total.frames, "min_depth_m": args.min_depth,
        "pairs_rapier": total.rapier_pairs, "pairs_mujoco": total.mujoco_pairs,
        "precision": total.precision(), "recall": total.recall(),
        "max_depth_diff_m": total.max_depth_diff_m, "mean_depth_diff_m": total.mean_depth_diff_m(),
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    for r in &rows {
        println!(
            "{:<45} {:>5} frames  pairs {:>5}/{:<5} precision {:.4} recall {:.4} max |Δdepth| {:.3} mm",
            r["bout"].as_str().unwrap_or(""),
            r["frames"],
            r["pairs_rapier"],
            r["pairs_mujoco"],
            r["precision"].as_f64().unwrap_or(0.0),
            r["recall"].as_f64().unwrap_or(0.0),
            1000.0 * r["max_depth_diff_m"].as_f64().unwrap_or(0.0)
        );
    }
    println!(
        "all: {} frames, pairs deeper than {:.1} mm: Rapier {}, MuJoCo {}; precision {:.4}, recall {:.4}; depth difference max {:.3} mm, mean {:.4} mm",
        total.frames,
        1000.0 * args.min_depth,
        total.rapier_pairs,
        total.mujoco_pairs,
        total.precision(),
        total.recall(),
        1000.0 * total.max_depth_diff_m,
        1000.0 * total.mean_depth_diff_m()
    );
    Ok(())
}

type BoutSet = (String, Arc<BodyModel>, Arc<BodyModel>, Vec<[Pose; 2]>);

/// Capsules and Rapier's pair depths of a sample of frames, as JSON.
fn dump(path: &std::path::Path, sets: &[BoutSet], every: usize) -> Result<()> {
    let mut frames = Vec::new();
    for (name, m0, m1, poses) in sets {
        let mut world = ContactWorld::new(m0.clone(), m1.clone(), 0.0);
        world.set_skip_when_apart(false);
        for (t, [a, b]) in poses.iter().enumerate().step_by(every) {
            let pairs = pairs_of_contacts(world.contacts(a, b));
            let segs = world.segments();
            let seg_json = |f: usize| segs[f].iter().map(|s| [s.a.to_array(), s.b.to_array()]).collect::<Vec<_>>();
            frames.push(json!({"bout": name, "frame": t, "segments": [seg_json(0), seg_json(1)],
                "radii": [(0..m0.capsules.len()).map(|c| m0.radius(c)).collect::<Vec<_>>(), (0..m1.capsules.len()).map(|c| m1.radius(c)).collect::<Vec<_>>()],
                "rapier_pairs": pairs.iter().map(|p| json!([p.capsule_a, p.capsule_b, p.depth_m])).collect::<Vec<_>>()}));
        }
    }
    write_file_atomically(path, &serde_json::to_vec(&json!({"frames": frames}))?)?;
    Ok(())
}
