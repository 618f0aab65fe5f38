//! Opening any motion file the CLI accepts (BVH, bout `.npz`, DuoBox `.npy`) as a bout.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::duobox::{read_duobox, DUOBOX_FPS};
use ringside_motion::formats::retarget::{bvh_to_clip, mapping_report, JointMap};

/// How a BVH is read onto the policy skeleton.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BvhOptions {
    /// Joint map file for a BVH hierarchy that no built-in map fits (lines `Target = Source`).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Length unit of the BVH: cm, m, mm or in (default: guessed from the skeleton's size).
    #[arg(long, value_parser = parse_unit)]
    pub unit: Option<Unit>,
    /// Up axis of the BVH: y or z.
    #[arg(long, default_value = "y", value_parser = parse_up)]
    pub up: UpAxis,
}

fn parse_unit(s: &str) -> Result<Unit, String> {
    match s {
        "cm" => Ok(Unit::Centimetre),
        "m" => Ok(Unit::Metre),
        "mm" => Ok(Unit::Millimetre),
        "in" | "inch" => Ok(Unit::Inch),
        _ => Err(format!("unknown unit `{s}` (cm, m, mm, in)")),
    }
}

fn parse_up(s: &str) -> Result<UpAxis, String> {
    match s {
        "y" | "Y" => Ok(UpAxis::Y),
        "z" | "Z" => Ok(UpAxis::Z),
        _ => Err(format!("unknown up axis `{s}` (y or z)")),
    }
}

/// The file formats the CLI reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Bvh,
    BoutNpz,
    DuoBoxNpy,
}

impl Format {
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("bvh") => Ok(Format::Bvh),
            Some("npz") => Ok(Format::BoutNpz),
            Some("npy") => Ok(Format::DuoBoxNpy),
            _ => bail!("{}: unknown format (expected .bvh, .npz or .npy)", path.display()),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Format::Bvh => "bvh",
            Format::BoutNpz => "bout-npz",
            Format::DuoBoxNpy => "duobox-npy",
        }
    }
}

/// A file opened as a bout, with what `inspect` reports about its source.
pub struct Opened {
    pub format: Format,
    pub bout: Bout,
    /// Joints of the source hierarchy (21 for files already on the policy skeleton).
    pub source_joints: usize,
    /// Name of the joint map used, and target <- source pairs (BVH only).
    pub mapping: Option<(String, Vec<(String, String)>)>,
    pub unit: Option<Unit>,
}

pub fn open(path: &Path, opts: &BvhOptions) -> Result<Opened> {
    let format = Format::of(path)?;
    match format {
        Format::Bvh => {
            let bvh = Bvh::read(path)?;
            let map = match &opts.map {
                Some(m) => JointMap::read(m)?,
                None => JointMap::detect(&bvh).with_context(|| {
                    format!("{}: no built-in joint map fits this hierarchy; pass --map FILE", path.display())
                })?,
            };
            let unit = opts.unit.unwrap_or_else(|| Unit::guess(&bvh));
            let clip = bvh_to_clip(&bvh, &map, unit, opts.up).with_context(|| format!("{}", path.display()))?;
            let mapping = mapping_report(&bvh, &map);
            Ok(Opened {
                format,
                source_joints: bvh.joints.len(),
                mapping: Some((map.name.clone(), mapping)),
                unit: Some(unit),
                bout: Bout::single(clip),
            })
        }
        Format::BoutNpz => Ok(Opened { format, bout: Bout::read(path)?, source_joints: 21, mapping: None, unit: None }),
        Format::DuoBoxNpy => {
            let file = read_duobox(path, DUOBOX_FPS)?;
            Ok(Opened { format, bout: file.into_bout()?, source_joints: 21, mapping: None, unit: None })
        }
    }
}

/// A bundled asset, `relative` to the assets folder that [`ringside_motion::assets`] finds
/// (`RINGSIDE_ASSETS`, the Python package's data, the checkout this binary was built from).
pub fn asset(relative: &str) -> Result<PathBuf> {
    ringside_motion::assets::path(relative).map_err(anyhow::Error::msg)
}
