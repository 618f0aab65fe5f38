//! Network and training configuration: the `paper` preset (exact sizes of spec §3) and a CPU-trainable
//! `small` preset, built by the same code. Serialised as `config.json` beside the checkpoints.

use serde::{Deserialize, Serialize};

use ringside_motion::features::{AGENT_DIM, OPPONENT_DIM, ROOT_INFO_DIM, SPARSE_DIM};

use crate::error::{PolicyError, Result};

/// Stage 1: the T2M-GPT-style VQ-VAE with the EMA/reset quantiser (spec §3.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VqConfig {
    /// Agent feature length (256).
    pub input_dim: usize,
    /// Conv width inside encoder and decoder.
    pub width: usize,
    /// Code (latent) dimension.
    pub code_dim: usize,
    /// Number of codebook entries.
    pub codebook_size: usize,
    /// Number of stride-2 downsamplings; frames per latent = 2^down_t (must be 4, the policy's d).
    pub down_t: usize,
    /// ResConv blocks per Resnet1D.
    pub depth: usize,
    /// Factor by which the dilation grows from one ResConv block to the next.
    pub dilation_growth: usize,
    /// Dilations applied largest first (the reference default).
    pub reverse_dilation: bool,
    /// EMA decay of the codebook statistics.
    pub ema_decay: f64,
    /// Commitment weight.
    pub commit_weight: f64,
    /// Training window in frames.
    pub window: usize,
}

/// Stage 2 transformer settings shared by the condition transformer and the online decoder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TransformerConfig {
    /// Width of the tokens.
    pub d_model: usize,
    /// Width of the feed-forward layers.
    pub ff: usize,
    /// Number of encoder layers.
    pub layers: usize,
    /// Number of attention heads.
    pub heads: usize,
    /// Dropout probability in training.
    pub dropout: f64,
}

/// How inference picks the DDIM timesteps (see [`crate::diffusion::Sampler`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SamplerKind {
    /// The reference's: `sample_steps` consecutive steps t = sample_steps−1..0 from q_sample(0, t), a small
    /// noise (√(1−ᾱ₄₉) ≈ 0.09 for 50 steps), so the latent is close to the head's regression output.
    #[default]
    Reference,
    /// Proper DDIM: `sample_steps` steps spread over 0..T−1 from pure noise, so the latent is a draw from
    /// the whole distribution the head learned.
    Strided,
}

