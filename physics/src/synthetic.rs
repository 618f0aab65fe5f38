//! Synthetic fighters for tests, examples and benchmarks: a hand-made 1.78 m skeleton (metres, T-pose at
//! identity rotations, facing +Z, left = +X) and poses built with forward kinematics, so positions and
//! rotations are consistent and bone lengths exact.

use glam::{DMat3, DVec3};
use ringside_motion::kinematics::forward_kinematics;
use ringside_motion::rotation::shortest_arc;
use ringside_motion::skeleton::{Skeleton, J};
use ringside_motion::Pose;

use crate::body::Hand;
use crate::correction::solve_arm_ik;

/// Hips height of [`standing_pose`]: the toe-base joints are then 3.5 cm above the floor.
pub const HIPS_HEIGHT_M: f64 = 0.985;

/// A 1.78 m male skeleton: bone offsets in the parent frames at the T-pose (identity rotations).
pub fn test_skeleton() -> Skeleton {
    let mut o = [DVec3::ZERO; J];
    o[1] = DVec3::new(0.0, 0.10, 0.0);
    o[2] = DVec3::new(0.0, 0.20, 0.0);
    o[3] = DVec3::new(0.0, 0.22, 0.0);
    o[4] = DVec3::new(0.0, 0.10, 0.0);
    o[5] = DVec3::new(0.02, 0.19, 0.0);
    o[6] = DVec3::new(0.17, 0.0, 0.0);
    o[7] = DVec3::new(0.28, 0.0, 0.0);
    o[8] = DVec3::new(0.26, 0.0, 0.0);
    o[13] = DVec3::new(0.09, -0.05, 0.0);
    o[14] = DVec3::new(0.0, -0.43, 0.0);
    o[15] = DVec3::new(0.0, -0.42, 0.0);
    o[16] = DVec3::new(0.0, -0.05, 0.13);
    for j in 9..=12 {
        o[j] = o[j - 4] * DVec3::new(-1.0, 1.0, 1.0);
    }
    for j in 17..=20 {
        o[j] = o[j - 4] * DVec3::new(-1.0, 1.0, 1.0);
    }
    Skeleton { offsets: o }
}

/// Upright pose at ground position `(x, 0, z)` = `root` (its y is ignored) facing yaw `yaw` (0 = +Z),
/// with the arms in the fighter's frame given as (upper arm, forearm) directions, left then right.
pub fn pose_with_arms(skel: &Skeleton, root: DVec3, yaw: f64, arms: [[DVec3; 2]; 2]) -> Pose {
    let mut local = [DMat3::IDENTITY; J];
    local[0] = DMat3::from_rotation_y(yaw);
    for (side, [upper, fore]) in arms.iter().enumerate() {
        let (arm, elbow, wrist) = if side == 0 { (6, 7, 8) } else { (10, 11, 12) };
        let r_up = shortest_arc(skel.offsets[elbow], *upper);
        let r_fore = shortest_arc(skel.offsets[wrist], *fore);
        local[arm] = r_up;
        local[elbow] = r_up.transpose() * r_fore;
    }
    forward_kinematics(skel, DVec3::new(root.x, HIPS_HEIGHT_M, root.z), &local)
}

/// Arms hanging beside the body, slightly out: nothing in front of the chest.
pub const ARMS_DOWN: [[DVec3; 2]; 2] = [
    [DVec3::new(0.25, -1.0, 0.0), DVec3::new(0.2, -1.0, 0.1)],
    [DVec3::new(-0.25, -1.0, 0.0), DVec3::new(-0.2, -1.0, 0.1)],
];

/// Standing with the arms down.
pub fn standing_pose(skel: &Skeleton, root: DVec3, yaw: f64) -> Pose {
    pose_with_arms(skel, root, yaw, ARMS_DOWN)
}

/// The left arm straight forward along `dir` (fighter frame), the right arm down.
pub fn jab_pose(skel: &Skeleton, root: DVec3, yaw: f64, dir: DVec3) -> Pose {
    pose_with_arms(skel, root, yaw, [[dir, dir], ARMS_DOWN[1]])
}

