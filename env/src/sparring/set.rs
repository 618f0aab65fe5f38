//! A training set of bouts: N bouts written as `bout_XXXX.npz` with a `manifest.json` (styles, seeds,
//! statistics), generated one after the other on one thread.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Result;
use serde_json::json;

use super::generator::{bout_seed, generate, BoutOptions, ContactModel};
use super::labels::{Action, Stance};
use super::library::Library;
use super::stats::{capture_reference, Figures, Stats};
use super::FPS;
use ringside_motion::formats::atomic_write::{write_file_atomically, StagedDir};

/// What a sparring set is: how many bouts, how long, the seed, where it goes and how punches land.
#[derive(Clone, Debug)]
pub struct SetOptions {
    /// Number of bouts.
    pub bouts: usize,
    /// Length of each bout, seconds.
    pub seconds: f64,
    /// Seed of the first bout; each bout's seed follows from it.
    pub seed: u64,
    /// The output directory.
    pub out: PathBuf,
    /// Stance of every bout; `None` draws one per bout.
    pub stance: Option<Stance>,
    /// How punches are decided to land.
    pub contacts: ContactModel,
    /// See [`BoutOptions::start_offset_m`].
    pub start_offset_m: f64,
}

/// What a set run measured.
#[derive(Clone, Debug)]
pub struct SetReport {
    /// The figures of the whole set.
    pub figures: Figures,
    /// Foot sliding (cm/frame) and jitter of the real capture at 30 fps.
    pub capture: (f64, f64),
    /// Wall seconds spent generating (not writing) and writing.
    pub generate_s: f64,
    /// Wall seconds spent writing.
    pub write_s: f64,
    /// Seconds of motion generated.
    pub generated_s: f64,
    /// The bout files written.
    pub files: Vec<PathBuf>,
    /// The manifest written beside them.
    pub manifest: PathBuf,
}

impl SetReport {
    /// Generated seconds of bout per wall second of generation.
    pub fn speed_x(&self) -> f64 {
        self.generated_s / self.generate_s
    }
}

/// Writes `value` as pretty JSON, whole or not at all.
fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)? + "\n";
    write_file_atomically(path, text.as_bytes())?;
    Ok(())
}

/// Whether `dir` holds a set this module wrote (its manifest names the generator), which a new set may
/// replace as a whole.
fn is_sparring_set(dir: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) else { return false };
    serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|m| m["generator"] == GENERATOR)
}

const MANIFEST: &str = "manifest.json";
const GENERATOR: &str = "ringside-env sparring";

/// Generates and writes the set; `progress` is called after each bout with the number done.
///
/// The folder is written as one ([`StagedDir`]): until the last bout and the manifest are written, `opts.out`
/// keeps what it held, and then it holds exactly the new set. An existing folder is replaced only when it
/// is empty or holds an earlier set (its `manifest.json`); any other folder is refused.
pub fn generate_set(
    lib: &Library,
    opts: &SetOptions,
    mut progress: impl FnMut(usize),
) -> Result<SetReport> {
    let staged = StagedDir::begin(&opts.out, is_sparring_set)?;
    let mut stats = Stats::new();
    let mut entries = Vec::new();
    let mut files = Vec::new();
    let (mut generate_s, mut write_s) = (0.0, 0.0);
    for i in 0..opts.bouts {
        let seed = bout_seed(opts.seed, i as u64);
        let t0 = Instant::now();
        let bout = generate(
            lib,
            &BoutOptions {
                seconds: opts.seconds,
                seed,
                stance: opts.stance,
                contacts: opts.contacts,
                start_offset_m: opts.start_offset_m,
            },
        );
        generate_s += t0.elapsed().as_secs_f64();
        let name = format!("bout_{i:04}.npz");
        let t1 = Instant::now();
        bout.to_bout(json!({ "set_seed": opts.seed, "index": i }))
            .write(staged.path().join(&name))?;
        write_s += t1.elapsed().as_secs_f64();
        let mut one = Stats::new();
        one.add(&bout);
        stats.add(&bout);
        entries.push(json!({
            "file": name,
            "seed": seed,
            "stance": bout.stance.name(),
            "styles": { "red": bout.styles[0], "blue": bout.styles[1] },
            "frames": bout.frames(),
            "statistics": one.figures(),
        }));
        files.push(opts.out.join(&name));
        progress(i + 1);
    }
    let capture = capture_reference(&lib.capture_30fps);
    let figures = stats.figures();
    let generated_s = opts.bouts as f64 * (opts.seconds * FPS).round() / FPS;
    write_json(
        &staged.path().join(MANIFEST),
        &json!({
            "generator": GENERATOR,
            "version": env!("CARGO_PKG_VERSION"),
            "seed": opts.seed,
            "bouts": opts.bouts,
            "seconds": opts.seconds,
            "fps": FPS,
            "fighters": super::generator::FIGHTER_NAMES,
            "contacts": opts.contacts.name(),
            "start_offset_m": opts.start_offset_m,
            "action_label_names": Action::names(),
            "statistics": figures,
            "capture_reference": { "fs_cm_per_frame": capture.0, "jitter": capture.1, "fps": FPS },
            "timing": {
                "generate_s": generate_s,
                "write_s": write_s,
                "x_real_time": generated_s / generate_s,
                "note": "wall clock, one thread; the only field that differs between runs with the same seed"
            },
            "bout_files": entries,
        }),
    )?;
    staged.commit()?;
    let manifest = opts.out.join(MANIFEST);
    Ok(SetReport {
        figures,
        capture,
        generate_s,
        write_s,
        generated_s,
        files,
        manifest,
    })
}
