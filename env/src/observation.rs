//! The observation of one fighter: a flat float32 vector, everything in the fighter's own root frame.
//!
//! | offset | length | content |
//! |---|---|---|
//! | 0 | 256 | own agent feature of the last frame (Eq. 2: 21 × [pos, rot6D, vel], r_off, r_dir), raw units (m, m/s) |
//! | 256 | 252 | opponent feature (Eq. 3) in the own root frame |
//! | 508 | 5 | root info R (Eq. 5): [distance to the ring centre, own root in the opponent's previous root frame (x, z, sin, cos)] |
//! | 513 | 8 | contact and hit summary of the last step: penetrating pairs, max depth (m), hits landed, hits received, blocks made, impulse landed (N·s), impulse received (N·s), 1 if corrected |
//! | 521 | 4 | ring: own root x and z over the ring's half side, distance to the nearest rope (m), 1 if outside |
//! | 525 | 1 | time: frames elapsed over max_frames |

use glam::DVec3;
use ringside_motion::features::{agent_feature, opponent_feature, root_info, velocities, AGENT_DIM, OPPONENT_DIM, ROOT_INFO_DIM};
use ringside_motion::root::root_frame;

use crate::fighter::Fighter;

pub const CONTACT_OFFSET: usize = AGENT_DIM + OPPONENT_DIM + ROOT_INFO_DIM;
pub const CONTACT_DIM: usize = 8;
pub const RING_OFFSET: usize = CONTACT_OFFSET + CONTACT_DIM;
pub const RING_DIM: usize = 4;
pub const TIME_OFFSET: usize = RING_OFFSET + RING_DIM;
/// Length of one fighter's observation.
pub const OBS_DIM: usize = TIME_OFFSET + 1;

/// The per-fighter figures of the last step that enter the observation and the reward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepContact {
    pub penetrating_pairs: f32,
    pub max_depth_m: f32,
    pub hits_landed: f32,
    pub hits_received: f32,
    pub blocks: f32,
    pub impulse_landed_ns: f32,
    pub impulse_received_ns: f32,
    pub corrected: bool,
}

/// Writes fighter `own`'s observation against `opp` into `out` (length [`OBS_DIM`]).
#[allow(clippy::too_many_arguments)]
pub fn write_observation(
    out: &mut [f32],
    own: &Fighter,
    opp: &Fighter,
    centre: DVec3,
    contact: &StepContact,
    ring_half_m: f64,
    time_fraction: f64,
    fps: f64,
) {
    // Root frames derived from the corrected poses, as the training features are (spec §2.1).
    let own_root = root_frame(own.pose());
    let own_vel = velocities(&own.previous, own.pose(), fps);
    out[..AGENT_DIM].copy_from_slice(&agent_feature(&root_frame(&own.previous), &own_root, own.pose(), &own_vel));
    let opp_vel = velocities(&opp.previous, opp.pose(), fps);
    out[AGENT_DIM..AGENT_DIM + OPPONENT_DIM].copy_from_slice(&opponent_feature(&own_root, opp.pose(), &opp_vel));
    out[AGENT_DIM + OPPONENT_DIM..CONTACT_OFFSET].copy_from_slice(&root_info(&own_root, &root_frame(&opp.previous), centre));
    let c = contact;
    out[CONTACT_OFFSET..RING_OFFSET].copy_from_slice(&[
        c.penetrating_pairs,
        c.max_depth_m,
        c.hits_landed,
        c.hits_received,
        c.blocks,
        c.impulse_landed_ns,
        c.impulse_received_ns,
        c.corrected as u8 as f32,
    ]);
    let p = own_root.position;
    let to_rope = ring_half_m - p.x.abs().max(p.z.abs());
    out[RING_OFFSET..TIME_OFFSET].copy_from_slice(&[
        (p.x / ring_half_m) as f32,
        (p.z / ring_half_m) as f32,
        to_rope as f32,
        (to_rope < 0.0) as u8 as f32,
    ]);
    out[TIME_OFFSET] = time_fraction as f32;
}
