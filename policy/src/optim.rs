//! AdamW with PyTorch's update rule (decoupled weight decay, bias correction, eps outside the sqrt), written
//! out so its state (step, first and second moments) saves to safetensors and training resumes exactly.

use std::path::Path;

use tch::nn::VarStore;
use tch::{Kind, Tensor};

use crate::error::{PolicyError, Result};

/// AdamW with decoupled weight decay, over a variable store's trainable tensors, as `torch.optim.AdamW`.
pub struct AdamW {
    names: Vec<String>,
    params: Vec<Tensor>,
    m: Vec<Tensor>,
    v: Vec<Tensor>,
    /// Steps taken (the bias corrections use it).
    pub step: i64,
    /// Learning rate.
    pub lr: f64,
    /// Decoupled weight decay.
    pub weight_decay: f64,
    /// (β1, β2): decay of the first and second moment estimates.
    pub betas: (f64, f64),
    /// Added to the denominator for numerical safety.
    pub eps: f64,
}

impl AdamW {
    /// Over the trainable variables of `vs`, in name order.
    pub fn new(vs: &VarStore, lr: f64, weight_decay: f64) -> Self {
        let trainable = vs.trainable_variables();
        let mut named: Vec<(String, Tensor)> = vs
            .variables()
            .into_iter()
            .filter(|(_, t)| trainable.iter().any(|x| x.data_ptr() == t.data_ptr()))
            .collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let (names, params): (Vec<String>, Vec<Tensor>) = named.into_iter().unzip();
        let m = params.iter().map(|p| p.zeros_like().set_requires_grad(false)).collect();
        let v = params.iter().map(|p| p.zeros_like().set_requires_grad(false)).collect();
        AdamW { names, params, m, v, step: 0, lr, weight_decay, betas: (0.9, 0.999), eps: 1e-8 }
    }

    /// Clears every parameter's gradient.
    pub fn zero_grad(&mut self) {
        for p in &mut self.params {
            p.zero_grad();
        }
    }

    /// Scales gradients so their global L2 norm is at most `max` (PyTorch `clip_grad_norm_`); returns the norm.
    pub fn clip_grad_norm(&mut self, max: f64) -> f64 {
        tch::no_grad(|| {
            let grads: Vec<Tensor> = self.params.iter().map(|p| p.grad()).filter(|g| g.defined()).collect();
            if grads.is_empty() {
                return 0.0;
            }
            let sq: Vec<Tensor> = grads.iter().map(|g| g.pow_tensor_scalar(2).sum(Kind::Float)).collect();
            let total = f64::try_from(Tensor::stack(&sq, 0).sum(Kind::Float).sqrt()).unwrap_or(f64::NAN);
            let coef = max / (total + 1e-6);
            if coef < 1.0 {
                for mut g in grads {
                    g *= coef;
                }
            }
            total
        })
    }

    /// One update of every parameter from its current gradient.
    pub fn step(&mut self) {
        self.step += 1;
        let (b1, b2) = self.betas;
        let bc1 = 1.0 - b1.powi(self.step as i32);
        let bc2 = 1.0 - b2.powi(self.step as i32);
        let step_size = self.lr / bc1;
        tch::no_grad(|| {
            for i in 0..self.params.len() {
                let g = self.params[i].grad();
                if !g.defined() {
                    continue;
                }
                // PyTorch's single-tensor AdamW, in place (no temporaries beyond two per parameter).
                let p = &mut self.params[i];
                let _ = p.g_mul_scalar_(1.0 - self.lr * self.weight_decay);
                let _ = self.m[i].lerp_(&g, 1.0 - b1);
                let v = &mut self.v[i];
                let _ = v.g_mul_scalar_(b2);
                let _ = v.addcmul_(&(&g * (1.0 - b2)), &g);
                let mut denom = v.sqrt();
                // addcdiv_ adds m / denom with weight 1, so the step size goes into the divisor.
                let _ = denom.g_div_scalar_(bc2.sqrt()).g_add_scalar_(self.eps).g_div_scalar_(-step_size);
                let _ = p.addcdiv_(&self.m[i], &denom);
            }
        });
    }

