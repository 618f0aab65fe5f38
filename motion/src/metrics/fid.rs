//! FID: the hand-crafted per-frame, per-transition and per-clip features and the Fréchet distance
//! (spec §6.1).
//!
//! Every feature is expressed in the character root frame ([`root_frames`], spec §2.1) of the agent, so it is
//! invariant to where the scene is on the floor and which way it faces. A feature set is one row per frame
//! (or per clip centre); callers concatenate the rows of every test sequence before [`frechet_distance`].

use glam::DMat3;
use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::quality::check_same_length;
use crate::error::{MotionError, Result};
use crate::pose::Pose;
use crate::root::{root_frames, RootFrame};
use crate::rotation::to_6d;
use crate::skeleton::J;

/// Per-frame feature size: 21 joints × 6D rotation.
pub const PERFRAME_DIM: usize = J * 6;
/// Per-transition feature size: 21 joints × velocity.
pub const PERTRANS_DIM: usize = J * 3;
/// Per-clip window half-width in frames: centres run over [15, T − 15).
pub const PERCLIP_HALF_WINDOW: usize = 15;
/// Per-clip frame offsets from the centre (the centre itself is left out), in feature order.
pub const PERCLIP_OFFSETS: [isize; 6] = [-15, -10, -5, 5, 10, 15];
/// Per-clip feature size: 6 offsets × 21 joints × a 3×3 matrix.
pub const PERCLIP_DIM: usize = PERCLIP_OFFSETS.len() * J * 9;

/// Rows of `poses` expressed in `roots` (one root per frame): 6D of R_root(i)ᵀ·R_j(i), joints in order.
fn perframe_in(roots: &[RootFrame], poses: &[Pose]) -> Vec<Vec<f64>> {
    roots
        .iter()
        .zip(poses)
        .map(|(root, pose)| {
            let rt = root.rotation.transpose();
            let mut row = Vec::with_capacity(PERFRAME_DIM);
            for rot in &pose.rotations {
                row.extend_from_slice(&to_6d(&(rt * *rot)));
            }
            row
        })
        .collect()
}

/// Rows for frames 1..T: R_root(i)ᵀ·(p_j(i) − p_j(i−1))·fps, joints in order, (x, y, z) each.
fn pertrans_in(roots: &[RootFrame], poses: &[Pose], fps: f64) -> Vec<Vec<f64>> {
    (1..poses.len())
        .map(|i| {
            let rt = roots[i].rotation.transpose();
            let mut row = Vec::with_capacity(PERTRANS_DIM);
            for j in 0..J {
                let v = rt * ((poses[i].positions[j] - poses[i - 1].positions[j]) * fps);
                row.extend_from_slice(&[v.x, v.y, v.z]);
            }
            row
        })
        .collect()
}

/// Pushes the 3×3 matrix `m` row-major: m₀₀, m₀₁, m₀₂, m₁₀, …
fn push_row_major(row: &mut Vec<f64>, m: &DMat3) {
    for r in 0..3 {
        let v = m.row(r);
        row.extend_from_slice(&[v.x, v.y, v.z]);
    }
}

/// Rows for centres c in [15, T − 15): R_root(c)ᵀ·R_j(c + off), offset-major, then joint, then row-major.
fn perclip_in(roots: &[RootFrame], poses: &[Pose]) -> Vec<Vec<f64>> {
    let t = poses.len();
    if t <= 2 * PERCLIP_HALF_WINDOW {
        return Vec::new();
    }
    (PERCLIP_HALF_WINDOW..t - PERCLIP_HALF_WINDOW)
        .map(|c| {
            let rt = roots[c].rotation.transpose();
            let mut row = Vec::with_capacity(PERCLIP_DIM);
            for off in PERCLIP_OFFSETS {
                let f = (c as isize + off) as usize;
                for rot in &poses[f].rotations {
                    push_row_major(&mut row, &(rt * *rot));
                }
            }
            row
        })
        .collect()
}

fn concat_rows(a: Vec<Vec<f64>>, b: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    a.into_iter()
        .zip(b)
        .map(|(mut x, y)| {
            x.extend(y);
            x
        })
        .collect()
}

/// Per-frame FID feature, one row of [`PERFRAME_DIM`] = 126 per frame: for each joint j in order, the 6D
/// (first two rows, spec §2.2) of R_root(i)ᵀ·R_j(i). Also the feature of [`apd`](super::apd).
pub fn perframe_feature(poses: &[Pose]) -> Vec<Vec<f64>> {
    perframe_in(&root_frames(poses), poses)
}

