//! Training data from two-fighter bout `.npz` files (spec §1.5, §2, §4.1–4.2).
//!
//! Each bout gives, for each role (agent = fighter 0 or 1) and each phase offset d (0..src_fps/30 when the
//! source rate is at least 30 fps; interpolated between source frames when the ratio is not an integer), a 30-fps sequence of features. The split
//! is temporal inside every sequence: the first `int(0.8·FN)//4·4` frames train, the rest test; the test
//! set keeps phase 0 only (both roles). The r_dis centre is the midpoint of the two roots at each part's first
//! frame.
//!
//! A bout that carries its controllers' proposals (`ringside bout --targets`: in physics `dynamic`, the
//! targets its bodies tracked) trains on pairs of what happened and what was meant: the history is the
//! simulated motion, as the policy's own history is in that mode, and the motion to predict is the
//! controller's proposed next frames, each taken from the simulated frame before it ([`target_features`]).
//! A policy trained on kinematic motion alone sees a simulated body lag its proposals and follows the lag.

use std::path::{Path, PathBuf};

use rand::Rng;
use ringside_motion::features::{
    opponent_feature, ring_feature, root_info, sparse_control, velocities, agent_feature, centre_between, AgentFeature,
    OpponentFeature, RingFeature, RootInfo, SparseFeature, AGENT_DIM, OPPONENT_DIM, RING_DIM, RING_HALF_SIDE_M, ROOT_INFO_DIM,
    SPARSE_DIM,
};
use ringside_motion::formats::bout::Bout;
use ringside_motion::normalize::Normalizer;
use ringside_motion::resample::resample;
use ringside_motion::root::root_frames;
use ringside_motion::Pose;
use tch::{Device, Kind, Tensor};

use crate::error::{PolicyError, Result};

/// Control-signal lead in model frames (one latent, spec §2.5).
pub const CTRL_LEAD: usize = 4;

/// One agent-vs-opponent sequence at the model rate (raw, not normalised).
#[derive(Clone, Debug, Default)]
pub struct Sequence {
    /// Name of the sequence (its file, fighter and part), for reports.
    pub name: String,
    /// The agent's features (Eq. 2), one per frame.
    pub agent: Vec<AgentFeature>,
    /// The opponent's features (Eq. 3), one per frame.
    pub opponent: Vec<OpponentFeature>,
    /// Root info (Eq. 5), one per frame.
    pub root: Vec<RootInfo>,
    /// Sparse-control features, one per frame.
    pub ctrl: Vec<SparseFeature>,
    /// Where the ropes are (the project's ring), for the ring-conditioned variant.
    pub ring: Vec<RingFeature>,
    /// The motion to predict, one per frame, when it is not `agent` itself: the controller's proposals
    /// ([`target_features`]); empty otherwise.
    pub target: Vec<AgentFeature>,
}

impl Sequence {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.agent.len()
    }
    /// Whether the sequence has no frames.
    pub fn is_empty(&self) -> bool {
        self.agent.is_empty()
    }
}

/// Features of `agent` against `opponent` for frames 1..n (frame 0 is the "previous" of frame 1).
pub fn sequence_features(name: String, agent: &[Pose], opponent: &[Pose], fps: f64) -> Sequence {
    let n = agent.len().min(opponent.len());
    let mut s = Sequence { name, ..Default::default() };
    if n < 2 {
        return s;
    }
    let ra = root_frames(&agent[..n]);
    let ro = root_frames(&opponent[..n]);
    let centre = centre_between(&ra[1], &ro[1]);
    for i in 1..n {
        s.agent.push(agent_feature(&ra[i - 1], &ra[i], &agent[i], &velocities(&agent[i - 1], &agent[i], fps)));
        s.opponent.push(opponent_feature(&ra[i], &opponent[i], &velocities(&opponent[i - 1], &opponent[i], fps)));
        s.root.push(root_info(&ra[i], &ro[i - 1], centre));
        s.ctrl.push(sparse_control(&ra[i], &agent[(i + CTRL_LEAD).min(n - 1)]));
        s.ring.push(ring_feature(&ra[i], RING_HALF_SIDE_M));
    }
    s
}

