//! The bundled default model (assets/models/default) loads and generates: two fighters from 4 seed frames
//! of two sparring-style poses, one policy step each, finite poses with the fighters' bone lengths.

use std::path::Path;

use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::resample::resample;
use ringside_motion::root::root_frame;
use ringside_motion::skeleton::{parent, ALIGNMENT, J};
use ringside_motion::Pose;
use ringside_policy::Policy;

fn capture_seed() -> (Vec<Pose>, Vec<Pose>) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let bvh = Bvh::read(&root.join("assets/mocap/Boxing_Toes.bvh")).unwrap();
    let clip = bvh_to_clip(&bvh, &JointMap::detect(&bvh).unwrap(), Unit::Centimetre, UpAxis::Y).unwrap();
    let clip = resample(&clip, 30.0, 0.0).unwrap();
    let a: Vec<Pose> = clip.poses[200..204].to_vec();
    // The opponent: the mirrored capture turned to face the first fighter, 1 m in front of it.
    let r = root_frame(&a[3]);
    let turn = glam::DMat3::from_rotation_y(std::f64::consts::PI);
    let b: Vec<Pose> = clip.poses[300..304]
        .iter()
        .map(|p| {
            let m = p.mirrored();
            let mr = root_frame(&m);
            m.translated(-mr.position).rotated(&(r.rotation * turn * mr.rotation.transpose())).translated(r.position + r.forward())
        })
        .collect();
    (a, b)
}

#[test]
fn the_default_model_loads_and_acts() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models/default");
    ringside_policy::set_threads(1);
    let policy = Policy::load(&dir, tch::Device::Cpu).expect("the default model loads");
    tch::manual_seed(0);
    let (a, b) = capture_seed();
    let (mut ha, hb) = policy.start(&a, &b).unwrap();
    let poses = policy.act(&mut ha, &hb).unwrap();
    let skeleton = ringside_motion::Skeleton::measure(&a[3]);
    for p in &poses {
        p.check_values("generated").unwrap();
        for j in 1..J {
            if ALIGNMENT[j] {
                let len = (p.positions[j] - p.positions[parent(j).unwrap()]).length();
                assert!((len - skeleton.bone_length(j)).abs() < 1e-6, "joint {j}: bone {len}");
            }
        }
    }
    // The generated frames continue from the seed: the root moves less than 0.5 m in 4 frames.
    let moved = (root_frame(&poses[3]).position - root_frame(&a[3]).position).length();
    assert!(moved < 0.5, "{moved}");
}
