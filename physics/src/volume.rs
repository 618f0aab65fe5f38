//! The paper's penetration volume (Ready-to-React Table 12, spec §6.8): the volume, in cm³, of
//! (union of fighter A's bone prisms) ∩ (union of fighter B's bone prisms), frame by frame.
//!
//! # Method: exact convex decomposition
//!
//! Every prism is a convex polytope (the hull of its 6 rounded vertices, see [`crate::prisms`]). With
//! `A'_i = A_i \ (A_1 ∪ … ∪ A_{i−1})` and likewise `B'_j`, the sets `A'_i ∩ B'_j` are disjoint and their union
//! is `∪A ∩ ∪B`, so
//!
//! `vol(∪A ∩ ∪B) = Σ_i Σ_j vol(A'_i ∩ B'_j)`.
//!
//! Each `A'_i` is split into disjoint convex pieces by peeling `A_i` with the face planes of every earlier prism
//! that overlaps it (the part outside plane 1 of `A_m`, then the part inside plane 1 and outside plane 2, …; the
//! part inside all planes is dropped). The pieces of A and B are then intersected pairwise by clipping with the
//! other piece's face planes, and the volumes are summed by the divergence theorem. Only prisms whose bounding
//! box meets a bounding box of the other body take part: a prism that meets no prism of the other body changes
//! neither union's part of the intersection. The result is exact up to floating point (pieces under 1e-9 cm³ are
//! dropped as slivers), there is no grid and no tolerance to tune; the Python test checks it against
//! `trimesh.Trimesh.intersection` with manifold3d on 200 random frames.
//!
//! Cost: nothing for bodies whose boxes do not meet; for overlapping boxers it grows with the number of
//! overlapping prisms (the per-body decomposition yields tens of pieces, then pieces × pieces box tests and
//! clips). Measured with the `volume_cases` example (200 random overlapping frames, one core of a shared
//! 2-core machine, release build, prisms of both bodies included): mean 0.6 ms, median 0.4 ms, max 2.5 ms
//! per frame pair. It is meant to run on request (reports, evaluation), not every environment step.

use ringside_motion::Pose;
use serde::Serialize;

use crate::polytope::{aabb_overlap, intersection_volume, subtract_into, Polytope};
use crate::prisms::{BodyPrisms, GeometryError};

/// m³ → cm³.
pub const CM3_PER_M3: f64 = 1e6;

/// A frame penetrates when its volume exceeds this (cm³); the paper gives no threshold, so any overlap counts.
pub const DEFAULT_PENETRATION_THRESHOLD_CM3: f64 = 0.0;

/// Volume of (∪ prisms of `a`) ∩ (∪ prisms of `b`), m³.
pub fn intersection_volume_m3(a: &BodyPrisms, b: &BodyPrisms) -> f64 {
    if !aabb_overlap(a.aabb_min, a.aabb_max, b.aabb_min, b.aabb_max) {
        return 0.0;
    }
    let mut cand_a = vec![false; a.prisms.len()];
    let mut cand_b = vec![false; b.prisms.len()];
    for (i, pa) in a.prisms.iter().enumerate() {
        if pa.flat {
            continue;
        }
        for (j, pb) in b.prisms.iter().enumerate() {
            if !pb.flat && aabb_overlap(pa.aabb_min, pa.aabb_max, pb.aabb_min, pb.aabb_max) {
                cand_a[i] = true;
                cand_b[j] = true;
            }
        }
    }
    if !cand_a.iter().any(|&c| c) {
        return 0.0;
    }
    let pieces_a = disjoint_pieces(a, &cand_a);
    let pieces_b = disjoint_pieces(b, &cand_b);
    let mut total: f64 = 0.0;
    for p in &pieces_a {
        for q in &pieces_b {
            total += intersection_volume(p, q);
        }
    }
    total.max(0.0)
}

/// Volume of (∪ prisms of `a`) ∩ (∪ prisms of `b`), cm³: the paper's penetration volume.
pub fn intersection_volume_cm3(a: &BodyPrisms, b: &BodyPrisms) -> f64 {
    intersection_volume_m3(a, b) * CM3_PER_M3
}

