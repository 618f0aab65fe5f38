//! `ringside bench train`: milliseconds per stage-2 training step (losses, backward, gradient clip, AdamW)
//! for a preset, a thread count and a batch size, with the same step run by PyTorch
//! (tests/python/r2r_reference/bench_train.py: the reference networks, `torch.optim.AdamW`,
//! `clip_grad_norm_`) in the same run for the ratio. Weights and batches are random (speed does not depend
//! on them). The batch assembly from the precomputed latents is timed on its own: it is what a training
//! step adds on top of the network.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rand::SeedableRng;
use rand_pcg::Pcg64;
use tch::{Device, Kind, Tensor};

use crate::config::PolicyConfig;
use crate::data::{self, NormSequence};
use crate::error::Result;
use crate::model::{trainable_params, Stage2Batch, Stage2Model};
use crate::optim::AdamW;
use ringside_motion::features::{AGENT_DIM, OPPONENT_DIM, RING_DIM, ROOT_INFO_DIM, SPARSE_DIM};

/// One timed case of `ringside bench train`: a preset, a thread count and a batch size.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TrainBenchRow {
    /// The model preset timed.
    pub preset: String,
    /// Parameters of the stage-2 networks.
    pub params_stage2: usize,
    /// libtorch intra-op threads.
    pub threads: usize,
    /// Sequences per training batch.
    pub batch: usize,
    /// One optimisation step on a ready batch, ms.
    pub rust_ms_per_step: f64,
    /// Assembling one batch from normalised sequences with their latents, ms.
    pub rust_batch_ms: f64,
    /// PyTorch, the same step, ms (None when Python was not available).
    pub torch_ms_per_step: Option<f64>,
    /// torch / rust (the step): > 1 means Rust is faster.
    pub ratio: Option<f64>,
    /// The step without the pinned numerics (`RINGSIDE_NUMERICS=native`), timed in a child process in the
    /// same run, ms (None when not asked for, or when this run is the unpinned one).
    pub native_ms_per_step: Option<f64>,
    /// rust_ms_per_step / native_ms_per_step: what the pin costs (> 1: the pinned kernels are slower).
    pub pin_cost: Option<f64>,
}

/// A random batch of the training shapes (spec §4.2), every entry real.
fn random_batch(cfg: &PolicyConfig, batch: usize) -> Stage2Batch {
    let (b, lw) = (batch as i64, cfg.stage2.block_size as i64);
    let f = 4 * lw;
    let r = |shape: &[i64]| Tensor::randn(shape, (Kind::Float, Device::Cpu));
    Stage2Batch {
        latents: r(&[b, lw, cfg.vq.code_dim as i64]),
        pose: r(&[b, f, AGENT_DIM as i64]),
        oppo: r(&[b, f, OPPONENT_DIM as i64]),
        root: r(&[b, f, ROOT_INFO_DIM as i64]),
        ctrl: cfg.stage2.ctrl_dim.map(|c| r(&[b, f, c as i64])),
        ring: r(&[b, f, RING_DIM as i64]),
        mask: Tensor::ones([b, lw], (Kind::Float, Device::Cpu)),
        pose_mask: Tensor::ones([b, f], (Kind::Float, Device::Cpu)),
    }
}

/// A normalised sequence of `frames` random frames with random latents, for timing batch assembly.
fn random_sequence(frames: usize, code: usize, rng: &mut Pcg64) -> NormSequence {
    use rand::Rng;
    let mut v = |n: usize| -> Vec<f32> { (0..n).map(|_| rng.random_range(-1.0f32..1.0)).collect() };
    NormSequence {
        frames,
        agent: v(frames * AGENT_DIM),
        opponent: v(frames * OPPONENT_DIM),
        root: v(frames * ROOT_INFO_DIM),
        ctrl: v(frames * SPARSE_DIM),
        ring: v(frames * RING_DIM),
        target: Vec::new(),
        latents: v(frames / 4 * code),
    }
}

