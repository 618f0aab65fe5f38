//! The dynamic world in MuJoCo (cargo feature `mujoco`): the same bodies ([`super::mjcf`]), targets and
//! control laws ([`super::control`]) as the Rapier world ([`super::world`]), integrated by the other
//! engine, to cross-check it.
//!
//! What differs is what each engine does best. Rapier solves each joint's PD motor as a soft constraint
//! (implicit stiffness and damping). Here the joints are reduced coordinates (exact, no drift), the PD
//! damping is the ball joint's `damping`, implicit in MuJoCo's `implicitfast` integrator, and the
//! stiffness is an explicit torque, which needs a small step: MuJoCo steps once per Rapier solver
//! substep (`rate_hz × solver_substeps`, 1920 Hz by default), the targets interpolated on every step.
//! The per-axis torque cap is applied to the whole PD torque, the implicit damping included at the
//! step's velocity. The static torques and the residual root force are the Rapier world's, applied as
//! `xfrc_applied`. Contact softness is the Rapier world's 90 Hz between links as a time constant, for the
//! floor too (Rapier's floor contacts are stiffer); MuJoCo combines two
//! frictions by their maximum (Rapier: their mean), so a body capsule on the floor grips a little more.

use std::sync::Arc;

use glam::{DQuat, DVec3};
use mujoco_rs::mujoco_c::{mj_comPos, mj_comVel, mj_kinematics};
use mujoco_rs::prelude::{MjData, MjModel, MjtObjBase};
use ringside_motion::skeleton::{parent, HANDS, HEAD, J, TOES};
use ringside_motion::Pose;

use super::articulation::{link_of_joint, parent_link, soles, LINK_JOINTS, N_LINKS};
use super::control::{check_world_inputs, checked_assist, judge_pose, pose_of_links, residual, static_torques, FrameTargets, LinkMass, RootState, Target};
use super::mjcf::{dynamic_mjcf, mujoco_timestep_s, FIGHTERS};
use super::params::{DynamicParams, GRAVITY_MPS2};
use super::world::{DynamicFrame, PairImpulse};
use crate::body::{BodyModel, N_CAPSULES};
use crate::contacts::Ring;
use crate::error::{PhysicsError, Result};

/// What a geom of the model is.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Floor,
    Capsule(usize, usize),
    Sole(usize, usize),
    Other,
}

/// One link's state, world frame.
#[derive(Clone, Copy, Debug, Default)]
struct LinkState {
    origin: DVec3,
    rotation: DQuat,
    com: DVec3,
    /// Velocity of the centre of mass, m/s.
    velocity: DVec3,
    /// Angular velocity, rad/s.
    angular_velocity: DVec3,
    mass_kg: f64,
}

/// Both fighters' simulated bodies in MuJoCo.
pub struct MujocoDynamicWorld {
    params: DynamicParams,
    models: [Arc<BodyModel>; 2],
    data: MjData<Box<MjModel>>,
    /// MuJoCo body id of each link.
    bodies: [[usize; N_LINKS]; 2],
    parts: Vec<Part>,
    /// Each fighter's soles (left, right): heel and toe ends in the ankle link's frame.
    soles: [[(DVec3, DVec3); 2]; 2],
    mass_kg: [f64; 2],
    prev: [Target; 2],
    head_vel: [(DVec3, DVec3); 2],
    assist_bw: [f64; 2],
    frame: DynamicFrame,
    /// The forces and torques of one physics step, per MuJoCo body (reused: a step allocates nothing).
    xfrc: Vec<[f64; 6]>,
}

fn quat_of(q: [f64; 4]) -> DQuat {
    DQuat::from_xyzw(q[1], q[2], q[3], q[0])
}

