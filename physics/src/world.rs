//! The Rapier contact world: both fighters' capsules in one rapier3d world, placed exactly at the given
//! poses on every query.
//!
//! * One capsule collider per capsule of each [`BodyModel`]. By default the colliders are *standalone*
//!   (no rigid body; Rapier treats them as fixed, so the pairs need `ActiveCollisionTypes::FIXED_FIXED`);
//!   [`ContactWorld::with_kinematic_bodies`] instead carries each collider on its own kinematic
//!   (position-based) rigid body, with `KINEMATIC_KINEMATIC` active (kinematic pairs produce no contacts by
//!   default). Both give the same contacts (a test checks it on the real capture); the standalone world
//!   skips Rapier's per-body position and mass-property updates and runs a query about a third faster (12
//!   against 18 µs on the capture bout), which is why it is the default.
//! * Fighter A's colliders are in interaction group 1 and collide only with group 2 (fighter B) and vice
//!   versa, so self-collision never reaches the narrow phase.
//! * No one-step lag: each query sets every moved collider (or body, `set_position(.., true)`) and runs
//!   [`CollisionPipeline::step`] (collision detection only), so the contacts read describe exactly the
//!   poses just given. The collision pipeline updates contacts with recycling disabled (a drift threshold
//!   of 0: every pair whose collider moved is recomputed), which is what `contact_recycling = false` does in
//!   the full physics pipeline; the test `small_moves_are_not_recycled` checks it.
//! * Exact segments: a capsule sits at its segment's midpoint, turned from +Y onto the segment, and its
//!   half-length is rewritten whenever the segment's length changes (a generated pose whose bone lengths
//!   drift still gets capsules exactly between its joints).
//! * Rapier is f32: positions are rounded to f32 around the ring (|x| < 5 m: 5e-7 m), depths are exact to
//!   about 1e-6 m. The broad phase runs without its incremental tree optimiser (46 leaves: tree quality
//!   hardly matters, and the optimiser was a third of the query time).
//! * An exact test in front of Rapier: when no cross-fighter pair is within the margin by the exact f64
//!   capsule test (the same test that filters what Rapier reports, see below; axis-aligned boxes reject
//!   most pairs before it), no contact can be reported, and the query returns none without running
//!   Rapier's step. That is most frames of a bout (84 % of the queries of 64 scripted bouts of 1800
//!   frames), and Rapier's broad phase, which mostly sorts out the overlapping capsules *within* each
//!   fighter before the collision groups drop them, was the largest single cost of a frame. The colliders
//!   keep the last positions Rapier saw and are updated by the next query that runs it; the contacts are
//!   the same with the test off ([`ContactWorld::set_skip_when_apart`]), frame by frame (tested).
//! * Depths: Rapier's narrow phase decides which pairs touch; each reported pair's depth, normal and points
//!   are the exact f64 closest points of its two segments, since Rapier's manifold points are approximate
//!   for deep overlaps of crossing capsules (up to 2 mm, found by the MuJoCo cross-check).
//!
//! A [`Contact`] is reported for every cross-fighter capsule pair whose signed distance is below the
//! reporting margin (`depth_m > −margin`); `depth_m > 0` is penetration. Contacts are sorted by
//! `(capsule_a, capsule_b)`, independent of Rapier's internal pair order.

use std::sync::Arc;

use glam::{DVec3, Vec3};
use rapier3d::prelude::{
    ActiveCollisionTypes, BroadPhaseBvh, BvhOptimizationStrategy, ColliderBuilder, ColliderHandle, ColliderSet, CollisionPipeline, Group,
    InteractionGroups, InteractionTestMode, IslandManager, NarrowPhase, RigidBodyBuilder, RigidBodyHandle,
    RigidBodySet,
};
use ringside_motion::Pose;
use serde::Serialize;

use crate::body::{BodyModel, Segment, N_CAPSULES};
use crate::contacts::{any_pair_near, capsule_pair};

/// Default reporting margin: pairs closer than this (signed distance < 5 mm) are reported.
pub const DEFAULT_CONTACT_MARGIN_M: f64 = 0.005;

