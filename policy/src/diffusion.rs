//! The diffusion process (spec §3.4): cosine schedule with T = 1000, q_sample, the x0-prediction loss, and
//! DDIM with η = 0 — exactly as the reference samples (50 consecutive steps t = 49..0 from √(1−ᾱ₄₉)·ε), or
//! properly strided over 0..T−1 as an option.

use serde::{Deserialize, Serialize};
use tch::{Device, Kind, Tensor};

/// How DDIM picks its timesteps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sampler {
    /// The reference: `steps` consecutive steps t = steps−1..0, starting from q_sample(0, steps−1).
    Reference {
        /// DDIM steps per latent.
        steps: usize,
    },
    /// Proper DDIM: `steps` steps spread evenly over 0..T−1, starting from pure noise at t = T−1.
    Strided {
        /// DDIM steps per latent.
        steps: usize,
    },
}

impl Sampler {
    /// The sampler a model's config names.
    pub fn of(kind: crate::config::SamplerKind, steps: usize) -> Sampler {
        match kind {
            crate::config::SamplerKind::Reference => Sampler::Reference { steps },
            crate::config::SamplerKind::Strided => Sampler::Strided { steps },
        }
    }

    /// The (t, t_prev) pairs visited, first to last; t_prev `None` is the end (the step returns x̂0). The
    /// reference steps t → t−1 however few steps it takes.
    pub fn steps(&self, t_max: usize) -> Vec<(usize, Option<usize>)> {
        let ts = self.timesteps(t_max);
        ts.iter()
            .enumerate()
            .map(|(i, &t)| {
                let prev = match self {
                    Sampler::Reference { .. } => t.checked_sub(1),
                    Sampler::Strided { .. } => ts.get(i + 1).copied(),
                };
                (t, prev)
            })
            .collect()
    }

    /// The timesteps visited, first to last.
    pub fn timesteps(&self, t_max: usize) -> Vec<usize> {
        match *self {
            Sampler::Reference { steps } => (0..steps.min(t_max)).rev().collect(),
            Sampler::Strided { steps } => {
                let s = steps.clamp(1, t_max);
                // Evenly spaced, always including T−1 and 0.
                let mut v: Vec<usize> = (0..s)
                    .map(|i| if s == 1 { t_max - 1 } else { (i as f64 * (t_max - 1) as f64 / (s - 1) as f64).round() as usize })
                    .collect();
                v.dedup();
                v.reverse();
                v
            }
        }
    }
}

/// Noise schedule tables, in f64 like guided-diffusion's numpy arrays.
#[derive(Clone, Debug)]
pub struct Schedule {
    /// Number of diffusion timesteps T.
    pub steps: usize,
    /// ᾱ_t, the cumulative product of 1 − β over timesteps 0..=t.
    pub alphas_cumprod: Vec<f64>,
}

fn cosine_alpha_bar(s: f64) -> f64 {
    ((s + 0.008) / 1.008 * std::f64::consts::FRAC_PI_2).cos().powi(2)
}

impl Schedule {
    /// ᾱ(s) = cos²((s + 0.008)/1.008 · π/2), β_i = min(1 − ᾱ((i+1)/T)/ᾱ(i/T), 0.999).
    pub fn cosine(steps: usize) -> Self {
        let mut acc = 1.0;
        let alphas_cumprod = (0..steps)
            .map(|i| {
                let t1 = i as f64 / steps as f64;
                let t2 = (i + 1) as f64 / steps as f64;
                let beta = (1.0 - cosine_alpha_bar(t2) / cosine_alpha_bar(t1)).min(0.999);
                acc *= 1.0 - beta;
                acc
            })
            .collect();
        Schedule { steps, alphas_cumprod }
    }

    /// ᾱ_t of timestep `t`.
    pub fn alpha_bar(&self, t: usize) -> f64 {
        self.alphas_cumprod[t]
    }

