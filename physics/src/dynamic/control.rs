//! The control laws of the dynamic mode, the same whichever engine integrates the bodies (Rapier in
//! [`super::world`], MuJoCo in `super::mujoco_world`): the targets and their interpolation, the static
//! joint torques that carry the body's weight, the residual root force and torque, and the frame's
//! tracking and fall figures.

use glam::{DMat3, DQuat, DVec3};
use ringside_motion::rigid::project_onto_skeleton;
use ringside_motion::skeleton::{parent, HEAD, HIPS, J, NECK, TOES};
use ringside_motion::Pose;

use super::articulation::{link_of_joint, parent_link, LINK_JOINTS, N_LINKS};
use super::params::{DynamicParams, JointGroup, GRAVITY_MPS2};
use super::world::DynamicFrame;
use crate::body::BodyModel;
use crate::error::{PhysicsError, Result};

/// A fall needs the head this far below its target's (a body that lags a target going down is not falling).
const FALL_HEAD_MARGIN_M: f64 = 0.25;
/// ... or the trunk this much more tilted than its target's, rad (20°).
const FALL_TILT_MARGIN_RAD: f64 = 0.35;

/// What either engine checks before it builds a world: the settings in range, and every fighter with a
/// positive, finite mass to carry.
pub(crate) fn check_world_inputs(models: &[std::sync::Arc<BodyModel>; 2], params: &DynamicParams) -> Result<()> {
    params.validate()?;
    for (f, m) in models.iter().enumerate() {
        if !(m.total_mass_kg.is_finite() && m.total_mass_kg > 0.0) {
            return Err(PhysicsError::body("total_mass_kg", format!("{} (fighter {f})", m.total_mass_kg), "must be finite and positive"));
        }
    }
    Ok(())
}

/// A new assist cap, body weights, checked against the same range as the settings' `assist`.
pub(crate) fn checked_assist(params: &DynamicParams, assist: f64) -> Result<f64> {
    DynamicParams { assist, ..*params }.validate()?;
    Ok(assist)
}

/// A fighter's target for one frame: the root's pose and every joint's rotation relative to its parent.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Target {
    /// The root's (Hips) position, metres.
    pub root: DVec3,
    /// Every joint's rotation relative to its parent; the root's (Hips) is its global rotation.
    pub local: [DQuat; J],
}

impl Target {
    /// The rigid fit of `pose` onto `model`'s skeleton, with every joint's rotation clamped to its limit.
    pub fn of(model: &BodyModel, pose: &Pose, params: &DynamicParams, clamped: &mut u32) -> (Target, Pose) {
        let rigid = project_onto_skeleton(&model.skeleton, pose);
        let mut local = [DQuat::IDENTITY; J];
        for j in 0..J {
            let global = DQuat::from_mat3(&rigid.rotations[j]).normalize();
            let q = match parent(j) {
                Some(p) => (DQuat::from_mat3(&rigid.rotations[p]).normalize().inverse() * global).normalize(),
                None => global,
            };
            let q = if q.w < 0.0 { -q } else { q };
            local[j] = match JointGroup::of_joint(j) {
                Some(g) => {
                    let limit = params.gains[g.index()].limit_rad;
                    let v = q.to_scaled_axis();
                    let angle = v.length();
                    if angle > limit {
                        *clamped += 1;
                        DQuat::from_scaled_axis(v * (limit / angle))
                    } else {
                        q
                    }
                }
                None => q,
            };
        }
        (Target { root: rigid.positions[HIPS], local }, rigid)
    }

    pub fn lerp(&self, to: &Target, a: f64) -> Target {
        let mut local = [DQuat::IDENTITY; J];
        for j in 0..J {
            local[j] = self.local[j].slerp(to.local[j], a);
        }
        Target { root: self.root.lerp(to.root, a), local }
    }