/// Agent features of the proposals `target` (frames 1..n) as seen from the motion `agent` that happened:
/// frame i is the proposal for i taken from where the agent was at i − 1 (its root's step and velocities
/// from `agent[i − 1]`), as the policy's prediction is played from its simulated state.
pub fn target_features(agent: &[Pose], target: &[Pose], fps: f64) -> Vec<AgentFeature> {
    let n = agent.len().min(target.len());
    let ra = root_frames(&agent[..n]);
    let mut last = ringside_motion::root::across_vector(&agent[0]);
    (1..n)
        .map(|i| {
            let root = ringside_motion::root::carried_root_frame(&target[i], &mut last);
            agent_feature(&ra[i - 1], &root, &target[i], &velocities(&agent[i - 1], &target[i], fps))
        })
        .collect()
}

/// The sequences a model trains and is evaluated on, split into train and held-out parts.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    /// The training sequences.
    pub train: Vec<Sequence>,
    /// The held-out sequences.
    pub test: Vec<Sequence>,
    /// The held-out parts as poses (agent, opponent) at the model rate, for the generation metrics.
    pub test_poses: Vec<(String, Vec<Pose>, Vec<Pose>)>,
    /// The files the data was read from.
    pub files: Vec<PathBuf>,
}

/// The `.npz` files of `dir` (sorted), or `dir` itself when it is a file.
pub fn bout_files(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.is_file() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let rd = std::fs::read_dir(dir).map_err(|e| PolicyError::io(dir, e))?;
    let mut files: Vec<PathBuf> =
        rd.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == "npz")).collect();
    files.sort();
    if files.is_empty() {
        return Err(PolicyError::Data(format!("{}: no .npz bout files", dir.display())));
    }
    Ok(files)
}

impl Dataset {
    /// Loads every two-fighter bout of `dir` (a directory of `.npz` or one file) at `fps`.
    pub fn load(dir: &Path, fps: f64) -> Result<Dataset> {
        let mut ds = Dataset::default();
        for f in bout_files(dir)? {
            let bout = Bout::read(&f)?;
            if bout.fighters.len() != 2 {
                return Err(PolicyError::Data(format!("{}: has {} fighter(s), training needs 2", f.display(), bout.fighters.len())));
            }
            ds.add_bout(&f.display().to_string(), &bout, fps)?;
            ds.files.push(f);
        }
        if ds.train.is_empty() {
            return Err(PolicyError::Data(format!("{}: no usable sequences", dir.display())));
        }
        Ok(ds)
    }

    /// [`Dataset::load`] of several sets, one after the other (each bout keeps its own train/held-out split).
    pub fn load_all(dirs: &[PathBuf], fps: f64) -> Result<Dataset> {
        if dirs.is_empty() {
            return Err(PolicyError::Data("no training data given".into()));
        }
        let mut ds = Dataset::default();
        for dir in dirs {
            let one = Dataset::load(dir, fps)?;
            ds.train.extend(one.train);
            ds.test.extend(one.test);
            ds.test_poses.extend(one.test_poses);
            ds.files.extend(one.files);
        }
        Ok(ds)
    }

    /// Adds both roles of `bout` (each fighter as the agent against the other), or only the fighters its
    /// metadata names in `agents` (a list of 0 and/or 1: `ringside windows` names the punchers of a window).
    pub fn add_bout(&mut self, name: &str, bout: &Bout, fps: f64) -> Result<()> {
        let roles = agent_roles(name, &bout.metadata)?;
        let targets = bout.targets(Path::new(name))?;
        if targets.is_some() && bout.fps != fps {
            return Err(PolicyError::Data(format!("{name}: a bout with target_positions must be at the model's {fps} fps (it is at {}): its proposals are not resampled", bout.fps)));
        }
        let ratio = bout.fps / fps;
        // Integer ratios (120 → 30) give the reference's exact phases; other rates (100 → 30) interpolate.
        let phases = if ratio >= 1.0 { (ratio + 1e-6).floor() as usize } else { 1 };
        for phase in 0..phases {
            let clips: Vec<Vec<Pose>> = bout
                .fighters
                .iter()
                .map(|c| resample(c, fps, phase as f64).map(|c| c.poses))
                .collect::<std::result::Result<_, _>>()?;
            for &role in &roles {
                let (a, o) = (&clips[role], &clips[1 - role]);
                let n = a.len().min(o.len());
                if n < 10 {
                    continue;
                }
                let fnum = (n - 1) / 4 * 4;
                let ntrain = ((0.8 * fnum as f64) as usize) / 4 * 4;
                let tag = format!("{name}#role{role}#phase{phase}");
                let mut train = sequence_features(format!("{tag}#train"), &a[..ntrain + 1], &o[..ntrain + 1], fps);
                if let Some(t) = &targets {
                    train.target = target_features(&a[..ntrain + 1], &t[role].poses[..ntrain + 1], fps);
                }
                self.train.push(train);
                if phase == 0 && fnum > ntrain {
                    self.test.push(sequence_features(format!("{tag}#test"), &a[ntrain..fnum + 1], &o[ntrain..fnum + 1], fps));
                    self.test_poses.push((format!("{tag}#test"), a[ntrain..fnum + 1].to_vec(), o[ntrain..fnum + 1].to_vec()));
                }
            }
        }
        Ok(())
    }

