//! End-to-end tests of the physics step: scripted punches (hit, cooldown, block), correction, modes,
//! determinism, bad input and the real capture against its mirrored copy.

use std::f64::consts::PI;
use std::sync::Arc;

use glam::DVec3;
use ringside_motion::skeleton::{parent, J};
use ringside_motion::Pose;
use ringside_physics::bench::{bench, capture_bout};
use ringside_physics::body::{BodyModel, BodyPart, Hand, Region};
use ringside_physics::synthetic::{guard_pose, jab_pose, standing_pose, test_skeleton};
use ringside_physics::{FrameReport, Mode, Physics, PhysicsConfig, PhysicsError};

const FPS: f64 = 100.0;
const DT: f64 = 1.0 / FPS;
/// Root-to-root distance of the scripted bouts.
const D: f64 = 1.2;
/// Defender's x: its chest axis is on the line of the attacker's left glove.
const BX: f64 = 0.19;
/// Reach of the straight left arm's glove surface beyond the attacker's root, along +Z (0.54 arm + 0.10
/// glove + 0.055 radius), and the chest radius: the glove touches the chest at z_A = D − 0.82.
const TOUCH_Z: f64 = D - (0.54 + 0.10 + 0.055 + 0.125);

fn model() -> Arc<BodyModel> {
    Arc::new(BodyModel::new(&test_skeleton()))
}

fn physics(config: PhysicsConfig) -> Physics {
    let m = model();
    Physics::new(m.clone(), m, config).unwrap()
}

fn detect() -> PhysicsConfig {
    PhysicsConfig { mode: Mode::Detect, ..Default::default() }
}

fn bone_lengths(p: &Pose) -> [f64; J] {
    std::array::from_fn(|j| parent(j).map_or(0.0, |q| (p.positions[j] - p.positions[q]).length()))
}

/// Attacker root z per frame for a lunge at `speed` m/s that brings the glove `depth` into the chest at
/// frame `onset`, holds `hold` frames, then backs off at the same speed for `back` frames and comes back.
fn lunge(speed: f64, depth: f64, onset: usize) -> impl Fn(usize) -> f64 {
    move |k: usize| {
        let contact_z = TOUCH_Z + depth;
        if k <= onset {
            contact_z - speed * DT * (onset - k) as f64
        } else {
            contact_z
        }
    }
}

fn run(physics: &mut Physics, frames: &[[Pose; 2]]) -> Vec<FrameReport> {
    frames
        .iter()
        .map(|f| {
            let mut poses = *f;
            physics.step(&mut poses, DT).unwrap().clone()
        })
        .collect()
}

fn punch_frames(zs: &[f64], defender: Pose) -> Vec<[Pose; 2]> {
    let skel = test_skeleton();
    zs.iter().map(|&z| [jab_pose(&skel, DVec3::new(0.0, 0.0, z), 0.0, DVec3::Z), defender]).collect()
}

fn chest_defender() -> Pose {
    standing_pose(&test_skeleton(), DVec3::new(BX, 0.0, D), PI)
}

#[test]
fn straight_punch_into_the_chest_is_one_hit() {
    let speed = 5.0;
    let path = lunge(speed, 0.02, 10);
    let zs: Vec<f64> = (0..40).map(&path).collect();
    for mode in [Mode::Detect, Mode::Resolve] {
        let mut p = physics(PhysicsConfig { mode, ..Default::default() });
        let reports = run(&mut p, &punch_frames(&zs, chest_defender()));
        let hits: Vec<_> = reports.iter().flat_map(|r| r.hits.clone()).collect();
        assert_eq!(hits.len(), 1, "{mode:?}: {hits:?}");
        let hit = hits[0];
        assert_eq!(hit.frame, 10);
        assert_eq!(hit.attacker, 0);
        assert_eq!(hit.hand, Hand::Left);
        assert_eq!(hit.target.region, Region::Torso);
        assert_eq!(hit.target.part, BodyPart::Torso);
        assert_eq!(hit.target.capsule, 2, "the chest capsule");
        assert!((hit.closing_speed_mps - speed).abs() < 0.02 * speed, "closing speed {}", hit.closing_speed_mps);
        assert!((hit.normal - DVec3::Z).length() < 1e-4, "{:?}", hit.normal);
        assert!((hit.depth_m - 0.02).abs() < 1e-5, "{}", hit.depth_m);
        // Impulse from the effective mass of glove + forearm (2.23 %) and the upper trunk (15.96 %).
        let (m1, m2) = (75.0 * 0.0223, 75.0 * 0.1596);
        let m_eff = m1 * m2 / (m1 + m2);
        assert!((hit.effective_mass_kg - m_eff).abs() < 1e-9);
        assert!((hit.impulse_ns - m_eff * hit.closing_speed_mps).abs() < 1e-9);
        assert!(reports.iter().all(|r| r.blocks.is_empty()));
        if mode == Mode::Resolve {
            // The defender was pushed back along +Z after the hit, by a decaying velocity.
            assert!(reports[10].correction.push_back_m[1] > 0.0);
            assert!(reports[11].correction.push_back_m[1] < reports[10].correction.push_back_m[1]);
            assert!(reports.iter().all(|r| r.penetration_after.max_depth_m <= 0.01 + 1e-9));
        }
    }
}

