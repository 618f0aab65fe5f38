//! Physics `dynamic` closes the loop: a hit's momentum moves the struck policy fighter's simulated body,
//! and that body, fed back into the policy's history (whole, or as what the contacts did to it), changes
//! what the policy predicts next.

use ringside_env::{ControllerKind, Env, EnvConfig, PolicyFeedback};
use ringside_motion::skeleton::{HEAD, J};
use ringside_motion::Pose;
use ringside_physics::correction::Mode;

fn env(feedback: PolicyFeedback) -> Env {
    let mut c = EnvConfig { controllers: [ControllerKind::Policy, ControllerKind::Scripted], max_frames: 900, policy_feedback: feedback, ..EnvConfig::default() };
    c.physics.mode = Mode::Dynamic;
    Env::new(c).unwrap()
}

/// Steps a bout of seed `seed` for `steps` steps; before step `ablate` the two bodies stop colliding.
/// Returns each step's proposed poses, the written (simulated) poses after it, and the steps in which
/// blue landed a hit on red.
fn run(feedback: PolicyFeedback, seed: u64, steps: usize, ablate: Option<usize>) -> (Vec<[Pose; 2]>, Vec<[Pose; 2]>, Vec<usize>) {
    let mut env = env(feedback);
    env.reset(seed).unwrap();
    let (mut proposed, mut written, mut hits) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..steps {
        if ablate == Some(k) {
            env.physics_mut().unwrap().dynamic_world_mut().unwrap().set_fighters_collide(false);
        }
        let s = env.step([None, None]).unwrap();
        proposed.push(*env.proposed().unwrap());
        let f = env.fighters().unwrap();
        written.push([*f[0].pose(), *f[1].pose()]);
        if s.info.hits[1] > 0 {
            hits.push(k);
        }
        if s.terminated || s.truncated {
            break;
        }
    }
    (proposed, written, hits)
}

fn largest_joint_difference(a: &Pose, b: &Pose) -> f64 {
    (0..J).map(|j| (a.positions[j] - b.positions[j]).length()).fold(0.0, f64::max)
}

#[test]
fn a_landed_hit_changes_the_struck_policy_fighter_s_next_predictions() {
    landed_hit_changes_next_predictions(PolicyFeedback::Contact);
}

#[test]
fn fed_its_whole_body_a_landed_hit_changes_the_struck_policy_fighter_s_next_predictions() {
    landed_hit_changes_next_predictions(PolicyFeedback::Body);
}

fn landed_hit_changes_next_predictions(feedback: PolicyFeedback) {
    // The first seed whose scripted boxer lands on the policy within the bout's first 30 s.
    let (seed, steps, hit, with) = (0..8u64)
        .find_map(|seed| {
            let r = run(feedback, seed, 900, None);
            r.2.first().copied().map(|k| (seed, k + 12, k, r))
        })
        .expect("the scripted boxer lands a hit on the policy within 30 s of one of 8 seeds");
    let (p_with, w_with) = (&with.0[..steps], &with.1[..steps]);
    // The same bout, the bodies passing through each other from the step of that hit: no momentum.
    let (p_without, w_without, _) = run(feedback, seed, steps, Some(hit));
    // Identical up to the hit (the same seed, the same bytes).
    assert_eq!(&p_with[..=hit], &p_without[..=hit], "seed {seed}: the proposals differ before the hit at step {hit}");
    assert_eq!(&w_with[..hit], &w_without[..hit]);
    // The punch moved red's body where the simulation put it, over the hit's contact window (its frame
    // and the next two: a glancing blow moves a body little on its first frame).
    let window = hit..(hit + 3).min(steps);
    let moved = window.clone().map(|k| largest_joint_difference(&w_with[k][0], &w_without[k][0])).fold(0.0, f64::max);
    let head = window.map(|k| (w_with[k][0].positions[HEAD] - w_without[k][0].positions[HEAD]).length()).fold(0.0, f64::max);
    println!("{feedback:?} feedback, seed {seed}, hit at step {hit}: red's joints up to {:.1} mm apart (head {:.1} mm) with and without the hit's momentum", moved * 1e3, head * 1e3);
    assert!(moved > 1e-3, "the hit did not move red's body ({moved} m)");
    // ... and red's policy, fed that body, predicts differently in the frames after it.
    let reaction: Vec<f64> = (hit + 1..steps).map(|k| largest_joint_difference(&p_with[k][0], &p_without[k][0])).collect();
    println!("red's proposals, largest joint difference in the {} steps after: {:?} mm", reaction.len(), reaction.iter().map(|d| (d * 1e3).round()).collect::<Vec<_>>());
    assert!(reaction.iter().any(|&d| d > 0.01), "red's predictions ignore the hit: {reaction:?}");
}
