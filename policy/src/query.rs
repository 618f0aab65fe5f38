//! What one fighter's policy step is asked for: its history and its opponent's, the DDIM start noise, what
//! happens to the sampled latent (kept, replaced by a given latent, or offset), and, for the sparse-control
//! model, where the head and hands signals come from.

use ringside_motion::features::{sparse_control, SparseFeature};
use ringside_motion::Pose;

use crate::data::CTRL_LEAD;
use crate::history::History;

/// The new latent Z̃_f of a step.
#[derive(Clone, Copy, Debug)]
pub enum LatentChoice<'a> {
    /// The diffusion head's sample (the policy as trained).
    Sampled,
    /// This latent instead of the sample (code_dim numbers, the VQ code space): the condition transformer
    /// and diffusion head are skipped in effect, the online decoder turns it into 4 frames.
    Given(&'a [f32]),
    /// The sample plus this offset (code_dim numbers).
    Offset(&'a [f32]),
}

/// Precomputed sparse-control signals, one per absolute history frame (raw, not normalised).
pub trait SignalSource {
    /// The raw sparse-control signal for absolute frame `frame`.
    fn signal(&self, frame: usize) -> SparseFeature;
}

/// Where the sparse-control signal of a history frame comes from (spec §2.5: the head and hands of frame
/// f + 4 in the root frame of frame f).
#[derive(Clone, Copy)]
pub enum Control<'a> {
    /// A GT motion (absolute frames, as the history counts them): its head and hands steer the fighter.
    Targets(&'a [Pose]),
    /// The signal of each absolute history frame, already computed.
    Signals(&'a dyn SignalSource),
}

impl Control<'_> {
    /// The raw signal of frame `f` of `own`.
    pub fn signal(&self, own: &History, f: usize) -> SparseFeature {
        match self {
            Control::Targets(gt) => sparse_control(&own.frame(f).root, &gt[(f + CTRL_LEAD).min(gt.len() - 1)]),
            Control::Signals(s) => s.signal(f),
        }
    }

    pub(crate) fn is_empty(&self) -> bool {
        matches!(self, Control::Targets(gt) if gt.is_empty())
    }
}

/// One fighter's step.
#[derive(Clone, Copy)]
pub struct Query<'a> {
    /// The acting fighter's history.
    pub own: &'a History,
    /// The opponent's history.
    pub opponent: &'a History,
    /// The DDIM start noise (code_dim standard-normal numbers); `None` draws it from libtorch's generator.
    pub noise: Option<&'a [f32]>,
    /// What happens to the sampled latent.
    pub latent: LatentChoice<'a>,
    /// Required by, and only accepted by, the sparse-control model.
    pub control: Option<Control<'a>>,
}

impl<'a> Query<'a> {
    /// The plain step: sampled latent, libtorch noise, no control.
    pub fn new(own: &'a History, opponent: &'a History) -> Query<'a> {
        Query { own, opponent, noise: None, latent: LatentChoice::Sampled, control: None }
    }
}