/// Volume of the union of a body's prisms, m³ (overlaps at the joints counted once).
pub fn union_volume_m3(body: &BodyPrisms) -> f64 {
    let all: Vec<bool> = body.prisms.iter().map(|p| !p.flat).collect();
    disjoint_pieces(body, &all).iter().map(Polytope::volume).sum()
}

/// The penetration volume of two poses, cm³.
pub fn pose_intersection_volume_cm3(a: &Pose, b: &Pose) -> Result<f64, GeometryError> {
    let pa = BodyPrisms::from_positions(&a.positions, "fighter 0")?;
    let pb = BodyPrisms::from_positions(&b.positions, "fighter 1")?;
    Ok(intersection_volume_cm3(&pa, &pb))
}

/// The penetration volume of every frame of a two-fighter sequence, cm³.
pub fn penetration_volumes_cm3(fighter0: &[Pose], fighter1: &[Pose]) -> Result<Vec<f64>, GeometryError> {
    if fighter0.len() != fighter1.len() {
        return Err(GeometryError::LengthMismatch {
            what: "penetration volume".to_string(),
            a: fighter0.len(),
            b: fighter1.len(),
        });
    }
    fighter0
        .iter()
        .zip(fighter1)
        .enumerate()
        .map(|(t, (a, b))| {
            let pa = BodyPrisms::from_positions(&a.positions, &format!("fighter 0, frame {t}"))?;
            let pb = BodyPrisms::from_positions(&b.positions, &format!("fighter 1, frame {t}"))?;
            Ok(intersection_volume_cm3(&pa, &pb))
        })
        .collect()
}

/// Indices of the frames whose volume exceeds `threshold_cm3`.
pub fn penetration_frames(volumes_cm3: &[f64], threshold_cm3: f64) -> Vec<usize> {
    volumes_cm3.iter().enumerate().filter(|(_, &v)| v > threshold_cm3).map(|(t, _)| t).collect()
}

/// The paper's Table 12 figures over a sequence. The paper does not say whether the mean is over all frames
/// or over penetrating frames only, so both are given.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PenetrationVolumeSummary {
    /// Frames in the sequence.
    pub frames: usize,
    /// A frame penetrates when its volume exceeds this, cm³.
    pub threshold_cm3: f64,
    /// Frames with volume > threshold.
    pub penetrating_frames: usize,
    /// Mean penetration volume over all frames, cm³.
    pub mean_volume_cm3_all_frames: f64,
    /// `None` when no frame penetrates.
    pub mean_volume_cm3_penetrating_frames: Option<f64>,
    /// Largest penetration volume of a frame, cm³.
    pub max_volume_cm3: f64,
}

/// Summarises per-frame volumes (cm³).
pub fn summarize_penetration(volumes_cm3: &[f64], threshold_cm3: f64) -> PenetrationVolumeSummary {
    let pen = penetration_frames(volumes_cm3, threshold_cm3);
    let sum_all: f64 = volumes_cm3.iter().sum();
    let sum_pen: f64 = pen.iter().map(|&t| volumes_cm3[t]).sum();
    PenetrationVolumeSummary {
        frames: volumes_cm3.len(),
        threshold_cm3,
        penetrating_frames: pen.len(),
        mean_volume_cm3_all_frames: if volumes_cm3.is_empty() { 0.0 } else { sum_all / volumes_cm3.len() as f64 },
        mean_volume_cm3_penetrating_frames: (!pen.is_empty()).then(|| sum_pen / pen.len() as f64),
        max_volume_cm3: volumes_cm3.iter().copied().fold(0.0, f64::max),
    }
}

