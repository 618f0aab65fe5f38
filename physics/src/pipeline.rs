//! One physics step of a bout: contacts → hits → correction, and the frame's report.
//!
//! [`Physics`] holds everything of one bout: the two shared body models, the Rapier [`ContactWorld`], the
//! hit detector's onset and cooldown state, the push-back velocities and the previous frame's capsules (for
//! velocities). [`Physics::step`] takes both fighters' proposed poses, reports on them and, in mode
//! `resolve`, corrects them in place; the corrected poses are what the next frame's velocities start from.
//!
//! Per step (mode `resolve`):
//! 1. reject a non-positive `dt_s` and NaN/inf poses (the error names the fighter and joint);
//! 2. place the capsules and query the contacts of the proposed poses ([`FrameReport::contacts`],
//!    `penetration_before`);
//! 3. hits and blocks from those contacts and the capsule velocities, and the ring state of the proposed
//!    poses ([`FrameReport::ring_proposed`]);
//! 4. push-back of this and earlier hits, the ropes taking a body that reaches through them back inside
//!    ([`crate::ropes`]), then penetration removal (IK and root separation);
//! 5. `penetration_after`, floor and ring of the corrected poses, and the joint displacement the correction
//!    introduced (max and mean over the 2 × 21 joints).
//!
//! Mode `detect` stops after 3 and reports floor and ring of the proposed poses (poses bit-identical);
//! mode `off` only validates and counts the frame.
//!
//! Mode `dynamic` simulates instead of correcting ([`crate::dynamic`]): the proposed poses are the
//! targets of both fighters' simulated bodies (built at the bout's first frame), and the simulated poses
//! replace them. Penetration before is of the targets; contacts, hits, blocks, penetration after, floor
//! and ring are of the simulated poses, so a stored dynamic bout re-detected gives the same hits; the
//! joint displacement is the tracking error (simulated against target); [`FrameReport::dynamic`] holds
//! the assist, falls and contact impulses, and [`FrameReport::impacts`] the physics of each hit once its
//! contact window closed.

use std::sync::Arc;

use ringside_motion::skeleton::J;
use ringside_motion::Pose;
use serde::Serialize;

use crate::body::{BodyModel, Segment, N_CAPSULES};
use crate::contacts::{floor_report, ring_report, FloorReport, PenetrationSummary, Ring, RingReport};
use crate::ropes::take_back_inside;
use crate::correction::{CorrectionParams, CorrectionStats, Corrector, Mode};
use crate::dynamic::{DynamicFrame, DynamicParams, DynamicWorld, HitImpact, ImpactTracker};
use crate::error::{check_pose, PhysicsError, Result};
use crate::hits::{Block, Hit, HitDetector, DEFAULT_COOLDOWN_S, DEFAULT_HIT_SPEED_MPS};
use crate::world::{Contact, ContactWorld, DEFAULT_CONTACT_MARGIN_M};

/// Physics settings of a bout. `Default` gives the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PhysicsConfig {
    /// `Resolve` (default), `Detect` or `Off`.
    pub mode: Mode,
    /// Penetration depth left after correction, metres (default 0.01).
    pub tolerance_m: f64,
    /// Pairs closer than this are reported as contacts (with depth ≤ 0 when not touching), metres
    /// (default 0.005; at most 0.1).
    pub contact_margin_m: f64,
    /// Closing speed above which a glove's contact onset is a hit or a block, m/s (default 1.5).
    pub hit_speed_threshold_mps: f64,
    /// Per-hand cooldown after a hit or a block, s (default 0.3; 0 disables it).
    pub cooldown_s: f64,
    /// The ring (default: 4.9 m square).
    pub ring: Ring,
    /// Fraction of a hit's impulse turned into the defender's push-back momentum (default 1; 0 disables).
    pub push_back_gain: f64,
    /// Cap of the push-back speed, m/s (default 1.0).
    pub push_back_max_speed_mps: f64,
    /// Decay time constant of the push-back velocity, s (default 0.2).
    pub push_back_tau_s: f64,
    /// Settings of mode `dynamic` (ignored by the others).
    pub dynamic: DynamicParams,
    /// Count a glove as touching within the contact margin, as mode `dynamic` does (its simulated bodies
    /// do not overlap): set it to re-detect a bout that was simulated (`ringside physics BOUT --mode
    /// detect` does, from the bout's metadata). Mode `dynamic` always does.
    pub touch_within_margin: bool,
}

