//! The history encoder, the causal condition transformer and the diffusion head G (spec §3.2–3.3, §3.6):
//! the reference's `network.*`.
//!
//! Tokens: `embed_latent(Z_k) + embed_oppo(O_4k) [+ embed_ctrl(ctrl_4k)]`, plus the sinusoidal encoding and
//! dropout, through a causal post-LN transformer → P_k. Head: `x̂0 = poseFinal(mlps.0([x_t, P + temb(t)]))`,
//! two Linears with no activation; `temb(t) = time_embed(pe[t])` = Linear, SiLU, Linear.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use ringside_motion::features::RING_DIM;

use crate::config::Stage2Config;
use crate::diffusion::Schedule;
use crate::transformer::{causal_mask, causal_padding_mask, linear, sinusoidal_table, Encoder};

/// The condition transformer and diffusion head of stage 2: embeds the past latents, the opponent, the
/// control and the noisy latent with its timestep, and predicts the clean latent x̂0.
#[derive(Debug)]
pub struct ConditionNet {
    /// Embedding of a past latent (code_dim → d_model).
    pub embed_latent: nn::Linear,
    /// Embedding of an opponent feature (opponent_dim → d_model).
    pub embed_oppo: nn::Linear,
    /// Embedding of the sparse-control signal, for the sparse-control model.
    pub embed_ctrl: Option<nn::Linear>,
    /// The ring condition's embedding (beyond the paper), when configured.
    pub embed_ring: Option<nn::Linear>,
    /// First layer of the timestep embedding MLP.
    pub time_embed_0: nn::Linear,
    /// Second layer of the timestep embedding MLP.
    pub time_embed_2: nn::Linear,
    /// Input layer of the head: the noisy latent with the condition (code_dim + d_model → d_model).
    pub mlp: nn::Linear,
    /// Residual SiLU blocks between `mlp` and `pose_final` (none in the paper's head).
    pub head_blocks: Vec<HeadBlock>,
    /// Output layer of the head: the predicted clean latent (d_model → code_dim).
    pub pose_final: nn::Linear,
    /// The residual variant's regression mean μ(P) (beyond the paper, `Stage2Config::residual_head`).
    pub mean_head: Option<nn::Linear>,
    /// The reference's unused InputProcess (kept for parameter parity).
    pub input_process: Option<nn::Linear>,
    /// The causal transformer encoder over the condition tokens.
    pub encoder: Encoder,
    /// Sinusoidal table, rows 0..max(T, block).
    pub pe: Tensor,
    /// Dropout probability in training.
    pub dropout: f64,
    /// Length of a latent (the VQ code dimension).
    pub code_dim: usize,
}

impl ConditionNet {
    /// The networks under `p`, sized by `c`, for latents of `code_dim` numbers (randomly initialised).
    pub fn new(p: nn::Path, c: &Stage2Config, code_dim: usize) -> Self {
        let d = c.condition.d_model;
        let te = &p / "embed_timestep" / "time_embed";
        ConditionNet {
            embed_latent: linear(&p / "embed_latent", code_dim, d),
            embed_oppo: linear(&p / "embed_oppo", c.opponent_dim, d),
            embed_ctrl: c.ctrl_dim.map(|k| linear(&p / "embed_ctrl", k, d)),
            embed_ring: c.ring_condition.then(|| linear(&p / "embed_ring", RING_DIM, d)),
            time_embed_0: linear(&te / 0, d, d),
            time_embed_2: linear(&te / 2, d, d),
            mlp: linear(&p / "mlps" / 0, code_dim + d, d),
            head_blocks: (0..c.head_blocks).map(|i| HeadBlock::new(&p / "head_blocks" / i, d)).collect(),
            pose_final: linear(&p / "output_process" / "poseFinal", d, code_dim),
            mean_head: c.residual_head.then(|| linear(&p / "mean_head", d, code_dim)),
            input_process: c.unused_input_process.then(|| linear(&p / "input_process" / "poseEmbedding", code_dim, d)),
            encoder: Encoder::new(&p / "seqTransEncoder", &c.condition),
            pe: sinusoidal_table(c.diffusion_steps.max(c.block_size + 16), d, p.device()),
            dropout: c.condition.dropout,
            code_dim,
        }
    }

