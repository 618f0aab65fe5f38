//! The `ringside train`, `ringside average` and `ringside bench policy` subcommands (argument structs and
//! runners), so the root CLI only wires them: `cli-full/src/cli/train.rs`, `average.rs` and `bench_policy.rs`
//! re-export these.

use std::path::PathBuf;

use anyhow::bail;
use clap::{Args, ValueEnum};
use tch::Device;

use crate::average::{average_models, Ingredient, AVERAGE_FILE};
use crate::bench::{self, BenchOptions};
use crate::bench_train::{self, TrainBenchOptions};
use crate::checkpoint::load_config;
use crate::config::PolicyConfig;
use crate::data::Dataset;
use crate::train::{train_policy, train_vqvae, TrainOptions};

/// Which stage `ringside train` trains.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Stage {
    /// Stage 1: the VQ-VAE motion tokenizer.
    Vqvae,
    /// Stage 2: condition transformer, diffusion head and online decoder (needs a trained VQ-VAE).
    Policy,
}

/// Where the networks run.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq)]
pub enum DeviceArg {
    /// CUDA when libtorch sees a GPU, else the CPU.
    Auto,
    /// The CPU.
    Cpu,
    /// The first CUDA GPU.
    Cuda,
}

/// Train the reaction policy (Ready-to-React) on two-fighter bout .npz files.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// Which stage to train.
    #[arg(value_enum)]
    pub stage: Stage,
    /// A directory of two-fighter bout .npz files (or one file); repeat to train on several sets.
    #[arg(long, required = true)]
    pub data: Vec<PathBuf>,
    /// Network sizes: `paper` (spec §3) or `small` (CPU-trainable) [default: small; a resumed run and a
    /// fine-tune (--init): its own].
    #[arg(long)]
    pub preset: Option<String>,
    /// The sparse-control variant (head and hands signals).
    #[arg(long)]
    pub sparse: bool,
    /// Deterministic regression head instead of diffusion (the baseline).
    #[arg(long)]
    pub regression: bool,
    /// Beyond the paper: condition the policy on where the ropes are (ring centre and nearest rope in the
    /// fighter's root frame).
    #[arg(long)]
    pub ring: bool,
    /// Beyond the paper: residual SiLU blocks in the diffusion head (0: the paper's affine head) [default: the
    /// preset's, 0].
    #[arg(long)]
    pub head_blocks: Option<usize>,
    /// Beyond the paper: a regression mean head and the diffusion on the residual around it (CorrDiff).
    #[arg(long, conflicts_with = "regression")]
    pub residual_head: bool,
    /// Stage 2: noise (std) on the conditioning history during training (0: the paper's training).
    #[arg(long, value_parser = at_least_zero)]
    pub history_noise: Option<f64>,
    /// Beyond the paper: the online decoder learns on the latents the sampler draws, not on x̂0.
    #[arg(long, conflicts_with = "regression")]
    pub decode_samples: bool,
    /// Stage 2, beyond the paper: the share (0 to 1) of history chunks replaced in training by the model's own
    /// one-step prediction of them (parallel scheduled sampling; 0: the paper's training).
    #[arg(long, value_parser = a_share)]
    pub scheduled_sampling: Option<f64>,
    /// Stage 2, beyond the paper: the share (0 to below 1) of training sequences whose opponent is set to its
    /// mean, so that classifier-free guidance (`stage2.guidance_scale`) has an unconditional case to extrapolate
    /// from (0: the paper's training).
    #[arg(long, value_parser = a_decay)]
    pub opponent_dropout: Option<f64>,
    /// Passes of scheduled sampling, each predicting from the history the one before made [default: 1].
    #[arg(long, value_parser = clap::builder::RangedU64ValueParser::<usize>::new().range(1..))]
    pub scheduled_sampling_passes: Option<usize>,
    /// Stage 2, beyond the paper: save (and evaluate) an exponential moving average of the weights with this
    /// decay (e.g. 0.995) instead of the last step's; the live weights go to `policy.raw.safetensors`.
    #[arg(long, value_parser = a_decay)]
    pub ema: Option<f64>,
    /// Total optimisation steps (a resumed run continues up to this number).
    #[arg(long)]
    pub steps: usize,
    /// Model directory (config.json, safetensors, normalisation .npy).
    #[arg(long)]
    pub out: PathBuf,
    /// A fine-tune (--init) that trains only the variables whose names start with PREFIX (for example
    /// `network.embed_ring`, the ring condition's layer); every other weight keeps its --init value.
    #[arg(long, value_name = "PREFIX")]
    pub train_only: Option<String>,
    /// Continue from the checkpoint in --out, with the networks and training settings of its config.json (a
    /// flag that disagrees with them is refused; --data and --steps may change).
    #[arg(long)]
    pub resume: bool,
    /// Stage 2: directory of the trained VQ-VAE (default: --init, else --out).
    #[arg(long)]
    pub vqvae: Option<PathBuf>,
    /// Stage 2: fine-tune this trained model (its weights and normalisation statistics, a fresh optimiser,
    /// steps counted from 0) instead of starting from random weights; the flags must build the same networks.
    #[arg(long, conflicts_with = "resume")]
    pub init: Option<PathBuf>,
    /// Training seed: the initial weights, the batches, dropout and the training noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Batch size (default: the preset's).
    #[arg(long)]
    pub batch: Option<usize>,
    /// Steps between held-out evaluations and checkpoints (default: the preset's).
    #[arg(long)]
    pub eval_every: Option<usize>,
    /// When the output is not a terminal (a log): a line every this many steps with the loss, the pace and
    /// the time left (0 = only the evaluations).
    #[arg(long, default_value_t = 50)]
    pub log_every: usize,
    /// Learning rate (default: the preset's).
    #[arg(long, value_parser = above_zero)]
    pub lr: Option<f64>,
    /// Stage 2, beyond the paper: the learning rate falls from --lr to this one on a half cosine over the
    /// run's --steps (recorded in config.json, so a resumed run keeps the schedule); without it it is constant.
    #[arg(long, value_parser = at_least_zero)]
    pub lr_final: Option<f64>,
    /// Where to train: auto (CUDA when available), cpu or cuda.
    #[arg(long, value_enum, default_value = "auto")]
    pub device: DeviceArg,
    /// libtorch intra-op threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

