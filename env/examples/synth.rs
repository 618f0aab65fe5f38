//! `cargo run --release -p ringside-env --example synth -- BOUTS SECONDS SEED OUT`: the same set generation
//! as `ringside synth`, without the CLI.
use std::path::PathBuf;

use ringside_env::sparring::library::{labels_path, Library};
use ringside_env::sparring::set::{generate_set, SetOptions};
use ringside_env::sparring::stats::table;

fn main() -> anyhow::Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let bouts = a.get(1).map_or(Ok(2), |s| s.parse())?;
    let seconds = a.get(2).map_or(Ok(60.0), |s| s.parse())?;
    let seed = a.get(3).map_or(Ok(0), |s| s.parse())?;
    let out = PathBuf::from(a.get(4).map_or("out/sparring", |s| s.as_str()));
    let bvh = PathBuf::from("assets/mocap/Boxing_Toes.bvh");
    let lib = Library::load(&bvh, &labels_path(&bvh))?;
    for c in &lib.clips {
        if c.apex.is_some() && c.stance == lib.stances[0] {
            eprintln!("{:?} {:?} apex angle {:.0} r {:.2} y {:.2} reach {:.2} dist {:.2} len {}", c.action, c.source, c.apex_wrist.x.atan2(c.apex_wrist.z).to_degrees(), (c.apex_wrist.x.powi(2) + c.apex_wrist.z.powi(2)).sqrt(), c.apex_wrist.y, c.reach, ringside_env::sparring::Boxer::punch_distance(&lib, lib.clips.iter().position(|x| std::ptr::eq(x, c)).unwrap()), c.len());
        }
    }
    eprintln!("bearing {:?}", lib.opponent_bearing.map(f64::to_degrees));
    let report = generate_set(&lib, &SetOptions { bouts, seconds, seed, out, stance: None }, |_| {})?;
    print!("{}", table(&report.figures, report.capture, Some(report.speed_x())));
    Ok(())
}