#[test]
fn a_slow_touch_is_not_a_hit() {
    let zs: Vec<f64> = (0..30).map(lunge(1.0, 0.005, 10)).collect();
    let reports = run(&mut physics(detect()), &punch_frames(&zs, chest_defender()));
    assert!(reports[10].penetration_before.count > 0);
    assert!(reports.iter().all(|r| r.hits.is_empty()));
}

#[test]
fn cooldown_prevents_a_double_count() {
    // Onset at frame 10, hold to 13, back off 3 frames, back in at frame 17-19 (0.09 s later: inside the
    // 0.3 s cooldown), back off again, and a third contact at frame 60 (0.5 s after the first).
    let speed = 5.0;
    let touch = TOUCH_Z + 0.02;
    let step = speed * DT;
    let z = |k: usize| -> f64 {
        match k {
            0..=10 => touch - step * (10 - k) as f64,
            11..=13 => touch,
            14..=16 => touch - step * (k - 13) as f64,
            17..=19 => touch - step * (19 - k) as f64,
            20..=22 => touch - step * (k - 19) as f64,
            23..=49 => touch - 3.0 * step,
            50..=60 => touch - step * (60 - k) as f64,
            _ => touch,
        }
    };
    let zs: Vec<f64> = (0..70).map(z).collect();
    let frames = punch_frames(&zs, chest_defender());
    let hits: Vec<_> = run(&mut physics(detect()), &frames).into_iter().flat_map(|r| r.hits).collect();
    assert_eq!(hits.iter().map(|h| h.frame).collect::<Vec<_>>(), vec![10, 60], "{hits:?}");
    // Without the cooldown the return at frame 19 counts: the cooldown is what prevented it.
    let no_cooldown = PhysicsConfig { cooldown_s: 0.0, ..detect() };
    let hits: Vec<_> = run(&mut physics(no_cooldown), &frames).into_iter().flat_map(|r| r.hits).collect();
    assert_eq!(hits.iter().map(|h| h.frame).collect::<Vec<_>>(), vec![10, 19, 60], "{hits:?}");
}

#[test]
fn a_punch_into_raised_forearms_is_a_block() {
    let skel = test_skeleton();
    let defender = guard_pose(&skel, DVec3::new(BX, 0.0, D), PI);
    let dir = DVec3::new(0.0, 0.3, 1.0).normalize();
    // Lunge at 4 m/s from out of range for `n` frames, then stay.
    let lunge_frames = |n: usize| -> Vec<Pose> {
        (0..30).map(|k| jab_pose(&skel, DVec3::new(0.0, 0.0, D - 1.2 + 0.04 * k.min(n) as f64), 0.0, dir)).collect()
    };
    let frames: Vec<[Pose; 2]> = lunge_frames(8).into_iter().map(|a| [a, defender]).collect();
    let reports = run(&mut physics(detect()), &frames);
    let blocks: Vec<_> = reports.iter().flat_map(|r| r.blocks.clone()).collect();
    let hits: Vec<_> = reports.iter().flat_map(|r| r.hits.clone()).collect();
    assert!(hits.is_empty(), "{hits:?}");
    assert_eq!(blocks.len(), 1, "{blocks:?}");
    let b = blocks[0];
    assert_eq!((b.attacker, b.hand), (0, Hand::Left));
    assert_eq!(b.defender(), 1, "the block is made by the owner of the raised guard");
    assert!(b.blocker.part == BodyPart::Hand || b.blocker.part == BodyPart::Forearm, "{b:?}");
    assert!(b.closing_speed_mps > 1.5 && b.closing_speed_mps <= 4.0 + 1e-3, "{}", b.closing_speed_mps);
    // The same punch, further, without the guard (arms down) lands on the head.
    let open_defender = standing_pose(&skel, DVec3::new(BX, 0.0, D), PI);
    let open: Vec<[Pose; 2]> = lunge_frames(12).into_iter().map(|a| [a, open_defender]).collect();
    let hits: Vec<_> = run(&mut physics(detect()), &open).into_iter().flat_map(|r| r.hits).collect();
    assert_eq!(hits.len(), 1, "{hits:?}");
    assert!(matches!(hits[0].target.region, Region::Head | Region::Neck), "{:?}", hits[0].target);
}