impl Default for PhysicsConfig {
    fn default() -> Self {
        PhysicsConfig {
            mode: Mode::Resolve,
            tolerance_m: 0.01,
            contact_margin_m: DEFAULT_CONTACT_MARGIN_M,
            hit_speed_threshold_mps: DEFAULT_HIT_SPEED_MPS,
            cooldown_s: DEFAULT_COOLDOWN_S,
            ring: Ring::default(),
            push_back_gain: 1.0,
            push_back_max_speed_mps: 1.0,
            push_back_tau_s: 0.2,
            dynamic: DynamicParams::default(),
            touch_within_margin: false,
        }
    }
}

impl PhysicsConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        fn positive(field: &'static str, v: f64) -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::config(field, v, "must be finite and positive"))
            }
        }
        fn non_negative(field: &'static str, v: f64) -> Result<()> {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(PhysicsError::config(field, v, "must be finite and non-negative"))
            }
        }
        positive("tolerance_m", self.tolerance_m)?;
        non_negative("contact_margin_m", self.contact_margin_m)?;
        if self.contact_margin_m > 0.1 {
            return Err(PhysicsError::config("contact_margin_m", self.contact_margin_m, "must be at most 0.1 m"));
        }
        positive("hit_speed_threshold_mps", self.hit_speed_threshold_mps)?;
        non_negative("cooldown_s", self.cooldown_s)?;
        self.ring.validate()?;
        non_negative("push_back_gain", self.push_back_gain)?;
        positive("push_back_max_speed_mps", self.push_back_max_speed_mps)?;
        positive("push_back_tau_s", self.push_back_tau_s)?;
        self.dynamic.validate()?;
        Ok(())
    }

    fn correction(&self) -> CorrectionParams {
        CorrectionParams {
            tolerance_m: self.tolerance_m,
            push_back_gain: self.push_back_gain,
            push_back_max_speed_mps: self.push_back_max_speed_mps,
            push_back_tau_s: self.push_back_tau_s,
            ropes: Some(self.ring),
        }
    }
}

/// Everything the physics found and did on one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct FrameReport {
    /// Frame index in the bout (0-based, counts every step).
    pub frame: u64,
    /// The mode the frame was stepped in.
    pub mode: Mode,
    /// Cross-fighter contacts of the proposed poses, before correction, sorted by capsule pair.
    pub contacts: Vec<Contact>,
    /// Penetration of the proposed poses, before correction.
    pub penetration_before: PenetrationSummary,
    /// Penetration of the corrected poses (= before, in mode `detect`).
    pub penetration_after: PenetrationSummary,
    /// Hits that began on this frame.
    pub hits: Vec<Hit>,
    /// Blocks that began on this frame.
    pub blocks: Vec<Block>,
    /// How far each fighter's feet reach below the floor.
    pub floor: FloorReport,
    /// The ring state of the corrected poses (= of the proposed poses, in mode `detect`).
    pub ring: RingReport,
    /// The ring state of the proposed poses: how far the fighters' own motion took them, before the ropes
    /// held them in (what the env's out-of-ring rule counts).
    pub ring_proposed: RingReport,
    /// What the correction did (iterations, convergence).
    pub correction: CorrectionStats,
    /// Largest joint displacement introduced by the correction, metres.
    pub max_joint_displacement_m: f64,
    /// Mean over both fighters' 21 joints of the displacement introduced by the correction, metres.
    pub mean_joint_displacement_m: f64,
    /// Mode `dynamic`: what the simulation did this frame.
    pub dynamic: Option<DynamicFrame>,
    /// Mode `dynamic`: the physics of hits whose contact window closed this frame (a hit's own frame and
    /// the next [`crate::dynamic::IMPACT_WINDOW_FRAMES`] − 1).
    pub impacts: Vec<HitImpact>,
}

