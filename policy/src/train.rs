//! Training of both stages (spec §4): stage 1 SmoothL1 + 0.1·commitment, AdamW (lr, wd 0.01), no clipping;
//! stage 2 L_diff + L_pose + L_root, AdamW, gradient-norm clip 0.5, diffusion t drawn per sequence.
//! Seeded per step (data RNG and `tch::manual_seed`), so a resumed run continues exactly as an
//! uninterrupted one. Periodic held-out loss on the temporal 20 % test parts; checkpoints at each
//! evaluation and at the end.

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rand::SeedableRng;
use rand_pcg::Pcg64;
use tch::{Device, Reduction, Tensor};

use crate::checkpoint::{load_config, load_vars, save_config, save_vars, TrainState, POLICY_FILE, RAW_POLICY_FILE, VQ_FILE};
use crate::ema::WeightAverage;
use crate::config::PolicyConfig;
use crate::data::{self, Dataset, NormSequence, Norms};
use crate::error::{PolicyError, Result};
use crate::model::{trainable_params, Stage2Model, VqModel};
use crate::optim::AdamW;

/// How a training run runs: its length, seed, output, device and reporting.
#[derive(Clone, Debug)]
pub struct TrainOptions {
    /// Optimisation steps to reach (counting the steps of a resumed run).
    pub steps: usize,
    /// Training seed: initial weights, batches, dropout, training noise.
    pub seed: u64,
    /// The model directory to write.
    pub out: PathBuf,
    /// Continue the run saved in `out`.
    pub resume: bool,
    /// Where to train.
    pub device: Device,
    /// Show an indicatif progress bar (stderr).
    pub progress: bool,
    /// Override of the config's evaluation/checkpoint interval.
    pub eval_every: Option<usize>,
    /// Override of the config's batch size.
    pub batch: Option<usize>,
    /// Stage 2: directory of the trained VQ-VAE (default: `init`, else `out`).
    pub vq_dir: Option<PathBuf>,
    /// Stage 2: start from this model's weights and normalisation statistics (a fine-tune) with a fresh
    /// optimiser and step 0, instead of a random initialisation; the config must build the same networks.
    pub init: Option<PathBuf>,
    /// Print one line per evaluation even without a progress bar.
    pub verbose: bool,
    /// Without a progress bar (a log, not a terminal): one line every this many steps with the loss, the
    /// pace and the time left, so a log shows the run moving between evaluations (0 = none).
    pub log_every: usize,
}