impl MujocoDynamicWorld {
    /// The two fighters standing at their first poses, at rest, inside `ring` (as
    /// [`super::DynamicWorld::new`]).
    pub fn new(models: [Arc<BodyModel>; 2], params: DynamicParams, ring: &Ring, first: &[Pose; 2]) -> Result<MujocoDynamicWorld> {
        check_world_inputs(&models, &params)?;
        let mut clamped = 0;
        let prev = [0, 1].map(|f| Target::of(&models[f], &first[f], &params, &mut clamped).0);
        let starts = [prev[0].pose(&models[0]), prev[1].pose(&models[1])];
        let sole_ends = [soles(&starts[0]), soles(&starts[1])];
        let xml = dynamic_mjcf([&models[0], &models[1]], [&sole_ends[0], &sole_ends[1]], &params, ring);
        let model = MjModel::from_xml_string(&xml).map_err(|e| PhysicsError::Engine(format!("MuJoCo rejected the generated dynamic MJCF: {e}")))?;
        let id = |kind: MjtObjBase, name: &str| -> Result<usize> {
            model.name_to_id(kind, name).ok_or_else(|| PhysicsError::Engine(format!("the dynamic MJCF has no {name}")))
        };
        let mut bodies = [[0usize; N_LINKS]; 2];
        for f in 0..2 {
            for (l, b) in bodies[f].iter_mut().enumerate() {
                *b = id(MjtObjBase::mjOBJ_BODY, &format!("{}_l{l}", FIGHTERS[f]))?;
            }
        }
        let mut parts = vec![Part::Other; model.ffi().ngeom as usize];
        parts[id(MjtObjBase::mjOBJ_GEOM, "floor")?] = Part::Floor;
        for f in 0..2 {
            for i in 0..N_CAPSULES {
                parts[id(MjtObjBase::mjOBJ_GEOM, &format!("{}_c{i}", FIGHTERS[f]))?] = Part::Capsule(f, i);
            }
            for side in 0..2 {
                parts[id(MjtObjBase::mjOBJ_GEOM, &format!("{}_sole{side}", FIGHTERS[f]))?] = Part::Sole(f, side);
            }
        }
        let mut adr = [[0usize; N_LINKS]; 2];
        for f in 0..2 {
            for (l, a) in adr[f].iter_mut().enumerate() {
                let name = if l == 0 { format!("{}_root", FIGHTERS[f]) } else { format!("{}_j{l}", FIGHTERS[f]) };
                *a = model.jnt_qposadr()[id(MjtObjBase::mjOBJ_JOINT, &name)?] as usize;
            }
        }
        let nbody = model.ffi().nbody as usize;
        let mut data = MjData::new(Box::new(model));
        let qpos = data.qpos_mut();
        for f in 0..2 {
            let t = &prev[f];
            for (l, &j) in LINK_JOINTS.iter().enumerate() {
                let q = t.local[j];
                let a = adr[f][l];
                if l == 0 {
                    qpos[a..a + 7].copy_from_slice(&[t.root.x, t.root.y, t.root.z, q.w, q.x, q.y, q.z]);
                } else {
                    qpos[a..a + 4].copy_from_slice(&[q.w, q.x, q.y, q.z]);
                }
            }
        }
        data.forward();
        let mass_kg = [0, 1].map(|f| models[f].total_mass_kg + 2.0 * params.glove_mass_kg);
        let mut out = MujocoDynamicWorld {
            params,
            models,
            data,
            bodies,
            parts,
            soles: sole_ends,
            mass_kg,
            prev,
            head_vel: [(DVec3::ZERO, DVec3::ZERO); 2],
            assist_bw: [params.assist; 2],
            frame: DynamicFrame::default(),
            xfrc: vec![[0.0; 6]; nbody],
        };
        for f in 0..2 {
            out.head_vel[f] = out.head_velocity(f);
        }
        Ok(out)
    }

    /// Positions and velocities of every body from the current qpos and qvel (after a step, MuJoCo's are
    /// still those from before it), without collision or the solver.
    fn update_kinematics(&mut self) {
        // SAFETY: valid model and data pointers owned by `self.data`.
        unsafe {
            let m: *const _ = self.data.model().ffi();
            let d: *mut _ = self.data.ffi_mut();
            mj_kinematics(m, d);
            mj_comPos(m, d);
            mj_comVel(m, d);
        }
    }

    /// Each fighter's simulated mass, kg (body and gloves).
    pub fn mass_kg(&self) -> [f64; 2] {
        self.mass_kg
    }