    /// The global pose of every joint under these rotations (forward kinematics).
    pub fn pose(&self, model: &BodyModel) -> Pose {
        let mut out = Pose::default();
        let mut rot = [DQuat::IDENTITY; J];
        for j in 0..J {
            match parent(j) {
                Some(p) => {
                    rot[j] = rot[p] * self.local[j];
                    out.positions[j] = out.positions[p] + rot[p] * model.skeleton.offsets[j];
                }
                None => {
                    rot[j] = self.local[HIPS];
                    out.positions[j] = self.root;
                }
            }
            out.rotations[j] = DMat3::from_quat(rot[j]);
        }
        out
    }
}

/// Whether link `l` is `top` or below it.
fn in_subtree(top: usize, mut l: usize) -> bool {
    loop {
        if l == top {
            return true;
        }
        match parent_link(l) {
            Some(p) => l = p,
            None => return false,
        }
    }
}

/// Tilt of a pose's trunk (Hips → Neck) from the vertical, rad.
pub(crate) fn tilt(pose: &Pose) -> f64 {
    let trunk = pose.positions[NECK] - pose.positions[HIPS];
    trunk.normalize_or(DVec3::Y).dot(DVec3::Y).clamp(-1.0, 1.0).acos()
}

/// The rotation vector (axis × angle, the short way round) taking `from` to `to`: `log(to · from⁻¹)`.
pub(crate) fn rotation_between(from: DQuat, to: DQuat) -> DVec3 {
    let d = to * from.inverse();
    let d = if d.w < 0.0 { -d } else { d };
    d.to_scaled_axis()
}


/// One frame's targets of both fighters: where they start (the last frame's) and end, the rigid fits
/// they come from, and their velocities, constant over the frame.
pub(crate) struct FrameTargets {
    /// The frame's end targets.
    pub cur: [Target; 2],
    /// The rigid fits of the controllers' poses, which the tracking error is measured against.
    pub rigid: [Pose; 2],
    /// Every joint's target angular velocity relative to its parent, rad/s (parent frame).
    pub joint_omega: [[DVec3; J]; 2],
    /// The root's target velocity, m/s.
    pub root_vel: [DVec3; 2],
    /// The root's target angular velocity, rad/s.
    pub root_omega: [DVec3; 2],
}

impl FrameTargets {
    /// The targets of a frame of `dt_s` seconds from `prev` to the controllers' `poses`; joint targets
    /// turned back onto their limit are counted in `clamped`.
    pub fn new(models: [&BodyModel; 2], prev: &[Target; 2], poses: &[Pose; 2], params: &DynamicParams, dt_s: f64, clamped: &mut [u32; 2]) -> FrameTargets {
        let mut cur = *prev;
        let mut rigid = [Pose::default(); 2];
        for f in 0..2 {
            let (t, r) = Target::of(models[f], &poses[f], params, &mut clamped[f]);
            cur[f] = t;
            rigid[f] = r;
        }
        let mut joint_omega = [[DVec3::ZERO; J]; 2];
        let mut root_vel = [DVec3::ZERO; 2];
        let mut root_omega = [DVec3::ZERO; 2];
        for f in 0..2 {
            for j in 0..J {
                joint_omega[f][j] = rotation_between(prev[f].local[j], cur[f].local[j]) / dt_s;
            }
            root_vel[f] = (cur[f].root - prev[f].root) / dt_s;
            root_omega[f] = rotation_between(prev[f].local[HIPS], cur[f].local[HIPS]) / dt_s;
        }
        FrameTargets { cur, rigid, joint_omega, root_vel, root_omega }
    }
}

/// One link as the static torques need it, world frame.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LinkMass {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Centre of mass, metres.
    pub com: DVec3,
    /// The link's origin (its joint), metres.
    pub origin: DVec3,
}

