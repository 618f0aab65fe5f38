//! Many bouts stepped together across threads, with Gymnasium's next-step autoreset.
//!
//! Layouts (row-major): actions `(num_envs, externals, action_dim)` for the external fighters of each bout in
//! fighter order; observations `(num_envs, 2, OBS_DIM)`; rewards `(num_envs, 2)`; terminations and
//! truncations `(num_envs,)`. Autoreset (Gymnasium's `NEXT_STEP`): the step after a bout ends resets it,
//! returns its first observation with reward 0 and both flags false, and ignores its action. Bout i of the
//! reset with seed s is seeded s + i; its later episodes continue the sequence from its own generator, so a
//! seeded run is bit-for-bit repeatable whatever the thread count.

use std::sync::Mutex;

use ringside_policy::Query;

use crate::config::{ControllerKind, EnvConfig};
use crate::brain::{predict_by_model, SharedPolicy};
use crate::env::{Env, EnvError, StepInfo, StepOutcome};

/// One bout of the batch with its autoreset bookkeeping.
struct Slot {
    env: Env,
    needs_reset: bool,
    next_seed: u64,
}

impl Slot {
    /// Resets the bout with `seed` and writes its first observations into its `(2, obs_dim)` row; its next
    /// episode will be seeded from `seed` by one LCG step.
    fn reset(&mut self, seed: u64, obs: &mut [f32]) -> Result<(), EnvError> {
        self.env.start(seed)?;
        self.env.write_observations(obs);
        self.needs_reset = false;
        self.next_seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        Ok(())
    }
}

/// Several envs stepped together (in parallel, with batched policy predictions), as one flat batch.
pub struct VecEnv {
    slots: Vec<Slot>,
    externals: Vec<usize>,
    action_dim: usize,
    frames_per_step: usize,
    /// Batch the policy predictions across bouts (default); off, each bout predicts its own fighters.
    batched: bool,
    /// libtorch threads of a batched prediction (1 by default, see [`VecEnv::set_policy_threads`]).
    policy_threads: usize,
    pool: Option<rayon::ThreadPool>,
    /// The step infos of the last step, one per env.
    pub infos: Vec<StepInfo>,
    /// `step` before the first `reset` is an error, as in the single env.
    was_reset: bool,
}

/// The most threads a vector env may use: more than any machine it runs on has cores, few enough that a
/// typo (`threads=100000`) is an error instead of thousands of spinning threads.
pub const MAX_THREADS: usize = 256;

/// What a batched step writes, reused between steps.
#[derive(Clone, Debug, Default)]
pub struct VecStep {
    /// Observations, one row of [`VecEnv::obs_dim`] numbers per fighter.
    pub obs: Vec<f32>,
    /// Rewards, one per external fighter.
    pub rewards: Vec<f64>,
    /// Terminated flags, one per external fighter.
    pub terminated: Vec<bool>,
    /// Truncated flags, one per external fighter.
    pub truncated: Vec<bool>,
}

impl VecStep {
    fn sized(n: usize, obs_dim: usize) -> VecStep {
        VecStep { obs: vec![0.0; n * 2 * obs_dim], rewards: vec![0.0; n * 2], terminated: vec![false; n], truncated: vec![false; n] }
    }
}