/// The physics of one bout.
pub struct Physics {
    config: PhysicsConfig,
    models: [Arc<BodyModel>; 2],
    world: ContactWorld,
    hits: HitDetector,
    corrector: Corrector,
    prev_segments: Option<[[Segment; N_CAPSULES]; 2]>,
    report: FrameReport,
    frame: u64,
    /// Mode `dynamic`: the simulated bodies, built at the bout's first frame.
    dynamic: Option<Box<DynamicWorld>>,
    /// Mode `dynamic`: the targets the bodies tracked on the last frame (the controllers' poses after the
    /// optional correction).
    dynamic_targets: [Pose; 2],
    /// Mode `dynamic`: each fighter's assist where it is not the config's (set before the world exists).
    assist_bw: [Option<f64>; 2],
    /// Mode `dynamic`, when asked for ([`Physics::set_contact_free_twin`]): the same bodies tracking the
    /// same targets with the fighters passing through each other, and its poses of the last frame.
    twin: Option<Box<DynamicWorld>>,
    twin_wanted: bool,
    twin_poses: [Pose; 2],
    impacts: ImpactTracker,
}

impl Physics {
    /// Physics for fighters `a` (index 0) and `b` (index 1); the config is validated.
    pub fn new(a: Arc<BodyModel>, b: Arc<BodyModel>, config: PhysicsConfig) -> Result<Physics> {
        config.validate()?;
        let world = ContactWorld::new(a.clone(), b.clone(), config.contact_margin_m);
        Ok(Physics {
            config,
            models: [a, b],
            world,
            hits: {
                let mut h = HitDetector::new(config.hit_speed_threshold_mps, config.cooldown_s);
                if config.mode == Mode::Dynamic || config.touch_within_margin {
                    h.touch_depth_m = -config.contact_margin_m;
                }
                h
            },
            corrector: Corrector::new(),
            prev_segments: None,
            report: FrameReport { contacts: Vec::with_capacity(64), ..Default::default() },
            frame: 0,
            dynamic: None,
            dynamic_targets: [Pose::default(); 2],
            assist_bw: [None; 2],
            twin: None,
            twin_wanted: false,
            twin_poses: [Pose::default(); 2],
            impacts: ImpactTracker::default(),
        })
    }

    /// The configuration the physics was built with.
    pub fn config(&self) -> &PhysicsConfig {
        &self.config
    }

    /// The two fighters' body models, fighter 0 then fighter 1.
    pub fn models(&self) -> &[Arc<BodyModel>; 2] {
        &self.models
    }

    /// The contact world (for queries outside the step, e.g. a cross-check).
    pub fn world_mut(&mut self) -> &mut ContactWorld {
        &mut self.world
    }

    /// The last step's report.
    pub fn report(&self) -> &FrameReport {
        &self.report
    }

    /// Mode `dynamic`: gives fighter `f` its own assist cap (body weights, 0 to 10), from the next frame
    /// on (the world is built on the first frame: it takes the cap then).
    pub fn set_assist(&mut self, f: usize, assist_bw: f64) -> Result<()> {
        crate::dynamic::DynamicParams { assist: assist_bw, ..self.config.dynamic }.validate()?;
        self.assist_bw[f] = Some(assist_bw);
        if let Some(w) = self.dynamic.as_deref_mut() {
            w.set_assist(f, assist_bw)?;
        }
        if let Some(w) = self.twin.as_deref_mut() {
            w.set_assist(f, assist_bw)?;
        }
        Ok(())
    }

    /// Mode `dynamic`: the simulated bodies (`None` before the first frame).
    pub fn dynamic_world(&self) -> Option<&DynamicWorld> {
        self.dynamic.as_deref()
    }

    /// Mode `dynamic`: the targets the simulated bodies tracked on the last frame, the controllers' poses
    /// after the optional correction (`None` before the first frame): what another engine's bodies must
    /// be given to cross-check these.
    pub fn dynamic_targets(&self) -> Option<&[Pose; 2]> {
        self.dynamic.is_some().then_some(&self.dynamic_targets)
    }

    /// Mode `dynamic`: also simulate a contact-free twin of the bout, from the next bout's first frame on
    /// ([`Physics::reset`] keeps the choice): the same bodies, targets and assist, the fighters passing
    /// through each other. Its poses ([`Physics::contact_free_poses`]) are where each body would be had the
    /// opponent not touched it, so the simulated poses less the twin's are what the contacts did. It
    /// doubles the cost of a frame.
    pub fn set_contact_free_twin(&mut self, on: bool) {
        self.twin_wanted = on;
    }

    /// Mode `dynamic` with [`Physics::set_contact_free_twin`]: the twin's simulated poses of the last frame
    /// (`None` before the first frame or without a twin).
    pub fn contact_free_poses(&self) -> Option<&[Pose; 2]> {
        self.twin.is_some().then_some(&self.twin_poses)
    }

