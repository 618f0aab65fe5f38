//! Generation metrics of a trained model on the held-out parts of bouts:
//! `cargo run -p ringside-policy --release --example evaluate -- MODEL_DIR DATA [K] [LONG_FRAMES]`; for a
//! sparse-control model, `... -- SPARSE_DIR DATA --opponent REACTIVE_DIR` (the §6.6 head and hands errors).
//! `RINGSIDE_THREADS` sets libtorch's intra-op threads (default 2; 1 leaves a core to a training run).
use std::path::PathBuf;
use std::process::ExitCode;

use ringside_policy::data::Dataset;
use ringside_policy::eval::{evaluate, evaluate_sparse};
use ringside_policy::Policy;

const USAGE: &str = "usage: evaluate MODEL_DIR DATA [K] [LONG_FRAMES] [--opponent REACTIVE_DIR]";

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("evaluate: {e}");
            ExitCode::from(2)
        }
    }
}

/// A positional count: absent gives `default`; present, it must be a whole number of at least `min`.
fn count(arg: Option<&String>, name: &str, default: usize, min: usize) -> Result<usize, String> {
    let Some(s) = arg else { return Ok(default) };
    match s.parse::<usize>() {
        Ok(n) if n >= min => Ok(n),
        _ => Err(format!("{name} must be a whole number of at least {min}, got {s:?}\n{USAGE}")),
    }
}

fn run() -> Result<(), String> {
    let mut a: Vec<String> = std::env::args().skip(1).collect();
    let opponent = match a.iter().position(|s| s == "--opponent") {
        Some(i) => {
            let dir = a.get(i + 1).cloned().ok_or_else(|| format!("--opponent needs a directory\n{USAGE}"))?;
            a.drain(i..i + 2);
            Some(PathBuf::from(dir))
        }
        None => None,
    };
    if a.len() < 2 || a.len() > 4 {
        return Err(format!("expected 2 to 4 arguments, got {}\n{USAGE}", a.len()));
    }
    let (model, data) = (PathBuf::from(&a[0]), PathBuf::from(&a[1]));
    let k = count(a.get(2), "K (samples per item, for APD)", 10, 1)?;
    let long = count(a.get(3), "LONG_FRAMES (frames of the long-term run)", 1800, 4)?;
    let threads = match std::env::var("RINGSIDE_THREADS") {
        Ok(v) => v.parse::<usize>().ok().filter(|&n| n >= 1).ok_or_else(|| format!("RINGSIDE_THREADS must be a whole number of at least 1, got {v:?}"))?,
        Err(_) => 2,
    };
    ringside_policy::set_threads(threads);
    let p = Policy::load(&model, tch::Device::Cpu).map_err(|e| format!("model: {e}"))?;
    let ds = Dataset::load(&data, p.cfg.train.fps).map_err(|e| format!("data: {e}"))?;
    let t = std::time::Instant::now();
    let json = if p.cfg.stage2.ctrl_dim.is_some() {
        let dir = opponent.ok_or_else(|| format!("{} is a sparse-control model: it needs --opponent REACTIVE_DIR", model.display()))?;
        let r = Policy::load(&dir, tch::Device::Cpu).map_err(|e| format!("opponent model: {e}"))?;
        let rep = evaluate_sparse(&p, &r, &ds.test_poses).map_err(|e| e.to_string())?;
        serde_json::to_string_pretty(&rep)
    } else {
        let rep = evaluate(&p, &ds.test_poses, k, long).map_err(|e| e.to_string())?;
        serde_json::to_string_pretty(&rep)
    }
    .map_err(|e| e.to_string())?;
    println!("{json}");
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}
