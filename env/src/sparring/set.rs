//! A training set of bouts: N bouts written as `bout_XXXX.npz` with a `manifest.json` (styles, seeds,
//! statistics), generated one after the other on one thread.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use serde_json::json;

use super::generator::{bout_seed, generate, BoutOptions, ContactModel};
use super::labels::{Action, Stance};
use super::library::Library;
use super::stats::{capture_reference, Figures, Stats};
use super::FPS;

#[derive(Clone, Debug)]
pub struct SetOptions {
    pub bouts: usize,
    pub seconds: f64,
    pub seed: u64,
    pub out: PathBuf,
    pub stance: Option<Stance>,
    pub contacts: ContactModel,
}

/// What a set run measured.
#[derive(Clone, Debug)]
pub struct SetReport {
    pub figures: Figures,
    /// Foot sliding (cm/frame) and jitter of the real capture at 30 fps.
    pub capture: (f64, f64),
    /// Wall seconds spent generating (not writing) and writing.
    pub generate_s: f64,
    pub write_s: f64,
    pub generated_s: f64,
    pub files: Vec<PathBuf>,
    pub manifest: PathBuf,
}

impl SetReport {
    /// Generated seconds of bout per wall second of generation.
    pub fn speed_x(&self) -> f64 {
        self.generated_s / self.generate_s
    }
}

/// Writes `value` as pretty JSON atomically (temporary name, then rename).
fn write_json(path: &Path, value: &serde_json::Value) -> Result<()> {
    let tmp = path.with_extension("json.tmp");
    std::fs::write(&tmp, serde_json::to_string_pretty(value)? + "\n")
        .with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

/// Generates and writes the set; `progress` is called after each bout with the number done.
pub fn generate_set(
    lib: &Library,
    opts: &SetOptions,
    mut progress: impl FnMut(usize),
) -> Result<SetReport> {
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("cannot create {}", opts.out.display()))?;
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
            },
        );
        generate_s += t0.elapsed().as_secs_f64();
        let name = format!("bout_{i:04}.npz");
        let path = opts.out.join(&name);
        let t1 = Instant::now();
        bout.to_bout(json!({ "set_seed": opts.seed, "index": i }))
            .write(&path)?;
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
        files.push(path);
        progress(i + 1);
    }
    let capture = capture_reference(&lib.capture_30fps);
    let figures = stats.figures();
    let generated_s = opts.bouts as f64 * (opts.seconds * FPS).round() / FPS;
    let manifest = opts.out.join("manifest.json");
    write_json(
        &manifest,
        &json!({
            "generator": "ringside-env sparring",
            "version": env!("CARGO_PKG_VERSION"),
            "seed": opts.seed,
            "bouts": opts.bouts,
            "seconds": opts.seconds,
            "fps": FPS,
            "fighters": super::generator::FIGHTER_NAMES,
            "contacts": opts.contacts.name(),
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
