//! Per-frame summaries of the contacts, the floor and the ring, and the exact f64 capsule geometry used to
//! check Rapier.
//!
//! * Penetration: the cross-fighter pairs with `depth_m > 0` (design.md); count, max and sum of depths.
//! * Floor: per fighter, the lowest point of its two foot capsules (ankle → toe base), `min(a.y, b.y) − r`;
//!   its penetration is `max(0, −lowest)` (the floor is y = 0).
//! * Ring: a square of side `2 · half_side_m` (default 4.9 m) centred at the origin, axis-aligned in x and z.
//!   A fighter *violates* the ring when its root (the Hips projected to the floor) is outside the square, or
//!   when any part of any of its capsules is beyond the boundary (leaning over the ropes counts). The excess
//!   is how far the farthest capsule point is beyond the boundary, `max(|x|, |z|) + r − half_side` over the
//!   segment endpoints (exact for a capsule in an axis-aligned square); negative inside.
//!
//! Nothing here corrects the floor or the ring: they are reported only.

use glam::DVec3;
use ringside_motion::skeleton::HIPS;
use ringside_motion::Pose;
use serde::Serialize;

use crate::body::{BodyModel, Segment, FOOT_CAPSULES, N_CAPSULES};
use crate::error::{PhysicsError, Result};
use crate::world::Contact;

/// Count, deepest and summed penetration depth of the penetrating pairs (`depth_m > 0`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct PenetrationSummary {
    /// Number of penetrating pairs.
    pub count: usize,
    /// Deepest penetration, metres (0 when none).
    pub max_depth_m: f64,
    /// Sum of the penetration depths, metres.
    pub total_depth_m: f64,
}

impl PenetrationSummary {
    /// The summary of `contacts` (pairs with `depth_m <= 0` are not counted).
    pub fn of(contacts: &[Contact]) -> PenetrationSummary {
        let mut s = PenetrationSummary::default();
        for c in contacts.iter().filter(|c| c.depth_m > 0.0) {
            s.count += 1;
            s.max_depth_m = s.max_depth_m.max(c.depth_m);
            s.total_depth_m += c.depth_m;
        }
        s
    }
}

/// The square ring, centred at the origin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Ring {
    /// Half the side of the square, metres (default 2.45: a 4.9 m ring).
    pub half_side_m: f64,
}

impl Default for Ring {
    fn default() -> Self {
        Ring { half_side_m: 2.45 }
    }
}

impl Ring {
    /// Checks that the half side is finite and positive.
    pub fn validate(&self) -> Result<()> {
        if !(self.half_side_m.is_finite() && self.half_side_m > 0.0) {
            return Err(PhysicsError::config("ring.half_side_m", self.half_side_m, "must be finite and positive"));
        }
        Ok(())
    }

    /// How far the point `(x, ·, z)` plus `radius` reaches beyond the boundary (negative: inside).
    #[inline]
    pub fn excess(&self, p: DVec3, radius: f64) -> f64 {
        p.x.abs().max(p.z.abs()) + radius - self.half_side_m
    }
}

/// Feet against the floor, per fighter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct FloorReport {
    /// Height of the lowest point of the foot capsules, metres.
    pub lowest_m: [f64; 2],
    /// `max(0, −lowest_m)`.
    pub penetration_m: [f64; 2],
}

/// Ring-boundary state, per fighter.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct RingReport {
    /// Per fighter: the root (hips on the ground) is outside the ring.
    pub root_outside: [bool; 2],
    /// Per fighter: some capsule reaches outside the ring.
    pub capsule_outside: [bool; 2],
    /// Farthest reach of any capsule beyond the boundary, metres (negative: inside).
    pub max_excess_m: [f64; 2],
    /// `root_outside || capsule_outside`.
    pub violation: [bool; 2],
}

