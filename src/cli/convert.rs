//! `ringside convert IN... OUT`: BVH <-> bout `.npz`, BVH -> BVH, optionally resampled.

use std::path::PathBuf;

use anyhow::{bail, Result};
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::{Unit, UpAxis};
use ringside_motion::formats::retarget::clip_to_bvh_as;
use ringside_motion::resample::resample;

use crate::input::{open, BvhOptions, Format, UpChoice};

/// Arguments of `ringside convert`.
#[derive(clap::Args)]
pub struct Args {
    /// One input (any format), or two single-fighter inputs to make a two-fighter bout; then the output.
    #[arg(required = true, num_args = 2..=3)]
    pub files: Vec<PathBuf>,
    /// Resample to this frame rate (e.g. 30, the models' rate).
    #[arg(long)]
    pub fps: Option<f64>,
    /// Phase offset of the resampling, in source frames.
    #[arg(long, default_value_t = 0.0)]
    pub phase: f64,
    /// Which fighter (0 or 1) to write when the output is a BVH and the input holds two.
    #[arg(long)]
    pub fighter: Option<usize>,
    /// Length unit of a BVH output: cm (the default), m, mm or in.
    #[arg(long, value_parser = crate::input::parse_unit)]
    pub out_unit: Option<Unit>,
    /// Up axis of a BVH output: y (the default) or z (Blender's convention).
    #[arg(long, value_parser = crate::input::parse_up)]
    pub out_up: Option<UpChoice>,
    /// How a BVH input is read.
    #[command(flatten)]
    pub bvh: BvhOptions,
}

/// Runs `ringside convert`: reads the input (or puts two side by side), resamples it with `--fps`, writes the
/// output.
pub fn run(args: Args) -> Result<()> {
    let (out, inputs) = args.files.split_last().expect("clap requires two paths at least");
    let out_format = Format::of(out)?;
    if out_format == Format::DuoBoxNpy {
        bail!("{}: writing DuoBox .npy is not supported (write a bout .npz)", out.display());
    }
    let mut bout = merge(inputs, &args.bvh)?;
    if let Some(fps) = args.fps {
        for clip in &mut bout.fighters {
            *clip = resample(clip, fps, args.phase)?;
        }
        bout.fps = fps;
        let n = bout.frames();
        for clip in &mut bout.fighters {
            clip.poses.truncate(n);
        }
        if !bout.arrays.is_empty() || !bout.int_arrays.is_empty() {
            eprintln!("ringside: note: per-frame annotations are dropped when resampling");
            bout.arrays.clear();
            bout.int_arrays.clear();
        }
    }
    match out_format {
        Format::BoutNpz => bout.write(out)?,
        Format::Bvh => {
            let k = match (bout.fighters.len(), args.fighter) {
                (1, None) => 0,
                (n, Some(k)) if k < n => k,
                (n, Some(k)) => bail!("--fighter {k}: the input has {n} fighter(s)"),
                (_, None) => bail!("the input holds two fighters: choose one for the BVH with --fighter 0|1"),
            };
            // The written convention: --out-unit/--out-up; with no BVH among the inputs, --unit/--scale and
            // --up have nothing else to describe and name it too. Defaults: cm, Y-up.
            let inputs_bvh = inputs.iter().any(|p| matches!(Format::of(p), Ok(Format::Bvh)));
            let (unit, scale, up) = if inputs_bvh { (None, None, None) } else { (args.bvh.unit, args.bvh.scale, args.bvh.up.axis()) };
            let metres = args.out_unit.or(unit).map(Unit::metres).or(scale).unwrap_or(Unit::Centimetre.metres());
            let up = args.out_up.and_then(UpChoice::axis).or(up).unwrap_or(UpAxis::Y);
            clip_to_bvh_as(&bout.fighters[k], metres, up).write(out)?;
        }
        Format::DuoBoxNpy => unreachable!("rejected above"),
    }
    eprintln!(
        "ringside: wrote {} ({} fighter(s), {} frames at {} fps)",
        out.display(),
        if out_format == Format::Bvh { 1 } else { bout.fighters.len() },
        bout.frames(),
        bout.fps
    );
    Ok(())
}

/// One input as it is, or two single-fighter inputs side by side (cut to the shorter, same frame rate).
fn merge(inputs: &[PathBuf], opts: &BvhOptions) -> Result<Bout> {
    let mut bouts = Vec::new();
    for p in inputs {
        bouts.push(open(p, opts)?.bout);
    }
    if bouts.len() == 1 {
        return Ok(bouts.pop().expect("one input"));
    }
    let (a, b) = (&bouts[0], &bouts[1]);
    if a.fighters.len() != 1 || b.fighters.len() != 1 {
        bail!("two inputs must hold one fighter each");
    }
    if (a.fps - b.fps).abs() > 1e-9 {
        bail!("{}: {} fps differs from {}: {} fps", inputs[0].display(), a.fps, inputs[1].display(), b.fps);
    }
    let n = a.frames().min(b.frames());
    let mut clips: Vec<_> = bouts.into_iter().map(|b| b.fighters.into_iter().next().expect("one fighter")).collect();
    for c in &mut clips {
        c.poses.truncate(n);
    }
    let mut bout = Bout::single(clips.remove(0));
    bout.fighters.push(clips.remove(0));
    bout.fighter_names = vec!["red".into(), "blue".into()];
    Ok(bout)
}
