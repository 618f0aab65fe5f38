//! Many bouts stepped together across threads, with Gymnasium's next-step autoreset.
//!
//! Layouts (row-major): actions `(num_envs, externals, action_dim)` for the external fighters of each bout in
//! fighter order; observations `(num_envs, 2, OBS_DIM)`; rewards `(num_envs, 2)`; terminations and
//! truncations `(num_envs,)`. Autoreset (Gymnasium's `NEXT_STEP`): the step after a bout ends resets it,
//! returns its first observation with reward 0 and both flags false, and ignores its action. Bout i of the
//! reset with seed s is seeded s + i; its later episodes continue the sequence from its own generator, so a
//! seeded run is bit-for-bit repeatable whatever the thread count.

use rayon::prelude::*;

use crate::config::{ControllerKind, EnvConfig};
use crate::env::{Env, EnvError, StepInfo};
use crate::observation::OBS_DIM;

/// One bout of the batch with its autoreset bookkeeping.
struct Slot {
    env: Env,
    needs_reset: bool,
    next_seed: u64,
}

pub struct VecEnv {
    slots: Vec<Slot>,
    externals: Vec<usize>,
    action_dim: usize,
    pool: rayon::ThreadPool,
    pub infos: Vec<StepInfo>,
}

/// What a batched step writes, reused between steps.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    pub obs: Vec<f32>,
    pub rewards: Vec<f64>,
    pub terminated: Vec<bool>,
    pub truncated: Vec<bool>,
}

impl VecStep {
    fn sized(n: usize) -> VecStep {
        VecStep { obs: vec![0.0; n * 2 * OBS_DIM], rewards: vec![0.0; n * 2], terminated: vec![false; n], truncated: vec![false; n] }
    }
}

impl VecEnv {
    /// `threads` = 0 uses all cores.
    pub fn new(config: EnvConfig, num_envs: usize, threads: usize) -> Result<VecEnv, EnvError> {
        if num_envs == 0 {
            return Err(EnvError::Config("num_envs = 0: must be at least 1".into()));
        }
        let externals = (0..2).filter(|&i| config.controllers[i] == ControllerKind::External).collect();
        let mut slots = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            slots.push(Slot { env: Env::new(config.clone())?, needs_reset: true, next_seed: 0 });
        }
        let action_dim = slots[0].env.action_dim();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EnvError::Config(format!("threads = {threads}: {e}")))?;
        Ok(VecEnv { slots, externals, action_dim, pool, infos: vec![StepInfo::default(); num_envs] })
    }

    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Indices of the external fighters (whose actions `step` takes), in order.
    pub fn externals(&self) -> &[usize] {
        &self.externals
    }

    /// Resets every bout (bout i with seed + i) and returns the observations.
    pub fn reset(&mut self, seed: u64) -> Result<VecStep, EnvError> {
        let mut out = VecStep::sized(self.slots.len());
        let pool = &self.pool;
        let results: Vec<Result<(), EnvError>> = pool.install(|| {
            self.slots
                .par_iter_mut()
                .zip(out.obs.par_chunks_mut(2 * OBS_DIM))
                .enumerate()
                .map(|(i, (slot, obs))| {
                    let s = seed.wrapping_add(i as u64);
                    let (o, _) = slot.env.reset(s)?;
                    slot.needs_reset = false;
                    slot.next_seed = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    obs[..OBS_DIM].copy_from_slice(&o[0]);
                    obs[OBS_DIM..].copy_from_slice(&o[1]);
                    Ok(())
                })
                .collect()
        });
        results.into_iter().collect::<Result<(), _>>()?;
        Ok(out)
    }

    /// Steps every bout with its slice of `actions`; bouts that ended on the previous step are reset instead.
    pub fn step(&mut self, actions: &[f32], out: &mut VecStep) -> Result<(), EnvError> {
        let n = self.slots.len();
        let per_env = self.externals.len() * self.action_dim;
        if actions.len() != n * per_env {
            return Err(EnvError::Action {
                fighter: "vector env",
                reason: format!("expected {} numbers ({n} envs × {} fighters × {}), got {}", n * per_env, self.externals.len(), self.action_dim, actions.len()),
            });
        }
        if out.rewards.len() != 2 * n {
            *out = VecStep::sized(n);
        }
        let externals = &self.externals;
        let action_dim = self.action_dim;
        let pool = &self.pool;
        let results: Vec<Result<(), EnvError>> = pool.install(|| {
            self.slots
                .par_iter_mut()
                .zip(self.infos.par_iter_mut())
                .zip(out.obs.par_chunks_mut(2 * OBS_DIM))
                .zip(out.rewards.par_chunks_mut(2))
                .zip(out.terminated.par_iter_mut().zip(out.truncated.par_iter_mut()))
                .enumerate()
                .map(|(i, ((((slot, info), obs), rew), (term, trunc)))| {
                    if slot.needs_reset {
                        let (o, inf) = slot.env.reset(slot.next_seed)?;
                        slot.next_seed = slot.next_seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                        slot.needs_reset = false;
                        obs[..OBS_DIM].copy_from_slice(&o[0]);
                        obs[OBS_DIM..].copy_from_slice(&o[1]);
                        rew.fill(0.0);
                        (*term, *trunc) = (false, false);
                        *info = inf;
                        return Ok(());
                    }
                    let a = &actions[i * per_env..(i + 1) * per_env];
                    let mut per_fighter: [Option<&[f32]>; 2] = [None, None];
                    for (k, &f) in externals.iter().enumerate() {
                        per_fighter[f] = Some(&a[k * action_dim..(k + 1) * action_dim]);
                    }
                    let s = slot.env.step(per_fighter)?;
                    obs[..OBS_DIM].copy_from_slice(&s.obs[0]);
                    obs[OBS_DIM..].copy_from_slice(&s.obs[1]);
                    rew.copy_from_slice(&s.reward);
                    (*term, *trunc) = (s.terminated, s.truncated);
                    slot.needs_reset = s.terminated || s.truncated;
                    *info = s.info;
                    Ok(())
                })
                .collect()
        });
        results.into_iter().collect()
    }
}
