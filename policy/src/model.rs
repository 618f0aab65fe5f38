//! The two trainable models and their variable stores: stage 1 (`VqModel`) and stage 2 (`Stage2Model`:
//! `network.*` = condition transformer + diffusion head, `decoder.*` = online decoder).

use tch::nn::VarStore;
use tch::{Device, Kind, Tensor};

use crate::condition::{channel_mean_sq, ConditionNet};
use crate::config::PolicyConfig;
use crate::decoder::OnlineDecoder;
use crate::diffusion::{Sampler, Schedule};
use crate::vqvae::VqVae;

/// Trainable parameter count of a var store (non-trainable buffers such as the codebook excluded).
pub fn trainable_params(vs: &VarStore) -> usize {
    vs.trainable_variables().iter().map(|t| t.numel()).sum()
}

/// Parameters whose name starts with `prefix`.
pub fn params_with_prefix(vs: &VarStore, prefix: &str) -> usize {
    let trainable: Vec<Tensor> = vs.trainable_variables();
    vs.variables()
        .iter()
        .filter(|(n, t)| n.starts_with(prefix) && trainable.iter().any(|x| x.data_ptr() == t.data_ptr()))
        .map(|(_, t)| t.numel())
        .sum()
}

/// The stage-1 model: the VQ-VAE and the variable store holding its weights.
pub struct VqModel {
    /// The weights.
    pub vs: VarStore,
    /// The networks.
    pub net: VqVae,
}

impl VqModel {
    /// A randomly initialised VQ-VAE of `cfg` on `device`.
    pub fn new(cfg: &PolicyConfig, device: Device) -> Self {
        crate::numerics::pin();
        let vs = VarStore::new(device);
        let net = VqVae::new(vs.root(), &cfg.vq);
        VqModel { vs, net }
    }
}

/// The stage-2 model: condition transformer with diffusion head, online decoder and the noise schedule.
pub struct Stage2Model {
    /// The weights.
    pub vs: VarStore,
    /// The condition transformer and diffusion head.
    pub network: ConditionNet,
    /// The online decoder.
    pub decoder: OnlineDecoder,
    /// The diffusion noise schedule.
    pub schedule: Schedule,
    /// Whether the head regresses the latent directly instead of denoising it (`Stage2Config::regression_head`).
    pub regression_head: bool,
    /// Whether the networks take the ring condition (`Stage2Config::ring_condition`).
    pub ring_condition: bool,
    /// Training-time history noise (std), see `TrainConfig::history_noise`.
    pub history_noise: f64,
    /// `TrainConfig::decode_samples` (never for the regression head): the decoder learns on `sampler`'s draw.
    pub decode_samples: bool,
    /// The inference sampler, run in training for `decode_samples` and `scheduled_sampling`.
    pub sampler: Sampler,
    /// The share of history chunks that training replaces by the model's own prediction
    /// (`TrainConfig::scheduled_sampling`).
    pub scheduled_sampling: f64,
    /// Passes of it (`TrainConfig::scheduled_sampling_passes`).
    pub scheduled_sampling_passes: usize,
    /// The residual variant's factor on its sampled residual (`Stage2Config::residual_scale`).
    pub residual_scale: f64,
    /// Standard deviation of the DDIM start noise (`Stage2Config::sample_temperature`).
    pub sample_temperature: f64,
    /// Share of training sequences without their opponent (`TrainConfig::opponent_dropout`).
    pub opponent_dropout: f64,
}

/// A stage-2 training batch, normalised (spec §4.2): latents (B, Lw, code) GT codebook vectors, pose
/// (B, 4·Lw, 256), oppo (B, 4·Lw, 252), root (B, 4·Lw, 5), ctrl (B, 4·Lw, 27) for the sparse variant,
/// mask (B, Lw) and pose_mask (B, 4·Lw) with 1 for real entries.
pub struct Stage2Batch {
    /// Ground-truth codebook vectors (B, Lw, code).
    pub latents: Tensor,
    /// Agent pose features (B, 4·Lw, 256).
    pub pose: Tensor,
    /// Opponent features (B, 4·Lw, 252).
    pub oppo: Tensor,
    /// Root info (B, 4·Lw, 5).
    pub root: Tensor,
    /// Sparse-control features (B, 4·Lw, 27), for the sparse-control model.
    pub ctrl: Option<Tensor>,
    /// Ring features (B, 4·Lw, RING_DIM), used by the ring-conditioned variant.
    pub ring: Tensor,
    /// 1 for real latents, 0 for padding (B, Lw).
    pub mask: Tensor,
    /// 1 for real frames, 0 for padding (B, 4·Lw).
    pub pose_mask: Tensor,
}

