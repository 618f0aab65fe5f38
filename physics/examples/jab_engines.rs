//! One jab at a standing defender's head, frame by frame in both engines (feature `mujoco`): the glove's
//! speed, the defender's head acceleration and every cross-fighter contact (attacker's capsule − defender's
//! capsule: impulse over the frame, peak force). `cargo run --release -p ringside-physics --features mujoco
//! --example jab_engines [DISTANCE_M]` (default 0.61).

#[cfg(feature = "mujoco")]
fn main() {
    use std::sync::Arc;

    use ringside_physics::dynamic::mujoco_world::MujocoDynamicWorld;
    use ringside_physics::dynamic::{DynamicFrame, DynamicParams, DynamicWorld, SimulatedBodies};
    use ringside_physics::synthetic::{jab_bout, test_skeleton, JAB_FRAMES};
    use ringside_physics::{BodyModel, Ring};

    let distance: f64 = match std::env::args().nth(1).map(|s| s.parse::<f64>()) {
        None => 0.61,
        Some(Ok(d)) if d.is_finite() && d > 0.2 && d < 3.0 => d,
        Some(_) => {
            eprintln!("jab_engines: DISTANCE_M must be a number of metres in (0.2, 3)");
            std::process::exit(1);
        }
    };
    let skel = test_skeleton();
    let body = Arc::new(BodyModel::new(&skel));
    let frames = jab_bout(&skel, distance, 1);
    // The target reaches into the head: the bodies, not the correction, stop the glove.
    let params = DynamicParams { resolve_targets: false, ..Default::default() };
    let ring = Ring::default();
    let engines: [(&str, Box<dyn SimulatedBodies>); 2] = [
        ("Rapier", Box::new(DynamicWorld::new([body.clone(), body.clone()], params, &ring, &frames[0]).expect("Rapier bodies"))),
        ("MuJoCo", Box::new(MujocoDynamicWorld::new([body.clone(), body.clone()], params, &ring, &frames[0]).expect("MuJoCo bodies"))),
    ];
    let contacts = |f: &DynamicFrame| f.pairs.iter().map(|p| format!("{}-{} {:.2} N s / {:.0} N", p.capsule_a, p.capsule_b, p.impulse_ns, p.peak_force_n)).collect::<Vec<_>>().join(", ");
    for (name, mut world) in engines {
        println!("{name}, jab at {distance:.2} m:");
        let mut out = frames[0];
        for (k, t) in frames.iter().enumerate() {
            let f = world.step(t, 1.0 / 30.0, &mut out).expect("a finite simulation").clone();
            if (JAB_FRAMES - 2..JAB_FRAMES + 12).contains(&k) {
                let glove = world.glove_speeds_mps()[0][0];
                println!("  frame {k:>2}  glove {glove:4.2} m/s  head {:4.0} g  [{}]", f.head_peak_accel_g[1], contacts(&f));
            }
        }
    }
}

#[cfg(not(feature = "mujoco"))]
fn main() {
    eprintln!("jab_engines needs the `mujoco` feature: cargo run --release -p ringside-physics --features mujoco --example jab_engines");
    std::process::exit(1);
}