#[test]
fn the_defender_can_hit_too() {
    // Mirror the chest punch: fighter B attacks fighter A with its left hand.
    let skel = test_skeleton();
    let path = lunge(4.0, 0.02, 10);
    let frames: Vec<[Pose; 2]> = (0..20)
        .map(|k| [standing_pose(&skel, DVec3::new(-BX, 0.0, 0.0), 0.0), jab_pose(&skel, DVec3::new(0.0, 0.0, D - path(k)), PI, DVec3::Z)])
        .collect();
    let hits: Vec<_> = run(&mut physics(detect()), &frames).into_iter().flat_map(|r| r.hits).collect();
    assert_eq!(hits.len(), 1, "{hits:?}");
    assert_eq!((hits[0].attacker, hits[0].hand, hits[0].target.region), (1, Hand::Left, Region::Torso));
    assert_eq!(hits[0].defender(), 0, "fighter A took it");
    assert!((hits[0].closing_speed_mps - 4.0).abs() < 0.08, "{}", hits[0].closing_speed_mps);
    assert!((hits[0].normal + DVec3::Z).length() < 1e-4, "normal from the attacker into the defender");
}

/// Overlapping configurations: chest to chest, a glove deep in the chest, bodies deeply interpenetrating.
fn overlapping() -> Vec<[Pose; 2]> {
    let skel = test_skeleton();
    vec![
        [standing_pose(&skel, DVec3::ZERO, 0.0), standing_pose(&skel, DVec3::new(0.0, 0.0, 0.19), PI)],
        [jab_pose(&skel, DVec3::new(0.0, 0.0, TOUCH_Z + 0.08), 0.0, DVec3::Z), chest_defender()],
        [guard_pose(&skel, DVec3::ZERO, 0.0), guard_pose(&skel, DVec3::new(0.05, 0.0, 0.3), PI - 0.3)],
        [jab_pose(&skel, DVec3::ZERO, 0.2, DVec3::new(0.0, 0.2, 1.0)), guard_pose(&skel, DVec3::new(0.1, 0.0, 0.38), PI + 0.4)],
    ]
}

#[test]
fn resolve_removes_penetration_and_keeps_bones() {
    for (k, frame) in overlapping().into_iter().enumerate() {
        let mut p = physics(PhysicsConfig::default());
        let mut poses = frame;
        let r = p.step(&mut poses, DT).unwrap().clone();
        assert!(r.penetration_before.max_depth_m > 0.02, "case {k}: {:?}", r.penetration_before);
        assert!(r.correction.converged, "case {k}: {:?}", r.correction);
        assert!(r.penetration_after.max_depth_m <= 0.01, "case {k}: {:?}", r.penetration_after);
        // Checked independently of the step: a fresh world on the corrected poses.
        let mut check = physics(detect());
        let again = check.step(&mut poses.clone(), DT).unwrap();
        assert!(again.penetration_before.max_depth_m <= 0.01 + 1e-6, "case {k}: {:?}", again.penetration_before);
        for f in 0..2 {
            let (a, b) = (bone_lengths(&frame[f]), bone_lengths(&poses[f]));
            for j in 1..J {
                assert!((a[j] - b[j]).abs() < 1e-9, "case {k}, fighter {f}, bone {j}: {} vs {}", a[j], b[j]);
            }
        }
        assert!(r.max_joint_displacement_m > 0.0 && r.mean_joint_displacement_m <= r.max_joint_displacement_m + 1e-12, "case {k}: {} {} {:?}", r.max_joint_displacement_m, r.mean_joint_displacement_m, r.correction);
        if k == 1 {
            // A glove in the chest is pulled back by IK: the roots stay where they were.
            assert!(r.correction.ik_solves >= 1, "{:?}", r.correction);
            assert!(r.correction.separation_m < 1e-3, "{:?}", r.correction);
            assert!((poses[0].positions[0] - frame[0].positions[0]).length() < 1e-3);
            assert_eq!(poses[1], frame[1], "the defender was not moved");
        }
        if k == 0 {
            // Chest to chest: separated horizontally, half each (equal masses), nothing vertical.
            let da = poses[0].positions[0] - frame[0].positions[0];
            let db = poses[1].positions[0] - frame[1].positions[0];
            assert!(da.y.abs() < 1e-12 && db.y.abs() < 1e-12);
            assert!((da + db).length() < 1e-9, "{da:?} {db:?}");
            assert!(da.z < 0.0 && db.z > 0.0);
        }
    }
}