// The flags' own checks, so that a bad value is refused with the flag's name before anything is read or made
// (the config check after them names config.json's fields, which a run's own config file is checked by).
fn finite(v: &str) -> Result<f64, String> {
    match v.parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(format!("{v} is not finite")),
        Err(_) => Err(format!("{v:?} is not a number")),
    }
}

fn at_least_zero(v: &str) -> Result<f64, String> {
    Some(finite(v)?).filter(|&x| x >= 0.0).ok_or_else(|| format!("{v} is below 0"))
}

fn above_zero(v: &str) -> Result<f64, String> {
    Some(finite(v)?).filter(|&x| x > 0.0).ok_or_else(|| format!("{v} must be above 0"))
}

fn a_share(v: &str) -> Result<f64, String> {
    Some(finite(v)?).filter(|x| (0.0..=1.0).contains(x)).ok_or_else(|| format!("{v} is not in [0, 1]"))
}

fn a_decay(v: &str) -> Result<f64, String> {
    Some(finite(v)?).filter(|x| (0.0..1.0).contains(x)).ok_or_else(|| format!("{v} is not in [0, 1)"))
}

/// A resumed run is built from its own config.json, so a flag given with `--resume` that says otherwise would
/// be ignored without a word (a run resumed with `--regression` would go on training the diffusion head).
/// Flags left out keep the run's settings.
fn refuse_flags_against_run(a: &TrainArgs, run: &PolicyConfig) -> anyhow::Result<()> {
    let s = &run.stage2;
    let mut conflicts: Vec<String> = Vec::new();
    let mut check = |given: bool, flag: String, field: &str, value: String| {
        if given {
            conflicts.push(format!("{flag} (config.json {field} is {value})"));
        }
    };
    if let Some(p) = &a.preset {
        check(*p != run.preset, format!("--preset {p}"), "preset", format!("{:?}", run.preset));
    }
    if matches!(a.stage, Stage::Policy) {
        check(a.sparse && s.ctrl_dim.is_none(), "--sparse".into(), "stage2.ctrl_dim", "null".into());
        check(a.regression && !s.regression_head, "--regression".into(), "stage2.regression_head", "false".into());
        check(a.ring && !s.ring_condition, "--ring".into(), "stage2.ring_condition", "false".into());
        check(a.residual_head && !s.residual_head, "--residual-head".into(), "stage2.residual_head", "false".into());
        check(a.decode_samples && !run.train.decode_samples, "--decode-samples".into(), "train.decode_samples", "false".into());
        if let Some(n) = a.head_blocks {
            check(n != s.head_blocks, format!("--head-blocks {n}"), "stage2.head_blocks", s.head_blocks.to_string());
        }
        if let Some(p) = &a.train_only {
            let had = run.train.train_only.as_deref().map_or("absent".to_string(), |h| format!("{h:?}"));
            check(run.train.train_only.as_deref() != Some(p.as_str()), format!("--train-only {p}"), "train.train_only", had);
        }
        if let Some(x) = a.history_noise {
            let had = run.train.history_noise;
            check(x != had, format!("--history-noise {x}"), "train.history_noise", had.to_string());
        }
        if let Some(x) = a.scheduled_sampling {
            let had = run.train.scheduled_sampling;
            check(x != had, format!("--scheduled-sampling {x}"), "train.scheduled_sampling", had.to_string());
        }
        if let Some(x) = a.opponent_dropout {
            let had = run.train.opponent_dropout;
            check(x != had, format!("--opponent-dropout {x}"), "train.opponent_dropout", had.to_string());
        }
        if let Some(n) = a.scheduled_sampling_passes {
            let had = run.train.scheduled_sampling_passes;
            check(n != had, format!("--scheduled-sampling-passes {n}"), "train.scheduled_sampling_passes", had.to_string());
        }
    }
    if !conflicts.is_empty() {
        bail!(
            "--resume: the run in {} was started otherwise: {}; a resumed run keeps the networks and training it started \
             with: leave the flag out, or train into a new --out",
            a.out.display(),
            conflicts.join(", ")
        );
    }
    Ok(())
}

