//! `ringside inspect FILE`: what a motion file holds.

use std::path::PathBuf;

use anyhow::Result;
use ringside_motion::formats::bvh::Scale;
use serde_json::json;

use crate::input::{open, BvhOptions, Format};

/// Arguments of `ringside inspect`.
#[derive(clap::Args)]
pub struct Args {
    /// A .bvh, bout .npz or DuoBox .npy file.
    pub file: PathBuf,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ringside inspect`: prints what the file holds.
pub fn run(args: Args) -> Result<()> {
    let o = open(&args.file, &args.bvh)?;
    let frames = o.bout.frames();
    let fps = o.bout.fps;
    let mapping: Vec<_> = o
        .mapping
        .as_ref()
        .map(|(_, pairs)| pairs.iter().map(|(t, s)| json!({"target": t, "source": s})).collect())
        .unwrap_or_default();
    // A bout file's arrays by their SHA-256 (float32 and int32 as ringside stores them: numpy's
    // `hashlib.sha256(a.tobytes())` of a file ringside wrote): two bouts with equal digests are the same bits.
    let digests = (o.format == Format::BoutNpz).then(|| o.bout.digests());
    let report = json!({
        "file": args.file.display().to_string(),
        "format": o.format.name(),
        "fps": fps,
        "frames": frames,
        "duration_s": frames as f64 / fps,
        "joints": ringside_motion::J,
        "source_joints": o.source_joints,
        "fighters": o.bout.fighters.len(),
        "fighter_names": o.bout.fighter_names,
        "unit": o.scale.and_then(|s| match s {
            Scale::Unit(u) => Some(format!("{u:?}").to_lowercase()),
            Scale::MetresPerUnit(_) => None,
        }),
        "metres_per_unit": o.scale.map(|s| s.metres()),
        "up": o.up.map(|u| format!("{u:?}").to_lowercase()),
        "joint_map": o.mapping.as_ref().map(|(n, _)| n.clone()),
        "mapping": mapping,
        "extra_arrays": o.bout.arrays.keys().chain(o.bout.int_arrays.keys()).collect::<Vec<_>>(),
        "sha256": digests,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!("{}", args.file.display());
    println!("  format     {}", o.format.name());
    println!("  frames     {frames} at {fps} fps ({:.2} s)", frames as f64 / fps);
    println!("  fighters   {} ({})", o.bout.fighters.len(), o.bout.fighter_names.join(", "));
    println!("  joints     {} on the policy skeleton, {} in the source", ringside_motion::J, o.source_joints);
    match o.scale {
        Some(Scale::Unit(u)) => println!("  unit       {u:?}"),
        Some(Scale::MetresPerUnit(m)) => println!("  scale      {m} m per file unit"),
        None => {}
    }
    if let Some(u) = o.up {
        println!("  up axis    {u:?}");
    }
    if let Some(d) = &digests {
        println!("  positions  sha256 {}", d["positions"]);
    }
    if let Some((name, pairs)) = &o.mapping {
        println!("  joint map  {name}");
        for (t, s) in pairs {
            let same = if t == s { "" } else { "  (renamed)" };
            println!("    {t:<14} <- {s}{same}");
        }
    }
    Ok(())
}
