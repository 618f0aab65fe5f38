//! Stage 1: the T2M-GPT-style VQ-VAE (spec §3.1). Channels-first convolutions, 2 stride-2 downsamplings,
//! Resnet1D blocks with dilations applied largest first, and `QuantizeEMAReset`: EMA codebook (μ = 0.99),
//! dead codes reset from the rows of the current batch, codebook initialised from the first batch.
//!
//! Parameter names follow the PyTorch module structure (`encoder.model.0.weight`,
//! `encoder.model.2.1.model.0.conv1.weight`, `quantizer.codebook`, ...).

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::config::VqConfig;

fn conv(p: nn::Path, i: usize, o: usize, k: i64, stride: i64, padding: i64, dilation: i64) -> nn::Conv1D {
    let init = crate::transformer::torch_default_init(i * k as usize);
    nn::conv1d(p, i as i64, o as i64, k, nn::ConvConfig { stride, padding, dilation, ws_init: init, bs_init: init, ..Default::default() })
}

/// x + conv2(k1)(relu(conv1(k3, dilation δ, pad δ)(relu(x)))).
#[derive(Debug)]
struct ResBlock {
    conv1: nn::Conv1D,
    conv2: nn::Conv1D,
}

impl ResBlock {
    fn forward(&self, x: &Tensor) -> Tensor {
        let h = self.conv1.forward(&x.relu());
        x + self.conv2.forward(&h.relu())
    }
}

#[derive(Debug)]
struct Resnet1D {
    blocks: Vec<ResBlock>,
}

impl Resnet1D {
    fn new(p: nn::Path, c: &VqConfig) -> Self {
        let mut dil: Vec<i64> = (0..c.depth).map(|d| (c.dilation_growth as i64).pow(d as u32)).collect();
        if c.reverse_dilation {
            dil.reverse();
        }
        let mp = &p / "model";
        let blocks = dil
            .iter()
            .enumerate()
            .map(|(k, &d)| {
                let bp = &mp / k;
                ResBlock {
                    conv1: conv(&bp / "conv1", c.width, c.width, 3, 1, d, d),
                    conv2: conv(&bp / "conv2", c.width, c.width, 1, 1, 0, 1),
                }
            })
            .collect();
        Resnet1D { blocks }
    }

    fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = x.shallow_clone();
        for b in &self.blocks {
            h = b.forward(&h);
        }
        h
    }
}

/// The VQ-VAE encoder: features (B, T, 256) to latents (B, code, T/4) by strided 1D convolutions.
#[derive(Debug)]
pub struct VqEncoder {
    conv_in: nn::Conv1D,
    downs: Vec<(nn::Conv1D, Resnet1D)>,
    conv_out: nn::Conv1D,
}

impl VqEncoder {
    fn new(p: nn::Path, c: &VqConfig) -> Self {
        let m = &p / "model";
        let conv_in = conv(&m / 0, c.input_dim, c.width, 3, 1, 1, 1);
        let downs = (0..c.down_t)
            .map(|i| {
                let s = &m / (2 + i);
                (conv(&s / 0, c.width, c.width, 4, 2, 1, 1), Resnet1D::new(&s / 1, c))
            })
            .collect();
        let conv_out = conv(&m / (2 + c.down_t), c.width, c.code_dim, 3, 1, 1, 1);
        VqEncoder { conv_in, downs, conv_out }
    }

    /// (B, C_in, T) → (B, code, T / 4).
    pub fn forward(&self, x: &Tensor) -> Tensor {
        let mut h = self.conv_in.forward(x).relu();
        for (d, r) in &self.downs {
            h = r.forward(&d.forward(&h));
        }
        self.conv_out.forward(&h)
    }
}

/// The VQ-VAE decoder: latents back to features by upsampling 1D convolutions.
#[derive(Debug)]
pub struct VqDecoder {
    conv_in: nn::Conv1D,
    ups: Vec<(Resnet1D, nn::Conv1D)>,
    conv_mid: nn::Conv1D,
    conv_out: nn::Conv1D,
}

impl VqDecoder {
    fn new(p: nn::Path, c: &VqConfig) -> Self {
        let m = &p / "model";
        let conv_in = conv(&m / 0, c.code_dim, c.width, 3, 1, 1, 1);
        let ups = (0..c.down_t)
            .map(|i| {
                let s = &m / (2 + i);
                (Resnet1D::new(&s / 0, c), conv(&s / 2, c.width, c.width, 3, 1, 1, 1))
            })
            .collect();
        let conv_mid = conv(&m / (2 + c.down_t), c.width, c.width, 3, 1, 1, 1);
        let conv_out = conv(&m / (4 + c.down_t), c.width, c.input_dim, 3, 1, 1, 1);
        VqDecoder { conv_in, ups, conv_mid, conv_out }
    }