/// One cross-fighter capsule pair in contact or within the reporting margin.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Contact {
    /// Capsule index of fighter A (0) in its [`BodyModel`].
    pub capsule_a: usize,
    /// Capsule index of fighter B (1).
    pub capsule_b: usize,
    /// Penetration depth, metres: > 0 penetrating, ≤ 0 separated by −depth (within the margin).
    pub depth_m: f64,
    /// Unit contact normal, from A into B: moving B along it (or A against it) separates the pair.
    pub normal: DVec3,
    /// World point halfway between the deepest points of the two surfaces.
    pub point: DVec3,
    /// Parameter in [0, 1] along capsule A's segment of its deepest point.
    pub param_a: f64,
    /// Parameter in [0, 1] along capsule B's segment.
    pub param_b: f64,
}

impl Contact {
    /// Whether the capsules overlap (`depth_m > 0`).
    pub fn penetrating(&self) -> bool {
        self.depth_m > 0.0
    }
}

/// Collision groups: fighter A is group 1, fighter B group 2; each only collides with the other.
fn groups(fighter: usize) -> InteractionGroups {
    let (me, other) = if fighter == 0 { (Group::GROUP_1, Group::GROUP_2) } else { (Group::GROUP_2, Group::GROUP_1) };
    InteractionGroups::new(me, other, InteractionTestMode::And)
}

fn encode(fighter: usize, capsule: usize) -> u128 {
    ((fighter as u128) << 32) | capsule as u128
}

fn decode(data: u128) -> (usize, usize) {
    ((data >> 32) as usize, (data & 0xffff_ffff) as usize)
}

/// Both fighters' capsules in one Rapier world.
pub struct ContactWorld {
    models: [Arc<BodyModel>; 2],
    bodies: RigidBodySet,
    colliders: ColliderSet,
    broad_phase: BroadPhaseBvh,
    narrow_phase: NarrowPhase,
    islands: IslandManager,
    pipeline: CollisionPipeline,
    kinematic: bool,
    body_handles: [[RigidBodyHandle; N_CAPSULES]; 2],
    collider_handles: [[ColliderHandle; N_CAPSULES]; 2],
    /// Segments of the last query.
    segments: [[Segment; N_CAPSULES]; 2],
    /// Segments written to the Rapier colliders (the last query that ran Rapier's step).
    in_rapier: [[Segment; N_CAPSULES]; 2],
    /// Whether `in_rapier` have been written to the world at least once.
    placed: bool,
    /// Whether a query with no pair within the margin (exact test) skips Rapier's step (the default; see
    /// [`ContactWorld::set_skip_when_apart`]).
    skip_apart: bool,
    /// Half-length of each collider's capsule, as last written to its shape.
    half_lengths: [[f32; N_CAPSULES]; 2],
    margin_m: f64,
    contacts: Vec<Contact>,
    queries: u64,
    rapier_steps: u64,
}

impl ContactWorld {
    /// A world for fighters `a` and `b` (standalone colliders), reporting pairs closer than `margin_m` (≥ 0).
    pub fn new(a: Arc<BodyModel>, b: Arc<BodyModel>, margin_m: f64) -> ContactWorld {
        ContactWorld::build(a, b, margin_m, false)
    }

    /// The same world with each collider carried by a kinematic position-based rigid body.
    pub fn with_kinematic_bodies(a: Arc<BodyModel>, b: Arc<BodyModel>, margin_m: f64) -> ContactWorld {
        ContactWorld::build(a, b, margin_m, true)
    }

