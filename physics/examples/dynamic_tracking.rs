//! The bundled capture replayed on a simulated body (its mirrored copy far away), `dynamic` mode:
//! tracking error, the assist it needed, falls and the cost per frame.
//!
//! `cargo run -p ringside-physics --release --example dynamic_tracking -- [SECONDS] [ASSIST] [RATE_HZ]`

use std::time::Instant;

use ringside_physics::bench::{capture_bout, CAPTURE};
use ringside_physics::dynamic::{DynamicParams, DynamicWorld};
use ringside_physics::Ring;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seconds: f64 = args.get(1).map(|s| s.parse().expect("SECONDS")).unwrap_or(60.0);
    let mut params = DynamicParams::default();
    if let Some(a) = args.get(2) {
        params.assist = a.parse().expect("ASSIST");
    }
    if let Some(r) = args.get(3) {
        params.rate_hz = r.parse().expect("RATE_HZ");
    }
    if let Ok(v) = std::env::var("TMAX") { let v: f64 = v.parse().unwrap(); for g in params.gains.iter_mut() { g.max_torque_nm *= v; } }
    if let Ok(v) = std::env::var("FRIC") { params.floor_friction = v.parse().unwrap(); }
    if let Ok(v) = std::env::var("KDS") { let v: f64 = v.parse().unwrap(); for g in params.gains.iter_mut() { g.kd_nms_per_rad *= v; } }
    if let Ok(v) = std::env::var("KPS") { let v: f64 = v.parse().unwrap(); for g in params.gains.iter_mut() { g.kp_nm_per_rad *= v; } }
    if let Ok(v) = std::env::var("GRP") { let mut it = v.split(','); let gi: usize = it.next().unwrap().parse().unwrap(); let k: f64 = it.next().unwrap().parse().unwrap(); params.gains[gi].kp_nm_per_rad *= k; params.gains[gi].kd_nms_per_rad *= k; if let Some(t) = it.next() { params.gains[gi].max_torque_nm *= t.parse::<f64>().unwrap(); } }
    if let Ok(v) = std::env::var("OMEGA") { let mut it = v.split(','); let w: f64 = it.next().unwrap().parse().unwrap(); let z: f64 = it.next().map(|x| x.parse().unwrap()).unwrap_or(1.0); for g in params.gains.iter_mut() { g.kp_nm_per_rad = w * w; g.kd_nms_per_rad = 2.0 * z * w; } }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    let bout = capture_bout(&path, 30.0, 0.0, 2.2).expect("capture");
    let n = ((seconds * 30.0) as usize).min(bout.frames.len() * 4);
    let lift: f64 = std::env::var("LIFT").ok().map(|v| v.parse().unwrap()).unwrap_or(0.0);
    let frames: Vec<_> = (0..n).map(|k| bout.frames[if std::env::var("STATIC").is_ok() { 0 } else { k % bout.frames.len() }]).map(|f| [f[0].translated(glam::DVec3::new(0.0, lift, 0.0)), f[1]]).collect();
    let mut world = DynamicWorld::new(bout.models.clone(), params, &Ring { half_side_m: 20.0 }, &frames[0]).expect("world");
    let mut out = frames[0];
    eprintln!("COM at start {:.3?}; ankles {:.3?} {:.3?} toes {:.3?} {:.3?}", world.centre_of_mass(0), frames[0][0].positions[15], frames[0][0].positions[19], frames[0][0].positions[16], frames[0][0].positions[20]);
    let (mut err, mut worst, mut assist, mut first_fall) = (0.0, 0.0f64, 0.0, None);
    let t0 = Instant::now();
    let mut per_joint = [0.0f64; 21];
    let mut root_off = glam::DVec3::ZERO;
    for (k, target) in frames.iter().enumerate() {
        let r = world.step(target, 1.0 / 30.0, &mut out).expect("step");
        for j in 0..21 { per_joint[j] += r.joint_error_m[0][j] / n as f64; }
        if k % 30 == 0 && std::env::var("TRACE").is_ok() { eprintln!("t {:.0}s target head {:.2} sim head {:.2} err {:.0} mm", k as f64/30.0, target[0].positions[4].y, out[0].positions[4].y, r.tracking_error_m[0]*1e3); }
        root_off += (out[0].positions[0] - target[0].positions[0]) / n as f64;
        err += r.tracking_error_m[0];
        worst = worst.max(r.tracking_error_m[0]);
        assist += r.assist_fraction_bw[0];
        if r.fallen[0] && first_fall.is_none() {
            first_fall = Some(k as f64 / 30.0);
        }
    }
    let dt = t0.elapsed().as_secs_f64();
    if std::env::var("STATIC").is_ok() { let rig = ringside_motion::rigid::project_onto_skeleton(&bout.models[0].skeleton, &frames[0][0]); eprintln!("rigid fit vs target toe: {:.4?} {:.4?}", rig.positions[16], frames[0][0].positions[16]); for j in [0usize,13,14,15,16] { let rs = glam::DQuat::from_mat3(&out[0].rotations[j]); let rt = glam::DQuat::from_mat3(&rig.rotations[j]); eprintln!("joint {j}: target {:.3?} sim {:.3?} rot err {:.3?}", rig.positions[j], out[0].positions[j], (rs * rt.inverse()).to_scaled_axis()); } }
    { eprintln!("mean joint errors mm: {:?}", per_joint.iter().map(|v| (v*1e3).round()).collect::<Vec<_>>()); eprintln!("mean root offset {:?}", root_off); }
    println!(
        "{n} frames at {} Hz, assist {}: mean joint error {:.1} mm, worst frame {:.1} mm, mean assist {:.3} BW, first fall {:?} s; {:.0} us per frame (both fighters)",
        params.rate_hz,
        params.assist,
        err / n as f64 * 1000.0,
        worst * 1000.0,
        assist / n as f64,
        first_fall,
        dt / n as f64 * 1e6
    );
}
