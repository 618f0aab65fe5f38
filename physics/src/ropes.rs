//! The ropes in the correction. They are the ring's edge: a body that reaches through them is moved back in
//! (the whole fighter, horizontally, by its farthest reach beyond the rope line, as the floor holds the feet
//! up), and a fighter whose body reaches the ropes is held by them: the correction's other moves (the
//! fighters' separation out of penetration, a hit's push-back) do not carry it further out on that side, and
//! when the two fighters are pushed apart the other one takes the whole separating move, as against a wall.
//! So a fighter that walks or leans into the ropes stays inside; whether its own motion through them ends
//! the bout is the env's rule, which reads the proposed poses ([`crate::FrameReport::ring_proposed`]).

use glam::DVec3;
use ringside_motion::Pose;
use crate::body::{BodyModel, Segment, N_CAPSULES};
use crate::contacts::Ring;

/// A capsule surface this close to the rope plane (m), or beyond it, leans on the rope.
pub const ROPE_CONTACT_M: f64 = 0.02;

/// Which ropes each fighter leans on: per fighter and horizontal axis (x, z), +1 for the rope on the
/// positive side, −1 for the negative side, 0 for none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RopeHold {
    sides: [[i8; 2]; 2],
}

const AXES: [usize; 2] = [0, 2];

impl RopeHold {
    /// The ropes the fighters lean on, from their placed capsules `segs`.
    pub fn of(ring: &Ring, models: [&BodyModel; 2], segs: &[[Segment; N_CAPSULES]; 2]) -> RopeHold {
        let mut hold = RopeHold::default();
        let reach = ring.half_side_m - ROPE_CONTACT_M;
        for f in 0..2 {
            for (k, &axis) in AXES.iter().enumerate() {
                let (lo, hi) = extent(models[f], &segs[f], axis);
                hold.sides[f][k] = if hi >= reach { 1 } else if lo <= -reach { -1 } else { 0 };
            }
        }
        hold
    }

    /// Whether any fighter leans on a rope.
    pub fn any(&self) -> bool {
        self.sides.iter().flatten().any(|&s| s != 0)
    }

    /// Whether fighter `f`'s move `d` along axis `k` would take it further out through the rope it leans on.
    fn outward(&self, f: usize, k: usize, d: f64) -> bool {
        let s = self.sides[f][k];
        s != 0 && d * f64::from(s) > 0.0
    }

    /// What the ropes let through of fighter `f`'s move `d`: the outward part on a held side is removed.
    pub fn clamp(&self, f: usize, mut d: DVec3) -> DVec3 {
        for (k, &axis) in AXES.iter().enumerate() {
            if self.outward(f, k, d[axis]) {
                d[axis] = 0.0;
            }
        }
        d
    }

    /// The fighters' moves for the relative move `step` (B against A): split by `share` (the mass split),
    /// except along an axis where one of them would go out through a rope it leans on, where the other takes
    /// the whole move. The relative move is kept exactly (B's move minus A's is `step`); when both would go
    /// out that way, the mass split stands.
    pub fn split(&self, step: DVec3, share: [f64; 2]) -> [DVec3; 2] {
        let mut moves = [-step * share[0], step * share[1]];
        for (k, &axis) in AXES.iter().enumerate() {
            let held = [self.outward(0, k, moves[0][axis]), self.outward(1, k, moves[1][axis])];
            match held {
                [true, false] => (moves[0][axis], moves[1][axis]) = (0.0, step[axis]),
                [false, true] => (moves[0][axis], moves[1][axis]) = (-step[axis], 0.0),
                _ => {}
            }
        }
        moves
    }
}

/// The horizontal move that takes every capsule of a fighter (`segs`, placed on its `model`) back inside the
/// rope line: along each axis the farthest reach beyond a rope, zero where the body reaches through neither
/// rope or (wider than the ring) through both.
pub fn back_inside(ring: &Ring, model: &BodyModel, segs: &[Segment; N_CAPSULES]) -> DVec3 {
    let h = ring.half_side_m;
    let mut d = DVec3::ZERO;
    for &axis in &AXES {
        let (lo, hi) = extent(model, segs, axis);
        d[axis] = match (hi > h, lo < -h) {
            (true, false) => (h - hi).max(-h - lo),
            (false, true) => (-h - lo).min(h - hi),
            _ => 0.0,
        };
    }
    d
}

/// Moves each fighter of `poses` (all joints) back inside the rope line by [`back_inside`]; returns the
/// length of each fighter's move, metres.
pub fn take_back_inside(ring: &Ring, models: [&BodyModel; 2], poses: &mut [Pose; 2]) -> [f64; 2] {
    let mut moved = [0.0; 2];
    for f in 0..2 {
        let d = back_inside(ring, models[f], &models[f].placed(&poses[f]));
        if d != DVec3::ZERO {
            for p in &mut poses[f].positions {
                *p += d;
            }
            moved[f] = d.length();
        }
    }
    moved
}