impl TrainOptions {
    /// Options writing to `out` for `steps` steps: seed 0, a fresh run, CUDA when available, no progress bar or
    /// log lines, and the config's evaluation interval and batch size.
    pub fn new(out: impl Into<PathBuf>, steps: usize) -> Self {
        TrainOptions {
            steps,
            seed: 0,
            out: out.into(),
            resume: false,
            device: Device::cuda_if_available(),
            progress: false,
            eval_every: None,
            batch: None,
            vq_dir: None,
            init: None,
            verbose: false,
            log_every: 0,
        }
    }
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct TrainSummary {
    /// The saved training state at the end.
    pub state: TrainState,
    /// Parameters of the networks trained.
    pub params: usize,
    /// Mean training loss of the first 3 and of the last min(20, steps/5) steps of this run.
    pub first_loss: f64,
    /// Mean training loss of the last min(20, steps/5) steps.
    pub last_loss: f64,
}

/// Starts libtorch's global generator (the networks' initial weights, and anything drawn before the first
/// step) at the run's seed, so the same seed gives the same run however many ran before it in the process,
/// and another seed another initialisation.
fn seed_generator(seed: u64) {
    tch::manual_seed(seed as i64);
}

fn step_rng(seed: u64, step: usize) -> Pcg64 {
    Pcg64::seed_from_u64(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (step as u64).wrapping_add(1))
}

fn progress(opts: &TrainOptions, start: usize, what: &str) -> ProgressBar {
    let pb = ProgressBar::with_draw_target(
        Some(opts.steps as u64),
        if opts.progress { ProgressDrawTarget::stderr() } else { ProgressDrawTarget::hidden() },
    );
    pb.set_style(
        ProgressStyle::with_template("{prefix} {bar:30} {pos}/{len} {msg} [{elapsed_precise}<{eta_precise}]")
            .unwrap(),
    );
    pb.set_prefix(what.to_string());
    pb.set_position(start as u64);
    pb
}

fn note(pb: &ProgressBar, opts: &TrainOptions, line: String) {
    if opts.progress {
        pb.println(line);
    } else if opts.verbose {
        eprintln!("{line}");
    }
}

/// The progress line a log gets every `every` steps when there is no progress bar: step `done` of `total`,
/// this run having started at `start` `elapsed_s` seconds ago.
fn heartbeat_line(what: &str, done: usize, total: usize, start: usize, elapsed_s: f64, running: f64, every: usize) -> Option<String> {
    if every == 0 || done % every != 0 || done == total || done <= start {
        return None;
    }
    let pace = elapsed_s / (done - start) as f64;
    let left = pace * (total - done) as f64;
    Some(format!(
        "{what} step {done}/{total}: loss {running:.4}, {pace:.2} s/step, about {}m{:02}s left",
        (left / 60.0).floor() as u64,
        (left % 60.0).floor() as u64
    ))
}

fn heartbeat(opts: &TrainOptions, what: &str, done: usize, start: usize, t0: &Instant, running: f64) {
    if opts.progress || !opts.verbose {
        return;
    }
    if let Some(line) = heartbeat_line(what, done, opts.steps, start, t0.elapsed().as_secs_f64(), running, opts.log_every) {
        eprintln!("{line}");
    }
}

fn window_means(losses: &[f64]) -> (f64, f64) {
    if losses.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let k = (losses.len() / 5).clamp(1, 20);
    let k0 = k.min(3);
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    (mean(&losses[..k0]), mean(&losses[losses.len() - k..]))
}

fn scalar(t: &Tensor) -> f64 {
    f64::try_from(t.to_device(Device::Cpu)).unwrap_or(f64::NAN)
}

/// Stage 1 on `data`; writes config, norms, `vqvae.safetensors` (+ optimiser and train state) to `opts.out`.
pub fn train_vqvae(cfg: &PolicyConfig, data: &Dataset, opts: &TrainOptions) -> Result<TrainSummary> {
    let out = &opts.out;
    seed_generator(opts.seed);
    let (cfg, norms, mut state) = if opts.resume {
        (load_config(out)?, Norms::load(out)?, TrainState::load(out, "vqvae")?)
    } else {
        // Checked before the folder is made: a refused run leaves nothing behind.
        cfg.validate()?;
        let norms = Norms::fit(&data.train)?;
        std::fs::create_dir_all(out).map_err(|e| PolicyError::io(out, e))?;
        save_config(out, cfg)?;
        norms.save(out)?;
        (cfg.clone(), norms, TrainState { stage: "vqvae".into(), seed: opts.seed, ..Default::default() })
    };
    let train = data::normalise(&data.train, &norms);
    let test = data::normalise(&data.test, &norms);
    let dev = opts.device;
    let mut model = VqModel::new(&cfg, dev);
    let mut opt = AdamW::new(&model.vs, cfg.train.lr, cfg.train.weight_decay);
    if opts.resume {
        load_vars(&mut model.vs, &out.join(VQ_FILE))?;
        opt.load(&out.join("vqvae.optim.safetensors"))?;
    }
    let batch = opts.batch.unwrap_or(cfg.train.vq_batch);
    let window = cfg.vq.window;
    let eval_every = opts.eval_every.unwrap_or(cfg.train.eval_every).max(1);
    let eval_x = data::vq_eval_windows(&test, window, 256, dev);
    let start = state.step;
    let pb = progress(opts, start, "vqvae");
    let t0 = Instant::now();
    let wall0 = state.wall_s;
    let mut losses = Vec::new();
    let mut running = f64::NAN;
    let evaluate = |model: &mut VqModel| -> Option<(f64, f64, f64)> {
        let x = eval_x.as_ref()?;
        tch::no_grad(|| {
            let o = model.net.forward(x, false);
            let rec = scalar(&o.recon.smooth_l1_loss(x, Reduction::Mean, 1.0));
            let com = scalar(&o.commit);
            Some((rec + cfg.vq.commit_weight * com, rec, com))
        })
    };
    for step in start..opts.steps {
        let mut rng = step_rng(opts.seed, step);
        tch::manual_seed((opts.seed as i64).wrapping_add(step as i64));
        let x = data::vq_batch(&train, batch, window, &mut rng, dev)?;
        let o = model.net.forward(&x, true);
        let loss = o.recon.smooth_l1_loss(&x, Reduction::Mean, 1.0) + &o.commit * cfg.vq.commit_weight;
        opt.zero_grad();
        loss.backward();
        opt.step();
        let l = scalar(&loss);
        if !l.is_finite() {
            return Err(PolicyError::Data(format!("vqvae: training loss became {l} at step {step}")));
        }
        losses.push(l);
        running = if running.is_nan() { l } else { 0.95 * running + 0.05 * l };
        pb.set_message(format!("loss {running:.4} ppl {:.0}", o.perplexity));
        pb.inc(1);
        let done = step + 1;
        heartbeat(opts, "vqvae", done, start, &t0, running);
        if done % 10 == 0 || done == opts.steps {
            state.train_loss.push((done, running));
        }
        if done % eval_every == 0 || done == opts.steps {
            if let Some((h, rec, com)) = evaluate(&mut model) {
                state.held_out.push((done, h));
                state.last_components = vec![("smooth_l1".into(), rec), ("commit".into(), com)];
                note(&pb, opts, format!("vqvae step {done}: train {running:.4}  held-out {h:.4} (smooth-L1 {rec:.4}, commit {com:.4})"));
            }
            state.step = done;
            state.wall_s = wall0 + t0.elapsed().as_secs_f64();
            save_vars(&model.vs, &out.join(VQ_FILE))?;
            opt.save(&out.join("vqvae.optim.safetensors"))?;
            state.save(out)?;
        }
    }
    pb.finish_and_clear();
    let (first_loss, last_loss) = window_means(&losses);
    Ok(TrainSummary { state, params: trainable_params(&model.vs), first_loss, last_loss })
}

/// Loads a trained VQ-VAE (config, weights) from a model directory.
pub fn load_vq(dir: &Path, device: Device) -> Result<(PolicyConfig, VqModel)> {
    let cfg = load_config(dir)?;
    let mut vq = VqModel::new(&cfg, device);
    load_vars(&mut vq.vs, &dir.join(VQ_FILE))?;
    if !vq.net.quantizer.is_initialised() {
        return Err(PolicyError::checkpoint(dir.join(VQ_FILE), "the codebook was never initialised (untrained VQ-VAE?)"));
    }
    Ok((cfg, vq))
}

fn stage2_eval(model: &Stage2Model, test: &[NormSequence], cfg: &PolicyConfig, dev: Device) -> Option<(f64, f64, f64, f64)> {
    let sparse = cfg.stage2.ctrl_dim.is_some();
    let b = data::stage2_eval_batch(test, 64, cfg.stage2.block_size, cfg.vq.code_dim, sparse, dev)?;
    tch::no_grad(|| {
        tch::manual_seed(12345);
        let l = model.losses(&b, None, None, false);
        Some((scalar(&l.total), scalar(&l.diff), scalar(&l.pose), scalar(&l.root)))
    })
}

/// Stops every variable of `vs` whose name does not start with `prefix` from learning: without a gradient the
/// optimiser skips it, weight decay included, so it keeps its loaded value to the bit.
fn freeze_all_but(vs: &tch::nn::VarStore, prefix: &str) -> Result<()> {
    let vars = vs.variables();
    if !vars.keys().any(|n| n.starts_with(prefix)) {
        let mut names: Vec<&String> = vars.keys().collect();
        names.sort();
        let some: Vec<&str> = names.iter().take(4).map(|s| s.as_str()).collect();
        return Err(PolicyError::Data(format!(
            "train.train_only {prefix:?}: no variable of the model starts with it (they are named like {})",
            some.join(", ")
        )));
    }
    for (name, t) in vars {
        if !name.starts_with(prefix) {
            let _ = t.set_requires_grad(false);
        }
    }
    Ok(())
}

/// Stage 2 on `data` with the frozen VQ-VAE of `opts.vq_dir` (default `opts.out`); writes
/// `policy.safetensors` (+ optimiser and train state), the merged config and the norms to `opts.out`.
pub fn train_policy(cfg: &PolicyConfig, data: &Dataset, opts: &TrainOptions) -> Result<TrainSummary> {
    let out = &opts.out;
    if opts.resume && opts.init.is_some() {
        return Err(PolicyError::Data("policy: resume and init exclude each other (a resumed run keeps its own weights)".into()));
    }
    seed_generator(opts.seed);
    let dev = opts.device;
    let vq_dir = opts.vq_dir.clone().or_else(|| opts.init.clone()).unwrap_or_else(|| out.clone());
    let (vq_cfg, vq) = load_vq(&vq_dir, dev)?;
    let (cfg, norms, mut state) = if opts.resume {
        (load_config(out)?, Norms::load(out)?, TrainState::load(out, "policy")?)
    } else {
        let mut c = cfg.clone();
        c.vq = vq_cfg.vq.clone();
        c.validate()?;
        // A fine-tune keeps the statistics its weights learned on, even on other data.
        let norms = match &opts.init {
            Some(init) => Norms::load(init)?,
            None => {
                let mut n = Norms::fit(&data.train)?;
                // Xnorm is the VQ-VAE's (shared by both stages, spec §2.6).
                n.pose = Norms::load(&vq_dir)?.pose;
                n
            }
        };
        (c, norms, TrainState { stage: "policy".into(), seed: opts.seed, ..Default::default() })
    };
    let mut train = data::normalise(&data.train, &norms);
    let mut test = data::normalise(&data.test, &norms);
    data::attach_latents(&mut train, &vq.net, dev);
    data::attach_latents(&mut test, &vq.net, dev);
    let mut model = Stage2Model::new(&cfg, dev);
    let mut opt = AdamW::new(&model.vs, cfg.train.lr, cfg.train.weight_decay);
    let averaged = cfg.train.weight_ema_decay > 0.0;
    if opts.resume {
        load_vars(&mut model.vs, &out.join(POLICY_FILE))?;
        opt.load(&out.join("policy.optim.safetensors"))?;
    } else if let Some(init) = &opts.init {
        load_vars(&mut model.vs, &init.join(POLICY_FILE))?;
    }
    if let Some(prefix) = &cfg.train.train_only {
        freeze_all_but(&model.vs, prefix)?;
    }
    // The average starts at the weights loaded so far: a resumed run's saved average (policy.safetensors),
    // whose live weights, kept apart, are loaded after it.
    let mut average = averaged.then(|| WeightAverage::new(&model.vs, cfg.train.weight_ema_decay));
    if averaged && opts.resume {
        load_vars(&mut model.vs, &out.join(RAW_POLICY_FILE))?;
    }
    if !opts.resume {
        // Made and written once the config, the statistics and a fine-tune's weights are known to fit, so a
        // refused run leaves --out as it was (or absent).
        std::fs::create_dir_all(out).map_err(|e| PolicyError::io(out, e))?;
        if vq_dir != *out {
            std::fs::copy(vq_dir.join(VQ_FILE), out.join(VQ_FILE)).map_err(|e| PolicyError::io(out.join(VQ_FILE), e))?;
        }
        save_config(out, &cfg)?;
        norms.save(out)?;
    }
    let batch = opts.batch.unwrap_or(cfg.train.policy_batch);
    let eval_every = opts.eval_every.unwrap_or(cfg.train.eval_every).max(1);
    let sparse = cfg.stage2.ctrl_dim.is_some();
    let start = state.step;
    let pb = progress(opts, start, "policy");
    let t0 = Instant::now();
    let wall0 = state.wall_s;
    let mut losses = Vec::new();
    let mut running = f64::NAN;
    for step in start..opts.steps {
        let mut rng = step_rng(opts.seed ^ 0x5157, step);
        tch::manual_seed((opts.seed as i64).wrapping_add(step as i64));
        let b = data::stage2_batch(&train, batch, cfg.stage2.block_size, cfg.vq.code_dim, sparse, &mut rng, dev)?;
        let l = model.losses(&b, None, None, true);
        opt.zero_grad();
        l.total.backward();
        opt.clip_grad_norm(cfg.train.policy_clip);
        opt.lr = cfg.train.lr_at(step);
        opt.step();
        if let Some(avg) = average.as_mut() {
            avg.update();
        }
        let v = scalar(&l.total);
        if !v.is_finite() {
            return Err(PolicyError::Data(format!("policy: training loss became {v} at step {step}")));
        }
        losses.push(v);
        running = if running.is_nan() { v } else { 0.95 * running + 0.05 * v };
        pb.set_message(format!("loss {running:.4} (diff {:.4} pose {:.4} root {:.4})", scalar(&l.diff), scalar(&l.pose), scalar(&l.root)));
        pb.inc(1);
        let done = step + 1;
        heartbeat(opts, "policy", done, start, &t0, running);
        if done % 10 == 0 || done == opts.steps {
            state.train_loss.push((done, running));
        }
        if done % eval_every == 0 || done == opts.steps {
            // The held-out figures are of the weights the run ships: the average where there is one.
            let held = match average.as_mut() {
                Some(avg) => avg.with_average(|| stage2_eval(&model, &test, &cfg, dev)),
                None => stage2_eval(&model, &test, &cfg, dev),
            };
            if let Some((h, d, p, r)) = held {
                state.held_out.push((done, h));
                state.last_components = vec![("diff".into(), d), ("pose".into(), p), ("root".into(), r)];
                note(&pb, opts, format!("policy step {done}: train {running:.4}  held-out {h:.4} (diff {d:.4}, pose {p:.4}, root {r:.4})"));
            }
            state.step = done;
            state.wall_s = wall0 + t0.elapsed().as_secs_f64();
            match average.as_mut() {
                Some(avg) => {
                    save_vars(&model.vs, &out.join(RAW_POLICY_FILE))?;
                    avg.with_average(|| save_vars(&model.vs, &out.join(POLICY_FILE)))?;
                }
                None => save_vars(&model.vs, &out.join(POLICY_FILE))?,
            }
            opt.save(&out.join("policy.optim.safetensors"))?;
            state.save(out)?;
        }
    }
    pb.finish_and_clear();
    let (first_loss, last_loss) = window_means(&losses);
    Ok(TrainSummary { state, params: trainable_params(&model.vs), first_loss, last_loss })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::synthetic_bout;

    #[test]
    fn a_log_gets_a_progress_line_every_n_steps_with_the_time_left() {
        // Resumed at 1000, 100 steps in 50 s: 0.5 s a step, 900 steps (7 min 30 s) to go.
        let line = heartbeat_line("policy", 1100, 2000, 1000, 50.0, 0.4123, 50).unwrap();
        assert_eq!(line, "policy step 1100/2000: loss 0.4123, 0.50 s/step, about 7m30s left");
        assert!(heartbeat_line("policy", 1125, 2000, 1000, 50.0, 0.4, 50).is_none(), "off the interval");
        assert!(heartbeat_line("policy", 2000, 2000, 1000, 50.0, 0.4, 50).is_none(), "the last step has its summary");
        assert!(heartbeat_line("policy", 1100, 2000, 1000, 50.0, 0.4, 0).is_none(), "0 turns it off");
        assert!(heartbeat_line("policy", 1000, 2000, 1000, 0.0, 0.4, 50).is_none(), "no pace before a step is done");
    }

    fn one_bout() -> Dataset {
        let mut ds = Dataset::default();
        ds.add_bout("synthetic", &synthetic_bout(120, 30.0), 30.0).unwrap();
        ds
    }

    #[test]
    fn tiny_preset_overfits_one_bout_and_resumes() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        crate::set_threads(2);
        let ds = one_bout();
        let dir = tempfile::tempdir().unwrap();
        let mut cfg = PolicyConfig::tiny();
        cfg.train.lr = 3e-3;
        let mut o = TrainOptions::new(dir.path(), 400);
        o.device = Device::Cpu;
        o.eval_every = Some(200);
        let s1 = train_vqvae(&cfg, &ds, &o).unwrap();
        eprintln!("vq: first {:.4} last {:.4} held {:?}", s1.first_loss, s1.last_loss, s1.state.held_out);
        assert!(s1.last_loss * 10.0 < s1.first_loss, "VQ loss {} → {}", s1.first_loss, s1.last_loss);

        let mut o2 = TrainOptions::new(dir.path(), 400);
        o2.device = Device::Cpu;
        o2.eval_every = Some(200);
        let s2 = train_policy(&cfg, &ds, &o2).unwrap();
        eprintln!("policy: first {:.4} last {:.4} held {:?}", s2.first_loss, s2.last_loss, s2.state.held_out);
        assert!(s2.last_loss * 10.0 < s2.first_loss, "policy loss {} → {}", s2.first_loss, s2.last_loss);

        // Resume: 10 more steps from the checkpoint continue the same run.
        let mut o3 = o2.clone();
        o3.steps = 410;
        o3.resume = true;
        let s3 = train_policy(&cfg, &ds, &o3).unwrap();
        assert_eq!(s3.state.step, 410);
        assert!(s3.state.held_out.len() > s2.state.held_out.len());

        // A fine-tune starts from the trained weights (its first losses are the trained model's, not a
        // random one's), counts its own steps and keeps the statistics the weights learned on.
        let tuned = tempfile::tempdir().unwrap();
        let mut o4 = TrainOptions::new(tuned.path(), 5);
        o4.device = Device::Cpu;
        o4.init = Some(dir.path().to_path_buf());
        let s4 = train_policy(&cfg, &ds, &o4).unwrap();
        assert_eq!(s4.state.step, 5);
        assert!(s4.first_loss * 5.0 < s2.first_loss, "fine-tune starts at {} (random weights: {})", s4.first_loss, s2.first_loss);
        for f in ["pose_series.npy", "oppo_pose.npy", "root_info.npy", VQ_FILE] {
            let same = std::fs::read(dir.path().join(f)).unwrap() == std::fs::read(tuned.path().join(f)).unwrap();
            assert!(same, "{f} differs from the initial model's");
        }
        // A fine-tune of one layer moves that layer alone; a prefix that names nothing is refused before
        // anything is written.
        let part = tempfile::tempdir().unwrap();
        let mut only = cfg.clone();
        only.train.train_only = Some("network.embed_oppo".into());
        let mut o6 = TrainOptions::new(part.path().join("one-layer"), 5);
        o6.device = Device::Cpu;
        o6.init = Some(dir.path().to_path_buf());
        train_policy(&only, &ds, &o6).unwrap();
        let weights = |d: &Path| Tensor::read_safetensors(d.join(POLICY_FILE)).unwrap();
        let before: std::collections::HashMap<String, Tensor> = weights(dir.path()).into_iter().collect();
        let mut moved = Vec::new();
        for (name, t) in weights(&part.path().join("one-layer")) {
            if !t.equal(&before[&name]) {
                moved.push(name);
            }
        }
        moved.sort();
        assert_eq!(moved, ["network.embed_oppo.bias", "network.embed_oppo.weight"]);
        only.train.train_only = Some("network.no_such_layer".into());
        o6.out = part.path().join("refused");
        let e = train_policy(&only, &ds, &o6).err().unwrap().to_string();
        assert!(e.contains("train.train_only") && e.contains("no_such_layer") && e.contains("network."), "{e}");
        assert!(!o6.out.exists(), "a refused fine-tune made its folder");
        // Networks the weights do not fit, and a resume that would also load its own, are refused.
        let mut ring = cfg.clone();
        ring.stage2.ring_condition = true;
        let other = tempfile::tempdir().unwrap();
        let mut o5 = TrainOptions::new(other.path().join("fine-tune"), 5);
        o5.device = Device::Cpu;
        o5.init = Some(dir.path().to_path_buf());
        let e = train_policy(&ring, &ds, &o5).err().unwrap().to_string();
        assert!(e.contains("policy.safetensors") && e.contains("lacks"), "{e}");
        assert!(!other.path().join("fine-tune").exists(), "a refused fine-tune made its folder");
        o5.resume = true;
        let e = train_policy(&cfg, &ds, &o5).err().unwrap().to_string();
        assert!(e.contains("resume and init"), "{e}");
    }