    /// The last frame's report.
    pub fn frame(&self) -> &DynamicFrame {
        &self.frame
    }

    /// Changes fighter `f`'s assist cap (body weights, 0 to 10) from the next step on.
    pub fn set_assist(&mut self, f: usize, assist: f64) -> Result<()> {
        self.assist_bw[f] = checked_assist(&self.params, assist)?;
        Ok(())
    }

    fn link(&self, f: usize, l: usize) -> LinkState {
        let b = self.bodies[f][l];
        let v = self.data.object_velocity(MjtObjBase::mjOBJ_BODY, b, false);
        LinkState {
            origin: DVec3::from_array(self.data.xpos()[b]),
            rotation: quat_of(self.data.xquat()[b]).normalize(),
            com: DVec3::from_array(self.data.xipos()[b]),
            velocity: DVec3::new(v[3], v[4], v[5]),
            angular_velocity: DVec3::new(v[0], v[1], v[2]),
            mass_kg: self.data.model().body_mass()[b],
        }
    }

    fn head_velocity(&self, f: usize) -> (DVec3, DVec3) {
        let s = self.link(f, link_of_joint(HEAD).expect("head link"));
        (s.velocity, s.angular_velocity)
    }

    /// Each fighter's glove speeds (left, right), m/s: the hand links' speed.
    pub fn glove_speeds_mps(&self) -> [[f64; 2]; 2] {
        [0, 1].map(|f| HANDS.map(|j| self.link(f, link_of_joint(j).expect("hand link")).velocity.length()))
    }

    /// Fighter `f`'s soles on the floor in the contacts of the last collision: heel and toe ends, world
    /// frame.
    fn soles_on_floor(&self, f: usize, links: &[LinkState; N_LINKS], soles: &[(DVec3, DVec3); 2]) -> [Option<(DVec3, DVec3)>; 2] {
        let mut down = [false; 2];
        for c in self.data.contact() {
            let (a, b) = (self.parts[c.geom[0] as usize], self.parts[c.geom[1] as usize]);
            for (x, y) in [(a, b), (b, a)] {
                if let (Part::Sole(g, side), Part::Floor) = (x, y) {
                    if g == f {
                        down[side] = true;
                    }
                }
            }
        }
        std::array::from_fn(|side| {
            down[side].then(|| {
                let ankle = links[link_of_joint(parent(TOES[side]).expect("ankle")).expect("ankle link")];
                (ankle.origin + ankle.rotation * soles[side].0, ankle.origin + ankle.rotation * soles[side].1)
            })
        })
    }