    fn build(a: Arc<BodyModel>, b: Arc<BodyModel>, margin_m: f64, kinematic: bool) -> ContactWorld {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let models = [a, b];
        let mut body_handles = [[RigidBodyHandle::invalid(); N_CAPSULES]; 2];
        let mut collider_handles = [[ColliderHandle::invalid(); N_CAPSULES]; 2];
        let types = if kinematic {
            ActiveCollisionTypes::default() | ActiveCollisionTypes::KINEMATIC_KINEMATIC
        } else {
            ActiveCollisionTypes::default() | ActiveCollisionTypes::FIXED_FIXED
        };
        for (f, model) in models.iter().enumerate() {
            for i in 0..N_CAPSULES {
                // Park the fighters far apart until the first query places them.
                let park = Vec3::new(0.0, -100.0 - 10.0 * f as f32, 0.0);
                let r = model.radius(i) as f32;
                let builder = ColliderBuilder::capsule_from_endpoints(Vec3::new(0.0, -0.05, 0.0), Vec3::new(0.0, 0.05, 0.0), r)
                    .collision_groups(groups(f))
                    .active_collision_types(types)
                    .user_data(encode(f, i));
                if kinematic {
                    let bh = bodies.insert(RigidBodyBuilder::kinematic_position_based().translation(park).build());
                    collider_handles[f][i] = colliders.insert_with_parent(builder.build(), bh, &mut bodies);
                    body_handles[f][i] = bh;
                } else {
                    collider_handles[f][i] = colliders.insert(builder.translation(park).build());
                }
            }
        }
        ContactWorld {
            models,
            bodies,
            colliders,
            // 46 leaves: tree quality hardly matters, and the incremental optimiser was a third of a query.
            broad_phase: BroadPhaseBvh::with_optimization_strategy(BvhOptimizationStrategy::None),
            narrow_phase: NarrowPhase::new(),
            islands: IslandManager::new(),
            pipeline: CollisionPipeline::new(),
            kinematic,
            body_handles,
            collider_handles,
            segments: [[Segment::default(); N_CAPSULES]; 2],
            in_rapier: [[Segment::default(); N_CAPSULES]; 2],
            placed: false,
            skip_apart: true,
            half_lengths: [[0.05; N_CAPSULES]; 2],
            margin_m: margin_m.max(0.0),
            contacts: Vec::with_capacity(64),
            queries: 0,
            rapier_steps: 0,
        }
    }

    /// Whether the colliders ride on kinematic rigid bodies ([`ContactWorld::with_kinematic_bodies`]).
    pub fn has_kinematic_bodies(&self) -> bool {
        self.kinematic
    }

    /// The two fighters' body models, fighter 0 then fighter 1.
    pub fn models(&self) -> &[Arc<BodyModel>; 2] {
        &self.models
    }

    /// Pairs closer than this are reported, metres.
    pub fn margin_m(&self) -> f64 {
        self.margin_m
    }

    /// Number of contact queries answered so far.
    pub fn queries(&self) -> u64 {
        self.queries
    }

    /// How many of the [`ContactWorld::queries`] ran Rapier's `CollisionPipeline::step`; the others were
    /// answered by the exact test in front of it (no pair within the margin).
    pub fn rapier_steps(&self) -> u64 {
        self.rapier_steps
    }

    /// Turns the exact test in front of Rapier on (the default) or off (every query runs Rapier's step).
    /// The contacts are the same either way (tested): the test only skips queries that cannot have a
    /// contact.
    pub fn set_skip_when_apart(&mut self, on: bool) {
        self.skip_apart = on;
    }

    /// The segments of the last query, per fighter.
    pub fn segments(&self) -> &[[Segment; N_CAPSULES]; 2] {
        &self.segments
    }

    /// The contacts of the last query.
    pub fn last_contacts(&self) -> &[Contact] {
        &self.contacts
    }

    /// Places both fighters at `a` and `b` and returns every cross-fighter contact (see the module doc).
    /// Reuses its buffers: no allocation once the contact list has grown to its working size.
    pub fn contacts(&mut self, a: &Pose, b: &Pose) -> &[Contact] {
        let mut segs = [[Segment::default(); N_CAPSULES]; 2];
        self.models[0].place(a, &mut segs[0]);
        self.models[1].place(b, &mut segs[1]);
        self.contacts_of_segments(&segs)
    }

