//! Punch outcomes of a few bouts: `cargo run --release -p ringside-env --example punches -- [BOUTS]`.
//! For each outcome (and the defender's action at the time), the count and the median closest approach of
//! the fist to the head sphere.
use std::collections::BTreeMap;
use std::path::PathBuf;

use ringside_env::sparring::generator::{bout_seed, generate, BoutOptions};
use ringside_env::sparring::labels::Action;
use ringside_env::sparring::library::{labels_path, Library};

fn main() -> anyhow::Result<()> {
    let bouts: u64 = std::env::args().nth(1).map_or(Ok(5), |s| s.parse())?;
    let bvh = PathBuf::from("assets/mocap/Boxing_Toes.bvh");
    let lib = Library::load(&bvh, &labels_path(&bvh))?;
    let mut table: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    for i in 0..bouts {
        let b = generate(&lib, &BoutOptions::new(60.0, bout_seed(0, i)));
        for p in &b.punches {
            let def = Action::from_id(b.labels[1 - p.attacker][p.frame])
                .unwrap()
                .name()
                .to_string();
            let def = if Action::from_name(&def).unwrap().is_defence() {
                "defending".to_string()
            } else {
                def
            };
            table
                .entry((format!("{:?}", p.outcome), def))
                .or_default()
                .push(p.closest_head_m);
        }
    }
    for ((o, d), mut v) in table {
        v.sort_by(f64::total_cmp);
        println!(
            "{o:<16} defender {d:<14} n {:>4}  median closest {:.3} m",
            v.len(),
            v[v.len() / 2]
        );
    }
    Ok(())
}
