//! The online motion decoder (spec §3.5–3.6): the reference's `decoder.*`.
//!
//! Tokens, in order: 4 × embed_pose(A past 4 frames), 4 × embed_root2oppo(R past 4 frames),
//! [4 × embed_ctrl(ctrl past 4 frames)], embed_latents(Z_{f−1}), embed_latents(Z_f); sinusoidal encoding and
//! dropout; a post-LN transformer with no mask. pose_head on tokens 0..3 → the next 4 frames' agent features,
//! root2oppo_head on tokens 4..7 → the next 4 frames' R (unused at inference).

use tch::nn::{self, Module};
use tch::Tensor;

use crate::config::Stage2Config;
use crate::transformer::{linear, sinusoidal_table, Encoder};

/// The online motion decoder of stage 2: from the past 4 frames, the root info, the previous and the new
/// latent, the next 4 frames.
#[derive(Debug)]
pub struct OnlineDecoder {
    /// Embedding of an agent pose feature.
    pub embed_pose: nn::Linear,
    /// Embedding of a root info row.
    pub embed_root2oppo: nn::Linear,
    /// Embedding of the sparse-control signal, for the sparse-control model.
    pub embed_ctrl: Option<nn::Linear>,
    /// Embedding of a latent (previous and new).
    pub embed_latents: nn::Linear,
    /// Output layer: the next agent pose features.
    pub pose_head: nn::Linear,
    /// Output layer: the next root info rows.
    pub root2oppo_head: nn::Linear,
    /// The transformer encoder over the decoder's tokens.
    pub encoder: Encoder,
    /// Sinusoidal position table.
    pub pe: Tensor,
    /// Dropout probability in training.
    pub dropout: f64,
}

impl OnlineDecoder {
    /// The networks under `p`, sized by `c`, for pose features of `pose_dim` and latents of `code_dim` numbers.
    pub fn new(p: nn::Path, c: &Stage2Config, pose_dim: usize, code_dim: usize) -> Self {
        let d = c.decoder.d_model;
        OnlineDecoder {
            embed_pose: linear(&p / "embed_pose", pose_dim, d),
            embed_root2oppo: linear(&p / "embed_root2oppo", c.root_dim, d),
            embed_ctrl: c.ctrl_dim.map(|k| linear(&p / "embed_ctrl", k, d)),
            embed_latents: linear(&p / "embed_latents", code_dim, d),
            pose_head: linear(&p / "pose_head", d, pose_dim),
            root2oppo_head: linear(&p / "root2oppo_head", d, c.root_dim),
            encoder: Encoder::new(&p / "seqTransEncoder", &c.decoder),
            pe: sinusoidal_table(16, d, p.device()),
            dropout: c.decoder.dropout,
        }
    }

    /// pose (N, 4, 256), root (N, 4, 5), ctrl (N, 4, 27) if sparse, z_prev and z_new (N, code)
    /// → (next pose (N, 4, 256), next R (N, 4, 5)), all normalised.
    pub fn forward(
        &self,
        pose: &Tensor,
        root: &Tensor,
        ctrl: Option<&Tensor>,
        z_prev: &Tensor,
        z_new: &Tensor,
        train: bool,
    ) -> (Tensor, Tensor) {
        let mut parts = vec![self.embed_pose.forward(pose), self.embed_root2oppo.forward(root)];
        if let (Some(e), Some(c)) = (&self.embed_ctrl, ctrl) {
            parts.push(e.forward(c));
        }
        parts.push(self.embed_latents.forward(z_prev).unsqueeze(1));
        parts.push(self.embed_latents.forward(z_new).unsqueeze(1));
        let tok = Tensor::cat(&parts, 1);
        let n = tok.size()[1];
        let tok = (tok + self.pe.narrow(0, 0, n).unsqueeze(0)).dropout(self.dropout, train);
        let out = self.encoder.forward(&tok, None, train);
        (self.pose_head.forward(&out.narrow(1, 0, 4)), self.root2oppo_head.forward(&out.narrow(1, 4, 4)))
    }
}