/// Lowest foot point and floor penetration of both fighters.
pub fn floor_report(models: [&BodyModel; 2], segs: &[[Segment; N_CAPSULES]; 2]) -> FloorReport {
    let mut out = FloorReport::default();
    for f in 0..2 {
        let lowest = FOOT_CAPSULES
            .iter()
            .map(|&i| segs[f][i].a.y.min(segs[f][i].b.y) - models[f].radius(i))
            .fold(f64::INFINITY, f64::min);
        out.lowest_m[f] = lowest;
        out.penetration_m[f] = (-lowest).max(0.0);
    }
    out
}

/// Ring state of both fighters.
pub fn ring_report(ring: &Ring, models: [&BodyModel; 2], poses: &[Pose; 2], segs: &[[Segment; N_CAPSULES]; 2]) -> RingReport {
    let mut out = RingReport::default();
    for f in 0..2 {
        let root = poses[f].positions[HIPS];
        out.root_outside[f] = ring.excess(root, 0.0) > 0.0;
        let mut excess = f64::NEG_INFINITY;
        for i in 0..N_CAPSULES {
            let r = models[f].radius(i);
            excess = excess.max(ring.excess(segs[f][i].a, r)).max(ring.excess(segs[f][i].b, r));
        }
        out.max_excess_m[f] = excess;
        out.capsule_outside[f] = excess > 0.0;
        out.violation[f] = out.root_outside[f] || out.capsule_outside[f];
    }
    out
}

/// Every cross-fighter pair closer than `margin_m`, computed exactly in f64 without Rapier (axis-aligned
/// box rejection, then the segment-segment closest points): the same [`Contact`]s as
/// [`crate::ContactWorld::contacts`] up to Rapier's f32 rounding, sorted the same way. The correction uses it
/// for its inner rounds; what the physics reports comes from Rapier (whenever [`any_pair_near`] finds a
/// pair within the margin).
///
/// The normal is the direction between the closest points of the two segments; where the segments cross
/// (distance below 1e-9 m) it falls back to the common perpendicular of the two segments, oriented from A's
/// midpoint towards B's, then to that midpoint difference, then to +Z.
pub fn exact_contacts(models: [&BodyModel; 2], segs: &[[Segment; N_CAPSULES]; 2], margin_m: f64, out: &mut Vec<Contact>) {
    out.clear();
    let boxes = CapsuleBoxes::new(models, segs, margin_m);
    for i in 0..N_CAPSULES {
        let ra = models[0].radius(i);
        for j in 0..N_CAPSULES {
            if !boxes.pair_overlaps(i, j) {
                continue;
            }
            let c = capsule_pair(i, &segs[0][i], ra, j, &segs[1][j], models[1].radius(j));
            if c.depth_m > -margin_m {
                out.push(c);
            }
        }
    }
}

/// Whether any cross-fighter capsule pair is closer than `margin_m` by the exact f64 test (depth >
/// −margin, the very test that filters what Rapier reports): the axis-aligned boxes of `CapsuleBoxes`
/// reject most pairs (and whole fighters) first, the others get the segment-segment closest points. `false`
/// means no contact can be reported for these capsules.
pub fn any_pair_near(models: [&BodyModel; 2], segs: &[[Segment; N_CAPSULES]; 2], margin_m: f64) -> bool {
    let boxes = CapsuleBoxes::new(models, segs, margin_m);
    if !overlaps(&boxes.fighter[0], &boxes.fighter[1]) {
        return false;
    }
    (0..N_CAPSULES).any(|i| {
        (0..N_CAPSULES).any(|j| {
            boxes.pair_overlaps(i, j) && capsule_pair(i, &segs[0][i], models[0].radius(i), j, &segs[1][j], models[1].radius(j)).depth_m > -margin_m
        })
    })
}

/// An axis-aligned box: (min corner, max corner), metres.
type Aabb = (DVec3, DVec3);

fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    a.0.x <= b.1.x && a.0.y <= b.1.y && a.0.z <= b.1.z && b.0.x <= a.1.x && b.0.y <= a.1.y && b.0.z <= a.1.z
}

