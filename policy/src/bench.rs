//! `ringside bench policy`: milliseconds per generated frame per fighter, for a preset, a thread count and
//! a batch size, with the same network run by PyTorch (tests/python/r2r_reference/bench.py) in the same
//! run for the ratio. Weights are random (speed does not depend on them); histories are filled to the full
//! latent window (15), the steady state of a bout.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use tch::{Device, Kind, Tensor};

use crate::config::PolicyConfig;
use crate::error::{PolicyError, Result};
use crate::history::History;
use crate::model::trainable_params;
use crate::policy::Policy;
use crate::testutil::synthetic_bout;

/// One timed case of `ringside bench policy`: a preset, a DDIM mode, a thread count and a batch size.
#[derive(Clone, Debug, serde::Serialize)]
pub struct BenchRow {
    /// The model preset timed (`small`, `paper`...).
    pub preset: String,
    /// How the DDIM chain ran: `collapsed` (folded into one affine map) or `stepwise` (step by step).
    pub ddim: &'static str,
    /// Parameters of the stage-2 networks.
    pub params_stage2: usize,
    /// libtorch intra-op threads.
    pub threads: usize,
    /// Fighters stepped together in one call.
    pub batch: usize,
    /// Full `act` step (features, network, reconstruction), ms per frame per fighter.
    pub rust_ms_per_frame: f64,
    /// Network only (condition transformer, 50 DDIM steps, decoder), ms per frame per fighter.
    pub rust_net_ms_per_frame: f64,
    /// PyTorch, the same network, ms per frame per fighter (None when Python was not available).
    pub torch_ms_per_frame: Option<f64>,
    /// torch / rust (network only): > 1 means Rust is faster.
    pub ratio: Option<f64>,
    /// The full step without the pinned numerics (`RINGSIDE_NUMERICS=native`), timed in a child process in
    /// the same run, ms per frame per fighter (None when not asked for, or when this run is the unpinned one).
    pub native_ms_per_frame: Option<f64>,
    /// rust_ms_per_frame / native_ms_per_frame: what the pin costs (> 1: the pinned kernels are slower).
    pub pin_cost: Option<f64>,
    /// Frames per second per fighter × batch (throughput).
    pub throughput_fps: f64,
}

fn filled_pairs(p: &Policy, batch: usize) -> Result<Vec<(History, History)>> {
    let bout = synthetic_bout(8, p.cfg.train.fps);
    let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
    let code = p.cfg.vq.code_dim as i64;
    let mut out = Vec::with_capacity(batch);
    for _ in 0..batch {
        let (mut ha, mut hb) = p.start(&a[..4], &b[..4])?;
        for h in [&mut ha, &mut hb] {
            while h.latents.len() < p.cfg.stage2.block_size {
                let z = Tensor::randn([code], (Kind::Float, Device::Cpu));
                h.push_latent(Vec::<f32>::try_from(z).unwrap());
            }
        }
        out.push((ha, hb));
    }
    Ok(out)
}

/// Times `steps` policy steps for `batch` fighters.
pub fn bench_rust(cfg: &PolicyConfig, threads: usize, batch: usize, steps: usize, stepwise: bool) -> Result<(f64, f64)> {
    crate::set_threads(threads);
    tch::manual_seed(0);
    let mut p = Policy::random(cfg.clone(), Device::Cpu);
    p.collapsed = !stepwise;
    let mut pairs = filled_pairs(&p, batch)?;
    let run = |pairs: &mut Vec<(History, History)>| -> Result<()> {
        let refs: Vec<(&History, &History)> = pairs.iter().map(|(a, b)| (a, b)).collect();
        let preds = p.predict_batch(&refs)?;
        for ((a, _), pr) in pairs.iter_mut().zip(&preds) {
            Policy::commit(a, pr);
        }
        Ok(())
    };
    run(&mut pairs)?; // warm-up
    let t = Instant::now();
    for _ in 0..steps {
        run(&mut pairs)?;
    }
    let full = t.elapsed().as_secs_f64() * 1e3 / (steps * 4 * batch) as f64;
    // Network only, on fixed normalised inputs.
    let l = cfg.stage2.block_size;
    let code = cfg.vq.code_dim;
    let lat = vec![0.1f32; batch * l * code];
    let opp = vec![0.1f32; batch * l * 252];
    let pose = vec![0.1f32; batch * 4 * 256];
    let root = vec![0.1f32; batch * 4 * 5];
    p.predict_raw(batch, l, &lat, &opp, &pose, &root)?;
    let t = Instant::now();
    for _ in 0..steps {
        p.predict_raw(batch, l, &lat, &opp, &pose, &root)?;
    }
    let net = t.elapsed().as_secs_f64() * 1e3 / (steps * 4 * batch) as f64;
    Ok((full, net))
}

