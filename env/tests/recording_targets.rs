//! A recorded bout can carry what its controllers proposed on every frame beside what the physics made of
//! it: the pairs `ringside train policy` learns a simulated history's next motion from.

use std::path::Path;

use ringside_env::{ControllerKind, Env, EnvConfig};
use ringside_physics::correction::Mode;

#[test]
fn a_dynamic_bout_records_the_targets_its_bodies_tracked() {
    let mut c = EnvConfig { controllers: [ControllerKind::Scripted, ControllerKind::Scripted], max_frames: 40, ..EnvConfig::default() };
    c.physics.mode = Mode::Dynamic;
    let mut env = Env::new(c).unwrap();
    env.set_recording(true);
    env.set_recording_targets(true);
    env.reset(3).unwrap();
    let mut proposed = Vec::new();
    for _ in 0..40 {
        let s = env.step([None, None]).unwrap();
        proposed.push(*env.proposed().unwrap());
        if s.terminated || s.truncated {
            break;
        }
    }
    let bout = env.bout();
    let targets = bout.targets(Path::new("recorded")).unwrap().expect("recorded with targets");
    assert_eq!(targets[0].poses.len(), bout.frames());
    let mut apart = 0.0f64;
    for (k, p) in proposed.iter().enumerate() {
        for f in 0..2 {
            let (t, w) = (&targets[f].poses[k + 1], &bout.fighters[f].poses[k + 1]);
            for j in 0..21 {
                assert!((t.positions[j] - p[f].positions[j]).length() < 1e-6, "frame {}: the proposal as the env saw it", k + 1);
                apart = apart.max((t.positions[j] - w.positions[j]).length());
            }
        }
    }
    // The simulated bodies lag what they were asked to do: the file holds both, and they differ.
    assert!(apart > 1e-3, "targets and simulated poses are the same ({apart} m)");
    // Without the switch the file is as before.
    let mut env = Env::new(EnvConfig { controllers: [ControllerKind::Scripted, ControllerKind::Scripted], max_frames: 5, ..EnvConfig::default() }).unwrap();
    env.set_recording(true);
    env.reset(3).unwrap();
    env.step([None, None]).unwrap();
    assert!(env.bout().targets(Path::new("recorded")).unwrap().is_none());
    // Switched on mid-bout it waits for the next reset, so the proposals always cover the bout's frames.
    env.set_recording_targets(true);
    env.step([None, None]).unwrap();
    assert!(env.bout().targets(Path::new("recorded")).unwrap().is_none());
    env.reset(4).unwrap();
    env.step([None, None]).unwrap();
    assert_eq!(env.bout().targets(Path::new("recorded")).unwrap().expect("kept from this reset")[1].poses.len(), 2);
}