    /// Simulates one frame of `dt_s` seconds towards `targets` and writes the simulated poses into `out`
    /// (as [`super::DynamicWorld::step`]). On error (a non-finite state) `out` is unchanged.
    pub fn step(&mut self, targets: &[Pose; 2], dt_s: f64, out: &mut [Pose; 2]) -> Result<&DynamicFrame> {
        let steps = ((dt_s * self.params.rate_hz).round() as usize).max(1);
        let h = dt_s / steps as f64;
        let sub = self.params.solver_substeps as usize;
        let hm = h / sub as f64;
        if (hm - mujoco_timestep_s(&self.params)).abs() > 1e-12 {
            // SAFETY: the timestep is read by the next mj_step2 only; no other reference to the model is alive.
            unsafe { self.data.model_mut().ffi_mut().opt.timestep = hm };
        }
        let mut frame = DynamicFrame { steps: steps as u32, ..Default::default() };
        let owned = self.models.clone();
        let models = [&*owned[0], &*owned[1]];
        let FrameTargets { cur, rigid, joint_omega, root_vel, root_omega } =
            FrameTargets::new(models, &self.prev, targets, &self.params, dt_s, &mut frame.clamped_targets);
        let sole_ends = self.soles;
        let mut pairs: Vec<PairImpulse> = Vec::new();
        let total = (steps * sub) as f64;
        for k in 0..steps {
            let mut step_pairs: Vec<PairImpulse> = Vec::new();
            for s in 0..sub {
                let a = (k * sub + s + 1) as f64 / total;
                self.data.step1();
                let mut xfrc = std::mem::take(&mut self.xfrc);
                xfrc.fill([0.0; 6]);
                for f in 0..2 {
                    let t = self.prev[f].lerp(&cur[f], a);
                    let links: [LinkState; N_LINKS] = std::array::from_fn(|l| self.link(f, l));
                    self.drive_joints(f, &t, &joint_omega[f], &links, &mut xfrc);
                    let masses = links.map(|s| LinkMass { mass_kg: s.mass_kg, com: s.com, origin: s.origin });
                    let on_link = static_torques(&masses, self.soles_on_floor(f, &links, &sole_ends[f]), &self.params);
                    for l in 0..N_LINKS {
                        add(&mut xfrc[self.bodies[f][l]], DVec3::ZERO, on_link[l]);
                    }
                    let r = &links[0];
                    let root = RootState { position: r.origin, velocity: r.velocity, rotation: r.rotation, angular_velocity: r.angular_velocity };
                    let (force, torque, capped) = residual(&self.params, self.assist_bw[f], self.mass_kg[f], &root, &t, root_vel[f], root_omega[f]);
                    add(&mut xfrc[self.bodies[f][0]], force, torque);
                    frame.assist_force_n[f] += force.length() / total;
                    frame.assist_torque_nm[f] += torque.length() / total;
                    frame.assist_work_j[f] += force.dot(r.velocity).abs() * hm;
                    frame.assist_capped[f] |= capped;
                }
                self.data.xfrc_applied_mut().copy_from_slice(&xfrc);
                self.xfrc = xfrc;
                self.data.step2();
                self.collect_contacts(hm, steps * sub, &mut step_pairs, &mut frame);
            }
            self.update_kinematics();
            for p in step_pairs {
                let peak = p.impulse_ns / h;
                match pairs.iter_mut().find(|q| q.capsule_a == p.capsule_a && q.capsule_b == p.capsule_b) {
                    Some(q) => {
                        q.impulse_ns += p.impulse_ns;
                        q.peak_force_n = q.peak_force_n.max(peak);
                    }
                    None => pairs.push(PairImpulse { peak_force_n: peak, ..p }),
                }
            }
            for f in 0..2 {
                let (v, w) = self.head_velocity(f);
                let (v0, w0) = self.head_vel[f];
                frame.head_peak_accel_g[f] = frame.head_peak_accel_g[f].max(((v - v0).length() / h) / GRAVITY_MPS2);
                frame.head_peak_rot_accel_radps2[f] = frame.head_peak_rot_accel_radps2[f].max((w - w0).length() / h);
                self.head_vel[f] = (v, w);
            }
        }
        pairs.sort_by_key(|p| (p.capsule_a, p.capsule_b));
        frame.pairs = pairs;
        let mut poses = [Pose::default(); 2];
        for f in 0..2 {
            let links: [(DVec3, DQuat); N_LINKS] = std::array::from_fn(|l| {
                let s = self.link(f, l);
                (s.origin, s.rotation)
            });
            poses[f] = pose_of_links(models[f], &links, &cur[f]);
            judge_pose(&mut frame, f, &poses[f], &rigid[f], &self.params, self.mass_kg[f], " (MuJoCo)")?;
        }
        self.prev = cur;
        *out = poses;
        self.frame = frame;
        Ok(&self.frame)
    }

