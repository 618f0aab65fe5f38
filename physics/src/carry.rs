//! The correction's arm moves carried from frame to frame, for motion that does not react to them (a fixed
//! bout corrected offline, a replayed capture in the coupled loop). Corrected alone, each frame's arm would
//! be pushed out of the opponent and snap back into it on the next, and the IK's answer can differ from
//! frame to frame: arms flicking tens of centimetres per frame. Carried, a frame's elbow and wrist moves are
//! applied to the next frame's proposal before it is corrected, and given back geometrically (a share
//! [`ARM_CARRY_KEPT`] kept per frame) once no longer needed.

use glam::DVec3;
use ringside_motion::rigid::project_onto_skeleton;
use ringside_motion::{Pose, Skeleton};

use crate::body::{ELBOW_JOINTS, WRIST_JOINTS};

/// The share of an arm's correction carried into the next frame (the rest is given back each frame). A small
/// share gives the arm back so fast that it flicks in and out of the opponent again; a share near 1 keeps it
/// out long enough to settle (the README's offline-correction row measures the jitter the chosen share gives).
pub const ARM_CARRY_KEPT: f64 = 0.9;
/// The arm joints whose correction is carried: elbows and wrists.
pub const CARRIED_ARM_JOINTS: [usize; 4] = [ELBOW_JOINTS[0], WRIST_JOINTS[0], ELBOW_JOINTS[1], WRIST_JOINTS[1]];
/// Carried moves shorter than this (m) are dropped.
const NEGLIGIBLE_M: f64 = 1e-4;

/// One fighter's carried arm moves (relative to the root's own move), metres.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmCarry {
    moves: [DVec3; CARRIED_ARM_JOINTS.len()],
}

impl ArmCarry {
    /// Decays the carried moves by one frame and applies them to `pose`, putting the moved joints back on
    /// `skeleton`'s bones. Returns whether anything was applied.
    pub fn apply(&mut self, skeleton: &Skeleton, pose: &mut Pose) -> bool {
        let mut moved = false;
        for (m, &j) in self.moves.iter_mut().zip(&CARRIED_ARM_JOINTS) {
            *m *= ARM_CARRY_KEPT;
            if m.length() > NEGLIGIBLE_M {
                pose.positions[j] += *m;
                moved = true;
            } else {
                *m = DVec3::ZERO;
            }
        }
        if moved {
            *pose = project_onto_skeleton(skeleton, pose);
        }
        moved
    }

    /// Adds what the correction did to the arms of `proposed` (beyond the root's move) to the carry.
    pub fn absorb(&mut self, proposed: &Pose, corrected: &Pose) {
        let d = corrected.positions[0] - proposed.positions[0];
        for (m, &j) in self.moves.iter_mut().zip(&CARRIED_ARM_JOINTS) {
            *m += corrected.positions[j] - proposed.positions[j] - d;
        }
    }

    /// The largest carried move, metres.
    pub fn largest_m(&self) -> f64 {
        self.moves.iter().map(|m| m.length()).fold(0.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ringside_motion::skeleton::J;

    #[test]
    fn a_carried_move_is_applied_then_given_back_geometrically() {
        // A straight chain: any pose with these positions is rigid on its own skeleton.
        let mut pose = Pose::default();
        for j in 0..J {
            pose.positions[j] = DVec3::new(0.0, 1.0 + 0.01 * j as f64, 0.0);
        }
        let skeleton = Skeleton::measure(&pose);
        let mut corrected = pose;
        let w = WRIST_JOINTS[0];
        corrected.positions[w].x += 0.1;
        let mut c = ArmCarry::default();
        c.absorb(&pose, &corrected);
        assert!((c.largest_m() - 0.1).abs() < 1e-12);
        // A root move is not an arm move.
        let mut c2 = ArmCarry::default();
        c2.absorb(&pose, &pose.translated(DVec3::new(0.3, 0.0, 0.0)));
        assert!(c2.largest_m() < 1e-12);
        let mut next = pose;
        assert!(c.apply(&skeleton, &mut next));
        assert!((c.largest_m() - 0.1 * ARM_CARRY_KEPT).abs() < 1e-12);
        assert!(next.positions[w].x > 0.0, "the wrist is moved the carried way");
        assert!(ringside_motion::rigid::max_bone_error_m(&skeleton, &next) < 1e-6);
        for _ in 0..200 {
            c.apply(&skeleton, &mut next.clone());
        }
        assert_eq!(c.largest_m(), 0.0, "given back completely");
    }
}
