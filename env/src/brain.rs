//! The reaction policy driving fighters: the two fighters' policy histories (fed with the **corrected** pose
//! of every frame, whoever controls the fighter), what each predicted fighter's next round is built from
//! (DDIM noise, a latent or residual action, sparse-control signals), the round's predictions, and the
//! bundled models.
//!
//! One policy round is 4 frames (spec §5.2): at its first frame every predicted fighter predicts its next 4
//! agent features from the histories; each frame one feature is reconstructed from the fighter's corrected
//! last state (§2.8), corrected by the physics, and appended to both histories; after the 4th frame the
//! round's latent joins the fighter's latents. The DDIM start noise comes from the env's seeded generator,
//! so a bout depends on its seed only.
//!
//! A round's predictions are made in two halves so a vector env can batch them across bouts: the env draws
//! the round's inputs ([`Brain::begin_round`]), anyone runs the [`Brain::queries`] (one batch per model) and
//! hands the results back ([`Brain::set_prediction`]); [`Brain::predict`] does all of it for one bout.

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use rand::Rng;
use rand_pcg::Pcg64Mcg;
use ringside_motion::features::{sparse_control, AgentFeature, SparseFeature, SPARSE_DIM};
use ringside_motion::root::RootFrame;
use ringside_motion::Pose;
use ringside_policy::{Control, History, LatentChoice, Policy, Prediction, Query, SignalSource};

/// The bundled default model (the reactive policy), relative to the assets folder.
pub const DEFAULT_MODEL: &str = "models/default";
/// The bundled sparse-control model (head and hands signals), relative to the assets folder.
pub const SPARSE_MODEL: &str = "models/sparse";

/// A bundled model's directory, in the assets folder that [`ringside_motion::assets`] finds. Where none is
/// found the path stays relative (`assets/<rel>`), so loading it fails with an error that names it; the
/// bundled capture, loaded first, says why none was found.
pub fn bundled_model_dir(rel: &str) -> PathBuf {
    match ringside_motion::assets::dir() {
        Ok(d) => d.join(rel),
        Err(_) => Path::new("assets").join(rel),
    }
}

/// A loaded policy shared by every env of a process. libtorch tensors are not `Sync`, so calls take turns.
pub type SharedPolicy = Arc<Mutex<Policy>>;

/// The model in `dir`, loaded once per process (on the CPU) and shared by every env that names it.
pub fn load_policy(dir: &Path) -> Result<SharedPolicy, String> {
    static CACHE: OnceLock<Mutex<HashMap<PathBuf, SharedPolicy>>> = OnceLock::new();
    let key = dir.canonicalize().map_err(|e| format!("model directory {}: {e}", dir.display()))?;
    let mut cache = CACHE.get_or_init(Default::default).lock().expect("model cache lock");
    if let Some(p) = cache.get(&key) {
        return Ok(p.clone());
    }
    // One libtorch thread, always: the envs' own threads share the cores, and a GEMM split over more
    // threads sums in another order on some CPUs (an AMD EPYC here), so a bout would depend on the thread
    // count.
    ringside_policy::set_threads(1);
    let p = Policy::load(dir, tch::Device::Cpu).map(|p| Arc::new(Mutex::new(p))).map_err(|e| format!("{}: {e}", dir.display()))?;
    cache.insert(key, p.clone());
    Ok(p)
}

/// The bundled default model.
pub fn default_policy() -> Result<SharedPolicy, String> {
    load_policy(&bundled_model_dir(DEFAULT_MODEL))
}

/// The bundled sparse-control model.
pub fn sparse_policy() -> Result<SharedPolicy, String> {
    load_policy(&bundled_model_dir(SPARSE_MODEL))
}

/// Runs `queries` as one batch per model (models in the order they first appear, queries in their order),
/// on `threads` libtorch threads (1 again afterwards), and hands each prediction back with its key. With
/// more than one thread the result may depend on the count (see [`crate::VecEnv::set_policy_threads`]).
pub fn predict_by_model<K: Copy>(queries: &[(K, &SharedPolicy, Query)], threads: usize) -> Result<Vec<(K, Prediction)>, String> {
    let mut models: Vec<&SharedPolicy> = Vec::new();
    for (_, m, _) in queries {
        if !models.iter().any(|x| Arc::ptr_eq(x, m)) {
            models.push(m);
        }
    }
    let mut out = Vec::with_capacity(queries.len());
    for m in models {
        let group: Vec<&(K, &SharedPolicy, Query)> = queries.iter().filter(|q| Arc::ptr_eq(q.1, m)).collect();
        let batch: Vec<Query> = group.iter().map(|q| q.2).collect();
        let policy = m.lock().expect("policy lock");
        if threads != 1 {
            ringside_policy::set_threads(threads);
        }
        let preds = policy.predict(&batch);
        if threads != 1 {
            ringside_policy::set_threads(1);
        }
        out.extend(group.into_iter().map(|q| q.0).zip(preds.map_err(|e| e.to_string())?));
    }
    Ok(out)
}

