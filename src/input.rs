//! Opening any motion file the CLI accepts (BVH, bout `.npz`, DuoBox `.npy`) as a bout.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::{Bvh, Scale, Unit, UpAxis};
use ringside_motion::formats::duobox::{read_duobox, DUOBOX_FPS};
use ringside_motion::formats::retarget::{bvh_to_clip_scaled, detect_up, mapping_report, JointMap};

/// How a BVH is read onto the policy skeleton.
#[derive(clap::Args, Clone, Debug, Default)]
pub struct BvhOptions {
    /// Joint map file for a BVH hierarchy that no built-in map fits (lines `Target = Source`).
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// Length unit of the BVH: cm, m, mm or in (default: guessed from the skeleton's size).
    #[arg(long, value_parser = parse_unit, conflicts_with = "scale")]
    pub unit: Option<Unit>,
    /// Metres per BVH unit, for a file in no standard unit (e.g. 0.056444 for the CMU database's common
    /// BVH conversion).
    #[arg(long, value_parser = parse_scale)]
    pub scale: Option<f64>,
    /// Up axis of the BVH: y, z or auto (the axis its skeleton stands along on frame 0).
    #[arg(long, default_value = "auto", value_parser = parse_up)]
    pub up: UpChoice,
}

/// `--up`: a given axis, or the one the skeleton stands along.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum UpChoice {
    /// The axis the skeleton stands along on frame 0 (`--up auto`).
    #[default]
    Auto,
    /// The axis given (`--up y` or `--up z`).
    Given(UpAxis),
}

impl UpChoice {
    /// The given axis, or `None` for the one to detect.
    pub fn axis(self) -> Option<UpAxis> {
        match self {
            UpChoice::Auto => None,
            UpChoice::Given(u) => Some(u),
        }
    }
}

fn parse_scale(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 && v <= 1000.0 => Ok(v),
        _ => Err(format!("--scale {s}: expected metres per file unit, a number in (0, 1000]")),
    }
}

/// Parses `--unit`: `cm`, `m`, `mm`, or `in` (also `inch`).
pub fn parse_unit(s: &str) -> Result<Unit, String> {
    match s {
        "cm" => Ok(Unit::Centimetre),
        "m" => Ok(Unit::Metre),
        "mm" => Ok(Unit::Millimetre),
        "in" | "inch" => Ok(Unit::Inch),
        _ => Err(format!("unknown unit `{s}` (cm, m, mm, in)")),
    }
}

/// Parses `--up`: `y`, `z` (either case) or `auto`.
pub fn parse_up(s: &str) -> Result<UpChoice, String> {
    match s {
        "y" | "Y" => Ok(UpChoice::Given(UpAxis::Y)),
        "z" | "Z" => Ok(UpChoice::Given(UpAxis::Z)),
        "auto" => Ok(UpChoice::Auto),
        _ => Err(format!("unknown up axis `{s}` (y, z or auto)")),
    }
}

/// The file formats the CLI reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A BVH motion capture file (`.bvh`), retargeted onto the policy skeleton.
    Bvh,
    /// A bout file (`.npz`): one or two fighters' poses on the policy skeleton, with annotations.
    BoutNpz,
    /// A DuoBox raw capture (`.npy`): two subjects, read at [`DUOBOX_FPS`].
    DuoBoxNpy,
}

impl Format {
    /// The format named by the file's extension (`.bvh`, `.npz`, `.npy`, any case).
    pub fn of(path: &Path) -> Result<Format> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("bvh") => Ok(Format::Bvh),
            Some("npz") => Ok(Format::BoutNpz),
            Some("npy") => Ok(Format::DuoBoxNpy),
            _ => bail!("{}: unknown format (expected .bvh, .npz or .npy)", path.display()),
        }
    }

    /// The format's name as reports print it (`bvh`, `bout-npz`, `duobox-npy`).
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
    /// The format the file was read as.
    pub format: Format,
    /// The motion: one or two fighters on the policy skeleton (21 joints, metres, Y-up).
    pub bout: Bout,
    /// Joints of the source hierarchy (21 for files already on the policy skeleton).
    pub source_joints: usize,
    /// Name of the joint map used, and target <- source pairs (BVH only).
    pub mapping: Option<(String, Vec<(String, String)>)>,
    /// How lengths became metres, and the up axis read (BVH only).
    pub scale: Option<Scale>,
    /// The up axis the BVH was read with, given or detected (BVH only).
    pub up: Option<UpAxis>,
}