/// Per-transition FID feature, one row of [`PERTRANS_DIM`] = 63 per frame **from frame 1 on** (T − 1 rows):
/// for each joint, R_root(i)ᵀ·v_j(i) in m/s with v_j(i) = (p_j(i) − p_j(i−1))·fps, the backward difference.
/// Velocities are only rotated, not made relative to the root's motion.
///
/// The reference computes the velocity on the 120-fps data before cutting its first frames, so every row
/// it keeps has a true backward difference; dropping frame 0 (which has none) is the equivalent here.
pub fn pertrans_feature(poses: &[Pose], fps: f64) -> Vec<Vec<f64>> {
    pertrans_in(&root_frames(poses), poses, fps)
}

/// Per-clip FID feature, one row of [`PERCLIP_DIM`] = 1134 per centre c in [15, T − 15) (T − 30 rows, none
/// when T ≤ 30): for each offset in [`PERCLIP_OFFSETS`], each joint j, the 9 entries of
/// R_root(c)ᵀ·R_j(c + offset) in row-major order (m₀₀, m₀₁, m₀₂, m₁₀, …; numpy's C-order flattening).
/// The element at (offset index k, joint j, row r, column q) is at `(k·21 + j)·9 + 3r + q`.
pub fn perclip_feature(poses: &[Pose]) -> Vec<Vec<f64>> {
    perclip_in(&root_frames(poses), poses)
}

/// Two-agent per-frame feature, 252 per frame: the agent's [`perframe_feature`], then the opponent's joint
/// rotations in the **agent's** root frame, 6D of R_root_agent(i)ᵀ·R_oppo_j(i).
pub fn twoagent_perframe_feature(agent: &[Pose], oppo: &[Pose]) -> Result<Vec<Vec<f64>>> {
    check_same_length(agent.len(), oppo.len(), "two-agent per-frame feature")?;
    let roots = root_frames(agent);
    Ok(concat_rows(perframe_in(&roots, agent), perframe_in(&roots, oppo)))
}

/// Two-agent per-transition feature, 126 per frame from frame 1 on: the agent's [`pertrans_feature`], then the
/// opponent's joint velocities rotated into the agent's root frame, R_root_agent(i)ᵀ·v_oppo_j(i).
pub fn twoagent_pertrans_feature(agent: &[Pose], oppo: &[Pose], fps: f64) -> Result<Vec<Vec<f64>>> {
    check_same_length(agent.len(), oppo.len(), "two-agent per-transition feature")?;
    let roots = root_frames(agent);
    Ok(concat_rows(pertrans_in(&roots, agent, fps), pertrans_in(&roots, oppo, fps)))
}

/// Two-agent per-clip feature, 2268 per centre: the agent's [`perclip_feature`], then the same block for the
/// opponent's joints relative to the agent's root at the centre, R_root_agent(c)ᵀ·R_oppo_j(c + offset).
pub fn twoagent_perclip_feature(agent: &[Pose], oppo: &[Pose]) -> Result<Vec<Vec<f64>>> {
    check_same_length(agent.len(), oppo.len(), "two-agent per-clip feature")?;
    let roots = root_frames(agent);
    Ok(concat_rows(perclip_in(&roots, agent), perclip_in(&roots, oppo)))
}

/// Mean and covariance of a feature set, as `np.mean(axis=0)` and `np.cov(rowvar=False)` (unbiased, N − 1).
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureStats {
    /// Per-dimension mean of the rows.
    pub mean: DVector<f64>,
    /// Covariance of the dimensions, unbiased (divides by N − 1).
    pub cov: DMatrix<f64>,
    /// Number of rows the statistics were computed from.
    pub count: usize,
}

impl FeatureStats {
    /// Statistics of `features` (one row per sample). Errors on fewer than 2 rows, rows of different or zero
    /// length, or non-finite values. Memory is O(D²): rows are accumulated in chunks.
    pub fn from_features(features: &[Vec<f64>]) -> Result<Self> {
        let (mean, d) = checked_mean(features)?;
        let n = features.len();
        const CHUNK: usize = 512;
        let mut cov = DMatrix::<f64>::zeros(d, d);
        for chunk in features.chunks(CHUNK) {
            // Centred rows as columns: a d × rows matrix, then cov += X·Xᵀ.
            let x = DMatrix::from_fn(d, chunk.len(), |r, c| chunk[c][r] - mean[r]);
            cov.gemm(1.0, &x, &x.transpose(), 1.0);
        }
        cov /= (n - 1) as f64;
        let cov = (&cov + cov.transpose()) * 0.5;
        Ok(FeatureStats { mean, cov, count: n })
    }
}

