//! The `body` action mode: an agent moves its own body through bounded joint rotations and a root velocity,
//! so that no action can stretch a bone, put the hips through the floor or teleport the fighter.
//!
//! One action (per step, held for each of its frames) is [`BODY_DIM`] numbers in [-1, 1]:
//!
//! | offset | length | meaning |
//! |---|---|---|
//! | 0 | 1 | forward speed, × [`MAX_FORWARD_SPEED_M_S`] (negative: backwards) |
//! | 1 | 1 | sideways speed toward the fighter's left, × [`MAX_SIDE_SPEED_M_S`] |
//! | 2 | 1 | turn rate about +Y (positive: to the left), × [`MAX_TURN_RATE_RAD_S`] |
//! | 3 + 3j | 3 | joint j's target: its starting local rotation turned by the rotation vector `a ⊙ range_j` ([`JOINT_LIMITS`]) |
//!
//! Joint 0 (Hips) is relative to the root's heading. Each frame every joint turns toward its target by at
//! most its speed limit; the pose is the forward kinematics of those rotations on the fighter's own
//! skeleton, its hips at the integrated root, set at the height that keeps the lowest foot joint where it
//! was at the start (a standing fighter, feet on the floor). A zero action holds the starting guard.

use std::f64::consts::PI;

use glam::{DMat3, DQuat, DVec3};
use ringside_motion::kinematics::{forward_kinematics, to_local};
use ringside_motion::reconstruct::AgentState;
use ringside_motion::rigid::lift_above_floor;
use ringside_motion::root::RootFrame;
use ringside_motion::skeleton::{FEET, HANDS, HIPS, J};
use ringside_motion::{Pose, Skeleton};

/// Length of the root part of a body action: forward speed, sideways speed, turn rate.
pub const ROOT_ACTION_DIM: usize = 3;
/// Length of a body action.
pub const BODY_DIM: usize = ROOT_ACTION_DIM + 3 * J;

/// Forward (and backward) speed of an action of 1, m/s.
pub const MAX_FORWARD_SPEED_M_S: f64 = 2.0;
/// Sideways speed of an action of 1, m/s.
pub const MAX_SIDE_SPEED_M_S: f64 = 1.5;
/// Turn rate of an action of 1, rad/s.
pub const MAX_TURN_RATE_RAD_S: f64 = PI;
/// No glove moves faster than this (an elite punch's speed; the joints' own limits add up to more when the
/// hips, spine, shoulder and elbow all turn the same way): a frame whose gloves would is slowed as a whole.
pub const MAX_GLOVE_SPEED_M_S: f64 = 10.0;

/// How far (per axis of the rotation vector, radians) a joint's target may leave its starting rotation, and
/// how fast (radians per second) the joint may turn. The arms are a boxer's fastest joints (a punch
/// straightens the elbow in about a tenth of a second); the trunk and legs are slow and narrow, so the
/// body stays a body. On top of them [`MAX_GLOVE_SPEED_M_S`] bounds the gloves (with arm limits twice
/// these and no glove bound, a trained agent struck at 15–20 m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimit {
    /// Largest turn from the starting local rotation, radians (an action of 1).
    pub range_rad: f64,
    /// Fastest turn toward the target, rad/s.
    pub speed_rad_s: f64,
}

const fn limit(range_rad: f64, speed_rad_s: f64) -> JointLimit {
    JointLimit { range_rad, speed_rad_s }
}

/// Per joint, in the skeleton's order (Hips, Spine, Spine1, Neck, Head, left arm ×4, right arm ×4, left leg
/// ×4, right leg ×4).
pub const JOINT_LIMITS: [JointLimit; J] = {
    let trunk = limit(0.3, 4.0);
    let clavicle = limit(0.3, 5.0);
    let upper_arm = limit(1.5, 12.0);
    let forearm = limit(1.5, 15.0);
    let hand = limit(0.5, 10.0);
    let thigh = limit(0.7, 8.0);
    let shin = limit(1.0, 10.0);
    let foot = limit(0.4, 8.0);
    let toe = limit(0.3, 8.0);
    [
        limit(0.4, 4.0),
        trunk,
        trunk,
        limit(0.3, 6.0),
        limit(0.4, 6.0),
        clavicle,
        upper_arm,
        forearm,
        hand,
        clavicle,
        upper_arm,
        forearm,
        hand,
        thigh,
        shin,
        foot,
        toe,
        thigh,
        shin,
        foot,
        toe,
    ]
};

/// What a body-driven fighter keeps from its start: the rotations a zero action holds and the height of its
/// lowest foot joint.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyController {
    /// Local rotations of the starting pose; joint 0's relative to the root's heading.
    reference: [DMat3; J],
    foot_height_m: f64,
}

/// Local rotations of `pose`, joint 0's relative to `heading` (a yaw).
fn heading_local(pose: &Pose, heading: &DMat3) -> [DMat3; J] {
    let mut local = to_local(pose);
    local[0] = heading.transpose() * local[0];
    local
}