    /// [`ContactWorld::contacts`] for already placed capsules.
    pub fn contacts_of_segments(&mut self, segs: &[[Segment; N_CAPSULES]; 2]) -> &[Contact] {
        self.segments = *segs;
        self.queries += 1;
        // No pair within the margin (most frames of a bout): nothing can be reported, so Rapier's step,
        // whose broad phase alone costs more than the exact test, is skipped. Its colliders stay where
        // they were and are brought up to date by the next query that needs them.
        if self.skip_apart && !any_pair_near([&*self.models[0], &*self.models[1]], segs, self.margin_m) {
            self.contacts.clear();
            return &self.contacts;
        }
        for f in 0..2 {
            for i in 0..N_CAPSULES {
                let s = segs[f][i];
                if self.placed && s == self.in_rapier[f][i] {
                    continue;
                }
                let mid = (s.a + s.b) * 0.5;
                let axis = s.b - s.a;
                let len = axis.length();
                let rot = match axis.try_normalize() {
                    Some(u) => glam::DQuat::from_rotation_arc(DVec3::Y, u).as_quat(),
                    None => glam::Quat::IDENTITY,
                };
                let half = (0.5 * len) as f32;
                let pose = rapier3d::math::Pose::from_parts(mid.as_vec3(), rot);
                if self.kinematic {
                    self.bodies[self.body_handles[f][i]].set_position(pose, true);
                }
                let collider = &mut self.colliders[self.collider_handles[f][i]];
                if !self.kinematic {
                    collider.set_position(pose);
                }
                if half != self.half_lengths[f][i] {
                    self.half_lengths[f][i] = half;
                    if let Some(capsule) = collider.shape_mut().as_capsule_mut() {
                        capsule.segment = rapier3d::parry::shape::Segment::new(Vec3::new(0.0, -half, 0.0), Vec3::new(0.0, half, 0.0));
                    }
                }
            }
        }
        self.in_rapier = *segs;
        self.placed = true;
        self.pipeline.step(
            self.margin_m as f32,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &(),
            &(),
        );
        self.rapier_steps += 1;
        self.read_contacts();
        &self.contacts
    }

