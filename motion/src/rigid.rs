//! Projection of a pose onto a fighter's own skeleton: every bone at its measured length and every joint's
//! position the forward kinematics of the rotations (so rotations and positions agree), as close as the
//! skeleton allows to a target pose that may be stretched (a predicted or an agent-given pose).
//!
//! The spec's reconstruction (§2.8) aligns only some bones and turns a parent's rotation once per aligned
//! child, so a joint with several children (Hips, Spine1) keeps the rotation of the last one. Here each
//! joint's rotation is fitted to all of its children at once, and positions follow from the rotations.

use glam::{DMat3, DQuat, DVec3};

use crate::pose::Pose;
use crate::rotation::{from_6d, shortest_arc, to_6d};
use crate::skeleton::{parent, Skeleton, J};

/// The most iterations of the rotation fit for a joint with several children (it stops once a step turns
/// by less than [`FIT_TOLERANCE_RAD`], in a few).
const FIT_ITERATIONS: usize = 50;
const FIT_TOLERANCE_RAD: f64 = 1e-10;

/// The rigid pose nearest `target`: the hips stay where the target has them; each joint, in parent-before-
/// child order, takes the rotation that best points its bone offsets at its children's target positions
/// (from its own new position), starting from the target's rotation (so a joint's twist about a single bone
/// is the target's); each child is then placed at `parent + R_parent · offset`. Leaf joints keep the
/// target's rotation (made orthonormal).
pub fn project_onto_skeleton(skeleton: &Skeleton, target: &Pose) -> Pose {
    let mut out = Pose::default();
    out.positions[0] = target.positions[0];
    let mut children: [[usize; 3]; J] = [[0; 3]; J];
    let mut count = [0usize; J];
    for j in 1..J {
        let p = parent(j).expect("non-root joint has a parent");
        children[p][count[p]] = j;
        count[p] += 1;
    }
    for j in 0..J {
        let start = orthonormal(&target.rotations[j]);
        let kids = &children[j][..count[j]];
        let rotation = match kids {
            [] => start,
            [c] => shortest_arc(start * skeleton.offsets[*c], target.positions[*c] - out.positions[j]) * start,
            _ => {
                let pairs: Vec<(DVec3, DVec3)> =
                    kids.iter().map(|&c| (skeleton.offsets[c], target.positions[c] - out.positions[j])).collect();
                fit_rotation(start, &pairs)
            }
        };
        out.rotations[j] = rotation;
        for &c in kids {
            out.positions[c] = out.positions[j] + rotation * skeleton.offsets[c];
        }
    }
    out
}

/// The largest difference between a pose's bone lengths and the skeleton's, metres.
pub fn max_bone_error_m(skeleton: &Skeleton, pose: &Pose) -> f64 {
    (1..J)
        .map(|j| {
            let p = parent(j).expect("non-root joint has a parent");
            ((pose.positions[j] - pose.positions[p]).length() - skeleton.bone_length(j)).abs()
        })
        .fold(0.0, f64::max)
}

/// Lifts the pose so that no joint is below the floor (y = 0), returning the lift in metres.
pub fn lift_above_floor(pose: &mut Pose) -> f64 {
    let lowest = pose.positions.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
    if lowest >= 0.0 {
        return 0.0;
    }
    *pose = pose.translated(DVec3::new(0.0, -lowest, 0.0));
    -lowest
}

/// A proper rotation from a matrix that may have drifted (Gram-Schmidt of its first two columns).
fn orthonormal(m: &DMat3) -> DMat3 {
    from_6d(&to_6d(m))
}

/// The rotation nearest `start` (the fixed point reached from it) maximising Σ (R·a)·b over the (offset a,
/// target b) pairs, by Gauss-Newton steps on the rotation vector: the torque Σ (R·a) × b divided by the
/// pairs' inertia Σ (|Ra|² I − Ra Raᵀ). Where the inertia is singular (all offsets on one line) the step is
/// the torque over the alignment Σ (R·a)·b instead (Müller et al. 2016). Neither can return a reflection.
fn fit_rotation(start: DMat3, pairs: &[(DVec3, DVec3)]) -> DMat3 {
    let mut q = DQuat::from_mat3(&start).normalize();
    for _ in 0..FIT_ITERATIONS {
        let mut torque = DVec3::ZERO;
        let mut alignment = 0.0;
        let mut inertia = DMat3::ZERO;
        for (a, b) in pairs {
            let ra = q * *a;
            torque += ra.cross(*b);
            alignment += ra.dot(*b);
            inertia += DMat3::from_diagonal(DVec3::splat(ra.length_squared())) - outer(ra, ra);
        }
        let mut omega = if inertia.determinant().abs() > 1e-12 { inertia.inverse() * torque } else { torque / (alignment.abs() + 1e-9) };
        let mut angle = omega.length();
        if angle < FIT_TOLERANCE_RAD {
            break;
        }
        if angle > MAX_FIT_STEP_RAD {
            omega *= MAX_FIT_STEP_RAD / angle;
            angle = MAX_FIT_STEP_RAD;
        }
        q = (DQuat::from_axis_angle(omega / angle, angle) * q).normalize();
    }
    DMat3::from_quat(q)
}