fn lowest_foot(pose: &Pose) -> f64 {
    FEET.iter().map(|&j| pose.positions[j].y).fold(f64::INFINITY, f64::min)
}

/// `from` turned toward `to` by at most `max_rad`.
fn turn_toward(from: &DMat3, to: &DMat3, max_rad: f64) -> DMat3 {
    let delta = DQuat::from_mat3(&(from.transpose() * *to)).normalize();
    let v = delta.to_scaled_axis();
    let angle = v.length();
    if angle <= max_rad {
        return *to;
    }
    *from * DMat3::from_quat(DQuat::from_scaled_axis(v * (max_rad / angle)))
}

impl BodyController {
    /// The controller of a fighter starting at `state` (its pose and root).
    pub fn new(state: &AgentState) -> BodyController {
        BodyController { reference: heading_local(&state.pose, &state.root.rotation), foot_height_m: lowest_foot(&state.pose) }
    }

    /// The next frame from the (corrected) current state and one action of [`BODY_DIM`] numbers, each
    /// already clamped to [-1, 1].
    pub fn propose(&self, skeleton: &Skeleton, state: &AgentState, action: &[f32], fps: f64) -> (Pose, RootFrame) {
        debug_assert_eq!(action.len(), BODY_DIM);
        let dt = 1.0 / fps;
        let mut pace = 1.0;
        let mut next = self.advance(skeleton, state, action, dt, pace);
        // A glove faster than the bound slows the whole frame (joints and root alike) in proportion; the
        // move is close to linear in the pace, so this settles in a step or two.
        for _ in 0..6 {
            let fastest = HANDS.iter().map(|&h| (next.0.positions[h] - state.pose.positions[h]).length() / dt).fold(0.0, f64::max);
            if fastest <= MAX_GLOVE_SPEED_M_S {
                break;
            }
            pace *= 0.98 * MAX_GLOVE_SPEED_M_S / fastest;
            next = self.advance(skeleton, state, action, dt, pace);
        }
        next
    }

