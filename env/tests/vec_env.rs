//! The vector env against single envs: the same bouts, observations, rewards, flags and infos, bit for bit,
//! through Gymnasium's next-step autoreset, at one and two threads.

use ringside_env::observation::OBS_DIM;
use ringside_env::{ControllerKind, Env, EnvConfig, StepInfo, VecEnv, VecStep};

/// The seed of a bout's next episode after one seeded `seed` (the vector env's documented sequence).
fn next_seed(seed: u64) -> u64 {
    seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407)
}

fn bits(x: &[f32]) -> Vec<u32> {
    x.iter().map(|v| v.to_bits()).collect()
}

/// What bout `i` of a vector env should return step by step, from a single env.
struct Reference {
    env: Env,
    seed: u64,
    ended: bool,
}

impl Reference {
    fn new(config: &EnvConfig, seed: u64) -> (Reference, Vec<f32>) {
        let mut env = Env::new(config.clone()).unwrap();
        let (obs, _) = env.reset(seed).unwrap();
        (Reference { env, seed, ended: false }, obs.concat())
    }

    fn step(&mut self) -> (Vec<f32>, [f64; 2], bool, bool, StepInfo) {
        if self.ended {
            self.seed = next_seed(self.seed);
            let (obs, info) = self.env.reset(self.seed).unwrap();
            self.ended = false;
            return (obs.concat(), [0.0; 2], false, false, info);
        }
        let s = self.env.step([None, None]).unwrap();
        self.ended = s.terminated || s.truncated;
        (s.obs.concat(), s.reward, s.terminated, s.truncated, s.info)
    }
}

#[test]
fn scripted_bouts_match_single_envs_through_autoreset() {
    let (n, seed) = (5, 40);
    let config = EnvConfig { controllers: [ControllerKind::Scripted, ControllerKind::Scripted], max_frames: 30, start_distance_m: 0.7, ..EnvConfig::default() };
    for threads in [1, 2] {
        let mut venv = VecEnv::new(config.clone(), n, threads).unwrap();
        let mut out: VecStep = venv.reset(seed).unwrap();
        let mut refs = Vec::new();
        for i in 0..n {
            let (r, obs) = Reference::new(&config, seed + i as u64);
            assert_eq!(bits(&out.obs[i * 2 * OBS_DIM..(i + 1) * 2 * OBS_DIM]), bits(&obs), "bout {i} after reset");
            refs.push(r);
        }
        let (mut resets, mut contacts) = (0, 0);
        // 70 steps of 30-frame bouts (started close, to touch): every bout ends and is reset twice.
        for step in 0..70 {
            venv.step(&[], &mut out).unwrap();
            for (i, r) in refs.iter_mut().enumerate() {
                let (obs, reward, terminated, truncated, info) = r.step();
                let at = format!("threads {threads}, step {step}, bout {i}");
                assert_eq!(bits(&out.obs[i * 2 * OBS_DIM..(i + 1) * 2 * OBS_DIM]), bits(&obs), "{at}: observations");
                assert_eq!(out.rewards[2 * i..2 * i + 2].iter().map(|r| r.to_bits()).collect::<Vec<_>>(), reward.map(f64::to_bits).to_vec(), "{at}: rewards");
                assert_eq!((out.terminated[i], out.truncated[i]), (terminated, truncated), "{at}: flags");
                assert_eq!(venv.infos[i], info, "{at}: info");
                resets += (info.frame == 0) as usize;
                contacts += info.penetrating_pairs_before;
            }
        }
        assert!(resets >= 2 * n, "{resets} autoresets");
        assert!(contacts > 0, "the bouts never touched");
    }
}
