//! An exponential moving average of the trainable weights (beyond the paper; diffusion models commonly ship
//! such an average, since one checkpoint of a noisy optimisation is a poor draw from the weights it visits).
//! The shadow starts at the weights the run starts from (random, a fine-tune's initial model, or a resumed
//! run's saved average) and after every optimiser step moves `1 − decay` of the way to the live weights.
//! A run with an average ships it as `policy.safetensors` and keeps the live weights for resuming in
//! `policy.raw.safetensors`.

use tch::nn::VarStore;
use tch::Tensor;

/// An exponential moving average of a model's weights, kept beside the live weights in training.
pub struct WeightAverage {
    /// Weight of the old average in each update (close to 1: a slow average).
    pub decay: f64,
    /// Every variable of the store (trainable or not), by name, with its shadow; only the trainable ones
    /// are averaged, the others are copied as they are when the average is swapped in.
    live: Vec<(String, Tensor, bool)>,
    shadow: Vec<Tensor>,
}

impl WeightAverage {
    /// Over the variables of `vs`, the shadow a copy of their current values.
    pub fn new(vs: &VarStore, decay: f64) -> Self {
        let trainable = vs.trainable_variables();
        let mut live: Vec<(String, Tensor, bool)> = vs
            .variables()
            .into_iter()
            .map(|(n, t)| {
                let tr = trainable.iter().any(|x| x.data_ptr() == t.data_ptr());
                (n, t, tr)
            })
            .collect();
        live.sort_by(|a, b| a.0.cmp(&b.0));
        let shadow = tch::no_grad(|| live.iter().map(|(_, t, _)| t.detach().copy()).collect());
        WeightAverage { decay, live, shadow }
    }

    /// One step of the average towards the live weights (after the optimiser's step).
    pub fn update(&mut self) {
        let w = 1.0 - self.decay;
        tch::no_grad(|| {
            for ((_, t, trainable), s) in self.live.iter().zip(self.shadow.iter_mut()) {
                if *trainable {
                    let _ = s.lerp_(t, w);
                } else {
                    s.copy_(t);
                }
            }
        });
    }

    /// Runs `f` with the average in the store's variables, then puts the live weights back.
    pub fn with_average<T>(&mut self, f: impl FnOnce() -> T) -> T {
        let saved: Vec<Tensor> = tch::no_grad(|| self.live.iter().map(|(_, t, _)| t.detach().copy()).collect());
        self.copy_into_live(&self.shadow.iter().map(|s| s.shallow_clone()).collect::<Vec<_>>());
        let out = f();
        self.copy_into_live(&saved);
        out
    }

    fn copy_into_live(&mut self, from: &[Tensor]) {
        tch::no_grad(|| {
            for ((_, t, _), src) in self.live.iter_mut().zip(from) {
                t.copy_(src);
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tch::Device;

    #[test]
    fn the_average_follows_the_exponential_rule_and_swaps_in_and_out() {
        let vs = VarStore::new(Device::Cpu);
        let mut w = vs.root().var_copy("w", &Tensor::from_slice(&[0.0f32, 4.0]));
        let mut avg = WeightAverage::new(&vs, 0.75);
        let mut expect = [0.0f64, 4.0];
        for k in 1..=3 {
            tch::no_grad(|| w.copy_(&Tensor::from_slice(&[k as f32, -(k as f32)])));
            avg.update();
            for (j, live) in [k as f64, -(k as f64)].into_iter().enumerate() {
                expect[j] = 0.75 * expect[j] + 0.25 * live;
            }
        }
        let seen = avg.with_average(|| Vec::<f32>::try_from(&w).unwrap());
        for j in 0..2 {
            assert!((f64::from(seen[j]) - expect[j]).abs() < 1e-6, "{seen:?} vs {expect:?}");
        }
        // The live weights are back after the average was used.
        assert_eq!(Vec::<f32>::try_from(&w).unwrap(), vec![3.0, -3.0]);
        assert!(w.requires_grad());
    }
}