/// A Gauss-Newton step far from the fit is only a direction: it is cut to this angle.
const MAX_FIT_STEP_RAD: f64 = 0.5;

fn outer(a: DVec3, b: DVec3) -> DMat3 {
    DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::forward_kinematics;
    use crate::rotation::angle_between;
    use crate::test_poses::{bent_pose, t_pose_at, t_pose_skeleton};

    fn stretched(pose: &Pose, seed: u64) -> Pose {
        // A deterministic pseudo-random stretch of every joint by up to ±15 cm.
        let mut s = seed;
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 0.3 - 0.15
        };
        let mut out = *pose;
        for p in out.positions.iter_mut().skip(1) {
            *p += DVec3::new(next(), next(), next());
        }
        out
    }

    #[test]
    fn a_rigid_pose_is_its_own_projection() {
        let (skeleton, pose) = (t_pose_skeleton(), t_pose_at(0.0, 0.0));
        let mut local = crate::kinematics::to_local(&pose);
        local[7] = DMat3::from_rotation_x(0.8);
        local[14] = DMat3::from_rotation_z(-0.4) * DMat3::from_rotation_x(0.3);
        let posed = forward_kinematics(&skeleton, pose.positions[0], &local);
        let back = project_onto_skeleton(&skeleton, &posed);
        for j in 0..J {
            assert!((back.positions[j] - posed.positions[j]).length() < 1e-9, "joint {j} moved");
            assert!(angle_between(&back.rotations[j], &posed.rotations[j]) < 1e-6, "joint {j} turned");
        }
    }

    #[test]
    fn stretched_poses_come_back_rigid_and_consistent() {
        let (skeleton, pose) = (t_pose_skeleton(), bent_pose());
        for seed in 0..20 {
            let target = stretched(&pose, seed);
            assert!(max_bone_error_m(&skeleton, &target) > 0.01, "the stretch must break the bones");
            let out = project_onto_skeleton(&skeleton, &target);
            assert!(max_bone_error_m(&skeleton, &out) < 1e-9, "seed {seed}: {}", max_bone_error_m(&skeleton, &out));
            // Positions are the forward kinematics of the rotations.
            let fk = forward_kinematics(&skeleton, out.positions[0], &crate::kinematics::to_local(&out));
            for j in 0..J {
                assert!((fk.positions[j] - out.positions[j]).length() < 1e-9, "seed {seed}: joint {j} off its FK");
            }
        }
    }

    #[test]
    fn a_joint_with_several_children_fits_them_all() {
        // The reference alignment turns Spine1 for its last child only; the fit must not favour one child.
        let (skeleton, pose) = (t_pose_skeleton(), t_pose_at(0.0, 0.0));
        let mut target = pose;
        let turn = DMat3::from_rotation_y(0.5);
        let spine1 = 2;
        for j in [3, 4, 5, 6, 7, 8, 9, 10, 11, 12] {
            target.positions[j] = target.positions[spine1] + turn * (pose.positions[j] - pose.positions[spine1]);
        }
        let out = project_onto_skeleton(&skeleton, &target);
        for j in [3, 5, 9] {
            assert!((out.positions[j] - target.positions[j]).length() < 1e-6, "child {j} off by {}", (out.positions[j] - target.positions[j]).length());
        }
    }

    #[test]
    fn lift_puts_the_lowest_joint_on_the_floor() {
        let pose = t_pose_at(0.0, 0.0);
        let mut low = pose.translated(DVec3::new(0.0, -3.0, 0.0));
        let lift = lift_above_floor(&mut low);
        assert!(lift > 0.0);
        let lowest = low.positions.iter().map(|p| p.y).fold(f64::INFINITY, f64::min);
        assert!(lowest.abs() < 1e-12);
        assert_eq!(lift_above_floor(&mut low), 0.0, "a pose on the floor is not lifted again");
    }
}