    /// Mode `dynamic`: the simulated bodies, to ablate them (`None` before the first frame).
    pub fn dynamic_world_mut(&mut self) -> Option<&mut DynamicWorld> {
        self.dynamic.as_deref_mut()
    }

    /// Mode `dynamic`: the hits whose contact window is still open, ended as they stand (the end of a
    /// bout), and forgotten.
    pub fn flush_impacts(&mut self) -> Vec<HitImpact> {
        self.impacts.flush()
    }

    /// Mode `dynamic`: the hits whose contact window is still open, as they stand (kept open).
    pub fn pending_impacts(&self) -> Vec<HitImpact> {
        self.impacts.clone().flush()
    }

    /// Current push-back speed of each fighter, m/s.
    pub fn push_speed_mps(&self) -> [f64; 2] {
        let v = self.corrector.push_velocity();
        [v[0].length(), v[1].length()]
    }

    /// A new bout: forgets the previous frame, hit cooldowns and push-back, and restarts the frame count.
    pub fn reset(&mut self) {
        self.hits.reset();
        self.corrector.reset();
        self.prev_segments = None;
        self.frame = 0;
        self.dynamic = None;
        self.twin = None;
        self.impacts = ImpactTracker::default();
        self.report.contacts.clear();
        self.report.hits.clear();
        self.report.blocks.clear();
    }

    /// One frame: reports on `poses` and, in mode `resolve`, corrects them in place (see the module doc).
    /// `dt_s` is the time since the previous frame. On error nothing is changed.
    pub fn step(&mut self, poses: &mut [Pose; 2], dt_s: f64) -> Result<&FrameReport> {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(PhysicsError::TimeStep(dt_s));
        }
        for (f, pose) in poses.iter().enumerate() {
            check_pose(f, pose)?;
        }
        let frame = self.frame;
        self.frame += 1;
        let r = &mut self.report;
        r.frame = frame;
        r.mode = self.config.mode;
        r.contacts.clear();
        r.hits.clear();
        r.blocks.clear();
        r.penetration_before = PenetrationSummary::default();
        r.penetration_after = PenetrationSummary::default();
        r.floor = FloorReport::default();
        r.ring = RingReport::default();
        r.ring_proposed = RingReport::default();
        r.correction = CorrectionStats::default();
        r.max_joint_displacement_m = 0.0;
        r.mean_joint_displacement_m = 0.0;
        r.dynamic = None;
        r.impacts.clear();
        if self.config.mode == Mode::Off {
            return Ok(&self.report);
        }
        if self.config.mode == Mode::Dynamic {
            return self.step_dynamic(poses, dt_s, frame);
        }
        let models = [&*self.models[0], &*self.models[1]];
        let mut segs = [[Segment::default(); N_CAPSULES]; 2];
        models[0].place(&poses[0], &mut segs[0]);
        models[1].place(&poses[1], &mut segs[1]);
        r.contacts.extend_from_slice(self.world.contacts_of_segments(&segs));
        r.penetration_before = PenetrationSummary::of(&r.contacts);
        self.hits.detect(frame, dt_s, models, self.prev_segments.as_ref(), &segs, &r.contacts);
        r.hits.extend_from_slice(self.hits.hits());
        r.blocks.extend_from_slice(self.hits.blocks());

        if self.config.mode == Mode::Detect {
            r.penetration_after = r.penetration_before;
            r.floor = floor_report(models, &segs);
            r.ring = ring_report(&self.config.ring, models, poses, &segs);
            r.ring_proposed = r.ring;
            self.prev_segments = Some(segs);
            return Ok(&self.report);
        }

