//! Convex polytopes for the penetration volume: a convex polytope is a list of planar convex faces (vertex
//! loops counter-clockwise about the outward normal). It can be clipped by a half-space (Sutherland–Hodgman on
//! every face plus a new cap face on the cutting plane) and its volume is exact by the divergence theorem.
//!
//! Private to the crate: `prisms` builds the hulls of the bone prisms, `volume` clips and sums them.

use glam::DVec3;

use crate::prisms::HalfSpace;

/// Tolerance on signed distances to a plane, in metres. Vertices closer than this to a cutting plane count as
/// lying on it. Prism vertices are rounded to 1 mm, so distinct coplanarity cases are separated by far more than
/// this (a point off the plane of three other millimetre-lattice points is at least ~1e-8 m away at body scale).
pub(crate) const PLANE_EPS: f64 = 1e-10;

/// Pieces smaller than this (m³, i.e. 1e-9 cm³) are rounding slivers and are dropped.
pub(crate) const VOLUME_EPS: f64 = 1e-15;

/// One planar convex face: its plane (outward normal) and its vertex loop, counter-clockwise about the normal.
#[derive(Clone, Debug)]
pub(crate) struct Face {
    pub plane: HalfSpace,
    pub verts: Vec<DVec3>,
}

/// A bounded convex polytope given by its faces, with its axis-aligned bounding box.
#[derive(Clone, Debug)]
pub(crate) struct Polytope {
    pub faces: Vec<Face>,
    pub min: DVec3,
    pub max: DVec3,
}

/// The result of clipping a polytope by a half-space.
pub(crate) enum Clip {
    /// The polytope lies entirely inside the half-space (unchanged).
    All,
    /// The polytope lies entirely outside (or only touches the plane): nothing is left.
    Empty,
    /// The part inside the half-space.
    Part(Polytope),
}

impl Polytope {
    /// Builds a polytope from faces and computes its bounding box.
    pub fn from_faces(faces: Vec<Face>) -> Polytope {
        let mut min = DVec3::splat(f64::INFINITY);
        let mut max = DVec3::splat(f64::NEG_INFINITY);
        for f in &faces {
            for v in &f.verts {
                min = min.min(*v);
                max = max.max(*v);
            }
        }
        Polytope { faces, min, max }
    }

    /// Exact volume (m³) by the divergence theorem, fan-triangulating each face about a common reference point.
    pub fn volume(&self) -> f64 {
        let Some(r) = self.faces.first().and_then(|f| f.verts.first()).copied() else {
            return 0.0;
        };
        let mut six_v = 0.0;
        for f in &self.faces {
            let v0 = f.verts[0] - r;
            for k in 1..f.verts.len() - 1 {
                six_v += v0.dot((f.verts[k] - r).cross(f.verts[k + 1] - r));
            }
        }
        six_v / 6.0
    }

    pub fn aabb_overlaps(&self, min: DVec3, max: DVec3) -> bool {
        aabb_overlap(self.min, self.max, min, max)
    }
}

#[inline]
pub(crate) fn aabb_overlap(amin: DVec3, amax: DVec3, bmin: DVec3, bmax: DVec3) -> bool {
    amin.x <= bmax.x && bmin.x <= amax.x && amin.y <= bmax.y && bmin.y <= amax.y && amin.z <= bmax.z && bmin.z <= amax.z
}

/// Clips `poly` to the half-space `h` (keeps `h.normal · x <= h.offset`).
pub(crate) fn clip(poly: &Polytope, h: &HalfSpace) -> Clip {
    let mut any_out = false;
    let mut any_in = false;
    for f in &poly.faces {
        for v in &f.verts {
            let d = h.signed_distance(*v);
            any_out |= d > PLANE_EPS;
            any_in |= d < -PLANE_EPS;
        }
    }
    if !any_out {
        return Clip::All;
    }
    if !any_in {
        return Clip::Empty;
    }
    let mut faces = Vec::with_capacity(poly.faces.len() + 1);
    let mut cap: Vec<DVec3> = Vec::new();
    let mut dist: Vec<f64> = Vec::new();
    for f in &poly.faces {
        let n = f.verts.len();
        dist.clear();
        dist.extend(f.verts.iter().map(|v| h.signed_distance(*v)));
        let mut out = Vec::with_capacity(n + 2);
        for i in 0..n {
            let (cur, dc) = (f.verts[i], dist[i]);
            let (nxt, dn) = (f.verts[(i + 1) % n], dist[(i + 1) % n]);
            if dc <= PLANE_EPS {
                out.push(cur);
                if dc >= -PLANE_EPS {
                    cap.push(cur);
                }
            }
            if (dc < -PLANE_EPS && dn > PLANE_EPS) || (dc > PLANE_EPS && dn < -PLANE_EPS) {
                // Always interpolate from the inside end so that the two faces sharing this edge get the same
                // point bit for bit.
                let (pi, di, po, dout) = if dc < 0.0 { (cur, dc, nxt, dn) } else { (nxt, dn, cur, dc) };
                let t = di / (di - dout);
                let x = pi + (po - pi) * t;
                out.push(x);
                cap.push(x);
            }
        }
        if out.len() >= 3 {
            faces.push(Face { plane: f.plane, verts: out });
        }
    }
    // The cap: the distinct points on the cutting plane, ordered counter-clockwise about its normal.
    let mut uniq: Vec<DVec3> = Vec::with_capacity(cap.len());
    for p in cap {
        if !uniq.iter().any(|q| q.distance_squared(p) < 1e-24) {
            uniq.push(p);
        }
    }
    if uniq.len() >= 3 {
        sort_ccw(&mut uniq, h.normal);
        faces.push(Face { plane: *h, verts: uniq });
    }
    if faces.len() < 4 {
        return Clip::Empty;
    }
    Clip::Part(Polytope::from_faces(faces))
}