/// Stage 2: history encoder, condition transformer, diffusion head and online decoder (spec §3.2–3.6).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stage2Config {
    /// The condition transformer's settings.
    pub condition: TransformerConfig,
    /// The online decoder's settings.
    pub decoder: TransformerConfig,
    /// Opponent feature length (252).
    pub opponent_dim: usize,
    /// Root info length (5).
    pub root_dim: usize,
    /// Sparse control length (27) for the sparse-control variant, or `None` for the reactive model.
    pub ctrl_dim: Option<usize>,
    /// Latents in the condition window (15 = W 60 frames).
    pub block_size: usize,
    /// Build the reference's unused `InputProcess` Linear so parameter counts and checkpoints match it.
    pub unused_input_process: bool,
    /// Diffusion steps T of the training schedule.
    pub diffusion_steps: usize,
    /// DDIM steps at sampling.
    pub sample_steps: usize,
    /// Which timesteps those DDIM steps visit at inference (default: the reference's).
    #[serde(default)]
    pub sampler: SamplerKind,
    /// `true`: the head is a deterministic regression head (the baseline): x_t is zero and t is 0.
    #[serde(default)]
    pub regression_head: bool,
    /// Beyond the paper: the ring condition (`RING_DIM` numbers saying where the ropes are, in the agent's
    /// root frame) added to every condition token; `false` is the paper's network.
    #[serde(default)]
    pub ring_condition: bool,
    /// Beyond the paper: residual SiLU blocks in the diffusion head (LayerNorm, Linear, SiLU, Linear, as in
    /// MAR's denoising MLP), so that the latent given the condition need not be Gaussian. 0 is the paper's
    /// affine head (two Linears), whose DDIM chain folds into one affine map at inference.
    #[serde(default)]
    pub head_blocks: usize,
    /// Beyond the paper: a regression mean head μ(P) (one Linear on the condition, trained on the data's
    /// latent) and the diffusion head on the residual z − μ only, as CorrDiff does for weather downscaling:
    /// the deterministic part of the next latent comes from a regression, the diffusion adds the spread
    /// around it. `false` is the paper's head.
    #[serde(default)]
    pub residual_head: bool,
    /// With `residual_head`: the factor on the sampled residual at inference (1 samples the learned
    /// distribution; 0 gives the mean head alone).
    #[serde(default = "one")]
    pub residual_scale: f64,
    /// Beyond the paper: the standard deviation of the DDIM start noise, in units of the standard normal the
    /// sampler is given (1 is the paper's sampler). With η = 0 DDIM is a deterministic map of its start
    /// noise, so this widens (above 1) or narrows (below 1) the spread of the latents drawn for a condition
    /// (the reference sampler starts from q_sample(0, t = 49) = 0.09·τ·ε, so its effect there is small);
    /// an inference setting, read at load, that the selection protocol (`scripts/select_checkpoint.py
    /// --temperatures`) tries.
    #[serde(default = "one")]
    pub sample_temperature: f64,
    /// Beyond the paper: classifier-free guidance on the opponent (Ho and Salimans 2022). The condition the
    /// head samples from is `P(no opponent) + w · (P(opponent) − P(no opponent))`, "no opponent" being the
    /// opponent features at their mean (zeros, normalised). The paper's head is affine in the condition, so
    /// this is exactly guidance on x̂0. 1 is the paper's sampler (one condition pass); above 1 the policy
    /// leans further into what the opponent makes it do. It needs a model trained with
    /// `train.opponent_dropout` to know the unconditional case; an inference setting, read at load.
    #[serde(default = "one")]
    pub guidance_scale: f64,
}

fn one() -> f64 {
    1.0
}

fn one_pass() -> usize {
    1
}

/// Optimiser and batch settings of both stages (spec §4).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Stage-1 batch size, windows.
    pub vq_batch: usize,
    /// Stage-2 batch size, sequences.
    pub policy_batch: usize,
    /// Learning rate (AdamW).
    pub lr: f64,
    /// AdamW's decoupled weight decay.
    pub weight_decay: f64,
    /// Gradient-norm clip of stage 2 (stage 1 has none).
    pub policy_clip: f64,
    /// Steps between held-out evaluations and checkpoints.
    pub eval_every: usize,
    /// Model frame rate.
    pub fps: f64,
    /// Standard deviation of the Gaussian noise added during stage-2 training to the history the networks
    /// condition on (past latents, in units of the codebook's spread, and the decoder's past frames, in
    /// normalised units), so that the policy has seen histories that are not exactly the data's, as its own
    /// generated or physics-corrected ones are. 0 is the paper's training.
    #[serde(default)]
    pub history_noise: f64,
    /// Beyond the paper: the online decoder learns on the latent the sampler draws (the model's DDIM chain
    /// run in training, from fresh noise, with gradients through it) instead of the head's x̂0 at a random t,
    /// so it learns on what it decodes at inference. `false` is the paper's training.
    #[serde(default)]
    pub decode_samples: bool,
    /// Beyond the paper: the share of history chunks (4 frames and their latent) that stage-2 training
    /// replaces by the model's own one-step prediction of them (parallel scheduled sampling), so that the
    /// policy learns to go on from a history it generated, as it does at inference. 0 is the paper's
    /// training (the data's history only).
    #[serde(default)]
    pub scheduled_sampling: f64,
    /// Passes of scheduled sampling: each predicts from the history the pass before made, so with more
    /// than one the replaced chunks follow from chunks that are predictions too.
    #[serde(default = "one_pass")]
    pub scheduled_sampling_passes: usize,
    /// Beyond the paper: the share (0 to below 1) of training sequences whose opponent features are set to
    /// their mean (zeros, normalised) in the condition, so that the model also learns the unconditional
    /// case that classifier-free guidance (`stage2.guidance_scale`) extrapolates from. 0 is the paper's
    /// training.
    #[serde(default)]
    pub opponent_dropout: f64,
    /// Beyond the paper: the decay of an exponential moving average of the stage-2 weights, updated after
    /// every optimiser step, which the run saves (and evaluates) as the model (`crate::ema`); 0 keeps the
    /// last step's weights as the paper does.
    #[serde(default)]
    pub weight_ema_decay: f64,
    /// Beyond the paper (which keeps `lr` constant): over a stage-2 run's first `lr_cosine_steps` steps the
    /// learning rate falls from `lr` to `lr_final` on a half cosine, then stays there, so that the weights
    /// a run ends on are not one draw of a noisy walk; 0 keeps `lr` constant.
    #[serde(default)]
    pub lr_cosine_steps: usize,
    /// The learning rate the cosine ends on (unused while `lr_cosine_steps` is 0).
    #[serde(default)]
    pub lr_final: f64,
    /// Beyond the paper, for a fine-tune: only the stage-2 variables whose names start with this prefix
    /// learn (for example `network.embed_ring`, the ring condition's layer); every other weight stays as
    /// `--init` gave it. Absent: every weight learns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub train_only: Option<String>,
}