/// The mean of a feature set and its row length, after the checks of [`FeatureStats::from_features`].
fn checked_mean(features: &[Vec<f64>]) -> Result<(DVector<f64>, usize)> {
    let invalid = |reason: String| MotionError::Invalid { what: "FID features".into(), reason };
    let n = features.len();
    if n < 2 {
        return Err(invalid(format!("needs at least 2 samples, got {n}")));
    }
    let d = features[0].len();
    if d == 0 {
        return Err(invalid("features are empty".into()));
    }
    let mut mean = DVector::<f64>::zeros(d);
    for (i, row) in features.iter().enumerate() {
        if row.len() != d {
            return Err(invalid(format!("row {i} has {} values, row 0 has {d}", row.len())));
        }
        if let Some(k) = row.iter().position(|v| !v.is_finite()) {
            return Err(MotionError::NonFinite { what: "FID features".into(), field: format!("row {i}, value {k}") });
        }
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v;
        }
    }
    mean /= n as f64;
    Ok((mean, d))
}

/// Fréchet distance between two feature sets (one row per sample; spec §6.1):
/// ‖μ₁ − μ₂‖² + Tr(Σ₁ + Σ₂ − 2(Σ₁Σ₂)^{1/2}) with unbiased covariances.
///
/// Errors ([`MotionError::Invalid`]) on fewer than 2 rows in either set or mismatched feature sizes. When both
/// sets have at least D rows the cost is O(N·D² + D³) (see [`frechet_distance_stats`]); when one has fewer rows
/// than D its covariance has rank below D, and the distance is computed from the centred rows instead, in
/// O(N₁·N₂·D + min(N)²·max(N)) (see [`frechet_distance_rows`]): the same value, without D × D decompositions.
pub fn frechet_distance(feats_a: &[Vec<f64>], feats_b: &[Vec<f64>]) -> Result<f64> {
    let d = feats_a.first().map_or(0, Vec::len);
    if feats_a.len().min(feats_b.len()) < d {
        if let Some(fd) = frechet_distance_rows(feats_a, feats_b)? {
            return Ok(fd);
        }
    }
    let a = FeatureStats::from_features(feats_a)?;
    let b = FeatureStats::from_features(feats_b)?;
    frechet_distance_stats(&a, &b)
}

/// The Fréchet distance of one reference set (the data) to each of several sets (samples of a model), the
/// reference's covariance decomposed once instead of once per set: element k is
/// `frechet_distance(reference, others[k])`, up to rounding.
pub fn frechet_distances(reference: &[Vec<f64>], others: &[&[Vec<f64>]]) -> Result<Vec<f64>> {
    let d = reference.first().map_or(0, Vec::len);
    if others.iter().any(|o| reference.len().min(o.len()) < d) {
        return others.iter().map(|o| frechet_distance(reference, o)).collect();
    }
    let a = FeatureStats::from_features(reference)?;
    let factor = SqrtFactor::of(&a.cov);
    others
        .iter()
        .map(|o| {
            let b = FeatureStats::from_features(o)?;
            check_same_dims(&a, &b)?;
            match factor.as_ref().and_then(|f| f.trace_sqrt_product(&b.cov)) {
                Some(tr) => Ok(distance_from_parts(&a, &b, tr)),
                None => frechet_distance_stats(&a, &b),
            }
        })
        .collect()
}

/// Fréchet distance from precomputed statistics (e.g. GT statistics reused across evaluations).
///
/// Tr((Σ₁Σ₂)^{1/2}) is computed as Σ √max(λ, 0) over the eigenvalues λ of S·Σ₂·S, where S = Σ₁^{1/2} is the
/// symmetric PSD square root (eigenvalues of Σ₁ clamped at 0). S·Σ₂·S is similar to Σ₁Σ₂, so for PSD
/// covariances this equals the trace of the reference's `scipy.linalg.sqrtm(Σ₁Σ₂)`, with no imaginary part
/// to drop. As in the reference, if that fails (non-convergence or a non-finite result) it is retried with
/// 1e-6·I added to both covariances, while Tr(Σ₁) + Tr(Σ₂) keep the unshifted matrices.
pub fn frechet_distance_stats(a: &FeatureStats, b: &FeatureStats) -> Result<f64> {
    check_same_dims(a, b)?;
    let d = a.mean.len();
    let tr_sqrt = match SqrtFactor::of(&a.cov).and_then(|f| f.trace_sqrt_product(&b.cov)) {
        Some(t) => t,
        None => {
            let offset = DMatrix::<f64>::identity(d, d) * 1e-6;
            SqrtFactor::of(&(&a.cov + &offset))
                .and_then(|f| f.trace_sqrt_product(&(&b.cov + &offset)))
                .ok_or_else(|| MotionError::Invalid {
                    what: "Fréchet distance".into(),
                    reason: "the covariance square root did not converge or is not finite".into(),
                })?
        }
    };
    Ok(distance_from_parts(a, b, tr_sqrt))
}