/// Orders coplanar points of a convex polygon counter-clockwise about `normal` (angle about their centroid).
pub(crate) fn sort_ccw(points: &mut [DVec3], normal: DVec3) {
    let c = points.iter().copied().sum::<DVec3>() / points.len() as f64;
    let e1 = (normal.any_orthonormal_vector()).normalize();
    let e2 = normal.cross(e1);
    points.sort_by(|a, b| {
        let (da, db) = (*a - c, *b - c);
        let ta = da.dot(e2).atan2(da.dot(e1));
        let tb = db.dot(e2).atan2(db.dot(e1));
        ta.total_cmp(&tb)
    });
}

/// Volume of `p ∩ q` (m³): `p` clipped by every face plane of `q`.
pub(crate) fn intersection_volume(p: &Polytope, q: &Polytope) -> f64 {
    if !p.aabb_overlaps(q.min, q.max) {
        return 0.0;
    }
    let mut owned: Option<Polytope> = None;
    for f in &q.faces {
        match clip(owned.as_ref().unwrap_or(p), &f.plane) {
            Clip::All => {}
            Clip::Empty => return 0.0,
            Clip::Part(r) => owned = Some(r),
        }
    }
    owned.as_ref().unwrap_or(p).volume()
}

/// Appends to `out` disjoint convex pieces covering `k \ q` (pieces below [`VOLUME_EPS`] are dropped).
///
/// Peels `k` plane by plane: the part of what is left outside plane l of `q` is one piece, the rest goes on to
/// plane l+1; whatever is inside every plane of `q` is `k ∩ q` and is discarded.
pub(crate) fn subtract_into(k: Polytope, q: &Polytope, out: &mut Vec<Polytope>) {
    if !k.aabb_overlaps(q.min, q.max) {
        out.push(k);
        return;
    }
    let mut rest = k;
    for f in &q.faces {
        match clip(&rest, &f.plane.flipped()) {
            // `rest` lies outside this plane of q: all of it is outside q.
            Clip::All => {
                out.push(rest);
                return;
            }
            // `rest` lies inside this plane: nothing to peel here.
            Clip::Empty => {}
            Clip::Part(outside) => {
                if outside.volume() > VOLUME_EPS {
                    out.push(outside);
                }
                match clip(&rest, &f.plane) {
                    Clip::Part(inside) => rest = inside,
                    Clip::All => {}
                    Clip::Empty => return,
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(lo: DVec3, hi: DVec3) -> Polytope {
        let c = [
            DVec3::new(lo.x, lo.y, lo.z),
            DVec3::new(hi.x, lo.y, lo.z),
            DVec3::new(hi.x, hi.y, lo.z),
            DVec3::new(lo.x, hi.y, lo.z),
            DVec3::new(lo.x, lo.y, hi.z),
            DVec3::new(hi.x, lo.y, hi.z),
            DVec3::new(hi.x, hi.y, hi.z),
            DVec3::new(lo.x, hi.y, hi.z),
        ];
        let face = |idx: [usize; 4], n: DVec3| {
            let verts: Vec<DVec3> = idx.iter().map(|&i| c[i]).collect();
            Face { plane: HalfSpace { normal: n, offset: n.dot(verts[0]) }, verts }
        };
        Polytope::from_faces(vec![
            face([0, 3, 2, 1], -DVec3::Z),
            face([4, 5, 6, 7], DVec3::Z),
            face([0, 1, 5, 4], -DVec3::Y),
            face([3, 7, 6, 2], DVec3::Y),
            face([0, 4, 7, 3], -DVec3::X),
            face([1, 2, 6, 5], DVec3::X),
        ])
    }

    #[test]
    fn cube_volume_clip_and_subtract_are_exact() {
        let a = cube(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
        assert!((a.volume() - 6.0).abs() < 1e-12);
        // An oblique cut through the cube's centre halves it.
        let n = DVec3::new(1.0, 1.0, 1.0).normalize();
        let h = HalfSpace { normal: n, offset: n.dot(DVec3::new(0.5, 1.0, 1.5)) };
        let Clip::Part(half) = clip(&a, &h) else { panic!("expected a part") };
        assert!((half.volume() - 3.0).abs() < 1e-12, "{}", half.volume());
        let b = cube(DVec3::new(0.5, 0.5, 0.5), DVec3::new(2.0, 2.5, 3.5));
        assert!((intersection_volume(&a, &b) - 0.5 * 1.5 * 2.5).abs() < 1e-12);
        let mut pieces = Vec::new();
        subtract_into(a.clone(), &b, &mut pieces);
        let v: f64 = pieces.iter().map(Polytope::volume).sum();
        assert!((v - (6.0 - 1.875)).abs() < 1e-12, "{v}");
    }
}
