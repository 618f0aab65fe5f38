//! The external fighter's latent, residual and sparse action modes, and the vector env's batched policy.

use ringside_env::brain::{default_policy, sparse_policy};
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, VecEnv, VecStep};
use ringside_motion::features::{sparse_control, SPARSE_DIM};
use ringside_motion::skeleton::RIGHT_HAND;
use ringside_motion::Pose;

fn config(controllers: [ControllerKind; 2], mode: ActionMode, frames_per_step: usize) -> EnvConfig {
    EnvConfig { controllers, action_mode: mode, frames_per_step, max_frames: 120, start_distance_m: 1.2, ..EnvConfig::default() }
}

fn bits(p: &Pose) -> Vec<u64> {
    p.positions.iter().flat_map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]).collect()
}

#[test]
fn a_zero_residual_is_the_policy_itself_bit_for_bit() {
    let mut ext = Env::new(config([ControllerKind::External, ControllerKind::Replay], ActionMode::Residual, 4)).unwrap();
    let mut pol = Env::new(config([ControllerKind::Policy, ControllerKind::Replay], ActionMode::Pose, 4)).unwrap();
    assert_eq!(ext.action_dim(), default_policy().unwrap().lock().unwrap().cfg.vq.code_dim);
    ext.reset(3).unwrap();
    pol.reset(3).unwrap();
    let zero = vec![0f32; ext.action_dim()];
    for step in 0..10 {
        let a = ext.step([Some(&zero), None]).unwrap();
        let b = pol.step([None, None]).unwrap();
        for i in 0..2 {
            assert_eq!(bits(ext.fighters().unwrap()[i].pose()), bits(pol.fighters().unwrap()[i].pose()), "step {step}, fighter {i}");
        }
        assert_eq!(a.reward, b.reward);
    }
}

#[test]
fn a_latent_action_is_the_round_latent_and_steers_the_motion() {
    let norm = default_policy().unwrap().lock().unwrap().latent_norm.clone();
    let run = |a: &[f32]| {
        let mut env = Env::new(config([ControllerKind::External, ControllerKind::Replay], ActionMode::Latent, 4)).unwrap();
        env.reset(9).unwrap();
        let mut poses = Vec::new();
        for _ in 0..8 {
            env.step([Some(a), None]).unwrap();
            let z = env.brain().unwrap().history(0).latents.back().unwrap().clone();
            for (k, v) in z.iter().enumerate() {
                // Actions are in [-1, 1], in units of `ActionMode::scale` codebook spreads.
                assert_eq!(*v, norm.mean[k] + a[k].clamp(-1.0, 1.0) * ActionMode::Latent.scale() * norm.std[k], "latent element {k}");
            }
            poses.push(*env.fighters().unwrap()[0].pose());
        }
        poses
    };
    let n = norm.dim();
    let a = run(&vec![0.0; n]);
    let b = run(&(0..n).map(|k| if k % 2 == 0 { 0.5 } else { -0.5 }).collect::<Vec<_>>());
    assert!(a.iter().chain(&b).all(|p| p.check_values("pose").is_ok()));
    let moved: f64 = a.iter().zip(&b).map(|(p, q)| (p.positions[RIGHT_HAND] - q.positions[RIGHT_HAND]).length()).sum::<f64>() / a.len() as f64;
    assert!(moved > 0.01, "two latents gave hands {moved} m apart on average");
}

#[test]
fn sparse_targets_steer_the_right_hand() {
    let ctrl = sparse_policy().unwrap().lock().unwrap().norms.ctrl.clone();
    // Targets: the fighter's own head and hands, with the right hand `dy` metres higher.
    let run = |dy: f64, fps: usize| {
        let mut env = Env::new(config([ControllerKind::External, ControllerKind::Replay], ActionMode::Sparse, fps)).unwrap();
        assert_eq!(env.action_dim(), fps * SPARSE_DIM);
        env.reset(5).unwrap();
        let mut heights = Vec::new();
        while heights.len() < 96 {
            let f = &env.fighters().unwrap()[0];
            let mut target = *f.pose();
            target.positions[RIGHT_HAND].y += dy;
            let mut s = sparse_control(f.root(), &target);
            ctrl.normalize(&mut s);
            let a: Vec<f32> = (0..fps).flat_map(|_| s).collect();
            let st = env.step([Some(&a), None]).unwrap();
            assert!(!st.terminated, "terminated: {}", st.info.termination);
            heights.push(env.fighters().unwrap()[0].pose().positions[RIGHT_HAND].y);
            for _ in 1..fps {
                heights.push(heights[heights.len() - 1]);
            }
        }
        heights[48..].iter().sum::<f64>() / 48.0
    };
    for fps in [1, 4] {
        let (high, low) = (run(0.3, fps), run(-0.3, fps));
        println!("frames_per_step {fps}: right hand at {high:.3} m when asked up, {low:.3} m when asked down");
        assert!(high > low + 0.05, "frames_per_step {fps}: up {high:.3} m vs down {low:.3} m");
    }
}