/// The static part of the joint torques, as the torque on each link (world frame, N·m; each joint's
/// torque acts on its child and, opposite, on its parent): every joint holds the weight of the links
/// below it and, in a standing leg, passes the floor's support up to the trunk. The body's weight is
/// shared between the soles on the floor (`soles`: heel and toe ends, world frame) by where the centre of
/// mass stands between them (all on one, when one is down). Each joint's torque is capped at its group's
/// limit. Without it the PD motors hold a pose only by erring from it, and a body that sags a few
/// millimetres a frame hands a policy reacting to its own history a crouch that deepens frame by frame.
pub(crate) fn static_torques(links: &[LinkMass; N_LINKS], soles: [Option<(DVec3, DVec3)>; 2], params: &DynamicParams) -> [DVec3; N_LINKS] {
    let g = DVec3::new(0.0, -GRAVITY_MPS2, 0.0);
    let mut mass = [0.0f64; N_LINKS];
    let mut moment = [DVec3::ZERO; N_LINKS];
    let mut origin = [DVec3::ZERO; N_LINKS];
    let mut com = DVec3::ZERO;
    for l in 0..N_LINKS {
        mass[l] = links[l].mass_kg;
        moment[l] = links[l].com * mass[l];
        origin[l] = links[l].origin;
        com += moment[l];
    }
    // Subtree sums, children before parents (links are in parent-before-child order).
    for l in (1..N_LINKS).rev() {
        let p = parent_link(l).expect("non-root link");
        mass[p] += mass[l];
        moment[p] += moment[l];
    }
    com /= mass[0].max(1e-9);
    // Where on each sole on the floor the weight acts.
    let flat = |v: DVec3| DVec3::new(v.x, 0.0, v.z);
    let support = soles.map(|ends| {
        ends.map(|(a, b)| {
            let seg = crate::body::Segment::new(flat(a), flat(b));
            seg.at(seg.closest_param(flat(com)))
        })
    });
    let weight = -g * mass[0];
    let forces: [Option<(DVec3, DVec3)>; 2] = match support {
        [Some(l), Some(r)] => {
            let d = r - l;
            let t = if d.length_squared() > 1e-12 { ((DVec3::new(com.x, 0.0, com.z) - l).dot(d) / d.length_squared()).clamp(0.0, 1.0) } else { 0.5 };
            [Some((l, weight * (1.0 - t))), Some((r, weight * t))]
        }
        [Some(l), None] => [Some((l, weight)), None],
        [None, Some(r)] => [None, Some((r, weight))],
        [None, None] => [None, None],
    };
    let mut torque = [DVec3::ZERO; N_LINKS];
    for l in 1..N_LINKS {
        let pj = origin[l];
        // The moment about the joint of the subtree's weight and of the floor's push on its sole.
        let mut m = (moment[l] - pj * mass[l]).cross(g);
        for (side, force) in forces.iter().enumerate() {
            if let Some((at, force)) = force {
                if in_subtree(l, link_of_joint(parent(TOES[side]).expect("ankle")).expect("ankle link")) {
                    m += (*at - pj).cross(*force);
                }
            }
        }
        let limit = params.gains_of_link(l).max_torque_nm;
        let t = -m;
        torque[l] = if t.length() > limit { t * (limit / t.length()) } else { t };
    }
    let mut on_link = [DVec3::ZERO; N_LINKS];
    for l in 1..N_LINKS {
        on_link[l] += torque[l];
        on_link[parent_link(l).expect("non-root link")] -= torque[l];
    }
    on_link
}

/// The root link's state, world frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RootState {
    /// Position of the root's origin, metres.
    pub position: DVec3,
    /// Linear velocity, m/s.
    pub velocity: DVec3,
    /// Rotation.
    pub rotation: DQuat,
    /// Angular velocity, rad/s.
    pub angular_velocity: DVec3,
}