    /// Frames over all training sequences.
    pub fn train_frames(&self) -> usize {
        self.train.iter().map(Sequence::len).sum()
    }
}

/// The fighters of a two-fighter bout that training takes as the agent: its metadata's `agents` when present.
fn agent_roles(name: &str, metadata: &serde_json::Value) -> Result<Vec<usize>> {
    let Some(agents) = metadata.get("agents") else { return Ok(vec![0, 1]) };
    let bad = || PolicyError::Data(format!("{name}: metadata `agents` is {agents}, expected a list of 0 and/or 1"));
    let list = agents.as_array().filter(|l| !l.is_empty()).ok_or_else(bad)?;
    let role = |v: &serde_json::Value| v.as_u64().filter(|&r| r < 2).map(|r| r as usize).ok_or_else(bad);
    let mut roles = list.iter().map(role).collect::<Result<Vec<_>>>()?;
    roles.sort_unstable();
    roles.dedup();
    Ok(roles)
}

/// The four normalisers (spec §2.6) fitted on the train sequences.
#[derive(Clone, Debug, PartialEq)]
pub struct Norms {
    /// Statistics of the agent features.
    pub pose: Normalizer,
    /// Statistics of the opponent features.
    pub oppo: Normalizer,
    /// Statistics of the root info.
    pub root: Normalizer,
    /// Statistics of the sparse-control features.
    pub ctrl: Normalizer,
}

/// File names of the four statistics in a model directory, in the order pose, opponent, root, control.
pub const NORM_FILES: [&str; 4] = ["pose_series.npy", "oppo_pose.npy", "root_info.npy", "ctrl_info.npy"];

impl Norms {
    /// Fits the four normalisers on the training sequences.
    pub fn fit(train: &[Sequence]) -> Result<Norms> {
        let cat = |f: &dyn Fn(&Sequence) -> Vec<Vec<f32>>| -> Vec<Vec<f32>> { train.iter().flat_map(f).collect() };
        let a = cat(&|s| s.agent.iter().map(|x| x.to_vec()).collect());
        let o = cat(&|s| s.opponent.iter().map(|x| x.to_vec()).collect());
        let r = cat(&|s| s.root.iter().map(|x| x.to_vec()).collect());
        let c = cat(&|s| s.ctrl.iter().map(|x| x.to_vec()).collect());
        Ok(Norms { pose: Normalizer::fit(&a)?, oppo: Normalizer::fit(&o)?, root: Normalizer::fit(&r)?, ctrl: Normalizer::fit(&c)? })
    }

    /// Writes the four statistics into the model directory `dir`.
    pub fn save(&self, dir: &Path) -> Result<()> {
        for (n, f) in [&self.pose, &self.oppo, &self.root, &self.ctrl].iter().zip(NORM_FILES) {
            n.save(&dir.join(f))?;
        }
        Ok(())
    }

    /// Reads the four statistics from the model directory `dir`, checking their lengths.
    pub fn load(dir: &Path) -> Result<Norms> {
        let l = |f: &str, d: usize| Normalizer::load(&dir.join(f), Some(d));
        Ok(Norms {
            pose: l(NORM_FILES[0], AGENT_DIM)?,
            oppo: l(NORM_FILES[1], OPPONENT_DIM)?,
            root: l(NORM_FILES[2], ROOT_INFO_DIM)?,
            ctrl: l(NORM_FILES[3], SPARSE_DIM)?,
        })
    }
}

/// Normalised rows of one kind, flattened.
fn norm_rows<const C: usize>(rows: &[[f32; C]], n: &Normalizer) -> Vec<f32> {
    let mut out = Vec::with_capacity(rows.len() * C);
    for r in rows {
        let mut x = *r;
        n.normalize(&mut x);
        out.extend_from_slice(&x);
    }
    out
}

