//! Rotation helpers: the 6D representation, Euler angles in any order, shortest-arc and yaw rotations.
//!
//! Matrices are glam's column-major `DMat3`; "rows" below are rows of the mathematical matrix.

use glam::{DMat3, DQuat, DVec3};

/// 6D rotation in the pytorch3d convention (spec §2.2): the first two **rows** of the matrix.
pub fn to_6d(m: &DMat3) -> [f64; 6] {
    let r0 = m.row(0);
    let r1 = m.row(1);
    [r0.x, r0.y, r0.z, r1.x, r1.y, r1.z]
}

/// Inverse of [`to_6d`] by Gram–Schmidt on the two rows: b1 = n(a1), b2 = n(a2 − (b1·a2) b1), b3 = b1 × b2.
///
/// A degenerate input (zero or parallel rows) falls back to the identity rather than producing NaN.
pub fn from_6d(v: &[f64]) -> DMat3 {
    let a1 = DVec3::new(v[0], v[1], v[2]);
    let a2 = DVec3::new(v[3], v[4], v[5]);
    let b1 = a1.try_normalize().unwrap_or(DVec3::X);
    let b2 = (a2 - b1.dot(a2) * b1).try_normalize().unwrap_or_else(|| b1.any_orthonormal_vector());
    let b3 = b1.cross(b2);
    // Rows (b1, b2, b3) -> columns of the transpose.
    DMat3::from_cols(b1, b2, b3).transpose()
}

/// Rotation axis of one Euler channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The X axis.
    X,
    /// The Y axis (up).
    Y,
    /// The Z axis.
    Z,
}

impl Axis {
    /// A rotation of `radians` about this axis (right-handed).
    pub fn rotation(self, radians: f64) -> DMat3 {
        match self {
            Axis::X => DMat3::from_rotation_x(radians),
            Axis::Y => DMat3::from_rotation_y(radians),
            Axis::Z => DMat3::from_rotation_z(radians),
        }
    }

    /// The axis letter as BVH channel names write it.
    pub fn letter(self) -> char {
        match self {
            Axis::X => 'X',
            Axis::Y => 'Y',
            Axis::Z => 'Z',
        }
    }
}

/// Matrix of Euler angles applied in the listed order as BVH does: R = R_a0(θ0) · R_a1(θ1) · R_a2(θ2).
pub fn euler_to_mat(order: [Axis; 3], radians: [f64; 3]) -> DMat3 {
    order[0].rotation(radians[0]) * order[1].rotation(radians[1]) * order[2].rotation(radians[2])
}

/// Euler angles (radians) of `m` for the given order, the inverse of [`euler_to_mat`].
///
/// Works for all six Tait–Bryan orders; at gimbal lock the last angle is set to zero.
pub fn mat_to_euler(order: [Axis; 3], m: &DMat3) -> [f64; 3] {
    let idx = |a: Axis| match a {
        Axis::X => 0usize,
        Axis::Y => 1,
        Axis::Z => 2,
    };
    let (i, j, k) = (idx(order[0]), idx(order[1]), idx(order[2]));
    // Parity: +1 for cyclic orders (XYZ, YZX, ZXY), −1 otherwise.
    let sign = if (j + 3 - i) % 3 == 1 { 1.0 } else { -1.0 };
    let e = |r: usize, c: usize| m.col(c)[r];
    // For R = R_i(a) R_j(b) R_k(c): element (i,k) = sign * sin(b).
    let sb = (sign * e(i, k)).clamp(-1.0, 1.0);
    let b = sb.asin();
    if sb.abs() < 1.0 - 1e-12 {
        let a = (-sign * e(j, k)).atan2(e(k, k));
        let c = (-sign * e(i, j)).atan2(e(i, i));
        [a, b, c]
    } else {
        // Gimbal lock: only a ± c is defined; put it all in a.
        let a = (sign * e(k, j)).atan2(e(j, j));
        [a, b, 0.0]
    }
}