/// Standard normal sample (Box–Muller) from the env's generator.
fn gaussian(rng: &mut Pcg64Mcg) -> f32 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random();
    ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
}

/// How a fighter's next round is predicted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Role {
    /// Not predicted (external pose actions, a replay, the scripted boxer): its history only feeds the
    /// opponent's policy.
    None,
    /// The reactive policy as trained.
    Policy,
    /// The caller's latent replaces the diffusion sample.
    Latent,
    /// The caller's offset is added to the diffusion sample.
    Residual,
    /// The sparse-control model, steered by the caller's head and hands signals.
    Sparse,
}

/// The sparse-control signal of every recent history frame (raw): frame f holds the head and hands target
/// of frame f + 4 in the root frame of frame f (spec §2.5).
#[derive(Clone, Debug)]
struct SignalLog {
    signals: VecDeque<SparseFeature>,
    /// Absolute frame of `signals[0]`.
    first: usize,
    cap: usize,
}

impl SignalSource for SignalLog {
    fn signal(&self, f: usize) -> SparseFeature {
        let i = f.saturating_sub(self.first).min(self.signals.len() - 1);
        self.signals[i]
    }
}

impl SignalLog {
    fn push(&mut self, s: SparseFeature) {
        if self.signals.len() == self.cap {
            self.signals.pop_front();
            self.first += 1;
        }
        self.signals.push_back(s);
    }
}

/// The policy side of a bout: the models that predict the fighters, both fighters' histories and the round
/// being predicted (4 frames per round).
pub struct Brain {
    /// The model predicting each fighter (None: not predicted).
    models: [Option<SharedPolicy>; 2],
    roles: [Role; 2],
    histories: [History; 2],
    signals: [Option<SignalLog>; 2],
    /// This round's DDIM noise and latent action (raw code space) of each predicted fighter.
    noise: [Vec<f32>; 2],
    latent_action: [Vec<f32>; 2],
    pending: [Option<Prediction>; 2],
    /// Frame within the current round, 0..4.
    k: usize,
}

impl Brain {
    /// Starts both histories from each fighter's last 4 frames (at least 4, same length). `models[i]` predicts
    /// fighter i in `roles[i]` (both `None` or both set). Each history's latents come from the VQ-VAE of the
    /// model that predicts it (the default model's for a fighter nobody predicts).
    pub fn start(models: [Option<SharedPolicy>; 2], roles: [Role; 2], seeds: [&[Pose]; 2]) -> Result<Brain, String> {
        let any = models.iter().flatten().next().ok_or("a brain needs a predicted fighter")?;
        let [ma, mb] = [0, 1].map(|i| models[i].as_ref().unwrap_or(any));
        let start = |m: &SharedPolicy| m.lock().expect("policy lock").start(seeds[0], seeds[1]).map_err(|e| e.to_string());
        // One start gives both histories; a second model only for a fighter another model reads.
        let (a, b_of_a) = start(ma)?;
        let b = if Arc::ptr_eq(ma, mb) { b_of_a } else { start(mb)?.1 };
        let histories = [a, b];
        let signals = [0, 1].map(|i| {
            (roles[i] == Role::Sparse).then(|| {
                let h = &histories[i];
                let cap = 4 * h.block + 8;
                // Seed frames hold still: the target of each is its own head and hands.
                let signals = (0..h.len()).map(|f| sparse_control(&h.frame(f).root, &h.frame(f).pose)).collect();
                SignalLog { signals, first: 0, cap }
            })
        });
        Ok(Brain {
            models,
            roles,
            histories,
            signals,
            noise: [Vec::new(), Vec::new()],
            latent_action: [Vec::new(), Vec::new()],
            pending: [None, None],
            k: 0,
        })
    }

    /// How each fighter is predicted.
    pub fn roles(&self) -> [Role; 2] {
        self.roles
    }

    /// The model of fighter `i`, when it is predicted.
    pub fn model(&self, i: usize) -> Option<&SharedPolicy> {
        self.models[i].as_ref()
    }

    /// Whether the next frame starts a round (and so needs predictions).
    pub fn at_round_start(&self) -> bool {
        self.k == 0
    }