fn device(d: DeviceArg) -> anyhow::Result<Device> {
    Ok(match d {
        DeviceArg::Auto => Device::cuda_if_available(),
        DeviceArg::Cpu => Device::Cpu,
        DeviceArg::Cuda => {
            if !tch::Cuda::is_available() {
                bail!("--device cuda: no CUDA device is available to libtorch");
            }
            Device::Cuda(0)
        }
    })
}

/// Runs `ringside train`.
pub fn run_train(a: TrainArgs) -> anyhow::Result<()> {
    if a.init.is_some() && matches!(a.stage, Stage::Vqvae) {
        bail!("--init: fine-tuning is for stage 2 (`ringside train policy`); stage 1 starts from random weights");
    }
    crate::set_threads(a.threads);
    // A fine-tune builds the networks of the model it starts from unless told otherwise.
    let preset = match (&a.preset, &a.init) {
        (Some(p), _) => p.clone(),
        (None, Some(init)) => load_config(init)?.preset,
        (None, None) => "small".to_string(),
    };
    let mut cfg = PolicyConfig::preset(&preset)?;
    if a.sparse {
        cfg = cfg.with_sparse();
    }
    cfg.stage2.regression_head = a.regression;
    cfg.stage2.ring_condition = a.ring;
    if let Some(n) = a.head_blocks {
        cfg.stage2.head_blocks = n;
    }
    cfg.stage2.residual_head = a.residual_head;
    cfg.train.decode_samples = a.decode_samples;
    if let Some(n) = a.history_noise {
        cfg.train.history_noise = n;
    }
    if let Some(x) = a.scheduled_sampling {
        cfg.train.scheduled_sampling = x;
    }
    if let Some(n) = a.scheduled_sampling_passes {
        cfg.train.scheduled_sampling_passes = n;
    }
    if let Some(x) = a.opponent_dropout {
        cfg.train.opponent_dropout = x;
    }
    if a.resume && (a.lr.is_some() || a.lr_final.is_some()) {
        bail!("--lr, --lr-final with --resume: a resumed run keeps the learning rate and schedule it started with (its config.json)");
    }
    if let Some(lr) = a.lr {
        cfg.train.lr = lr;
    }
    if let Some(f) = a.lr_final {
        if matches!(a.stage, Stage::Vqvae) {
            bail!("--lr-final: the learning-rate schedule is for stage 2 (`ringside train policy`)");
        }
        if f > cfg.train.lr {
            bail!("--lr-final {f} is above the learning rate {} it falls from (--lr)", cfg.train.lr);
        }
        cfg.train.lr_final = f;
        cfg.train.lr_cosine_steps = a.steps;
    }
    if let Some(d) = a.ema {
        if matches!(a.stage, Stage::Vqvae) {
            bail!("--ema: the weight average is for stage 2 (`ringside train policy`)");
        }
        if a.resume {
            bail!("--ema: a resumed run keeps the average setting it started with (its config.json)");
        }
        cfg.train.weight_ema_decay = d;
    }
    if let Some(p) = &a.train_only {
        if matches!(a.stage, Stage::Vqvae) {
            bail!("--train-only: training some weights alone is for stage 2 (`ringside train policy`)");
        }
        if a.init.is_none() && !a.resume {
            bail!("--train-only {p}: it is for a fine-tune (--init DIR): from random weights the rest would stay random");
        }
        cfg.train.train_only = Some(p.clone());
    }
    if a.resume {
        refuse_flags_against_run(&a, &load_config(&a.out)?)?;
    }
    let dev = device(a.device)?;
    let data = Dataset::load_all(&a.data, cfg.train.fps)?;
    eprintln!(
        "ringside train {:?}: {} bout file(s), {} train sequences ({} frames at {} fps), {} held-out; device {:?}",
        a.stage,
        data.files.len(),
        data.train.len(),
        data.train_frames(),
        cfg.train.fps,
        data.test.len(),
        dev
    );
    let mut o = TrainOptions::new(&a.out, a.steps);
    o.seed = a.seed;
    o.resume = a.resume;
    o.device = dev;
    o.progress = std::io::IsTerminal::is_terminal(&std::io::stderr());
    o.verbose = true;
    o.log_every = a.log_every;
    o.eval_every = a.eval_every;
    o.batch = a.batch;
    o.vq_dir = a.vqvae.clone();
    o.init = a.init.clone();
    let s = match a.stage {
        Stage::Vqvae => train_vqvae(&cfg, &data, &o)?,
        Stage::Policy => train_policy(&cfg, &data, &o)?,
    };
    if a.json {
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({
            "stage": s.state.stage, "steps": s.state.step, "params": s.params, "wall_s": s.state.wall_s,
            "first_loss": s.first_loss, "last_loss": s.last_loss, "held_out": s.state.held_out,
            "components": s.state.last_components, "out": a.out,
        }))?);
    } else {
        println!(
            "{}: {} steps, {} parameters, {:.1} s; train loss {:.4} -> {:.4}; held-out {}; wrote {}",
            s.state.stage,
            s.state.step,
            s.params,
            s.state.wall_s,
            s.first_loss,
            s.last_loss,
            s.state.held_out.last().map_or("n/a".into(), |(st, h)| format!("{h:.4} at step {st}")),
            a.out.display()
        );
    }
    Ok(())
}