/// Runs the PyTorch peer; returns ms per frame per fighter.
pub fn bench_torch(python: &Path, script: &Path, cfg: &PolicyConfig, threads: usize, batch: usize, steps: usize, stepwise: bool) -> Result<f64> {
    run_peer(python, script, cfg, &[threads, batch, steps], stepwise.then_some("--stepwise"), "ms_per_frame")
}

/// Runs a PyTorch peer script with `--config` (a temporary copy of `cfg`), `--threads`, `--batch` and
/// `--steps` (`tbs`), and an optional flag; returns the number under `key` of its last output line (JSON).
pub(crate) fn run_peer(python: &Path, script: &Path, cfg: &PolicyConfig, tbs: &[usize; 3], flag: Option<&str>, key: &str) -> Result<f64> {
    let tmp = std::env::temp_dir().join(format!("ringside_bench_cfg_{}.json", std::process::id()));
    std::fs::write(&tmp, cfg.to_json()).map_err(|e| PolicyError::io(&tmp, e))?;
    let out = Command::new(python)
        .arg(script)
        .args(["--config", &tmp.display().to_string()])
        .args(["--threads", &tbs[0].to_string(), "--batch", &tbs[1].to_string(), "--steps", &tbs[2].to_string()])
        .args(flag)
        .output()
        .map_err(|e| PolicyError::io(python, e))?;
    let _ = std::fs::remove_file(&tmp);
    if !out.status.success() {
        return Err(PolicyError::Input(format!("{}: {}", script.display(), String::from_utf8_lossy(&out.stderr))));
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value = serde_json::from_str(text.trim().lines().last().unwrap_or(""))
        .map_err(|e| PolicyError::Input(format!("{}: unexpected output `{text}`: {e}", script.display())))?;
    v[key].as_f64().ok_or_else(|| PolicyError::Input(format!("{}: no {key} in `{text}`", script.display())))
}

/// What `ringside bench policy` times.
pub struct BenchOptions {
    /// Presets to time.
    pub presets: Vec<String>,
    /// Thread counts to time each preset with.
    pub threads: Vec<usize>,
    /// Batch sizes to time each preset with.
    pub batches: Vec<usize>,
    /// Timed policy steps (4 frames each) per case.
    pub steps: usize,
    /// The Python with torch (the project's .venv) and the peer script; None skips the peer.
    pub torch: Option<(PathBuf, PathBuf)>,
    /// Run the 50 DDIM steps one by one (both sides) instead of the collapsed affine map.
    pub stepwise: bool,
    /// The `ringside-full` binary to time each case again without the pin; None skips that.
    pub unpinned: Option<PathBuf>,
}

/// Times every case of `opts`, calling `each` with each row as it is measured, and returns all rows.
pub fn run(opts: &BenchOptions, mut each: impl FnMut(&BenchRow)) -> Result<Vec<BenchRow>> {
    let mut rows = Vec::new();
    for preset in &opts.presets {
        let cfg = PolicyConfig::preset(preset)?;
        let params = trainable_params(&crate::model::Stage2Model::new(&cfg, Device::Cpu).vs);
        for &threads in &opts.threads {
            for &batch in &opts.batches {
                // Fewer timed steps for the expensive cases.
                let steps = if batch > 8 && cfg.stage2.condition.d_model >= 512 { opts.steps.min(3) } else { opts.steps };
                let (full, net) = bench_rust(&cfg, threads, batch, steps, opts.stepwise)?;
                let torch = match &opts.torch {
                    Some((py, script)) => bench_torch(py, script, &cfg, threads, batch, steps, opts.stepwise).ok(),
                    None => None,
                };
                let extra: &[&str] = if opts.stepwise { &["--stepwise"] } else { &[] };
                let native = match &opts.unpinned {
                    Some(exe) => Some(
                        crate::numerics::time_unpinned(exe, "policy", preset, [threads, batch, steps], extra, "rust_ms_per_frame")
                            .map_err(PolicyError::Input)?,
                    ),
                    None => None,
                };
                let row = BenchRow {
                    preset: preset.clone(),
                    ddim: if opts.stepwise { "stepwise" } else { "collapsed" },
                    params_stage2: params,
                    threads,
                    batch,
                    rust_ms_per_frame: full,
                    rust_net_ms_per_frame: net,
                    torch_ms_per_frame: torch,
                    ratio: torch.map(|t| t / net),
                    native_ms_per_frame: native,
                    pin_cost: native.map(|n| full / n),
                    throughput_fps: 1e3 / full,
                };
                each(&row);
                rows.push(row);
            }
        }
    }
    Ok(rows)
}