    /// Fighter `f`'s PD torques towards `t`, added to `xfrc` as equal and opposite torques on each joint's
    /// two links. Each joint's error and velocity are taken in its target frame (the parent's frame
    /// turned by the target's local rotation), as Rapier's motors take them, and capped per axis.
    fn drive_joints(&self, f: usize, t: &Target, omega: &[DVec3; J], links: &[LinkState; N_LINKS], xfrc: &mut [[f64; 6]]) {
        for l in 1..N_LINKS {
            let j = LINK_JOINTS[l];
            let p = parent_link(l).expect("non-root link");
            let g = self.params.gains_of_link(l);
            let (child, par) = (&links[l], &links[p]);
            let frame = (par.rotation * t.local[j]).normalize();
            let mut d = frame * child.rotation.inverse();
            if d.w < 0.0 {
                d = -d;
            }
            let error = frame.inverse() * d.to_scaled_axis();
            let relative = frame.inverse() * (child.angular_velocity - par.angular_velocity);
            let target_velocity = t.local[j].inverse() * omega[j];
            let full = g.kp_nm_per_rad * error + g.kd_nms_per_rad * (target_velocity - relative);
            let capped = full.clamp(DVec3::splat(-g.max_torque_nm), DVec3::splat(g.max_torque_nm));
            // The joint's damping (−kd · relative) is MuJoCo's, implicit: the explicit part is the rest.
            let explicit = frame * (capped + g.kd_nms_per_rad * relative);
            add(&mut xfrc[self.bodies[f][l]], DVec3::ZERO, explicit);
            add(&mut xfrc[self.bodies[f][p]], DVec3::ZERO, -explicit);
        }
    }

    /// Adds one MuJoCo step's cross-fighter contact impulses to `pairs`, and the floor's push on each sole
    /// to `frame` (averaged over the frame's `n_steps` MuJoCo steps).
    fn collect_contacts(&self, hm: f64, n_steps: usize, pairs: &mut Vec<PairImpulse>, frame: &mut DynamicFrame) {
        for (i, c) in self.data.contact().iter().enumerate() {
            let (a, b) = (self.parts[c.geom[0] as usize], self.parts[c.geom[1] as usize]);
            let normal = self.data.contact_force(i)[0].max(0.0);
            match (a, b) {
                (Part::Capsule(fa, ia), Part::Capsule(fb, ib)) if fa != fb => {
                    let (ca, cb) = if fa == 0 { (ia, ib) } else { (ib, ia) };
                    let impulse = normal * hm;
                    if impulse <= 0.0 {
                        continue;
                    }
                    match pairs.iter_mut().find(|p| p.capsule_a == ca && p.capsule_b == cb) {
                        Some(p) => p.impulse_ns += impulse,
                        None => pairs.push(PairImpulse { capsule_a: ca, capsule_b: cb, impulse_ns: impulse, peak_force_n: 0.0 }),
                    }
                }
                (Part::Sole(f, side), Part::Floor) | (Part::Floor, Part::Sole(f, side)) => {
                    frame.sole_force_n[f][side] += normal / n_steps as f64;
                }
                _ => {}
            }
        }
    }
}

fn add(x: &mut [f64; 6], force: DVec3, torque: DVec3) {
    for k in 0..3 {
        x[k] += force[k];
        x[3 + k] += torque[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The head's spin about the neck after the blow, rad/s: a free neck swings past 1 rad.
    const SPIN_RAD_S: f64 = 60.0;

    /// The neck ball joint's largest rotation angle, rad, read after every physics step of the 0.5 s after
    /// the head is set spinning sideways at a speed no motor can stop in time, the neck group's limit at
    /// `limit_rad` (as the Rapier world's test, `world::tests`).
    fn neck_swing_after_a_blow(limit_rad: f64) -> f64 {
        let (models, params, pose) = crate::dynamic::guards_with_neck_limit(limit_rad);
        let mut world = MujocoDynamicWorld::new(models, params, &Ring::default(), &pose).unwrap();
        let name = format!("{}_j{}", FIGHTERS[0], link_of_joint(HEAD).unwrap());
        let joint = world.data.model().name_to_id(MjtObjBase::mjOBJ_JOINT, &name).unwrap();
        let (qpos, dof) = (world.data.model().jnt_qposadr()[joint] as usize, world.data.model().jnt_dofadr()[joint] as usize);
        world.data.qvel_mut()[dof + 2] = SPIN_RAD_S;
        crate::dynamic::widest_in_half_a_second(&mut world, &pose, params.rate_hz, |w| {
            quat_of(w.data.qpos()[qpos..qpos + 4].try_into().unwrap()).normalize().to_scaled_axis().length()
        })
    }

    #[test]
    fn a_joint_struck_past_its_limit_is_held_there() {
        crate::dynamic::assert_the_neck_limit_holds(neck_swing_after_a_blow);
    }
}
