//! The dynamic world: both fighters as articulated Rapier multibodies on a floor inside the ropes, each
//! joint driven towards its controller's target by a PD motor, each root held by a capped residual force.
//!
//! Per frame ([`DynamicWorld::step`]):
//! 1. each fighter's target pose is fitted onto its skeleton ([`project_onto_skeleton`]) and turned into
//!    local joint rotations (each clamped to its group's limit) and a root pose;
//! 2. the frame is split into `rate_hz · dt` physics steps; on each, the targets are interpolated from the
//!    previous frame's (slerp of every joint's local rotation and the root's, lerp of the root's position);
//! 3. every ball joint's three motors are set to the interpolated target: stiffness and damping are solved
//!    implicitly by Rapier as a soft constraint (stable PD), the torque capped per axis. Rapier's own
//!    coordinate of a three-axis ball joint is the integral of its angular velocity, not a rotation, so the
//!    motor's target is set from the true rotation error: `target = coordinate + log(q_target · q⁻¹)`;
//! 4. the root gets the residual force and torque of a PD law towards the target root, each capped at
//!    `assist` × body weight (× 1 m for the torque) and reported;
//! 5. Rapier steps: gravity, contacts with the floor, the ropes and the other fighter, the motors;
//! 6. the cross-fighter contact impulses, and the head's accelerations, are accumulated for the frame.
//!
//! The frame's poses are then read from the links: every joint where the simulation put it.

use std::sync::Arc;

use glam::{DQuat, DVec3, Quat, Vec3};
use rapier3d::prelude::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, ImpulseJointHandle, JointAxis, MotorModel,
    ColliderHandle, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle, SphericalJointBuilder,
};
use ringside_motion::skeleton::{parent, HEAD, J, TOES};
use ringside_motion::Pose;
use serde::Serialize;

use super::control::{check_world_inputs, checked_assist, judge_pose, pose_of_links, residual, static_torques, FrameTargets, LinkMass, RootState, Target};
use super::articulation::{capsule_in_link, capsule_joint, capsule_mass_kg, link_of_joint, parent_link, soles, LINK_JOINTS, N_LINKS, SOLE_RADIUS_M};
use super::params::{rope_walls, DynamicParams, BODY_FRICTION, CONTACT_FREQUENCY_HZ, GRAVITY_MPS2, ROPE_FRICTION, ROPE_HEIGHT_M};
use crate::body::{BodyModel, FOOT_CAPSULES, N_CAPSULES};
use crate::contacts::Ring;
use crate::error::Result;

/// `user_data` of the floor and the ropes.
const ENVIRONMENT: u128 = u128::MAX;

/// One cross-fighter capsule pair that pushed on each other during a frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PairImpulse {
    /// Capsule of fighter 0.
    pub capsule_a: usize,
    /// Capsule of fighter 1.
    pub capsule_b: usize,
    /// Normal contact impulse exchanged over the frame, N·s.
    pub impulse_ns: f64,
    /// Largest contact force of one physics step of the frame (its impulse over the step), N.
    pub peak_force_n: f64,
}

/// What the dynamic simulation did over one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DynamicFrame {
    /// Physics steps of the frame.
    pub steps: u32,
    /// Mean size of the residual root force over the frame's steps, N, per fighter.
    pub assist_force_n: [f64; 2],
    /// Mean size of the residual root torque, N·m.
    pub assist_torque_nm: [f64; 2],
    /// `assist_force_n` over the fighter's body weight.
    pub assist_fraction_bw: [f64; 2],
    /// Residual work of the frame: the root force's power integrated over the steps, J (absolute values).
    pub assist_work_j: [f64; 2],
    /// Whether the force or the torque reached its cap on any step of the frame.
    pub assist_capped: [bool; 2],
    /// Mean over the 21 joints of the distance between the simulated joint and its (rigid) target at the
    /// frame's end, metres.
    pub tracking_error_m: [f64; 2],
    /// The farthest joint from its target, metres.
    pub max_joint_error_m: [f64; 2],
    /// Per joint, the distance from its target, metres.
    pub joint_error_m: [[f64; J]; 2],
    /// Joint targets turned back onto their group's limit this frame.
    pub clamped_targets: [u32; 2],
    /// Height of the head joint, metres.
    pub head_height_m: [f64; 2],
    /// Tilt of the trunk (Hips → Neck) from the vertical, rad.
    pub trunk_tilt_rad: [f64; 2],
    /// Whether the fighter is down where its target is not: its head below the fall height and 0.25 m
    /// below the target's, or its trunk tilted past the fall angle and 20° more than the target's.
    pub fallen: [bool; 2],
    /// Largest linear acceleration of the head link over the frame's steps, in g (9.81 m/s²).
    pub head_peak_accel_g: [f64; 2],
    /// Largest rotational acceleration of the head link over the frame's steps, rad/s².
    pub head_peak_rot_accel_radps2: [f64; 2],
    /// Mean normal force of the floor on each sole (left, right) over the frame's steps, N, per fighter.
    pub sole_force_n: [[f64; 2]; 2],
    /// Cross-fighter capsule pairs in contact this frame, sorted by pair.
    pub pairs: Vec<PairImpulse>,
}

