//! Inference (spec §5): a loaded model, `act(own, opponent) -> next 4 frames`, batched prediction, and the
//! reactive, two-agent and long-term generation loops.

use std::path::Path;

use ringside_motion::features::{ring_feature, AgentFeature, AGENT_DIM, OPPONENT_DIM, RING_DIM, RING_HALF_SIDE_M, ROOT_INFO_DIM, SPARSE_DIM};
use ringside_motion::normalize::Normalizer;
use ringside_motion::root::root_frame;
use ringside_motion::skeleton::Skeleton;
use ringside_motion::Pose;
use tch::{Device, Kind, Tensor};

use crate::checkpoint::{load_config, load_vars, POLICY_FILE, VQ_FILE};
use crate::condition::FusedHead;
use crate::config::PolicyConfig;
use crate::data::Norms;
use crate::query::{Control, LatentChoice, Query};
use crate::diffusion::Sampler;
use crate::error::{PolicyError, Result};
use crate::history::History;
use crate::model::{Stage2Model, VqModel};

/// The result of one policy step for one fighter.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// De-normalised agent features of the next 4 frames.
    pub features: [AgentFeature; 4],
    /// The new latent Z̃_f (appended to the history on commit).
    pub latent: Vec<f32>,
}

/// A trained Ready-to-React model ready to act: both stages, their statistics and the inference settings.
pub struct Policy {
    /// The model's configuration.
    pub cfg: PolicyConfig,
    /// Stage 1, whose decoder and codebook give the latent space.
    pub vq: VqModel,
    /// Stage 2, the networks that act.
    pub stage2: Stage2Model,
    /// Normalisation statistics of the features.
    pub norms: Norms,
    /// Where the networks run.
    pub device: Device,
    /// How DDIM picks its timesteps.
    pub sampler: Sampler,
    /// Use the head folded into one affine map at inference (exact up to rounding).
    pub fused: bool,
    /// Fold the whole η = 0 DDIM chain into z = ε·M + P·BN + k (exact in real arithmetic, because the head is
    /// affine in x_t and every DDIM step is affine in x_t and x̂0). `false` runs the steps one by one.
    pub collapsed: bool,
    collapsed_maps: Option<(Tensor, Tensor, Tensor)>,
    fused_head: FusedHead,
    /// temb(t) for the sampler's timesteps, in order.
    temb: Vec<(usize, Tensor)>,
    /// Normalisation statistics as tensors (mean, std) for pose, oppo, root.
    stats: [(Tensor, Tensor); 3],
    /// Per-dimension mean and spread of the VQ codebook: the unit of a latent action (a latent of an
    /// environment's action is `mean + a·std`, a residual `a·std`).
    pub latent_norm: Normalizer,
}

fn stat_tensors(n: &Normalizer, dev: Device) -> (Tensor, Tensor) {
    (Tensor::from_slice(&n.mean).to_device(dev), Tensor::from_slice(&n.std).to_device(dev))
}

impl Policy {
    /// Loads a model directory written by training (config.json, vqvae/policy safetensors, norms).
    pub fn load(dir: &Path, device: Device) -> Result<Policy> {
        if !dir.is_dir() {
            return Err(PolicyError::checkpoint(dir, "no such model directory"));
        }
        let cfg = load_config(dir)?;
        let mut vq = VqModel::new(&cfg, device);
        load_vars(&mut vq.vs, &dir.join(VQ_FILE))?;
        let mut stage2 = Stage2Model::new(&cfg, device);
        load_vars(&mut stage2.vs, &dir.join(POLICY_FILE))?;
        let norms = Norms::load(dir)?;
        Ok(Self::from_parts(cfg, vq, stage2, norms, device))
    }

    /// A policy from in-memory models (random weights for benchmarks and tests).
    pub fn from_parts(cfg: PolicyConfig, vq: VqModel, stage2: Stage2Model, norms: Norms, device: Device) -> Policy {
        let fused_head = stage2.network.fused_head();
        let stats = [stat_tensors(&norms.pose, device), stat_tensors(&norms.oppo, device), stat_tensors(&norms.root, device)];
        let sampler = Sampler::of(cfg.stage2.sampler, cfg.stage2.sample_steps);
        // Folding the head or the DDIM chain is exact only for the affine head.
        let affine = stage2.network.head_is_affine();
        let mut p = Policy {
            cfg,
            vq,
            stage2,
            norms,
            device,
            sampler,
            fused: affine,
            collapsed: affine,
            collapsed_maps: None,
            fused_head,
            temb: Vec::new(),
            stats,
            latent_norm: Normalizer::from_raw(Vec::new(), Vec::new()),
        };
        p.latent_norm = p.codebook_stats();
        p.set_sampler(sampler);
        p
    }

