//! Generation metrics of a trained model on the held-out parts of bouts:
//! `cargo run -p ringside-policy --release --example evaluate -- MODEL_DIR DATA [K] [LONG_FRAMES]`; for a
//! sparse-control model, `... -- SPARSE_DIR DATA --opponent REACTIVE_DIR` (the §6.6 head and hands errors).
use std::path::PathBuf;

use ringside_policy::data::Dataset;
use ringside_policy::eval::{evaluate, evaluate_sparse};
use ringside_policy::Policy;

fn main() {
    let mut a: Vec<String> = std::env::args().collect();
    let opponent = a.iter().position(|s| s == "--opponent").map(|i| {
        let dir = a.get(i + 1).cloned().expect("--opponent needs a directory");
        a.drain(i..i + 2);
        dir
    });
    let model = PathBuf::from(&a[1]);
    let data = PathBuf::from(&a[2]);
    let k: usize = a.get(3).map_or(10, |s| s.parse().unwrap());
    let long: usize = a.get(4).map_or(1800, |s| s.parse().unwrap());
    // Intra-op threads (default 2); 1 leaves a core to a training run beside it.
    let threads = std::env::var("RINGSIDE_THREADS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    ringside_policy::set_threads(threads);
    let p = Policy::load(&model, tch::Device::Cpu).unwrap_or_else(|e| panic!("{e}"));
    let ds = Dataset::load(&data, p.cfg.train.fps).unwrap();
    let t = std::time::Instant::now();
    if p.cfg.stage2.ctrl_dim.is_some() {
        let dir = opponent.expect("a sparse-control model needs --opponent REACTIVE_DIR");
        let r = Policy::load(&PathBuf::from(dir), tch::Device::Cpu).unwrap_or_else(|e| panic!("{e}"));
        let rep = evaluate_sparse(&p, &r, &ds.test_poses).unwrap();
        println!("{}", serde_json::to_string_pretty(&rep).unwrap());
        eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
        return;
    }
    let r = evaluate(&p, &ds.test_poses, k, long).unwrap();
    println!("{}", serde_json::to_string_pretty(&r).unwrap());
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
}
