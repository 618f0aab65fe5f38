//! Procedural two-fighter bouts for tests and benchmarks (no data files needed).

use glam::{DMat3, DVec3};
use ringside_motion::formats::bout::Bout;
use ringside_motion::kinematics::forward_kinematics;
use ringside_motion::skeleton::{Skeleton, J};
use ringside_motion::{Clip, Pose};

/// A plausible 21-joint skeleton (metres).
pub fn skeleton() -> Skeleton {
    let mut o = [DVec3::ZERO; J];
    let set = |o: &mut [DVec3; J], j: usize, v: [f64; 3]| o[j] = DVec3::from_array(v);
    set(&mut o, 1, [0.0, 0.1, 0.0]);
    set(&mut o, 2, [0.0, 0.2, 0.0]);
    set(&mut o, 3, [0.0, 0.2, 0.0]);
    set(&mut o, 4, [0.0, 0.12, 0.0]);
    set(&mut o, 5, [0.05, 0.15, 0.0]);
    set(&mut o, 6, [0.13, 0.0, 0.0]);
    set(&mut o, 7, [0.28, 0.0, 0.0]);
    set(&mut o, 8, [0.25, 0.0, 0.0]);
    set(&mut o, 9, [-0.05, 0.15, 0.0]);
    set(&mut o, 10, [-0.13, 0.0, 0.0]);
    set(&mut o, 11, [-0.28, 0.0, 0.0]);
    set(&mut o, 12, [-0.25, 0.0, 0.0]);
    set(&mut o, 13, [0.1, -0.05, 0.0]);
    set(&mut o, 14, [0.0, -0.42, 0.0]);
    set(&mut o, 15, [0.0, -0.4, 0.0]);
    set(&mut o, 16, [0.0, -0.05, 0.12]);
    set(&mut o, 17, [-0.1, -0.05, 0.0]);
    set(&mut o, 18, [0.0, -0.42, 0.0]);
    set(&mut o, 19, [0.0, -0.4, 0.0]);
    set(&mut o, 20, [0.0, -0.05, 0.12]);
    Skeleton { offsets: o }
}

/// One fighter's pose at time `t` (s): bobbing, circling the origin at `radius`, facing it, punching.
pub fn fighter_pose(skel: &Skeleton, t: f64, phase: f64, radius: f64) -> Pose {
    let ang = 0.4 * t + phase;
    let pos = DVec3::new(radius * ang.sin(), 0.95 + 0.03 * (5.0 * t).sin(), radius * ang.cos());
    // Face the origin: forward (+Z local) = −pos direction.
    let yaw = (-pos.x).atan2(-pos.z);
    let mut local = [DMat3::IDENTITY; J];
    local[0] = DMat3::from_rotation_y(yaw);
    for (j, l) in local.iter_mut().enumerate().skip(1) {
        let w = 1.0 + 0.3 * j as f64;
        *l = DMat3::from_rotation_x(0.15 * (w * t + phase).sin()) * DMat3::from_rotation_z(0.1 * (0.7 * w * t).cos());
    }
    let punch = (3.0 * t + phase).sin().max(0.0);
    local[7] = DMat3::from_rotation_y(-1.2 * (1.0 - punch));
    local[11] = DMat3::from_rotation_y(1.2 * punch);
    forward_kinematics(skel, pos, &local)
}

/// A two-fighter bout of `frames` frames at `fps`.
pub fn synthetic_bout(frames: usize, fps: f64) -> Bout {
    let skel = skeleton();
    let clip = |phase: f64| {
        Clip::new(fps, (0..frames).map(|i| fighter_pose(&skel, i as f64 / fps, phase, 0.8)).collect())
    };
    let mut b = Bout::single(clip(0.0));
    b.fighters.push(clip(std::f64::consts::PI));
    b.fighter_names.push("blue".into());
    b
}
