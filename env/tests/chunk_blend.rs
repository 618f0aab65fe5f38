//! The policy's 4-frame chunks entered smoothly: without the blend the frames that straddle a chunk boundary
//! carry most of the jitter; with it the jitter is even over the chunk's frames, and every bone stays rigid.

use ringside_env::{ControllerKind, Env, EnvConfig};
use ringside_motion::metrics;
use ringside_motion::rigid::max_bone_error_m;
use ringside_motion::Skeleton;
use ringside_physics::correction::Mode;

/// Jitter of both fighters (the main job's measure) by frame phase within a chunk.
fn jitter_by_phase(blend: bool) -> ([f64; 4], f64) {
    let mut config = EnvConfig {
        controllers: [ControllerKind::Policy, ControllerKind::Policy],
        max_frames: 400,
        start_distance_m: 0.9,
        blend_policy_chunks: blend,
        ..EnvConfig::default()
    };
    // The policy's own motion, without the correction's moves.
    config.physics.mode = Mode::Off;
    let mut env = Env::new(config).unwrap();
    env.set_recording(true);
    env.reset(1).unwrap();
    loop {
        let s = env.step([None, None]).unwrap();
        if s.terminated || s.truncated {
            break;
        }
    }
    let bout = env.bout();
    let mut sum = [0.0; 4];
    let mut count = [0usize; 4];
    let mut worst_bone: f64 = 0.0;
    for clip in &bout.fighters {
        let skeleton = Skeleton::measure(&clip.poses[0]);
        for p in &clip.poses {
            worst_bone = worst_bone.max(max_bone_error_m(&skeleton, p));
        }
        for (n, j) in metrics::jitter(&clip.positions(), bout.fps).into_iter().enumerate() {
            sum[n % 4] += j;
            count[n % 4] += 1;
        }
    }
    (std::array::from_fn(|k| sum[k] / count[k] as f64), worst_bone)
}

fn spread(by_phase: &[f64; 4]) -> f64 {
    let max = by_phase.iter().cloned().fold(f64::MIN, f64::max);
    let min = by_phase.iter().cloned().fold(f64::MAX, f64::min);
    max / min
}

#[test]
fn the_blend_removes_the_kink_at_chunk_boundaries_and_keeps_bones_rigid() {
    let (plain, plain_bone) = jitter_by_phase(false);
    let (blended, blended_bone) = jitter_by_phase(true);
    // As predicted, the boundary frames are far rougher than the chunk's inside.
    assert!(spread(&plain) > 2.0, "without the blend: {plain:?}");
    assert!(spread(&blended) < 1.5, "with the blend: {blended:?}");
    let mean = |v: &[f64; 4]| v.iter().sum::<f64>() / 4.0;
    assert!(mean(&blended) < mean(&plain), "{blended:?} vs {plain:?}");
    assert!(plain_bone < 1e-3 && blended_bone < 1e-3, "bones off by {plain_bone} / {blended_bone} m");
}
