//! `cargo run --release -p ringside-env --example synth -- BOUTS SECONDS SEED OUT [physics|geometric]`: the same set generation
//! as `ringside synth`, without the CLI.
use std::path::PathBuf;

use ringside_env::sparring::generator::ContactModel;
use ringside_env::sparring::library::{labels_path, Library};
use ringside_env::sparring::set::{generate_set, SetOptions};
use ringside_env::sparring::stats::table;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let bouts = a.get(1).map_or(Ok(2), |s| s.parse())?;
    let seconds = a.get(2).map_or(Ok(60.0), |s| s.parse())?;
    let seed = a.get(3).map_or(Ok(0), |s| s.parse())?;
    let out = PathBuf::from(a.get(4).map_or("out/sparring", |s| s.as_str()));
    let contacts = match a.get(5).map(|s| s.as_str()) {
        Some("geometric") => ContactModel::Geometric,
        _ => ContactModel::Physics,
    };
    let bvh = PathBuf::from("assets/mocap/Boxing_Toes.bvh");
    let lib = Library::load(&bvh, &labels_path(&bvh))?;
    let report = generate_set(
        &lib,
        &SetOptions {
            bouts,
            seconds,
            seed,
            out,
            stance: None,
            contacts,
        },
        |_| {},
    )?;
    print!(
        "{}",
        table(&report.figures, report.capture, Some(report.speed_x()))
    );
    Ok(())
}
