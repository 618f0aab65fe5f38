//! The bone prisms of the paper's penetration-volume protocol (Ready-to-React, spec §6.8).
//!
//! The reference (`wis3d_utils.py::create_skeleton_mesh` with radius 0.05) turns each of the 20 bones into a
//! triangular prism. This module rebuilds it exactly as follows, for a bone from joint position `p` (parent) to
//! `c` (child), in metres:
//!
//! 1. `d = normalize(c − p)`. A zero-length bone takes `d = +y` (its prism is flat and has no volume).
//! 2. The ring basis: `u = cross(d, +x)`; if `|u| < 1e-6` (the bone is parallel to x) `u = cross(d, +y)`
//!    instead; then `u = normalize(u)` and `v = cross(d, u)` (unit, since `d ⊥ u`). `(u, v, d)` is right-handed.
//! 3. The ring angles are `linspace(0, 2π, 4) = [0, 2π/3, 4π/3, 2π]`. The 4th repeats the 1st, so each ring
//!    has 3 distinct vertices `θ_k = k·2π/3`, k = 0, 1, 2, counter-clockwise about `d`.
//! 4. Vertex `k` of the parent ring is `p + r·(cos θ_k·u + sin θ_k·v)` and vertex `3 + k` of the child ring is
//!    `c + r·(cos θ_k·u + sin θ_k·v)`, with `r = 0.05 m` (centroid-to-vertex distance).
//! 5. Every coordinate is rounded to 1 mm as numpy's `np.round(x, 3)` does (`rint(x·1000)/1000`, ties to even).
//!
//! The reference mesh has 8 triangles per bone, [`REFERENCE_TRIANGLES`]: 2 caps and 2 per side quad, outward
//! oriented; its duplicated seam vertex (the 4th ring angle) is already merged here.
//!
//! The rounding can warp a side quad out of plane by a fraction of a millimetre, which makes a fixed quad
//! diagonal very slightly concave or convex. The solid used for volumes and distances is **the convex hull of
//! the 6 rounded vertices** ([`ConvexPrism::half_spaces`], [`ConvexPrism::faces`]): for a non-flat prism its
//! faces are the two caps and the three sides, each side split along the diagonal that keeps the hull
//! convex where the rounding warped it. The Python cross-check builds the same hulls with trimesh/qhull.

use glam::DVec3;
use ringside_motion::skeleton::{self, BONES, J};
use ringside_motion::Pose;

use crate::polytope::{Face, Polytope, PLANE_EPS};

/// Centroid-to-vertex distance of a bone prism (the reference's radius), metres.
pub const PRISM_RADIUS_M: f64 = 0.05;
/// Vertex coordinates are rounded to this grid (1 mm), metres.
pub const ROUNDING_M: f64 = 0.001;
/// Below this `|cross(d, +x)|` the ring is oriented with `+y` instead of `+x`.
pub const DEGENERATE_CROSS: f64 = 1e-6;
/// Vertices per prism: 3 on the parent ring (0, 1, 2) then 3 on the child ring (3, 4, 5).
pub const PRISM_VERTICES: usize = 6;

/// The reference mesh of one prism: 8 triangles over the 6 vertices, outward oriented (parent cap, child cap,
/// then two triangles per side quad `(k, k+1)`).
pub const REFERENCE_TRIANGLES: [[usize; 3]; 8] =
    [[0, 2, 1], [3, 4, 5], [0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4], [2, 0, 3], [2, 3, 5]];

/// Errors of the geometry built from poses.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GeometryError {
    /// A joint position that is NaN or infinite.
    #[error("{what}: position of joint {joint} ({name}) is not finite")]
    NonFinite {
        /// The pose or sequence at fault.
        what: String,
        /// Joint index, 0..21.
        joint: usize,
        /// The joint's name.
        name: &'static str,
    },
    /// The two fighters' sequences have different numbers of frames.
    #[error("{what}: fighter sequences differ in length ({a} and {b} frames)")]
    LengthMismatch {
        /// The analysis that needs equal lengths.
        what: String,
        /// Frames of fighter 0.
        a: usize,
        /// Frames of fighter 1.
        b: usize,
    },
    /// A parameter of the analysis out of its range.
    #[error("{field} = {value} is invalid: {reason}")]
    InvalidConfig {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The range it must lie in.
        reason: &'static str,
    },
}

/// A closed half-space `normal · x <= offset` (`normal` is unit and points out of the solid).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HalfSpace {
    /// Unit outward normal.
    pub normal: DVec3,
    /// Offset of the plane along `normal`, metres.
    pub offset: f64,
}