        let proposed = *poses;
        r.ring_proposed = ring_report(&self.config.ring, models, poses, &segs);
        let params = self.config.correction();
        let pushed = self.corrector.push_back(&r.hits, models, poses, dt_s, &params);
        let roped = take_back_inside(&self.config.ring, models, poses);
        let initial = if pushed == [0.0; 2] && roped == [0.0; 2] { Some(&r.contacts[..]) } else { None };
        let mut stats = self.corrector.resolve(&mut self.world, poses, initial, &params);
        stats.push_back_m = pushed;
        stats.rope_m = roped;
        r.correction = stats;
        r.penetration_after = PenetrationSummary::of(self.world.last_contacts());
        // The world holds the corrected poses' capsules (its last query).
        let corrected = *self.world.segments();
        r.floor = floor_report(models, &corrected);
        r.ring = ring_report(&self.config.ring, models, poses, &corrected);
        let (mut max, mut sum) = (0.0f64, 0.0);
        for f in 0..2 {
            for j in 0..J {
                let d = (poses[f].positions[j] - proposed[f].positions[j]).length();
                max = max.max(d);
                sum += d;
            }
        }
        r.max_joint_displacement_m = max;
        r.mean_joint_displacement_m = sum / (2 * J) as f64;
        self.prev_segments = Some(corrected);
        Ok(&self.report)
    }

    /// Mode `dynamic`: both fighters' bodies standing at `targets`, each with its own assist where it
    /// has one.
    fn new_dynamic_world(models: &[Arc<BodyModel>; 2], config: &PhysicsConfig, assist_bw: &[Option<f64>; 2], targets: &[Pose; 2]) -> Result<DynamicWorld> {
        let mut world = DynamicWorld::new(models.clone(), config.dynamic, &config.ring, targets)?;
        for (f, a) in assist_bw.iter().enumerate() {
            if let Some(a) = a {
                world.set_assist(f, *a)?;
            }
        }
        Ok(world)
    }

    /// One frame of mode `dynamic` (see the module doc); `frame` is already counted.
    fn step_dynamic(&mut self, poses: &mut [Pose; 2], dt_s: f64, frame: u64) -> Result<&FrameReport> {
        let models = [&*self.models[0], &*self.models[1]];
        let mut targets = *poses;
        let r = &mut self.report;
        let mut segs = [[Segment::default(); N_CAPSULES]; 2];
        models[0].place(&targets[0], &mut segs[0]);
        models[1].place(&targets[1], &mut segs[1]);
        r.penetration_before = PenetrationSummary::of(self.world.contacts_of_segments(&segs));
        r.ring_proposed = ring_report(&self.config.ring, models, &targets, &segs);
        if self.config.dynamic.resolve_targets {
            let params = self.config.correction();
            let roped = take_back_inside(&self.config.ring, models, &mut targets);
            let mut stats = self.corrector.resolve(&mut self.world, &mut targets, None, &params);
            stats.rope_m = roped;
            r.correction = stats;
        }
        if self.dynamic.is_none() {
            let world = Self::new_dynamic_world(&self.models, &self.config, &self.assist_bw, &targets)?;
            if self.twin_wanted {
                let mut twin = Self::new_dynamic_world(&self.models, &self.config, &self.assist_bw, &targets)?;
                twin.set_fighters_collide(false);
                self.twin = Some(Box::new(twin));
            }
            self.dynamic = Some(Box::new(world));
        }
        self.dynamic_targets = targets;
        let world = self.dynamic.as_mut().expect("built above");
        let mut simulated = targets;
        let sim = world.step(&targets, dt_s, &mut simulated)?.clone();
        if let Some(twin) = self.twin.as_deref_mut() {
            let mut untouched = targets;
            twin.step(&targets, dt_s, &mut untouched)?;
            self.twin_poses = untouched;
        }
        models[0].place(&simulated[0], &mut segs[0]);
        models[1].place(&simulated[1], &mut segs[1]);
        r.contacts.extend_from_slice(self.world.contacts_of_segments(&segs));
        r.penetration_after = PenetrationSummary::of(&r.contacts);
        self.hits.detect(frame, dt_s, models, self.prev_segments.as_ref(), &segs, &r.contacts);
        r.hits.extend_from_slice(self.hits.hits());
        r.blocks.extend_from_slice(self.hits.blocks());
        r.floor = floor_report(models, &segs);
        r.ring = ring_report(&self.config.ring, models, &simulated, &segs);
        let (mut max, mut sum) = (0.0f64, 0.0);
        for f in 0..2 {
            max = max.max(sim.max_joint_error_m[f]);
            sum += sim.tracking_error_m[f];
        }
        r.max_joint_displacement_m = max;
        r.mean_joint_displacement_m = sum / 2.0;
        let glove_speeds = world.glove_speeds_mps();
        self.impacts.push(frame, &r.hits, &sim, glove_speeds, &mut r.impacts);
        r.dynamic = Some(sim);
        self.prev_segments = Some(segs);
        *poses = simulated;
        Ok(&self.report)
    }
}