    /// P (B, L, d) from past latents (B, L, code), opponent features (B, L, 252) at frames 4k, optional
    /// sparse control (B, L, 27), optional ring features (B, L, RING_DIM) and optional validity mask (B, L)
    /// (1 = real, 0 = padding).
    pub fn condition(&self, latents: &Tensor, oppo: &Tensor, ctrl: Option<&Tensor>, ring: Option<&Tensor>, valid: Option<&Tensor>, train: bool) -> Tensor {
        let l = latents.size()[1];
        let mut tok = self.embed_latent.forward(latents) + self.embed_oppo.forward(oppo);
        if let (Some(e), Some(c)) = (&self.embed_ctrl, ctrl) {
            tok += e.forward(c);
        }
        if let (Some(e), Some(r)) = (&self.embed_ring, ring) {
            tok += e.forward(r);
        }
        let tok = (tok + self.pe.narrow(0, 0, l).unsqueeze(0)).dropout(self.dropout, train);
        let mask = match valid {
            Some(v) => causal_padding_mask(v),
            None => causal_mask(l, latents.device()),
        };
        self.encoder.forward(&tok, Some(&mask), train)
    }

    /// temb(t) for integer timesteps `t` (B,) → (B, d).
    pub fn time_embedding(&self, t: &Tensor) -> Tensor {
        let e = self.pe.index_select(0, t);
        self.time_embed_2.forward(&self.time_embed_0.forward(&e).silu())
    }

    /// x̂0 (B, L, code) from x_t (B, L, code), per-sequence t (B,) and the condition P (B, L, d).
    pub fn head(&self, x_t: &Tensor, t: &Tensor, cond: &Tensor) -> Tensor {
        let temb = self.time_embedding(t).unsqueeze(1);
        self.head_with_temb(x_t, &(cond + temb))
    }

    /// The head given `cond_t = P + temb(t)` already summed.
    pub fn head_with_temb(&self, x_t: &Tensor, cond_t: &Tensor) -> Tensor {
        let mut h = self.mlp.forward(&Tensor::cat(&[x_t, cond_t], -1));
        for b in &self.head_blocks {
            h = &h + b.forward(&h);
        }
        self.pose_final.forward(&h)
    }

    /// The residual variant's mean latent μ(P) (B, L, code), `None` for the paper's head.
    pub fn mean(&self, cond: &Tensor) -> Option<Tensor> {
        self.mean_head.as_ref().map(|m| m.forward(cond))
    }

    /// Whether the head is affine in x_t (the paper's), so that [`ConditionNet::fused_head`] is exact.
    pub fn head_is_affine(&self) -> bool {
        self.head_blocks.is_empty()
    }

    /// The head folded into one affine map, exact in real arithmetic because it has no activation:
    /// x̂0 = x_t·Aᵀ + (P + temb)·Bᵀ + c with A = W2·W1x, B = W2·W1c, c = W2·b1 + b2.
    pub fn fused_head(&self) -> FusedHead {
        tch::no_grad(|| self.fuse())
    }

    /// [`ConditionNet::fused_head`] with gradients, for training through the sampler.
    pub fn fuse(&self) -> FusedHead {
        {
            let w1 = &self.mlp.ws; // (d, code + d)
            let b1 = self.mlp.bs.as_ref().expect("bias");
            let w2 = &self.pose_final.ws; // (code, d)
            let b2 = self.pose_final.bs.as_ref().expect("bias");
            let code = self.code_dim as i64;
            let w1x = w1.narrow(1, 0, code);
            let w1c = w1.narrow(1, code, w1.size()[1] - code);
            FusedHead {
                a_t: w2.matmul(&w1x).tr().contiguous(),
                b_t: w2.matmul(&w1c).tr().contiguous(),
                c: w2.matmul(&b1.unsqueeze(1)).squeeze_dim(1) + b2,
            }
        }
    }
}