/// Shortest-arc rotation taking direction `from` onto direction `to` (neither needs unit length).
pub fn shortest_arc(from: DVec3, to: DVec3) -> DMat3 {
    match (from.try_normalize(), to.try_normalize()) {
        (Some(a), Some(b)) => DMat3::from_quat(DQuat::from_rotation_arc(a, b)),
        _ => DMat3::IDENTITY,
    }
}

/// Yaw rotation about +Y whose forward (+Z column) is the xz direction (x, z): the reference's
/// `xzdir2rotmat` = `[[z,0,x],[0,1,0],[−x,0,z]]` with each column normalised (spec §2.8).
pub fn yaw_from_xz(x: f64, z: f64) -> DMat3 {
    let n = (x * x + z * z).sqrt();
    let (s, c) = if n > 0.0 { (x / n, z / n) } else { (0.0, 1.0) };
    DMat3::from_cols(DVec3::new(c, 0.0, -s), DVec3::Y, DVec3::new(s, 0.0, c))
}

/// Geodesic angle between two rotations, in radians.
pub fn angle_between(a: &DMat3, b: &DMat3) -> f64 {
    let r = a.transpose() * *b;
    let tr = r.x_axis.x + r.y_axis.y + r.z_axis.z;
    ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: &DMat3, b: &DMat3, tol: f64) -> bool {
        a.to_cols_array().iter().zip(b.to_cols_array()).all(|(x, y)| (x - y).abs() < tol)
    }

    #[test]
    fn six_d_is_first_two_rows_and_round_trips() {
        // 90° yaw: x -> -z, z -> x. Rows: [0,0,1], [0,1,0], [-1,0,0].
        let m = DMat3::from_rotation_y(FRAC_PI_2);
        let v = to_6d(&m);
        let expect = [0.0, 0.0, 1.0, 0.0, 1.0, 0.0];
        for (a, b) in v.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{v:?}");
        }
        assert!(close(&from_6d(&v), &m, 1e-12));
        let r = euler_to_mat([Axis::Z, Axis::X, Axis::Y], [0.3, -1.1, 2.0]);
        assert!(close(&from_6d(&to_6d(&r)), &r, 1e-12));
    }

    #[test]
    fn gram_schmidt_repairs_a_noisy_6d() {
        let v = [2.0, 0.0, 0.0, 0.5, 3.0, 0.0];
        assert!(close(&from_6d(&v), &DMat3::IDENTITY, 1e-12));
    }

    #[test]
    fn euler_round_trip_in_all_six_orders() {
        use Axis::*;
        let orders = [[X, Y, Z], [X, Z, Y], [Y, X, Z], [Y, Z, X], [Z, X, Y], [Z, Y, X]];
        for order in orders {
            let ang = [0.4, -0.7, 1.3];
            let m = euler_to_mat(order, ang);
            let back = mat_to_euler(order, &m);
            assert!(close(&euler_to_mat(order, back), &m, 1e-12), "{order:?}");
            for (a, b) in ang.iter().zip(back) {
                assert!((a - b).abs() < 1e-12, "{order:?}: {ang:?} vs {back:?}");
            }
        }
    }

    #[test]
    fn yaw_from_xz_matches_the_reference_matrix() {
        let m = yaw_from_xz(1.0, 0.0); // facing +x: a +90° yaw
        assert!(close(&m, &DMat3::from_rotation_y(FRAC_PI_2), 1e-12));
        assert!((m * DVec3::Z - DVec3::X).length() < 1e-12);
        // Unnormalised input gives the same rotation.
        assert!(close(&yaw_from_xz(3.0, 3.0), &DMat3::from_rotation_y(FRAC_PI_2 / 2.0), 1e-12));
    }

    #[test]
    fn shortest_arc_maps_direction() {
        let r = shortest_arc(DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 2.0, 0.0));
        assert!((r * DVec3::X - DVec3::Y).length() < 1e-12);
    }
}