/// The three stage-2 losses and their sum.
pub struct Stage2Losses {
    /// The weighted sum of the three losses, what is minimised.
    pub total: Tensor,
    /// The diffusion head's loss on the latent.
    pub diff: Tensor,
    /// The decoder's pose loss.
    pub pose: Tensor,
    /// The decoder's root-info loss.
    pub root: Tensor,
}

impl Stage2Model {
    /// A randomly initialised stage-2 model of `cfg` on `device`.
    pub fn new(cfg: &PolicyConfig, device: Device) -> Self {
        crate::numerics::pin();
        let vs = VarStore::new(device);
        let root = vs.root();
        let network = ConditionNet::new(&root / "network", &cfg.stage2, cfg.vq.code_dim);
        let decoder = OnlineDecoder::new(&root / "decoder", &cfg.stage2, cfg.vq.input_dim, cfg.vq.code_dim);
        Stage2Model {
            vs,
            network,
            decoder,
            schedule: Schedule::cosine(cfg.stage2.diffusion_steps),
            regression_head: cfg.stage2.regression_head,
            ring_condition: cfg.stage2.ring_condition,
            history_noise: cfg.train.history_noise,
            decode_samples: cfg.train.decode_samples && !cfg.stage2.regression_head,
            sampler: Sampler::of(cfg.stage2.sampler, cfg.stage2.sample_steps),
            scheduled_sampling: cfg.train.scheduled_sampling,
            scheduled_sampling_passes: cfg.train.scheduled_sampling_passes,
            residual_scale: cfg.stage2.residual_scale,
            sample_temperature: cfg.stage2.sample_temperature,
            opponent_dropout: cfg.train.opponent_dropout,
        }
    }

    /// The losses of spec §4.3 on one batch. With `t` given (B,) and `noise` given, the pass is
    /// deterministic apart from dropout (used by the parity tests).
    pub fn losses(&self, b: &Stage2Batch, t: Option<&Tensor>, noise: Option<&Tensor>, train: bool) -> Stage2Losses {
        let (bs, lw, _) = b.latents.size3().expect("latents (B, Lw, code)");
        let l = lw - 1; // condition positions 0..Lw−2
        let dev = b.latents.device();
        let noisy = train && self.history_noise > 0.0;
        let mut cond_lat = b.latents.narrow(1, 0, l);
        let (mut pose_in, mut root_in) = (chunks(&b.pose, 0, l), chunks(&b.root, 0, l));
        if train && self.scheduled_sampling > 0.0 {
            for _ in 0..self.scheduled_sampling_passes {
                let history = (cond_lat, pose_in, root_in);
                (cond_lat, pose_in, root_in) = tch::no_grad(|| self.with_own_chunks(b, &history, self.scheduled_sampling));
            }
        }
        if noisy {
            // In units of the latents' own spread, so one setting fits every codebook.
            let spread = tch::no_grad(|| cond_lat.std(false));
            cond_lat = &cond_lat + cond_lat.randn_like() * spread * self.history_noise;
        }
        let p = self.condition(b, &cond_lat, train);
        let latent = b.latents.narrow(1, 1, l);
        let tmask = b.mask.narrow(1, 1, l);
        // The residual variant diffuses z − μ(P); μ learns the latent by regression and is held fixed in the
        // residual's target, so the diffusion loss moves the spread, not the mean.
        let mean = self.network.mean(&p);
        let target = match &mean {
            Some(m) => &latent - m.detach(),
            None => latent.shallow_clone(),
        };
        let (x_t, t) = if self.regression_head {
            (target.zeros_like(), Tensor::zeros([bs], (Kind::Int64, dev)))
        } else {
            let t = t.map(|t| t.shallow_clone()).unwrap_or_else(|| self.schedule.sample_t(bs, dev));
            let eps = noise.map(|n| n.shallow_clone()).unwrap_or_else(|| target.randn_like());
            (self.schedule.q_sample(&target, &t, &eps), t)
        };
        let head_x0 = self.network.head(&x_t, &t, &p);
        let mut diff = (channel_mean_sq(&head_x0, &target) * &tmask).mean(Kind::Float);
        let x0 = match &mean {
            Some(m) => {
                diff = diff + (channel_mean_sq(m, &latent) * &tmask).mean(Kind::Float);
                m + head_x0
            }
            None => head_x0,
        };

        // Decoder samples k = 0..l−1: past frames 4k..4k+3, Z_k, Ẑ_{k+1} → frames 4k+4..4k+7.
        let code = b.latents.size()[2];
        let n = bs * l;
        let frames = |x: &Tensor, start: i64| chunks(x, start, l);
        if noisy {
            pose_in = &pose_in + pose_in.randn_like() * self.history_noise;
            root_in = &root_in + root_in.randn_like() * self.history_noise;
        }
        let ctrl_in = b.ctrl.as_ref().map(|c| frames(c, 0));
        let z_prev = cond_lat.reshape([n, code]);
        // Held-out losses too decode the sample (their seed is fixed), so they measure what is trained.
        let z_new = if self.decode_samples { self.sample(self.sampler, &p, mean.as_ref()) } else { x0 }.reshape([n, code]);
        let (pose_out, root_out) = self.decoder.forward(&pose_in, &root_in, ctrl_in.as_ref(), &z_prev, &z_new, train);
        let pmask = b.pose_mask.narrow(1, 4, 4 * l);
        let pose_t = frames(&b.pose, 4);
        let root_t = frames(&b.root, 4);
        let lp = channel_mean_sq(&pose_out, &pose_t).reshape([bs, 4 * l]) * &pmask;
        let lr = channel_mean_sq(&root_out, &root_t).reshape([bs, 4 * l]) * &pmask;
        let pose = lp.mean(Kind::Float);
        let root = lr.mean(Kind::Float);
        Stage2Losses { total: &diff + &pose + &root, diff, pose, root }
    }
}