    /// A policy with random weights and identity normalisation (benchmarks).
    pub fn random(cfg: PolicyConfig, device: Device) -> Policy {
        let vq = VqModel::new(&cfg, device);
        tch::no_grad(|| {
            let k = cfg.vq.codebook_size as i64;
            let c = cfg.vq.code_dim as i64;
            let mut cb = vq.net.quantizer.codebook.shallow_clone();
            cb.copy_(&Tensor::randn([k, c], (Kind::Float, device)));
        });
        let stage2 = Stage2Model::new(&cfg, device);
        let id = |d: usize| Normalizer::from_raw(vec![0.0; d], vec![1.0; d]);
        let norms = Norms { pose: id(AGENT_DIM), oppo: id(OPPONENT_DIM), root: id(ROOT_INFO_DIM), ctrl: id(27) };
        Self::from_parts(cfg, vq, stage2, norms, device)
    }

    fn codebook_stats(&self) -> Normalizer {
        let cb = self.vq.net.quantizer.codebook.to_device(Device::Cpu).to_kind(Kind::Float);
        let rows: Vec<Vec<f32>> = (0..cb.size()[0]).map(|i| Vec::<f32>::try_from(cb.get(i)).expect("codebook row")).collect();
        Normalizer::fit(&rows).unwrap_or_else(|_| {
            let d = self.cfg.vq.code_dim;
            Normalizer::from_raw(vec![0.0; d], vec![1.0; d])
        })
    }

    /// Switches to sampler `s`, recomputing what depends on its timesteps.
    pub fn set_sampler(&mut self, s: Sampler) {
        self.sampler = s;
        let ts = s.timesteps(self.stage2.schedule.steps);
        self.temb = tch::no_grad(|| {
            ts.iter()
                .map(|&t| (t, self.stage2.network.time_embedding(&Tensor::from_slice(&[t as i64]).to_device(self.device))))
                .collect()
        });
        self.collapsed_maps = Some(self.collapse());
    }

    /// (t, t_prev) pairs of the sampler.
    fn steps(&self) -> Vec<(usize, Option<usize>)> {
        self.sampler.steps(self.stage2.schedule.steps)
    }

    /// The DDIM chain as one affine map, in f64: x = ε·M + q·N + k with q = P·B; returns (M, B·N, k).
    fn collapse(&self) -> (Tensor, Tensor, Tensor) {
        tch::no_grad(|| {
            let f = |t: &Tensor| t.to_device(Device::Cpu).to_kind(Kind::Double);
            let h = &self.fused_head;
            let head = FusedHead { a_t: f(&h.a_t), b_t: f(&h.b_t), c: f(&h.c) };
            let temb: Vec<Tensor> = self.temb.iter().map(|(_, e)| f(e)).collect();
            let (m, n, k) = head.collapse(&self.stage2.schedule, &self.steps(), &temb);
            let bn = head.b_t.matmul(&n);
            let to = |t: Tensor| t.to_kind(Kind::Float).to_device(self.device);
            (to(m), to(bn), to(k))
        })
    }

    /// Two histories from seed poses of both fighters (at least 4 frames each, same length): the bone
    /// offsets come from the last seed frame, the r_dis centre from the first, the first latent is the VQ
    /// code of the last 4 seed frames (spec §5.1).
    pub fn start(&self, seed_a: &[Pose], seed_b: &[Pose]) -> Result<(History, History)> {
        if seed_a.len() < 4 || seed_b.len() != seed_a.len() {
            return Err(PolicyError::Input(format!(
                "seeds need at least 4 frames each and equal lengths, got {} and {}",
                seed_a.len(),
                seed_b.len()
            )));
        }
        for (k, s) in [seed_a, seed_b].iter().enumerate() {
            for (t, p) in s.iter().enumerate() {
                p.check_values(&format!("seed of fighter {k}, frame {t}"))?;
            }
        }
        let centre = (root_frame(&seed_a[0]).position + root_frame(&seed_b[0]).position) * 0.5;
        let mut hs = Vec::new();
        for s in [seed_a, seed_b] {
            let mut h = History::new(self.cfg.stage2.block_size, Skeleton::measure(s.last().unwrap()), centre, self.cfg.train.fps);
            for p in s {
                h.push_observed(*p);
            }
            let z = self.encode_latent(&h);
            h.push_latent(z);
            hs.push(h);
        }
        let b = hs.pop().unwrap();
        let a = hs.pop().unwrap();
        Ok((a, b))
    }

    fn norm_into(n: &Normalizer, x: &[f32], out: &mut Vec<f32>) {
        for (i, v) in x.iter().enumerate() {
            out.push((v - n.mean[i]) / n.std[i]);
        }
    }