impl HalfSpace {
    /// Signed distance of `p` to the plane, positive outside.
    #[inline]
    pub fn signed_distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }

    /// The complementary half-space.
    #[inline]
    pub fn flipped(&self) -> HalfSpace {
        HalfSpace { normal: -self.normal, offset: -self.offset }
    }
}

/// Rounds a coordinate to 1 mm like `np.round(x, 3)` (ties to even).
#[inline]
pub fn round_mm(x: f64) -> f64 {
    (x * 1000.0).round_ties_even() / 1000.0
}

/// The unrounded ring basis `(u, v)` of a bone direction `d` (unit), as described in the module docs.
pub fn ring_basis(d: DVec3) -> (DVec3, DVec3) {
    let mut u = d.cross(DVec3::X);
    if u.length() < DEGENERATE_CROSS {
        u = d.cross(DVec3::Y);
    }
    let u = u.normalize();
    (u, d.cross(u))
}

/// The 6 rounded vertices of the prism of the bone `p → c` with radius `r`.
pub fn prism_vertices(p: DVec3, c: DVec3, r: f64) -> [DVec3; PRISM_VERTICES] {
    let axis = c - p;
    let len = axis.length();
    let d = if len > 0.0 { axis / len } else { DVec3::Y };
    let (u, v) = ring_basis(d);
    let step = 2.0 * std::f64::consts::PI / 3.0; // linspace(0, 2π, 4)[1]
    let mut out = [DVec3::ZERO; PRISM_VERTICES];
    for k in 0..3 {
        let th = k as f64 * step;
        let off = r * (th.cos() * u + th.sin() * v);
        out[k] = (p + off).map(round_mm);
        out[3 + k] = (c + off).map(round_mm);
    }
    out
}

/// One bone prism: its 6 rounded vertices and their convex hull.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexPrism {
    /// (parent joint, child joint); `(usize::MAX, usize::MAX)` for a prism not built from a skeleton bone.
    pub bone: (usize, usize),
    /// Parent ring (0, 1, 2) then child ring (3, 4, 5), rounded to 1 mm.
    pub vertices: [DVec3; PRISM_VERTICES],
    /// The hull as half-spaces (one per face; empty when the prism is flat).
    pub half_spaces: Vec<HalfSpace>,
    /// Hull faces as vertex-index loops, counter-clockwise about the outward normal (parallel to
    /// `half_spaces`). For a flat prism: every non-degenerate triangle of the 6 points instead (their union is
    /// the flat hull).
    pub faces: Vec<Vec<usize>>,
    /// Lower corner of the prism's axis-aligned bounding box, metres.
    pub aabb_min: DVec3,
    /// Upper corner of the prism's axis-aligned bounding box, metres.
    pub aabb_max: DVec3,
    /// All 6 vertices coplanar (a bone shorter than the rounding): no volume, distances to the flat hull.
    pub flat: bool,
}

impl ConvexPrism {
    /// The protocol's prism (radius 5 cm, 1 mm rounding) of the segment `p → c`.
    pub fn from_segment(p: DVec3, c: DVec3) -> ConvexPrism {
        Self::from_vertices(prism_vertices(p, c, PRISM_RADIUS_M), (usize::MAX, usize::MAX))
    }

    /// The convex hull of 6 given vertices (exhaustive over the 20 vertex triples, merging coplanar ones).
    pub fn from_vertices(vertices: [DVec3; PRISM_VERTICES], bone: (usize, usize)) -> ConvexPrism {
        let mut aabb_min = DVec3::splat(f64::INFINITY);
        let mut aabb_max = DVec3::splat(f64::NEG_INFINITY);
        for v in &vertices {
            aabb_min = aabb_min.min(*v);
            aabb_max = aabb_max.max(*v);
        }
        let mut half_spaces: Vec<HalfSpace> = Vec::with_capacity(8);
        let mut faces: Vec<Vec<usize>> = Vec::with_capacity(8);
        let mut triangles: Vec<Vec<usize>> = Vec::new();
        let mut flat = false;
        let n = PRISM_VERTICES;
        for i in 0..n {
            for j in i + 1..n {
                for k in j + 1..n {
                    let (pi, pj, pk) = (vertices[i], vertices[j], vertices[k]);
                    let nrm = (pj - pi).cross(pk - pi);
                    let len = nrm.length();
                    if len < 1e-12 {
                        continue; // collinear (or coincident) triple
                    }
                    triangles.push(vec![i, j, k]);
                    let u = nrm / len;
                    let off = u.dot(pi);
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for v in &vertices {
                        let d = u.dot(*v) - off;
                        lo = lo.min(d);
                        hi = hi.max(d);
                    }
                    let h = if hi <= PLANE_EPS && lo >= -PLANE_EPS {
                        flat = true;
                        continue;
                    } else if hi <= PLANE_EPS {
                        HalfSpace { normal: u, offset: off }
                    } else if lo >= -PLANE_EPS {
                        HalfSpace { normal: -u, offset: -off }
                    } else {
                        continue;
                    };
                    if half_spaces.iter().any(|g| g.normal.dot(h.normal) > 1.0 - 1e-9 && (g.offset - h.offset).abs() < 1e-9) {
                        continue;
                    }
                    let mut on: Vec<usize> = (0..n).filter(|&l| h.signed_distance(vertices[l]).abs() <= PLANE_EPS).collect();
                    sort_ccw_indices(&mut on, &vertices, h.normal);
                    half_spaces.push(h);
                    faces.push(on);
                }
            }
        }
        if flat {
            return ConvexPrism { bone, vertices, half_spaces: Vec::new(), faces: triangles, aabb_min, aabb_max, flat };
        }
        ConvexPrism { bone, vertices, half_spaces, faces, aabb_min, aabb_max, flat }
    }

