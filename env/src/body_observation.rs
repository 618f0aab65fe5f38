//! What a simulated body adds to a fighter's observation in physics `dynamic`: the block after the
//! kinematic observation ([`crate::observation`], [`crate::OBS_DIM`] numbers), so an observation is
//! `OBS_DIM + BODY_STATE_DIM` long there and `OBS_DIM` in every other mode.
//!
//! | offset (in the block) | length | content |
//! |---|---|---|
//! | 0 | 57 | every simulated link's angular velocity (19 links, [`LINK_JOINTS`] order), rad/s, in the fighter's own root frame |
//! | 57 | 19 | per link, the mean contact force of the opponent's bodies on it over the frame, N |
//! | 76 | 2 | the floor's mean normal force on each sole (left, right), N |
//! | 78 | 1 | the assist in use: the residual root force's cap, body weights (the curriculum's knob) |
//! | 79 | 1 | the residual root force applied over the frame, body weights |
//! | 80 | 1 | 1 if the body is down (the dynamic mode's fall: the knockdown's test), else 0 |
//!
//! The joint positions and linear velocities are in the kinematic part already (the agent feature, Eq. 2,
//! of the simulated pose). Normalised like the rest (`(x − mean) / std`, clipped to ±[`crate::observation::OBS_CLIP`]) with
//! statistics fitted on dynamic bouts (`assets/observation_stats_dynamic.json`, which covers the whole
//! `OBS_DIM + BODY_STATE_DIM` observation: the kinematic part of a simulated body moves differently too).

use std::sync::OnceLock;

use glam::DMat3;
use ringside_motion::skeleton::parent;
use ringside_physics::dynamic::articulation::{capsule_joint, link_of_joint, N_LINKS};
use ringside_physics::dynamic::{DynamicWorld, GRAVITY_MPS2};

use crate::observation::ObservationStats;

/// Length of the body block.
pub const BODY_STATE_DIM: usize = 3 * N_LINKS + N_LINKS + 2 + 3;
/// Offset of the contact forces in the block.
const FORCE_OFFSET: usize = 3 * N_LINKS;
/// Offset of the sole forces in the block.
const SOLE_OFFSET: usize = FORCE_OFFSET + N_LINKS;
/// Offset of the assist figures in the block.
const ASSIST_OFFSET: usize = SOLE_OFFSET + 2;

/// The bundled statistics of dynamic observations (compiled in).
pub fn dynamic_observation_stats() -> &'static ObservationStats {
    static STATS: OnceLock<ObservationStats> = OnceLock::new();
    STATS.get_or_init(|| {
        serde_json::from_str(include_str!("../../assets/observation_stats_dynamic.json"))
            .expect("assets/observation_stats_dynamic.json is valid (a unit test checks it)")
    })
}

/// The link a body capsule of fighter `f`'s model rides on (a toe's capsule on its ankle's).
fn capsule_link(world: &DynamicWorld, f: usize, capsule: usize) -> usize {
    let j = capsule_joint(&world.models()[f], capsule);
    link_of_joint(j).or_else(|| parent(j).and_then(link_of_joint)).expect("every capsule rides on a link")
}

/// Writes fighter `f`'s body block (length [`BODY_STATE_DIM`]) from the world's last frame; `root_rotation` is the
/// fighter's own root frame (yaw only, root to world), `frame_s` the frame's length in seconds.
pub fn write_body_observation(out: &mut [f32], world: &DynamicWorld, f: usize, root_rotation: &DMat3, frame_s: f64) {
    debug_assert_eq!(out.len(), BODY_STATE_DIM);
    let to_root = root_rotation.transpose();
    for (l, (_, w)) in world.link_velocities(f).iter().enumerate() {
        let w = to_root * *w;
        out[3 * l..3 * l + 3].copy_from_slice(&[w.x as f32, w.y as f32, w.z as f32]);
    }
    let frame = world.frame();
    out[FORCE_OFFSET..SOLE_OFFSET].fill(0.0);
    for p in &frame.pairs {
        let capsule = if f == 0 { p.capsule_a } else { p.capsule_b };
        out[FORCE_OFFSET + capsule_link(world, f, capsule)] += (p.impulse_ns / frame_s) as f32;
    }
    out[SOLE_OFFSET] = frame.sole_force_n[f][0] as f32;
    out[SOLE_OFFSET + 1] = frame.sole_force_n[f][1] as f32;
    let weight_n = world.mass_kg()[f] * GRAVITY_MPS2;
    out[ASSIST_OFFSET] = world.assist_bw(f) as f32;
    out[ASSIST_OFFSET + 1] = (frame.assist_force_n[f] / weight_n) as f32;
    out[ASSIST_OFFSET + 2] = frame.fallen[f] as u8 as f32;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{OBS_DIM, STD_FLOOR};

    #[test]
    fn bundled_dynamic_statistics_fit_the_layout() {
        let s = dynamic_observation_stats();
        assert_eq!(s.mean.len(), OBS_DIM + BODY_STATE_DIM);
        assert_eq!(s.std.len(), OBS_DIM + BODY_STATE_DIM);
        assert!(s.std.iter().all(|d| d.is_finite() && *d >= STD_FLOOR));
    }
}