    /// VQ code vector of the last 4 frames of `h` (the latent the data has there, for a history of observed
    /// frames).
    pub fn encode_latent(&self, h: &History) -> Vec<f32> {
        let n = h.len();
        let mut buf = Vec::with_capacity(4 * AGENT_DIM);
        for f in n - 4..n {
            Self::norm_into(&self.norms.pose, &h.frame(f).agent, &mut buf);
        }
        tch::no_grad(|| {
            let x = Tensor::from_slice(&buf).view([1, 4, AGENT_DIM as i64]).to_device(self.device);
            let z = self.vq.net.quantizer.dequantize(&self.vq.net.encode(&x)).flatten(0, -1).to_device(Device::Cpu);
            Vec::<f32>::try_from(z).expect("latent")
        })
    }

    /// One policy step for each (own, opponent) pair, batched (spec §5.2). Pairs with different numbers of
    /// latents are run in separate batches.
    pub fn predict_batch(&self, pairs: &[(&History, &History)]) -> Result<Vec<Prediction>> {
        let qs: Vec<Query> = pairs.iter().map(|(a, b)| Query::new(a, b)).collect();
        self.predict(&qs)
    }

    /// The sparse-control variant (spec §5.6): `targets[i]` is the GT motion (absolute frames) whose head and
    /// hands, one latent ahead, steer fighter i; expressed in the generated fighter's root frames.
    pub fn predict_batch_ctrl(&self, pairs: &[(&History, &History)], targets: Option<&[&[Pose]]>) -> Result<Vec<Prediction>> {
        if let Some(t) = targets {
            if t.len() != pairs.len() {
                return Err(PolicyError::Input(format!("{} control targets for {} fighters", t.len(), pairs.len())));
            }
        }
        let qs: Vec<Query> = pairs
            .iter()
            .enumerate()
            .map(|(i, (a, b))| Query { control: targets.map(|t| Control::Targets(t[i])), ..Query::new(a, b) })
            .collect();
        self.predict(&qs)
    }

    /// [`Policy::predict_batch`] with the DDIM start noise given: `noise` holds one standard-normal vector
    /// of the latent size per pair, in pair order. A caller with its own seeded generator (an environment)
    /// gets results that depend only on its own seed, not on libtorch's global generator or on threads.
    pub fn predict_batch_with_noise(&self, pairs: &[(&History, &History)], noise: &[f32]) -> Result<Vec<Prediction>> {
        let code = self.cfg.vq.code_dim;
        if noise.len() != pairs.len() * code {
            return Err(PolicyError::FeatureSize { what: "DDIM noise".into(), expected: pairs.len() * code, got: noise.len() });
        }
        let qs: Vec<Query> = pairs
            .iter()
            .enumerate()
            .map(|(i, (a, b))| Query { noise: Some(&noise[i * code..(i + 1) * code]), ..Query::new(a, b) })
            .collect();
        self.predict(&qs)
    }

    /// One step for each query, batched; queries whose histories hold different numbers of latents run in
    /// separate batches. Every size is checked, and the error names the query.
    pub fn predict(&self, queries: &[Query]) -> Result<Vec<Prediction>> {
        let sparse = self.cfg.stage2.ctrl_dim.is_some();
        let code = self.cfg.vq.code_dim;
        let mut groups: Vec<(usize, Vec<usize>)> = Vec::new();
        for (i, q) in queries.iter().enumerate() {
            match (sparse, &q.control) {
                (true, None) => return Err(PolicyError::Input("the sparse-control model needs control signals (predict_batch_ctrl with targets)".into())),
                (false, Some(_)) => return Err(PolicyError::Input("control signals given to a model without sparse control".into())),
                (true, Some(c)) if c.is_empty() => return Err(PolicyError::Input(format!("control target {i} has no frames"))),
                _ => {}
            }
            if q.own.latents.is_empty() || q.own.len() < 4 {
                return Err(PolicyError::Input("history not started (use Policy::start)".into()));
            }
            let sizes = [("DDIM noise", q.noise.map(<[f32]>::len)), ("latent action", match q.latent {
                LatentChoice::Sampled => None,
                LatentChoice::Given(z) | LatentChoice::Offset(z) => Some(z.len()),
            })];
            for (what, n) in sizes {
                if let Some(n) = n.filter(|&n| n != code) {
                    return Err(PolicyError::FeatureSize { what: format!("{what} of query {i}"), expected: code, got: n });
                }
            }
            let l = q.own.latents.len();
            match groups.iter_mut().find(|g| g.0 == l) {
                Some(g) => g.1.push(i),
                None => groups.push((l, vec![i])),
            }
        }
        let mut out: Vec<Option<Prediction>> = vec![None; queries.len()];
        for (l, idx) in groups {
            let preds = self.predict_group(queries, &idx, l)?;
            for (i, p) in idx.into_iter().zip(preds) {
                out[i] = Some(p);
            }
        }
        Ok(out.into_iter().map(|p| p.expect("every query is in a group")).collect())
    }