/// A high guard: both wrists moved by two-bone IK to `(±0.07, 1.60, 0.27)` in the fighter frame (gloves in
/// front of the face, forearms up, elbows down).
pub fn guard_pose(skel: &Skeleton, root: DVec3, yaw: f64) -> Pose {
    let mut pose = pose_with_arms(
        skel,
        root,
        yaw,
        [
            [DVec3::new(0.3, -0.8, 0.5), DVec3::new(-0.2, 0.8, 0.5)],
            [DVec3::new(-0.3, -0.8, 0.5), DVec3::new(0.2, 0.8, 0.5)],
        ],
    );
    let frame = DMat3::from_rotation_y(yaw);
    let base = DVec3::new(root.x, 0.0, root.z);
    for (hand, x) in [(Hand::Left, 0.07), (Hand::Right, -0.07)] {
        solve_arm_ik(&mut pose, hand, base + frame * DVec3::new(x, 1.60, 0.27));
    }
    pose
}

/// The mirror image of a pose through the plane x = 0, left and right swapped ([`Pose::mirrored`]).
pub fn mirrored(pose: &Pose) -> Pose {
    pose.mirrored()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_keep_bone_lengths_and_consistency() {
        let skel = test_skeleton();
        for pose in [
            standing_pose(&skel, DVec3::new(0.3, 0.0, -0.2), 0.4),
            guard_pose(&skel, DVec3::ZERO, std::f64::consts::PI),
            jab_pose(&skel, DVec3::ZERO, 0.0, DVec3::Z),
        ] {
            let again = Skeleton::measure(&pose);
            for j in 1..J {
                assert!((again.offsets[j] - skel.offsets[j]).length() < 1e-9, "joint {j}");
            }
        }
        let p = jab_pose(&skel, DVec3::ZERO, 0.0, DVec3::Z);
        assert!((p.positions[8] - DVec3::new(0.19, HIPS_HEIGHT_M + 0.49, 0.54)).length() < 1e-9);
        let g = guard_pose(&skel, DVec3::new(1.0, 0.0, 0.0), 0.0);
        assert!((g.positions[8] - DVec3::new(1.07, 1.60, 0.27)).length() < 1e-9, "{:?}", g.positions[8]);
        let m = mirrored(&mirrored(&g));
        assert!((0..J).all(|j| (m.positions[j] - g.positions[j]).length() < 1e-12));
    }
}

/// Frames of one jab of [`jab_bout`]: out in 2, held 3, back in 6, then still.
pub const JAB_FRAMES: usize = 30;

/// A jab test at 30 fps: the attacker (fighter 0, at the origin facing +Z) throws `jabs` left jabs at the
/// head of a defender standing still with its arms down, `distance_m` away and facing it. Each jab starts
/// from a guard (the upper arm down and out, the forearm up), straightens the arm towards the defender's
/// head in 2 frames, holds it 3 and brings it back in 6; the first jab follows a second of standing.
/// Targets with one clean glove-to-head contact each, for comparing how engines take a punch.
pub fn jab_bout(skel: &Skeleton, distance_m: f64, jabs: usize) -> Vec<[Pose; 2]> {
    let guard = [DVec3::new(0.3, -0.8, 0.5).normalize(), DVec3::new(-0.2, 0.8, 0.5).normalize()];
    let shoulder = DVec3::new(skel.offsets[5].x + skel.offsets[6].x, HIPS_HEIGHT_M + skel.offsets[1].y + skel.offsets[2].y + skel.offsets[5].y, 0.0);
    let head = DVec3::new(0.0, HIPS_HEIGHT_M + skel.offsets[1].y + skel.offsets[2].y + skel.offsets[3].y + skel.offsets[4].y + 0.08, distance_m);
    let straight = (head - shoulder).normalize();
    let defender = standing_pose(skel, DVec3::new(0.0, 0.0, distance_m), std::f64::consts::PI);
    let arm = |w: f64| -> [DVec3; 2] { [guard[0].lerp(straight, w).normalize(), guard[1].lerp(straight, w).normalize()] };
    let mut frames = Vec::with_capacity(JAB_FRAMES * (jabs + 1));
    let mut push = |w: f64| frames.push([pose_with_arms(skel, DVec3::ZERO, 0.0, [arm(w), ARMS_DOWN[1]]), defender]);
    for _ in 0..JAB_FRAMES {
        push(0.0);
    }
    for _ in 0..jabs {
        for k in 0..JAB_FRAMES {
            let w = match k {
                0..=1 => (k + 1) as f64 / 2.0,
                2..=4 => 1.0,
                5..=10 => 1.0 - (k - 4) as f64 / 6.0,
                _ => 0.0,
            };
            push(w);
        }
    }
    frames
}