    #[test]
    fn a_weight_average_ships_as_the_model_and_a_seed_gives_one_run_bit_for_bit() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        crate::set_threads(2);
        let ds = one_bout();
        let mut cfg = PolicyConfig::tiny();
        cfg.train.lr = 3e-3;
        cfg.train.weight_ema_decay = 0.9;
        let run = |steps: &[usize]| {
            let dir = tempfile::tempdir().unwrap();
            let mut o = TrainOptions::new(dir.path(), 20);
            o.device = Device::Cpu;
            o.eval_every = Some(10);
            train_vqvae(&cfg, &ds, &o).unwrap();
            for (i, &n) in steps.iter().enumerate() {
                o.steps = n;
                o.resume = i > 0;
                train_policy(&cfg, &ds, &o).unwrap();
            }
            dir
        };
        let whole = run(&[20]);
        let resumed = run(&[10, 20]);
        let read = |d: &tempfile::TempDir, f: &str| std::fs::read(d.path().join(f)).unwrap();
        let same_raw = read(&whole, RAW_POLICY_FILE) == read(&resumed, RAW_POLICY_FILE);
        let same_avg = read(&whole, POLICY_FILE) == read(&resumed, POLICY_FILE);
        assert!(same_raw && same_avg, "resumed: the live weights the same {same_raw}, the average the same {same_avg}");
        // The shipped weights are the average, not the last step's, and they load as a policy.
        let avg = Tensor::read_safetensors(whole.path().join(POLICY_FILE)).unwrap();
        let raw: std::collections::HashMap<String, Tensor> =
            Tensor::read_safetensors(whole.path().join(RAW_POLICY_FILE)).unwrap().into_iter().collect();
        let moved: f64 = avg.iter().map(|(n, t)| f64::try_from((t - &raw[n]).abs().sum(tch::Kind::Double)).unwrap()).sum();
        assert!(moved > 1e-3, "average equals the live weights ({moved})");
        crate::policy::Policy::load(whole.path(), Device::Cpu).unwrap();
        // Another seed starts from other weights.
        let other = tempfile::tempdir().unwrap();
        let mut o = TrainOptions::new(other.path(), 1);
        o.device = Device::Cpu;
        o.seed = 1;
        o.vq_dir = Some(whole.path().to_path_buf());
        train_policy(&cfg, &ds, &o).unwrap();
        let seed0 = tempfile::tempdir().unwrap();
        let mut o0 = o.clone();
        o0.out = seed0.path().to_path_buf();
        o0.seed = 0;
        train_policy(&cfg, &ds, &o0).unwrap();
        assert!(read(&other, RAW_POLICY_FILE) != read(&seed0, RAW_POLICY_FILE), "seeds 0 and 1 gave the same weights");
        // Turning the average off for a fine-tune of it ships its last step again (one file).
        let tuned = tempfile::tempdir().unwrap();
        let mut plain = cfg.clone();
        plain.train.weight_ema_decay = 0.0;
        let mut o = TrainOptions::new(tuned.path(), 2);
        o.device = Device::Cpu;
        o.init = Some(whole.path().to_path_buf());
        train_policy(&plain, &ds, &o).unwrap();
        assert!(!tuned.path().join(RAW_POLICY_FILE).exists());
        let mut bad = cfg.clone();
        bad.train.weight_ema_decay = 1.0;
        assert!(bad.validate().unwrap_err().to_string().contains("weight_ema_decay"));
        // A refused run makes no folder.
        let mut o = TrainOptions::new(tuned.path().join("refused"), 2);
        o.device = Device::Cpu;
        o.vq_dir = Some(whole.path().to_path_buf());
        let e = train_policy(&bad, &ds, &o).unwrap_err().to_string();
        assert!(e.contains("weight_ema_decay"), "{e}");
        assert!(!tuned.path().join("refused").exists(), "a refused run left its folder");
        // The training loop steps at the schedule's rate: with the rate at 0 from the second step on, a
        // second step leaves the weights as the first left them (AdamW's decay is lr·wd, so 0 as well),
        // while a constant rate moves them.
        let steps = |c: &PolicyConfig, n: usize| {
            let d = tempfile::tempdir().unwrap();
            let mut o = TrainOptions::new(d.path(), n);
            o.device = Device::Cpu;
            o.vq_dir = Some(whole.path().to_path_buf());
            train_policy(c, &ds, &o).unwrap();
            read(&d, POLICY_FILE)
        };
        let mut cosine = plain.clone();
        cosine.train.lr_cosine_steps = 1;
        cosine.train.lr_final = 0.0;
        assert!(steps(&cosine, 2) == steps(&cosine, 1), "a step at rate 0 moved the weights");
        assert!(steps(&plain, 2) != steps(&plain, 1), "a constant rate left the weights still");
    }
}