/// One residual block of the nonlinear head: `h + fc2(SiLU(fc1(LayerNorm(h))))`.
#[derive(Debug)]
pub struct HeadBlock {
    /// Layer norm of the block's input.
    pub norm: nn::LayerNorm,
    /// First linear layer.
    pub fc1: nn::Linear,
    /// Second linear layer.
    pub fc2: nn::Linear,
}

impl HeadBlock {
    fn new(p: nn::Path, d: usize) -> Self {
        let d = d as i64;
        HeadBlock {
            norm: nn::layer_norm(&p / "norm", vec![d], Default::default()),
            fc1: linear(&p / "fc1", d as usize, d as usize),
            // Zero-initialised output: each block starts as the identity, so training starts from the
            // paper's affine head.
            fc2: nn::linear(&p / "fc2", d, d, nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true }),
        }
    }

    fn forward(&self, h: &Tensor) -> Tensor {
        self.fc2.forward(&self.fc1.forward(&self.norm.forward(h)).silu())
    }
}

/// The affine head: x̂0 = x_t·a_t + cond_t·b_t + c.
#[derive(Debug)]
pub struct FusedHead {
    /// The head's factor on x_t (code_dim × code_dim).
    pub a_t: Tensor,
    /// The head's factor on the condition token (d_model × code_dim).
    pub b_t: Tensor,
    /// The head's constant term (code_dim).
    pub c: Tensor,
}

impl FusedHead {
    /// The x_t-independent part for a given `cond_t` (…, d) → (…, code).
    pub fn offset(&self, cond_t: &Tensor) -> Tensor {
        cond_t.matmul(&self.b_t) + &self.c
    }

    /// x̂0 from x_t and the offset computed by [`FusedHead::offset`].
    pub fn apply(&self, x_t: &Tensor, offset: &Tensor) -> Tensor {
        x_t.matmul(&self.a_t) + offset
    }

    /// The η = 0 DDIM chain of this head folded into one affine map (exact in real arithmetic: every step is
    /// affine in x_t and x̂0): z = ε·M + (P·B)·N + k. `steps` are the sampler's (t, t_prev) pairs, `temb`
    /// the time embeddings (1, d) at those t; computed in the head's kind and device.
    pub fn collapse(&self, sch: &Schedule, steps: &[(usize, Option<usize>)], temb: &[Tensor]) -> (Tensor, Tensor, Tensor) {
        let a = &self.a_t;
        let code = a.size()[0];
        let opts = (a.kind(), a.device());
        let eye = Tensor::eye(code, opts);
        let mut m = &eye * (1.0 - sch.alpha_bar(steps[0].0)).sqrt();
        let mut n = Tensor::zeros([code, code], opts);
        let mut k = Tensor::zeros([1, code], opts);
        for (&(t, prev), temb) in steps.iter().zip(temb) {
            let ab = sch.alpha_bar(t);
            let abp = prev.map_or(1.0, |p| sch.alpha_bar(p));
            let r = (1.0 / ab - 1.0).sqrt();
            // x_prev = x_t·v + x̂0·u, from ε̂ = (x_t/√ᾱ − x̂0)/r and x_prev = √ᾱ_prev·x̂0 + √(1−ᾱ_prev)·ε̂.
            let u = abp.sqrt() - (1.0 - abp).sqrt() / r;
            let v = (1.0 - abp).sqrt() / (ab.sqrt() * r);
            let g = a * u + &eye * v;
            let d_t = temb.matmul(&self.b_t) + &self.c;
            m = m.matmul(&g);
            n = n.matmul(&g) + &eye * u;
            k = k.matmul(&g) + d_t * u;
        }
        (m, n, k)
    }
}

/// Sums along the last axis with float accumulation (a tiny helper for losses).
pub fn channel_mean_sq(a: &Tensor, b: &Tensor) -> Tensor {
    (a - b).pow_tensor_scalar(2).mean_dim(-1, false, Kind::Float)
}
