//! Mode `dynamic`: the real capture tracked by a simulated body, standing with and without the assist,
//! a sparring bout's hits found again on its simulated poses, determinism and bad input.

use std::sync::Arc;

use glam::DVec3;
use ringside_motion::Pose;
use ringside_physics::bench::{capture_bout, Bout, CAPTURE};
use ringside_physics::body::{BodyModel, BodyParams};
use ringside_physics::dynamic::{DynamicParams, DynamicWorld};
use ringside_physics::stored::as_stored;
use ringside_physics::{Mode, Physics, PhysicsConfig, PhysicsError, Ring};

const FPS: f64 = 30.0;

fn capture() -> Bout {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    // The mirrored copy 2.2 m away: the first fighter tracks its capture alone.
    capture_bout(&path, FPS, 0.0, 2.2).unwrap()
}

/// The ropes far away: a tracker on an empty canvas.
fn open_floor() -> Ring {
    Ring { half_side_m: 50.0 }
}

/// Mean and worst frame's mean joint error of fighter 0 tracking `frames`, metres, and the first frame it
/// was down.
fn track(bout: &Bout, frames: &[[Pose; 2]], params: DynamicParams) -> (f64, f64, Option<usize>) {
    let mut world = DynamicWorld::new(bout.models.clone(), params, &open_floor(), &frames[0]).unwrap();
    let mut out = frames[0];
    let (mut mean, mut worst, mut fell) = (0.0, 0.0f64, None);
    for (k, t) in frames.iter().enumerate() {
        let f = world.step(t, 1.0 / FPS, &mut out).unwrap();
        mean += f.tracking_error_m[0] / frames.len() as f64;
        worst = worst.max(f.tracking_error_m[0]);
        if f.fallen[0] && fell.is_none() {
            fell = Some(k);
        }
        for p in &out {
            assert!(p.positions.iter().all(|v| v.is_finite()), "frame {k}: a simulated joint is not finite");
        }
    }
    (mean, worst, fell)
}

#[test]
fn the_capture_is_tracked_within_3_cm() {
    let bout = capture();
    // The capture's first 20 s (it kneels after 23 s, which the fall test must not count).
    let frames = &bout.frames[..600];
    let (mean, worst, fell) = track(&bout, frames, DynamicParams::default());
    println!("capture, 20 s, default assist: mean joint error {:.1} mm, worst frame {:.1} mm", mean * 1e3, worst * 1e3);
    assert!(mean <= 0.030, "mean joint error {:.1} mm", mean * 1e3);
    assert!(worst <= 0.080, "worst frame {:.1} mm", worst * 1e3);
    assert_eq!(fell, None, "the assisted body fell");
}

#[test]
fn without_the_assist_a_standing_body_falls_and_with_it_stands() {
    let bout = capture();
    // The capture's first frame held for 5 s.
    let still = vec![bout.frames[0]; 150];
    let (_, _, fell) = track(&bout, &still, DynamicParams::default());
    assert_eq!(fell, None, "the default assist holds a standing body up");
    let (_, _, fell) = track(&bout, &still, DynamicParams { assist: 0.0, ..DynamicParams::default() });
    let fell = fell.expect("a PD-tracked body with no assist and no balance law falls");
    println!("standing without assist: down after {:.2} s", fell as f64 / FPS);
    assert!(fell > 0, "down on its first frame: the fall test is wrong");
}

fn run_dynamic(bout: &Bout, frames: usize) -> (Vec<[Pose; 2]>, Vec<(u64, usize, usize)>, f64, usize) {
    let config = PhysicsConfig { mode: Mode::Dynamic, ..PhysicsConfig::default() };
    let mut p = Physics::new(bout.models[0].clone(), bout.models[1].clone(), config).unwrap();
    let (mut written, mut hits, mut deepest, mut impacts) = (Vec::new(), Vec::new(), 0.0f64, 0);
    for frame in &bout.frames[..frames] {
        let mut poses = *frame;
        let r = p.step(&mut poses, 1.0 / FPS).unwrap();
        hits.extend(r.hits.iter().map(|h| (r.frame, h.attacker, h.hand.index())));
        deepest = deepest.max(r.penetration_after.max_depth_m);
        for i in &r.impacts {
            assert!(i.peak_force_n.is_finite() && i.impulse_ns >= 0.0 && i.glove_speed_mps >= 0.0, "{i:?}");
            assert!(i.head_accel_g.is_finite() && i.head_rot_accel_radps2.is_finite(), "{i:?}");
            impacts += 1;
        }
        written.push(poses);
    }
    (written, hits, deepest, impacts + p.flush_impacts().len())
}