#[cfg(test)]
mod policy_tests {
    use super::*;
    use crate::checkpoint::CONFIG_FILE;
    use crate::policy::Policy;
    use crate::testutil::synthetic_bout;

    #[test]
    fn trained_checkpoint_generates_and_bad_checkpoints_fail_clearly() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        crate::set_threads(2);
        let mut ds = Dataset::default();
        let bout = synthetic_bout(300, 30.0);
        ds.add_bout("synthetic", &bout, 30.0).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let cfg = PolicyConfig::tiny();
        let mut o = TrainOptions::new(dir.path(), 30);
        o.device = Device::Cpu;
        train_vqvae(&cfg, &ds, &o).unwrap();
        train_policy(&cfg, &ds, &o).unwrap();

        let p = Policy::load(dir.path(), Device::Cpu).unwrap();
        let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
        let (ga, gb) = p.two_agent(&a[..4], &b[..4], 120).unwrap();
        assert_eq!((ga.len(), gb.len()), (124, 124));
        assert!(ga.iter().chain(&gb).all(|q| q.check_values("gen").is_ok()));
        let r = p.reactive(&a[..60], &b[..60]).unwrap();
        assert_eq!(r.len(), 60);
        // act() appends 4 frames and one latent, the latent list stays capped.
        let (mut ha, hb) = p.start(&a[..4], &b[..4]).unwrap();
        for _ in 0..(cfg.stage2.block_size + 3) {
            p.act(&mut ha, &hb).unwrap();
        }
        assert_eq!(ha.len(), 4 + 4 * (cfg.stage2.block_size + 3));
        assert_eq!(ha.latents.len(), cfg.stage2.block_size);