    fn predict_group(&self, queries: &[Query], idx: &[usize], l: usize) -> Result<Vec<Prediction>> {
        let b = idx.len();
        let code = self.cfg.vq.code_dim;
        let mut lat = Vec::with_capacity(b * l * code);
        let mut opp = Vec::with_capacity(b * l * OPPONENT_DIM);
        let mut pose = Vec::with_capacity(b * 4 * AGENT_DIM);
        let mut root = Vec::with_capacity(b * 4 * ROOT_INFO_DIM);
        let mut ctrl_c = Vec::new();
        let mut ctrl_d = Vec::new();
        let ringed = self.cfg.stage2.ring_condition;
        let mut ring = Vec::with_capacity(if ringed { b * l * RING_DIM } else { 0 });
        let any_noise = idx.iter().any(|&i| queries[i].noise.is_some());
        let all_noise = idx.iter().all(|&i| queries[i].noise.is_some());
        if any_noise && !all_noise {
            return Err(PolicyError::Input("give DDIM noise for every query of a batch or for none".into()));
        }
        let mut noise = Vec::with_capacity(if all_noise { b * code } else { 0 });
        // z_new = z_sampled · keep + add (keep 1, add 0 for a sampled latent).
        let adjusted = idx.iter().any(|&i| !matches!(queries[i].latent, LatentChoice::Sampled));
        let mut keep = Vec::with_capacity(b);
        let mut add = Vec::with_capacity(b * code);
        for &i in idx {
            let q = &queries[i];
            let (own, other) = (q.own, q.opponent);
            let ts = own.len();
            if let Some(c) = &q.control {
                for k in 0..l {
                    Self::norm_into(&self.norms.ctrl, &c.signal(own, (ts + 4 * k).saturating_sub(4 * l)), &mut ctrl_c);
                }
                for f in ts - 4..ts {
                    Self::norm_into(&self.norms.ctrl, &c.signal(own, f), &mut ctrl_d);
                }
            }
            for z in own.latents.iter() {
                lat.extend_from_slice(z);
            }
            for k in 0..l {
                let f = (ts + 4 * k).saturating_sub(4 * l);
                Self::norm_into(&self.norms.oppo, &own.opponent_at(other, f), &mut opp);
                if ringed {
                    ring.extend_from_slice(&ring_feature(&own.frame(f).root, RING_HALF_SIDE_M));
                }
            }
            for f in ts - 4..ts {
                Self::norm_into(&self.norms.pose, &own.frame(f).agent, &mut pose);
                Self::norm_into(&self.norms.root, &own.root_info_at(other, f), &mut root);
            }
            if let Some(n) = q.noise {
                noise.extend_from_slice(n);
            }
            match q.latent {
                LatentChoice::Sampled => {
                    keep.push(1f32);
                    add.extend(std::iter::repeat_n(0f32, code));
                }
                LatentChoice::Given(z) => {
                    keep.push(0f32);
                    add.extend_from_slice(z);
                }
                LatentChoice::Offset(z) => {
                    keep.push(1f32);
                    add.extend_from_slice(z);
                }
            }
        }
        let ctrl = (self.cfg.stage2.ctrl_dim.is_some()).then_some((ctrl_c.as_slice(), ctrl_d.as_slice()));
        let adjust = adjusted.then_some((keep.as_slice(), add.as_slice()));
        let ring = ringed.then_some(ring.as_slice());
        self.predict_raw_inner(b, l, &lat, &opp, &pose, &root, ctrl, ring, all_noise.then_some(noise.as_slice()), adjust)
    }

    /// The network part of one step on normalised inputs: `latents` (B·L·code), `oppo` (B·L·252),
    /// `pose` (B·4·256) and `root` (B·4·5), flattened. Checks every size.
    pub fn predict_raw(&self, b: usize, l: usize, latents: &[f32], oppo: &[f32], pose: &[f32], root: &[f32]) -> Result<Vec<Prediction>> {
        self.predict_raw_with(b, l, latents, oppo, pose, root, None, None)
    }

