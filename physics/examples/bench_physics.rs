//! Per-frame cost of the physics step on the bundled capture against its mirrored, time-shifted copy:
//! `cargo run -p ringside-physics --release --example bench_physics [-- REPEATS]`.

use std::path::Path;

use ringside_physics::bench::{bench, capture_bout, CAPTURE};
use ringside_physics::PhysicsConfig;

fn main() {
    let repeats: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(CAPTURE);
    let bout = capture_bout(&path, 30.0, 1.0, 0.9).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    match bench(&bout, &PhysicsConfig::default(), repeats) {
        Ok(r) => {
            println!("frames {} x {} repeats (30 fps, 1.0 s shift, 0.9 m apart)", r.frames, r.repeats);
            println!("detect  {:8.2} us/frame", r.detect_us_per_frame);
            println!("resolve {:8.2} us/frame (detection included)", r.resolve_us_per_frame);
            println!(
                "contacts/frame {:.2}, queries/frame {:.2}, frames over tolerance {}, deepest before {:.1} cm, after {:.2} cm, unconverged {}",
                r.contacts_per_frame,
                r.queries_per_frame,
                r.frames_over_tolerance,
                r.max_depth_before_m * 100.0,
                r.max_depth_after_m * 100.0,
                r.unconverged_frames
            );
            println!(
                "mean joint displacement {:.2} cm, max {:.1} cm, hits {}, blocks {}",
                r.mean_joint_displacement_m * 100.0,
                r.max_joint_displacement_m * 100.0,
                r.hits,
                r.blocks
            );
        }
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1)
        }
    }
}