    /// Whether `p` is inside or on the prism (never, for a flat prism).
    pub fn contains(&self, p: DVec3) -> bool {
        !self.flat && self.half_spaces.iter().all(|h| h.signed_distance(p) <= 0.0)
    }

    /// Euclidean distance from `p` to the solid prism, 0 inside (metres).
    pub fn distance_to_point(&self, p: DVec3) -> f64 {
        if self.contains(p) {
            return 0.0;
        }
        // Outside a convex solid the closest point lies on its boundary: the nearest face.
        let mut best = f64::INFINITY;
        for f in &self.faces {
            for k in 1..f.len() - 1 {
                let q = closest_point_on_triangle(p, self.vertices[f[0]], self.vertices[f[k]], self.vertices[f[k + 1]]);
                best = best.min(p.distance(q));
            }
        }
        if best.is_finite() {
            best
        } else {
            self.vertices.iter().map(|v| v.distance(p)).fold(f64::INFINITY, f64::min)
        }
    }

    /// Volume of the hull (m³), exact from its faces; 0 when flat.
    pub fn volume_m3(&self) -> f64 {
        self.polytope().map_or(0.0, |p| p.volume())
    }

    /// The hull as a face-list polytope for clipping (None when flat).
    pub(crate) fn polytope(&self) -> Option<Polytope> {
        if self.flat || self.faces.len() < 4 {
            return None;
        }
        let faces = self
            .faces
            .iter()
            .zip(&self.half_spaces)
            .map(|(f, h)| Face { plane: *h, verts: f.iter().map(|&i| self.vertices[i]).collect() })
            .collect();
        Some(Polytope::from_faces(faces))
    }
}

/// Orders vertex indices of a planar convex polygon counter-clockwise about `normal`.
fn sort_ccw_indices(idx: &mut [usize], vertices: &[DVec3; PRISM_VERTICES], normal: DVec3) {
    let c = idx.iter().map(|&i| vertices[i]).sum::<DVec3>() / idx.len() as f64;
    let e1 = normal.any_orthonormal_vector();
    let e2 = normal.cross(e1);
    let angle = |i: usize| {
        let d = vertices[i] - c;
        d.dot(e2).atan2(d.dot(e1))
    };
    idx.sort_by(|&a, &b| angle(a).total_cmp(&angle(b)));
}

/// Closest point to `p` on the triangle `abc` (Ericson, Real-Time Collision Detection §5.1.5).
pub fn closest_point_on_triangle(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> DVec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// The prisms of one body. From a pose: the 20 bones of `skeleton::bones()`, in that order.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyPrisms {
    /// The bone prisms, in `skeleton::bones()` order.
    pub prisms: Vec<ConvexPrism>,
    /// Lower corner of the body's axis-aligned bounding box, metres.
    pub aabb_min: DVec3,
    /// Upper corner of the body's axis-aligned bounding box, metres.
    pub aabb_max: DVec3,
}

impl BodyPrisms {
    /// The 20 bone prisms of a pose; rejects non-finite joint positions.
    pub fn from_pose(pose: &Pose) -> Result<BodyPrisms, GeometryError> {
        Self::from_positions(&pose.positions, "pose")
    }