    /// [`Policy::predict_raw`] with the sparse-control inputs (B·L·27 for the condition, B·4·27 for the
    /// decoder) of a sparse-control model and the ring condition (B·L·RING_DIM) of a ring-conditioned one.
    #[allow(clippy::too_many_arguments)]
    pub fn predict_raw_with(
        &self,
        b: usize,
        l: usize,
        latents: &[f32],
        oppo: &[f32],
        pose: &[f32],
        root: &[f32],
        ctrl: Option<(&[f32], &[f32])>,
        ring: Option<&[f32]>,
    ) -> Result<Vec<Prediction>> {
        self.predict_raw_inner(b, l, latents, oppo, pose, root, ctrl, ring, None, None)
    }

    #[allow(clippy::too_many_arguments)]
    fn predict_raw_inner(
        &self,
        b: usize,
        l: usize,
        latents: &[f32],
        oppo: &[f32],
        pose: &[f32],
        root: &[f32],
        ctrl: Option<(&[f32], &[f32])>,
        ring: Option<&[f32]>,
        noise: Option<&[f32]>,
        adjust: Option<(&[f32], &[f32])>,
    ) -> Result<Vec<Prediction>> {
        let code = self.cfg.vq.code_dim;
        let check = |what: &str, got: usize, per: usize, rows: usize| -> Result<()> {
            if got != per * rows {
                return Err(PolicyError::FeatureSize { what: what.into(), expected: per, got: if rows > 0 { got / rows.max(1) } else { got } });
            }
            Ok(())
        };
        check("latents", latents.len(), code, b * l)?;
        check("opponent features", oppo.len(), OPPONENT_DIM, b * l)?;
        check("agent features", pose.len(), AGENT_DIM, b * 4)?;
        check("root info", root.len(), ROOT_INFO_DIM, b * 4)?;
        if let Some((c, d)) = ctrl {
            check("control signals (condition)", c.len(), SPARSE_DIM, b * l)?;
            check("control signals (decoder)", d.len(), SPARSE_DIM, b * 4)?;
        }
        if let Some(r) = ring {
            check("ring features", r.len(), RING_DIM, b * l)?;
        }
        if ring.is_some() != self.cfg.stage2.ring_condition {
            return Err(PolicyError::Input("ring features must be given exactly for the ring-conditioned model".into()));
        }
        if ctrl.is_some() != self.cfg.stage2.ctrl_dim.is_some() {
            return Err(PolicyError::Input("control signals must be given exactly for the sparse-control model".into()));
        }
        if l == 0 || l > self.cfg.stage2.block_size {
            return Err(PolicyError::Input(format!("{l} latents; expected 1..={}", self.cfg.stage2.block_size)));
        }
        let dev = self.device;
        let (bi, li, ci) = (b as i64, l as i64, code as i64);
        let outs = tch::no_grad(|| {
            let lat = Tensor::from_slice(latents).view([bi, li, ci]).to_device(dev);
            let opp = Tensor::from_slice(oppo).view([bi, li, OPPONENT_DIM as i64]).to_device(dev);
            let cc = ctrl.map(|(c, _)| Tensor::from_slice(c).view([bi, li, SPARSE_DIM as i64]).to_device(dev));
            let cd = ctrl.map(|(_, d)| Tensor::from_slice(d).view([bi, 4, SPARSE_DIM as i64]).to_device(dev));
            let rg = ring.map(|r| Tensor::from_slice(r).view([bi, li, RING_DIM as i64]).to_device(dev));
            let mut p = self.stage2.network.condition(&lat, &opp, cc.as_ref(), rg.as_ref(), None, false);
            let w = self.cfg.stage2.guidance_scale;
            if w != 1.0 {
                let p_alone = self.stage2.network.condition(&lat, &opp.zeros_like(), cc.as_ref(), rg.as_ref(), None, false);
                p = &p_alone + (p - &p_alone) * w;
            }
            let p_last = p.narrow(1, li - 1, 1); // (B,1,d)
            let noise = noise.map(|n| Tensor::from_slice(n).view([bi, 1, ci]).to_device(dev));
            let mut z_new = self.sample_latent(&p_last, bi, ci, noise).squeeze_dim(1); // (B, code)
            if let Some((keep, add)) = adjust {
                let keep = Tensor::from_slice(keep).view([bi, 1]).to_device(dev);
                let add = Tensor::from_slice(add).view([bi, ci]).to_device(dev);
                z_new = z_new * keep + add;
            }
            let pose_t = Tensor::from_slice(pose).view([bi, 4, AGENT_DIM as i64]).to_device(dev);
            let root_t = Tensor::from_slice(root).view([bi, 4, ROOT_INFO_DIM as i64]).to_device(dev);
            let z_prev = lat.narrow(1, li - 1, 1).squeeze_dim(1);
            let (po, _ro) = self.stage2.decoder.forward(&pose_t, &root_t, cd.as_ref(), &z_prev, &z_new, false);
            let po = po * &self.stats[0].1 + &self.stats[0].0;
            (po.to_device(Device::Cpu).contiguous(), z_new.to_device(Device::Cpu).contiguous())
        });
        let po: Vec<f32> = Vec::try_from(outs.0.flatten(0, -1)).map_err(PolicyError::Torch)?;
        let zs: Vec<f32> = Vec::try_from(outs.1.flatten(0, -1)).map_err(PolicyError::Torch)?;
        let mut res = Vec::with_capacity(b);
        for i in 0..b {
            let mut features = [[0f32; AGENT_DIM]; 4];
            for (k, f) in features.iter_mut().enumerate() {
                let o = (i * 4 + k) * AGENT_DIM;
                f.copy_from_slice(&po[o..o + AGENT_DIM]);
            }
            if features.iter().flatten().any(|v| !v.is_finite()) {
                return Err(PolicyError::Input("the network produced NaN or infinite features".into()));
            }
            res.push(Prediction { features, latent: zs[i * code..(i + 1) * code].to_vec() });
        }
        Ok(res)
    }

