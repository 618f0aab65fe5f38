//! The coupled bout loop: determinism, the physics coupling, modes, and bad input.

use ringside_env::observation::OBS_DIM;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig, EnvError, Fighter};
use ringside_motion::features::{agent_feature, velocities, AGENT_DIM};
use ringside_motion::root::root_frame;
use ringside_motion::metrics;
use ringside_motion::skeleton::HIPS;
use ringside_motion::Pose;
use ringside_physics::correction::Mode;

fn config(controllers: [ControllerKind; 2], mode: Mode, distance: f64) -> EnvConfig {
    // Pose actions and raw observations: these tests compare observations with features built by hand.
    let mut c = EnvConfig {
        controllers,
        start_distance_m: distance,
        max_frames: 60,
        action_mode: ActionMode::Pose,
        normalize_observations: false,
        ..EnvConfig::default()
    };
    c.physics.mode = mode;
    c
}

/// What each fighter's controller would propose for the next frame, made on copies of the fighters (the
/// env is untouched): the copies after proposing, and the proposed poses.
fn proposals(env: &Env) -> ([Fighter; 2], [Pose; 2]) {
    let before = env.fighters().unwrap().clone();
    let mut proposed = before.clone();
    let p = [proposed[0].propose(None, false, before[1].as_opponent(), 30.0).0, proposed[1].propose(None, false, before[0].as_opponent(), 30.0).0];
    (proposed, p)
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
        let (_, [p0, p1]) = proposals(&env);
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
fn the_starting_frame_of_a_close_start_is_corrected_too() {
    use ringside_physics::{ContactWorld, PenetrationSummary};
    let deepest = |mode: Mode| {
        let mut env = Env::new(config([ControllerKind::Replay, ControllerKind::Replay], mode, 0.35)).unwrap();
        env.reset(2).unwrap();
        let m = env.models().unwrap();
        let f = env.fighters().unwrap();
        let mut world = ContactWorld::new(m[0].clone(), m[1].clone(), 0.0);
        PenetrationSummary::of(world.contacts(f[0].pose(), f[1].pose())).max_depth_m
    };
    let (detect, resolve) = (deepest(Mode::Detect), deepest(Mode::Resolve));
    println!("deepest penetration of the starting frame: detect {detect:.4} m, resolve {resolve:.4} m");
    assert!(detect > 0.03, "the 0.35 m start must overlap: {detect}");
    assert!(resolve <= 0.0105, "resolve leaves {resolve} m at reset");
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
    let bad = EnvConfig { frames_per_step: 3, action_mode: ActionMode::Pose, ..EnvConfig::default() };
    assert!(Env::new(bad).err().expect("rejected").to_string().contains("frames_per_step"));
}

/// Runs a bout of two non-external fighters (or an external one with zero actions) for up to `frames`
/// frames: the corrected poses of every frame (the reset frame first), the hits of each fighter, and how it
/// ended.
fn bout(env: &mut Env, seed: u64, frames: usize) -> (Vec<[Pose; 2]>, [usize; 2], Vec<Vec<f32>>, &'static str) {
    let (obs, _) = env.reset(seed).unwrap();
    let f = env.fighters().unwrap();
    let mut poses = vec![[*f[0].pose(), *f[1].pose()]];
    let mut observations = vec![obs[0].clone(), obs[1].clone()];
    let zero = vec![0f32; env.action_dim()];
    let kinds = env.config().controllers;
    let action = |i: usize| (kinds[i] == ControllerKind::External).then_some(&zero[..]);
    let mut hits = [0; 2];
    let mut end = "";
    for _ in 0..frames {
        let s = env.step([action(0), action(1)]).unwrap();
        let f = env.fighters().unwrap();
        poses.push([*f[0].pose(), *f[1].pose()]);
        observations.extend(s.obs);
        hits[0] += s.info.hits[0];
        hits[1] += s.info.hits[1];
        if s.terminated || s.truncated {
            end = s.info.termination;
            break;
        }
    }
    (poses, hits, observations, end)
}

fn scripted_config(controllers: [ControllerKind; 2], frames: usize) -> EnvConfig {
    EnvConfig { controllers, max_frames: frames, action_mode: ActionMode::Pose, normalize_observations: false, ..EnvConfig::default() }
}

#[test]
fn scripted_vs_scripted_is_deterministic_faces_the_opponent_stays_in_the_ring_and_lands_punches() {
    let mut env = Env::new(scripted_config([ControllerKind::Scripted, ControllerKind::Scripted], 600)).unwrap();
    let half = env.config().physics.ring.half_side_m;
    let mut total_hits = 0;
    for seed in [0u64, 1, 2] {
        let (a, hits, obs_a, end) = bout(&mut env, seed, 600);
        let (b, _, obs_b, _) = bout(&mut env, seed, 600);
        assert_eq!(a.len(), 601, "seed {seed}: the bout ended early ({end})");
        assert!(a == b, "seed {seed}: two runs differ");
        let bits = |o: &Vec<Vec<f32>>| o.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&obs_a), bits(&obs_b), "seed {seed}: observations differ");
        let red: Vec<Pose> = a.iter().map(|p| p[0]).collect();
        let blue: Vec<Pose> = a.iter().map(|p| p[1]).collect();
        let ro = metrics::root_orient(&red, &blue).unwrap();
        println!("seed {seed}: RO {:.3}, hits {hits:?}", ro);
        assert!(ro <= 0.3, "seed {seed}: the fighters face away on {:.1} % of frames", 100.0 * ro);
        for (t, p) in a.iter().enumerate() {
            for (i, pose) in p.iter().enumerate() {
                let r = pose.positions[HIPS];
                assert!(r.is_finite());
                assert!(r.x.abs() <= half && r.z.abs() <= half, "seed {seed} frame {t}: fighter {i} at {r:?} is outside the ring");
            }
        }
        total_hits += hits[0] + hits[1];
        let (c, ..) = bout(&mut env, seed + 100, 600);
        assert!(c != a, "seeds {seed} and {} made the same bout", seed + 100);
    }
    assert!(total_hits > 0, "no punch landed in three bouts of 20 s");
}