/// Axis-aligned boxes of every capsule (fighter A's grown by the margin, so that an overlap test of an A box
/// with a B box asks "closer than the margin along every axis"), and of each fighter's whole body.
struct CapsuleBoxes {
    capsule: [[Aabb; N_CAPSULES]; 2],
    fighter: [Aabb; 2],
}

impl CapsuleBoxes {
    fn new(models: [&BodyModel; 2], segs: &[[Segment; N_CAPSULES]; 2], margin_m: f64) -> CapsuleBoxes {
        let mut out = CapsuleBoxes { capsule: [[(DVec3::ZERO, DVec3::ZERO); N_CAPSULES]; 2], fighter: [(DVec3::INFINITY, DVec3::NEG_INFINITY); 2] };
        for f in 0..2 {
            let grow = if f == 0 { margin_m } else { 0.0 };
            for i in 0..N_CAPSULES {
                let s = &segs[f][i];
                let r = DVec3::splat(models[f].radius(i) + grow);
                let b = (s.a.min(s.b) - r, s.a.max(s.b) + r);
                out.capsule[f][i] = b;
                out.fighter[f] = (out.fighter[f].0.min(b.0), out.fighter[f].1.max(b.1));
            }
        }
        out
    }

    fn pair_overlaps(&self, i: usize, j: usize) -> bool {
        overlaps(&self.capsule[0][i], &self.capsule[1][j])
    }
}

/// The exact contact of capsule `ia` of fighter A (segment `sa`, radius `ra`) with capsule `ib` of B: depth
/// `ra + rb − distance of the segments`, the normal from A's closest point to B's (where the segments cross,
/// the common perpendicular oriented from A's midpoint towards B's, then that midpoint difference, then +Z),
/// and the surface points.
pub fn capsule_pair(ia: usize, sa: &Segment, ra: f64, ib: usize, sb: &Segment, rb: f64) -> Contact {
    let (s, t) = segment_closest_params(sa, sb);
    let (p, q) = (sa.at(s), sb.at(t));
    let d = q - p;
    let dist = d.length();
    let normal = if dist > 1e-9 {
        d / dist
    } else {
        let towards = (sb.a + sb.b - sa.a - sa.b) * 0.5;
        let perp = (sa.b - sa.a).cross(sb.b - sb.a);
        match perp.try_normalize() {
            Some(n) if n.dot(towards) < 0.0 => -n,
            Some(n) => n,
            None => towards.try_normalize().unwrap_or(DVec3::Z),
        }
    };
    let (pa, pb) = (p + normal * ra, q - normal * rb);
    Contact { capsule_a: ia, capsule_b: ib, depth_m: ra + rb - dist, normal, point: (pa + pb) * 0.5, param_a: s, param_b: t }
}

/// Parameters `(s, t)` of the closest points of two segments (Ericson, Real-Time Collision Detection §5.1.9).
pub fn segment_closest_params(p: &Segment, q: &Segment) -> (f64, f64) {
    const EPS: f64 = 1e-15;
    let d1 = p.b - p.a;
    let d2 = q.b - q.a;
    let r = p.a - q.a;
    let a = d1.dot(d1);
    let e = d2.dot(d2);
    let f = d2.dot(r);
    if a <= EPS && e <= EPS {
        return (0.0, 0.0);
    }
    if a <= EPS {
        return (0.0, (f / e).clamp(0.0, 1.0));
    }
    let c = d1.dot(r);
    if e <= EPS {
        return ((-c / a).clamp(0.0, 1.0), 0.0);
    }
    let b = d1.dot(d2);
    let denom = a * e - b * b;
    let mut s = if denom > EPS * a * e { ((b * f - c * e) / denom).clamp(0.0, 1.0) } else { 0.0 };
    let mut t = (b * s + f) / e;
    if t < 0.0 {
        t = 0.0;
        s = (-c / a).clamp(0.0, 1.0);
    } else if t > 1.0 {
        t = 1.0;
        s = ((b - c) / a).clamp(0.0, 1.0);
    }
    (s, t)
}