    /// DDIM on the last position only (the head has no attention, so the other positions do not matter).
    pub(crate) fn sample_latent(&self, p_last: &Tensor, b: i64, code: i64, noise: Option<Tensor>) -> Tensor {
        let z = self.sample_head(p_last, b, code, noise);
        self.stage2.around_mean(z, self.stage2.network.mean(p_last).as_ref())
    }

    /// What the head samples: the latent, or the residual variant's residual around its mean.
    fn sample_head(&self, p_last: &Tensor, b: i64, code: i64, noise: Option<Tensor>) -> Tensor {
        let sch = &self.stage2.schedule;
        let noise = noise.unwrap_or_else(|| Tensor::randn([b, 1, code], (Kind::Float, self.device)));
        let noise = if self.stage2.sample_temperature == 1.0 { noise } else { noise * self.stage2.sample_temperature };
        if self.stage2.regression_head {
            let t0 = Tensor::zeros([b], (Kind::Int64, self.device));
            return self.stage2.network.head(&noise.zeros_like(), &t0, p_last);
        }
        let affine = self.stage2.network.head_is_affine();
        if self.collapsed && affine {
            if let Some((m, bn, k)) = &self.collapsed_maps {
                return noise.matmul(m) + p_last.matmul(bn) + k;
            }
        }
        let mut x = &noise * (1.0 - sch.alpha_bar(self.temb[0].0)).sqrt();
        for ((t, prev), (_, temb)) in self.steps().into_iter().zip(&self.temb) {
            let cond_t = p_last + temb.unsqueeze(0);
            let x0 = if self.fused && affine {
                self.fused_head.apply(&x, &self.fused_head.offset(&cond_t))
            } else {
                self.stage2.network.head_with_temb(&x, &cond_t)
            };
            x = sch.ddim_step(&x, &x0, t, prev);
        }
        x
    }

    /// Appends a prediction's 4 frames and latent to `own`; returns the reconstructed poses.
    pub fn commit(own: &mut History, pred: &Prediction) -> [Pose; 4] {
        let poses = std::array::from_fn(|k| own.push_predicted(&pred.features[k]));
        own.push_latent(pred.latent.clone());
        poses
    }

    /// `act(own, opponent) -> next 4 frames`: predicts and commits one step for `own`.
    pub fn act(&self, own: &mut History, opponent: &History) -> Result<[Pose; 4]> {
        let pred = self.predict_batch(&[(own, opponent)])?.pop().unwrap();
        Ok(Self::commit(own, &pred))
    }

    /// Reactive mode (spec §5.3): the opponent replays `gt_opp`; generates `gt_agent.len() − 4` frames
    /// after the 4 seed frames. Returns all agent poses (seed included). With the sparse-control model the
    /// GT agent's head and hands steer the generated agent (spec §5.6).
    pub fn reactive(&self, gt_agent: &[Pose], gt_opp: &[Pose]) -> Result<Vec<Pose>> {
        let n = gt_agent.len().min(gt_opp.len());
        let (mut a, mut o) = self.start(&gt_agent[..4], &gt_opp[..4])?;
        a.record = Some(gt_agent[..4].to_vec());
        let mut ts = 4;
        let sparse = self.cfg.stage2.ctrl_dim.is_some();
        let target: [&[Pose]; 1] = [gt_agent];
        while ts + 4 <= n {
            let pred = self.predict_batch_ctrl(&[(&a, &o)], sparse.then_some(&target[..]))?.pop().unwrap();
            for (k, f) in pred.features.iter().enumerate() {
                a.push_predicted(f);
                o.push_observed(gt_opp[ts + k]);
            }
            a.push_latent(pred.latent);
            ts += 4;
        }
        Ok(a.record.take().unwrap())
    }