#[test]
fn scripted_against_an_external_fighter_and_a_replay_runs() {
    for kinds in [
        [ControllerKind::Scripted, ControllerKind::External],
        [ControllerKind::External, ControllerKind::Scripted],
        [ControllerKind::Replay, ControllerKind::Scripted],
        [ControllerKind::Scripted, ControllerKind::Replay],
    ] {
        let mut env = Env::new(scripted_config(kinds, 300)).unwrap();
        let (a, ..) = bout(&mut env, 5, 300);
        let (b, ..) = bout(&mut env, 5, 300);
        assert!(a.len() > 30, "{kinds:?}: ended after {} frames", a.len());
        assert!(a == b, "{kinds:?}: not deterministic");
        // The scripted fighter moves (it is not holding a pose).
        let s = if kinds[0] == ControllerKind::Scripted { 0 } else { 1 };
        let travel: f64 = a.windows(2).map(|w| (w[1][s].positions[HIPS] - w[0][s].positions[HIPS]).length()).sum();
        assert!(travel > 0.1, "{kinds:?}: the scripted fighter travelled {travel} m");
    }
}

#[test]
fn a_scripted_fighter_builds_its_next_frame_on_the_corrected_pose() {
    // Two scripted boxers started almost on top of each other: the physics corrects, and each boxer's body
    // must carry the correction (its root moved by the hips' horizontal displacement, its pose the
    // corrected one, the next frame built from it).
    let mut cfg = config([ControllerKind::Scripted, ControllerKind::Scripted], Mode::Resolve, 0.3);
    cfg.max_frames = 600;
    let mut env = Env::new(cfg).unwrap();
    env.reset(11).unwrap();
    let mut corrected_frames = 0;
    for _ in 0..600 {
        let (proposed, [p0, p1]) = proposals(&env);
        let s = env.step([None, None]).unwrap();
        let after = env.fighters().unwrap();
        for (i, p) in [p0, p1].iter().enumerate() {
            let Some(boxer) = after[i].scripted_boxer() else {
                continue;
            };
            // The boxer's pose is the fighter's (corrected) state.
            assert!(boxer.pose() == after[i].pose(), "fighter {i}: the boxer's pose is not the corrected one");
            let d = after[i].pose().positions[HIPS] - p.positions[HIPS];
            let was = proposed[i].scripted_boxer().unwrap().boxer.body.root;
            let root = boxer.boxer.body.root;
            assert!((root - (was + glam::DVec3::new(d.x, 0.0, d.z))).length() < 1e-12, "fighter {i}: root {root:?}, proposed {was:?}, hips moved {d:?}");
        }
        if s.info.penetrating_pairs_before > 0 && (after[0].pose() != &p0 || after[1].pose() != &p1) {
            corrected_frames += 1;
            // The observation is built from the corrected state, not the proposal.
            let f = &after[0];
            let expect = agent_feature(&root_frame(&f.previous), &root_frame(f.pose()), f.pose(), &velocities(&f.previous, f.pose(), 30.0));
            assert_eq!(&s.obs[0][..AGENT_DIM], &expect[..]);
            // The next proposal starts from the corrected pose.
            let mut next = after.clone();
            let _ = next[0].propose(None, false, after[1].as_opponent(), 30.0);
            assert!(next[0].scripted_boxer().unwrap().boxer.body.prev_pose == *after[0].pose());
        }
        if s.terminated || s.truncated {
            break;
        }
    }
    println!("frames corrected: {corrected_frames}");
    assert!(corrected_frames > 3, "the test bout must correct on several frames: {corrected_frames}");
}