    /// Saves step and moments as safetensors (`m.<name>`, `v.<name>`, `step`).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut named: Vec<(String, Tensor)> = Vec::new();
        for (i, n) in self.names.iter().enumerate() {
            named.push((format!("m.{n}"), self.m[i].to_device(tch::Device::Cpu)));
            named.push((format!("v.{n}"), self.v[i].to_device(tch::Device::Cpu)));
        }
        named.push(("step".into(), Tensor::from_slice(&[self.step as f64])));
        let refs: Vec<(&str, &Tensor)> = named.iter().map(|(n, t)| (n.as_str(), t)).collect();
        Tensor::write_safetensors(&refs, path).map_err(|e| PolicyError::checkpoint(path, e.to_string()))
    }

    /// Reads the optimiser state written by `save` (moments and step), to resume a run.
    pub fn load(&mut self, path: &Path) -> Result<()> {
        let named = Tensor::read_safetensors(path).map_err(|e| PolicyError::checkpoint(path, format!("unreadable optimiser state: {e}")))?;
        let map: std::collections::HashMap<String, Tensor> = named.into_iter().collect();
        tch::no_grad(|| -> Result<()> {
            for (i, n) in self.names.iter().enumerate() {
                for (pre, dst) in [("m", &mut self.m[i]), ("v", &mut self.v[i])] {
                    let key = format!("{pre}.{n}");
                    let src = map.get(&key).ok_or_else(|| PolicyError::checkpoint(path, format!("optimiser state lacks `{key}`")))?;
                    if src.size() != dst.size() {
                        return Err(PolicyError::checkpoint(path, format!("`{key}` has shape {:?}, expected {:?}", src.size(), dst.size())));
                    }
                    dst.copy_(src);
                }
            }
            Ok(())
        })?;
        let step = map.get("step").ok_or_else(|| PolicyError::checkpoint(path, "optimiser state lacks `step`"))?;
        self.step = f64::try_from(step).unwrap_or(0.0) as i64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::nn::VarStore;
    use tch::Device;

    #[test]
    fn steps_follow_pytorchs_adamw_rule() {
        let _g = crate::TORCH_RNG_LOCK.lock().unwrap_or_else(|e| e.into_inner());
        let vs = VarStore::new(Device::Cpu);
        let w = vs.root().var_copy("w", &Tensor::from_slice(&[1.0f32, -2.0, 0.5]));
        let (lr, wd) = (0.1, 0.01);
        let mut opt = AdamW::new(&vs, lr, wd);
        // The same rule in f64 (torch/optim/adamw.py, single-tensor path).
        let mut p = [1.0f64, -2.0, 0.5];
        let (mut m, mut v) = ([0.0f64; 3], [0.0f64; 3]);
        for step in 1..=4 {
            opt.zero_grad();
            let loss = (&w * &w * Tensor::from_slice(&[1.0f32, 2.0, 3.0])).sum(Kind::Float);
            loss.backward();
            opt.step();
            let k = [1.0, 2.0, 3.0];
            let (bc1, bc2) = (1.0 - 0.9f64.powi(step), 1.0 - 0.999f64.powi(step));
            for j in 0..3 {
                let g = 2.0 * k[j] * p[j];
                p[j] *= 1.0 - lr * wd;
                m[j] = 0.9 * m[j] + 0.1 * g;
                v[j] = 0.999 * v[j] + 0.001 * g * g;
                p[j] -= lr / bc1 * m[j] / (v[j].sqrt() / bc2.sqrt() + 1e-8);
            }
        }
        let got = Vec::<f32>::try_from(&w).unwrap();
        for j in 0..3 {
            assert!((f64::from(got[j]) - p[j]).abs() < 1e-5, "{got:?} vs {p:?}");
        }
    }
}
