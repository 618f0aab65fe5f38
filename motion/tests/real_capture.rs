//! End-to-end checks on the bundled real capture (assets/mocap/Boxing_Toes.bvh).

use ringside_motion::features::{agent_series, pair_series, AGENT_DIM};
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::metrics;
use ringside_motion::normalize::Normalizer;
use ringside_motion::reconstruct::{replay_features, AgentState, ReconstructOptions};
use ringside_motion::resample::resample;
use ringside_motion::root::root_frames;
use ringside_motion::{Clip, Skeleton, J};

fn capture_30fps() -> Clip {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/mocap/Boxing_Toes.bvh");
    let bvh = Bvh::read(path.as_ref()).expect("the bundled capture parses");
    let map = JointMap::detect(&bvh).expect("a built-in map fits the capture");
    let clip = bvh_to_clip(&bvh, &map, Unit::Centimetre, UpAxis::Y).expect("retargets");
    assert_eq!(clip.len(), 3069);
    resample(&clip, 30.0, 0.0).expect("resamples")
}

/// Per-frame mean joint error (m) of the clip reconstructed from its own Eq. 2 features.
fn round_trip_errors(clip: &Clip, options: ReconstructOptions) -> Vec<f64> {
    let feats = agent_series(&clip.poses, clip.fps);
    let roots = root_frames(&clip.poses);
    let skeleton = Skeleton::measure(&clip.poses[0]);
    let first = AgentState { root: roots[0], pose: clip.poses[0] };
    let rec = replay_features(options, &skeleton, clip.fps, first, &feats);
    rec.iter()
        .zip(&clip.poses[1..])
        .map(|(r, g)| (0..J).map(|j| (r.positions[j] - g.positions[j]).length()).sum::<f64>() / J as f64)
        .collect()
}

#[test]
fn feature_round_trip_on_the_whole_clip_stays_below_a_centimetre() {
    let clip = capture_30fps();
    assert_eq!(clip.len(), 921); // 3069 frames at 100 fps -> samples at 0, 3.33, ..., 3066.67
    for options in [
        ReconstructOptions::default(),
        ReconstructOptions { interpolate: false, align: true },
        ReconstructOptions { interpolate: true, align: false },
        ReconstructOptions { interpolate: false, align: false },
    ] {
        let err = round_trip_errors(&clip, options);
        let mean = metrics::mean(&err);
        let worst = err.iter().cloned().fold(0.0, f64::max);
        println!("{options:?}: mean {:.4} cm, worst frame {:.4} cm", 100.0 * mean, 100.0 * worst);
        assert!(mean < 0.01, "{options:?}: mean joint error {mean} m");
        assert!(worst < 0.02, "{options:?}: the error grew to {worst} m");
    }
}

#[test]
fn features_of_the_real_clip_are_finite_and_normalisable() {
    let clip = capture_30fps();
    let feats = agent_series(&clip.poses, clip.fps);
    assert_eq!(feats.len(), clip.len() - 1);
    assert!(feats.iter().all(|f| f.len() == AGENT_DIM && f.iter().all(|x| x.is_finite())));
    let norm = Normalizer::fit(&feats).unwrap();
    // Hips x and z are exactly 0 in the root frame: their std is floored to 1 (spec §2.6).
    assert_eq!(norm.std[0], 1.0);
    assert_eq!(norm.std[2], 1.0);
    assert!(norm.std[1] > 1e-3, "hips height varies over a boxing clip");
    // Facing a mirrored copy of itself: the pair features have the documented sizes.
    let pair = pair_series(&clip.poses, &clip.poses, clip.fps);
    assert_eq!(pair.opponent.len(), feats.len());
    assert_eq!(pair.root_info[0][0], 0.0, "r_dis of a fighter against itself at the first frame is 0");
}

#[test]
fn metrics_of_the_real_clip_are_plausible() {
    let clip = capture_30fps();
    let pos = clip.positions();
    let jitter = metrics::mean(&metrics::jitter(&pos, 30.0));
    let fs = metrics::mean(&metrics::foot_slide(&pos));
    println!("real capture at 30 fps: jitter {jitter:.3} (10 m/s^3), foot sliding {fs:.3} cm/frame");
    // A real capture is smooth but not still, and its feet mostly stay planted.
    assert!(jitter > 1.0 && jitter < 100.0, "jitter {jitter}");
    assert!(fs > 0.0 && fs < 3.0, "foot sliding {fs}");
}
