//! The MuJoCo contact world (cargo feature `mujoco`): the same capsules as [`crate::world::ContactWorld`],
//! posed through free joints and collided with `mj_kinematics` + `mj_collision` only (no dynamics).

use mujoco_rs::mujoco_c::{mj_collision, mj_kinematics};
use mujoco_rs::prelude::{MjData, MjModel};

use crate::body::{BodyModel, Segment, N_CAPSULES};
use crate::crosscheck::{deepest_per_pair, PairDepth};
use crate::error::PhysicsError;
use crate::mjcf::{bout_mjcf, capsule_of_geom, FIRST_CAPSULE_GEOM};

/// The two fighters' capsules in a MuJoCo model, collided frame by frame to cross-check the Rapier world.
pub struct MujocoWorld {
    data: MjData<Box<MjModel>>,
    radii: [[f64; N_CAPSULES]; 2],
    pairs: Vec<PairDepth>,
}

impl MujocoWorld {
    /// A MuJoCo world for the two body models in a square ring of half side `ring_half_side_m` (metres).
    pub fn new(models: [&BodyModel; 2], ring_half_side_m: f64) -> Result<MujocoWorld, PhysicsError> {
        let xml = bout_mjcf(models, ring_half_side_m);
        let model = MjModel::from_xml_string(&xml)
            .map_err(|e| PhysicsError::Engine(format!("MuJoCo rejected the generated MJCF: {e}")))?;
        let ngeom = model.ffi().ngeom as usize;
        if ngeom != FIRST_CAPSULE_GEOM + 2 * N_CAPSULES {
            return Err(PhysicsError::Engine(format!("the MJCF has {ngeom} geoms, expected {}", 1 + 2 * N_CAPSULES)));
        }
        let radii = [0, 1].map(|f| std::array::from_fn(|c| models[f].radius(c)));
        Ok(MujocoWorld { data: MjData::new(Box::new(model)), radii, pairs: Vec::new() })
    }

    /// Poses every capsule body at its segment (centre and the rotation taking local z onto the segment),
    /// sets each capsule's half-length, and collides.
    pub fn contacts_of_segments(&mut self, segs: &[[Segment; N_CAPSULES]; 2]) -> &[PairDepth] {
        {
            // SAFETY: geom sizes and bounding volumes may change between collision queries; nothing else
            // of the model is touched and no other reference to it is alive.
            let model = unsafe { self.data.model_mut() };
            for (f, fighter) in segs.iter().enumerate() {
                for (c, s) in fighter.iter().enumerate() {
                    let g = FIRST_CAPSULE_GEOM + f * N_CAPSULES + c;
                    let half = (0.5 * s.length()).max(1e-6);
                    let r = self.radii[f][c];
                    model.geom_size_mut()[g] = [r, half, 0.0];
                    model.geom_rbound_mut()[g] = r + half;
                    model.geom_aabb_mut()[g] = [0.0, 0.0, 0.0, r, r, r + half];
                }
            }
        }
        let qpos = self.data.qpos_mut();
        for (f, fighter) in segs.iter().enumerate() {
            for (c, s) in fighter.iter().enumerate() {
                let k = 7 * (f * N_CAPSULES + c);
                let mid = 0.5 * (s.a + s.b);
                let q = glam::DQuat::from_rotation_arc(glam::DVec3::Z, (s.b - s.a).normalize_or(glam::DVec3::Z));
                qpos[k..k + 7].copy_from_slice(&[mid.x, mid.y, mid.z, q.w, q.x, q.y, q.z]);
            }
        }
        // SAFETY: valid model and data pointers owned by `self.data`.
        unsafe {
            let m: *const _ = self.data.model().ffi();
            let d: *mut _ = self.data.ffi_mut();
            mj_kinematics(m, d);
            mj_collision(m, d);
        }
        let raw = self.data.contact().iter().filter_map(|c| {
            let (fa, ca) = capsule_of_geom(c.geom1 as usize)?;
            let (fb, cb) = capsule_of_geom(c.geom2 as usize)?;
            let depth_m = -c.dist;
            match (fa, fb) {
                (0, 1) => Some(PairDepth { capsule_a: ca, capsule_b: cb, depth_m }),
                (1, 0) => Some(PairDepth { capsule_a: cb, capsule_b: ca, depth_m }),
                _ => None,
            }
        });
        self.pairs = deepest_per_pair(raw);
        &self.pairs
    }
}
