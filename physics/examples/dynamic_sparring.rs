//! The bundled capture against its mirrored copy, 0.9 m apart, in mode `dynamic`: hits, impacts, falls,
//! penetration, and the cost per frame beside `resolve`'s.
//!
//! `cargo run -p ringside-physics --release --example dynamic_sparring -- [SHIFT_S] [DISTANCE_M]`

use std::time::Instant;

use ringside_physics::bench::{capture_bout, CAPTURE};
use ringside_physics::correction::Mode;
use ringside_physics::{Physics, PhysicsConfig};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let shift: f64 = args.get(1).map(|s| s.parse().expect("SHIFT_S")).unwrap_or(1.0);
    let distance: f64 = args.get(2).map(|s| s.parse().expect("DISTANCE_M")).unwrap_or(0.9);
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    let bout = capture_bout(&path, 30.0, shift, distance).expect("capture");
    for mode in [Mode::Resolve, Mode::Dynamic] {
        let mut p = Physics::new(bout.models[0].clone(), bout.models[1].clone(), PhysicsConfig { mode, ..Default::default() }).unwrap();
        let (mut hits, mut deepest, mut falls, mut impacts) = (0, 0.0f64, [0usize; 2], Vec::new());
        let t0 = Instant::now();
        for frame in &bout.frames {
            let mut poses = *frame;
            let r = p.step(&mut poses, 1.0 / bout.fps).unwrap();
            hits += r.hits.len();
            deepest = deepest.max(r.penetration_after.max_depth_m);
            if let Some(d) = &r.dynamic {
                for f in 0..2 {
                    falls[f] += d.fallen[f] as usize;
                }
            }
            impacts.extend_from_slice(&r.impacts);
        }
        impacts.extend(p.flush_impacts());
        let us = t0.elapsed().as_secs_f64() / bout.frames.len() as f64 * 1e6;
        println!("{}: {} frames, {hits} hits, deepest after {:.1} mm, fallen frames {:?}, {us:.0} us per frame", mode.name(), bout.frames.len(), deepest * 1e3, falls);
        for i in &impacts {
            println!(
                "  frame {} attacker {} {:?} -> {:?}: peak {:.0} N, impulse {:.2} N s, glove {:.1} m/s, m_eff {:.2} kg, head {:.1} g / {:.0} rad/s2",
                i.frame, i.attacker, i.hand, i.target, i.peak_force_n, i.impulse_ns, i.glove_speed_mps, i.effective_mass_kg, i.head_accel_g, i.head_rot_accel_radps2
            );
        }
    }
}
