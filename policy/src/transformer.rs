//! A post-LN transformer encoder with the semantics of PyTorch's `nn.TransformerEncoderLayer`
//! (`norm_first=False`, LayerNorm eps 1e-5, GELU, dropout on attention weights, after attention, inside the
//! feed-forward and after it), the sinusoidal positional encoding of MDM, and the causal mask (spec §3.2).
//!
//! Parameter names follow PyTorch (`layers.{i}.self_attn.in_proj_weight`, `linear1`, `norm1`, ...), so a
//! checkpoint loads into `nn.TransformerEncoder` directly. Layout here is batch-first (B, L, D); the
//! reference's sequence-first layout gives the same numbers.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::config::TransformerConfig;

/// One post-LN encoder layer.
#[derive(Debug)]
pub struct EncoderLayer {
    in_proj_weight: Tensor,
    in_proj_bias: Tensor,
    out_proj: nn::Linear,
    linear1: nn::Linear,
    linear2: nn::Linear,
    norm1: nn::LayerNorm,
    norm2: nn::LayerNorm,
    heads: i64,
    dropout: f64,
}

/// PyTorch's default initialisation of Linear and Conv layers: weight and bias U(−1/√fan_in, 1/√fan_in)
/// (tch's default Kaiming-ReLU weights are √6 ≈ 2.45× wider, which blows up the deep conv stacks).
pub fn torch_default_init(fan_in: usize) -> nn::Init {
    let b = 1.0 / (fan_in as f64).sqrt();
    nn::Init::Uniform { lo: -b, up: b }
}

/// A linear layer `i → o` initialised as PyTorch's `nn.Linear`.
pub fn linear(p: nn::Path, i: usize, o: usize) -> nn::Linear {
    let init = torch_default_init(i);
    nn::linear(p, i as i64, o as i64, nn::LinearConfig { ws_init: init, bs_init: Some(init), bias: true })
}

impl EncoderLayer {
    /// A layer under `p` sized by `c`, initialised as PyTorch's.
    pub fn new(p: nn::Path, c: &TransformerConfig) -> Self {
        let d = c.d_model as i64;
        // PyTorch: xavier_uniform in_proj, zero biases.
        let bound = (6.0 / (d + 3 * d) as f64).sqrt();
        let sa = &p / "self_attn";
        let in_proj_weight = sa.var("in_proj_weight", &[3 * d, d], nn::Init::Uniform { lo: -bound, up: bound });
        let in_proj_bias = sa.var("in_proj_bias", &[3 * d], nn::Init::Const(0.0));
        let out_proj = nn::linear(
            &sa / "out_proj",
            d,
            d,
            nn::LinearConfig { ws_init: torch_default_init(d as usize), bs_init: Some(nn::Init::Const(0.0)), bias: true },
        );
        EncoderLayer {
            in_proj_weight,
            in_proj_bias,
            out_proj,
            linear1: linear(&p / "linear1", c.d_model, c.ff),
            linear2: linear(&p / "linear2", c.ff, c.d_model),
            norm1: nn::layer_norm(&p / "norm1", vec![d], Default::default()),
            norm2: nn::layer_norm(&p / "norm2", vec![d], Default::default()),
            heads: c.heads as i64,
            dropout: c.dropout,
        }
    }

    /// Multi-head self-attention; `mask` is additive, broadcastable to (B, H, L, L).
    fn attention(&self, x: &Tensor, mask: Option<&Tensor>, train: bool) -> Tensor {
        let (b, l, d) = x.size3().expect("attention input is (B, L, D)");
        let hd = d / self.heads;
        let qkv = x.linear(&self.in_proj_weight, Some(&self.in_proj_bias));
        let qkv = qkv.view([b, l, 3, self.heads, hd]).permute([2, 0, 3, 1, 4]);
        let (q, k, v) = (qkv.get(0), qkv.get(1), qkv.get(2));
        let q = q * (1.0 / (hd as f64).sqrt());
        let mut att = q.matmul(&k.transpose(-2, -1));
        if let Some(m) = mask {
            att += m;
        }
        let att = att.softmax(-1, Kind::Float).dropout(self.dropout, train);
        let out = att.matmul(&v).permute([0, 2, 1, 3]).reshape([b, l, d]);
        self.out_proj.forward(&out)
    }

    /// Self-attention then feed-forward, each with a residual and a post-norm; `mask` hides keys, `train` turns dropout on.
    pub fn forward(&self, x: &Tensor, mask: Option<&Tensor>, train: bool) -> Tensor {
        let a = self.attention(x, mask, train).dropout(self.dropout, train);
        let x = self.norm1.forward(&(x + a));
        let h = self.linear1.forward(&x).gelu("none").dropout(self.dropout, train);
        let f = self.linear2.forward(&h).dropout(self.dropout, train);
        self.norm2.forward(&(x + f))
    }
}

/// A stack of encoder layers with no final norm (`nn.TransformerEncoder(layer, n)`).
#[derive(Debug)]
pub struct Encoder {
    /// The layers, applied in order.
    pub layers: Vec<EncoderLayer>,
}

impl Encoder {
    /// Registers `layers.{i}.*` under `p`.
    pub fn new(p: nn::Path, c: &TransformerConfig) -> Self {
        let lp = &p / "layers";
        Encoder { layers: (0..c.layers).map(|i| EncoderLayer::new(&lp / i, c)).collect() }
    }

    /// Runs the layers in order.
    pub fn forward(&self, x: &Tensor, mask: Option<&Tensor>, train: bool) -> Tensor {
        let mut h = x.shallow_clone();
        for layer in &self.layers {
            h = layer.forward(&h, mask, train);
        }
        h
    }
}

/// Additive mask (L, L): 0 on and below the diagonal, −inf above (each position sees itself and earlier).
pub fn causal_mask(l: i64, device: tch::Device) -> Tensor {
    let upper = Tensor::ones([l, l], (Kind::Float, device)).triu(1);
    Tensor::zeros([l, l], (Kind::Float, device)).masked_fill(&upper.eq(1.0), f64::NEG_INFINITY)
}

/// Causal mask combined with a key-padding mask (`valid` (B, L), 1 = real, 0 = padding): (B, 1, L, L).
pub fn causal_padding_mask(valid: &Tensor) -> Tensor {
    let (_, l) = valid.size2().expect("valid is (B, L)");
    let causal = causal_mask(l, valid.device());
    let pad = valid.eq(0.0).to_kind(Kind::Float).unsqueeze(1).unsqueeze(1); // (B,1,1,L)
    let pad = pad.masked_fill(&pad.eq(1.0), f64::NEG_INFINITY);
    causal.unsqueeze(0).unsqueeze(0) + pad
}

/// The sinusoidal table of MDM's `PositionalEncoding` (sin on even channels, cos on odd, base 10000),
/// rows 0..max_len, computed with the same operations as PyTorch so the values agree to the last bit.
pub fn sinusoidal_table(max_len: usize, d: usize, device: tch::Device) -> Tensor {
    let position = Tensor::arange(max_len as i64, (Kind::Float, device)).unsqueeze(1);
    let div_term =
        (Tensor::arange_start_step(0, d as i64, 2, (Kind::Float, device)) * (-(10000f64.ln()) / d as f64)).exp();
    let arg = &position * &div_term;
    let pe = Tensor::zeros([max_len as i64, d as i64], (Kind::Float, device));
    pe.slice(1, 0, d as i64, 2).copy_(&arg.sin());
    pe.slice(1, 1, d as i64, 2).copy_(&arg.cos());
    pe
}