    /// (B, code, L) → (B, C_in, 4L).
    pub fn forward(&self, z: &Tensor) -> Tensor {
        let mut h = self.conv_in.forward(z).relu();
        for (r, c) in &self.ups {
            h = c.forward(&r.forward(&h).repeat_interleave_self_int(2, 2, None));
        }
        let h = self.conv_mid.forward(&h).relu();
        self.conv_out.forward(&h)
    }
}

/// The EMA/reset quantiser. `codebook`, `code_sum`, `code_count` and `initialised` are non-trainable
/// variables, so a checkpoint resumes exactly.
#[derive(Debug)]
pub struct Quantizer {
    /// The code vectors (K, code).
    pub codebook: Tensor,
    code_sum: Tensor,
    code_count: Tensor,
    initialised: Tensor,
    mu: f64,
    k: i64,
    dim: i64,
}

/// The result of one quantiser pass.
pub struct Quantized {
    /// Straight-through quantised latents (B, code, L).
    pub z_q: Tensor,
    /// Code indices (B, L).
    pub indices: Tensor,
    /// MSE(z_e, sg(z_q)).
    pub commit: Tensor,
    /// Perplexity of the code use in the pass (K when every code is used evenly).
    pub perplexity: f64,
}

impl Quantizer {
    fn new(p: nn::Path, c: &VqConfig) -> Self {
        let (k, d) = (c.codebook_size as i64, c.code_dim as i64);
        Quantizer {
            codebook: p.zeros_no_train("codebook", &[k, d]),
            code_sum: p.zeros_no_train("code_sum", &[k, d]),
            code_count: p.zeros_no_train("code_count", &[k]),
            initialised: p.zeros_no_train("initialised", &[1]),
            mu: c.ema_decay,
            k,
            dim: d,
        }
    }

    /// Nearest code by L2 distance, rows of `x` (N, code) → (N,).
    pub fn nearest(&self, x: &Tensor) -> Tensor {
        let kw = self.codebook.tr();
        let dist = x.pow_tensor_scalar(2).sum_dim_intlist(-1, true, Kind::Float) - x.matmul(&kw) * 2.0
            + kw.pow_tensor_scalar(2).sum_dim_intlist(0, true, Kind::Float);
        dist.argmin(-1, false)
    }

    /// At least `k` rows: the batch repeated with a little noise when it has fewer (T2M-GPT's `_tile`).
    fn tile(&self, x: &Tensor) -> Tensor {
        let n = x.size()[0];
        if n < self.k {
            let reps = (self.k + n - 1) / n;
            let std = 0.01 / (self.dim as f64).sqrt();
            let out = x.repeat([reps, 1]);
            &out + out.randn_like() * std
        } else {
            x.shallow_clone()
        }
    }

    /// Whether the codebook has been initialised from data (on the first training batch).
    pub fn is_initialised(&self) -> bool {
        f64::try_from(&self.initialised).unwrap_or(0.0) > 0.5
    }

    fn init_codebook(&mut self, x: &Tensor) {
        let out = self.tile(x).narrow(0, 0, self.k);
        self.codebook.copy_(&out);
        self.code_sum.copy_(&out);
        let _ = self.code_count.fill_(1.0);
        let _ = self.initialised.fill_(1.0);
    }

    fn update(&mut self, x: &Tensor, idx: &Tensor) -> f64 {
        let n = x.size()[0];
        let mut onehot = Tensor::zeros([self.k, n], (Kind::Float, x.device()));
        let _ = onehot.scatter_value_(0, &idx.view([1, n]), 1.0);
        let sum = onehot.matmul(x);
        let count = onehot.sum_dim_intlist(-1, false, Kind::Float);
        let rand = self.tile(x).narrow(0, 0, self.k);
        let new_sum = &self.code_sum * self.mu + sum * (1.0 - self.mu);
        let new_count = &self.code_count * self.mu + &count * (1.0 - self.mu);
        self.code_sum.copy_(&new_sum);
        self.code_count.copy_(&new_count);
        let usage = new_count.ge(1.0).to_kind(Kind::Float).view([self.k, 1]);
        let update = &new_sum / new_count.view([self.k, 1]);
        let cb = &usage * update + (1.0 - &usage) * rand;
        self.codebook.copy_(&cb);
        let prob = &count / count.sum(Kind::Float);
        f64::try_from((-(&prob * (&prob + 1e-7).log()).sum(Kind::Float)).exp()).unwrap_or(f64::NAN)
    }

