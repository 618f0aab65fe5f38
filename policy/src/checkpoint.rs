//! Checkpoints: a model directory holding `config.json`, `vqvae.safetensors` (stage 1),
//! `policy.safetensors` (stage 2), the normalisation statistics as (2, C) `.npy` (`pose_series.npy`,
//! `oppo_pose.npy`, `root_info.npy`, `ctrl_info.npy`), and for resuming `*.optim.safetensors` and
//! `*.train.json` (and, for a run with a weight average, its live weights `policy.raw.safetensors`). Files are written to a temporary name and renamed. Loading checks every tensor's name
//! and shape against the config and says which file and which tensor is at fault.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use tch::nn::VarStore;
use tch::Tensor;

use crate::config::PolicyConfig;
use crate::error::{PolicyError, Result};

/// The model configuration's file name in a model directory.
pub const CONFIG_FILE: &str = "config.json";
/// The stage-1 (VQ-VAE) weights' file name in a model directory.
pub const VQ_FILE: &str = "vqvae.safetensors";
/// The stage-2 weights' file name in a model directory (the weight average, when the run keeps one).
pub const POLICY_FILE: &str = "policy.safetensors";
/// A run with a weight average (`TrainConfig::weight_ema_decay`): its live weights, for resuming; the
/// average is `POLICY_FILE`.
pub const RAW_POLICY_FILE: &str = "policy.raw.safetensors";

/// Writes `config.json` atomically.
pub fn save_config(dir: &Path, cfg: &PolicyConfig) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| PolicyError::io(dir, e))?;
    write_atomic(&dir.join(CONFIG_FILE), cfg.to_json().as_bytes())
}

/// Writes `bytes` to `path` whole or not at all (see `ringside_motion::formats::atomic_write`).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    Ok(ringside_motion::formats::atomic_write::write_file_atomically(path, bytes)?)
}

/// Reads and validates `config.json` of the model directory `dir`.
pub fn load_config(dir: &Path) -> Result<PolicyConfig> {
    let p = dir.join(CONFIG_FILE);
    let text = std::fs::read_to_string(&p).map_err(|e| PolicyError::checkpoint(&p, format!("cannot read the model config: {e}")))?;
    PolicyConfig::from_json(&text).map_err(|e| PolicyError::checkpoint(&p, e.to_string()))
}

/// Saves a var store as safetensors (temporary `*.tmp.safetensors`, then renamed).
pub fn save_vars(vs: &VarStore, path: &Path) -> Result<()> {
    // tch writes to a path of its own, so the temporary is named here; the target rules are the atomic writer's.
    let target = ringside_motion::formats::atomic_write::replaceable_target(path)?;
    let stem = target.file_stem().and_then(|s| s.to_str()).unwrap_or("weights");
    let tmp = target.with_file_name(format!(".{stem}.{}.tmp.safetensors", std::process::id()));
    let result = vs
        .save(&tmp)
        .map_err(|e| PolicyError::checkpoint(&tmp, e.to_string()))
        .and_then(|()| std::fs::rename(&tmp, &target).map_err(|e| PolicyError::io(path, e)));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Loads safetensors `path` into `vs`, requiring every variable of `vs` with its exact shape.
pub fn load_vars(vs: &mut VarStore, path: &Path) -> Result<()> {
    if !path.exists() {
        return Err(PolicyError::checkpoint(path, "no such checkpoint file"));
    }
    let named = Tensor::read_safetensors(path)
        .map_err(|e| PolicyError::checkpoint(path, format!("not a readable safetensors file (corrupt or truncated?): {e}")))?;
    let file: HashMap<String, Tensor> = named.into_iter().collect();
    let vars = vs.variables();
    let mut names: Vec<&String> = vars.keys().collect();
    names.sort();
    let mut problems = Vec::new();
    for n in &names {
        match file.get(*n) {
            None => problems.push(format!("lacks `{n}`")),
            Some(t) if t.size() != vars[*n].size() => {
                problems.push(format!("`{n}` has shape {:?}, the config needs {:?}", t.size(), vars[*n].size()))
            }
            _ => {}
        }
    }
    if !problems.is_empty() {
        let more = if problems.len() > 5 { format!(" (and {} more)", problems.len() - 5) } else { String::new() };
        return Err(PolicyError::checkpoint(
            path,
            format!("does not match config.json: {}{more}", problems[..problems.len().min(5)].join("; ")),
        ));
    }
    tch::no_grad(|| {
        for (n, mut v) in vars {
            let src = &file[&n];
            v.copy_(&src.to_kind(v.kind()).to_device(v.device()));
        }
    });
    Ok(())
}

/// Training progress saved beside the weights (`vqvae.train.json`, `policy.train.json`).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct TrainState {
    /// `vqvae` or `policy`.
    pub stage: String,
    /// Optimisation steps done.
    pub step: usize,
    /// The run's training seed.
    pub seed: u64,
    /// Wall time spent training, seconds, summed over resumed runs.
    pub wall_s: f64,
    /// (step, running training loss).
    pub train_loss: Vec<(usize, f64)>,
    /// (step, held-out loss).
    pub held_out: Vec<(usize, f64)>,
    /// Named held-out components at the last evaluation.
    #[serde(default)]
    pub last_components: Vec<(String, f64)>,
}

impl TrainState {
    /// Where the state of `stage` lives in `dir`.
    pub fn path(dir: &Path, stage: &str) -> PathBuf {
        dir.join(format!("{stage}.train.json"))
    }
    /// Writes the state atomically beside the weights.
    pub fn save(&self, dir: &Path) -> Result<()> {
        write_atomic(&Self::path(dir, &self.stage), serde_json::to_string_pretty(self).unwrap().as_bytes())
    }
    /// Reads the state of `stage` from `dir`, to resume a run.
    pub fn load(dir: &Path, stage: &str) -> Result<TrainState> {
        let p = Self::path(dir, stage);
        let t = std::fs::read_to_string(&p).map_err(|e| PolicyError::checkpoint(&p, format!("cannot resume: {e}")))?;
        serde_json::from_str(&t).map_err(|e| PolicyError::checkpoint(&p, e.to_string()))
    }
}