    /// The 20 bone prisms of global joint positions (metres); `what` names the source in errors.
    pub fn from_positions(positions: &[DVec3; J], what: &str) -> Result<BodyPrisms, GeometryError> {
        for (j, p) in positions.iter().enumerate() {
            if !p.is_finite() {
                return Err(GeometryError::NonFinite { what: what.to_string(), joint: j, name: skeleton::JOINT_NAMES[j] });
            }
        }
        let prisms: Vec<ConvexPrism> = skeleton::bones()
            .iter()
            .map(|&(pa, ch)| {
                ConvexPrism::from_vertices(prism_vertices(positions[pa], positions[ch], PRISM_RADIUS_M), (pa, ch))
            })
            .collect();
        debug_assert_eq!(prisms.len(), BONES);
        Ok(Self::from_prisms(prisms))
    }

    /// A body made of arbitrary prisms (tests, synthetic shapes).
    pub fn from_prisms(prisms: Vec<ConvexPrism>) -> BodyPrisms {
        let mut aabb_min = DVec3::splat(f64::INFINITY);
        let mut aabb_max = DVec3::splat(f64::NEG_INFINITY);
        for p in &prisms {
            aabb_min = aabb_min.min(p.aabb_min);
            aabb_max = aabb_max.max(p.aabb_max);
        }
        BodyPrisms { prisms, aabb_min, aabb_max }
    }

    /// Distance from `p` to the union of the prisms, 0 inside any (metres).
    pub fn distance_to_point(&self, p: DVec3) -> f64 {
        let mut best = f64::INFINITY;
        for pr in &self.prisms {
            // The AABB distance is a lower bound: skip prisms that cannot beat the best so far.
            let lb = (pr.aabb_min - p).max(p - pr.aabb_max).max(DVec3::ZERO).length();
            if lb >= best {
                continue;
            }
            best = best.min(pr.distance_to_point(p));
            if best == 0.0 {
                break;
            }
        }
        best
    }