impl TrainConfig {
    /// The learning rate of the optimiser step after `done` steps (counted from the run's start).
    pub fn lr_at(&self, done: usize) -> f64 {
        if self.lr_cosine_steps == 0 {
            return self.lr;
        }
        let x = (done.min(self.lr_cosine_steps) as f64) / self.lr_cosine_steps as f64;
        self.lr_final + (self.lr - self.lr_final) * 0.5 * (1.0 + (std::f64::consts::PI * x).cos())
    }
}

/// A model's whole configuration, saved as `config.json` beside its weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyConfig {
    /// `paper`, `small` or a custom name.
    pub preset: String,
    /// Stage 1: the VQ-VAE.
    pub vq: VqConfig,
    /// Stage 2: the networks of the policy.
    pub stage2: Stage2Config,
    /// Optimiser and batch settings of both stages.
    pub train: TrainConfig,
}

impl PolicyConfig {
    /// The exact sizes of spec §3 (19.42 M VQ-VAE parameters, 36.14 M stage 2).
    pub fn paper() -> Self {
        let t = TransformerConfig { d_model: 512, ff: 1024, layers: 8, heads: 4, dropout: 0.1 };
        PolicyConfig {
            preset: "paper".into(),
            vq: VqConfig {
                input_dim: AGENT_DIM,
                width: 512,
                code_dim: 512,
                codebook_size: 512,
                down_t: 2,
                depth: 3,
                dilation_growth: 3,
                reverse_dilation: true,
                ema_decay: 0.99,
                commit_weight: 0.1,
                window: 64,
            },
            stage2: Stage2Config {
                condition: t.clone(),
                decoder: t,
                opponent_dim: OPPONENT_DIM,
                root_dim: ROOT_INFO_DIM,
                ctrl_dim: None,
                block_size: 15,
                unused_input_process: true,
                diffusion_steps: 1000,
                sample_steps: 50,
                sampler: SamplerKind::Reference,
                regression_head: false,
                ring_condition: false,
                head_blocks: 0,
                residual_head: false,
                residual_scale: 1.0,
                sample_temperature: 1.0,
                guidance_scale: 1.0,
            },
            train: TrainConfig {
                vq_batch: 128,
                policy_batch: 32,
                lr: 1e-4,
                weight_decay: 0.01,
                policy_clip: 0.5,
                eval_every: 1000,
                fps: 30.0,
                history_noise: 0.0,
                decode_samples: false,
                scheduled_sampling: 0.0,
                scheduled_sampling_passes: 1,
                opponent_dropout: 0.0,
                weight_ema_decay: 0.0,
                lr_cosine_steps: 0,
                lr_final: 0.0,
                train_only: None,
            },
        }
    }