    /// One frame at `pace` (0–1) of the joints' and the root's full speed.
    fn advance(&self, skeleton: &Skeleton, state: &AgentState, action: &[f32], dt: f64, pace: f64) -> (Pose, RootFrame) {
        let a = |k: usize| action[k] as f64;
        let heading = state.root.rotation;
        let velocity = heading * DVec3::new(a(1) * MAX_SIDE_SPEED_M_S, 0.0, a(0) * MAX_FORWARD_SPEED_M_S);
        let root = RootFrame {
            position: state.root.position + velocity * dt * pace,
            rotation: DMat3::from_rotation_y(a(2) * MAX_TURN_RATE_RAD_S * dt * pace) * heading,
        };
        let current = heading_local(&state.pose, &heading);
        let mut local = [DMat3::IDENTITY; J];
        for j in 0..J {
            let o = ROOT_ACTION_DIM + 3 * j;
            let l = JOINT_LIMITS[j];
            let turn = DVec3::new(a(o), a(o + 1), a(o + 2)) * l.range_rad;
            let target = self.reference[j] * DMat3::from_quat(DQuat::from_scaled_axis(turn));
            // Re-orthonormalised every frame: the rotations are read back from the last pose, and products
            // of rotations drift.
            let turned = turn_toward(&current[j], &target, l.speed_rad_s * dt * pace);
            local[j] = DMat3::from_quat(DQuat::from_mat3(&turned).normalize());
        }
        local[0] = root.rotation * local[0];
        let hips = DVec3::new(root.position.x, state.pose.positions[HIPS].y, root.position.z);
        let mut pose = forward_kinematics(skeleton, hips, &local);
        let lift = self.foot_height_m - lowest_foot(&pose);
        pose = pose.translated(DVec3::new(0.0, lift, 0.0));
        lift_above_floor(&mut pose);
        (pose, root)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ringside_motion::rigid::max_bone_error_m;
    use ringside_motion::root::root_frame;
    use ringside_motion::rotation::angle_between;

    fn standing() -> (Skeleton, AgentState) {
        // A capture-like standing pose: the T-pose of the motion crate's tests is not public, so build one.
        let mut offsets = [DVec3::ZERO; J];
        let up = |y: f64| DVec3::new(0.0, y, 0.0);
        offsets[1] = up(0.1);
        offsets[2] = up(0.2);
        offsets[3] = up(0.2);
        offsets[4] = up(0.1);
        for (side, base) in [(1.0, 5), (-1.0, 9)] {
            offsets[base] = DVec3::new(0.05 * side, 0.2, 0.0);
            offsets[base + 1] = DVec3::new(0.15 * side, 0.0, 0.0);
            offsets[base + 2] = DVec3::new(0.0, -0.3, 0.0);
            offsets[base + 3] = DVec3::new(0.0, -0.25, 0.0);
        }
        for (side, base) in [(1.0, 13), (-1.0, 17)] {
            offsets[base] = DVec3::new(0.1 * side, 0.0, 0.0);
            offsets[base + 1] = up(-0.45);
            offsets[base + 2] = up(-0.42);
            offsets[base + 3] = DVec3::new(0.0, -0.08, 0.12);
        }
        let skeleton = Skeleton { offsets };
        let pose = forward_kinematics(&skeleton, DVec3::new(0.0, 0.95, 0.0), &[DMat3::IDENTITY; J]);
        (skeleton.clone(), AgentState { root: root_frame(&pose), pose })
    }

    fn run(controller: &BodyController, skeleton: &Skeleton, mut state: AgentState, action: &[f32], frames: usize) -> AgentState {
        for _ in 0..frames {
            let (pose, root) = controller.propose(skeleton, &state, action, 30.0);
            state = AgentState { pose, root };
        }
        state
    }

    #[test]
    fn zero_action_holds_the_start() {
        let (skeleton, start) = standing();
        let c = BodyController::new(&start);
        let end = run(&c, &skeleton, start, &[0.0; BODY_DIM], 30);
        for j in 0..J {
            assert!((end.pose.positions[j] - start.pose.positions[j]).length() < 1e-9, "joint {j} moved");
        }
    }

    /// A 64-bit LCG step (Knuth's MMIX constants): reproducible actions without an RNG crate in the test.
    fn next_random(s: &mut u64) -> u64 {
        *s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        *s
    }

    #[test]
    fn any_action_keeps_the_body_whole_and_on_its_feet() {
        let (skeleton, start) = standing();
        let c = BodyController::new(&start);
        let mut s = 7u64;
        let mut state = start;
        for frame in 0..600 {
            let action: Vec<f32> = (0..BODY_DIM)
                .map(|_| ((next_random(&mut s) >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0)
                .collect();
            let (pose, root) = c.propose(&skeleton, &state, &action, 30.0);
            assert!(max_bone_error_m(&skeleton, &pose) < 1e-9, "frame {frame}: a bone changed length by {}", max_bone_error_m(&skeleton, &pose));
            assert!(pose.positions.iter().all(|p| p.y >= -1e-12), "frame {frame}: a joint is under the floor");
            assert!(pose.positions[HIPS].y > 0.3, "frame {frame}: hips at {}", pose.positions[HIPS].y);
            state = AgentState { pose, root };
        }
    }

    #[test]
    fn gloves_stay_under_an_elite_punch_speed() {
        // Full-range actions switching every few frames, the fastest the limits allow.
        let (skeleton, start) = standing();
        let c = BodyController::new(&start);
        let mut s = 3u64;
        let mut state = start;
        let mut fastest = 0.0f64;
        let mut action = [0f32; BODY_DIM];
        for frame in 0..900 {
            if frame % 4 == 0 {
                for a in action.iter_mut() {
                    *a = if (next_random(&mut s) >> 63) == 1 { 1.0 } else { -1.0 };
                }
            }
            let (pose, root) = c.propose(&skeleton, &state, &action, 30.0);
            for h in HANDS {
                fastest = fastest.max((pose.positions[h] - state.pose.positions[h]).length() * 30.0);
            }
            state = AgentState { pose, root };
        }
        assert!(fastest <= MAX_GLOVE_SPEED_M_S + 1e-9, "a glove moved at {fastest} m/s");
        assert!(fastest > 5.0, "the limits must still allow a punch: {fastest} m/s");
    }

    #[test]
    fn joints_turn_no_faster_than_their_limit() {
        let (skeleton, start) = standing();
        let c = BodyController::new(&start);
        let mut action = [0f32; BODY_DIM];
        action[ROOT_ACTION_DIM + 3 * 7] = 1.0; // left forearm, full range about x
        let next = run(&c, &skeleton, start, &action, 1);
        let turned = angle_between(&to_local(&next.pose)[7], &to_local(&start.pose)[7]);
        assert!((turned - JOINT_LIMITS[7].speed_rad_s / 30.0).abs() < 1e-9, "turned {turned}");
        let settled = run(&c, &skeleton, start, &action, 30);
        let total = angle_between(&to_local(&settled.pose)[7], &to_local(&start.pose)[7]);
        assert!((total - JOINT_LIMITS[7].range_rad).abs() < 1e-9, "settled at {total}");
    }

    #[test]
    fn the_root_walks_and_turns_at_the_given_rates() {
        let (skeleton, start) = standing();
        let c = BodyController::new(&start);
        let mut action = [0f32; BODY_DIM];
        action[0] = 1.0;
        let walked = run(&c, &skeleton, start, &action, 30);
        let moved = walked.root.position - start.root.position;
        assert!((moved.length() - MAX_FORWARD_SPEED_M_S).abs() < 1e-9, "walked {moved}");
        assert!(moved.dot(start.root.forward()) > 0.0);
        action[0] = 0.0;
        action[2] = 0.5;
        let turned = run(&c, &skeleton, start, &action, 30);
        assert!((angle_between(&turned.root.rotation, &start.root.rotation) - 0.5 * MAX_TURN_RATE_RAD_S).abs() < 1e-9);
    }
}