/// The lowest and highest coordinate along `axis` of a fighter's capsule surfaces.
fn extent(model: &BodyModel, segs: &[Segment; N_CAPSULES], axis: usize) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, s) in segs.iter().enumerate() {
        let r = model.radius(i);
        hi = hi.max(s.a[axis].max(s.b[axis]) + r);
        lo = lo.min(s.a[axis].min(s.b[axis]) - r);
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{guard_pose, test_skeleton};

    fn at(x: f64, z: f64) -> ringside_motion::Pose {
        guard_pose(&test_skeleton(), DVec3::new(x, 0.0, z), 0.0)
    }

    /// The hold of two guard poses at these root positions.
    fn hold_at(ring: &Ring, model: &BodyModel, a: (f64, f64), b: (f64, f64)) -> RopeHold {
        RopeHold::of(ring, [model, model], &[model.placed(&at(a.0, a.1)), model.placed(&at(b.0, b.1))])
    }

    #[test]
    fn a_fighter_on_the_ropes_is_held_and_the_other_takes_the_push() {
        let model = BodyModel::new(&test_skeleton());
        let ring = Ring::default();
        // Red in the centre, blue against the +x rope.
        let hold = hold_at(&ring, &model, (0.0, 0.0), (2.3, 0.0));
        assert_eq!(hold.sides, [[0, 0], [1, 0]]);
        assert!(hold.any());
        let step = DVec3::new(0.1, 0.0, 0.04); // B moves away from A by 10 cm in x, 4 cm in z
        let [a, b] = hold.split(step, [0.5, 0.5]);
        assert_eq!(b.x, 0.0, "blue must not be pushed through the rope");
        assert!((b - a - step).length() < 1e-15, "the relative move must be kept");
        assert!((b.z - 0.02).abs() < 1e-15 && (a.z + 0.02).abs() < 1e-15, "along the rope the mass split stands");
        // Pushed inward, blue moves as before.
        let [_, b_in] = hold.split(-step, [0.5, 0.5]);
        assert_eq!(b_in.x, -0.05);
        assert_eq!(hold.clamp(1, DVec3::new(0.3, 0.0, -0.2)), DVec3::new(0.0, 0.0, -0.2));
        assert_eq!(hold.clamp(0, DVec3::new(0.3, 0.0, -0.2)), DVec3::new(0.3, 0.0, -0.2));
    }

    #[test]
    fn fighters_in_the_centre_are_not_held_and_keep_the_mass_split() {
        let model = BodyModel::new(&test_skeleton());
        let hold = hold_at(&Ring::default(), &model, (-0.45, 0.0), (0.45, 0.0));
        assert!(!hold.any());
        let step = DVec3::new(0.1, 0.0, -0.06);
        assert_eq!(hold.split(step, [0.4, 0.6]), [-step * 0.4, step * 0.6]);
        // In opposite corners, on the far ropes: a push apart would take both out; the split stands.
        let hold = hold_at(&Ring::default(), &model, (-2.3, -2.4), (2.3, 2.3));
        assert_eq!(hold.sides, [[-1, -1], [1, 1]]);
        assert_eq!(hold.split(step, [0.5, 0.5]), [-step * 0.5, step * 0.5]);
    }

    #[test]
    fn a_body_through_the_ropes_is_moved_back_to_the_rope_line() {
        let model = BodyModel::new(&test_skeleton());
        let ring = Ring::default();
        assert_eq!(back_inside(&ring, &model, &model.placed(&at(0.0, 0.0))), DVec3::ZERO);
        // Through the -x rope; along z well inside.
        let segs = model.placed(&at(-2.4, 1.0));
        let d = back_inside(&ring, &model, &segs);
        let (lo, _) = extent(&model, &segs, 0);
        assert!(lo < -ring.half_side_m && (d.x - (-ring.half_side_m - lo)).abs() < 1e-15, "{d} {lo}");
        assert_eq!((d.y, d.z), (0.0, 0.0));
        let mut moved = [at(0.0, 0.0), at(-2.4, 1.0)];
        let lengths = take_back_inside(&ring, [&model, &model], &mut moved);
        assert_eq!(lengths, [0.0, d.x.abs()]);
        let (lo, hi) = extent(&model, &model.placed(&moved[1]), 0);
        assert!((lo + ring.half_side_m).abs() < 1e-12 && hi < ring.half_side_m, "at the rope line: {lo} {hi}");
        // A body wider than the ring reaches through both ropes: no side to push it to.
        let narrow = Ring { half_side_m: 0.1 };
        let wide = back_inside(&narrow, &model, &model.placed(&at(0.0, 0.0)));
        assert_eq!((wide.x, wide.z), (0.0, 0.0));
    }
}