        // Wrong feature sizes.
        let e = p.predict_raw(1, 2, &[0.0; 10], &[], &[], &[]).unwrap_err().to_string();
        assert!(e.contains("latents"), "{e}");

        // Missing checkpoint file.
        let bad = tempfile::tempdir().unwrap();
        let e = Policy::load(&bad.path().join("nope"), Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("nope"), "{e}");
        for f in [CONFIG_FILE, VQ_FILE, POLICY_FILE, "pose_series.npy", "oppo_pose.npy", "root_info.npy", "ctrl_info.npy"] {
            std::fs::copy(dir.path().join(f), bad.path().join(f)).unwrap();
        }
        Policy::load(bad.path(), Device::Cpu).unwrap();
        std::fs::remove_file(bad.path().join(POLICY_FILE)).unwrap();
        let e = Policy::load(bad.path(), Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("policy.safetensors") && e.contains("no such"), "{e}");
        // Corrupt checkpoint.
        std::fs::write(bad.path().join(POLICY_FILE), b"garbage, not safetensors").unwrap();
        let e = Policy::load(bad.path(), Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("policy.safetensors") && e.contains("corrupt"), "{e}");
        // Config that does not match the weights.
        std::fs::copy(dir.path().join(POLICY_FILE), bad.path().join(POLICY_FILE)).unwrap();
        let mut c2 = cfg.clone();
        c2.stage2.decoder.ff *= 2;
        std::fs::write(bad.path().join(CONFIG_FILE), c2.to_json()).unwrap();
        let e = Policy::load(bad.path(), Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("does not match config.json") && e.contains("linear1"), "{e}");
        // Wrong feature size in the normalisation statistics.
        std::fs::write(bad.path().join(CONFIG_FILE), cfg.to_json()).unwrap();
        std::fs::copy(dir.path().join("root_info.npy"), bad.path().join("oppo_pose.npy")).unwrap();
        let e = Policy::load(bad.path(), Device::Cpu).err().unwrap().to_string();
        assert!(e.contains("oppo_pose.npy") && e.contains("252"), "{e}");
    }
}

