//! What a predicted fighter's history shows of its simulated body under `PolicyFeedback::Contact`: its
//! target moved by what the contacts did this frame, measured against a contact-free twin of the bout.
//!
//! Why not the simulated pose itself: the policy goes on from whatever its history shows, and a body
//! tracking its target lags it by centimetres; fed that lag it follows it (the body sinks, the punches slow)
//! and stops boxing (`docs/research-log/policy-in-dynamic.md`). The twin (the same bodies and targets, the
//! fighters passing through each other) lags the same way, so the simulated pose less the twin's is what
//! the opponent did to the body: the part of the simulation the policy must react to.

use glam::{DMat3, DVec3};
use ringside_motion::skeleton::J;
use ringside_motion::Pose;

/// How far contact has moved a body from its contact-free twin, joint by joint: positions (metres,
/// world) and rotations (world frame, from the twin's joint to the body's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactDisplacement {
    positions: [DVec3; J],
    rotations: [DMat3; J],
}

impl ContactDisplacement {
    /// No displacement: a body nothing has touched.
    pub const NONE: ContactDisplacement = ContactDisplacement { positions: [DVec3::ZERO; J], rotations: [DMat3::IDENTITY; J] };

    /// The `simulated` body against its `untouched` twin.
    pub fn between(simulated: &Pose, untouched: &Pose) -> ContactDisplacement {
        let mut d = ContactDisplacement::NONE;
        for j in 0..J {
            d.positions[j] = simulated.positions[j] - untouched.positions[j];
            d.rotations[j] = simulated.rotations[j] * untouched.rotations[j].transpose();
        }
        d
    }

    /// `target` moved by what this displacement adds to `before` (the last frame's). Only the change is
    /// applied: the target already goes on from a history that holds the earlier displacement, and adding
    /// the whole of it every frame would push the body again on every frame a contact lasts.
    pub fn applied_since(&self, before: &ContactDisplacement, target: &Pose) -> Pose {
        let mut out = *target;
        for j in 0..J {
            out.positions[j] += self.positions[j] - before.positions[j];
            out.rotations[j] = self.rotations[j] * before.rotations[j].transpose() * target.rotations[j];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(shift: DVec3, yaw: f64) -> Pose {
        let mut p = Pose::default();
        for j in 0..J {
            p.positions[j] = DVec3::new(0.1 * j as f64, 1.0, 0.0) + shift;
            p.rotations[j] = DMat3::from_rotation_y(yaw + 0.05 * j as f64);
        }
        p
    }

    fn close(a: &Pose, b: &Pose) -> bool {
        (0..J).all(|j| {
            (a.positions[j] - b.positions[j]).length() < 1e-12
                && (a.rotations[j] - b.rotations[j]).abs().to_cols_array().iter().all(|&e| e < 1e-12)
        })
    }

    #[test]
    fn untouched_the_view_is_the_target_and_a_push_moves_it_once() {
        let target = pose(DVec3::ZERO, 0.3);
        // The body lags its target as its twin does: no contact, nothing to show.
        let twin = pose(DVec3::new(0.0, -0.02, 0.01), 0.25);
        let none = ContactDisplacement::between(&twin, &twin);
        assert!(close(&none.applied_since(&ContactDisplacement::NONE, &target), &target));
        // A blow moves the body 5 cm back and turns it 0.2 rad more than its twin.
        let pushed = ContactDisplacement::between(&pose(DVec3::new(-0.05, -0.02, 0.01), 0.45), &twin);
        let mut moved = pose(DVec3::new(-0.05, 0.0, 0.0), 0.3);
        for j in 0..J {
            moved.rotations[j] = DMat3::from_rotation_y(0.2) * target.rotations[j];
        }
        assert!(close(&pushed.applied_since(&ContactDisplacement::NONE, &target), &moved));
        // On the next frame the body is still 5 cm off its twin: the view, which already went on from the
        // moved frame, is not moved again.
        assert!(close(&pushed.applied_since(&pushed, &target), &target));
    }
}