/// Time the policy: ms per generated frame per fighter, Rust vs PyTorch on the same network.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Presets to time.
    #[arg(long, value_delimiter = ',', default_value = "small,paper")]
    pub presets: Vec<String>,
    /// libtorch intra-op thread counts to time.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Batch sizes (fighters stepped together) to time.
    #[arg(long, value_delimiter = ',', default_value = "1,2,64")]
    pub batch: Vec<usize>,
    /// Timed policy steps (4 frames each) per case.
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Python with torch 2.13 for the PyTorch peer.
    #[arg(long, default_value = ".venv/bin/python")]
    pub python: PathBuf,
    /// The peer script.
    #[arg(long, default_value = "tests/python/r2r_reference/bench.py")]
    pub peer: PathBuf,
    /// Skip the PyTorch peer.
    #[arg(long)]
    pub no_peer: bool,
    /// Run the 50 DDIM steps one by one (Rust and PyTorch) instead of the collapsed affine map.
    #[arg(long)]
    pub stepwise: bool,
    /// Skip timing each case again without the pinned numerics (RINGSIDE_NUMERICS=native, in a child process).
    #[arg(long)]
    pub no_unpinned: bool,
    /// Print the rows as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ringside bench policy`.
pub fn run_bench(a: BenchArgs) -> anyhow::Result<()> {
    let torch = (!a.no_peer && a.python.exists() && a.peer.exists()).then(|| (a.python.clone(), a.peer.clone()));
    if torch.is_none() && !a.no_peer {
        eprintln!("bench policy: PyTorch peer unavailable ({} / {}), timing Rust only", a.python.display(), a.peer.display());
    }
    let unpinned = unpinned_peer(a.no_unpinned)?;
    let opts = BenchOptions { presets: a.presets, threads: a.threads, batches: a.batch, steps: a.steps.max(1), torch, stepwise: a.stepwise, unpinned };
    if !a.json {
        println!("DDIM: {}", if a.stepwise { "50 steps one by one" } else { "50 steps collapsed into one affine map" });
        println!("{:<6} {:>9} {:>7} {:>5} {:>12} {:>12} {:>12} {:>7} {:>12} {:>12} {:>8}", "preset", "params", "threads", "batch", "rust ms/f", "rust-net", "torch ms/f", "ratio", "fighter-fps", "native ms/f", "pin cost");
    }
    let rows = bench::run(&opts, |r| {
        if !a.json {
            let f = |x: Option<f64>, p: usize| x.map_or("-".into(), |v| format!("{v:.p$}"));
            println!(
                "{:<6} {:>9} {:>7} {:>5} {:>12.3} {:>12.3} {:>12} {:>7} {:>12.0} {:>12} {:>8}",
                r.preset, r.params_stage2, r.threads, r.batch, r.rust_ms_per_frame, r.rust_net_ms_per_frame,
                f(r.torch_ms_per_frame, 3), f(r.ratio, 2), r.throughput_fps, f(r.native_ms_per_frame, 3), f(r.pin_cost, 2)
            );
        }
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("ms/f = milliseconds per generated frame per fighter (one policy step yields 4 frames); ratio = torch / rust-net (> 1: Rust faster).");
        println!("native = the same step with RINGSIDE_NUMERICS=native (libtorch's own kernels, a child process); pin cost = rust / native (> 1: the pin is slower).");
    }
    Ok(())
}

/// Time a stage-2 training step: Rust (tch) vs PyTorch on the same networks, losses, clip and AdamW.
#[derive(Args, Debug)]
pub struct TrainBenchArgs {
    /// Presets to time.
    #[arg(long, value_delimiter = ',', default_value = "small")]
    pub presets: Vec<String>,
    /// libtorch intra-op thread counts to time.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub threads: Vec<usize>,
    /// Batch sizes (the small preset trains with 16, the paper with 32).
    #[arg(long, value_delimiter = ',', default_value = "16")]
    pub batch: Vec<usize>,
    /// Timed steps per case (after one warm-up step).
    #[arg(long, default_value_t = 20)]
    pub steps: usize,
    /// Python with torch 2.13 for the PyTorch peer.
    #[arg(long, default_value = ".venv/bin/python")]
    pub python: PathBuf,
    /// The PyTorch peer script.
    #[arg(long, default_value = "tests/python/r2r_reference/bench_train.py")]
    pub peer: PathBuf,
    /// Skip the PyTorch peer.
    #[arg(long)]
    pub no_peer: bool,
    /// Skip timing each case again without the pinned numerics (RINGSIDE_NUMERICS=native, in a child process).
    #[arg(long)]
    pub no_unpinned: bool,
    /// Print the rows as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The binary to time the unpinned numerics with: this one, when this run is pinned and they are asked for.
fn unpinned_peer(skip: bool) -> anyhow::Result<Option<PathBuf>> {
    if skip || crate::numerics::pin().mode != crate::numerics::Mode::Pinned {
        return Ok(None);
    }
    Ok(Some(std::env::current_exe()?))
}

/// Runs `ringside bench train`.
pub fn run_bench_train(a: TrainBenchArgs) -> anyhow::Result<()> {
    let torch = (!a.no_peer && a.python.exists() && a.peer.exists()).then(|| (a.python.clone(), a.peer.clone()));
    if torch.is_none() && !a.no_peer {
        eprintln!("bench train: PyTorch peer unavailable ({} / {}), timing Rust only", a.python.display(), a.peer.display());
    }
    let unpinned = unpinned_peer(a.no_unpinned)?;
    let opts = TrainBenchOptions { presets: a.presets, threads: a.threads, batches: a.batch, steps: a.steps.max(1), torch, unpinned };
    if !a.json {
        println!("{:<6} {:>9} {:>7} {:>5} {:>13} {:>13} {:>14} {:>7} {:>14} {:>8}", "preset", "params", "threads", "batch", "rust ms/step", "torch ms/step", "batch build ms", "ratio", "native ms/step", "pin cost");
    }
    let rows = bench_train::run(&opts, |r| {
        if !a.json {
            let f = |x: Option<f64>, p: usize| x.map_or("-".into(), |v| format!("{v:.p$}"));
            println!(
                "{:<6} {:>9} {:>7} {:>5} {:>13.1} {:>13} {:>14.2} {:>7} {:>14} {:>8}",
                r.preset, r.params_stage2, r.threads, r.batch, r.rust_ms_per_step, f(r.torch_ms_per_step, 1), r.rust_batch_ms, f(r.ratio, 2),
                f(r.native_ms_per_step, 1), f(r.pin_cost, 2)
            );
        }
    })?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!("one step = stage-2 losses, backward, gradient clip, AdamW on a ready batch; ratio = torch / rust (> 1: Rust faster).");
        println!("native = the same step with RINGSIDE_NUMERICS=native (libtorch's own kernels, a child process); pin cost = rust / native (> 1: the pin is slower).");
    }
    Ok(())
}

/// Average the stage-2 weights of models that share their networks, VQ-VAE and statistics (fine-tunes of one
/// model with `--init`, and that model): WiSE-FT between a fine-tune and its start, or a soup of fine-tunes.
#[derive(Args, Debug)]
pub struct AverageArgs {
    /// Model directories (at least two); config.json, the VQ-VAE and the statistics are the first's.
    #[arg(required = true, num_args = 2..)]
    pub models: Vec<PathBuf>,
    /// Each model's share, in the order of the models, scaled to sum to 1 [default: equal shares].
    #[arg(long, value_delimiter = ',')]
    pub weights: Vec<f64>,
    /// The new model directory (must not exist).
    #[arg(long)]
    pub out: PathBuf,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ringside average`.
pub fn run_average(a: AverageArgs) -> anyhow::Result<()> {
    let weights = if a.weights.is_empty() { vec![1.0; a.models.len()] } else { a.weights };
    if weights.len() != a.models.len() {
        bail!("--weights gives {} shares for {} models", weights.len(), a.models.len());
    }
    let ingredients: Vec<Ingredient> =
        a.models.into_iter().zip(weights).map(|(model, weight)| Ingredient { model, weight }).collect();
    let scaled = average_models(&ingredients, &a.out)?;
    if a.json {
        let summary = serde_json::json!({ "out": a.out, "weight_average_of": scaled });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        for i in &scaled {
            println!("{:>8.4}  {}", i.weight, i.model.display());
        }
        println!("wrote {} (its sources in {})", a.out.display(), AVERAGE_FILE);
    }
    Ok(())
}