#[test]
fn separation_is_split_by_mass() {
    let skel = test_skeleton();
    let light = Arc::new(BodyModel::with_params(&skel, &ringside_physics::body::BodyParams { total_mass_kg: 50.0, ..Default::default() }).unwrap());
    let heavy = Arc::new(BodyModel::with_params(&skel, &ringside_physics::body::BodyParams { total_mass_kg: 100.0, ..Default::default() }).unwrap());
    let mut p = Physics::new(light, heavy, PhysicsConfig::default()).unwrap();
    let frame = overlapping()[0];
    let mut poses = frame;
    p.step(&mut poses, DT).unwrap();
    let da = (poses[0].positions[0] - frame[0].positions[0]).length();
    let db = (poses[1].positions[0] - frame[1].positions[0]).length();
    assert!((da / db - 2.0).abs() < 1e-9, "the 50 kg fighter moves twice as far: {da} vs {db}");
}

/// Chest to chest with blue's back against the +z ropes: the separation moves red alone, and blue is not
/// pushed out of the ring; in the centre the same overlap moves both, half each.
#[test]
fn the_ropes_hold_a_pinned_fighter_and_the_other_takes_the_separation() {
    let skel = test_skeleton();
    let pinned = [standing_pose(&skel, DVec3::new(0.0, 0.0, 2.16), 0.0), standing_pose(&skel, DVec3::new(0.0, 0.0, 2.35), PI)];
    let mut poses = pinned;
    let r = physics(PhysicsConfig::default()).step(&mut poses, DT).unwrap().clone();
    assert!(r.penetration_before.max_depth_m > 0.02 && r.penetration_after.max_depth_m <= 0.01, "{r:?}");
    let da = poses[0].positions[0] - pinned[0].positions[0];
    let db = poses[1].positions[0] - pinned[1].positions[0];
    assert!(db.z <= 1e-12, "blue was pushed out through the ropes by {} m", db.z);
    assert!(da.z < -0.05, "red must take the separation: {da:?}");
    // The same overlap in the centre: half each, the same relative move.
    let centre = overlapping()[0];
    let mut free = centre;
    physics(PhysicsConfig::default()).step(&mut free, DT).unwrap();
    let (fa, fb) = (free[0].positions[0] - centre[0].positions[0], free[1].positions[0] - centre[1].positions[0]);
    assert!((fa.z + fb.z).abs() < 1e-9 && fb.z > 0.0, "{fa:?} {fb:?}");
    assert!(((db.z - da.z) - (fb.z - fa.z)).abs() < 0.02, "relative moves {} and {}", db.z - da.z, fb.z - fa.z);
}

#[test]
fn detect_leaves_poses_bit_identical_and_off_skips() {
    for frame in overlapping() {
        let mut poses = frame;
        let r = physics(detect()).step(&mut poses, DT).unwrap().clone();
        assert!(r.penetration_before.count > 0);
        assert_eq!(r.penetration_after, r.penetration_before);
        for f in 0..2 {
            for j in 0..J {
                for c in 0..3 {
                    assert_eq!(poses[f].positions[j][c].to_bits(), frame[f].positions[j][c].to_bits());
                }
                assert_eq!(poses[f].rotations[j], frame[f].rotations[j]);
            }
        }
        let mut poses = frame;
        let r = physics(PhysicsConfig { mode: Mode::Off, ..Default::default() }).step(&mut poses, DT).unwrap().clone();
        assert!(r.contacts.is_empty() && r.penetration_before.count == 0);
        assert_eq!(poses, frame);
    }
}

