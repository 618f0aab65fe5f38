//! Physics `dynamic`, `PolicyFeedback::Contact`: a policy fighter's history gets its target moved by what
//! the contacts did, and none of its body's lag behind that target.

use ringside_env::{ControllerKind, Env, EnvConfig, PolicyFeedback};
use ringside_motion::rigid::{lift_above_floor, project_onto_skeleton};
use ringside_motion::skeleton::J;
use ringside_motion::Pose;
use ringside_physics::correction::Mode;

fn env(feedback: PolicyFeedback) -> Env {
    let mut c = EnvConfig { controllers: [ControllerKind::Policy, ControllerKind::Policy], max_frames: 120, policy_feedback: feedback, ..EnvConfig::default() };
    c.physics.mode = Mode::Dynamic;
    Env::new(c).unwrap()
}

fn largest_joint_difference(a: &Pose, b: &Pose) -> f64 {
    (0..J).map(|j| (a.positions[j] - b.positions[j]).length()).fold(0.0, f64::max)
}

/// Over 60 frames with the bodies passing through each other: for each frame, the largest joint
/// difference of red's history frame from its (rigid) target and of its simulated body from that target.
fn untouched_bout(feedback: PolicyFeedback) -> Vec<(f64, f64)> {
    let mut env = env(feedback);
    env.reset(3).unwrap();
    env.physics_mut().unwrap().dynamic_world_mut().unwrap().set_fighters_collide(false);
    let mut out = Vec::new();
    for _ in 0..60 {
        env.step([None, None]).unwrap();
        let target = env.physics_mut().unwrap().dynamic_targets().unwrap()[0];
        let f = &env.fighters().unwrap()[0];
        let mut rigid = project_onto_skeleton(&f.skeleton, &target);
        lift_above_floor(&mut rigid);
        out.push((largest_joint_difference(f.controller_pose(), &rigid), largest_joint_difference(f.pose(), &rigid)));
    }
    out
}

#[test]
fn without_contact_the_history_is_the_target_not_the_lagging_body() {
    let contact = untouched_bout(PolicyFeedback::Contact);
    let history = contact.iter().map(|d| d.0).fold(0.0, f64::max);
    let lag = contact.iter().map(|d| d.1).fold(0.0, f64::max);
    println!("contact feedback: history up to {:.2e} m from the target, the body up to {:.1} mm", history, lag * 1e3);
    assert!(lag > 5e-3, "the body should lag its target by millimetres at least ({lag} m)");
    assert!(history < 1e-6, "with nothing touching the body, its history is its target ({history} m off)");
    // Fed the body itself, the history is the body: its lag and all.
    let body = untouched_bout(PolicyFeedback::Body);
    let history = body.iter().map(|d| d.0).fold(0.0, f64::max);
    assert!(history > 5e-3, "body feedback shows the body's lag ({history} m)");
}

#[test]
fn the_written_bout_is_the_simulated_bodies_whatever_the_history_shows() {
    let mut env = env(PolicyFeedback::Contact);
    env.set_recording(true);
    env.reset(1).unwrap();
    for _ in 0..30 {
        env.step([None, None]).unwrap();
    }
    let f = env.fighters().unwrap();
    let bout = env.bout();
    let last = bout.fighters[0].poses.last().unwrap();
    assert_eq!(last.positions, f[0].pose().positions, "the bout writes the simulated body");
    assert!(largest_joint_difference(f[0].pose(), f[0].controller_pose()) > 1e-3, "the history is not the body");
}