/// Both stages of a config trained briefly on one synthetic bout, for the tests below.
#[cfg(test)]
pub(crate) mod test_support {
    use super::*;
    use crate::testutil::synthetic_bout;
    use ringside_motion::formats::bout::Bout;

    /// Trains `cfg` for `steps` steps of each stage on one synthetic bout of `frames` frames (CPU), in a
    /// temporary model directory; returns the directory, the bout and the stage-2 summary.
    pub fn train_tiny(cfg: &PolicyConfig, frames: usize, steps: usize) -> (tempfile::TempDir, Bout, TrainSummary) {
        crate::set_threads(2);
        let mut ds = Dataset::default();
        let bout = synthetic_bout(frames, 30.0);
        ds.add_bout("synthetic", &bout, 30.0).unwrap();
        assert!(ds.train.iter().all(|s| s.ring.len() == s.len()));
        let dir = tempfile::tempdir().unwrap();
        let mut o = TrainOptions::new(dir.path(), steps);
        o.device = Device::Cpu;
        train_vqvae(cfg, &ds, &o).unwrap();
        let s = train_policy(cfg, &ds, &o).unwrap();
        (dir, bout, s)
    }

    /// [`train_tiny`] on 240 frames, checked: the loss fell, the model loads, and a 20-frame two-agent run
    /// from the bout's first frames is finite.
    pub fn trained_policy(cfg: &PolicyConfig, steps: usize) -> (tempfile::TempDir, Bout, crate::policy::Policy) {
        let (dir, bout, s) = train_tiny(cfg, 240, steps);
        assert!(s.last_loss.is_finite() && s.last_loss < s.first_loss, "{} -> {}", s.first_loss, s.last_loss);
        let p = crate::policy::Policy::load(dir.path(), Device::Cpu).unwrap();
        let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
        let (ga, _) = p.two_agent(&a[..4], &b[..4], 20).unwrap();
        assert!(ga.iter().all(|q| q.check_values("gen").is_ok()));
        (dir, bout, p)
    }
}

#[cfg(test)]
mod sparse_tests {
    use super::*;
    use crate::policy::Policy;
    use super::test_support::train_tiny;

    #[test]
    fn sparse_control_variant_trains_and_follows_signals_in_reactive_mode() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let (dir, bout, s) = train_tiny(&PolicyConfig::tiny().with_sparse(), 240, 20);
        assert!(s.last_loss.is_finite());
        let p = Policy::load(dir.path(), Device::Cpu).unwrap();
        let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
        let r = p.reactive(&a[..40], &b[..40]).unwrap();
        assert_eq!(r.len(), 40);
        // Without signals the sparse model refuses clearly.
        let (ha, hb) = p.start(&a[..4], &b[..4]).unwrap();
        let e = p.predict_batch(&[(&ha, &hb)]).unwrap_err().to_string();
        assert!(e.contains("control signals"), "{e}");
    }
}

#[cfg(test)]
mod ring_tests {
    use super::*;
    use crate::policy::Policy;
    use super::test_support::train_tiny;
    use ringside_motion::features::{AGENT_DIM, OPPONENT_DIM, RING_DIM, ROOT_INFO_DIM};

    #[test]
    fn ring_conditioned_model_with_history_noise_trains_and_uses_the_ring() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.stage2.ring_condition = true;
        cfg.train.history_noise = 0.05;
        let (dir, bout, s) = train_tiny(&cfg, 240, 30);
        assert!(s.last_loss.is_finite() && s.last_loss < s.first_loss, "{} -> {}", s.first_loss, s.last_loss);
        let p = Policy::load(dir.path(), Device::Cpu).unwrap();
        assert!(p.cfg.stage2.ring_condition && p.cfg.train.history_noise == 0.05);
        let (a, b) = (&bout.fighters[0].poses, &bout.fighters[1].poses);
        let (ga, _) = p.two_agent(&a[..4], &b[..4], 40).unwrap();
        assert_eq!(ga.len(), 44);

        // The ring input reaches the network: other ropes, other latents (same noise, same everything else).
        let code = p.cfg.vq.code_dim;
        let lat: Vec<f32> = (0..code).map(|i| (i as f32 * 0.37).sin()).collect();
        let (oppo, pose, root) = (vec![0.1f32; OPPONENT_DIM], vec![0.0f32; 4 * AGENT_DIM], vec![0.0f32; 4 * ROOT_INFO_DIM]);
        let run = |ring: &[f32]| {
            tch::manual_seed(7);
            p.predict_raw_with(1, 1, &lat, &oppo, &pose, &root, None, Some(ring)).unwrap().pop().unwrap().latent
        };
        let near = run(&[0.0, 0.1, 0.05, 0.0, 1.0]);
        assert_eq!(near, run(&[0.0, 0.1, 0.05, 0.0, 1.0]));
        assert_ne!(near, run(&[0.0, -0.9, 0.9, 0.0, -1.0]));
        // Without the ring, or with the wrong size, the model refuses clearly.
        let e = p.predict_raw(1, 1, &lat, &oppo, &pose, &root).unwrap_err().to_string();
        assert!(e.contains("ring"), "{e}");
        let e = p.predict_raw_with(1, 1, &lat, &oppo, &pose, &root, None, Some(&[0.0; RING_DIM - 1])).unwrap_err().to_string();
        assert!(e.contains("ring features"), "{e}");
    }
}