#[test]
fn same_input_twice_gives_identical_reports() {
    let zs: Vec<f64> = (0..40).map(lunge(6.0, 0.05, 12)).collect();
    let mut frames = punch_frames(&zs, chest_defender());
    frames.extend(overlapping());
    let run = || {
        let mut p = physics(PhysicsConfig::default());
        frames.iter().map(|f| {
            let mut poses = *f;
            let r = p.step(&mut poses, DT).unwrap().clone();
            (r, poses)
        }).collect::<Vec<_>>()
    };
    let once = run();
    assert_eq!(once, run());
    // reset() makes a used Physics repeat the bout too.
    let mut p = physics(PhysicsConfig::default());
    for f in &frames {
        p.step(&mut f.clone(), DT).unwrap();
    }
    p.reset();
    for (f, (r, poses)) in frames.iter().zip(&once) {
        let mut q = *f;
        assert_eq!(p.step(&mut q, DT).unwrap(), r);
        assert_eq!(&q, poses);
    }
}

#[test]
fn nan_pose_is_rejected_naming_fighter_and_joint() {
    let mut p = physics(PhysicsConfig::default());
    let mut poses = overlapping()[0];
    let before = poses;
    poses[1].positions[7].y = f64::NAN;
    let err = p.step(&mut poses, DT).unwrap_err();
    assert_eq!(err, PhysicsError::NonFinitePose { fighter: 1, joint: 7, field: "position" });
    let msg = err.to_string();
    assert!(msg.contains("fighter 1") && msg.contains("joint 7") && msg.contains("LeftForeArm"), "{msg}");
    poses = before;
    poses[0].rotations[12].x_axis.z = f64::INFINITY;
    let msg = p.step(&mut poses, DT).unwrap_err().to_string();
    assert!(msg.contains("fighter 0") && msg.contains("rotation of joint 12") && msg.contains("RightHand"), "{msg}");
    let msg = p.step(&mut before.clone(), f64::NAN).unwrap_err().to_string();
    assert!(msg.contains("dt_s"), "{msg}");
    // Nothing was counted: the first good step is frame 0.
    assert_eq!(p.step(&mut before.clone(), DT).unwrap().frame, 0);
}

#[test]
fn bad_config_is_rejected_naming_the_field() {
    let m = model();
    let cases: Vec<(PhysicsConfig, &str)> = vec![
        (PhysicsConfig { tolerance_m: -0.01, ..Default::default() }, "tolerance_m"),
        (PhysicsConfig { tolerance_m: f64::NAN, ..Default::default() }, "tolerance_m"),
        (PhysicsConfig { hit_speed_threshold_mps: 0.0, ..Default::default() }, "hit_speed_threshold_mps"),
        (PhysicsConfig { cooldown_s: f64::INFINITY, ..Default::default() }, "cooldown_s"),
        (PhysicsConfig { contact_margin_m: 0.5, ..Default::default() }, "contact_margin_m"),
        (PhysicsConfig { ring: ringside_physics::Ring { half_side_m: 0.0 }, ..Default::default() }, "ring.half_side_m"),
        (PhysicsConfig { push_back_tau_s: -1.0, ..Default::default() }, "push_back_tau_s"),
        (PhysicsConfig { push_back_max_speed_mps: f64::NAN, ..Default::default() }, "push_back_max_speed_mps"),
        (PhysicsConfig { push_back_gain: -1.0, ..Default::default() }, "push_back_gain"),
    ];
    for (cfg, field) in cases {
        let err = Physics::new(m.clone(), m.clone(), cfg).err().expect(field).to_string();
        assert!(err.contains(&format!("`{field}`")), "{field}: {err}");
    }
    assert!(PhysicsConfig::default().validate().is_ok());
}

#[test]
fn floor_and_ring_are_reported() {
    let skel = test_skeleton();
    let mut p = physics(detect());
    let sunk = standing_pose(&skel, DVec3::new(2.4, 0.0, 0.0), 0.0).translated(DVec3::new(0.0, -0.05, 0.0));
    let mut poses = [standing_pose(&skel, DVec3::ZERO, 0.0), sunk];
    let r = p.step(&mut poses, DT).unwrap();
    assert_eq!(r.floor.penetration_m[0], 0.0);
    assert!(r.floor.penetration_m[1] > 0.04, "{:?}", r.floor);
    assert_eq!(r.ring.violation, [false, true]);
}