/// Disjoint convex pieces covering the union of the selected prisms of `body`.
fn disjoint_pieces(body: &BodyPrisms, selected: &[bool]) -> Vec<Polytope> {
    let polys: Vec<Polytope> = body
        .prisms
        .iter()
        .zip(selected)
        .filter(|(_, &s)| s)
        .filter_map(|(p, _)| p.polytope())
        .collect();
    let mut out = Vec::new();
    for (i, poly) in polys.iter().enumerate() {
        let mut pieces = vec![poly.clone()];
        for earlier in &polys[..i] {
            if !poly.aabb_overlaps(earlier.min, earlier.max) {
                continue;
            }
            let mut next = Vec::with_capacity(pieces.len() + 4);
            for piece in pieces.drain(..) {
                subtract_into(piece, earlier, &mut next);
            }
            pieces = next;
            if pieces.is_empty() {
                break;
            }
        }
        out.extend(pieces);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prisms::{ConvexPrism, PRISM_RADIUS_M};
    use glam::DVec3;

    fn body(segments: &[(DVec3, DVec3)]) -> BodyPrisms {
        BodyPrisms::from_prisms(segments.iter().map(|&(p, c)| ConvexPrism::from_segment(p, c)).collect())
    }

    /// Independent estimate: rays along y on an `h`-spaced grid in x–z, exact entry/exit per prism along each
    /// ray, union per body, intersection of the unions.
    fn ray_grid_volume_m3(a: &BodyPrisms, b: &BodyPrisms, h: f64) -> f64 {
        fn intervals(body: &BodyPrisms, x: f64, z: f64) -> Vec<(f64, f64)> {
            let mut iv = Vec::new();
            for pr in body.prisms.iter().filter(|p| !p.flat) {
                if x < pr.aabb_min.x || x > pr.aabb_max.x || z < pr.aabb_min.z || z > pr.aabb_max.z {
                    continue;
                }
                let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
                for hs in &pr.half_spaces {
                    // n·(x, y, z) <= o  →  n_y y <= o − n_x x − n_z z
                    let rhs = hs.offset - hs.normal.x * x - hs.normal.z * z;
                    if hs.normal.y.abs() < 1e-15 {
                        if rhs < 0.0 {
                            lo = f64::INFINITY;
                        }
                    } else if hs.normal.y > 0.0 {
                        hi = hi.min(rhs / hs.normal.y);
                    } else {
                        lo = lo.max(rhs / hs.normal.y);
                    }
                }
                if lo < hi {
                    iv.push((lo, hi));
                }
            }
            iv.sort_by(|p, q| p.0.total_cmp(&q.0));
            let mut merged: Vec<(f64, f64)> = Vec::new();
            for (l, r) in iv {
                match merged.last_mut() {
                    Some(last) if l <= last.1 => last.1 = last.1.max(r),
                    _ => merged.push((l, r)),
                }
            }
            merged
        }
        let lo = a.aabb_min.max(b.aabb_min);
        let hi = a.aabb_max.min(b.aabb_max);
        if lo.x >= hi.x || lo.z >= hi.z {
            return 0.0;
        }
        let nx = ((hi.x - lo.x) / h).ceil() as usize;
        let nz = ((hi.z - lo.z) / h).ceil() as usize;
        let mut total = 0.0;
        for ix in 0..nx {
            for iz in 0..nz {
                let (x, z) = (lo.x + (ix as f64 + 0.5) * h, lo.z + (iz as f64 + 0.5) * h);
                let ia = intervals(a, x, z);
                let ib = intervals(b, x, z);
                let (mut i, mut j) = (0, 0);
                while i < ia.len() && j < ib.len() {
                    let l = ia[i].0.max(ib[j].0);
                    let r = ia[i].1.min(ib[j].1);
                    if r > l {
                        total += (r - l) * h * h;
                    }
                    if ia[i].1 < ib[j].1 { i += 1 } else { j += 1 }
                }
            }
        }
        total
    }

    #[test]
    fn identical_aligned_prisms_give_the_prism_volume() {
        // A bone along y: the analytic volume (3√3/4)·r²·L, exact up to the 1 mm rounding (≈ −0.7% here).
        let (p, c) = (DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.5, 0.0));
        let a = body(&[(p, c)]);
        let analytic = 3.0 * 3f64.sqrt() / 4.0 * PRISM_RADIUS_M.powi(2) * 0.5 * CM3_PER_M3;
        let v = intersection_volume_cm3(&a, &a.clone());
        assert!((v / analytic - 1.0).abs() < 0.01, "{v} vs {analytic}");
        // And exactly the volume of the rounded hull: vertices (0, −5) and (±4.3, 2.5) cm in x–z.
        let rounded = 0.5 * 0.086 * 0.075 * 0.5 * CM3_PER_M3;
        assert!((v - rounded).abs() < 1e-9, "{v} vs {rounded}");
    }

    #[test]
    fn disjoint_bodies_have_zero_volume() {
        let a = body(&[(DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.5, 0.0))]);
        let b = body(&[(DVec3::new(0.2, 1.0, 0.0), DVec3::new(0.2, 1.5, 0.0))]);
        assert_eq!(intersection_volume_cm3(&a, &b), 0.0);
        // Boxes overlap but the prisms do not: a parallel prism diagonally beside the first one, across the
        // empty corner of its bounding box.
        let c = body(&[(DVec3::new(0.06, 1.0, -0.06), DVec3::new(0.06, 1.5, -0.06))]);
        assert!(aabb_overlap(a.aabb_min, a.aabb_max, c.aabb_min, c.aabb_max));
        assert_eq!(intersection_volume_cm3(&a, &c), 0.0);
        // Moved 2 cm towards it, they overlap.
        let d = body(&[(DVec3::new(0.04, 1.0, -0.04), DVec3::new(0.04, 1.5, -0.04))]);
        assert!(intersection_volume_cm3(&a, &d) > 0.1);
    }

    #[test]
    fn half_overlapping_shifted_prism_gives_the_analytic_volume() {
        // Same cross-section, shifted along the bone by half its length: half the prism volume.
        let (p, c) = (DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.4, 0.0));
        let a = body(&[(p, c)]);
        let b = body(&[(p + DVec3::Y * 0.2, c + DVec3::Y * 0.2)]);
        let full = intersection_volume_cm3(&a, &a.clone());
        let v = intersection_volume_cm3(&a, &b);
        assert!((v - 0.5 * full).abs() < 1e-9 * full, "{v} vs {}", 0.5 * full);
        // Shifted sideways along x by 2 cm: the cross-section overlap of the rounded triangle (vertices
        // (0, −5), (±4.3, 2.5) cm) with its copy moved by 2 cm, times the 40 cm length.
        let b = body(&[(p + DVec3::X * 0.02, c + DVec3::X * 0.02)]);
        // Overlap of two such triangles shifted along the base: a similar triangle scaled by (8.6 − 2)/8.6.
        let s: f64 = (0.086 - 0.02) / 0.086;
        let expect = 0.5 * 0.086 * 0.075 * s * s * 0.4 * CM3_PER_M3;
        let v = intersection_volume_cm3(&a, &b);
        assert!((v - expect).abs() < 1e-6 * expect, "{v} vs {expect}");
    }

    #[test]
    fn overlapping_prisms_of_one_body_count_once() {
        // A has two coincident copies of a prism plus a half-overlapping one; B is the first prism.
        let (p, c) = (DVec3::new(0.0, 1.0, 0.0), DVec3::new(0.0, 1.4, 0.0));
        let single = body(&[(p, c)]);
        let full = intersection_volume_cm3(&single, &single.clone());
        let a = body(&[(p, c), (p, c), (p + DVec3::Y * 0.2, c + DVec3::Y * 0.2)]);
        let v = intersection_volume_cm3(&a, &single);
        assert!((v - full).abs() < 1e-9 * full, "{v} vs {full}: the shared region counted more than once");
        let u = union_volume_m3(&a) * CM3_PER_M3;
        assert!((u - 1.5 * full).abs() < 1e-9 * full, "union {u} vs {}", 1.5 * full);
        // Both bodies doubled: still the single prism.
        let b = body(&[(p, c), (p, c)]);
        assert!((intersection_volume_cm3(&b, &b.clone()) - full).abs() < 1e-9 * full);
    }

    #[test]
    fn crossing_limbs_agree_with_an_independent_ray_grid() {
        // Two crossing "arms" through a "torso" of three prisms meeting at a joint, against a crossing pair.
        let chest = DVec3::new(0.0, 1.3, 0.0);
        let a = body(&[
            (DVec3::new(0.0, 1.0, 0.0), chest),
            (chest, DVec3::new(0.18, 1.35, 0.02)),
            (chest, DVec3::new(-0.18, 1.35, -0.01)),
            (DVec3::new(0.18, 1.35, 0.02), DVec3::new(0.2, 1.1, 0.25)),
        ]);
        let b = body(&[
            (DVec3::new(0.03, 1.25, 0.4), DVec3::new(0.01, 1.28, -0.2)),
            (DVec3::new(0.3, 1.2, 0.2), DVec3::new(-0.1, 1.33, 0.05)),
            (DVec3::new(0.3, 1.2, 0.2), DVec3::new(0.35, 1.5, 0.2)),
        ]);
        let exact = intersection_volume_m3(&a, &b);
        let grid = ray_grid_volume_m3(&a, &b, 0.0005);
        assert!(exact > 20e-6, "the case must overlap substantially: {exact}");
        assert!((exact - grid).abs() < 0.005 * exact, "exact {} cm³ vs ray grid {} cm³", exact * 1e6, grid * 1e6);
        // Symmetric in its arguments.
        assert!((intersection_volume_m3(&b, &a) - exact).abs() < 1e-12);
        // The union of A against itself is A's union volume.
        assert!((intersection_volume_m3(&a, &a.clone()) - union_volume_m3(&a)).abs() < 1e-12);
    }

    #[test]
    fn a_whole_body_against_itself_gives_its_union_volume() {
        // Coincident and exactly parallel faces everywhere: the decomposition must stay exact and finite.
        let mut pose = Pose::default();
        let rel = [
            (0.0, 0.95, 0.0), (0.0, 1.05, 0.01), (0.0, 1.25, 0.02), (0.0, 1.47, 0.0), (0.0, 1.6, 0.02),
            (0.05, 1.42, 0.0), (0.18, 1.42, 0.0), (0.21, 1.2, 0.2), (0.1, 1.4, 0.35),
            (-0.05, 1.42, 0.0), (-0.18, 1.42, 0.0), (-0.2, 1.15, 0.1), (-0.1, 1.38, 0.15),
            (0.09, 0.9, 0.0), (0.1, 0.5, 0.05), (0.09, 0.08, 0.0), (0.09, 0.02, 0.12),
            (-0.09, 0.9, 0.0), (-0.1, 0.5, -0.05), (-0.09, 0.08, -0.1), (-0.09, 0.02, 0.02),
        ];
        for (j, &(x, y, z)) in rel.iter().enumerate() {
            pose.positions[j] = DVec3::new(x, y, z);
        }
        let a = BodyPrisms::from_pose(&pose).unwrap();
        let union = union_volume_m3(&a);
        let sum: f64 = a.prisms.iter().map(|p| p.volume_m3()).sum();
        assert!(union < sum && union > 0.7 * sum, "union {union} vs sum of prisms {sum}");
        let v = intersection_volume_m3(&a, &a.clone());
        assert!((v - union).abs() < 1e-9 * union, "{v} vs {union}");
        // Shifted by exactly 1 mm (the rounding grid): every face moves parallel to itself.
        let b = BodyPrisms::from_pose(&pose.translated(DVec3::new(0.001, 0.0, 0.0))).unwrap();
        let w = intersection_volume_m3(&a, &b);
        assert!(w.is_finite() && w < union && w > 0.8 * union, "{w} vs {union}");
        assert!((ray_grid_volume_m3(&a, &b, 0.0005) - w).abs() < 0.01 * w);
    }

    #[test]
    fn sequence_helpers_count_and_summarise() {
        let v = [0.0, 3.0, 0.0, 1.0, 0.2];
        assert_eq!(penetration_frames(&v, 0.0), vec![1, 3, 4]);
        assert_eq!(penetration_frames(&v, 0.5), vec![1, 3]);
        let s = summarize_penetration(&v, 0.0);
        assert_eq!(s.penetrating_frames, 3);
        assert!((s.mean_volume_cm3_all_frames - 4.2 / 5.0).abs() < 1e-12);
        assert!((s.mean_volume_cm3_penetrating_frames.unwrap() - 1.4).abs() < 1e-12);
        assert_eq!(s.max_volume_cm3, 3.0);
        assert_eq!(summarize_penetration(&[0.0, 0.0], 0.0).mean_volume_cm3_penetrating_frames, None);
        let e = penetration_volumes_cm3(&[Pose::default()], &[]).unwrap_err();
        assert!(matches!(e, GeometryError::LengthMismatch { a: 1, b: 0, .. }));
    }
}