    /// A CPU-trainable preset of a few million parameters, same code and data layout.
    pub fn small() -> Self {
        let mut c = Self::paper();
        c.preset = "small".into();
        c.vq.width = 128;
        c.vq.code_dim = 128;
        c.vq.codebook_size = 256;
        let t = TransformerConfig { d_model: 256, ff: 512, layers: 3, heads: 4, dropout: 0.1 };
        c.stage2.condition = t.clone();
        c.stage2.decoder = t;
        c.stage2.unused_input_process = false;
        c.train.vq_batch = 32;
        c.train.policy_batch = 16;
        c.train.lr = 3e-4;
        c.train.eval_every = 200;
        c
    }

    /// A very small config for tests (builds and trains in seconds).
    pub fn tiny() -> Self {
        let mut c = Self::small();
        c.preset = "tiny".into();
        c.vq.width = 32;
        c.vq.code_dim = 32;
        c.vq.codebook_size = 64;
        c.vq.depth = 2;
        c.vq.window = 32;
        let t = TransformerConfig { d_model: 64, ff: 128, layers: 2, heads: 2, dropout: 0.1 };
        c.stage2.condition = t.clone();
        c.stage2.decoder = t;
        c.stage2.block_size = 8;
        c.train.vq_batch = 16;
        c.train.policy_batch = 8;
        c.train.lr = 1e-3;
        c.train.eval_every = 50;
        c
    }

    /// The preset of this name: `paper`, `small` or `tiny`.
    pub fn preset(name: &str) -> Result<Self> {
        match name {
            "paper" => Ok(Self::paper()),
            "small" => Ok(Self::small()),
            "tiny" => Ok(Self::tiny()),
            other => Err(PolicyError::Config(format!("unknown preset `{other}` (expected paper, small or tiny)"))),
        }
    }

    /// The sparse-control variant of this config (head and hands signals, spec §3.6).
    pub fn with_sparse(mut self) -> Self {
        self.stage2.ctrl_dim = Some(SPARSE_DIM);
        self
    }

    /// Frames per latent (2^down_t).
    pub fn frames_per_latent(&self) -> usize {
        1 << self.vq.down_t
    }

