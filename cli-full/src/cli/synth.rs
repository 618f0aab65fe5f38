//! `ringside synth`: the synthetic sparring set — N bouts of two scripted boxers built on the bundled real
//! capture, at 30 fps, as bout `.npz` files with per-frame action labels, and a `manifest.json` with the
//! styles, seeds and statistics. The default training set of the reaction policy.

use std::path::PathBuf;

use anyhow::{bail, Result};
use ringside_env::sparring::generator::ContactModel;
use ringside_env::sparring::labels::Stance;
use ringside_env::sparring::library::{labels_path, Library};
use ringside_env::sparring::set::{generate_set, SetOptions};
use ringside_env::sparring::stats::table;
use ringside_env::sparring::RING_HALF_M;

use ringside_cli::progress::bar;

#[derive(clap::Args)]
pub struct Args {
    /// Number of bouts.
    #[arg(long, default_value_t = 20)]
    pub bouts: usize,
    /// Length of each bout, seconds.
    #[arg(long, default_value_t = 60.0)]
    pub seconds: f64,
    /// Seed of the set; bout i gets its own seed derived from it (listed in the manifest).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output folder: bout_0000.npz ... and manifest.json.
    #[arg(long, default_value = "out/sparring")]
    pub out: PathBuf,
    /// Print the table of the acceptance figures (RO, FS, jitter, ring, distance, reactions, hits, speed).
    #[arg(long)]
    pub stats: bool,
    /// Print the figures as JSON instead.
    #[arg(long)]
    pub json: bool,
    /// Hit detection: physics (the physics crate's capsules and hit detector) or geometric.
    #[arg(long, default_value = "physics", value_parser = ["physics", "geometric"])]
    pub contacts: String,
    /// Stance of both fighters: random (per bout), orthodox or southpaw.
    #[arg(long, default_value = "random", value_parser = ["random", "orthodox", "southpaw"])]
    pub stance: String,
    /// The capture the motion library is cut from; its labels are `<capture>.labels.json` beside it.
    /// Default: the bundled capture (`mocap/Boxing_Toes.bvh` in the assets folder).
    #[arg(long)]
    pub capture: Option<PathBuf>,
    /// Half side, metres, of the square the start's midpoint is drawn from (0: every bout starts at the
    /// centre). Off-centre starts show the fighters near the ropes and turning back to the centre.
    #[arg(long, default_value_t = 0.0)]
    pub start_offset: f64,
}

pub fn run(a: Args) -> Result<()> {
    if a.bouts == 0 {
        bail!("--bouts must be at least 1");
    }
    if !(a.seconds.is_finite() && a.seconds > 0.0 && a.seconds <= 3600.0) {
        bail!("--seconds must be in (0, 3600], got {}", a.seconds);
    }
    if !(a.start_offset.is_finite() && (0.0..=RING_HALF_M - 1.0).contains(&a.start_offset)) {
        bail!("--start-offset must be in [0, {}] metres, got {}", RING_HALF_M - 1.0, a.start_offset);
    }
    let capture = match a.capture {
        Some(p) => p,
        None => ringside_cli::input::asset(ringside_motion::assets::CAPTURE)?,
    };
    let lib = Library::load(&capture, &labels_path(&capture))?;
    let stance = match a.stance.as_str() {
        "orthodox" => Some(Stance::Orthodox),
        "southpaw" => Some(Stance::Southpaw),
        _ => None,
    };
    let contacts = if a.contacts == "geometric" {
        ContactModel::Geometric
    } else {
        ContactModel::Physics
    };
    let opts = SetOptions {
        bouts: a.bouts,
        seconds: a.seconds,
        seed: a.seed,
        out: a.out.clone(),
        stance,
        contacts,
        start_offset_m: a.start_offset,
    };
    let pb = bar(a.bouts as u64, "synth");
    let report = generate_set(&lib, &opts, |done| pb.set_position(done as u64))?;
    pb.finish_and_clear();
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "statistics": report.figures,
                "capture_reference": { "fs_cm_per_frame": report.capture.0, "jitter": report.capture.1 },
                "x_real_time": report.speed_x(),
                "manifest": report.manifest,
            }))?
        );
        return Ok(());
    }
    println!(
        "wrote {} bouts of {} s to {} ({} contacts), manifest {}",
        a.bouts,
        a.seconds,
        a.out.display(),
        contacts.name(),
        report.manifest.display()
    );
    println!(
        "generation {:.2} s for {:.0} s of bouts ({:.0}x real time, one thread), writing {:.2} s",
        report.generate_s,
        report.generated_s,
        report.speed_x(),
        report.write_s
    );
    if a.stats {
        print!(
            "{}",
            table(&report.figures, report.capture, Some(report.speed_x()))
        );
    }
    Ok(())
}