impl VecEnv {
    /// `threads` = 0 uses all cores; at most [`MAX_THREADS`].
    pub fn new(config: EnvConfig, num_envs: usize, threads: usize) -> Result<VecEnv, EnvError> {
        if num_envs == 0 {
            return Err(EnvError::Config("num_envs = 0: must be at least 1".into()));
        }
        if threads > MAX_THREADS {
            return Err(EnvError::Config(format!(
                "threads = {threads}: at most {MAX_THREADS} (0 uses every core, {} here)",
                std::thread::available_parallelism().map_or(1, |n| n.get())
            )));
        }
        let externals = (0..2).filter(|&i| config.controllers[i] == ControllerKind::External).collect();
        let mut slots = Vec::with_capacity(num_envs);
        for _ in 0..num_envs {
            slots.push(Slot { env: Env::new(config.clone())?, needs_reset: true, next_seed: 0 });
        }
        let action_dim = slots[0].env.action_dim();
        let frames_per_step = config.frames_per_step;
        let threads = if threads == 0 { std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1) } else { threads };
        // A step runs on the caller's thread and the pool's `threads − 1` workers (no pool for one).
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads - 1)
                .build()
                .map_err(|e| EnvError::Config(format!("threads = {threads}: {e}")))?;
            Some(pool)
        } else {
            None
        };
        Ok(VecEnv {
            slots,
            externals,
            action_dim,
            frames_per_step,
            batched: true,
            policy_threads: 1,
            pool,
            infos: vec![StepInfo::default(); num_envs],
            was_reset: false,
        })
    }

    /// Whether the policy predictions of all bouts run as one batch per model (the default) or bout by bout
    /// (the comparison `ringside bench env` prints).
    pub fn set_batched_policy(&mut self, on: bool) {
        self.batched = on;
    }

    /// libtorch threads for the batched policy predictions (default 1, at most [`MAX_THREADS`]). More is
    /// faster with many policy fighters (`ringside bench env` prints both), but a GEMM split over threads may
    /// sum in another order (it does on an AMD EPYC), so bouts are then repeatable only for the same
    /// `policy_threads` and thread count; with 1 they do not depend on either.
    pub fn set_policy_threads(&mut self, n: usize) -> Result<(), EnvError> {
        if n == 0 || n > MAX_THREADS {
            return Err(EnvError::Config(format!("policy_threads = {n}: must be 1 to {MAX_THREADS}")));
        }
        self.policy_threads = n;
        Ok(())
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        self.slots.len()
    }

    /// Length of one external fighter's action.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// Length of one fighter's observation ([`Env::obs_dim`]).
    pub fn obs_dim(&self) -> usize {
        self.slots[0].env.obs_dim()
    }

    /// Changes every bout's assist ([`Env::set_assist`]).
    pub fn set_assist(&mut self, assist: f64) -> Result<(), EnvError> {
        for s in &mut self.slots {
            s.env.set_assist(assist)?;
        }
        Ok(())
    }

    /// Indices of the external fighters (whose actions `step` takes), in order.
    pub fn externals(&self) -> &[usize] {
        &self.externals
    }

    /// Bout `i` (for rendering or its recorded state).
    pub fn env(&self, i: usize) -> Option<&Env> {
        self.slots.get(i).map(|s| &s.env)
    }

    /// Resets now, instead of on the next step, every bout that ended on the last step (Stable-Baselines3's
    /// same-step autoreset), writing its first observations into its row of `out.obs`; returns their
    /// indices. Each continues its own seed sequence, as the next-step autoreset would.
    pub fn reset_ended(&mut self, out: &mut VecStep) -> Result<Vec<usize>, EnvError> {
        let obs_dim = self.obs_dim();
        if out.obs.len() != self.slots.len() * 2 * obs_dim {
            *out = VecStep::sized(self.slots.len(), obs_dim);
        }
        let mut done = Vec::new();
        for (i, (slot, obs)) in self.slots.iter_mut().zip(out.obs.chunks_mut(2 * obs_dim)).enumerate() {
            if slot.needs_reset {
                slot.reset(slot.next_seed, obs)?;
                self.infos[i] = StepInfo::default();
                done.push(i);
            }
        }
        Ok(done)
    }

    /// Resets every bout (bout i with seed + i) and returns the observations.
    pub fn reset(&mut self, seed: u64) -> Result<VecStep, EnvError> {
        let obs_dim = self.obs_dim();
        let mut out = VecStep::sized(self.slots.len(), obs_dim);
        let items = self.slots.iter_mut().zip(out.obs.chunks_mut(2 * obs_dim)).enumerate();
        run_all(self.pool.as_ref(), items, |i, (slot, obs)| slot.reset(seed.wrapping_add(i as u64), obs))?;
        self.was_reset = true;
        Ok(out)
    }

    /// Steps every bout with its slice of `actions`; bouts that ended on the previous step are reset instead.
    /// Frame by frame: the bouts' policy predictions of a frame run as one batch per model (so 64 bouts with
    /// two policy fighters make one batch of 128), then the bouts run the frame's physics across the threads
    /// (one parallel pass a frame, the resets and the step results folded into it).
    pub fn step(&mut self, actions: &[f32], out: &mut VecStep) -> Result<(), EnvError> {
        if !self.was_reset {
            return Err(EnvError::NotReset);
        }
        let n = self.slots.len();
        let per_env = self.externals.len() * self.action_dim;
        if actions.len() != n * per_env {
            return Err(EnvError::Action {
                fighter: "vector env",
                reason: format!("expected {} numbers ({n} envs × {} fighters × {}), got {}", n * per_env, self.externals.len(), self.action_dim, actions.len()),
            });
        }
        let obs_dim = self.obs_dim();
        if out.rewards.len() != 2 * n || out.obs.len() != n * 2 * obs_dim {
            *out = VecStep::sized(n, obs_dim);
        }
        let (externals, action_dim) = (&self.externals, self.action_dim);
        let split = |i: usize| -> [Option<&[f32]>; 2] {
            let a = &actions[i * per_env..(i + 1) * per_env];
            let mut per_fighter: [Option<&[f32]>; 2] = [None, None];
            for (k, &f) in externals.iter().enumerate() {
                per_fighter[f] = Some(&a[k * action_dim..(k + 1) * action_dim]);
            }
            per_fighter
        };
        // Bouts that ended are reset (autoreset); the others begin their step.
        let mut progress: Vec<Progress> = self.slots.iter().map(|s| Progress { running: !s.needs_reset, outcome: None }).collect();
        for (i, slot) in self.slots.iter_mut().enumerate() {
            if progress[i].running {
                slot.env.begin_step(split(i))?;
            }
        }
        let last = self.frames_per_step - 1;
        for k in 0..self.frames_per_step {
            let mut round = vec![false; n];
            for (i, slot) in self.slots.iter_mut().enumerate() {
                if progress[i].running {
                    round[i] = slot.env.prepare_frame(k)?;
                }
            }
            let batched = self.batched;
            if batched && round.contains(&true) {
                predict_batched(&mut self.slots, &round, self.policy_threads)?;
            }
            let items = self.slots.iter_mut().zip(progress.iter_mut()).zip(out.obs.chunks_mut(2 * obs_dim)).enumerate();
            run_all(self.pool.as_ref(), items, |i, ((slot, pr), obs)| {
                if k == 0 && slot.needs_reset {
                    slot.reset(slot.next_seed, obs)?;
                    pr.outcome = Some(Outcome::Reset);
                    return Ok(());
                }
                if !pr.running {
                    return Ok(());
                }
                if !batched && round[i] {
                    slot.env.brain_mut().expect("a round needs a brain").predict().map_err(EnvError::Assets)?;
                }
                if slot.env.run_frame(k)? || k == last {
                    let s = slot.env.finish_step();
                    slot.env.write_observations(obs);
                    slot.needs_reset = s.terminated || s.truncated;
                    pr.running = false;
                    pr.outcome = Some(Outcome::Stepped(s));
                }
                Ok(())
            })?;
        }
        for (i, pr) in progress.into_iter().enumerate() {
            match pr.outcome.expect("every bout was reset or stepped") {
                Outcome::Reset => {
                    out.rewards[2 * i..2 * i + 2].fill(0.0);
                    (out.terminated[i], out.truncated[i]) = (false, false);
                    self.infos[i] = StepInfo::default();
                }
                Outcome::Stepped(s) => {
                    out.rewards[2 * i..2 * i + 2].copy_from_slice(&s.reward);
                    (out.terminated[i], out.truncated[i]) = (s.terminated, s.truncated);
                    self.infos[i] = s.info;
                }
            }
        }
        Ok(())
    }
}