#[cfg(test)]
mod head_tests {
    use super::*;
    use super::test_support::trained_policy;
    use tch::Kind;

    #[test]
    fn the_nonlinear_head_trains_samples_step_by_step_and_is_not_affine() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.stage2.head_blocks = 2;
        let (_dir, _, p) = trained_policy(&cfg, 40);
        assert!(!p.stage2.network.head_is_affine() && !p.fused && !p.collapsed);
        // Affine maps satisfy f(x + y) − f(x) − f(y) + f(0) = 0; this head does not (after training, its
        // zero-initialised blocks have moved).
        let code = cfg.vq.code_dim as i64;
        let d = cfg.stage2.condition.d_model as i64;
        let net = &p.stage2.network;
        tch::no_grad(|| {
            let c = Tensor::randn([1, 1, d], (Kind::Float, Device::Cpu));
            let x = Tensor::randn([1, 1, code], (Kind::Float, Device::Cpu)) * 3.0;
            let y = Tensor::randn([1, 1, code], (Kind::Float, Device::Cpu)) * 3.0;
            let f = |v: &Tensor| net.head_with_temb(v, &c);
            let r = f(&(&x + &y)) - f(&x) - f(&y) + f(&x.zeros_like());
            let r = f64::try_from(r.abs().max()).unwrap();
            assert!(r > 1e-5, "residual {r}");
        });
    }
}

#[cfg(test)]
mod residual_tests {
    use super::*;
    use super::test_support::trained_policy;
    use crate::policy::Policy;
    use ringside_motion::features::{AGENT_DIM, OPPONENT_DIM, ROOT_INFO_DIM};
    use tch::Kind;

    #[test]
    fn the_residual_head_samples_its_mean_plus_a_scaled_residual() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.stage2.residual_head = true;
        let (_dir, _, mut p) = trained_policy(&cfg, 40);
        assert!(p.cfg.stage2.residual_head && p.stage2.network.mean_head.is_some());

        let code = p.cfg.vq.code_dim;
        let lat: Vec<f32> = (0..code).map(|i| (i as f32 * 0.37).sin()).collect();
        let (oppo, pose, root) = (vec![0.1f32; OPPONENT_DIM], vec![0.0f32; 4 * AGENT_DIM], vec![0.0f32; 4 * ROOT_INFO_DIM]);
        // The mean head's output for this condition, computed directly.
        let mean: Vec<f32> = tch::no_grad(|| {
            let l = Tensor::from_slice(&lat).view([1, 1, code as i64]);
            let o = Tensor::from_slice(&oppo).view([1, 1, OPPONENT_DIM as i64]);
            let c = p.stage2.network.condition(&l, &o, None, None, None, false);
            Vec::<f32>::try_from(p.stage2.network.mean(&c).unwrap().flatten(0, -1).to_kind(Kind::Float)).unwrap()
        });
        let sample = |p: &Policy, seed: i64| {
            tch::manual_seed(seed);
            p.predict_raw(1, 1, &lat, &oppo, &pose, &root).unwrap().pop().unwrap().latent
        };
        let gap = |x: &[f32], y: &[f32]| x.iter().zip(y).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
        // Scale 1: draws differ with the noise and sit around the mean.
        let (s1, s2) = (sample(&p, 1), sample(&p, 2));
        assert!(gap(&s1, &s2) > 1e-4, "the residual does not depend on the noise");
        assert!(gap(&s1, &mean) > 1e-4);
        // Scale 0: the mean head alone, whatever the noise.
        p.stage2.residual_scale = 0.0;
        let (z1, z2) = (sample(&p, 1), sample(&p, 2));
        assert!(gap(&z1, &mean) < 1e-5 && gap(&z2, &mean) < 1e-5, "{} {}", gap(&z1, &mean), gap(&z2, &mean));
        // Half: halfway between the mean and the full draw of the same noise.
        p.stage2.residual_scale = 0.5;
        let h1 = sample(&p, 1);
        let mid: Vec<f32> = s1.iter().zip(&mean).map(|(s, m)| 0.5 * (s + m)).collect();
        assert!(gap(&h1, &mid) < 1e-4, "{}", gap(&h1, &mid));
    }

    #[test]
    fn residual_and_regression_heads_exclude_each_other() {
        let mut cfg = PolicyConfig::tiny();
        cfg.stage2.residual_head = true;
        cfg.stage2.regression_head = true;
        assert!(cfg.validate().unwrap_err().to_string().contains("residual_head"));
        cfg.stage2.regression_head = false;
        cfg.stage2.residual_scale = f64::NAN;
        assert!(cfg.validate().unwrap_err().to_string().contains("residual_scale"));
    }
}

#[cfg(test)]
mod decode_sample_tests {
    use super::*;
    use super::test_support::trained_policy;
    use crate::data;
    use crate::model::Stage2Model;

    #[test]
    fn training_on_sampled_latents_decodes_the_sampler_output_and_trains() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.train.decode_samples = true;
        let (_dir, bout, p) = trained_policy(&cfg, 40);
        assert!(p.cfg.train.decode_samples && p.stage2.decode_samples);

        // The same weights, batch, t and noise: the pose loss differs only because the decoder reads the
        // sampler's latent instead of x̂0, and the diffusion loss is the same.
        let mut ds = Dataset::default();
        ds.add_bout("synthetic", &bout, 30.0).unwrap();
        let mut seqs = data::normalise(&ds.train, &p.norms);
        data::attach_latents(&mut seqs, &p.vq.net, Device::Cpu);
        let mut rng = step_rng(3, 0);
        let batch = data::stage2_batch(&seqs, 4, cfg.stage2.block_size, cfg.vq.code_dim, false, &mut rng, Device::Cpu).unwrap();
        let n = batch.latents.size()[0];
        let t = Tensor::from_slice(&vec![500i64; n as usize]);
        let noise = batch.latents.narrow(1, 1, batch.latents.size()[1] - 1).randn_like();
        let mut plain = Stage2Model::new(&p.cfg, Device::Cpu);
        plain.vs.copy(&p.stage2.vs).unwrap();
        plain.decode_samples = false;
        let (with, without) = tch::no_grad(|| {
            // Evaluation mode (no dropout, no history noise): only the decoder's latent differs.
            tch::manual_seed(11);
            let w = p.stage2.losses(&batch, Some(&t), Some(&noise), false);
            tch::manual_seed(11);
            let o = plain.losses(&batch, Some(&t), Some(&noise), false);
            ((scalar(&w.diff), scalar(&w.pose)), (scalar(&o.diff), scalar(&o.pose)))
        });
        assert!([with.0, with.1, without.0, without.1].iter().all(|v| v.is_finite()), "{with:?} {without:?}");
        assert!((with.0 - without.0).abs() < 1e-6, "diffusion terms {} vs {}", with.0, without.0);
        assert!((with.1 - without.1).abs() > 1e-6, "pose terms equal: {} and {}", with.1, without.1);