/// Opens a motion file of any format [`Format::of`] knows as a bout; a BVH is read with `opts`, and
/// notes and warnings on how it was read (unit, up axis, frame count) go to stderr.
pub fn open(path: &Path, opts: &BvhOptions) -> Result<Opened> {
    let format = Format::of(path)?;
    match format {
        Format::Bvh => {
            let bvh = Bvh::read(path)?;
            if bvh.undeclared_frame_lines > 1 {
                eprintln!(
                    "ringside: warning: {}: `Frames:` declares {} frames but {} frame lines follow; read the {} declared (correct the count to read them all)",
                    path.display(),
                    bvh.frames.len(),
                    bvh.frames.len() + bvh.undeclared_frame_lines,
                    bvh.frames.len()
                );
            }
            let map = match &opts.map {
                Some(m) => JointMap::read(m)?,
                None => JointMap::detect(&bvh).with_context(|| {
                    format!("{}: no built-in joint map fits this hierarchy; pass --map FILE", path.display())
                })?,
            };
            let name = path.display();
            let detected = detect_up(&bvh, &map)?;
            let up = match (opts.up.axis(), detected) {
                (Some(u), Some(d)) if u != d => {
                    eprintln!("ringside: warning: {name}: read {u:?}-up, the skeleton lies down; it stands along +{d:?} (pass --up {})", format!("{d:?}").to_lowercase());
                    u
                }
                (Some(u), _) => u,
                (None, Some(d)) => d,
                (None, None) => {
                    eprintln!("ringside: warning: {name}: the skeleton stands along neither +Y nor +Z on frame 0; read Y-up (pass --up to choose)");
                    UpAxis::Y
                }
            };
            let scale = match (opts.scale, opts.unit) {
                (Some(m), _) => Scale::MetresPerUnit(m),
                (None, Some(u)) => Scale::Unit(u),
                (None, None) => {
                    let guess = Scale::guess(&bvh).unwrap_or(Scale::Unit(Unit::Centimetre));
                    if let Some((m, whose)) = Scale::of_known_skeleton(&bvh) {
                        eprintln!("ringside: note: {name}: {whose}, read at its documented {m:.6} m per unit (pass --unit or --scale to override)");
                    } else if let Scale::MetresPerUnit(m) = guess {
                        eprintln!(
                            "ringside: note: {name}: no standard unit gives the skeleton an adult height ({:.1} file units tall); \
                             read at {m:.6} m per unit, which makes it 1.7 m (pass --unit or --scale)",
                            bvh.rest_extent()
                        );
                    }
                    guess
                }
            };
            let clip = bvh_to_clip_scaled(&bvh, &map, scale.metres(), up).with_context(|| format!("{name}"))?;
            let mapping = mapping_report(&bvh, &map);
            Ok(Opened {
                format,
                source_joints: bvh.joints.len(),
                mapping: Some((map.name.clone(), mapping)),
                scale: Some(scale),
                up: Some(up),
                bout: Bout::single(clip),
            })
        }
        Format::BoutNpz => Ok(Opened { format, bout: Bout::read(path)?, source_joints: 21, mapping: None, scale: None, up: None }),
        Format::DuoBoxNpy => {
            let file = read_duobox(path, DUOBOX_FPS)?;
            Ok(Opened { format, bout: file.into_bout()?, source_joints: 21, mapping: None, scale: None, up: None })
        }
    }
}

/// A bundled asset, `relative` to the assets folder that [`ringside_motion::assets`] finds
/// (`RINGSIDE_ASSETS`, the Python package's data, the checkout this binary was built from).
pub fn asset(relative: &str) -> Result<PathBuf> {
    ringside_motion::assets::path(relative).map_err(anyhow::Error::msg)
}
