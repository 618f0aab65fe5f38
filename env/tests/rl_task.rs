//! The RL task as an agent meets it: no action breaks the body, and the default reward orders plain
//! behaviours the way a boxer would.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_env::body::BODY_DIM;
use ringside_env::{ActionMode, ControllerKind, Env, EnvConfig};
use ringside_motion::formats::bout::Bout;
use ringside_motion::skeleton::{parent, HIPS, J};
use ringside_motion::Pose;

fn bone_lengths(p: &Pose) -> [f64; J] {
    let mut out = [0.0; J];
    for (j, o) in out.iter_mut().enumerate().skip(1) {
        *o = (p.positions[j] - p.positions[parent(j).unwrap()]).length();
    }
    out
}

/// Runs `steps` steps of uniform random actions in `mode` (red external against a replay), saves the bout,
/// reads it back and checks red's bones and hips on every stored frame.
fn random_actions_keep_the_body(mode: ActionMode, steps: usize) {
    let frames_per_step = if matches!(mode, ActionMode::Latent | ActionMode::Residual) { 4 } else { 1 };
    let config = EnvConfig {
        controllers: [ControllerKind::External, ControllerKind::Replay],
        action_mode: mode,
        frames_per_step,
        max_frames: steps * frames_per_step,
        out_of_ring_frames: usize::MAX,
        knockdown_frames: usize::MAX,
        ..EnvConfig::default()
    };
    let mut env = Env::new(config).unwrap();
    env.set_recording(true);
    env.reset(5).unwrap();
    let mut rng = Pcg64Mcg::seed_from_u64(17);
    for _ in 0..steps {
        let a: Vec<f32> = (0..env.action_dim()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let s = env.step([Some(&a), None]).unwrap();
        if s.terminated || s.truncated {
            break;
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bout.npz");
    env.save_bout(&path).unwrap();
    let bout = Bout::read(&path).unwrap();
    let red = &bout.fighters[0].poses;
    assert_eq!(red.len(), steps * frames_per_step + 1, "{}: the bout ran short", mode.name());
    let reference = bone_lengths(&red[0]);
    let mut worst = (0.0f64, 0, 0);
    for (f, p) in red.iter().enumerate() {
        let b = bone_lengths(p);
        for j in 1..J {
            let e = (b[j] - reference[j]).abs();
            if e > worst.0 {
                worst = (e, f, j);
            }
        }
        let lowest = p.positions.iter().map(|q| q.y).fold(f64::INFINITY, f64::min);
        assert!(lowest > -1e-3, "{}: frame {f} has a joint {lowest} m under the floor", mode.name());
        assert!(p.positions[HIPS].y > 0.0, "{}: frame {f} has the hips at {} m", mode.name(), p.positions[HIPS].y);
    }
    assert!(worst.0 < 1e-3, "{}: bone {} is {} mm off its length at frame {}", mode.name(), worst.2, worst.0 * 1e3, worst.1);
}

#[test]
fn uniform_random_body_actions_keep_every_bone() {
    random_actions_keep_the_body(ActionMode::Body, 1000);
}

#[test]
fn uniform_random_pose_actions_keep_every_bone() {
    random_actions_keep_the_body(ActionMode::Pose, 1000);
}

#[test]
fn uniform_random_latent_actions_keep_every_bone() {
    random_actions_keep_the_body(ActionMode::Latent, 1000);
}

#[test]
fn uniform_random_residual_actions_keep_every_bone() {
    random_actions_keep_the_body(ActionMode::Residual, 1000);
}

#[test]
fn uniform_random_sparse_actions_keep_every_bone() {
    random_actions_keep_the_body(ActionMode::Sparse, 1000);
}

/// A fixed behaviour of red against the scripted boxer.
#[derive(Clone, Copy, Debug)]
enum Behaviour {
    /// Red is the scripted boxer too.
    Scripted,
    /// Body mode, zero action: the starting guard, held.
    StandStill,
    /// Body mode, full speed backwards.
    WalkOut,
    /// Pose mode, every joint's height feature at its lowest (the crouch that knocked the fighter down and
    /// beat every other behaviour under the old reward).
    PoseCrouch,
    /// Physics dynamic: body mode, zero action, without the assist: the body falls over by itself.
    FallOver,
}

/// Red's return and how its bouts ended, over `seeds`; `dynamic` runs the simulated bodies with
/// `ringside/BoxingDynamic-v0`'s hit gate and cap.
fn returns(b: Behaviour, seeds: std::ops::Range<u64>, dynamic: bool) -> (f64, Vec<&'static str>) {
    let (red, mode) = match b {
        Behaviour::Scripted => (ControllerKind::Scripted, ActionMode::Body),
        Behaviour::PoseCrouch => (ControllerKind::External, ActionMode::Pose),
        _ => (ControllerKind::External, ActionMode::Body),
    };
    let mut config = EnvConfig { controllers: [red, ControllerKind::Scripted], action_mode: mode, frames_per_step: 4, ..EnvConfig::default() };
    if dynamic {
        config.physics.mode = ringside_physics::correction::Mode::Dynamic;
        config.rewards.hit_gate_ns = 2.0;
        config.rewards.hit_cap_ns = 10.0;
    }
    if matches!(b, Behaviour::FallOver) {
        config.agent_assist = Some(0.0);
    }
    let mut env = Env::new(config).unwrap();
    let action: Vec<f32> = match b {
        Behaviour::WalkOut => {
            let mut a = vec![0f32; BODY_DIM];
            a[0] = -1.0;
            a
        }
        Behaviour::PoseCrouch => (0..env.action_dim()).map(|k| if k % 256 < 252 && k % 256 % 12 == 1 { -1.0 } else { 0.0 }).collect(),
        _ => vec![0f32; env.action_dim()],
    };
    let mut total = 0.0;
    let mut ends = Vec::new();
    let mut terms = ringside_env::RewardTerms::default().named().map(|(n, _)| (n, 0.0));
    for seed in seeds {
        env.reset(seed).unwrap();
        loop {
            let s = env.step([(red == ControllerKind::External).then_some(action.as_slice()), None]).unwrap();
            total += s.reward[0];
            for (k, (_, v)) in s.info.terms[0].named().into_iter().enumerate() {
                terms[k].1 += v;
            }
            if s.terminated || s.truncated {
                ends.push(s.info.termination);
                break;
            }
        }
    }
    println!("{b:?}: {total:.2} {terms:.2?} {ends:?}");
    (total, ends)
}

#[test]
fn the_default_reward_orders_behaviours_as_a_boxer_would() {
    let seeds = 0..3;
    let (scripted, _) = returns(Behaviour::Scripted, seeds.clone(), false);
    let (still, still_ends) = returns(Behaviour::StandStill, seeds.clone(), false);
    let (out, out_ends) = returns(Behaviour::WalkOut, seeds.clone(), false);
    let (down, down_ends) = returns(Behaviour::PoseCrouch, seeds.clone(), false);
    println!("returns over 3 bouts: scripted {scripted:.2}, stand still {still:.2}, walk out {out:.2}, self-knockdown {down:.2}");
    assert!(still_ends.iter().all(|e| e.is_empty()), "standing still ended early: {still_ends:?}");
    assert!(out_ends.iter().all(|e| *e == "out_of_ring"), "walking out must leave the ring: {out_ends:?}");
    assert!(down_ends.iter().all(|e| *e == "knockdown"), "the crouch must knock the fighter down: {down_ends:?}");
    assert!(scripted > still, "the scripted boxer ({scripted}) must beat standing still ({still})");
    assert!(still > out, "standing still ({still}) must beat walking out of the ring ({out})");
    assert!(still > down, "standing still ({still}) must beat knocking yourself down ({down})");
}

#[test]
fn in_physics_dynamic_the_reward_orders_them_too_and_a_fall_is_the_knockdown() {
    let seeds = 0..3;
    let (scripted, _) = returns(Behaviour::Scripted, seeds.clone(), true);
    let (still, still_ends) = returns(Behaviour::StandStill, seeds.clone(), true);
    let (out, out_ends) = returns(Behaviour::WalkOut, seeds.clone(), true);
    let (fell, fell_ends) = returns(Behaviour::FallOver, seeds.clone(), true);
    println!("dynamic, returns over 3 bouts: scripted {scripted:.2}, stand still {still:.2}, walk out {out:.2}, fall over {fell:.2}");
    assert!(still_ends.iter().all(|e| e.is_empty()), "standing still (with the assist) ended early: {still_ends:?}");
    // A simulated body walked backwards by its root target is dragged into the ropes, which are walls here,
    // and may stay pinned there: most bouts, not all, end outside.
    assert!(out_ends.iter().filter(|e| **e == "out_of_ring").count() >= 2, "walking out must leave the ring: {out_ends:?}");
    assert!(fell_ends.iter().all(|e| *e == "knockdown"), "a body without the assist must fall and be down: {fell_ends:?}");
    assert!(scripted > still, "the scripted boxer ({scripted}) must beat standing still ({still})");
    assert!(still > out, "standing still ({still}) must beat walking out of the ring ({out})");
    assert!(still > fell, "standing still ({still}) must beat falling over ({fell})");
}
