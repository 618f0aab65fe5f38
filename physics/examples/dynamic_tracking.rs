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
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    let bout = capture_bout(&path, 30.0, 0.0, 2.2).expect("capture");
    let n = ((seconds * 30.0) as usize).min(bout.frames.len() * 4);
    let frames: Vec<_> = (0..n).map(|k| bout.frames[k % bout.frames.len()]).collect();
    let mut world = DynamicWorld::new(bout.models.clone(), params, &Ring { half_side_m: 20.0 }, &frames[0]).expect("world");
    let mut out = frames[0];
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
