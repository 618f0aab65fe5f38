//! A small software renderer: the two fighters' capsules seen from the side of the ring (orthographic,
//! z-buffered, shaded by depth), for `render_mode="rgb_array"`. No GPU, no display.

use glam::DVec3;
use ringside_physics::body::{BodyModel, Segment};
use ringside_motion::Pose;

/// An RGB image, row-major (height, width, 3).
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// RGB bytes, `height × width × 3`.
    pub pixels: Vec<u8>,
}

const COLOURS: [[f64; 3]; 2] = [[200.0, 50.0, 50.0], [50.0, 80.0, 210.0]];
const FLOOR: [u8; 3] = [205, 200, 185];
const SKY: [u8; 3] = [240, 240, 236];

/// Renders both fighters looking along −x (the camera on +x), 3.2 m of the scene across the image width
/// centred between the fighters, floor at the bottom fifth.
pub fn render(models: [&BodyModel; 2], poses: [&Pose; 2], width: usize, height: usize) -> Image {
    let mut pixels = vec![0u8; width * height * 3];
    let horizon = height * 4 / 5;
    for y in 0..height {
        let c = if y >= horizon { FLOOR } else { SKY };
        for x in 0..width {
            pixels[(y * width + x) * 3..(y * width + x) * 3 + 3].copy_from_slice(&c);
        }
    }
    let centre = (poses[0].positions[0] + poses[1].positions[0]) * 0.5;
    let scale = width as f64 / 3.2; // pixels per metre
    // Screen: u = z (right), v = y (up); depth = x (towards the camera is +x).
    let to_screen = |p: DVec3| ((p.z - centre.z) * scale + width as f64 / 2.0, horizon as f64 - p.y * scale, p.x);
    let mut depth = vec![f64::NEG_INFINITY; width * height];
    for f in 0..2 {
        let segs: Vec<Segment> = (0..models[f].capsules.len()).map(|c| models[f].segment(c, poses[f])).collect();
        for (c, s) in segs.iter().enumerate() {
            let r = models[f].radius(c) * scale;
            let (ax, ay, az) = to_screen(s.a);
            let (bx, by, bz) = to_screen(s.b);
            let x0 = (ax.min(bx) - r).floor().max(0.0) as usize;
            let x1 = ((ax.max(bx) + r).ceil().max(0.0) as usize).min(width);
            let y0 = (ay.min(by) - r).floor().max(0.0) as usize;
            let y1 = ((ay.max(by) + r).ceil().max(0.0) as usize).min(height);
            let (dx, dy) = (bx - ax, by - ay);
            let l2 = (dx * dx + dy * dy).max(1e-12);
            for y in y0..y1 {
                for x in x0..x1 {
                    let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                    let t = (((px - ax) * dx + (py - ay) * dy) / l2).clamp(0.0, 1.0);
                    let (qx, qy) = (ax + t * dx, ay + t * dy);
                    let d2 = (px - qx).powi(2) + (py - qy).powi(2);
                    if d2 > r * r {
                        continue;
                    }
                    // Depth of the capsule surface under the pixel, towards the camera.
                    let z = az + t * (bz - az) + (r * r - d2).sqrt() / scale;
                    let k = y * width + x;
                    if z > depth[k] {
                        depth[k] = z;
                        let shade = 0.55 + 0.45 * ((r * r - d2).sqrt() / r);
                        for ch in 0..3 {
                            pixels[k * 3 + ch] = (COLOURS[f][ch] * shade).min(255.0) as u8;
                        }
                    }
                }
            }
        }
    }
    Image { width, height, pixels }
}