/// A sequence normalised and flattened, ready for batching.
#[derive(Clone, Debug)]
pub struct NormSequence {
    /// Number of frames.
    pub frames: usize,
    /// Normalised agent features, frames × agent dim, row-major.
    pub agent: Vec<f32>,
    /// Normalised opponent features, frames × opponent dim.
    pub opponent: Vec<f32>,
    /// Normalised root info, frames × 5.
    pub root: Vec<f32>,
    /// Normalised sparse-control features, frames × 27.
    pub ctrl: Vec<f32>,
    /// Ring features (not normalised: they are O(1) by construction).
    pub ring: Vec<f32>,
    /// Normalised features of the motion to predict when it is not `agent` ([`Sequence::target`]); empty
    /// otherwise.
    pub target: Vec<f32>,
    /// Codebook vectors (L, code) of the whole sequence (stage 2), filled by [`attach_latents`]: of
    /// `target` when there is one.
    pub latents: Vec<f32>,
}

/// Normalises and flattens every sequence with `norms`.
pub fn normalise(seqs: &[Sequence], norms: &Norms) -> Vec<NormSequence> {
    seqs.iter()
        .map(|s| NormSequence {
            frames: s.len(),
            agent: norm_rows(&s.agent, &norms.pose),
            opponent: norm_rows(&s.opponent, &norms.oppo),
            root: norm_rows(&s.root, &norms.root),
            ctrl: norm_rows(&s.ctrl, &norms.ctrl),
            ring: s.ring.iter().flatten().copied().collect(),
            target: norm_rows(&s.target, &norms.pose),
            latents: Vec::new(),
        })
        .collect()
}

/// A batch of VQ windows (B, W, 256) drawn uniformly over sequences long enough, then uniformly in time.
pub fn vq_batch(seqs: &[NormSequence], batch: usize, window: usize, rng: &mut impl Rng, device: Device) -> Result<Tensor> {
    let ok: Vec<&NormSequence> = seqs.iter().filter(|s| s.frames >= window).collect();
    if ok.is_empty() {
        return Err(PolicyError::Data(format!("no sequence has the {window} frames of a VQ window")));
    }
    let mut buf = Vec::with_capacity(batch * window * AGENT_DIM);
    for _ in 0..batch {
        let s = ok[rng.random_range(0..ok.len())];
        let start = rng.random_range(0..=s.frames - window);
        buf.extend_from_slice(&s.agent[start * AGENT_DIM..(start + window) * AGENT_DIM]);
    }
    Ok(Tensor::from_slice(&buf).view([batch as i64, window as i64, AGENT_DIM as i64]).to_device(device))
}

/// Deterministic held-out VQ windows: consecutive non-overlapping windows of every sequence (at most `max`).
pub fn vq_eval_windows(seqs: &[NormSequence], window: usize, max: usize, device: Device) -> Option<Tensor> {
    let mut buf = Vec::new();
    let mut n = 0;
    'outer: for s in seqs {
        let mut start = 0;
        while start + window <= s.frames {
            buf.extend_from_slice(&s.agent[start * AGENT_DIM..(start + window) * AGENT_DIM]);
            n += 1;
            if n >= max {
                break 'outer;
            }
            start += window;
        }
    }
    (n > 0).then(|| Tensor::from_slice(&buf).view([n as i64, window as i64, AGENT_DIM as i64]).to_device(device))
}

/// One stage-2 window (spec §4.2) copied into flat buffers, zero padded: latents [sid, sid+Lw), frames
/// [4·sid, 4·sid + 4·Lw).
fn push_window(s: &NormSequence, sid: usize, lw: usize, code: usize, sparse: bool, out: &mut WindowBuffers) {
    let nl = s.latents.len() / code;
    for k in 0..lw {
        let li = sid + k;
        if li < nl {
            out.latents.extend_from_slice(&s.latents[li * code..(li + 1) * code]);
            out.mask.push(1.0);
        } else {
            out.latents.extend(std::iter::repeat_n(0.0, code));
            out.mask.push(0.0);
        }
    }
    for f in 0..4 * lw {
        let fi = 4 * sid + f;
        // A frame counts when its latent exists (the sequence is cut to a multiple of 4).
        if fi < s.frames && fi / 4 < nl {
            out.pose.extend_from_slice(&s.agent[fi * AGENT_DIM..(fi + 1) * AGENT_DIM]);
            out.oppo.extend_from_slice(&s.opponent[fi * OPPONENT_DIM..(fi + 1) * OPPONENT_DIM]);
            out.root.extend_from_slice(&s.root[fi * ROOT_INFO_DIM..(fi + 1) * ROOT_INFO_DIM]);
            if sparse {
                out.ctrl.extend_from_slice(&s.ctrl[fi * SPARSE_DIM..(fi + 1) * SPARSE_DIM]);
            }
            out.ring.extend_from_slice(&s.ring[fi * RING_DIM..(fi + 1) * RING_DIM]);
            out.pose_mask.push(1.0);
        } else {
            out.pose.extend(std::iter::repeat_n(0.0, AGENT_DIM));
            out.oppo.extend(std::iter::repeat_n(0.0, OPPONENT_DIM));
            out.root.extend(std::iter::repeat_n(0.0, ROOT_INFO_DIM));
            if sparse {
                out.ctrl.extend(std::iter::repeat_n(0.0, SPARSE_DIM));
            }
            out.ring.extend(std::iter::repeat_n(0.0, RING_DIM));
            out.pose_mask.push(0.0);
        }
    }
}