/// Runs `work` on every numbered item across the caller's thread and the pool's workers. They all take
/// the next item from one shared queue: a bout that needs a long correction holds up only its own thread
/// while the others go on, and the calling thread works through the queue instead of sleeping until the
/// pool is done (on the 2-core machine, the pool's `install` left the cores idle about 15 % of a scripted
/// step, most of it waking threads). Which thread runs an item does not change its result. The error
/// returned is the one of the lowest-numbered item that failed, as a sequential run would report it.
fn run_all<T: Send>(
    pool: Option<&rayon::ThreadPool>,
    items: impl Iterator<Item = (usize, T)> + Send,
    work: impl Fn(usize, T) -> Result<(), EnvError> + Sync,
) -> Result<(), EnvError> {
    let queue = Mutex::new(items);
    let errors = Mutex::new(Vec::new());
    let drain = || loop {
        let next = queue.lock().expect("work queue").next();
        let Some((i, item)) = next else { break };
        if let Err(e) = work(i, item) {
            errors.lock().expect("error list").push((i, e));
        }
    };
    match pool {
        Some(pool) => pool.in_place_scope(|s| {
            let drain = &drain;
            for _ in 0..pool.current_num_threads() {
                s.spawn(move |_| drain());
            }
            drain();
        }),
        None => drain(),
    }
    let first = errors.into_inner().expect("error list").into_iter().min_by_key(|(i, _)| *i);
    first.map_or(Ok(()), |(_, e)| Err(e))
}

/// A bout's part of a vector step.
struct Progress {
    running: bool,
    outcome: Option<Outcome>,
}

/// How a bout's part of a vector step ended (its observations are already in the batch).
enum Outcome {
    Reset,
    Stepped(StepOutcome),
}

/// The policy predictions of every bout starting a round (`round[i]`), one batch per model, handed back to
/// each bout's brain. The batch order (bout, then fighter) does not depend on the thread count.
fn predict_batched(slots: &mut [Slot], round: &[bool], policy_threads: usize) -> Result<(), EnvError> {
    let results = {
        let mut queries: Vec<((usize, usize), &SharedPolicy, Query)> = Vec::new();
        for (slot, s) in slots.iter().enumerate().filter(|(i, _)| round[*i]) {
            if let Some(b) = s.env.brain() {
                queries.extend(b.queries().into_iter().map(|(fighter, m, q)| ((slot, fighter), m, q)));
            }
        }
        predict_by_model(&queries, policy_threads).map_err(EnvError::Assets)?
    };
    for ((slot, fighter), p) in results {
        slots[slot].env.brain_mut().expect("a brain made the query").set_prediction(fighter, p);
    }
    Ok(())
}