fn f32v(v: DVec3) -> Vec3 {
    v.as_vec3()
}

fn f64v(v: Vec3) -> DVec3 {
    v.as_dvec3()
}

fn f64q(q: Quat) -> DQuat {
    q.as_dquat()
}

fn encode(fighter: usize, part: usize) -> u128 {
    (fighter * 64 + part) as u128
}

/// `(fighter, part)` of a body collider; `None` for the floor and the ropes.
fn decode(data: u128) -> Option<(usize, usize)> {
    (data != ENVIRONMENT).then(|| ((data / 64) as usize, (data % 64) as usize))
}

/// Interaction groups: fighter 0 is group 1, fighter 1 group 2, the floor group 3, the ropes group 4. No
/// fighter collides with itself; a foot capsule does not touch the floor (the sole stands on it); the two
/// fighters touch unless `fighters_collide` is off (an ablation).
fn body_groups(f: usize, capsule: usize, fighters_collide: bool) -> InteractionGroups {
    let own = if f == 0 { Group::GROUP_1 } else { Group::GROUP_2 };
    let other = match (fighters_collide, f) {
        (false, _) => Group::NONE,
        (true, 0) => Group::GROUP_2,
        (true, _) => Group::GROUP_1,
    };
    let env = if FOOT_CAPSULES.contains(&capsule) { Group::GROUP_4 } else { Group::GROUP_3 | Group::GROUP_4 };
    InteractionGroups::new(own, other | env, InteractionTestMode::And)
}

/// The soles touch only the floor.
fn sole_groups(f: usize) -> InteractionGroups {
    let own = if f == 0 { Group::GROUP_1 } else { Group::GROUP_2 };
    InteractionGroups::new(own, Group::GROUP_3, InteractionTestMode::And)
}