    /// Draws this round's DDIM noise for every predicted fighter, in fighter order, from the env's generator.
    pub fn begin_round(&mut self, rng: &mut Pcg64Mcg) {
        for i in 0..2 {
            if let Some(m) = &self.models[i] {
                let code = m.lock().expect("policy lock").cfg.vq.code_dim;
                self.noise[i] = (0..code).map(|_| gaussian(rng)).collect();
            }
        }
    }

    /// Sets fighter i's latent (Latent role) or residual (Residual role) of this round from its normalised
    /// action `a`: a latent is `mean + a·std` of the codebook, a residual `a·std`.
    pub fn set_latent_action(&mut self, i: usize, a: &[f32]) -> Result<(), String> {
        let m = self.models[i].as_ref().ok_or("this fighter is not predicted")?;
        let n = &m.lock().expect("policy lock").latent_norm;
        if a.len() != n.dim() {
            return Err(format!("expected {} latent numbers, got {}", n.dim(), a.len()));
        }
        self.latent_action[i] = match self.roles[i] {
            Role::Latent => a.iter().zip(&n.mean).zip(&n.std).map(|((x, m), s)| m + x * s).collect(),
            Role::Residual => a.iter().zip(&n.std).map(|(x, s)| x * s).collect(),
            r => return Err(format!("a latent action for a fighter in role {r:?}")),
        };
        Ok(())
    }

    /// Appends fighter i's sparse-control signal for the frame about to be generated (27 numbers, normalised
    /// with the sparse model's control statistics).
    pub fn push_signal(&mut self, i: usize, a: &[f32]) -> Result<(), String> {
        let m = self.models[i].as_ref().ok_or("this fighter is not predicted")?;
        if a.len() != SPARSE_DIM {
            return Err(format!("expected {SPARSE_DIM} control numbers, got {}", a.len()));
        }
        let mut s = [0f32; SPARSE_DIM];
        s.copy_from_slice(a);
        m.lock().expect("policy lock").norms.ctrl.denormalize(&mut s);
        let log = self.signals[i].as_mut().ok_or("this fighter is not sparse-controlled")?;
        log.push(s);
        Ok(())
    }

    /// This round's queries, `(fighter, model, query)`, one per predicted fighter (after
    /// [`Brain::begin_round`] and the actions of the round).
    pub fn queries(&self) -> Vec<(usize, &SharedPolicy, Query<'_>)> {
        let mut out = Vec::new();
        for i in 0..2 {
            let Some(m) = &self.models[i] else { continue };
            let latent = match self.roles[i] {
                Role::Latent => LatentChoice::Given(&self.latent_action[i]),
                Role::Residual => LatentChoice::Offset(&self.latent_action[i]),
                _ => LatentChoice::Sampled,
            };
            let control = self.signals[i].as_ref().map(|log| Control::Signals(log));
            let q = Query { own: &self.histories[i], opponent: &self.histories[1 - i], noise: Some(&self.noise[i]), latent, control };
            out.push((i, m, q));
        }
        out
    }

    /// Sets the prediction of fighter `i` for the next round.
    pub fn set_prediction(&mut self, i: usize, p: Prediction) {
        self.pending[i] = Some(p);
    }

    /// Runs this round's queries, one batch per model.
    pub fn predict(&mut self) -> Result<(), String> {
        let results = predict_by_model(&self.queries(), 1)?;
        for (i, p) in results {
            self.set_prediction(i, p);
        }
        Ok(())
    }

    /// This frame's agent feature for each predicted fighter (after the round's predictions).
    pub fn features(&self) -> Result<[Option<AgentFeature>; 2], String> {
        let mut out = [None, None];
        for i in 0..2 {
            if self.models[i].is_some() {
                let p = self.pending[i].as_ref().ok_or("the round's prediction is missing")?;
                out[i] = Some(p.features[self.k]);
            }
        }
        Ok(out)
    }

    /// Appends both fighters' corrected frame to both histories; ends the round after its 4th frame. A
    /// predicted fighter's frame keeps its own root (`roots[i]`: the integrated root moved with the
    /// correction) and the prediction it came from ([`History::push_corrected`]); the others' roots are
    /// derived from their poses. A sparse-controlled fighter without a new signal for the frame (none was
    /// pushed) holds still.
    pub fn observe(&mut self, corrected: [&Pose; 2], roots: [&RootFrame; 2]) {
        for i in 0..2 {
            match &self.pending[i] {
                Some(p) => self.histories[i].push_corrected(&p.features[self.k], *corrected[i], *roots[i]),
                None => self.histories[i].push_observed(*corrected[i]),
            }
            let h = &self.histories[i];
            if let Some(log) = &mut self.signals[i] {
                while log.first + log.signals.len() < h.len() {
                    let f = h.len() - 1;
                    log.push(sparse_control(&h.frame(f).root, &h.frame(f).pose));
                }
            }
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