#[test]
fn a_sparring_bout_s_hits_are_found_again_on_its_simulated_poses() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    let bout = capture_bout(&path, FPS, 1.0, 0.9).unwrap();
    let (written, hits, deepest, impacts) = run_dynamic(&bout, bout.frames.len());
    println!("sparring, dynamic: {} hits, deepest {:.1} mm", hits.len(), deepest * 1e3);
    assert!(!hits.is_empty(), "the capture's punches land on its mirrored copy");
    assert_eq!(impacts, hits.len(), "every hit gets its impact measures");
    assert!(deepest <= 0.02, "simulated bodies overlap by {:.1} mm", deepest * 1e3);
    // The written poses, as a file keeps them, re-detected: the same hits on the same frames.
    let stored: Vec<[Pose; 2]> = written.iter().map(|p| [as_stored(&p[0]), as_stored(&p[1])]).collect();
    assert_eq!(stored, written, "simulated poses are already float32");
    let models = [Arc::new(BodyModel::from_pose(&bout.frames[0][0])), Arc::new(BodyModel::from_pose(&bout.frames[0][1]))];
    let config = PhysicsConfig { mode: Mode::Detect, touch_within_margin: true, ..PhysicsConfig::default() };
    let mut detect = Physics::new(models[0].clone(), models[1].clone(), config).unwrap();
    let mut again = Vec::new();
    for frame in &stored {
        let mut poses = *frame;
        let r = detect.step(&mut poses, 1.0 / FPS).unwrap();
        again.extend(r.hits.iter().map(|h| (r.frame, h.attacker, h.hand.index())));
    }
    assert_eq!(again, hits);
}

#[test]
fn the_same_targets_give_the_same_bytes() {
    let bout = capture();
    let (a, ha, _, _) = run_dynamic(&bout, 120);
    let (b, hb, _, _) = run_dynamic(&bout, 120);
    assert_eq!(a, b);
    assert_eq!(ha, hb);
}

#[test]
fn bad_input_is_refused_by_name() {
    let bout = capture();
    let bad = |params: DynamicParams, field: &str| {
        let err = match DynamicWorld::new(bout.models.clone(), params, &open_floor(), &bout.frames[0]) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{field}: accepted"),
        };
        assert!(err.contains(field), "{err}");
    };
    bad(DynamicParams { rate_hz: 10.0, ..Default::default() }, "rate_hz");
    bad(DynamicParams { assist: f64::NAN, ..Default::default() }, "assist");
    bad(DynamicParams { assist: -1.0, ..Default::default() }, "assist");
    let mut g = DynamicParams::default();
    g.gains[3].kp_nm_per_rad = f64::INFINITY;
    bad(g, "kp_nm_per_rad");
    // A body of mass 0 is refused where it is built.
    let zero = BodyModel::with_params(&bout.models[0].skeleton, &BodyParams { total_mass_kg: 0.0, ..Default::default() });
    assert!(zero.unwrap_err().to_string().contains("total_mass_kg"));
    // A NaN target: the step fails, naming the fighter and the joint; the poses are left as they were.
    let config = PhysicsConfig { mode: Mode::Dynamic, ..PhysicsConfig::default() };
    let mut p = Physics::new(bout.models[0].clone(), bout.models[1].clone(), config).unwrap();
    let mut poses = bout.frames[0];
    p.step(&mut poses, 1.0 / FPS).unwrap();
    let mut nan = bout.frames[1];
    nan[1].positions[7] = DVec3::new(f64::NAN, 0.0, 0.0);
    let before = nan;
    match p.step(&mut nan, 1.0 / FPS) {
        Err(PhysicsError::NonFinitePose { fighter: 1, joint: 7, .. }) => {}
        other => panic!("{other:?}"),
    }
    assert_eq!(nan[0], before[0]);
}