#[test]
fn the_ropes_take_a_body_that_reaches_through_them_back_inside() {
    let skel = test_skeleton();
    let mut p = physics(PhysicsConfig::default());
    // Blue's root 5 cm from the +x rope and 2.35 m out along z: its body reaches through both ropes of
    // the corner; red stands in the centre, untouched.
    let proposed = [standing_pose(&skel, DVec3::ZERO, 0.0), standing_pose(&skel, DVec3::new(2.40, 0.0, 2.35), 0.0)];
    let mut poses = proposed;
    let r = p.step(&mut poses, DT).unwrap().clone();
    assert!(r.ring_proposed.violation[1] && r.ring_proposed.max_excess_m[1] > 0.05, "{:?}", r.ring_proposed);
    assert!(!r.ring.violation[1], "the corrected body must be inside the ropes: {:?}", r.ring);
    assert!(r.ring.max_excess_m[1].abs() < 1e-9, "held at the rope line, not pushed further in: {:?}", r.ring);
    assert_eq!(poses[0], proposed[0]);
    let d = poses[1].positions[0] - proposed[1].positions[0];
    assert!(d.x < -0.05 && d.z < 0.0 && d.y == 0.0, "moved back inside horizontally: {d}");
    // Every joint moved by the same translation: the body stays rigid.
    for j in 0..poses[1].positions.len() {
        assert!((poses[1].positions[j] - proposed[1].positions[j] - d).length() < 1e-12);
    }
    assert!((r.correction.rope_m[1] - d.length()).abs() < 1e-12 && r.correction.rope_m[0] == 0.0);
    // In `detect` nothing is moved and both reports are of the proposed poses.
    let mut q = physics(detect());
    let mut untouched = proposed;
    let r = q.step(&mut untouched, DT).unwrap();
    assert_eq!(untouched, proposed);
    assert!(r.ring.violation[1] && r.ring_proposed == r.ring);
}

fn capture_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(ringside_physics::bench::CAPTURE)
}

#[test]
fn real_capture_against_its_mirrored_copy() {
    let bout = capture_bout(&capture_path(), 30.0, 1.0, 0.9).unwrap();
    assert!(bout.frames.len() > 900, "{}", bout.frames.len());
    let tol = PhysicsConfig::default().tolerance_m;
    let mut p = Physics::new(bout.models[0].clone(), bout.models[1].clone(), PhysicsConfig::default()).unwrap();
    let (mut mean_disp, mut over, mut hits, mut blocks, mut deepest) = (0.0, 0, 0, 0, 0.0f64);
    for (k, frame) in bout.frames.iter().enumerate() {
        let mut poses = *frame;
        let r = p.step(&mut poses, 1.0 / bout.fps).unwrap();
        assert!(r.penetration_after.max_depth_m <= tol, "frame {k}: {:?} {:?}", r.penetration_after, r.correction);
        mean_disp += r.mean_joint_displacement_m;
        over += (r.penetration_before.max_depth_m > tol) as usize;
        hits += r.hits.len();
        blocks += r.blocks.len();
        deepest = deepest.max(r.penetration_before.max_depth_m);
        if k % 50 == 0 {
            for f in 0..2 {
                let (a, b) = (bone_lengths(&frame[f]), bone_lengths(&poses[f]));
                assert!((1..J).all(|j| (a[j] - b[j]).abs() < 1e-9), "frame {k}: bone lengths changed");
            }
        }
    }
    mean_disp /= bout.frames.len() as f64;
    println!(
        "capture vs mirrored copy (1.0 s shift, 0.9 m): {} frames, {over} over tolerance before correction \
         (deepest {:.1} cm), {hits} hits, {blocks} blocks; mean joint displacement introduced {:.2} cm",
        bout.frames.len(),
        deepest * 100.0,
        mean_disp * 100.0
    );
    assert!(over > 0, "the bout must exercise the correction");
    assert!(mean_disp <= 0.03, "mean joint displacement {:.2} cm above the 3 cm target", mean_disp * 100.0);
}