    /// x_t = √ᾱ_t·x0 + √(1−ᾱ_t)·ε, with `t` a (B,) integer tensor (one t per sequence) and x0 (B, L, C).
    pub fn q_sample(&self, x0: &Tensor, t: &Tensor, noise: &Tensor) -> Tensor {
        let table = Tensor::from_slice(&self.alphas_cumprod).to_device(x0.device());
        let ab = table.index_select(0, t).to_kind(Kind::Float);
        let shape: Vec<i64> = std::iter::once(-1i64).chain(std::iter::repeat_n(1i64, x0.dim() - 1)).collect();
        let ab = ab.view(shape.as_slice());
        let one_minus = ab.ones_like() - &ab;
        x0 * ab.sqrt() + noise * one_minus.sqrt()
    }

    /// One DDIM step with η = 0 from x_t at `t` to `t_prev` (None = the end: returns x̂0), given the
    /// predicted x̂0. ε̂ = (x_t/√ᾱ_t − x̂0)/√(1/ᾱ_t − 1); x_prev = √ᾱ_prev·x̂0 + √(1−ᾱ_prev)·ε̂.
    pub fn ddim_step(&self, x_t: &Tensor, x0: &Tensor, t: usize, t_prev: Option<usize>) -> Tensor {
        let ab = self.alphas_cumprod[t];
        let ab_prev = t_prev.map_or(1.0, |p| self.alphas_cumprod[p]);
        let eps = (x_t * (1.0 / ab).sqrt() - x0) / (1.0 / ab - 1.0).sqrt();
        x0 * ab_prev.sqrt() + eps * (1.0 - ab_prev).sqrt()
    }

    /// The sampling loop: `model(x_t, t)` returns x̂0. `noise` is ε of the sample's shape.
    pub fn ddim_sample(&self, sampler: Sampler, noise: &Tensor, mut model: impl FnMut(&Tensor, usize) -> Tensor) -> Tensor {
        let steps = sampler.steps(self.steps);
        // x_init = q_sample(0, t_start, ε) = √(1−ᾱ)·ε.
        let mut x = noise * (1.0 - self.alphas_cumprod[steps[0].0]).sqrt();
        for (t, prev) in steps {
            let x0 = model(&x, t);
            x = self.ddim_step(&x, &x0, t, prev);
        }
        x
    }

    /// Uniform timesteps 0..T−1, one per sequence.
    pub fn sample_t(&self, batch: i64, device: Device) -> Tensor {
        Tensor::randint(self.steps as i64, [batch], (Kind::Int64, device))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cosine_schedule_matches_the_spec_values() {
        let s = Schedule::cosine(1000);
        assert!((s.alpha_bar(49) - 0.99201).abs() < 2e-5, "{}", s.alpha_bar(49));
        assert!((s.alpha_bar(0) - 0.99996).abs() < 1e-5, "{}", s.alpha_bar(0));
        assert!(((1.0 - s.alpha_bar(49)).sqrt() - 0.0894).abs() < 1e-3);
        assert!(s.alpha_bar(999) < 1e-4);
    }

    #[test]
    fn samplers_visit_the_right_timesteps() {
        assert_eq!(Sampler::Reference { steps: 50 }.timesteps(1000), (0..50).rev().collect::<Vec<_>>());
        let t = Sampler::Strided { steps: 50 }.timesteps(1000);
        assert_eq!(t.len(), 50);
        assert_eq!((t[0], *t.last().unwrap()), (999, 0));
    }

    #[test]
    fn ddim_with_a_perfect_model_returns_its_target() {
        let s = Schedule::cosine(1000);
        let target = Tensor::from_slice(&[0.3f32, -1.2, 2.0]).view([1, 1, 3]);
        let noise = Tensor::from_slice(&[1.0f32, -0.5, 0.2]).view([1, 1, 3]);
        for sampler in [Sampler::Reference { steps: 50 }, Sampler::Strided { steps: 20 }] {
            let out = s.ddim_sample(sampler, &noise, |_, _| target.shallow_clone());
            let e = f64::try_from((&out - &target).abs().max()).unwrap();
            assert!(e < 1e-5, "{sampler:?}: {e}");
        }
    }
}
