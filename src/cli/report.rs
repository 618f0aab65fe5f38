//! `ringside report FILE`: motion-quality metrics at the model rate (spec §6) and the feature round trip.

use std::path::PathBuf;

use anyhow::Result;
use ringside_motion::features::agent_series;
use ringside_motion::metrics;
use ringside_motion::pose::Clip;
use ringside_motion::reconstruct::{replay_features, AgentState, ReconstructOptions};
use ringside_motion::resample::resample;
use ringside_motion::root::root_frames;
use ringside_motion::Skeleton;
use serde::Serialize;

use crate::input::{open, BvhOptions};

/// Arguments of `ringside report`.
#[derive(clap::Args)]
pub struct Args {
    /// A .bvh, bout .npz or DuoBox .npy file.
    pub file: PathBuf,
    /// The rate the metrics are computed at (the models' rate).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

#[derive(Serialize)]
struct Report {
    file: String,
    fps: f64,
    frames: usize,
    /// Mean jitter over frames and fighters, in 10 m/s³ (spec §6.2).
    jitter: f64,
    /// Mean toe slide over contact frames, cm per frame (spec §6.4).
    foot_slide_cm: f64,
    /// Fraction of frames whose headings are more than 45° from opposite (two fighters only; spec §6.3).
    root_orient: Option<f64>,
    /// Global poses -> Eq. 2 features -> reconstruction (§2.8), per fighter.
    feature_round_trip: Vec<RoundTrip>,
}

#[derive(Serialize)]
struct RoundTrip {
    /// Mean joint error over all frames and joints, metres.
    mean_error_m: f64,
    /// Largest per-frame mean joint error, metres.
    max_frame_error_m: f64,
    /// Per-frame mean joint error of the last frame, metres.
    last_frame_error_m: f64,
}

/// Reconstructs a clip from its own features and measures how far it drifts from the original.
fn round_trip(clip: &Clip) -> RoundTrip {
    let feats = agent_series(&clip.poses, clip.fps);
    let roots = root_frames(&clip.poses);
    let skeleton = Skeleton::measure(&clip.poses[0]);
    let first = AgentState { root: roots[0], pose: clip.poses[0] };
    let rec = replay_features(ReconstructOptions::default(), &skeleton, clip.fps, first, &feats);
    let per_frame: Vec<f64> = rec
        .iter()
        .zip(&clip.poses[1..])
        .map(|(r, g)| r.positions.iter().zip(&g.positions).map(|(a, b)| (*a - *b).length()).sum::<f64>() / 21.0)
        .collect();
    RoundTrip {
        mean_error_m: metrics::mean(&per_frame),
        max_frame_error_m: per_frame.iter().cloned().fold(0.0, f64::max),
        last_frame_error_m: per_frame.last().copied().unwrap_or(0.0),
    }
}

/// The motion-quality figures of a bout's fighters resampled to `fps` (spec §6), over the frames all of them
/// have.
pub struct Quality {
    /// Frames at `fps` that every fighter has.
    pub frames: usize,
    /// Mean jitter over frames and fighters, 10 m/s³.
    pub jitter: f64,
    /// Mean toe slide over contact frames, cm per frame.
    pub foot_slide_cm: f64,
    /// Two fighters only.
    pub root_orient: Option<f64>,
}

/// The fighters at `fps` and their [`Quality`]; `name` names the source in errors.
pub fn quality(fighters: &[Clip], fps: f64, name: &str) -> Result<(Vec<Clip>, Quality)> {
    let mut clips = Vec::with_capacity(fighters.len());
    for c in fighters {
        clips.push(if (c.fps - fps).abs() < 1e-9 { c.clone() } else { resample(c, fps, 0.0)? });
    }
    let frames = clips.iter().map(|c| c.len()).min().unwrap_or(0);
    anyhow::ensure!(frames >= 4, "{name}: {frames} frames at {fps} fps is too short for the metrics");
    let mut jitter = Vec::new();
    let mut slide = Vec::new();
    for c in &clips {
        let pos = c.positions();
        jitter.extend(metrics::jitter(&pos, fps));
        slide.extend(metrics::foot_slide(&pos));
    }
    let root_orient = match clips.as_slice() {
        [a, b] => Some(metrics::root_orient(&a.poses[..frames], &b.poses[..frames])?),
        _ => None,
    };
    let q = Quality { frames, jitter: metrics::mean(&jitter), foot_slide_cm: metrics::mean(&slide), root_orient };
    Ok((clips, q))
}

/// Runs `ringside report`: the metrics and the feature round trip of each fighter, printed.
pub fn run(args: Args) -> Result<()> {
    let opened = open(&args.file, &args.bvh)?;
    let (clips, q) = quality(&opened.bout.fighters, args.fps, &args.file.display().to_string())?;
    let report = Report {
        file: args.file.display().to_string(),
        fps: args.fps,
        frames: q.frames,
        jitter: q.jitter,
        foot_slide_cm: q.foot_slide_cm,
        root_orient: q.root_orient,
        feature_round_trip: clips.iter().map(round_trip).collect(),
    };
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!("{} at {} fps, {} frames", report.file, report.fps, report.frames);
    println!("  jitter            {:.3} (10 m/s^3)", report.jitter);
    println!("  foot sliding      {:.3} cm/frame", report.foot_slide_cm);
    if let Some(ro) = report.root_orient {
        println!("  root orient (RO)  {:.1} % of frames", 100.0 * ro);
    }
    for (k, r) in report.feature_round_trip.iter().enumerate() {
        println!(
            "  feature round trip, fighter {k}: mean {:.3} cm, worst frame {:.3} cm, last frame {:.3} cm",
            100.0 * r.mean_error_m,
            100.0 * r.max_frame_error_m,
            100.0 * r.last_frame_error_m
        );
    }
    Ok(())
}
