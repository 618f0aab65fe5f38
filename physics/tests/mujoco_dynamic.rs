//! The dynamic mode's bodies in MuJoCo (feature `mujoco`): the same capture tracked by both engines on the
//! same bodies and targets, determinism, and bad input.
#![cfg(feature = "mujoco")]

use std::sync::Arc;

use ringside_motion::Pose;
use ringside_physics::bench::{capture_bout, looped_capture_bout, Bout, CAPTURE};
use ringside_physics::body::{BodyModel, BodyParams};
use ringside_physics::dynamic::engines::engine_agreement;
use ringside_physics::dynamic::mujoco_world::MujocoDynamicWorld;
use ringside_physics::dynamic::{DynamicParams, DynamicWorld, SimulatedBodies};
use ringside_physics::{PhysicsConfig, Ring};

const FPS: f64 = 30.0;

fn capture_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE)
}

/// The capture, and its mirrored copy 2.2 m away: each fighter tracks alone.
fn apart() -> Bout {
    capture_bout(&capture_path(), FPS, 0.0, 2.2).unwrap()
}

/// Mean tracking error of both fighters over `frames`, metres, every simulated joint checked finite.
fn track(world: &mut dyn SimulatedBodies, frames: &[[Pose; 2]]) -> (f64, Vec<[Pose; 2]>) {
    let mut out = frames[0];
    let mut mean = 0.0;
    let mut poses = Vec::new();
    for (k, t) in frames.iter().enumerate() {
        let f = world.step(t, 1.0 / FPS, &mut out).unwrap();
        assert!(!f.fallen[0] && !f.fallen[1], "frame {k}: a fighter fell");
        mean += (f.tracking_error_m[0] + f.tracking_error_m[1]) / 2.0 / frames.len() as f64;
        assert!(out.iter().all(|p| p.positions.iter().all(|v| v.is_finite())), "frame {k}: a joint is not finite");
        poses.push(out);
    }
    (mean, poses)
}

#[test]
fn both_engines_track_the_capture_on_the_same_body_and_stay_close() {
    let bout = apart();
    let frames = &bout.frames[..300];
    let params = DynamicParams::default();
    let ring = Ring { half_side_m: 50.0 };
    let mut rapier = DynamicWorld::new(bout.models.clone(), params, &ring, &frames[0]).unwrap();
    let mut mujoco = MujocoDynamicWorld::new(bout.models.clone(), params, &ring, &frames[0]).unwrap();
    assert_eq!(rapier.mass_kg(), mujoco.mass_kg());
    let (err_r, poses_r) = track(&mut rapier, frames);
    let (err_m, poses_m) = track(&mut mujoco, frames);
    let mut diff = 0.0;
    for (a, b) in poses_r.iter().zip(&poses_m) {
        for f in 0..2 {
            for j in 0..ringside_motion::J {
                diff += (a[f].positions[j] - b[f].positions[j]).length() / (2 * ringside_motion::J * frames.len()) as f64;
            }
        }
    }
    println!("10 s alone: tracking Rapier {:.1} mm, MuJoCo {:.1} mm; engines apart by {:.1} mm", err_r * 1e3, err_m * 1e3, diff * 1e3);
    assert!(err_m <= 0.030, "MuJoCo tracks to {:.1} mm", err_m * 1e3);
    // Two engines on the same body and targets: apart by about what each errs by, not by a body's size
    // (a mass, a joint frame or a target read wrong would be tens of centimetres).
    assert!(diff <= 0.040, "the engines' poses are {:.1} mm apart", diff * 1e3);
    // The bodies start where their targets are, in both engines.
    assert!((poses_r[0][0].positions[0] - poses_m[0][0].positions[0]).length() < 0.01);
}

#[test]
fn the_same_targets_give_the_same_bytes_and_a_bout_agrees_in_both_engines() {
    let bout = looped_capture_bout(&capture_path(), FPS, 1.0, 0.6, 120).unwrap();
    let a = engine_agreement(bout.models.clone(), &bout.frames, FPS, PhysicsConfig::default()).unwrap();
    let b = engine_agreement(bout.models.clone(), &bout.frames, FPS, PhysicsConfig::default()).unwrap();
    assert_eq!(format!("{a:?}"), format!("{b:?}"), "a rerun differs");
    assert_eq!(a.frames, 120);
    let [tr, tm] = a.tracking_error_m();
    println!("{a:?}");
    assert!(tr.is_finite() && tm.is_finite() && tr > 0.0 && tm > 0.0);
    assert!(a.mean_difference_m() < 0.2, "the engines part by {:.0} mm on average", a.mean_difference_m() * 1e3);
    for h in a.impulses.iter().chain(&a.same_hits) {
        assert!(h.rapier_ns.is_finite() && h.mujoco_ns.is_finite() && h.rapier_ns >= 0.0 && h.mujoco_ns >= 0.0, "{h:?}");
    }
}

#[test]
fn a_body_of_no_mass_is_refused_by_name() {
    let bout = apart();
    let bad = Arc::new(BodyModel::with_params(&bout.models[0].skeleton, &BodyParams::default()).unwrap());
    let mut zero = (*bad).clone();
    zero.total_mass_kg = 0.0;
    let err = match MujocoDynamicWorld::new([Arc::new(zero), bad], DynamicParams::default(), &Ring::default(), &bout.frames[0]) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a body of 0 kg was accepted"),
    };
    assert!(err.contains("total_mass_kg"), "{err}");
    let nan = DynamicParams { rate_hz: f64::NAN, ..DynamicParams::default() };
    let err = match MujocoDynamicWorld::new(bout.models.clone(), nan, &Ring::default(), &bout.frames[0]) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a NaN rate was accepted"),
    };
    assert!(err.contains("rate_hz"), "{err}");
}