/// Fréchet distance from the centred rows, for sets with fewer rows than features. With X₁, X₂ the centred
/// rows (N × D) and Σᵢ = XᵢᵀXᵢ/(Nᵢ − 1), the nonzero eigenvalues of Σ₁Σ₂ are those of (X₁X₂ᵀ)(X₁X₂ᵀ)ᵀ/((N₁ − 1)(N₂ − 1)),
/// so Tr((Σ₁Σ₂)^{1/2}) is the sum of the singular values of X₁X₂ᵀ/√((N₁ − 1)(N₂ − 1)), and Tr(Σᵢ) = ‖Xᵢ‖²/(Nᵢ − 1).
/// The same errors as [`frechet_distance`]; `Ok(None)` when the SVD does not converge (the caller falls back).
pub fn frechet_distance_rows(feats_a: &[Vec<f64>], feats_b: &[Vec<f64>]) -> Result<Option<f64>> {
    let (ma, xa) = centred_rows(feats_a)?;
    let (mb, xb) = centred_rows(feats_b)?;
    if ma.len() != mb.len() {
        return Err(sizes_differ(ma.len(), mb.len()));
    }
    let (na, nb) = ((xa.nrows() - 1) as f64, (xb.nrows() - 1) as f64);
    let cross = (&xa * xb.transpose()) / (na * nb).sqrt();
    let max_iter = 1000 + 100 * cross.nrows().max(cross.ncols());
    let Some(svd) = nalgebra::SVD::try_new(cross, false, false, f64::EPSILON, max_iter) else {
        return Ok(None);
    };
    let tr_sqrt: f64 = svd.singular_values.iter().sum();
    let diff = &ma - &mb;
    let fd = diff.dot(&diff) + xa.norm_squared() / na + xb.norm_squared() / nb - 2.0 * tr_sqrt;
    Ok(fd.is_finite().then_some(fd))
}

fn check_same_dims(a: &FeatureStats, b: &FeatureStats) -> Result<()> {
    let d = a.mean.len();
    if b.mean.len() != d || a.cov.shape() != (d, d) || b.cov.shape() != (d, d) {
        return Err(sizes_differ(d, b.mean.len()));
    }
    Ok(())
}

fn sizes_differ(a: usize, b: usize) -> MotionError {
    MotionError::Invalid { what: "Fréchet distance".into(), reason: format!("feature sizes differ: {a} and {b}") }
}

fn distance_from_parts(a: &FeatureStats, b: &FeatureStats, tr_sqrt: f64) -> f64 {
    let diff = &a.mean - &b.mean;
    diff.dot(&diff) + a.cov.trace() + b.cov.trace() - 2.0 * tr_sqrt
}

/// The mean and the centred rows (N × D) of a feature set, checked as [`FeatureStats::from_features`] checks.
fn centred_rows(features: &[Vec<f64>]) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let (mean, d) = checked_mean(features)?;
    let x = DMatrix::from_fn(features.len(), d, |r, c| features[r][c] - mean[c]);
    Ok((mean, x))
}

/// B = V·diag(√max(λ, 0)) of a symmetric PSD Σ₁ = V·diag(λ)·Vᵀ, so that Σ₁^{1/2} = B·Vᵀ.
struct SqrtFactor(DMatrix<f64>);

impl SqrtFactor {
    /// `None` when the eigen-decomposition fails or Σ₁ is not finite.
    fn of(s1: &DMatrix<f64>) -> Option<Self> {
        if !s1.iter().all(|v| v.is_finite()) {
            return None;
        }
        let max_iter = 1000 + 100 * s1.nrows();
        let e1 = SymmetricEigen::try_new(s1.clone(), f64::EPSILON, max_iter)?;
        let mut b = e1.eigenvectors;
        for (k, mut col) in b.column_iter_mut().enumerate() {
            col *= e1.eigenvalues[k].max(0.0).sqrt();
        }
        Some(SqrtFactor(b))
    }