#[derive(Default)]
struct WindowBuffers {
    latents: Vec<f32>,
    pose: Vec<f32>,
    oppo: Vec<f32>,
    root: Vec<f32>,
    ctrl: Vec<f32>,
    ring: Vec<f32>,
    mask: Vec<f32>,
    pose_mask: Vec<f32>,
}

impl WindowBuffers {
    fn into_batch(self, b: usize, lw: usize, code: usize, sparse: bool, device: Device) -> crate::model::Stage2Batch {
        let (b, lw, f) = (b as i64, lw as i64, 4 * lw as i64);
        let t = |v: &[f32], shape: &[i64]| Tensor::from_slice(v).view(shape).to_device(device);
        crate::model::Stage2Batch {
            latents: t(&self.latents, &[b, lw, code as i64]),
            pose: t(&self.pose, &[b, f, AGENT_DIM as i64]),
            oppo: t(&self.oppo, &[b, f, OPPONENT_DIM as i64]),
            root: t(&self.root, &[b, f, ROOT_INFO_DIM as i64]),
            ctrl: sparse.then(|| t(&self.ctrl, &[b, f, SPARSE_DIM as i64])),
            ring: t(&self.ring, &[b, f, RING_DIM as i64]),
            mask: t(&self.mask, &[b, lw]),
            pose_mask: t(&self.pose_mask, &[b, f]),
        }
    }
}

/// A random stage-2 batch: sequences uniformly (whatever their length), then sid uniformly in [0, L−2].
pub fn stage2_batch(
    seqs: &[NormSequence],
    batch: usize,
    lw: usize,
    code: usize,
    sparse: bool,
    rng: &mut impl Rng,
    device: Device,
) -> Result<crate::model::Stage2Batch> {
    let ok: Vec<&NormSequence> = seqs.iter().filter(|s| s.latents.len() / code >= 2).collect();
    if ok.is_empty() {
        return Err(PolicyError::Data("no sequence has the 2 latents (8 frames) of a stage-2 window".into()));
    }
    let mut buf = WindowBuffers::default();
    for _ in 0..batch {
        let s = ok[rng.random_range(0..ok.len())];
        let nl = s.latents.len() / code;
        let sid = rng.random_range(0..=nl - 2);
        push_window(s, sid, lw, code, sparse, &mut buf);
    }
    Ok(buf.into_batch(batch, lw, code, sparse, device))
}

/// Deterministic held-out stage-2 windows: sid = 0, Lw−1, 2(Lw−1), … of every sequence (at most `max`).
pub fn stage2_eval_batch(seqs: &[NormSequence], max: usize, lw: usize, code: usize, sparse: bool, device: Device) -> Option<crate::model::Stage2Batch> {
    let mut buf = WindowBuffers::default();
    let mut n = 0;
    'outer: for s in seqs {
        let nl = s.latents.len() / code;
        let mut sid = 0;
        while nl >= 2 && sid + 2 <= nl {
            push_window(s, sid, lw, code, sparse, &mut buf);
            n += 1;
            if n >= max {
                break 'outer;
            }
            sid += lw - 1;
        }
    }
    (n > 0).then(|| buf.into_batch(n, lw, code, sparse, device))
}

