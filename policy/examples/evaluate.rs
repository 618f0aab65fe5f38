//! Generation metrics of a trained model on the held-out parts of bouts:
//! `cargo run -p ringside-policy --release --example evaluate -- MODEL_DIR DATA [K] [LONG_FRAMES]`.
use std::path::PathBuf;

use ringside_policy::data::Dataset;
use ringside_policy::eval::evaluate;
use ringside_policy::Policy;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let model = PathBuf::from(&a[1]);
    let data = PathBuf::from(&a[2]);
    let k: usize = a.get(3).map_or(10, |s| s.parse().unwrap());
    let long: usize = a.get(4).map_or(1800, |s| s.parse().unwrap());
    ringside_policy::set_threads(2);
    let p = Policy::load(&model, tch::Device::Cpu).unwrap_or_else(|e| panic!("{e}"));
    let ds = Dataset::load(&data, p.cfg.train.fps).unwrap();
    let t = std::time::Instant::now();
    let r = evaluate(&p, &ds.test_poses, k, long).unwrap();
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
}