/// Signed distance of `p` from the boundary of the convex hull of `pts` (positive inside; a hull of one or two
/// points has no inside, and the distance is then negative).
fn signed_distance_to_hull(pts: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let mut v: Vec<(f64, f64)> = pts.to_vec();
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    v.dedup();
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    // Andrew's monotone chain, counter-clockwise.
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &(f64, f64)>> = if pass == 0 { Box::new(v.iter()) } else { Box::new(v.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let seg_dist = |a: (f64, f64), b: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 { (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
        ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
    };
    let n = hull.len();
    if n == 0 {
        return f64::NEG_INFINITY;
    }
    let edge = (0..n).map(|i| seg_dist(hull[i], hull[(i + 1) % n])).fold(f64::INFINITY, f64::min);
    let inside = n >= 3 && (0..n).all(|i| cross(hull[i], hull[(i + 1) % n], p) >= 0.0);
    if inside { edge } else { -edge }
}

/// Both fighters' simulated bodies, the floor and the ropes.
pub struct DynamicWorld {
    params: DynamicParams,
    models: [Arc<BodyModel>; 2],
    world: PhysicsWorld,
    links: [[RigidBodyHandle; N_LINKS]; 2],
    joints: [[Option<ImpulseJointHandle>; N_LINKS]; 2],
    mass_kg: [f64; 2],
    floor: ColliderHandle,
    /// Each fighter's soles (left, right): collider, and heel and toe ends in the ankle link's frame.
    soles: [[(ColliderHandle, DVec3, DVec3); 2]; 2],
    prev: [Target; 2],
    head_vel: [(Vec3, Vec3); 2],
    /// Each fighter's assist cap, body weights.
    assist_bw: [f64; 2],
    frame: DynamicFrame,
}

impl DynamicWorld {
    /// The two fighters standing at their first poses, at rest, inside `ring`.
    pub fn new(models: [Arc<BodyModel>; 2], params: DynamicParams, ring: &Ring, first: &[Pose; 2]) -> Result<DynamicWorld> {
        check_world_inputs(&models, &params)?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vec3::new(0.0, -GRAVITY_MPS2 as f32, 0.0);
        world.integration_parameters.dt = (1.0 / params.rate_hz) as f32;
        world.integration_parameters.num_solver_iterations = params.solver_substeps as usize;
        world.integration_parameters.contact_softness.natural_frequency = CONTACT_FREQUENCY_HZ as f32;
        let floor_groups = InteractionGroups::new(Group::GROUP_3, Group::GROUP_1 | Group::GROUP_2, InteractionTestMode::And);
        let rope_groups = InteractionGroups::new(Group::GROUP_4, Group::GROUP_1 | Group::GROUP_2, InteractionTestMode::And);
        let floor_body = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vec3::new(0.0, -0.5, 0.0)));
        let floor = world.colliders.insert_with_parent(
            ColliderBuilder::cuboid(20.0, 0.5, 20.0)
                .friction(params.floor_friction as f32)
                .collision_groups(floor_groups)
                .user_data(ENVIRONMENT),
            floor_body,
            &mut world.bodies,
        );
        // The ropes: four walls just outside the ring's edge.
        let rope_height = ROPE_HEIGHT_M as f32;
        for (x, z, hx, hz) in rope_walls(ring.half_side_m) {
            let wall = world.bodies.insert(RigidBodyBuilder::fixed().translation(Vec3::new(x, rope_height / 2.0, z)));
            world.colliders.insert_with_parent(
                ColliderBuilder::cuboid(hx, rope_height / 2.0, hz).friction(ROPE_FRICTION as f32).collision_groups(rope_groups).user_data(ENVIRONMENT),
                wall,
                &mut world.bodies,
            );
        }
        let mut links = [[RigidBodyHandle::invalid(); N_LINKS]; 2];
        let mut joints = [[None; N_LINKS]; 2];
        let mut sole_handles = [[(ColliderHandle::invalid(), DVec3::ZERO, DVec3::ZERO); 2]; 2];
        let mut prev = [Target { root: DVec3::ZERO, local: [DQuat::IDENTITY; J] }; 2];
        for f in 0..2 {
            let model = &models[f];
            let mut clamped = 0;
            let (target, _) = Target::of(model, &first[f], &params, &mut clamped);
            let start = target.pose(model);
            prev[f] = target;
            let sole = soles(&start);
            for (l, &j) in LINK_JOINTS.iter().enumerate() {
                let pose = rapier3d::math::Pose::from_parts(f32v(start.positions[j]), DQuat::from_mat3(&start.rotations[j]).as_quat().normalize());
                let body = world.bodies.insert(RigidBodyBuilder::dynamic().pose(pose).can_sleep(false));
                links[f][l] = body;
                // The link's capsules, each with its share of the body mass (the glove on its capsule).
                for i in (0..N_CAPSULES).filter(|&i| capsule_joint(model, i) == j) {
                    let (a, b) = capsule_in_link(model, i);
                    world.colliders.insert_with_parent(
                        ColliderBuilder::capsule_from_endpoints(f32v(a), f32v(b), model.radius(i) as f32)
                            .mass(capsule_mass_kg(model, i, params.glove_mass_kg) as f32)
                            .friction(BODY_FRICTION as f32)
                            .collision_groups(body_groups(f, i, true))
                            .user_data(encode(f, i)),
                        body,
                        &mut world.bodies,
                    );
                }
                if let Some(side) = TOES.iter().position(|&t| parent(t) == Some(j)) {
                    let (heel, toe) = sole[side];
                    let handle = world.colliders.insert_with_parent(
                        ColliderBuilder::capsule_from_endpoints(f32v(heel), f32v(toe), SOLE_RADIUS_M as f32)
                            .density(0.0)
                            .friction(params.floor_friction as f32)
                            .collision_groups(sole_groups(f))
                            .user_data(encode(f, N_CAPSULES + side)),
                        body,
                        &mut world.bodies,
                    );
                    sole_handles[f][side] = (handle, heel, toe);
                }
            }
            for l in 1..N_LINKS {
                let j = LINK_JOINTS[l];
                let pl = parent_link(l).expect("non-root link");
                let mut joint = SphericalJointBuilder::new()
                    .local_anchor1(f32v(model.skeleton.offsets[j]))
                    .local_anchor2(Vec3::ZERO)
                    .build();
                let limit = params.gains_of_link(l).limit_rad;
                for axis in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ] {
                    joint.data.set_motor_model(axis, MotorModel::ForceBased);
                    // Rapier limits each axis' angle (2 atan2 of the quaternion's component on it), a box that
                    // holds the cone the targets are clamped to: the limit stops a joint driven or struck past
                    // it, never one that follows its target. Half a turn or more is no limit.
                    if limit < std::f64::consts::PI {
                        joint.data.set_limits(axis, [-limit as f32, limit as f32]);
                    }
                }
                joints[f][l] = Some(world.impulse_joints.insert(links[f][pl], links[f][l], joint, true));
            }
        }
        let mass_kg = [models[0].total_mass_kg + 2.0 * params.glove_mass_kg, models[1].total_mass_kg + 2.0 * params.glove_mass_kg];
        let mut out = DynamicWorld {
            params,
            models,
            world,
            links,
            joints,
            mass_kg,
            floor,
            soles: sole_handles,
            prev,
            head_vel: [(Vec3::ZERO, Vec3::ZERO); 2],
            assist_bw: [params.assist; 2],
            frame: DynamicFrame::default(),
        };
        for f in 0..2 {
            out.head_vel[f] = out.head_velocity(f);
        }
        Ok(out)
    }

    /// The settings in use.
    pub fn params(&self) -> &DynamicParams {
        &self.params
    }

    /// Each fighter's simulated mass, kg (body and gloves).
    pub fn mass_kg(&self) -> [f64; 2] {
        self.mass_kg
    }

    /// The last frame's report.
    pub fn frame(&self) -> &DynamicFrame {
        &self.frame
    }

    /// Whether the two fighters' bodies collide (default true). Off, a glove passes through what it meets
    /// and carries no momentum into it: an ablation, to see what a contact changed.
    pub fn set_fighters_collide(&mut self, on: bool) {
        for (_, c) in self.world.colliders.iter_mut() {
            let Some((f, i)) = decode(c.user_data) else { continue };
            if i >= N_CAPSULES {
                continue;
            }
            c.set_collision_groups(body_groups(f, i, on));
        }
    }

    /// Fighter `f`'s centre of mass, metres (world).
    pub fn centre_of_mass(&self, f: usize) -> DVec3 {
        let (mut sum, mut mass) = (DVec3::ZERO, 0.0);
        for &h in &self.links[f] {
            let b = &self.world.bodies[h];
            let m = b.mass() as f64;
            sum += f64v(b.center_of_mass()) * m;
            mass += m;
        }
        sum / mass.max(1e-9)
    }

    /// Fighter `f`'s soles (left, right) that touch the floor: each one's heel and toe ends, world frame.
    fn soles_on_floor(&self, f: usize) -> [Option<(DVec3, DVec3)>; 2] {
        std::array::from_fn(|side| {
            let (handle, heel, toe) = self.soles[f][side];
            let touching = self.world.narrow_phase.contact_pair(self.floor, handle).is_some_and(|p| p.has_any_active_contact());
            touching.then(|| {
                let ankle = &self.world.bodies[self.links[f][link_of_joint(parent(TOES[side]).expect("ankle")).expect("ankle link")]];
                let (p, q) = (f64v(ankle.translation()), f64q(*ankle.rotation()));
                (p + q * heel, p + q * toe)
            })
        })
    }

    /// How far fighter `f`'s centre of mass lies inside its support, metres, on the floor's plane: the signed
    /// distance of its projection from the edge of the convex hull of the soles that touch the floor (each
    /// widened by its radius), positive inside. `None` when no sole touches. A rigid body standing still
    /// stays up only with a positive margin; one near 0 tips over at the smallest sway.
    pub fn balance_margin_m(&self, f: usize) -> Option<f64> {
        let pts: Vec<(f64, f64)> = self.soles_on_floor(f).into_iter().flatten().flat_map(|(a, b)| [(a.x, a.z), (b.x, b.z)]).collect();
        if pts.is_empty() {
            return None;
        }
        let com = self.centre_of_mass(f);
        Some(signed_distance_to_hull(&pts, (com.x, com.z)) + SOLE_RADIUS_M)
    }

    /// The two fighters' body models.
    pub fn models(&self) -> &[Arc<BodyModel>; 2] {
        &self.models
    }

    /// Changes fighter `f`'s assist cap (body weights, 0 to 10) from the next step on: a curriculum anneals
    /// an agent's.
    pub fn set_assist(&mut self, f: usize, assist: f64) -> Result<()> {
        self.assist_bw[f] = checked_assist(&self.params, assist)?;
        Ok(())
    }

    /// Fighter `f`'s assist cap, body weights (the params' `assist` unless [`DynamicWorld::set_assist`]
    /// changed it).
    pub fn assist_bw(&self, f: usize) -> f64 {
        self.assist_bw[f]
    }

    /// Every link's linear velocity (of its centre of mass, m/s) and angular velocity (rad/s) of fighter
    /// `f`, world frame, in link order ([`LINK_JOINTS`]).
    pub fn link_velocities(&self, f: usize) -> [(DVec3, DVec3); N_LINKS] {
        let mut out = [(DVec3::ZERO, DVec3::ZERO); N_LINKS];
        for (l, o) in out.iter_mut().enumerate() {
            let b = &self.world.bodies[self.links[f][l]];
            *o = (f64v(b.linvel()), f64v(b.angvel()));
        }
        out
    }

    /// Each fighter's glove speeds (left, right), m/s: the hand links' speed.
    pub fn glove_speeds_mps(&self) -> [[f64; 2]; 2] {
        [0, 1].map(|f| {
            ringside_motion::skeleton::HANDS.map(|j| {
                let b = &self.world.bodies[self.links[f][link_of_joint(j).expect("hand link")]];
                b.linvel().length() as f64
            })
        })
    }

    fn head_velocity(&self, f: usize) -> (Vec3, Vec3) {
        let b = &self.world.bodies[self.links[f][link_of_joint(HEAD).expect("head link")]];
        (b.linvel(), b.angvel())
    }

    /// Simulates one frame of `dt_s` seconds towards `targets` and writes the simulated poses into
    /// `out`. On error (a non-finite state) `out` is unchanged.
    pub fn step(&mut self, targets: &[Pose; 2], dt_s: f64, out: &mut [Pose; 2]) -> Result<&DynamicFrame> {
        let steps = ((dt_s * self.params.rate_hz).round() as usize).max(1);
        let h = dt_s / steps as f64;
        self.world.integration_parameters.dt = h as f32;
        let mut frame = DynamicFrame { steps: steps as u32, ..Default::default() };
        let models = [&*self.models[0], &*self.models[1]];
        let FrameTargets { cur, rigid, joint_omega, root_vel, root_omega } =
            FrameTargets::new(models, &self.prev, targets, &self.params, dt_s, &mut frame.clamped_targets);
        let mut pairs: Vec<PairImpulse> = Vec::new();
        for k in 0..steps {
            let a = (k + 1) as f64 / steps as f64;
            for f in 0..2 {
                let t = self.prev[f].lerp(&cur[f], a);
                self.drive_joints(f, &t, &joint_omega[f]);
                self.feedforward(f);
                let (force, torque, capped, power) = self.assist(f, &t, root_vel[f], root_omega[f]);
                frame.assist_force_n[f] += force / steps as f64;
                frame.assist_torque_nm[f] += torque / steps as f64;
                frame.assist_work_j[f] += power * h;
                frame.assist_capped[f] |= capped;
            }
            self.world.step();
            self.collect_contacts(h, &mut pairs);
            for f in 0..2 {
                for side in 0..2 {
                    let impulse = self.world.narrow_phase.contact_pair(self.floor, self.soles[f][side].0).map_or(0.0, |p| p.total_impulse_magnitude() as f64);
                    frame.sole_force_n[f][side] += impulse / h / steps as f64;
                }
            }
            for f in 0..2 {
                let (v, w) = self.head_velocity(f);
                let (v0, w0) = self.head_vel[f];
                frame.head_peak_accel_g[f] = frame.head_peak_accel_g[f].max(((v - v0).length() as f64 / h) / GRAVITY_MPS2);
                frame.head_peak_rot_accel_radps2[f] = frame.head_peak_rot_accel_radps2[f].max((w - w0).length() as f64 / h);
                self.head_vel[f] = (v, w);
            }
        }
        pairs.sort_by_key(|p| (p.capsule_a, p.capsule_b));
        frame.pairs = pairs;
        let mut poses = [Pose::default(); 2];
        for f in 0..2 {
            poses[f] = self.read_pose(f, &cur[f]);
            judge_pose(&mut frame, f, &poses[f], &rigid[f], &self.params, self.mass_kg[f], "")?;
        }
        self.prev = cur;
        *out = poses;
        self.frame = frame;
        Ok(&self.frame)
    }

    /// Sets every ball joint's motors of fighter `f` towards `t`. The joint's frame on the parent is turned
    /// by the target's local rotation, so the motors' zero is the target and Rapier's angular error (from
    /// the two joint frames' true relative rotation) is the deviation from it.
    fn drive_joints(&mut self, f: usize, t: &Target, omega: &[DVec3; J]) {
        for l in 1..N_LINKS {
            let j = LINK_JOINTS[l];
            let g = self.params.gains_of_link(l);
            let handle = self.joints[f][l].expect("built with the world");
            let joint = &mut self.world.impulse_joints.get_mut(handle, false).expect("joint exists").data;
            let frame1 = rapier3d::math::Pose::from_parts(f32v(self.models[f].skeleton.offsets[j]), t.local[j].as_quat().normalize());
            joint.set_local_frame1(frame1);
            // The target's angular velocity in the rotated joint frame.
            let w = t.local[j].inverse() * omega[j];
            for (a, axis) in [JointAxis::AngX, JointAxis::AngY, JointAxis::AngZ].into_iter().enumerate() {
                joint.set_motor(axis, 0.0, w[a] as f32, g.kp_nm_per_rad as f32, g.kd_nms_per_rad as f32);
                joint.set_motor_max_force(axis, g.max_torque_nm as f32);
            }
        }
    }

    /// Applies [`static_torques`] on top of the PD motors, as equal and opposite torques on each joint's
    /// two links.
    fn feedforward(&mut self, f: usize) {
        let mut links = [LinkMass::default(); N_LINKS];
        for (l, link) in links.iter_mut().enumerate() {
            let b = &self.world.bodies[self.links[f][l]];
            *link = LinkMass { mass_kg: b.mass() as f64, com: f64v(b.center_of_mass()), origin: f64v(b.translation()) };
        }
        let on_link = static_torques(&links, self.soles_on_floor(f), &self.params);
        for l in 0..N_LINKS {
            let b = &mut self.world.bodies[self.links[f][l]];
            b.reset_forces(false);
            b.reset_torques(false);
            b.add_torque(f32v(on_link[l]), true);
        }
    }

    /// Applies fighter `f`'s residual root force and torque for this step; returns their sizes (N, N·m),
    /// whether either was capped, and the force's power (W, absolute).
    fn assist(&mut self, f: usize, t: &Target, v_target: DVec3, w_target: DVec3) -> (f64, f64, bool, f64) {
        let m = self.mass_kg[f];
        let body = &mut self.world.bodies[self.links[f][0]];
        let (x, v) = (f64v(body.translation()), f64v(body.linvel()));
        let root = RootState { position: x, velocity: v, rotation: f64q(*body.rotation()), angular_velocity: f64v(body.angvel()) };
        let (force, torque, capped) = residual(&self.params, self.assist_bw[f], m, &root, t, v_target, w_target);
        body.add_force(f32v(force), true);
        body.add_torque(f32v(torque), true);
        (force.length(), torque.length(), capped, force.dot(v).abs())
    }

    /// Adds this step's cross-fighter contact impulses to `pairs`.
    fn collect_contacts(&self, h: f64, pairs: &mut Vec<PairImpulse>) {
        for pair in self.world.narrow_phase.contact_pairs() {
            if !pair.has_any_active_contact() {
                continue;
            }
            let (Some(c1), Some(c2)) = (self.world.colliders.get(pair.collider1), self.world.colliders.get(pair.collider2)) else {
                continue;
            };
            let (Some((f1, i1)), Some((f2, i2))) = (decode(c1.user_data), decode(c2.user_data)) else {
                continue;
            };
            if f1 == f2 || i1 >= N_CAPSULES || i2 >= N_CAPSULES {
                continue;
            }
            let impulse = pair.total_impulse_magnitude() as f64;
            if impulse <= 0.0 {
                continue;
            }
            let (a, b) = if f1 == 0 { (i1, i2) } else { (i2, i1) };
            match pairs.iter_mut().find(|p| p.capsule_a == a && p.capsule_b == b) {
                Some(p) => {
                    p.impulse_ns += impulse;
                    p.peak_force_n = p.peak_force_n.max(impulse / h);
                }
                None => pairs.push(PairImpulse { capsule_a: a, capsule_b: b, impulse_ns: impulse, peak_force_n: impulse / h }),
            }
        }
    }

    /// Fighter `f`'s pose as simulated ([`pose_of_links`]).
    fn read_pose(&self, f: usize, t: &Target) -> Pose {
        let links = std::array::from_fn(|l| {
            let b = &self.world.bodies[self.links[f][l]];
            (f64v(b.translation()), f64q(*b.rotation()))
        });
        pose_of_links(&self.models[f], &links, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blow's angular impulse on the head, N·m·s: shared with the neck and the trunk through the joint,
    /// it swings a free neck past 1 rad.
    const BLOW_NMS: f32 = 6.0;

    /// The neck's largest rotation from rest, rad, read after every physics step of the 0.5 s after the
    /// head is struck hard sideways (an angular impulse no motor can hold), the neck group's limit at
    /// `limit_rad`.
    fn neck_swing_after_a_blow(limit_rad: f64) -> f64 {
        let (models, params, pose) = crate::dynamic::guards_with_neck_limit(limit_rad);
        let mut world = DynamicWorld::new(models, params, &Ring::default(), &pose).unwrap();
        let head = link_of_joint(HEAD).unwrap();
        let (h, n) = (world.links[0][head], world.links[0][parent_link(head).unwrap()]);
        world.world.bodies[h].apply_torque_impulse(Vec3::new(0.0, 0.0, BLOW_NMS), true);
        crate::dynamic::widest_in_half_a_second(&mut world, &pose, params.rate_hz, |w| {
            let rel = w.world.bodies[n].rotation().inverse() * *w.world.bodies[h].rotation();
            rel.as_dquat().normalize().to_scaled_axis().length()
        })
    }

    #[test]
    fn a_joint_struck_past_its_limit_is_held_there() {
        crate::dynamic::assert_the_neck_limit_holds(neck_swing_after_a_blow);
    }

    #[test]
    fn the_hull_distance_is_positive_inside_and_negative_outside() {
        // Two soles, 0.2 m long, 0.3 m apart: the hull is the 0.3 × 0.2 rectangle.
        let soles = [(0.0, 0.0), (0.0, 0.2), (0.3, 0.0), (0.3, 0.2)];
        assert!((signed_distance_to_hull(&soles, (0.15, 0.1)) - 0.1).abs() < 1e-12);
        assert!((signed_distance_to_hull(&soles, (0.05, 0.1)) - 0.05).abs() < 1e-12);
        assert!((signed_distance_to_hull(&soles, (0.15, 0.25)) + 0.05).abs() < 1e-12);
        assert!((signed_distance_to_hull(&soles, (-0.03, -0.04)) + 0.05).abs() < 1e-12);
        // A staggered stance: the hull's edge from one toe to the other runs diagonally.
        let staggered = [(0.2, -0.15), (0.2, 0.0), (-0.2, 0.1), (-0.2, 0.25)];
        let on_the_diagonal = (0.0, 0.125);
        assert!(signed_distance_to_hull(&staggered, on_the_diagonal).abs() < 1e-12);
        // One sole on the floor: a segment, with no inside.
        assert!((signed_distance_to_hull(&[(0.0, 0.0), (0.0, 0.2)], (0.1, 0.1)) + 0.1).abs() < 1e-12);
    }
}