#[test]
fn benchmark_reports_what_it_measured() {
    let bout = capture_bout(&capture_path(), 30.0, 1.0, 0.9).unwrap();
    let short = ringside_physics::bench::Bout { frames: bout.frames[..200].to_vec(), ..bout };
    let r = bench(&short, &PhysicsConfig::default(), 1).unwrap();
    println!("{r:?}");
    assert_eq!(r.frames, 200);
    assert!(r.detect_us_per_frame > 0.0 && r.resolve_us_per_frame > 0.0);
    assert!(r.max_depth_after_m <= 0.01);
    assert!(r.queries_per_frame >= 1.0);
}

#[test]
fn kinematic_bodies_standalone_colliders_and_the_exact_query_agree() {
    use ringside_physics::contacts::exact_contacts;
    use ringside_physics::ContactWorld;
    let bout = capture_bout(&capture_path(), 30.0, 1.0, 0.9).unwrap();
    let [ma, mb] = bout.models.clone();
    let mut standalone = ContactWorld::new(ma.clone(), mb.clone(), 0.005);
    let mut kinematic = ContactWorld::with_kinematic_bodies(ma.clone(), mb.clone(), 0.005);
    assert!(kinematic.has_kinematic_bodies() && !standalone.has_kinematic_bodies());
    let mut exact = Vec::new();
    let (mut pairs, mut worst) = (0, 0.0f64);
    for frame in bout.frames.iter().step_by(3) {
        let s = standalone.contacts(&frame[0], &frame[1]).to_vec();
        let k = kinematic.contacts(&frame[0], &frame[1]).to_vec();
        assert_eq!(s.len(), k.len());
        for (x, y) in s.iter().zip(&k) {
            assert_eq!((x.capsule_a, x.capsule_b), (y.capsule_a, y.capsule_b));
            assert!((x.depth_m - y.depth_m).abs() < 1e-6, "{x:?} {y:?}");
        }
        let segs = [ma.placed(&frame[0]), mb.placed(&frame[1])];
        exact_contacts([&ma, &mb], &segs, 0.005, &mut exact);
        // Same pairs away from the margin's edge, same depths to f32 rounding.
        for c in s.iter().filter(|c| c.depth_m > -0.004) {
            let e = exact.iter().find(|e| (e.capsule_a, e.capsule_b) == (c.capsule_a, c.capsule_b)).expect("pair in the exact query");
            worst = worst.max((e.depth_m - c.depth_m).abs());
            pairs += 1;
        }
        for e in exact.iter().filter(|e| e.depth_m > -0.004) {
            assert!(s.iter().any(|c| (c.capsule_a, c.capsule_b) == (e.capsule_a, e.capsule_b)), "{e:?} missing from Rapier");
        }
    }
    assert!(pairs > 100, "{pairs}");
    assert!(worst < 1e-5, "depths differ by {worst}");
}

#[test]
fn the_exact_test_in_front_of_rapier_changes_no_contact() {
    use ringside_physics::ContactWorld;
    let bout = capture_bout(&capture_path(), 30.0, 1.0, 0.9).unwrap();
    let [ma, mb] = bout.models.clone();
    let mut culled = ContactWorld::new(ma.clone(), mb.clone(), 0.005);
    let mut every = ContactWorld::new(ma, mb, 0.005);
    every.set_skip_when_apart(false);
    let (mut touching, mut apart) = (0, 0);
    for (k, frame) in bout.frames.iter().enumerate() {
        // Every few frames fighter B steps 3 m away and back, so queries that skip Rapier are followed by
        // queries whose colliders Rapier last saw several frames ago.
        let b = if k % 7 < 2 { frame[1].translated(DVec3::new(3.0, 0.0, 0.0)) } else { frame[1] };
        let c = culled.contacts(&frame[0], &b).to_vec();
        let e = every.contacts(&frame[0], &b);
        assert_eq!(c, e, "frame {k}");
        if c.is_empty() { apart += 1 } else { touching += 1 }
    }
    assert!(touching > 100 && apart > 100, "{touching} frames with contacts, {apart} without");
    assert_eq!(every.rapier_steps(), every.queries());
    assert!(culled.rapier_steps() < culled.queries() && culled.rapier_steps() >= touching as u64);
    println!("exact test in front of Rapier: {} of {} queries ran Rapier's step", culled.rapier_steps(), culled.queries());
}