#[test]
fn a_scripted_boxer_defends_against_punches_it_only_sees_in_the_pose() {
    // A replay of the capture has no cues: the scripted boxer perceives its punches from the gloves' motion
    // toward its head, and blocks, slips or ducks some of them.
    use ringside_env::sparring::Action;
    let mut env = Env::new(scripted_config([ControllerKind::Replay, ControllerKind::Scripted], 900)).unwrap();
    let mut defences = 0;
    let mut attacks = 0;
    for seed in [0u64, 1] {
        env.reset(seed).unwrap();
        let mut last = Action::Guard;
        loop {
            let s = env.step([None, None]).unwrap();
            let b = &env.fighters().unwrap()[1].scripted_boxer().unwrap().boxer;
            if b.action != last && matches!(b.action, Action::Block | Action::Slip | Action::Duck) {
                defences += 1;
            }
            if b.action != last && b.action.is_attack() {
                attacks += 1;
            }
            last = b.action;
            if s.terminated || s.truncated {
                break;
            }
        }
    }
    println!("against the replay: {defences} defences, {attacks} attacks in 60 s");
    assert!(defences >= 5, "{defences} defences");
    assert!(attacks >= 2, "{attacks} attacks");
}

#[test]
fn the_policy_reacts_to_the_corrected_state_and_is_seeded() {
    let run = |seed: u64| {
        let mut env = Env::new(config([ControllerKind::Policy, ControllerKind::Scripted], Mode::Resolve, 0.9)).unwrap();
        env.reset(seed).unwrap();
        let mut obs = Vec::new();
        for _ in 0..40 {
            let s = env.step([None, None]).unwrap();
            // Both policy histories end with the corrected frame of both fighters.
            let f = env.fighters().unwrap();
            let brain = env.brain().expect("a policy fighter has a brain");
            for i in 0..2 {
                assert_eq!(brain.history(i).last().pose, *f[i].pose(), "fighter {i}");
            }
            obs.extend(s.obs[0].iter().map(|v| v.to_bits()));
            if s.terminated || s.truncated {
                break;
            }
        }
        obs
    };
    let a = run(4);
    assert_eq!(a, run(4), "same seed, same bout");
    assert_ne!(a, run(5), "different seeds differ");
}