/// Encodes every whole sequence with the (frozen) VQ-VAE and stores its codebook vectors (spec §4.1): of
/// the motion to predict, the controller's proposals where the sequence has them.
pub fn attach_latents(seqs: &mut [NormSequence], vq: &crate::vqvae::VqVae, device: Device) {
    tch::no_grad(|| {
        for s in seqs.iter_mut() {
            let t = s.frames / 4 * 4;
            if t < 4 {
                s.latents.clear();
                continue;
            }
            let motion = if s.target.is_empty() { &s.agent } else { &s.target };
            let x = Tensor::from_slice(&motion[..t * AGENT_DIM]).view([1, t as i64, AGENT_DIM as i64]).to_device(device);
            let idx = vq.encode(&x);
            let z = vq.quantizer.dequantize(&idx).squeeze_dim(0).to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
            s.latents = Vec::<f32>::try_from(z.flatten(0, -1)).expect("latents to vec");
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::synthetic_bout;

    #[test]
    fn metadata_agents_choose_the_roles_and_bad_ones_name_the_bout() {
        let mut bout = synthetic_bout(120, 30.0);
        let roles = |bout: &Bout| {
            let mut ds = Dataset::default();
            ds.add_bout("w.npz", bout, 30.0).map(|_| ds.train.iter().map(|s| s.name.clone()).collect::<Vec<_>>())
        };
        assert_eq!(roles(&bout).unwrap(), vec!["w.npz#role0#phase0#train", "w.npz#role1#phase0#train"]);
        bout.metadata = serde_json::json!({"agents": [1]});
        let one = roles(&bout).unwrap();
        assert_eq!(one, vec!["w.npz#role1#phase0#train"]);
        let mut full = Dataset::default();
        full.add_bout("w.npz", &synthetic_bout(120, 30.0), 30.0).unwrap();
        let mut only = Dataset::default();
        only.add_bout("w.npz", &bout, 30.0).unwrap();
        assert_eq!(only.train[0].agent, full.train[1].agent, "role 1 is fighter 1 against fighter 0, as without agents");
        bout.metadata = serde_json::json!({"agents": [1, 0, 1]});
        assert_eq!(roles(&bout).unwrap().len(), 2);
        for bad in [serde_json::json!([2]), serde_json::json!([]), serde_json::json!("red"), serde_json::json!([-1])] {
            bout.metadata = serde_json::json!({ "agents": bad });
            let e = roles(&bout).unwrap_err().to_string();
            assert!(e.contains("w.npz") && e.contains("`agents`"), "{e}");
        }
    }

    #[test]
    fn a_bout_with_proposals_predicts_them_from_the_motion_that_happened() {
        let bout = synthetic_bout(120, 30.0);
        let mut plain = Dataset::default();
        plain.add_bout("b.npz", &bout, 30.0).unwrap();
        assert!(plain.train.iter().all(|s| s.target.is_empty()), "a bout without proposals predicts its own motion");
        // Proposals that are the motion itself give the motion's own features.
        let mut same = bout.clone();
        same.set_targets(&bout.fighters).unwrap();
        let mut ds = Dataset::default();
        ds.add_bout("b.npz", &same, 30.0).unwrap();
        for (a, b) in ds.train.iter().zip(&plain.train) {
            assert_eq!(a.agent, b.agent);
            assert_eq!(a.target.len(), a.agent.len());
            for (t, g) in a.target.iter().zip(&a.agent) {
                assert!(t.iter().zip(g).all(|(x, y)| (x - y).abs() < 1e-5), "proposals equal to the motion are its features");
            }
        }
        // Proposals 5 cm ahead of the motion: the history is unchanged, the motion to predict steps further.
        let ahead: Vec<_> = bout.fighters.iter().map(|c| {
            let mut c = c.clone();
            for p in &mut c.poses {
                for j in 0..ringside_motion::skeleton::J {
                    p.positions[j].x += 0.05;
                }
            }
            c
        }).collect();
        let mut led = bout.clone();
        led.set_targets(&ahead).unwrap();
        let mut ds = Dataset::default();
        ds.add_bout("b.npz", &led, 30.0).unwrap();
        assert_eq!(ds.train[0].agent, plain.train[0].agent);
        assert_ne!(ds.train[0].target, ds.train[0].agent);
        // A bout with proposals at another rate than the model's is refused, naming the file.
        let mut fast = synthetic_bout(240, 60.0);
        let fighters = fast.fighters.clone();
        fast.set_targets(&fighters).unwrap();
        let e = Dataset::default().add_bout("fast.npz", &fast, 30.0).unwrap_err().to_string();
        assert!(e.contains("fast.npz") && e.contains("target_positions"), "{e}");
    }
}