        // What training decodes is what inference samples: the same condition and noise, the same latent.
        let d = cfg.stage2.condition.d_model as i64;
        let code = cfg.vq.code_dim as i64;
        let cond = Tensor::randn([1, 1, d], (tch::Kind::Float, Device::Cpu));
        let sampler = p.stage2.sampler;
        let (trained, inferred) = tch::no_grad(|| {
            tch::manual_seed(5);
            let a = p.stage2.sample(sampler, &cond, None);
            tch::manual_seed(5);
            (a, p.sample_latent(&cond, 1, code, None))
        });
        let e = f64::try_from((&trained - &inferred).abs().max()).unwrap();
        assert!(e < 1e-4, "training's sample differs from inference's by {e}");
    }
}

#[cfg(test)]
mod scheduled_sampling_tests {
    use super::*;
    use super::test_support::trained_policy;
    use crate::data;

    fn max_abs(a: &Tensor, b: &Tensor) -> f64 {
        f64::try_from((a - b).abs().max()).unwrap()
    }

    #[test]
    fn own_chunks_keep_the_first_and_replace_the_rest_by_one_step_predictions() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let mut cfg = PolicyConfig::tiny();
        cfg.train.scheduled_sampling = 0.5;
        let (_dir, bout, p) = trained_policy(&cfg, 30);
        assert_eq!(p.cfg.train.scheduled_sampling, 0.5);
        let mut ds = Dataset::default();
        ds.add_bout("synthetic", &bout, 30.0).unwrap();
        let mut seqs = data::normalise(&ds.train, &p.norms);
        data::attach_latents(&mut seqs, &p.vq.net, Device::Cpu);
        let mut rng = step_rng(5, 0);
        let b = data::stage2_batch(&seqs, 4, cfg.stage2.block_size, cfg.vq.code_dim, false, &mut rng, Device::Cpu).unwrap();
        let (bs, lw, _) = b.latents.size3().unwrap();
        let l = lw - 1;
        let lat = b.latents.narrow(1, 0, l);
        let pose = b.pose.narrow(1, 0, 4 * l);
        let dim = pose.size()[2];

        // Share 0: the data's history, untouched.
        let data_history = (lat.shallow_clone(), b.pose.narrow(1, 0, 4 * l).reshape([bs * l, 4, -1]), b.root.narrow(1, 0, 4 * l).reshape([bs * l, 4, -1]));
        let (z0, p0, _) = tch::no_grad(|| p.stage2.with_own_chunks(&b, &data_history, 0.0));
        assert_eq!(max_abs(&z0, &lat), 0.0);
        assert_eq!(max_abs(&p0.reshape([bs, 4 * l, dim]), &pose), 0.0);

        // Share 1: chunk 0 stays, every later real chunk is what the position before it predicts, drawn as
        // inference draws it (the same noise gives the same latent).
        tch::manual_seed(21);
        let (z1, p1, r1) = tch::no_grad(|| p.stage2.with_own_chunks(&b, &data_history, 1.0));
        tch::manual_seed(21);
        let predicted = tch::no_grad(|| p.stage2.sample(p.stage2.sampler, &p.stage2.condition(&b, &lat, false), None));
        assert_eq!(max_abs(&z1.narrow(1, 0, 1), &lat.narrow(1, 0, 1)), 0.0);
        let valid = b.mask.narrow(1, 0, l);
        let both = (valid.narrow(1, 1, l - 1) * valid.narrow(1, 0, l - 1)).unsqueeze(-1);
        assert!(f64::try_from(both.sum(tch::Kind::Float)).unwrap() > 0.0, "no chunk to replace");
        let replaced = (z1.narrow(1, 1, l - 1) - predicted.narrow(1, 0, l - 1)) * &both;
        assert!(f64::try_from(replaced.abs().max()).unwrap() < 1e-5);
        let moved = (z1.narrow(1, 1, l - 1) - lat.narrow(1, 1, l - 1)).abs() * &both;
        assert!(f64::try_from(moved.max()).unwrap() > 1e-3, "the predicted latents equal the data's");
        let frames = p1.reshape([bs, l, 4 * dim]);
        let data_frames = pose.reshape([bs, l, 4 * dim]);
        assert_eq!(max_abs(&frames.narrow(1, 0, 1), &data_frames.narrow(1, 0, 1)), 0.0);
        let moved = (frames.narrow(1, 1, l - 1) - data_frames.narrow(1, 1, l - 1)).abs() * &both;
        assert!(f64::try_from(moved.max()).unwrap() > 1e-3, "the decoded frames equal the data's");

        // A second pass predicts from the first pass's chunks: chunk 1 follows from the data's chunk 0 in
        // both passes (the same noise, the same latent), chunk 2 from a predicted chunk 1, so it moves.
        tch::manual_seed(21);
        let twice = tch::no_grad(|| p.stage2.with_own_chunks(&b, &(z1.shallow_clone(), p1.shallow_clone(), r1), 1.0));
        tch::manual_seed(21);
        let once = tch::no_grad(|| p.stage2.with_own_chunks(&b, &data_history, 1.0));
        assert!(l >= 3, "the window has {l} chunks");
        let at = |z: &Tensor, c: i64| z.narrow(1, c, 1) * valid.narrow(1, c, 1).unsqueeze(-1) * valid.narrow(1, c - 1, 1).unsqueeze(-1);
        assert!(max_abs(&at(&twice.0, 1), &at(&once.0, 1)) < 1e-5);
        assert!(max_abs(&at(&twice.0, 2), &at(&once.0, 2)) > 1e-4, "the second pass did not compound");
    }

    #[test]
    fn a_share_outside_zero_to_one_is_refused() {
        let mut cfg = PolicyConfig::tiny();
        for bad in [-0.1, 1.5, f64::NAN] {
            cfg.train.scheduled_sampling = bad;
            assert!(cfg.validate().unwrap_err().to_string().contains("train.scheduled_sampling"), "{bad}");
        }
    }
}