    /// Two-agent mode (spec §5.4, Algorithm 1): both fighters predicted from the same state with shared
    /// weights, then updated frame by frame. Generates `new_frames` (rounded up to a multiple of 4) after
    /// the 4 seed frames; long-term mode is `new_frames = 1800`.
    pub fn two_agent(&self, seed_a: &[Pose], seed_b: &[Pose], new_frames: usize) -> Result<(Vec<Pose>, Vec<Pose>)> {
        let (mut a, mut b) = self.start(&seed_a[seed_a.len() - 4..], &seed_b[seed_b.len() - 4..])?;
        a.record = Some(seed_a[seed_a.len() - 4..].to_vec());
        b.record = Some(seed_b[seed_b.len() - 4..].to_vec());
        let mut done = 0;
        while done < new_frames {
            let preds = self.predict_batch(&[(&a, &b), (&b, &a)])?;
            Self::commit(&mut a, &preds[0]);
            Self::commit(&mut b, &preds[1]);
            done += 4;
        }
        Ok((a.record.take().unwrap(), b.record.take().unwrap()))
    }

    /// Two-agent mode of the sparse-control model (spec §5.6): fighter a runs this (sparse-control) model,
    /// steered by the head and hands of `gt_a` one latent ahead; fighter b runs `reactive`, a model without
    /// sparse control, seeded with the first 4 frames of `seed_b`. Both are predicted from the same state and
    /// then updated frame by frame, as [`Policy::two_agent`]. The GT length is required: generates
    /// `gt_a.len() − 4` frames (rounded down to a multiple of 4) after the 4 seed frames.
    pub fn two_agent_sparse(&self, reactive: &Policy, gt_a: &[Pose], seed_b: &[Pose]) -> Result<(Vec<Pose>, Vec<Pose>)> {
        if self.cfg.stage2.ctrl_dim.is_none() {
            return Err(PolicyError::Input("two_agent_sparse runs on the sparse-control model (this one has no control input)".into()));
        }
        if reactive.cfg.stage2.ctrl_dim.is_some() {
            return Err(PolicyError::Input("the opponent of two_agent_sparse runs a reactive model, not a sparse-control one".into()));
        }
        if gt_a.len() < 8 || seed_b.len() < 4 {
            return Err(PolicyError::Input(format!("two_agent_sparse needs at least 8 GT frames and 4 opponent seed frames, got {} and {}", gt_a.len(), seed_b.len())));
        }
        // Each history's latents come from the VQ-VAE of the model that reads them.
        let (mut a, _) = self.start(&gt_a[..4], &seed_b[..4])?;
        let (_, mut b) = reactive.start(&gt_a[..4], &seed_b[..4])?;
        a.record = Some(gt_a[..4].to_vec());
        b.record = Some(seed_b[..4].to_vec());
        let mut ts = 4;
        while ts + 4 <= gt_a.len() {
            let qa = Query { control: Some(Control::Targets(gt_a)), ..Query::new(&a, &b) };
            let pa = self.predict(&[qa])?.pop().unwrap();
            let pb = reactive.predict(&[Query::new(&b, &a)])?.pop().unwrap();
            Self::commit(&mut a, &pa);
            Self::commit(&mut b, &pb);
            ts += 4;
        }
        Ok((a.record.take().unwrap(), b.record.take().unwrap()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic normalised inputs of `predict_raw` for `b` queries of `l` latents: latents, opponent
    /// features, agent features, root info.
    fn raw_inputs(b: usize, l: usize, code: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>, Vec<f32>) {
        let lat = (0..b * l * code).map(|i| ((i * 37 % 101) as f32 / 50.0) - 1.0).collect();
        let opp = (0..b * l * 252).map(|i| ((i * 13 % 97) as f32 / 48.0) - 1.0).collect();
        (lat, opp, vec![0.2f32; b * 4 * 256], vec![0.1f32; b * 4 * 5])
    }

    /// The collapsed DDIM chain, the fused head and the plain step-by-step head give the same latents.
    #[test]
    fn collapsed_fused_and_stepwise_sampling_agree() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        tch::manual_seed(3);
        let mut p = Policy::random(PolicyConfig::small(), Device::Cpu);
        let (b, l, code) = (3usize, 6usize, p.cfg.vq.code_dim);
        let (lat, opp, pose, root) = raw_inputs(b, l, code);
        for sampler in [Sampler::Reference { steps: 50 }, Sampler::Strided { steps: 20 }] {
            p.set_sampler(sampler);
            let mut outs = Vec::new();
            for (fused, collapsed) in [(false, false), (true, false), (true, true)] {
                p.fused = fused;
                p.collapsed = collapsed;
                tch::manual_seed(11);
                outs.push(p.predict_raw(b, l, &lat, &opp, &pose, &root).unwrap());
            }
            for o in &outs[1..] {
                for (x, y) in o.iter().zip(&outs[0]) {
                    let e = x.latent.iter().zip(&y.latent).map(|(a, b)| (a - b).abs()).fold(0f32, f32::max);
                    let s = y.latent.iter().map(|a| a.abs()).fold(1f32, f32::max);
                    assert!(e <= 1e-4 * s, "{sampler:?}: latent differs by {e} (scale {s})");
                }
            }
        }
    }

    /// A temperature τ starts DDIM from τ·ε: the same latents as temperature 1 given τ·ε, other latents than
    /// temperature 1 given ε.
    #[test]
    fn a_temperature_scales_the_start_noise() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        tch::manual_seed(5);
        let mut p = Policy::random(PolicyConfig::small(), Device::Cpu);
        let (b, l, code) = (2usize, 3usize, p.cfg.vq.code_dim);
        let (lat, opp, pose, root) = raw_inputs(b, l, code);
        let eps: Vec<f32> = (0..b * code).map(|i| ((i * 29 % 89) as f32 / 44.0) - 1.0).collect();
        let wide: Vec<f32> = eps.iter().map(|e| e * 1.5).collect();
        let run = |p: &Policy, noise: &[f32]| p.predict_raw_inner(b, l, &lat, &opp, &pose, &root, None, None, Some(noise), None).unwrap();
        let at_one = run(&p, &eps);
        let at_one_wide = run(&p, &wide);
        p.stage2.sample_temperature = 1.5;
        let hot = run(&p, &eps);
        let max_diff = |x: &[Prediction], y: &[Prediction]| {
            x.iter().zip(y).flat_map(|(a, c)| a.latent.iter().zip(&c.latent).map(|(u, v)| (u - v).abs())).fold(0f32, f32::max)
        };
        assert!(max_diff(&hot, &at_one_wide) <= 1e-6, "{}", max_diff(&hot, &at_one_wide));
        // The reference sampler starts from q_sample(0, t = 49) = 0.09·ε, so the start noise moves the latent
        // little, but a hundred times more than float rounding.
        assert!(max_diff(&hot, &at_one) > 1e-4, "{}", max_diff(&hot, &at_one));
    }

    /// Guidance w extrapolates the condition from the opponent-free one: w = 0 is the model without its
    /// opponent, w = 1 the plain model, and w = 2 lies as far beyond the plain model as that is from w = 0.
    #[test]
    fn guidance_extrapolates_from_the_opponent_free_condition() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        tch::manual_seed(6);
        let mut p = Policy::random(PolicyConfig::small(), Device::Cpu);
        let (b, l, code) = (2usize, 3usize, p.cfg.vq.code_dim);
        let (lat, opp, pose, root) = raw_inputs(b, l, code);
        let eps: Vec<f32> = (0..b * code).map(|i| ((i * 31 % 83) as f32 / 41.0) - 1.0).collect();
        let no_opp = vec![0f32; opp.len()];
        let run = |p: &Policy, opp: &[f32]| p.predict_raw_inner(b, l, &lat, opp, &pose, &root, None, None, Some(&eps), None).unwrap();
        let plain = run(&p, &opp);
        let alone = run(&p, &no_opp);
        p.cfg.stage2.guidance_scale = 0.0;
        let w0 = run(&p, &opp);
        p.cfg.stage2.guidance_scale = 2.0;
        let w2 = run(&p, &opp);
        let diff = |x: &[Prediction], y: &[Prediction]| {
            x.iter().zip(y).flat_map(|(a, c)| a.latent.iter().zip(&c.latent).map(|(u, v)| (u - v).abs())).fold(0f32, f32::max)
        };
        assert!(diff(&w0, &alone) <= 1e-5, "w = 0 is the opponent-free model: {}", diff(&w0, &alone));
        assert!(diff(&plain, &alone) > 1e-3, "the opponent changes the latent: {}", diff(&plain, &alone));
        // The paper's head is affine in the condition: the latent moves linearly in w.
        let mut worst = 0f32;
        for ((a, c), g) in alone.iter().zip(&plain).zip(&w2) {
            for ((u, v), x) in a.latent.iter().zip(&c.latent).zip(&g.latent) {
                worst = worst.max((x - (u + 2.0 * (v - u))).abs());
            }
        }
        assert!(worst <= 1e-4, "w = 2 is not the extrapolation: {worst}");
    }
}