#[test]
fn latent_modes_need_four_frames_per_step_and_actions_of_their_size() {
    for mode in [ActionMode::Latent, ActionMode::Residual] {
        let e = Env::new(config([ControllerKind::External, ControllerKind::Replay], mode, 1)).err().expect("frames_per_step 1").to_string();
        assert!(e.contains("frames_per_step") && e.contains(mode.name()), "{e}");
    }
    let mut env = Env::new(config([ControllerKind::External, ControllerKind::Replay], ActionMode::Sparse, 4)).unwrap();
    env.reset(0).unwrap();
    let e = env.step([Some(&[0.0; 27]), None]).unwrap_err().to_string();
    assert!(e.contains("expected 108 numbers, got 27"), "{e}");
    let e = ActionMode::parse("joystick").unwrap_err();
    assert!(e.contains("body, pose, latent, residual, sparse"), "{e}");
}

fn vec_obs(threads: usize, n: usize, steps: usize) -> Vec<u32> {
    vec_obs_with(threads, 1, n, steps)
}

fn vec_obs_with(threads: usize, policy_threads: usize, n: usize, steps: usize) -> Vec<u32> {
    let mut v = VecEnv::new(config([ControllerKind::Policy, ControllerKind::Policy], ActionMode::Pose, 4), n, threads).unwrap();
    v.set_policy_threads(policy_threads).unwrap();
    v.reset(11).unwrap();
    let mut out = VecStep::default();
    let mut obs = Vec::new();
    for _ in 0..steps {
        v.step(&[], &mut out).unwrap();
        obs.extend(out.obs.iter().map(|x| x.to_bits()));
    }
    obs
}

#[test]
fn the_vector_env_batches_the_policy_deterministically() {
    // One bout: its two fighters make the same batch as the single env's, so the bout is the same.
    let mut env = Env::new(config([ControllerKind::Policy, ControllerKind::Policy], ActionMode::Pose, 4)).unwrap();
    env.reset(11).unwrap();
    let mut single = Vec::new();
    for _ in 0..6 {
        let s = env.step([None, None]).unwrap();
        single.extend(s.obs[0].iter().chain(&s.obs[1]).map(|x| x.to_bits()));
    }
    assert_eq!(vec_obs(1, 1, 6), single, "a one-bout vector env is the env");
    // Bouts batched: the same whatever the thread count (libtorch runs on the vector env's threads).
    assert_eq!(vec_obs(1, 3, 6), vec_obs(2, 3, 6));
    assert_eq!(vec_obs(1, 32, 6), vec_obs(2, 32, 6), "64 policy fighters in one batch");
    // More libtorch threads: repeatable for the same counts (not across them, on every CPU).
    assert_eq!(vec_obs_with(2, 2, 8, 6), vec_obs_with(2, 2, 8, 6));
    let mut v = VecEnv::new(config([ControllerKind::Policy, ControllerKind::Policy], ActionMode::Pose, 4), 1, 1).unwrap();
    assert!(v.set_policy_threads(0).unwrap_err().to_string().contains("policy_threads = 0"));
}

#[test]
fn a_missing_or_wrong_model_directory_is_a_clear_error() {
    let mut c = config([ControllerKind::Policy, ControllerKind::Replay], ActionMode::Pose, 1);
    c.policy_model = "no/such/model".into();
    let e = Env::new(c).err().expect("a missing model").to_string();
    assert!(e.contains("no/such/model"), "{e}");
    // The sparse-control model where a reactive one is expected, and the other way round.
    let mut c = config([ControllerKind::Policy, ControllerKind::Replay], ActionMode::Pose, 1);
    c.policy_model = ringside_env::brain::bundled_model_dir(ringside_env::brain::SPARSE_MODEL);
    let e = Env::new(c).err().expect("a sparse model for a policy fighter").to_string();
    assert!(e.contains("red") && e.contains("is a sparse-control model"), "{e}");
    let mut c = config([ControllerKind::External, ControllerKind::Replay], ActionMode::Sparse, 1);
    c.sparse_model = ringside_env::brain::bundled_model_dir(ringside_env::brain::DEFAULT_MODEL);
    let e = Env::new(c).err().expect("a reactive model for sparse actions").to_string();
    assert!(e.contains("sparse actions needs a sparse-control model"), "{e}");
}