/// The residual root force (N) and torque (N·m) of one step: a PD law towards the target root, each
/// capped at `assist_bw` × body weight (× 1 m for the torque); and whether either was capped.
pub(crate) fn residual(params: &DynamicParams, assist_bw: f64, mass_kg: f64, root: &RootState, t: &Target, v_target: DVec3, w_target: DVec3) -> (DVec3, DVec3, bool) {
    let cap_force = assist_bw * mass_kg * GRAVITY_MPS2;
    let cap_torque = cap_force * 1.0;
    let (x, v, q, w) = (root.position, root.velocity, root.rotation, root.angular_velocity);
    let mut force = mass_kg * (params.root_kp_per_s2 * (t.root - x) + params.root_kd_per_s * (v_target - v));
    let mut torque = params.root_rot_kp_nm_per_rad * rotation_between(q, t.local[HIPS]) + params.root_rot_kd_nms_per_rad * (w_target - w);
    let mut capped = false;
    if force.length() > cap_force {
        force *= cap_force / force.length();
        capped = true;
    }
    if torque.length() > cap_torque {
        torque *= cap_torque / torque.length();
        capped = true;
    }
    (force, torque, capped)
}

/// Fills fighter `f`'s figures of `frame` that follow from its simulated pose at the frame's end: the
/// assist as a fraction of body weight, the tracking errors against the rigid target, the head's
/// height, the trunk's tilt, and whether it is down where its target is not (a capture that kneels
/// takes its body down with it). A pose that is not finite is an error naming `engine`'s simulation.
pub(crate) fn judge_pose(frame: &mut DynamicFrame, f: usize, pose: &Pose, rigid: &Pose, params: &DynamicParams, mass_kg: f64, engine: &str) -> Result<()> {
    if let Some(j) = (0..J).find(|&j| !pose.positions[j].is_finite() || !pose.rotations[j].is_finite()) {
        return Err(PhysicsError::Motion(format!("dynamic physics{engine}: fighter {f}'s joint {j} left the finite range (the simulation diverged)")));
    }
    frame.assist_fraction_bw[f] = frame.assist_force_n[f] / (mass_kg * GRAVITY_MPS2);
    let mut sum = 0.0;
    for j in 0..J {
        let e = (pose.positions[j] - rigid.positions[j]).length();
        frame.joint_error_m[f][j] = e;
        sum += e;
        frame.max_joint_error_m[f] = frame.max_joint_error_m[f].max(e);
    }
    frame.tracking_error_m[f] = sum / J as f64;
    let head = pose.positions[HEAD];
    frame.head_height_m[f] = head.y;
    frame.trunk_tilt_rad[f] = tilt(pose);
    let target_tilt = tilt(rigid);
    frame.fallen[f] = (head.y < params.fall_head_height_m && rigid.positions[HEAD].y - head.y > FALL_HEAD_MARGIN_M)
        || (frame.trunk_tilt_rad[f] > params.fall_tilt_rad && frame.trunk_tilt_rad[f] - target_tilt > FALL_TILT_MARGIN_RAD);
    Ok(())
}

/// Fighter pose as simulated: every link's joint where its body is (`links`: each link's origin and
/// rotation, world frame), the toe bases from their ankle and the target's toe rotation, rounded to what a
/// bout file keeps (a written dynamic bout holds exactly the poses its hits were found on).
pub(crate) fn pose_of_links(model: &BodyModel, links: &[(DVec3, DQuat); N_LINKS], t: &Target) -> Pose {
    let mut out = Pose::default();
    for (l, &j) in LINK_JOINTS.iter().enumerate() {
        out.positions[j] = links[l].0;
        out.rotations[j] = DMat3::from_quat(links[l].1.normalize());
    }
    for &toe in &TOES {
        let ankle = parent(toe).expect("a toe base has a parent");
        out.positions[toe] = out.positions[ankle] + out.rotations[ankle] * model.skeleton.offsets[toe];
        out.rotations[toe] = out.rotations[ankle] * DMat3::from_quat(t.local[toe]);
    }
    crate::stored::as_stored(&out)
}
