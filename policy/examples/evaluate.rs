//! Generation metrics of a trained model on the held-out parts of bouts:
//! `cargo run -p ringside-policy --release --example evaluate -- MODEL_DIR DATA [K] [LONG_FRAMES]`; for a
//! sparse-control model, `... -- SPARSE_DIR DATA --opponent REACTIVE_DIR` (the §6.6 head and hands errors).
//! `RINGSIDE_THREADS` sets libtorch's intra-op threads (default 2; 1 leaves a core to a training run).
use std::path::PathBuf;
use std::process::ExitCode;

use clap::builder::RangedU64ValueParser;
use clap::Parser;
use ringside_policy::data::Dataset;
use ringside_policy::eval::{evaluate, evaluate_sparse};
use ringside_policy::Policy;

#[derive(Parser)]
#[command(name = "evaluate", about = "Held-out metrics of a trained model (FID, jitter, FS, RO, APD)")]
struct Args {
    /// The model's directory.
    model: PathBuf,
    /// A folder of bouts (`ringside synth`); their held-out parts are evaluated.
    data: PathBuf,
    /// Samples per item, for APD.
    #[arg(default_value_t = 10, value_parser = RangedU64ValueParser::<usize>::new().range(1..))]
    k: usize,
    /// Frames of the long-term run.
    #[arg(default_value_t = 1800, value_parser = RangedU64ValueParser::<usize>::new().range(4..))]
    long_frames: usize,
    /// The reactive model that drives a sparse-control model's opponent.
    #[arg(long)]
    opponent: Option<PathBuf>,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("evaluate: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(a: Args) -> Result<(), String> {
    let threads = match std::env::var("RINGSIDE_THREADS") {
        Ok(v) => v.parse::<usize>().ok().filter(|&n| n >= 1).ok_or_else(|| format!("RINGSIDE_THREADS must be a whole number of at least 1, got {v:?}"))?,
        Err(_) => 2,
    };
    ringside_policy::set_threads(threads);
    let p = Policy::load(&a.model, tch::Device::Cpu).map_err(|e| format!("model: {e}"))?;
    let ds = Dataset::load(&a.data, p.cfg.train.fps).map_err(|e| format!("data: {e}"))?;
    let t = std::time::Instant::now();
    let json = if p.cfg.stage2.ctrl_dim.is_some() {
        let dir = a.opponent.ok_or_else(|| format!("{} is a sparse-control model: it needs --opponent REACTIVE_DIR", a.model.display()))?;
        let r = Policy::load(&dir, tch::Device::Cpu).map_err(|e| format!("opponent model: {e}"))?;
        serde_json::to_string_pretty(&evaluate_sparse(&p, &r, &ds.test_poses).map_err(|e| e.to_string())?)
    } else {
        serde_json::to_string_pretty(&evaluate(&p, &ds.test_poses, a.k, a.long_frames).map_err(|e| e.to_string())?)
    }
    .map_err(|e| e.to_string())?;
    println!("{json}");
    eprintln!("evaluated in {:.1} s", t.elapsed().as_secs_f64());
    Ok(())
}