/// Signed distance between two capsules: distance of their segments minus both radii (< 0: penetration).
pub fn capsule_distance(p: &Segment, rp: f64, q: &Segment, rq: f64) -> f64 {
    let (s, t) = segment_closest_params(p, q);
    (p.at(s) - q.at(t)).length() - rp - rq
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{standing_pose, test_skeleton};

    fn contact(depth: f64) -> Contact {
        Contact { capsule_a: 0, capsule_b: 0, depth_m: depth, normal: DVec3::Z, point: DVec3::ZERO, param_a: 0.0, param_b: 0.0 }
    }

    #[test]
    fn penetration_summary_counts_only_positive_depths() {
        let s = PenetrationSummary::of(&[contact(0.01), contact(-0.002), contact(0.03), contact(0.0)]);
        assert_eq!(s.count, 2);
        assert!((s.max_depth_m - 0.03).abs() < 1e-15);
        assert!((s.total_depth_m - 0.04).abs() < 1e-15);
    }

    #[test]
    fn segment_distance_cases() {
        let x = Segment::new(DVec3::new(-1.0, 0.0, 0.0), DVec3::new(1.0, 0.0, 0.0));
        // Crossing above at 0.3: interior closest points.
        let z = Segment::new(DVec3::new(0.5, 0.3, -1.0), DVec3::new(0.5, 0.3, 1.0));
        assert!((capsule_distance(&x, 0.1, &z, 0.05) - 0.15).abs() < 1e-12);
        // Parallel, overlapping in extent.
        let y = Segment::new(DVec3::new(0.0, 0.2, 0.0), DVec3::new(3.0, 0.2, 0.0));
        assert!((capsule_distance(&x, 0.1, &y, 0.1) - 0.0).abs() < 1e-12);
        // Collinear, end to end: 0.5 gap between the endpoints.
        let w = Segment::new(DVec3::new(1.5, 0.0, 0.0), DVec3::new(2.5, 0.0, 0.0));
        assert!((capsule_distance(&x, 0.1, &w, 0.1) - 0.3).abs() < 1e-12);
        let (s, t) = segment_closest_params(&x, &w);
        assert_eq!((s, t), (1.0, 0.0));
    }

    #[test]
    fn floor_and_ring() {
        let skel = test_skeleton();
        let model = BodyModel::new(&skel);
        let a = standing_pose(&skel, DVec3::ZERO, 0.0);
        let sink = 0.03;
        let b = standing_pose(&skel, DVec3::new(2.4, 0.0, 0.0), 0.0).translated(DVec3::new(0.0, -sink, 0.0));
        let segs = [model.placed(&a), model.placed(&b)];
        let floor = floor_report([&model, &model], &segs);
        let toe_height = segs[0][FOOT_CAPSULES[0]].b.y;
        assert!((floor.lowest_m[0] - (toe_height - model.radius(15))).abs() < 1e-12);
        assert_eq!(floor.penetration_m[0], 0.0);
        assert!((floor.penetration_m[1] - (sink - floor.lowest_m[0])).abs() < 1e-12);

        let ring = Ring::default();
        let report = ring_report(&ring, [&model, &model], &[a, b], &segs);
        assert_eq!(report.violation, [false, true]);
        assert_eq!(report.root_outside, [false, false]);
        assert!(report.capsule_outside[1] && report.max_excess_m[1] > 0.0 && report.max_excess_m[0] < 0.0);
        let out = standing_pose(&skel, DVec3::new(0.0, 0.0, -2.6), 0.0);
        let report = ring_report(&ring, [&model, &model], &[a, out], &[segs[0], model.placed(&out)]);
        assert!(report.root_outside[1] && report.violation[1]);
        assert!(Ring { half_side_m: f64::NAN }.validate().unwrap_err().to_string().contains("ring.half_side_m"));
    }
}