/// Frames `start..start + 4·l` of a (B, F, C) batch tensor as l chunks of 4: (B·l, 4, C).
fn chunks(x: &Tensor, start: i64, l: i64) -> Tensor {
    let (b, _, c) = x.size3().expect("(B, F, C)");
    x.narrow(1, start, 4 * l).reshape([b * l, 4, c])
}

impl Stage2Model {
    /// The condition P (B, L, d) of the history latents `cond_lat` (B, L, code) and the batch's opponent,
    /// control and ring features at the same positions.
    pub(crate) fn condition(&self, b: &Stage2Batch, cond_lat: &Tensor, train: bool) -> Tensor {
        let l = cond_lat.size()[1];
        let mut oppo4 = b.oppo.slice(1, 0, 4 * l, 4);
        if train && self.opponent_dropout > 0.0 {
            // Whole sequences lose their opponent, as guidance's unconditional pass has none at all.
            let n = oppo4.size()[0];
            let keep = Tensor::rand([n, 1, 1], (Kind::Float, oppo4.device())).ge(self.opponent_dropout).to_kind(oppo4.kind());
            oppo4 = oppo4 * keep;
        }
        let ctrl4 = b.ctrl.as_ref().map(|c| c.slice(1, 0, 4 * l, 4));
        let ring4 = self.ring_condition.then(|| b.ring.slice(1, 0, 4 * l, 4));
        let cond_valid = b.mask.narrow(1, 0, l);
        self.network.condition(cond_lat, &oppo4, ctrl4.as_ref(), ring4.as_ref(), Some(&cond_valid), train)
    }

    /// One pass of `TrainConfig::scheduled_sampling`, parallel scheduled sampling (Duckworth et al. 2019):
    /// in evaluation mode (call it without gradients), every chunk is predicted from the history `current`
    /// (latents (B, L, code), the decoder's past frames (B·L, 4, ·) of pose and root features; the data's on
    /// the first pass), the latent as inference samples it and the 4 frames the decoder makes of it; then
    /// each of the data's history chunks after the first, where it and the chunk before are real, is
    /// replaced by that one-step prediction with probability `share`. Another pass on the result predicts
    /// from chunks that are themselves predictions, as a longer rollout does. The targets stay the data's,
    /// so the model learns to go on from chunks it made itself, as at inference. The frames are the
    /// decoder's features as output, not re-derived from a reconstructed pose as `History::push_predicted`
    /// does.
    pub(crate) fn with_own_chunks(&self, b: &Stage2Batch, current: &(Tensor, Tensor, Tensor), share: f64) -> (Tensor, Tensor, Tensor) {
        let (bs, lw, code) = b.latents.size3().expect("latents (B, Lw, code)");
        let l = lw - 1;
        let lat = b.latents.narrow(1, 0, l);
        let (pose, root) = (chunks(&b.pose, 0, l), chunks(&b.root, 0, l));
        let (cur_lat, cur_pose, cur_root) = current;
        let p = self.condition(b, cur_lat, false);
        let mean = self.network.mean(&p);
        let z_hat = if self.regression_head {
            let t0 = Tensor::zeros([bs], (Kind::Int64, lat.device()));
            self.network.head(&lat.zeros_like(), &t0, &p)
        } else {
            self.sample(self.sampler, &p, mean.as_ref())
        };
        let ctrl = b.ctrl.as_ref().map(|c| chunks(c, 0, l));
        let (pose_hat, root_hat) =
            self.decoder.forward(cur_pose, cur_root, ctrl.as_ref(), &cur_lat.reshape([bs * l, code]), &z_hat.reshape([bs * l, code]), false);
        let valid = b.mask.narrow(1, 0, l);
        let prev_valid = Tensor::cat(&[valid.narrow(1, 0, 1).zeros_like(), valid.narrow(1, 0, l - 1)], 1);
        let take = Tensor::rand([bs, l], (Kind::Float, lat.device())).lt(share).to_kind(Kind::Float) * &valid * prev_valid;
        // Chunk c of the history is what position c − 1 predicted; chunk 0 stays the data's.
        let mix = |data: &Tensor, own: &Tensor| -> Tensor {
            let shape = data.size();
            let data = data.reshape([bs, l, -1]);
            let own = own.reshape([bs, l, -1]);
            let shifted = Tensor::cat(&[data.narrow(1, 0, 1), own.narrow(1, 0, l - 1)], 1);
            (&data + (shifted - &data) * take.unsqueeze(-1)).reshape(shape)
        };
        (mix(&lat, &z_hat), mix(&pose, &pose_hat), mix(&root, &root_hat))
    }