    /// Quantises encoder output `z` (B, code, L). In training mode the codebook is initialised (first call)
    /// and updated by EMA with dead-code reset.
    pub fn forward(&mut self, z: &Tensor, train: bool) -> Quantized {
        let (b, c, l) = z.size3().expect("(B, code, L)");
        let x = z.permute([0, 2, 1]).reshape([b * l, c]);
        let mut perplexity = f64::NAN;
        // As T2M-GPT: the codes are looked up before the EMA/reset update changes the codebook.
        let (idx, xq) = if train {
            tch::no_grad(|| {
                let xd = x.detach();
                if !self.is_initialised() {
                    self.init_codebook(&xd);
                }
                let idx = self.nearest(&xd);
                let xq = self.codebook.index_select(0, &idx);
                perplexity = self.update(&xd, &idx);
                (idx, xq)
            })
        } else {
            tch::no_grad(|| {
                let idx = self.nearest(&x);
                let xq = self.codebook.index_select(0, &idx);
                (idx, xq)
            })
        };
        let commit = x.mse_loss(&xq.detach(), tch::Reduction::Mean);
        let st = &x + (&xq - &x).detach();
        Quantized {
            z_q: st.view([b, l, c]).permute([0, 2, 1]),
            indices: idx.view([b, l]),
            commit,
            perplexity,
        }
    }

    /// Codebook vectors of `indices` (any shape) → (..., code).
    pub fn dequantize(&self, indices: &Tensor) -> Tensor {
        let s = indices.size();
        let mut out = s.clone();
        out.push(self.dim);
        self.codebook.index_select(0, &indices.flatten(0, -1)).view(out.as_slice())
    }
}

/// The whole VQ-VAE. Inputs and outputs are **normalised** agent features (B, T, 256).
#[derive(Debug)]
pub struct VqVae {
    /// Features to latents.
    pub encoder: VqEncoder,
    /// Latents to features.
    pub decoder: VqDecoder,
    /// Latents to codebook vectors.
    pub quantizer: Quantizer,
}

/// Output of a training/eval pass.
pub struct VqOutput {
    /// Reconstructed features (B, T, 256), normalised.
    pub recon: Tensor,
    /// Commitment loss, MSE(z_e, sg(z_q)).
    pub commit: Tensor,
    /// Code indices (B, L).
    pub indices: Tensor,
    /// Perplexity of the code use.
    pub perplexity: f64,
}

impl VqVae {
    /// The networks under `p`, sized by `c`, randomly initialised.
    pub fn new(p: nn::Path, c: &VqConfig) -> Self {
        VqVae {
            encoder: VqEncoder::new(&p / "encoder", c),
            decoder: VqDecoder::new(&p / "decoder", c),
            quantizer: Quantizer::new(&p / "quantizer", c),
        }
    }

    /// Continuous encoder output (B, T, 256) → (B, L, code).
    pub fn encode_continuous(&self, x: &Tensor) -> Tensor {
        self.encoder.forward(&x.permute([0, 2, 1])).permute([0, 2, 1])
    }

    /// Code indices (B, L) of normalised features (B, T, 256).
    pub fn encode(&self, x: &Tensor) -> Tensor {
        let z = self.encode_continuous(x);
        let (b, l, c) = z.size3().unwrap();
        self.quantizer.nearest(&z.reshape([b * l, c])).view([b, l])
    }

    /// Latents (B, L, code) → normalised features (B, 4L, 256).
    pub fn decode(&self, z: &Tensor) -> Tensor {
        self.decoder.forward(&z.permute([0, 2, 1])).permute([0, 2, 1])
    }

    /// Encode, quantise (straight-through), decode.
    pub fn forward(&mut self, x: &Tensor, train: bool) -> VqOutput {
        let z = self.encoder.forward(&x.permute([0, 2, 1]));
        let q = self.quantizer.forward(&z, train);
        let recon = self.decoder.forward(&q.z_q).permute([0, 2, 1]);
        VqOutput { recon, commit: q.commit, indices: q.indices, perplexity: q.perplexity }
    }
}
