//! Rapier against MuJoCo on the same capsules (feature `mujoco`).
#![cfg(feature = "mujoco")]

use std::sync::Arc;

use glam::DVec3;
use ringside_physics::body::BodyModel;
use ringside_physics::crosscheck::{pairs_of_contacts, Agreement, DEFAULT_MIN_DEPTH_M};
use ringside_physics::mujoco::MujocoWorld;
use ringside_physics::synthetic;
use ringside_physics::world::ContactWorld;

#[test]
fn rapier_and_mujoco_agree_on_overlapping_synthetic_fighters() {
    let skel = synthetic::test_skeleton();
    let model = Arc::new(BodyModel::new(&skel));
    let mut rapier = ContactWorld::new(model.clone(), model.clone(), 0.0);
    rapier.set_skip_when_apart(false);
    let mut mujoco = MujocoWorld::new([&model, &model], 2.45).unwrap();
    let mut agreement = Agreement::default();
    let mut penetrating_frames = 0;
    for k in 0..60 {
        // Fighters facing each other, walking through each other from 1.0 m to 0.2 m apart.
        let gap = 1.0 - 0.8 * k as f64 / 59.0;
        let a = synthetic::guard_pose(&skel, DVec3::new(0.0, 0.95, 0.0), 0.0);
        let b = synthetic::guard_pose(&skel, DVec3::new(0.02 * (k % 5) as f64, 0.95, gap), std::f64::consts::PI + 0.1 * (k % 3) as f64);
        let r = pairs_of_contacts(rapier.contacts(&a, &b));
        let segs = *rapier.segments();
        let m = mujoco.contacts_of_segments(&segs).to_vec();
        penetrating_frames += (!r.is_empty()) as usize;
        agreement.add_frame(&r, &m, DEFAULT_MIN_DEPTH_M);
    }
    println!("{agreement:?}");
    assert!(penetrating_frames > 20, "the fighters must overlap on many frames: {penetrating_frames}");
    assert!(agreement.rapier_pairs > 50);
    assert!(agreement.precision() >= 0.99 && agreement.recall() >= 0.99, "{agreement:?}");
    assert!(agreement.max_depth_diff_m <= 1e-3, "{agreement:?}");
}