    /// Tr((Σ₁Σ₂)^{1/2}): Bᵀ·Σ₂·B = Vᵀ·(Σ₁^{1/2}Σ₂Σ₁^{1/2})·V has the eigenvalues of Σ₁Σ₂, and only those are
    /// needed (no eigenvectors). `None` when Σ₂ or the result is not finite.
    fn trace_sqrt_product(&self, s2: &DMatrix<f64>) -> Option<f64> {
        if !s2.iter().all(|v| v.is_finite()) {
            return None;
        }
        let b = &self.0;
        let m = b.tr_mul(&(s2 * b));
        let m = (&m + m.transpose()) * 0.5;
        if !m.iter().all(|v| v.is_finite()) {
            return None;
        }
        // Finite input, and with no iteration cap the symmetric QR of nalgebra returns (it cannot give None).
        let tr: f64 = m.symmetric_eigenvalues().iter().map(|l| l.max(0.0).sqrt()).sum();
        tr.is_finite().then_some(tr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_poses::{bent_pose, t_pose_at, yawed};
    use glam::DVec3;
    use std::f64::consts::{FRAC_PI_2, PI};

    /// Deterministic pseudo-random numbers in [−1, 1) (xorshift64*).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            let x = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
            (x >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
        /// `n` rows of `d` correlated values: a random linear map of uniform noise.
        fn rows(&mut self, n: usize, d: usize) -> Vec<Vec<f64>> {
            let mix: Vec<Vec<f64>> = (0..d).map(|_| (0..d).map(|_| self.next()).collect()).collect();
            (0..n)
                .map(|_| {
                    let z: Vec<f64> = (0..d).map(|_| self.next()).collect();
                    (0..d).map(|r| (0..d).map(|c| mix[r][c] * z[c]).sum()).collect()
                })
                .collect()
        }
    }

    /// A moving, turning, bending sequence of `t` frames.
    fn motion(t: usize) -> Vec<Pose> {
        (0..t)
            .map(|i| {
                let s = i as f64 / 30.0;
                let mut p = bent_pose();
                p.rotations[8] = DMat3::from_rotation_x(s) * p.rotations[8];
                yawed(&p, 0.4 * s, DVec3::new(0.5 * s, 0.0, 0.2 * s * s))
            })
            .collect()
    }

    fn max_abs_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        assert_eq!(a.len(), b.len());
        a.iter().zip(b).flat_map(|(x, y)| x.iter().zip(y).map(|(u, v)| (u - v).abs())).fold(0.0, f64::max)
    }

    #[test]
    fn feature_dims() {
        let a = motion(40);
        let b: Vec<Pose> = motion(40).iter().map(|p| yawed(p, PI, DVec3::new(0.0, 0.0, 2.0))).collect();
        let check = |rows: Vec<Vec<f64>>, n: usize, d: usize| {
            assert_eq!(rows.len(), n);
            assert!(rows.iter().all(|r| r.len() == d));
        };
        check(perframe_feature(&a), 40, 126);
        check(pertrans_feature(&a, 30.0), 39, 63);
        check(perclip_feature(&a), 10, 1134);
        check(twoagent_perframe_feature(&a, &b).unwrap(), 40, 252);
        check(twoagent_pertrans_feature(&a, &b, 30.0).unwrap(), 39, 126);
        check(twoagent_perclip_feature(&a, &b).unwrap(), 10, 2268);
        assert_eq!((PERFRAME_DIM, PERTRANS_DIM, PERCLIP_DIM), (126, 63, 1134));
        assert!(perclip_feature(&a[..30]).is_empty());
        assert_eq!(perclip_feature(&a[..31]).len(), 1);
        assert!(pertrans_feature(&a[..1], 30.0).is_empty());
        assert!(twoagent_perframe_feature(&a, &b[..39]).is_err());
    }

    #[test]
    fn t_pose_per_frame_feature_is_identity_6d() {
        let f = perframe_feature(&[t_pose_at(0.0, 0.0), yawed(&t_pose_at(1.0, 2.0), 2.0, DVec3::ZERO)]);
        for row in &f {
            for j in 0..J {
                let six = &row[6 * j..6 * j + 6];
                for (v, e) in six.iter().zip([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) {
                    assert!((v - e).abs() < 1e-12, "joint {j}: {six:?}");
                }
            }
        }
    }

    #[test]
    fn features_are_invariant_to_a_rigid_yaw_of_the_scene() {
        let a = motion(36);
        let b: Vec<Pose> = a.iter().map(|p| yawed(&p.translated(DVec3::new(0.3, 0.0, 0.0)), 2.5, DVec3::Z)).collect();
        let move_scene =
            |s: &[Pose]| -> Vec<Pose> { s.iter().map(|p| yawed(p, 1.3, DVec3::new(4.0, 0.0, -3.0))).collect() };
        let (ra, rb) = (move_scene(&a), move_scene(&b));
        let tol = 1e-9;
        // The per-frame feature must not be trivially constant for this to mean anything.
        assert!(max_abs_diff(&perframe_feature(&a)[..1], &perframe_feature(&a)[35..]) > 0.1);
        assert!(max_abs_diff(&perframe_feature(&a), &perframe_feature(&ra)) < tol);
        assert!(max_abs_diff(&pertrans_feature(&a, 30.0), &pertrans_feature(&ra, 30.0)) < tol);
        assert!(max_abs_diff(&perclip_feature(&a), &perclip_feature(&ra)) < tol);
        assert!(
            max_abs_diff(&twoagent_perframe_feature(&a, &b).unwrap(), &twoagent_perframe_feature(&ra, &rb).unwrap())
                < tol
        );
        assert!(
            max_abs_diff(
                &twoagent_pertrans_feature(&a, &b, 30.0).unwrap(),
                &twoagent_pertrans_feature(&ra, &rb, 30.0).unwrap()
            ) < tol
        );
        assert!(
            max_abs_diff(&twoagent_perclip_feature(&a, &b).unwrap(), &twoagent_perclip_feature(&ra, &rb).unwrap())
                < tol
        );
        // The first half of a two-agent feature is the agent's own feature.
        let two = twoagent_perframe_feature(&a, &b).unwrap();
        let own = perframe_feature(&a);
        let halves: Vec<Vec<f64>> = two.iter().map(|r| r[..126].to_vec()).collect();
        assert_eq!(halves, own);
    }

    #[test]
    fn opponent_is_expressed_in_the_agents_root_frame() {
        // Agent faces +x (a 90° yaw); the opponent faces it from 2 m ahead (yaw −90°).
        let agent = vec![yawed(&t_pose_at(0.0, 0.0), FRAC_PI_2, DVec3::ZERO); 3];
        let oppo = vec![yawed(&t_pose_at(0.0, 0.0), -FRAC_PI_2, DVec3::new(2.0, 0.0, 0.0)); 3];
        let f = twoagent_perframe_feature(&agent, &oppo).unwrap();
        // Opponent relative to the agent: a 180° yaw, rows (−1, 0, 0), (0, 1, 0).
        for j in 0..J {
            let six = &f[1][126 + 6 * j..126 + 6 * j + 6];
            for (v, e) in six.iter().zip([-1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) {
                assert!((v - e).abs() < 1e-12, "joint {j}: {six:?}");
            }
        }
        // Per-clip: the same rotation as a row-major 3×3, diag(−1, 1, −1).
        let agent40 = vec![agent[0]; 40];
        let oppo40 = vec![oppo[0]; 40];
        let c = twoagent_perclip_feature(&agent40, &oppo40).unwrap();
        let m = &c[0][1134 + 9 * 7..1134 + 9 * 8];
        for (v, e) in m.iter().zip([-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0]) {
            assert!((v - e).abs() < 1e-12, "{m:?}");
        }
    }

    #[test]
    fn per_trans_velocity_is_rotated_into_the_root_frame() {
        let fps = 30.0;
        // Agent faces +x and walks forward at 2 m/s; opponent walks along +z at 1 m/s.
        let agent: Vec<Pose> = (0..5)
            .map(|i| yawed(&t_pose_at(0.0, 0.0), FRAC_PI_2, DVec3::new(2.0 * i as f64 / fps, 0.0, 0.0)))
            .collect();
        let oppo: Vec<Pose> = (0..5).map(|i| t_pose_at(3.0, i as f64 / fps)).collect();
        let f = twoagent_pertrans_feature(&agent, &oppo, fps).unwrap();
        assert_eq!(f.len(), 4);
        for row in &f {
            for j in 0..J {
                // Agent: forward (+z local) at 2 m/s. Opponent's world +z is the agent's right (−x local).
                let own = DVec3::new(row[3 * j], row[3 * j + 1], row[3 * j + 2]);
                let opp = DVec3::new(row[63 + 3 * j], row[63 + 3 * j + 1], row[63 + 3 * j + 2]);
                assert!((own - DVec3::new(0.0, 0.0, 2.0)).length() < 1e-9, "{own:?}");
                assert!((opp - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-9, "{opp:?}");
            }
        }
        // fps scales the unit: the same frames read at 60 fps are twice as fast.
        let f60 = pertrans_feature(&agent, 60.0);
        assert!((f60[0][2] - 4.0).abs() < 1e-9);
    }

    #[test]
    fn per_clip_layout_is_offset_joint_row_major_and_skips_the_centre() {
        let mut poses = vec![t_pose_at(0.0, 0.0); 41];
        // Joint 8 rotated 90° about z at frame 25 only: rows (0, −1, 0), (1, 0, 0), (0, 0, 1).
        poses[25].rotations[8] = DMat3::from_rotation_z(FRAC_PI_2);
        let f = perclip_feature(&poses);
        let rz = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let id = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
        for (row_idx, row) in f.iter().enumerate() {
            let c = row_idx + 15;
            for (k, off) in PERCLIP_OFFSETS.iter().enumerate() {
                for j in 0..J {
                    let base = (k * J + j) * 9;
                    let got = &row[base..base + 9];
                    let hit = j == 8 && c as isize + off == 25;
                    let want = if hit { rz } else { id };
                    for (g, w) in got.iter().zip(want) {
                        assert!((g - w).abs() < 1e-12, "centre {c}, offset {off}, joint {j}: {got:?}");
                    }
                }
            }
        }
        // Centre 25 sees frames 10, 15, 20, 30, 35, 40: the rotated frame is never its own entry.
        assert_eq!(f.len(), 11);
        assert!(f[10].iter().zip(id.iter().cycle()).all(|(g, w)| (g - w).abs() < 1e-12));
    }

    #[test]
    fn frechet_of_identical_sets_is_zero() {
        let mut rng = Rng(7);
        let a = rng.rows(300, 6);
        let fd = frechet_distance(&a, &a).unwrap();
        assert!(fd.abs() < 1e-8, "{fd}");
        // Rank-deficient covariance (fewer samples than dimensions) stays finite and close to 0.
        let few = rng.rows(3, 8);
        let fd = frechet_distance(&few, &few).unwrap();
        assert!(fd.abs() < 1e-6, "{fd}");
    }

    #[test]
    fn frechet_of_shifted_sets_is_squared_shift() {
        let mut rng = Rng(11);
        let a = rng.rows(250, 5);
        let shift = [0.5, -1.0, 2.0, 0.0, 0.25];
        let b: Vec<Vec<f64>> = a.iter().map(|r| r.iter().zip(shift).map(|(x, s)| x + s).collect()).collect();
        let expect: f64 = shift.iter().map(|s| s * s).sum();
        let fd = frechet_distance(&a, &b).unwrap();
        assert!((fd - expect).abs() < 1e-8, "{fd} vs {expect}");
    }

    #[test]
    fn frechet_matches_the_one_dimensional_formula() {
        let mut rng = Rng(3);
        let a: Vec<Vec<f64>> = (0..200).map(|_| vec![rng.next()]).collect();
        let b: Vec<Vec<f64>> = (0..150).map(|_| vec![3.0 * rng.next() + 0.7]).collect();
        let stats = |x: &[Vec<f64>]| {
            let n = x.len() as f64;
            let m = x.iter().map(|r| r[0]).sum::<f64>() / n;
            let v = x.iter().map(|r| (r[0] - m).powi(2)).sum::<f64>() / (n - 1.0);
            (m, v)
        };
        let ((m1, v1), (m2, v2)) = (stats(&a), stats(&b));
        let expect = (m1 - m2).powi(2) + v1 + v2 - 2.0 * (v1 * v2).sqrt();
        let fd = frechet_distance(&a, &b).unwrap();
        assert!((fd - expect).abs() < 1e-10, "{fd} vs {expect}");
        assert!(expect > 0.5);
    }

    #[test]
    fn frechet_matches_the_two_by_two_closed_form_for_non_commuting_covariances() {
        // For a 2×2 M with non-negative eigenvalues, Tr √M = √(Tr M + 2√det M).
        let mut rng = Rng(5);
        let a = rng.rows(400, 2);
        let b = rng.rows(300, 2);
        let (sa, sb) = (FeatureStats::from_features(&a).unwrap(), FeatureStats::from_features(&b).unwrap());
        let m = &sa.cov * &sb.cov;
        let tr_sqrt = (m.trace() + 2.0 * m.determinant().sqrt()).sqrt();
        let diff = &sa.mean - &sb.mean;
        let expect = diff.dot(&diff) + sa.cov.trace() + sb.cov.trace() - 2.0 * tr_sqrt;
        // The covariances really do not commute.
        let comm = &sa.cov * &sb.cov - &sb.cov * &sa.cov;
        assert!(comm.norm() > 1e-3);
        let fd = frechet_distance(&a, &b).unwrap();
        assert!((fd - expect).abs() < 1e-10, "{fd} vs {expect}");
        // np.cov check on a tiny set: rows (0, 0), (2, 0), (1, 3) → var x 1, var y 3, cov 0.
        let s = FeatureStats::from_features(&[vec![0.0, 0.0], vec![2.0, 0.0], vec![1.0, 3.0]]).unwrap();
        assert_eq!(s.mean.as_slice(), &[1.0, 1.0]);
        assert!((s.cov[(0, 0)] - 1.0).abs() < 1e-12 && (s.cov[(1, 1)] - 3.0).abs() < 1e-12);
        assert!(s.cov[(0, 1)].abs() < 1e-12);
    }

    #[test]
    fn fewer_rows_than_features_gives_the_distance_of_the_covariance_route() {
        // Ranks 19 and 24 in 30 dimensions: the rows' route must give what the D × D decompositions give.
        let mut rng = Rng(13);
        let a = rng.rows(20, 30);
        let b: Vec<Vec<f64>> = rng.rows(25, 30).into_iter().map(|r| r.into_iter().map(|x| 2.0 * x + 0.3).collect()).collect();
        let (sa, sb) = (FeatureStats::from_features(&a).unwrap(), FeatureStats::from_features(&b).unwrap());
        let by_cov = frechet_distance_stats(&sa, &sb).unwrap();
        let by_rows = frechet_distance_rows(&a, &b).unwrap().expect("the SVD converges");
        // The covariance route takes square roots of the rounding left in the null space (√1e-14 each), so
        // the two agree to about 1e-9 of the value, not to 1e-15.
        assert!((by_rows - by_cov).abs() < 1e-8 * by_cov.abs(), "{by_rows} vs {by_cov}");
        assert!(by_cov > 1.0, "the sets differ: {by_cov}");
        assert_eq!(frechet_distance(&a, &b).unwrap(), by_rows);
        // Exactly known: the same rows shifted by s are at ‖s‖², and the rows' route has no such rounding.
        let shift: Vec<f64> = (0..30).map(|k| 0.1 * k as f64 - 1.0).collect();
        let moved: Vec<Vec<f64>> = a.iter().map(|r| r.iter().zip(&shift).map(|(x, s)| x + s).collect()).collect();
        let expect: f64 = shift.iter().map(|s| s * s).sum();
        let got = frechet_distance(&a, &moved).unwrap();
        assert!((got - expect).abs() < 1e-10 * expect, "{got} vs {expect}");
        // Its errors are those of the covariance route.
        let short = rng.rows(5, 29);
        assert!(matches!(frechet_distance(&a, &short), Err(MotionError::Invalid { .. })));
        let mut nan = rng.rows(5, 30);
        nan[2][7] = f64::INFINITY;
        assert!(matches!(frechet_distance(&a, &nan), Err(MotionError::NonFinite { .. })));
    }

    #[test]
    fn distances_to_one_reference_match_the_pairwise_distances() {
        let mut rng = Rng(17);
        let reference = rng.rows(300, 6);
        let near = rng.rows(200, 6);
        let far: Vec<Vec<f64>> = rng.rows(250, 6).into_iter().map(|r| r.into_iter().map(|x| 3.0 * x - 1.0).collect()).collect();
        let got = frechet_distances(&reference, &[&near, &far]).unwrap();
        for (g, other) in got.iter().zip([&near, &far]) {
            let want = frechet_distance(&reference, other).unwrap();
            assert!((g - want).abs() < 1e-10 * want.max(1.0), "{g} vs {want}");
        }
        assert!(got[1] > got[0] + 1.0, "{got:?}");
        // A set with fewer rows than features goes the rows' route, and the result is still pairwise.
        let few = rng.rows(4, 6);
        let got = frechet_distances(&reference, &[&near, &few]).unwrap();
        assert!((got[1] - frechet_distance(&reference, &few).unwrap()).abs() < 1e-12, "{got:?}");
    }

    #[test]
    fn frechet_rejects_bad_input() {
        let one = vec![vec![1.0, 2.0]];
        let two = vec![vec![1.0, 2.0], vec![0.0, 1.0]];
        assert!(matches!(frechet_distance(&one, &two), Err(MotionError::Invalid { .. })));
        assert!(matches!(frechet_distance(&two, &one), Err(MotionError::Invalid { .. })));
        let three_d = vec![vec![1.0, 2.0, 3.0], vec![0.0, 1.0, 0.0]];
        assert!(matches!(frechet_distance(&two, &three_d), Err(MotionError::Invalid { .. })));
        let ragged = vec![vec![1.0, 2.0], vec![0.0]];
        assert!(matches!(frechet_distance(&ragged, &two), Err(MotionError::Invalid { .. })));
        let nan = vec![vec![1.0, f64::NAN], vec![0.0, 1.0]];
        assert!(matches!(frechet_distance(&nan, &two), Err(MotionError::NonFinite { .. })));
    }
}
