//! Property tests of the round trips on generated motion: BVH write -> read, bout `.npz` write -> read, and
//! Eq. 2 features -> reconstruction. Poses come from forward kinematics of random local rotations on a
//! skeleton measured from the real capture, so every generated clip is a rigid, plausible body.

use std::io::Cursor;
use std::path::Path;
use std::sync::OnceLock;

use glam::{DMat3, DVec3, EulerRot};
use ndarray::ArrayD;
use proptest::prelude::*;
use ringside_motion::features::agent_series;
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, clip_to_bvh, JointMap};
use ringside_motion::kinematics::forward_kinematics;
use ringside_motion::reconstruct::{replay_features, AgentState, ReconstructOptions};
use ringside_motion::root::root_frames;
use ringside_motion::{Clip, Pose, Skeleton, J};

/// The bone offsets of the bundled capture's first frame.
fn skeleton() -> &'static Skeleton {
    static SKELETON: OnceLock<Skeleton> = OnceLock::new();
    SKELETON.get_or_init(|| {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/mocap/Boxing_Toes.bvh");
        let bvh = Bvh::read(Path::new(path)).unwrap();
        let clip = bvh_to_clip(&bvh, &JointMap::detect(&bvh).unwrap(), Unit::Centimetre, UpAxis::Y).unwrap();
        Skeleton::measure(&clip.poses[0])
    })
}

/// Local rotations within `range` radians of the rest pose on every axis, the root turned freely about Y.
fn local_rotations(range: f64) -> impl Strategy<Value = [DMat3; J]> {
    (prop::collection::vec((-range..range, -range..range, -range..range), J), -3.1f64..3.1).prop_map(|(angles, heading)| {
        let mut local = [DMat3::IDENTITY; J];
        for (j, (a, b, c)) in angles.into_iter().enumerate() {
            local[j] = DMat3::from_euler(EulerRot::YXZ, a, b, c);
        }
        local[0] = DMat3::from_rotation_y(heading) * local[0];
        local
    })
}

/// A clip of `frames` poses that move smoothly: each frame's rotations and root a small step from the last.
fn clip(frames: std::ops::Range<usize>) -> impl Strategy<Value = Clip> {
    (local_rotations(0.6), prop::collection::vec((local_rotations(0.05), -0.03f64..0.03, -0.03f64..0.03), frames), -2.0f64..2.0, -2.0f64..2.0)
        .prop_map(|(start, steps, x, z)| {
            let mut local = start;
            let mut root = DVec3::new(x, 1.0, z);
            let poses: Vec<Pose> = steps
                .into_iter()
                .map(|(step, dx, dz)| {
                    for j in 0..J {
                        local[j] = local[j] * step[j];
                    }
                    root += DVec3::new(dx, 0.0, dz);
                    forward_kinematics(skeleton(), root, &local)
                })
                .collect();
            Clip::new(30.0, poses)
        })
}

fn max_position_error(a: &Clip, b: &Clip) -> f64 {
    a.poses
        .iter()
        .zip(&b.poses)
        .flat_map(|(p, q)| (0..J).map(move |j| (p.positions[j] - q.positions[j]).length()))
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn bvh_write_then_read_gives_the_same_motion(clip in clip(1..12)) {
        let bvh = clip_to_bvh(&clip);
        let text = bvh.to_string();
        let back = Bvh::parse(&text, Path::new("generated.bvh")).unwrap();
        prop_assert_eq!(back.frames.len(), clip.len());
        let read = bvh_to_clip(&back, &JointMap::optical_mocap(), Unit::Centimetre, UpAxis::Y).unwrap();
        let err = max_position_error(&clip, &read);
        prop_assert!(err < 1e-4, "positions off by {} m", err);
        for (p, q) in clip.poses.iter().zip(&read.poses) {
            for j in 0..J {
                prop_assert!(p.rotations[j].abs_diff_eq(q.rotations[j], 1e-5), "rotation of joint {}", j);
            }
        }
    }

    #[test]
    fn npz_write_then_read_gives_the_same_bout(
        red in clip(0..10),
        second in any::<bool>(),
        fps in prop::sample::select(vec![24.0, 30.0, 60.0, 100.0, 120.0]),
        annotation in prop::collection::vec(-1e6f32..1e6, 0..8),
        labels in prop::collection::vec(any::<i32>(), 0..8),
    ) {
        let frames = red.len();
        let mut bout = Bout::single(Clip::new(fps, red.poses.clone()));
        if second {
            let blue: Vec<Pose> = red.poses.iter().map(|p| p.translated(DVec3::new(1.0, 0.0, 0.5)).mirrored()).collect();
            bout.fighters.push(Clip::new(fps, blue));
            bout.fighter_names.push("blue".into());
        }
        bout.arrays.insert("values".into(), ArrayD::from_shape_vec(vec![annotation.len()], annotation).unwrap());
        bout.int_arrays.insert("labels".into(), ArrayD::from_shape_vec(vec![labels.len()], labels).unwrap());
        bout.metadata = serde_json::json!({"frames": frames, "note": "ünïcödé 🥊"});
        let path = Path::new("generated.npz");
        let bytes = bout.to_npz_bytes(path).unwrap();
        let back = Bout::read_from(Cursor::new(bytes), path).unwrap();
        prop_assert_eq!(&back.fighter_names, &bout.fighter_names);
        prop_assert_eq!(&back.arrays, &bout.arrays);
        prop_assert_eq!(&back.int_arrays, &bout.int_arrays);
        prop_assert_eq!(&back.metadata, &bout.metadata);
        prop_assert_eq!(back.fps, fps);
        for (a, b) in bout.fighters.iter().zip(&back.fighters) {
            // Stored as float32: about 1e-7 of the magnitude (metres, within a few).
            prop_assert!(max_position_error(a, b) < 1e-6);
        }
    }

    #[test]
    fn features_reconstruct_the_motion_they_came_from(clip in clip(4..24)) {
        let feats = agent_series(&clip.poses, clip.fps);
        let roots = root_frames(&clip.poses);
        let first = AgentState { root: roots[0], pose: clip.poses[0] };
        let rec = replay_features(ReconstructOptions::default(), skeleton(), clip.fps, first, &feats);
        let truth = Clip::new(clip.fps, clip.poses[1..].to_vec());
        let err = max_position_error(&truth, &Clip::new(clip.fps, rec));
        prop_assert!(err < 0.01, "a joint reconstructed {} m away", err);
    }
}
