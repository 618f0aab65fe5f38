//! The reaction policy driving one or both fighters: the two fighters' policy histories (fed with the
//! **corrected** pose of every frame, whoever controls the fighter), the current round's predictions, and
//! the bundled default model.
//!
//! One policy round is 4 frames (spec §5.2): at its first frame every policy fighter predicts its next 4
//! agent features from the histories (batched when both are policy-driven); each frame one feature is
//! reconstructed from the fighter's corrected last state (§2.8), corrected by the physics, and appended to
//! both histories; after the 4th frame the round's latent joins the fighter's latents. The DDIM start noise
//! comes from the env's seeded generator, so a bout depends on its seed only.

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use ringside_motion::features::AgentFeature;
use ringside_motion::Pose;
use ringside_policy::{History, Policy, Prediction};

/// The bundled default model, relative to the repository root.
pub const DEFAULT_MODEL: &str = "assets/models/default";

fn model_dir() -> PathBuf {
    let here = PathBuf::from(DEFAULT_MODEL);
    if here.exists() {
        here
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(DEFAULT_MODEL)
    }
}

/// A loaded policy shared by every env of a process. libtorch tensors are not `Sync`, so calls take turns.
pub type SharedPolicy = Arc<Mutex<Policy>>;

/// The default model, loaded once per process (on the CPU, one libtorch thread: the envs' own threads share
/// the cores).
pub fn default_policy() -> Result<SharedPolicy, String> {
    static CELL: OnceLock<Result<SharedPolicy, String>> = OnceLock::new();
    CELL.get_or_init(|| {
        ringside_policy::set_threads(1);
        Policy::load(&model_dir(), tch::Device::Cpu).map(|p| Arc::new(Mutex::new(p))).map_err(|e| format!("{}: {e}", model_dir().display()))
    })
    .clone()
}

/// Standard normal sample (Box–Muller) from the env's generator.
fn gaussian(rng: &mut Pcg64Mcg) -> f32 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

pub struct Brain {
    policy: SharedPolicy,
    /// Which fighters the policy drives.
    drives: [bool; 2],
    histories: [History; 2],
    pending: [Option<Prediction>; 2],
    /// Frame within the current round, 0..4.
    k: usize,
}

impl Brain {
    /// Starts both histories from each fighter's last 4 frames (at least 4, same length).
    pub fn start(policy: SharedPolicy, drives: [bool; 2], seeds: [&[Pose]; 2]) -> Result<Brain, String> {
        let (a, b) = policy.lock().expect("policy lock").start(seeds[0], seeds[1]).map_err(|e| e.to_string())?;
        Ok(Brain { policy, drives, histories: [a, b], pending: [None, None], k: 0 })
    }

    /// This frame's agent feature for each policy fighter (predicting a new round when one begins).
    pub fn features(&mut self, rng: &mut Pcg64Mcg) -> Result<[Option<AgentFeature>; 2], String> {
        if self.k == 0 {
            let idx: Vec<usize> = (0..2).filter(|&i| self.drives[i]).collect();
            let policy = self.policy.lock().expect("policy lock");
            let code = policy.cfg.vq.code_dim;
            let noise: Vec<f32> = (0..idx.len() * code).map(|_| gaussian(rng)).collect();
            let pairs: Vec<(&History, &History)> = idx.iter().map(|&i| (&self.histories[i], &self.histories[1 - i])).collect();
            let preds = policy.predict_batch_with_noise(&pairs, &noise).map_err(|e| e.to_string())?;
            for (i, p) in idx.into_iter().zip(preds) {
                self.pending[i] = Some(p);
            }
        }
        Ok([0, 1].map(|i| self.pending[i].as_ref().map(|p| p.features[self.k])))
    }

    /// Appends both fighters' corrected frame to both histories; ends the round after its 4th frame.
    pub fn observe(&mut self, corrected: [&Pose; 2]) {
        for (h, p) in self.histories.iter_mut().zip(corrected) {
            h.push_observed(*p);
        }
        self.k += 1;
        if self.k == 4 {
            self.k = 0;
            for i in 0..2 {
                if let Some(p) = self.pending[i].take() {
                    self.histories[i].push_latent(p.latent);
                }
            }
        }
    }

    /// The history the policy of fighter `i` reads (its last frame is the corrected pose).
    pub fn history(&self, i: usize) -> &History {
        &self.histories[i]
    }
}