    fn read_contacts(&mut self) {
        self.contacts.clear();
        let margin = self.margin_m;
        for pair in self.narrow_phase.contact_pairs() {
            let (Some(c1), Some(c2)) = (self.colliders.get(pair.collider1), self.colliders.get(pair.collider2)) else {
                continue;
            };
            let (f1, i1) = decode(c1.user_data);
            let (f2, i2) = decode(c2.user_data);
            if f1 == f2 {
                continue;
            }
            // Rapier's narrow phase decides which pairs are in contact; the depth, normal and points are
            // then taken from the exact f64 closest points of the two segments. Rapier's own manifold
            // points are approximate for deep overlaps of crossing capsules (up to 2 mm off against
            // MuJoCo's analytic capsule test on the capture bouts), the exact form is not.
            if !pair.manifolds().iter().any(|m| !m.points.is_empty()) {
                continue;
            }
            let (ia, ib) = if f1 == 0 { (i1, i2) } else { (i2, i1) };
            let c = capsule_pair(ia, &self.segments[0][ia], self.models[0].radius(ia), ib, &self.segments[1][ib], self.models[1].radius(ib));
            if c.depth_m > -margin {
                self.contacts.push(c);
            }
        }
        self.contacts.sort_unstable_by_key(|c| (c.capsule_a, c.capsule_b));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::BodyModel;
    use crate::contacts::{capsule_distance, segment_closest_params};
    use crate::synthetic::{standing_pose, test_skeleton};

    fn models() -> (Arc<BodyModel>, Arc<BodyModel>) {
        let m = Arc::new(BodyModel::new(&test_skeleton()));
        (m.clone(), m)
    }

    /// Two fighters standing face to face, `gap` metres between their chest capsules' surfaces.
    fn face_to_face(gap: f64) -> (Pose, Pose, f64) {
        let skel = test_skeleton();
        let m = BodyModel::new(&skel);
        let r = m.radius(2);
        let d = 2.0 * r + gap;
        (standing_pose(&skel, DVec3::ZERO, 0.0), standing_pose(&skel, DVec3::new(0.0, 0.0, d), std::f64::consts::PI), r)
    }

    #[test]
    fn chest_to_chest_depth_and_normal_are_exact() {
        let (ma, mb) = models();
        let mut world = ContactWorld::new(ma.clone(), mb.clone(), DEFAULT_CONTACT_MARGIN_M);
        for overlap in [0.0123, 0.031, 0.0007] {
            let (a, b, _) = face_to_face(-overlap);
            let contacts = world.contacts(&a, &b).to_vec();
            let chest = contacts.iter().find(|c| c.capsule_a == 2 && c.capsule_b == 2).expect("chest pair");
            assert!((chest.depth_m - overlap).abs() < 1e-5, "depth {} vs {overlap}", chest.depth_m);
            assert!((chest.normal - DVec3::Z).length() < 1e-5, "normal {:?}", chest.normal);
            // Against the independent f64 capsule distance of every reported pair.
            let sa = ma.placed(&a);
            let sb = mb.placed(&b);
            for c in &contacts {
                let d = capsule_distance(&sa[c.capsule_a], ma.radius(c.capsule_a), &sb[c.capsule_b], mb.radius(c.capsule_b));
                assert!((c.depth_m + d).abs() < 1e-5, "pair {}-{}: {} vs {}", c.capsule_a, c.capsule_b, c.depth_m, -d);
                assert!((c.normal.length() - 1.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn oblique_pair_matches_closed_form() {
        // Fighter B's left forearm crosses above fighter A's right forearm at 45° in a horizontal plane:
        // the common perpendicular of the two lines is vertical, through interior points of both.
        let (ma, mb) = models();
        let mut world = ContactWorld::new(ma.clone(), mb.clone(), 0.0);
        let skel = test_skeleton();
        let a = standing_pose(&skel, DVec3::new(-5.0, 0.0, -5.0), 0.0);
        let b = standing_pose(&skel, DVec3::new(5.0, 0.0, 5.0), 0.0);
        let mut sa = ma.placed(&a);
        let mut sb = mb.placed(&b);
        let ra = ma.radius(11);
        let rb = mb.radius(7);
        let depth = 0.0173;
        let sep = ra + rb - depth;
        sa[11] = Segment::new(DVec3::new(-0.2, 1.0, 0.0), DVec3::new(0.2, 1.0, 0.0));
        let dir = DVec3::new(1.0, 0.0, 1.0).normalize();
        let centre = DVec3::new(0.05, 1.0 + sep, 0.0);
        sb[7] = Segment::new(centre - dir * 0.15, centre + dir * 0.15);
        let contacts = world.contacts_of_segments(&[sa, sb]).to_vec();
        assert_eq!(contacts.len(), 1, "{contacts:?}");
        let c = contacts[0];
        assert_eq!((c.capsule_a, c.capsule_b), (11, 7));
        assert!((c.depth_m - depth).abs() < 1e-5, "{} vs {depth}", c.depth_m);
        assert!((c.normal - DVec3::Y).length() < 1e-5, "{:?}", c.normal);
        assert!((c.param_a - 0.625).abs() < 1e-4, "{}", c.param_a);
        assert!((c.param_b - 0.5).abs() < 1e-4, "{}", c.param_b);
        let (t1, t2) = segment_closest_params(&sa[11], &sb[7]);
        assert!((t1 - 0.625).abs() < 1e-9 && (t2 - 0.5).abs() < 1e-9);
    }

    #[test]
    fn no_self_collision_and_margin() {
        let (ma, mb) = models();
        let mut world = ContactWorld::new(ma, mb, 0.01);
        // Alone in the world: fighter B far away; A's own capsules overlap each other at rest.
        let (a, _, _) = face_to_face(0.0);
        let far = standing_pose(&test_skeleton(), DVec3::new(0.0, 0.0, 30.0), 0.0);
        assert!(world.contacts(&a, &far).is_empty());
        // 7 mm apart: reported (margin 1 cm) with a negative depth; 2 cm apart: not reported.
        let (a, b, _) = face_to_face(0.007);
        let c = world.contacts(&a, &b).iter().find(|c| c.capsule_a == 2 && c.capsule_b == 2).copied().unwrap();
        assert!((c.depth_m + 0.007).abs() < 1e-5, "{}", c.depth_m);
        let (a, b, _) = face_to_face(0.02);
        assert!(world.contacts(&a, &b).iter().all(|c| !(c.capsule_a == 2 && c.capsule_b == 2)));
    }

    #[test]
    fn small_moves_are_not_recycled() {
        // Rapier's contact recycling would keep a pair's old points for moves under 5 cm; depths must
        // follow every 1 mm step exactly, and a frame must describe the pose just set (no lag).
        let (ma, mb) = models();
        let mut world = ContactWorld::new(ma, mb, DEFAULT_CONTACT_MARGIN_M);
        for k in 0..20 {
            let overlap = 0.001 * k as f64;
            let (a, b, _) = face_to_face(-overlap);
            let c = world.contacts(&a, &b).iter().find(|c| c.capsule_a == 2 && c.capsule_b == 2).copied().unwrap();
            assert!((c.depth_m - overlap).abs() < 1e-5, "step {k}: {} vs {overlap}", c.depth_m);
        }
    }
}
