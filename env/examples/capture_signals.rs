//! Dumps per-frame signals of the capture (100 fps) to CSV for reviewing the label cut points:
//! `cargo run --release -p ringside-env --example capture_signals > /tmp/signals.csv`
use glam::DVec3;
use ringside_motion::formats::bvh::{Bvh, UpAxis};
use std::path::Path;

fn main() {
    let bvh = Bvh::read(Path::new("assets/mocap/Boxing_Toes.bvh")).unwrap();
    let n = bvh.frames.len();
    let g: Vec<Vec<(DVec3, glam::DMat3)>> = (0..n).map(|t| bvh.global_transforms(t, 0.01, UpAxis::Y)).collect();
    let names: Vec<&str> = bvh.joints.iter().map(|j| j.name.as_str()).collect();
    eprintln!("{names:?}");
    println!("frame,hips_x,hips_y,hips_z,head_y,yaw,lh_fwd,rh_fwd,lh_up,rh_up,lh_speed,rh_speed,ltoe_y,rtoe_y,ltoe_speed,rtoe_speed,root_speed");
    for t in 0..n {
        let p = |j: usize| g[t][j].0;
        let pp = |j: usize| g[t.saturating_sub(1)][j].0;
        let across = (p(13) - p(17)) + (p(5) - p(9));
        let xd = DVec3::new(across.x, 0.0, across.z).normalize();
        let fwd = xd.cross(DVec3::Y);
        let yaw = fwd.x.atan2(fwd.z);
        let hips = p(0);
        let rel = |j: usize| p(j) - DVec3::new(hips.x, 0.0, hips.z);
        let sp = |j: usize| (p(j) - pp(j)).length() * 100.0;
        let rs = (DVec3::new(hips.x, 0.0, hips.z) - DVec3::new(pp(0).x, 0.0, pp(0).z)).length() * 100.0;
        println!(
            "{t},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
            hips.x, hips.y, hips.z, p(4).y, yaw,
            rel(8).dot(fwd), rel(12).dot(fwd), p(8).y, p(12).y, sp(8), sp(12), p(16).y, p(20).y, sp(16), sp(20), rs
        );
    }
}