    /// The vertices as nested arrays `[prism][vertex][xyz]` (the export layout `(20, 6, 3)` for a pose).
    pub fn vertex_array(&self) -> Vec<[[f64; 3]; PRISM_VERTICES]> {
        self.prisms.iter().map(|p| p.vertices.map(|v| v.to_array())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn distance_to_line(p: DVec3, a: DVec3, b: DVec3) -> f64 {
        let d = (b - a).normalize();
        let w = p - a;
        (w - d * w.dot(d)).length()
    }

    fn sample_segments() -> Vec<(DVec3, DVec3)> {
        vec![
            (DVec3::new(0.1, 1.0, 0.2), DVec3::new(0.1, 1.4, 0.2)),     // along +y
            (DVec3::new(0.0, 1.3, 0.0), DVec3::new(0.3, 1.3, 0.0)),     // along +x: the +y fallback
            (DVec3::new(0.0, 1.3, 0.0), DVec3::new(-0.28, 1.3, 0.0)),   // along −x
            (DVec3::new(0.21, 0.93, -0.4), DVec3::new(0.47, 1.21, 0.05)), // oblique
            (DVec3::new(0.0, 0.9, 0.0), DVec3::new(0.0, 0.9, 0.35)),    // along +z
        ]
    }

    #[test]
    fn ring_vertices_are_three_distinct_points_five_cm_from_the_axis() {
        for (p, c) in sample_segments() {
            let v = prism_vertices(p, c, PRISM_RADIUS_M);
            for ring in [&v[0..3], &v[3..6]] {
                for a in 0..3 {
                    for b in a + 1..3 {
                        // An equilateral triangle of circumradius 5 cm has sides 5√3 cm.
                        let side = ring[a].distance(ring[b]);
                        assert!((side - 0.05 * 3f64.sqrt()).abs() < 2e-3, "side {side} for {p} -> {c}");
                    }
                }
            }
            let tol = 0.5e-3 * 3f64.sqrt() + 1e-12; // rounding moves a vertex by at most √3/2 mm
            for (k, x) in v.iter().enumerate() {
                let r = distance_to_line(*x, p, c);
                assert!((r - PRISM_RADIUS_M).abs() <= tol, "vertex {k} at {r} m from the axis for {p} -> {c}");
                for coord in x.to_array() {
                    assert!((coord * 1000.0 - (coord * 1000.0).round()).abs() < 1e-9, "not on the mm grid: {coord}");
                }
                // Vertex k of the parent ring is on the parent's cap plane, vertex 3+k on the child's.
                let d = (c - p).normalize();
                let end = if k < 3 { p } else { c };
                assert!((x - end).dot(d).abs() <= tol, "vertex {k} off its cap plane");
            }
            // The child ring is the parent ring translated along the bone (up to rounding).
            for k in 0..3 {
                assert!(((v[3 + k] - v[k]) - (c - p)).length() <= 2.0 * tol);
            }
        }
    }

    #[test]
    fn ring_basis_follows_the_documented_construction() {
        // Oblique bone: u = normalize(d × x), first vertex = p + r·u.
        let d = DVec3::new(0.3, 0.8, 0.2).normalize();
        let (u, v) = ring_basis(d);
        assert!((u - d.cross(DVec3::X).normalize()).length() < 1e-15);
        assert!((v - d.cross(u)).length() < 1e-15);
        // Along ±x the cross with x vanishes: u = normalize(d × y) = ±z.
        let (u, _) = ring_basis(DVec3::X);
        assert!((u - DVec3::Z).length() < 1e-15, "{u}");
        let p = DVec3::new(0.0, 1.0, 0.0);
        let v = prism_vertices(p, p + DVec3::X * 0.3, 0.05);
        assert_eq!(v[0], DVec3::new(0.0, 1.0, 0.05));
        // θ = 2π/3: p + r(−½ z + (√3/2) v) with v = x × z = −y.
        assert_eq!(v[1], DVec3::new(0.0, round_mm(1.0 - 0.05 * 3f64.sqrt() / 2.0), round_mm(-0.025)));
        assert_eq!(round_mm(0.0125), 0.012, "ties go to even like numpy");
    }

    #[test]
    fn hull_of_a_prism_has_eight_or_five_faces_and_the_analytic_volume() {
        for (p, c) in sample_segments() {
            let pr = ConvexPrism::from_segment(p, c);
            assert!(!pr.flat);
            assert!((5..=8).contains(&pr.faces.len()), "{} faces", pr.faces.len());
            let analytic = 3.0 * 3f64.sqrt() / 4.0 * PRISM_RADIUS_M.powi(2) * p.distance(c);
            let v = pr.volume_m3();
            assert!((v / analytic - 1.0).abs() < 0.03, "volume {v} vs {analytic}");
            // The centre of the bone is inside, a point 6 cm off the axis is outside at 1–6 cm.
            let mid = 0.5 * (p + c);
            assert!(pr.contains(mid));
            assert_eq!(pr.distance_to_point(mid), 0.0);
            let (u, _) = ring_basis((c - p).normalize());
            let off = mid - u * 0.06; // opposite vertex 0: across a side face
            let d = pr.distance_to_point(off);
            assert!((d - (0.06 - 0.025)).abs() < 1.5e-3, "distance {d}");
            // Beyond the child cap along the axis: the distance to the cap plane.
            let beyond = c + (c - p).normalize() * 0.03;
            assert!((pr.distance_to_point(beyond) - 0.03).abs() < 1e-3);
        }
    }

    #[test]
    fn reference_triangles_are_outward_and_cover_the_hull() {
        let (p, c) = (DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.1, 1.4, 0.2));
        let v = prism_vertices(p, c, PRISM_RADIUS_M);
        let centre = v.iter().copied().sum::<DVec3>() / 6.0;
        let mut six_v = 0.0;
        for t in REFERENCE_TRIANGLES {
            let n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
            assert!(n.dot(v[t[0]] - centre) > 0.0, "triangle {t:?} faces inward");
            six_v += (v[t[0]] - centre).dot((v[t[1]] - centre).cross(v[t[2]] - centre));
        }
        let hull = ConvexPrism::from_vertices(v, (0, 1)).volume_m3();
        assert!((six_v / 6.0 - hull).abs() < 1e-3 * hull, "{} vs {hull}", six_v / 6.0);
    }

    #[test]
    fn a_zero_length_bone_is_flat_and_bad_positions_are_rejected() {
        let p = DVec3::new(0.2, 1.0, 0.3);
        let pr = ConvexPrism::from_segment(p, p);
        assert!(pr.flat);
        assert_eq!(pr.volume_m3(), 0.0);
        assert!(!pr.contains(p));
        assert!(pr.distance_to_point(p) < 1e-3);
        assert!((pr.distance_to_point(p + DVec3::Y * 0.1) - 0.1).abs() < 1e-3);
        let mut pos = [DVec3::new(0.0, 1.0, 0.0); J];
        for (j, x) in pos.iter_mut().enumerate() {
            *x += DVec3::new(0.0, 0.05 * j as f64, 0.0);
        }
        assert_eq!(BodyPrisms::from_positions(&pos, "t").unwrap().prisms.len(), BONES);
        pos[7].y = f64::NAN;
        let e = BodyPrisms::from_positions(&pos, "bout.npz frame 3").unwrap_err();
        assert_eq!(e.to_string(), "bout.npz frame 3: position of joint 7 (LeftForeArm) is not finite");
    }
}