/// Times `steps` training steps (after one warm-up); returns (ms per step, ms per batch assembly).
pub fn bench_train_rust(cfg: &PolicyConfig, threads: usize, batch: usize, steps: usize) -> Result<(f64, f64)> {
    crate::set_threads(threads);
    tch::manual_seed(0);
    let model = Stage2Model::new(cfg, Device::Cpu);
    let mut opt = AdamW::new(&model.vs, cfg.train.lr, cfg.train.weight_decay);
    let b = random_batch(cfg, batch);
    let mut step = || {
        let l = model.losses(&b, None, None, true);
        opt.zero_grad();
        l.total.backward();
        opt.clip_grad_norm(cfg.train.policy_clip);
        opt.step();
        f64::try_from(&l.total).unwrap_or(f64::NAN)
    };
    step();
    let t = Instant::now();
    for _ in 0..steps {
        step();
    }
    let per_step = t.elapsed().as_secs_f64() * 1e3 / steps as f64;

    let mut rng = Pcg64::seed_from_u64(0);
    let seqs: Vec<NormSequence> = (0..8).map(|_| random_sequence(1200, cfg.vq.code_dim, &mut rng)).collect();
    let sparse = cfg.stage2.ctrl_dim.is_some();
    let n = 20;
    let t = Instant::now();
    for _ in 0..n {
        data::stage2_batch(&seqs, batch, cfg.stage2.block_size, cfg.vq.code_dim, sparse, &mut rng, Device::Cpu)?;
    }
    let per_batch = t.elapsed().as_secs_f64() * 1e3 / n as f64;
    Ok((per_step, per_batch))
}

/// Runs the PyTorch peer; returns ms per training step.
pub fn bench_train_torch(python: &Path, script: &Path, cfg: &PolicyConfig, threads: usize, batch: usize, steps: usize) -> Result<f64> {
    crate::bench::run_peer(python, script, cfg, &[threads, batch, steps], None, "ms_per_step")
}

/// What `ringside bench train` times.
pub struct TrainBenchOptions {
    /// Presets to time.
    pub presets: Vec<String>,
    /// Thread counts to time each preset with.
    pub threads: Vec<usize>,
    /// Batch sizes to time each preset with.
    pub batches: Vec<usize>,
    /// Timed optimisation steps per case.
    pub steps: usize,
    /// The Python with torch (the project's .venv) and the peer script; None skips the peer.
    pub torch: Option<(PathBuf, PathBuf)>,
    /// The `ringside-full` binary to time each case again without the pin; None skips that.
    pub unpinned: Option<PathBuf>,
}

/// Times every case of `opts`, calling `each` with each row as it is measured, and returns all rows.
pub fn run(opts: &TrainBenchOptions, mut each: impl FnMut(&TrainBenchRow)) -> Result<Vec<TrainBenchRow>> {
    let mut rows = Vec::new();
    for preset in &opts.presets {
        let cfg = PolicyConfig::preset(preset)?;
        let params = trainable_params(&Stage2Model::new(&cfg, Device::Cpu).vs);
        for &threads in &opts.threads {
            for &batch in &opts.batches {
                let (step, assemble) = bench_train_rust(&cfg, threads, batch, opts.steps)?;
                let torch = match &opts.torch {
                    Some((py, script)) => Some(bench_train_torch(py, script, &cfg, threads, batch, opts.steps)?),
                    None => None,
                };
                let native = match &opts.unpinned {
                    Some(exe) => Some(
                        crate::numerics::time_unpinned(exe, "train", preset, [threads, batch, opts.steps], &[], "rust_ms_per_step")
                            .map_err(crate::error::PolicyError::Input)?,
                    ),
                    None => None,
                };
                let row = TrainBenchRow {
                    preset: preset.clone(),
                    params_stage2: params,
                    threads,
                    batch,
                    rust_ms_per_step: step,
                    rust_batch_ms: assemble,
                    torch_ms_per_step: torch,
                    ratio: torch.map(|t| t / step),
                    native_ms_per_step: native,
                    pin_cost: native.map(|n| step / n),
                };
                each(&row);
                rows.push(row);
            }
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_timed_training_step_lowers_the_loss_of_its_batch() {
        // The benchmark times real optimisation: repeated steps on one batch must fit it.
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.train.lr = 1e-3;
        crate::set_threads(2);
        tch::manual_seed(0);
        let model = Stage2Model::new(&cfg, Device::Cpu);
        let mut opt = AdamW::new(&model.vs, cfg.train.lr, cfg.train.weight_decay);
        let b = random_batch(&cfg, 4);
        let t = Tensor::from_slice(&[3i64, 100, 500, 900]);
        let eps = Tensor::randn([4, cfg.stage2.block_size as i64 - 1, cfg.vq.code_dim as i64], (Kind::Float, Device::Cpu));
        let loss = |m: &Stage2Model| f64::try_from(&tch::no_grad(|| m.losses(&b, Some(&t), Some(&eps), false).total)).unwrap();
        let before = loss(&model);
        for _ in 0..30 {
            let l = model.losses(&b, None, None, true);
            opt.zero_grad();
            l.total.backward();
            opt.clip_grad_norm(cfg.train.policy_clip);
            opt.step();
        }
        let after = loss(&model);
        assert!(after < 0.8 * before, "{before} -> {after}");
        let (step, assemble) = bench_train_rust(&cfg, 1, 2, 2).unwrap();
        assert!(step > 0.0 && assemble > 0.0);
    }
}
