//! The env target: `Env::step` with arbitrary actions, in every action mode, against each kind of
//! opponent and physics mode. Any action may be refused with an error (NaN, infinities); an accepted step
//! must give finite observations and rewards, and the env must go on working after a refused one.
//! `RINGSIDE_FUZZ_DEBUG=1` prints each decoded input (to see what a found case does).

use std::cell::RefCell;
use std::collections::HashMap;

use arbitrary::Arbitrary;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, EnvError};
use ringside_physics::Mode as PhysicsMode;

/// The most steps one input runs: long enough to end a bout by knockdown or leaving the ring, short enough
/// for thousands of inputs a minute.
const MAX_STEPS: usize = 96;

#[derive(Arbitrary, Debug)]
struct Input {
    mode: u8,
    opponent: u8,
    physics: u8,
    seed: u64,
    steps: Vec<StepSpec>,
}

/// How one step's action is made: a handful of numbers expand into the whole action vector.
#[derive(Arbitrary, Debug)]
struct StepSpec {
    kind: u8,
    value: f32,
    seed: u64,
}

const SPECIAL: [f32; 10] =
    [f32::NAN, f32::INFINITY, f32::NEG_INFINITY, 1e30, -1e30, f32::MAX, f32::MIN_POSITIVE, -0.0, 5.0, -5.0];

impl StepSpec {
    fn action(&self, dim: usize) -> Vec<f32> {
        let mut rng = Pcg64Mcg::seed_from_u64(self.seed);
        (0..dim)
            .map(|_| match self.kind % 6 {
                0 => self.value * (rng.random::<f32>() * 2.0 - 1.0),
                1 => self.value,
                2 => rng.random_range(-5.0..=5.0),
                3 => SPECIAL[rng.random_range(0..SPECIAL.len())],
                4 if rng.random_bool(0.01) => SPECIAL[rng.random_range(0..SPECIAL.len())],
                4 => rng.random_range(-1.0..=1.0),
                _ => 0.0,
            })
            .collect()
    }
}

thread_local! {
    /// Envs are expensive to build (assets, models): one per configuration, reset for every input.
    static ENVS: RefCell<HashMap<(u8, u8, u8), Env>> = RefCell::new(HashMap::new());
}

/// The physics modes fuzzed (every one: the simulated bodies of `dynamic` included).
const PHYSICS_MODES: [PhysicsMode; 4] = [PhysicsMode::Resolve, PhysicsMode::Detect, PhysicsMode::Off, PhysicsMode::Dynamic];

fn config(mode: u8, opponent: u8, physics: u8) -> EnvConfig {
    let action_mode = ActionMode::ALL[mode as usize % ActionMode::ALL.len()];
    let opponents = [ControllerKind::Replay, ControllerKind::Scripted, ControllerKind::External, ControllerKind::Policy];
    let mut cfg = EnvConfig {
        controllers: [ControllerKind::External, opponents[opponent as usize % opponents.len()]],
        action_mode,
        frames_per_step: if matches!(action_mode, ActionMode::Latent | ActionMode::Residual) { 4 } else { 1 },
        ..EnvConfig::default()
    };
    cfg.physics.mode = PHYSICS_MODES[physics as usize % PHYSICS_MODES.len()];
    cfg
}

/// Resets an env (one per action mode, opponent and physics mode, built once) and steps it with the actions
/// decoded from `data`; panics if an accepted step gives a non-finite observation or reward, or if a step
/// fails other than by refusing its action.
pub fn env_step(data: &[u8]) {
    let Some(input) = crate::structured::<Input>(data) else { return };
    let key = (input.mode % ActionMode::ALL.len() as u8, input.opponent % 4, input.physics % PHYSICS_MODES.len() as u8);
    if std::env::var_os("RINGSIDE_FUZZ_DEBUG").is_some() {
        eprintln!("{key:?} {input:?}");
    }
    ENVS.with(|envs| {
        let mut envs = envs.borrow_mut();
        let env = envs.entry(key).or_insert_with(|| Env::new(config(key.0, key.1, key.2)).expect("the bundled configs build"));
        env.reset(input.seed).expect("reset");
        let dim = env.action_dim();
        let two = env.config().controllers[1] == ControllerKind::External;
        for spec in input.steps.iter().take(MAX_STEPS) {
            let red = spec.action(dim);
            let blue = StepSpec { kind: spec.kind / 6, value: -spec.value, seed: !spec.seed }.action(dim);
            let actions = [Some(red.as_slice()), two.then_some(blue.as_slice())];
            match env.step(actions) {
                Ok(step) => {
                    assert!(step.obs.iter().flatten().all(|v| v.is_finite()), "non-finite observation");
                    assert!(step.reward.iter().all(|r| r.is_finite()), "non-finite reward");
                    if step.terminated || step.truncated {
                        env.reset(input.seed.wrapping_add(1)).expect("reset after the end");
                    }
                }
                Err(EnvError::Action { .. }) => {}
                Err(e) => panic!("step failed with {e}"),
            }
        }
    });
}