    /// The latent the sampler draws for the condition P (B, L, d), as `Policy` samples it at inference, for
    /// `TrainConfig::decode_samples`: the DDIM steps run with gradients through each, so the pose losses
    /// reach the head and the condition through the sample. In f64, the precision in which `Policy` folds the
    /// affine head's chain, so that training decodes what inference samples.
    pub(crate) fn sample(&self, sampler: Sampler, p: &Tensor, mean: Option<&Tensor>) -> Tensor {
        let (bs, l, _) = p.size3().expect("P (B, L, d)");
        let dev = p.device();
        let eps = Tensor::randn([bs, l, self.network.code_dim as i64], (Kind::Float, dev)).to_kind(Kind::Double) * self.sample_temperature;
        let net = &self.network;
        let p64 = p.to_kind(Kind::Double);
        let fused = net.head_is_affine().then(|| {
            let h = net.fuse();
            crate::condition::FusedHead { a_t: h.a_t.to_kind(Kind::Double), b_t: h.b_t.to_kind(Kind::Double), c: h.c.to_kind(Kind::Double) }
        });
        // The affine head's P-dependent part is the same at every step: computed once.
        let offset = fused.as_ref().map(|f| f.offset(&p64));
        let z = self.schedule.ddim_sample(sampler, &eps, |x, t| {
            let temb = net.time_embedding(&Tensor::from_slice(&[t as i64]).to_device(dev)).unsqueeze(1);
            match (&fused, &offset) {
                (Some(f), Some(o)) => f.apply(x, &(o + temb.to_kind(Kind::Double).matmul(&f.b_t))),
                _ => net.head_with_temb(&x.to_kind(Kind::Float), &(p + temb)).to_kind(Kind::Double),
            }
        });
        self.around_mean(z.to_kind(Kind::Float), mean)
    }

    /// A sampled latent: the head's draw, or for the residual variant its mean plus the scaled residual.
    pub(crate) fn around_mean(&self, z: Tensor, mean: Option<&Tensor>) -> Tensor {
        match mean {
            Some(m) => m + z * self.residual_scale,
            None => z,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_parameter_counts_match_spec_3_7() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let cfg = PolicyConfig::paper();
        let vq = VqModel::new(&cfg, Device::Cpu);
        assert_eq!(params_with_prefix(&vq.vs, "encoder."), 9_576_448);
        assert_eq!(params_with_prefix(&vq.vs, "decoder."), 9_838_848);
        let total = trainable_params(&vq.vs);
        assert_eq!(total, 9_576_448 + 9_838_848);
        assert_eq!((total as f64 / 1e4).round() / 100.0, 19.42);
        assert_eq!(vq.net.quantizer.codebook.size(), vec![512, 512]);

        let s2 = Stage2Model::new(&cfg, Device::Cpu);
        let layer: usize = s2.network.encoder.layers.len();
        assert_eq!(layer, 8);
        assert_eq!(params_with_prefix(&s2.vs, "network.seqTransEncoder.layers.0."), 2_102_784);
        let net = params_with_prefix(&s2.vs, "network.");
        let dec = params_with_prefix(&s2.vs, "decoder.");
        assert_eq!(net, 18_789_888);
        assert_eq!(dec, 17_353_477);
        let total = trainable_params(&s2.vs);
        assert_eq!(total, net + dec);
        assert_eq!((total as f64 / 1e4).round() / 100.0, 36.14);

        let sparse = Stage2Model::new(&cfg.clone().with_sparse(), Device::Cpu);
        assert_eq!(trainable_params(&sparse.vs), total + 2 * 14_336);
    }

    #[test]
    fn small_preset_is_a_few_million_parameters() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let cfg = PolicyConfig::small();
        let vq = trainable_params(&VqModel::new(&cfg, Device::Cpu).vs);
        let s2 = trainable_params(&Stage2Model::new(&cfg, Device::Cpu).vs);
        assert!((500_000..5_000_000).contains(&vq), "{vq}");
        assert!((1_000_000..8_000_000).contains(&s2), "{s2}");
    }
}
