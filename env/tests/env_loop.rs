//! The coupled bout loop: determinism, the physics coupling, modes, and bad input.

use ringside_env::observation::OBS_DIM;
use ringside_env::{ControllerKind, Env, EnvConfig, EnvError};
use ringside_motion::features::{agent_feature, velocities, AGENT_DIM};
use ringside_motion::root::root_frame;
use ringside_physics::correction::Mode;

fn config(controllers: [ControllerKind; 2], mode: Mode, distance: f64) -> EnvConfig {
    let mut c = EnvConfig { controllers, start_distance_m: distance, max_frames: 60, ..EnvConfig::default() };
    c.physics.mode = mode;
    c
}

fn run(env: &mut Env, seed: u64, steps: usize) -> Vec<(Vec<f32>, f64)> {
    let (obs, _) = env.reset(seed).unwrap();
    let mut out = vec![(obs[0].clone(), 0.0)];
    let action = vec![0.1f32; env.action_dim()];
    for _ in 0..steps {
        let s = env.step([Some(&action), None]).unwrap();
        out.push((s.obs[0].clone(), s.reward[0]));
        if s.terminated || s.truncated {
            break;
        }
    }
    out
}

#[test]
fn same_seed_same_bout_bit_for_bit_and_different_seeds_differ() {
    let mut env = Env::new(config([ControllerKind::External, ControllerKind::Replay], Mode::Resolve, 0.7)).unwrap();
    let a = run(&mut env, 7, 30);
    let b = run(&mut env, 7, 30);
    assert_eq!(a.len(), 31);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), y.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
        assert_eq!(x.1.to_bits(), y.1.to_bits());
    }
    let c = run(&mut env, 8, 30);
    assert_ne!(a[0].0, c[0].0, "different seeds start differently");
    assert_eq!(a[0].0.len(), OBS_DIM);
}

#[test]
fn the_next_input_is_the_corrected_pose_not_the_proposed_one() {
    // Two replays walked into each other: the physics must correct, and the fighters' state must be the
    // corrected pose.
    let mut env = Env::new(config([ControllerKind::Replay, ControllerKind::Replay], Mode::Resolve, 0.25)).unwrap();
    env.reset(3).unwrap();
    let mut corrected_frames = 0;
    for _ in 0..40 {
        let before = env.fighters().unwrap().clone();
        let mut proposed = before.clone();
        let p0 = proposed[0].propose(None, 30.0).0;
        let p1 = proposed[1].propose(None, 30.0).0;
        let s = env.step([None, None]).unwrap();
        let after = env.fighters().unwrap();
        let moved = (after[0].pose().positions[0] - p0.positions[0]).length() + (after[1].pose().positions[0] - p1.positions[0]).length();
        if s.info.penetrating_pairs_before > 0 && moved > 1e-6 {
            corrected_frames += 1;
            assert!(s.info.max_depth_after_m <= env.config().physics.tolerance_m + 1e-9, "{:?}", s.info);
            // The observation is built from the corrected state.
            let f = &after[0];
            let expect = agent_feature(&root_frame(&f.previous), &root_frame(f.pose()), f.pose(), &velocities(&f.previous, f.pose(), 30.0));
            assert_eq!(&s.obs[0][..AGENT_DIM], &expect[..]);
            let proposed_feature =
                agent_feature(&root_frame(&before[0].state.pose), &root_frame(&p0), &p0, &velocities(&before[0].state.pose, &p0, 30.0));
            assert_ne!(&s.obs[0][..AGENT_DIM], &proposed_feature[..], "the observation must not be the proposed pose");
        }
    }
    assert!(corrected_frames > 5, "the test bout must correct on several frames: {corrected_frames}");
}

#[test]
fn resolve_leaves_fewer_penetrating_frames_than_off() {
    let mut frames = Vec::new();
    for mode in [Mode::Off, Mode::Detect, Mode::Resolve] {
        let mut env = Env::new(config([ControllerKind::Replay, ControllerKind::Replay], mode, 0.5)).unwrap();
        let mut pen = 0;
        for seed in 0..3 {
            env.reset(seed).unwrap();
            loop {
                let s = env.step([None, None]).unwrap();
                pen += (s.info.penetrating_pairs_after > 0) as usize;
                if s.truncated || s.terminated {
                    break;
                }
            }
        }
        frames.push(pen);
    }
    println!("penetrating frames: off {}, detect {}, resolve {}", frames[0], frames[1], frames[2]);
    assert_eq!(frames[0], 0, "mode off reports nothing");
    assert!(frames[1] > 0, "the fighters overlap without correction");
    assert!(frames[2] < frames[1], "{frames:?}");
}

#[test]
fn bad_actions_and_stepping_after_the_end_are_errors() {
    let mut cfg = config([ControllerKind::External, ControllerKind::Replay], Mode::Resolve, 1.2);
    cfg.max_frames = 2;
    let mut env = Env::new(cfg).unwrap();
    assert!(matches!(env.step([Some(&[0.0; 256]), None]), Err(EnvError::NotReset)));
    env.reset(0).unwrap();
    let e = env.step([Some(&[0.0; 10]), None]).unwrap_err().to_string();
    assert!(e.contains("red") && e.contains("expected 256"), "{e}");
    let mut nan = vec![0.0f32; 256];
    nan[17] = f32::NAN;
    let e = env.step([Some(&nan), None]).unwrap_err().to_string();
    assert!(e.contains("element 17"), "{e}");
    assert!(env.step([None, None]).is_err(), "an external fighter needs an action");
    let ok = vec![0.0f32; 256];
    env.step([Some(&ok), None]).unwrap();
    let last = env.step([Some(&ok), None]).unwrap();
    assert!(last.truncated && !last.terminated);
    assert!(matches!(env.step([Some(&ok), None]), Err(EnvError::Ended)));
    let bad = EnvConfig { frames_per_step: 3, ..EnvConfig::default() };
    assert!(Env::new(bad).err().expect("rejected").to_string().contains("frames_per_step"));
}