    /// Checks the invariants the code relies on.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(PolicyError::Config(m));
        if self.vq.input_dim != AGENT_DIM {
            return bad(format!("vq.input_dim is {}, the agent feature has {AGENT_DIM}", self.vq.input_dim));
        }
        if self.frames_per_latent() != 4 {
            return bad(format!("vq.down_t {} gives {} frames per latent; the policy needs 4", self.vq.down_t, self.frames_per_latent()));
        }
        if self.stage2.opponent_dim != OPPONENT_DIM || self.stage2.root_dim != ROOT_INFO_DIM {
            return bad(format!(
                "stage2 opponent/root dims {}/{} differ from the features' {OPPONENT_DIM}/{ROOT_INFO_DIM}",
                self.stage2.opponent_dim, self.stage2.root_dim
            ));
        }
        if let Some(c) = self.stage2.ctrl_dim {
            if c != SPARSE_DIM {
                return bad(format!("stage2.ctrl_dim {c} differs from the sparse feature's {SPARSE_DIM}"));
            }
        }
        for (name, t) in [("condition", &self.stage2.condition), ("decoder", &self.stage2.decoder)] {
            if t.heads == 0 || t.d_model % t.heads != 0 {
                return bad(format!("stage2.{name}: d_model {} is not a multiple of heads {}", t.d_model, t.heads));
            }
            if t.d_model % 2 != 0 {
                return bad(format!("stage2.{name}: d_model {} must be even (sinusoidal encoding)", t.d_model));
            }
        }
        if self.stage2.residual_head && self.stage2.regression_head {
            return bad("stage2.residual_head and stage2.regression_head exclude each other".into());
        }
        if !(self.stage2.residual_scale.is_finite() && self.stage2.residual_scale >= 0.0) {
            return bad(format!("stage2.residual_scale {} must be finite and at least 0", self.stage2.residual_scale));
        }
        if !(self.stage2.sample_temperature.is_finite() && self.stage2.sample_temperature > 0.0 && self.stage2.sample_temperature <= 4.0) {
            return bad(format!("stage2.sample_temperature {} must be finite and in (0, 4]", self.stage2.sample_temperature));
        }
        if !(0.0..=1.0).contains(&self.train.scheduled_sampling) {
            return bad(format!("train.scheduled_sampling {} must be between 0 and 1", self.train.scheduled_sampling));
        }
        if !(self.stage2.guidance_scale.is_finite() && (0.0..=10.0).contains(&self.stage2.guidance_scale)) {
            return bad(format!("stage2.guidance_scale {} must be finite and in [0, 10]", self.stage2.guidance_scale));
        }
        if !(self.train.opponent_dropout.is_finite() && (0.0..1.0).contains(&self.train.opponent_dropout)) {
            return bad(format!("train.opponent_dropout {} must be finite and in [0, 1)", self.train.opponent_dropout));
        }
        if self.train.scheduled_sampling_passes == 0 {
            return bad("train.scheduled_sampling_passes must be at least 1".into());
        }
        if !(self.train.history_noise.is_finite() && self.train.history_noise >= 0.0) {
            return bad(format!("train.history_noise {} must be finite and at least 0", self.train.history_noise));
        }
        if !(self.train.weight_ema_decay.is_finite() && (0.0..1.0).contains(&self.train.weight_ema_decay)) {
            return bad(format!("train.weight_ema_decay {} must be in [0, 1)", self.train.weight_ema_decay));
        }
        if !(self.train.lr.is_finite() && self.train.lr > 0.0) {
            return bad(format!("train.lr {} must be finite and above 0", self.train.lr));
        }
        if !(self.train.lr_final.is_finite() && self.train.lr_final >= 0.0 && self.train.lr_final <= self.train.lr) {
            return bad(format!("train.lr_final {} must be finite, at least 0 and at most train.lr {}", self.train.lr_final, self.train.lr));
        }
        if self.stage2.block_size < 2 {
            return bad("stage2.block_size must be at least 2".into());
        }
        if self.stage2.sample_steps == 0 || self.stage2.sample_steps > self.stage2.diffusion_steps {
            return bad(format!(
                "stage2.sample_steps {} must be in 1..={}",
                self.stage2.sample_steps, self.stage2.diffusion_steps
            ));
        }
        if !self.vq.window.is_multiple_of(self.frames_per_latent()) {
            return bad(format!("vq.window {} is not a multiple of 4", self.vq.window));
        }
        Ok(())
    }

    /// The configuration as pretty-printed JSON (the `config.json` format).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("config serialises")
    }

    /// Parses and validates a `config.json`.
    pub fn from_json(text: &str) -> Result<Self> {
        let c: PolicyConfig = serde_json::from_str(text).map_err(|e| PolicyError::Config(format!("config.json: {e}")))?;
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_validate_and_round_trip() {
        for c in [PolicyConfig::paper(), PolicyConfig::small(), PolicyConfig::tiny(), PolicyConfig::paper().with_sparse()] {
            c.validate().unwrap();
            assert_eq!(PolicyConfig::from_json(&c.to_json()).unwrap(), c);
        }
        assert!(PolicyConfig::preset("huge").is_err());
        let mut c = PolicyConfig::small();
        c.vq.down_t = 3;
        assert!(c.validate().unwrap_err().to_string().contains("frames per latent"));
    }

    #[test]
    fn the_sampler_defaults_to_the_reference_and_can_be_named() {
        let mut v: serde_json::Value = serde_json::from_str(&PolicyConfig::small().to_json()).unwrap();
        v["stage2"].as_object_mut().unwrap().remove("sampler");
        // A model written before the field existed samples as the reference does.
        assert_eq!(PolicyConfig::from_json(&v.to_string()).unwrap().stage2.sampler, SamplerKind::Reference);
        v["stage2"]["sampler"] = "strided".into();
        assert_eq!(PolicyConfig::from_json(&v.to_string()).unwrap().stage2.sampler, SamplerKind::Strided);
        v["stage2"]["sampler"] = "fast".into();
        assert!(PolicyConfig::from_json(&v.to_string()).is_err());
    }

    #[test]
    fn guidance_and_opponent_dropout_default_to_the_papers_and_are_checked() {
        let mut v: serde_json::Value = serde_json::from_str(&PolicyConfig::small().to_json()).unwrap();
        v["stage2"].as_object_mut().unwrap().remove("guidance_scale");
        v["train"].as_object_mut().unwrap().remove("opponent_dropout");
        // A model written before the fields existed trains and samples as the paper does.
        let c = PolicyConfig::from_json(&v.to_string()).unwrap();
        assert_eq!((c.stage2.guidance_scale, c.train.opponent_dropout), (1.0, 0.0));
        for bad in [-0.1, 10.5, f64::NAN, f64::INFINITY] {
            let mut c = PolicyConfig::small();
            c.stage2.guidance_scale = bad;
            assert!(c.validate().unwrap_err().to_string().contains("stage2.guidance_scale"), "{bad}");
        }
        for bad in [-0.1, 1.0, f64::NAN] {
            let mut c = PolicyConfig::small();
            c.train.opponent_dropout = bad;
            assert!(c.validate().unwrap_err().to_string().contains("train.opponent_dropout"), "{bad}");
        }
    }

    #[test]
    fn the_sample_temperature_defaults_to_the_papers_and_is_checked() {
        let mut v: serde_json::Value = serde_json::from_str(&PolicyConfig::small().to_json()).unwrap();
        v["stage2"].as_object_mut().unwrap().remove("sample_temperature");
        // A model written before the field existed samples as the paper does.
        assert_eq!(PolicyConfig::from_json(&v.to_string()).unwrap().stage2.sample_temperature, 1.0);
        for bad in [0.0, -1.0, 4.5, f64::NAN, f64::INFINITY] {
            let mut c = PolicyConfig::small();
            c.stage2.sample_temperature = bad;
            assert!(c.validate().unwrap_err().to_string().contains("stage2.sample_temperature"), "{bad}");
        }
    }

    #[test]
    fn the_learning_rate_falls_on_a_half_cosine_then_holds() {
        let mut t = PolicyConfig::small().train;
        let lr = t.lr;
        assert_eq!((t.lr_at(0), t.lr_at(10_000)), (lr, lr), "no schedule: constant, as the paper");
        t.lr_cosine_steps = 100;
        t.lr_final = 1e-5;
        assert_eq!(t.lr_at(0), lr);
        assert!((t.lr_at(50) - (lr + 1e-5) / 2.0).abs() < 1e-12, "half way: the mean, {}", t.lr_at(50));
        assert!((t.lr_at(25) - (1e-5 + (lr - 1e-5) * (0.5 + 0.5 * 0.5f64.sqrt()))).abs() < 1e-12);
        assert!((0..100).all(|i| t.lr_at(i + 1) < t.lr_at(i)), "falls at every step");
        assert_eq!((t.lr_at(100), t.lr_at(5000)), (1e-5, 1e-5));
        // A model written before the fields existed keeps a constant rate.
        let mut v: serde_json::Value = serde_json::from_str(&PolicyConfig::small().to_json()).unwrap();
        v["train"].as_object_mut().unwrap().remove("lr_cosine_steps");
        v["train"].as_object_mut().unwrap().remove("lr_final");
        assert_eq!(PolicyConfig::from_json(&v.to_string()).unwrap().train.lr_cosine_steps, 0);
        // A rate that rises, or is not a number, is refused with the field's name.
        let mut c = PolicyConfig::small();
        c.train.lr_final = 2.0 * c.train.lr;
        assert!(c.validate().unwrap_err().to_string().contains("train.lr_final"));
        c.train.lr_final = f64::NAN;
        assert!(c.validate().unwrap_err().to_string().contains("train.lr_final"));
        c.train.lr_final = 0.0;
        c.train.lr = f64::INFINITY;
        assert!(c.validate().unwrap_err().to_string().contains("train.lr "));
    }
}
