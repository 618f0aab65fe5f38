//! Weight averages of trained stage-2 models (beyond the paper): a fine-tune and the model it started from
//! (WiSE-FT, Wortsman et al. 2022) or fine-tunes of one model (a model soup). Averaging weights only makes
//! sense between models that share their networks and the inputs they learned on, so every ingredient must
//! have the first one's networks (config.json's `vq` and `stage2`), its VQ-VAE and its normalisation
//! statistics, byte for byte: what a fine-tune with `--init` and a frozen VQ-VAE keeps.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use tch::{Kind, Tensor};

use crate::checkpoint::{load_config, write_atomic, CONFIG_FILE, POLICY_FILE, VQ_FILE};
use crate::data::NORM_FILES;
use crate::error::{PolicyError, Result};

/// Written beside the averaged model: where its weights came from.
pub const AVERAGE_FILE: &str = "average.json";

/// One model of an average and its share of it.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Ingredient {
    /// The model directory.
    pub model: PathBuf,
    /// The share of this model's weights, after the shares are scaled to sum to 1.
    pub weight: f64,
}

/// Writes to `out` (a directory that must not exist yet) the model whose stage-2 weights are the weighted
/// mean of the ingredients' (weights scaled to sum to 1); config.json, the VQ-VAE and the statistics are the
/// first ingredient's. Returns the ingredients with their scaled weights. Nothing is written unless every
/// check passes, and `out` appears whole or not at all.
pub fn average_models(ingredients: &[Ingredient], out: &Path) -> Result<Vec<Ingredient>> {
    if ingredients.len() < 2 {
        return Err(PolicyError::Input(format!("an average needs at least two models, got {}", ingredients.len())));
    }
    for i in ingredients {
        if !i.weight.is_finite() || i.weight < 0.0 {
            return Err(PolicyError::Input(format!(
                "the weight of {} is {}: weights must be finite and at least 0",
                i.model.display(),
                i.weight
            )));
        }
    }
    let total: f64 = ingredients.iter().map(|i| i.weight).sum();
    if total <= 0.0 {
        return Err(PolicyError::Input("the weights sum to 0: give at least one model a positive weight".into()));
    }
    if out.exists() {
        return Err(PolicyError::Input(format!(
            "{} exists already: an average is written to a new directory",
            out.display()
        )));
    }
    let scaled: Vec<Ingredient> =
        ingredients.iter().map(|i| Ingredient { model: i.model.clone(), weight: i.weight / total }).collect();

    let first = &scaled[0].model;
    let cfg = load_config(first)?;
    let shared: Vec<(&str, Vec<u8>)> =
        std::iter::once(VQ_FILE).chain(NORM_FILES).map(|f| Ok((f, read(&first.join(f))?))).collect::<Result<_>>()?;
    for i in &scaled[1..] {
        let c = load_config(&i.model)?;
        let differs =
            [("vq", c.vq != cfg.vq), ("stage2", c.stage2 != cfg.stage2), ("train.fps", c.train.fps != cfg.train.fps)];
        if let Some((part, _)) = differs.iter().find(|(_, d)| *d) {
            return Err(PolicyError::checkpoint(
                i.model.join(CONFIG_FILE),
                format!("its `{part}` differs from {}'s: only models with the same networks average", first.display()),
            ));
        }
        for (f, bytes) in &shared {
            if read(&i.model.join(f))? != *bytes {
                return Err(PolicyError::checkpoint(
                    i.model.join(f),
                    format!(
                        "differs from {}: the models of an average must share the VQ-VAE and the statistics \
                             (fine-tunes of one model with --init)",
                        first.join(f).display()
                    ),
                ));
            }
        }
    }

    let mut sum: BTreeMap<String, (Tensor, Kind)> = BTreeMap::new();
    for (k, i) in scaled.iter().enumerate() {
        let path = i.model.join(POLICY_FILE);
        let named = Tensor::read_safetensors(&path)
            .map_err(|e| PolicyError::checkpoint(&path, format!("not a readable safetensors file: {e}")))?;
        let named: BTreeMap<String, Tensor> = named.into_iter().collect();
        if k > 0 && named.keys().ne(sum.keys()) {
            let missing: Vec<&String> = sum.keys().filter(|n| !named.contains_key(*n)).collect();
            let extra: Vec<&String> = named.keys().filter(|n| !sum.contains_key(*n)).collect();
            return Err(PolicyError::checkpoint(
                &path,
                format!(
                    "its tensors are not {}'s: lacks {missing:?}, has besides {extra:?}",
                    scaled[0].model.display()
                ),
            ));
        }
        for (name, t) in named {
            if !t.is_floating_point() || t.isfinite().all().to_kind(Kind::Int64).int64_value(&[]) == 0 {
                return Err(PolicyError::checkpoint(&path, format!("`{name}` is not finite floating point")));
            }
            let part = t.to_kind(Kind::Double) * i.weight;
            match sum.get_mut(&name) {
                None => {
                    sum.insert(name, (part, t.kind()));
                }
                Some((acc, _)) if acc.size() != part.size() => {
                    return Err(PolicyError::checkpoint(
                        &path,
                        format!(
                            "`{name}` has shape {:?}, {}'s {:?}",
                            part.size(),
                            scaled[0].model.display(),
                            acc.size()
                        ),
                    ));
                }
                Some((acc, _)) => *acc += part,
            }
        }
    }

    // Built beside `out` and renamed, so a failure leaves no half-written model.
    let parent = out.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = out.file_name().and_then(|n| n.to_str()).unwrap_or("average");
    let tmp = parent.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = write_model(&tmp, first, &sum, &scaled)
        .and_then(|()| std::fs::rename(&tmp, out).map_err(|e| PolicyError::io(out, e)));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result.map(|()| scaled)
}

fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| PolicyError::io(path, e))
}

fn write_model(dir: &Path, first: &Path, sum: &BTreeMap<String, (Tensor, Kind)>, scaled: &[Ingredient]) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| PolicyError::io(dir, e))?;
    for f in [CONFIG_FILE, VQ_FILE].into_iter().chain(NORM_FILES) {
        std::fs::copy(first.join(f), dir.join(f)).map_err(|e| PolicyError::io(first.join(f), e))?;
    }
    let tensors: Vec<(&str, Tensor)> = sum.iter().map(|(n, (t, kind))| (n.as_str(), t.to_kind(*kind))).collect();
    let path = dir.join(POLICY_FILE);
    Tensor::write_safetensors(&tensors, &path).map_err(|e| PolicyError::checkpoint(&path, e.to_string()))?;
    let record = serde_json::json!({ "weight_average_of": scaled });
    write_atomic(&dir.join(AVERAGE_FILE), serde_json::to_string_pretty(&record).unwrap().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PolicyConfig;
    use crate::data::Dataset;
    use crate::policy::Policy;
    use crate::testutil::synthetic_bout;
    use crate::train::test_support::train_tiny;
    use crate::train::{train_policy, TrainOptions};
    use tch::Device;

    fn weights(dir: &Path) -> BTreeMap<String, Tensor> {
        Tensor::read_safetensors(dir.join(POLICY_FILE)).unwrap().into_iter().collect()
    }

    #[test]
    fn averages_a_fine_tune_with_its_start_and_refuses_models_that_do_not_share_their_inputs() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let cfg = PolicyConfig::tiny();
        let (base, _bout, _) = train_tiny(&cfg, 240, 20);
        let mut ds = Dataset::default();
        ds.add_bout("synthetic", &synthetic_bout(240, 30.0), 30.0).unwrap();
        let work = tempfile::tempdir().unwrap();
        let tuned = work.path().join("tuned");
        let mut o = TrainOptions::new(&tuned, 10);
        o.device = Device::Cpu;
        o.init = Some(base.path().to_path_buf());
        o.seed = 7;
        train_policy(&cfg, &ds, &o).unwrap();

        let ing = |m: &Path, w: f64| Ingredient { model: m.to_path_buf(), weight: w };
        let out = work.path().join("avg");
        let scaled = average_models(&[ing(base.path(), 1.0), ing(&tuned, 3.0)], &out).unwrap();
        assert_eq!(scaled.iter().map(|i| i.weight).collect::<Vec<_>>(), vec![0.25, 0.75]);
        let (a, b, m) = (weights(base.path()), weights(&tuned), weights(&out));
        assert_eq!(m.len(), a.len());
        let mut moved = 0;
        for (n, t) in &m {
            let want = (&a[n].to_kind(Kind::Double) * 0.25 + &b[n].to_kind(Kind::Double) * 0.75).to_kind(t.kind());
            assert!(t.allclose(&want, 0.0, 1e-7, false), "{n}");
            moved += usize::from(!a[n].equal(&b[n]));
        }
        assert!(moved > 0, "the fine-tune moved no weight, so the average shows nothing");
        Policy::load(&out, Device::Cpu).unwrap();
        let record = std::fs::read_to_string(out.join(AVERAGE_FILE)).unwrap();
        assert!(record.contains("tuned") && record.contains("0.75"), "{record}");

        // Never overwrites; bad weights and a single model are refused before anything is written.
        let e = average_models(&[ing(base.path(), 1.0), ing(&tuned, 1.0)], &out).unwrap_err().to_string();
        assert!(e.contains("exists already"), "{e}");
        let fresh = work.path().join("fresh");
        for w in [f64::NAN, -1.0, f64::INFINITY] {
            let e = average_models(&[ing(base.path(), 1.0), ing(&tuned, w)], &fresh).unwrap_err().to_string();
            assert!(e.contains("tuned") && e.contains("weight"), "{e}");
        }
        let e = average_models(&[ing(base.path(), 0.0), ing(&tuned, 0.0)], &fresh).unwrap_err().to_string();
        assert!(e.contains("sum to 0"), "{e}");
        assert!(average_models(&[ing(base.path(), 1.0)], &fresh).is_err());

        // Another VQ-VAE, other networks, a NaN weight in the file: each named.
        let copy = |name: &str| {
            let d = work.path().join(name);
            std::fs::create_dir(&d).unwrap();
            for f in [CONFIG_FILE, VQ_FILE, POLICY_FILE].into_iter().chain(NORM_FILES) {
                std::fs::copy(tuned.join(f), d.join(f)).unwrap();
            }
            d
        };
        let other_vq = copy("other_vq");
        std::fs::copy(base.path().join(POLICY_FILE), other_vq.join(VQ_FILE)).unwrap();
        let e = average_models(&[ing(base.path(), 1.0), ing(&other_vq, 1.0)], &fresh).unwrap_err().to_string();
        assert!(e.contains("other_vq") && e.contains(VQ_FILE) && e.contains("share the VQ-VAE"), "{e}");
        let other_net = copy("other_net");
        let mut c2 = cfg.clone();
        c2.stage2.decoder.ff *= 2;
        std::fs::write(other_net.join(CONFIG_FILE), c2.to_json()).unwrap();
        let e = average_models(&[ing(base.path(), 1.0), ing(&other_net, 1.0)], &fresh).unwrap_err().to_string();
        assert!(e.contains("other_net") && e.contains("`stage2` differs"), "{e}");
        let nan = copy("nan");
        let mut w = weights(&nan);
        let (name, t) = w.iter_mut().next().unwrap();
        let name = name.clone();
        *t = t.full_like(f64::NAN);
        let list: Vec<(&str, &Tensor)> = w.iter().map(|(n, t)| (n.as_str(), t)).collect();
        Tensor::write_safetensors(&list, nan.join(POLICY_FILE)).unwrap();
        let e = average_models(&[ing(base.path(), 1.0), ing(&nan, 1.0)], &fresh).unwrap_err().to_string();
        assert!(e.contains("nan") && e.contains(&name) && e.contains("not finite"), "{e}");
        assert!(!fresh.exists(), "a refused average left {}", fresh.display());
    }
}
