//! Motion synthesis of one fighter: library clips played along a root trajectory that the boxer steers to
//! face the opponent, cross-faded over [`BLEND_FRAMES`], with procedural layers (block, slip, duck), punches
//! aimed at a target by two-bone IK of the arm, and feet locked to the ground where the clip has contact.

use glam::{DMat3, DQuat, DVec3};
use ringside_motion::skeleton::{parent, Skeleton, HEAD, J, LEFT_HAND, NECK, RIGHT_HAND, TOES};
use ringside_motion::Pose;

use super::labels::Action;
use super::library::{LibFrame, Library};
use super::FPS;

/// Cross-fade between clips for guard, footwork and punch starts: 9 frames = 0.3 s at 30 fps.
pub const BLEND_FRAMES: usize = 9;
/// Cross-fade into reactions (defences, hit reactions, going down): 7 frames = 0.23 s.
pub const REACT_BLEND_FRAMES: usize = 7;
/// Distance from the wrist joint to the centre of the fist, along the forearm.
pub const FIST_OFFSET_M: f64 = 0.08;
/// Radius of the gloved fist's sphere in the geometric hit test (a boxing glove is about 0.16 m across).
pub const FIST_RADIUS_M: f64 = 0.08;
/// Head sphere: centre this far above the Head joint along the neck, radius.
pub const HEAD_CENTRE_M: f64 = 0.09;
/// Radius of the head sphere, metres.
pub const HEAD_RADIUS_M: f64 = 0.11;
/// Torso capsule radius (Spine to Neck).
pub const TORSO_RADIUS_M: f64 = 0.15;
/// Radius of the defender's glove capsule (wrist to fist centre), for blocks.
pub const FOREARM_RADIUS_M: f64 = 0.06;
/// Largest correction the aiming IK adds to a punch's wrist, metres.
pub const MAX_AIM_M: f64 = 0.4;
/// A foot lock is dropped when holding it would pull the toe further than this from the clip's toe.
const MAX_LOCK_STRETCH_M: f64 = 0.15;

/// Time constant with which the clips' own turning is forgotten by the heading control, seconds.
const TWIST_TIME_S: f64 = 0.6;

/// Frames over which a new foot lock is eased in.
const LOCK_EASE_FRAMES: f64 = 4.0;

/// Frames over which a released foot returns to where the clip puts it.
const RELEASE_FRAMES: usize = 6;

/// Joints of the legs (hip, knee, ankle, toe) and arms (shoulder, elbow, wrist), left then right.
const LEGS: [[usize; 4]; 2] = [[13, 14, 15, 16], [17, 18, 19, 20]];
const ARMS: [[usize; 3]; 2] = [[6, 7, 8], [10, 11, 12]];

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// The angle `a` wrapped into [−π, π).
pub fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

/// Yaw rotation (about +Y, forward = +Z) as a quaternion.
pub fn yaw_quat(yaw: f64) -> DQuat {
    DQuat::from_rotation_y(yaw)
}

/// A clip being played: library index and the next frame to show.
#[derive(Clone, Copy, Debug)]
pub struct Playback {
    /// Index of the clip in the library.
    pub clip: usize,
    /// Next frame of the clip to show.
    pub frame: usize,
}

/// A procedural defensive layer over the base clip.
#[derive(Clone, Copy, Debug)]
pub struct Overlay {
    /// The defensive action the layer plays (block, slip or duck).
    pub kind: Action,
    /// Slip: +1 leans to the fighter's right, −1 to its left.
    pub side: f64,
    /// Frames of the layer played so far.
    pub frame: usize,
    /// Length of the layer, frames.
    pub duration: usize,
    /// Set when the layer is cut short: its envelope then and the frames of fade-out done.
    pub cut: Option<(f64, usize)>,
}

/// Frames over which a cut layer fades out.
const CUT_FRAMES: usize = 5;

impl Overlay {
    /// A layer of `kind` leaning to `side` (slips), lasting `duration` frames.
    pub fn new(kind: Action, side: f64, duration: usize) -> Overlay {
        Overlay {
            kind,
            side,
            frame: 0,
            duration,
            cut: None,
        }
    }

    /// Envelope 0..1..0: up in 5 frames (0.17 s), down over the last 6.
    fn envelope(&self) -> f64 {
        if let Some((e0, k)) = self.cut {
            return e0 * smoothstep(1.0 - k as f64 / CUT_FRAMES as f64);
        }
        let up = smoothstep(self.frame as f64 / 5.0);
        let down = smoothstep((self.duration as f64 - self.frame as f64) / 6.0);
        up.min(down)
    }
}

/// Aiming of a punch: the world point the fist should reach at the apex.
#[derive(Clone, Copy, Debug)]
pub struct Aim {
    /// Where the wrist would be at the apex without correction (world, fixed at the punch start).
    pub nominal_apex: DVec3,
    /// Where the wrist should be at the apex (world); updated by the boxer until it freezes the aim.
    pub target_wrist: DVec3,
    /// Clip frame the punch was entered at (the correction ramps from there).
    pub entry: usize,
}

/// The synthesised body of one fighter.
#[derive(Clone, Debug)]
pub struct Body {
    /// Ground position of the root (y = 0) and heading (0 = facing +Z).
    pub root: DVec3,
    /// Heading, radians about +Y (0 = facing +Z).
    pub yaw: f64,
    /// The clip being played.
    pub cur: Playback,
    /// Clip being faded out and frames of fade done.
    prev: Option<(Playback, usize, usize)>,
    /// A held frame to fade from instead of `prev`'s clip.
    hold: Option<LibFrame>,
    /// The root follows the current clip alone during the fade.
    own_root: bool,
    /// The defensive layer over the clip, if any.
    pub overlay: Option<Overlay>,
    /// The aim of the punch being thrown, if any.
    pub aim: Option<Aim>,
    /// Correction last applied by the aim (hand, vector), and one being faded out after a cut (hand,
    /// vector, frames done).
    last_aim: Option<(usize, DVec3)>,
    aim_fade: Option<(usize, DVec3, usize)>,
    /// Frames each foot has been locked (the lock is eased in).
    locked_for: [usize; 2],
    /// Extra root velocity from landed hits (m/s), following `impulse`, which decays.
    pub push: DVec3,
    /// Impulse of landed hits that the push follows, decaying, m/s.
    pub impulse: DVec3,
    /// Recent turning of the clips, radians (see `step_root`).
    pub twist: f64,
    /// Extra heading for the punch being set up or thrown (its apex direction differs from the mean), and
    /// the value it is moving toward.
    pub yaw_offset: f64,
    /// The heading offset `yaw_offset` moves toward, radians.
    pub yaw_offset_goal: f64,
    locks: [Option<DVec3>; 2],
    release: [DVec3; 2],
    /// Frames since each foot's lock was released (the offset fades out with a smoothstep).
    released: [usize; 2],
    frame: LibFrame,
    /// Frame of the current clip shown by the last `step_root`.
    pub shown: usize,
    envelope: Option<(Action, f64, f64)>,
    /// The current pose.
    pub pose: Pose,
    /// The previous frame's pose.
    pub prev_pose: Pose,
}

impl Body {
    /// A body playing `clip` of `lib` from `start_frame`, its root at `root` facing `yaw` (radians).
    pub fn new(lib: &Library, clip: usize, start_frame: usize, root: DVec3, yaw: f64) -> Body {
        let frame = lib.clips[clip].frames[start_frame.min(lib.clips[clip].len() - 1)];
        let mut body = Body {
            root,
            yaw,
            cur: Playback {
                clip,
                frame: start_frame,
            },
            prev: None,
            hold: None,
            own_root: false,
            overlay: None,
            aim: None,
            last_aim: None,
            aim_fade: None,
            locked_for: [0; 2],
            push: DVec3::ZERO,
            impulse: DVec3::ZERO,
            twist: 0.0,
            yaw_offset: 0.0,
            yaw_offset_goal: 0.0,
            locks: [None; 2],
            release: [DVec3::ZERO; 2],
            released: [RELEASE_FRAMES; 2],
            frame,
            shown: start_frame,
            envelope: None,
            pose: Pose::default(),
            prev_pose: Pose::default(),
        };
        body.build_pose(lib);
        body.prev_pose = body.pose;
        body
    }

    /// Starts `clip` at `frame`, fading the current one out.
    pub fn play(&mut self, clip: usize, frame: usize, blend_frames: usize) {
        self.play_with(clip, frame, blend_frames, false);
    }

    /// [`Body::play`]; with `own_root` the root follows the new clip at once (only the pose is faded), so
    /// that a punch turns and travels exactly as captured and lands where its aim predicts.
    pub fn play_with(&mut self, clip: usize, frame: usize, blend_frames: usize, own_root: bool) {
        self.own_root = own_root;
        // Fading out of a fade already under way: hold the frame last shown instead of jumping.
        self.hold = if self.prev.is_some() {
            Some(self.frame)
        } else {
            None
        };
        self.prev = Some((self.cur, 0, blend_frames.max(1)));
        self.cur = Playback { clip, frame };
        self.aim = None;
        self.aim_fade = self.last_aim.take().map(|(h, c)| (h, c, 0));
    }

    /// Frames left in the current clip (0 when holding its last frame).
    pub fn remaining(&self, lib: &Library) -> usize {
        lib.clips[self.cur.clip]
            .len()
            .saturating_sub(self.cur.frame)
    }

    fn sample(lib: &Library, p: &Playback) -> LibFrame {
        let clip = &lib.clips[p.clip];
        let mut f = clip.frames[p.frame.min(clip.len() - 1)];
        if p.frame >= clip.len() {
            // Holding the last frame: no root motion of its own.
            f.d_pos = DVec3::ZERO;
            f.d_yaw = 0.0;
        }
        f
    }

    /// Shows the next frame of the clips and moves the root: the clip's own root motion, a heading
    /// correction toward `target_yaw` (gain `gain` 1/s, at most `max_turn` rad/s) and the hit push.
    pub fn step_root(&mut self, lib: &Library, target_yaw: Option<f64>, gain: f64, max_turn: f64) {
        let cur = Body::sample(lib, &self.cur);
        let frame = match &self.prev {
            Some((p, k, n)) => {
                let mut from = match &self.hold {
                    Some(h) => *h,
                    None => Body::sample(lib, p),
                };
                if self.hold.is_some() {
                    from.d_pos = DVec3::ZERO;
                    from.d_yaw = 0.0;
                }
                let mut out = blend(
                    &from,
                    &cur,
                    smoothstep((*k as f64 + 1.0) / (*n as f64 + 1.0)),
                );
                if self.own_root {
                    // The root takes the new clip's motion within 3 frames.
                    let w = smoothstep((*k as f64 + 1.0) / 3.0);
                    out.d_pos = from.d_pos.lerp(cur.d_pos, w);
                    out.d_yaw = from.d_yaw * (1.0 - w) + cur.d_yaw * w;
                }
                out
            }
            None => cur,
        };
        let heading = yaw_quat(self.yaw);
        // The push follows its impulse over a few frames, so a hit does not jerk the whole body.
        self.push = self.push * 0.6 + self.impulse * 0.4;
        self.impulse *= (-1.0 / (0.15 * FPS)).exp();
        self.root += heading * frame.d_pos + self.push / FPS;
        self.root.y = 0.0;
        let mut turn = frame.d_yaw;
        // The clip's own turning (the hips' twist in a cross, a hook) is let through: the heading is steered
        // toward the target plus the recent turning of the clip, which fades with a 0.6 s time constant.
        self.twist = self.twist * (-1.0 / (TWIST_TIME_S * FPS)).exp() + frame.d_yaw;
        self.yaw_offset += (self.yaw_offset_goal - self.yaw_offset) * 0.2;
        if let Some(t) = target_yaw {
            let err = wrap_angle(t + self.twist + self.yaw_offset - (self.yaw + turn));
            turn += (gain * err).clamp(-max_turn, max_turn) / FPS;
        }
        self.yaw = wrap_angle(self.yaw + turn);
        self.frame = frame;
        self.shown = self.cur.frame;
        self.envelope = self.overlay.map(|o| (o.kind, o.side, o.envelope()));
        // Advance for the next frame.
        self.cur.frame += 1;
        if let Some((p, k, n)) = &mut self.prev {
            p.frame += 1;
            *k += 1;
            if *k >= *n {
                self.prev = None;
            }
        }
        if let Some(o) = &mut self.overlay {
            o.frame += 1;
            let done = match &mut o.cut {
                Some((_, k)) => {
                    *k += 1;
                    *k >= CUT_FRAMES
                }
                None => o.frame >= o.duration,
            };
            if done {
                self.overlay = None;
            }
        }
    }

    /// Moves the fighter on the ground by `d` (a correction from outside): the root and the feet's locks.
    pub fn translate(&mut self, d: DVec3) {
        self.root += d;
        self.root.y = 0.0;
        for lock in self.locks.iter_mut().flatten() {
            *lock += d;
        }
    }

    /// Whether a layer is on and not fading out after a cut.
    pub fn layer_active(&self) -> bool {
        self.overlay.is_some_and(|o| o.cut.is_none())
    }

    /// Fades the current layer out over a few frames instead of dropping it.
    pub fn cut_layer(&mut self) {
        if let Some(o) = &mut self.overlay {
            if o.cut.is_none() {
                o.cut = Some((o.envelope(), 0));
            }
        }
    }

    /// Builds the global pose of this frame from the root, the blended clip frame and the layers.
    pub fn build_pose(&mut self, lib: &Library) {
        let skel = &lib.skeleton;
        let mut f = self.frame;
        let heading = yaw_quat(self.yaw);
        // Procedural layers that change the pose before forward kinematics.
        let mut spine_turn = DQuat::IDENTITY;
        let hips_height = f.hips.y;
        let env = self.envelope.map_or(0.0, |e| e.2);
        if let Some((kind, side, _)) = self.envelope {
            match kind {
                Action::Duck => {
                    f.hips.y -= 0.13 * env;
                    spine_turn = DQuat::from_axis_angle(heading * DVec3::X, 0.22 * env);
                }
                Action::Slip => {
                    f.hips.y -= 0.05 * env;
                    f.hips.x -= 0.04 * env * side;
                    spine_turn = DQuat::from_axis_angle(heading * DVec3::Z, 0.2 * env * side)
                        * DQuat::from_axis_angle(heading * DVec3::X, 0.08 * env);
                }
                _ => {}
            }
        }
        // Leaning into a punch whose target is beyond the arm's reach: the upper body bends toward it (up to
        // 0.2 rad, with the aim's weight), judged on the previous frame's shoulder.
        if let Some((w, hand, target)) = self.aim_weight(lib) {
            let arm = if hand == LEFT_HAND { ARMS[0] } else { ARMS[1] };
            let reach = skel.bone_length(arm[1]) + skel.bone_length(arm[2]);
            let shoulder = self.pose.positions[arm[0]];
            let excess = (target - shoulder).length() - 0.95 * reach;
            let dir = DVec3::new(target.x - shoulder.x, 0.0, target.z - shoulder.z);
            if let (true, Some(axis)) = (excess > 0.0, DVec3::Y.cross(dir).try_normalize()) {
                let lean = (excess / 0.6).clamp(0.0, 0.2) * w;
                spine_turn = DQuat::from_axis_angle(axis, lean) * spine_turn;
            }
        }
        let (mut p, mut q) = forward_kinematics(
            skel,
            self.root + heading * f.hips,
            heading * f.local[0],
            &f.local,
            spine_turn,
        );
        // Block: both wrists in front of the face.
        if let Some((kind, _, _)) = self.envelope {
            if kind == Action::Block && env > 0.0 {
                let head = head_centre(&p);
                let fwd = heading * DVec3::Z;
                let left = heading * DVec3::X;
                for (side, arm) in ARMS.iter().enumerate() {
                    let s = if side == 0 { 1.0 } else { -1.0 };
                    let target = head + fwd * 0.2 + left * (0.07 * s) - DVec3::Y * 0.06;
                    let t = p[arm[2]].lerp(target, env);
                    two_bone_ik(&mut p, &mut q, arm[0], arm[1], arm[2], &[], t, -DVec3::Y);
                }
            }
        }
        // Aiming: move the punching wrist toward the target, most at the apex.

        if let Some((w, hand, _)) = self.aim_weight(lib) {
            let aim = self.aim.expect("aim weight implies an aim");
            // Toward the target itself (not by the predicted error): blends and the root motion then do not
            // throw the punch off.
            let correction = (aim.target_wrist - p[hand]).clamp_length_max(MAX_AIM_M) * w;
            let arm = if hand == LEFT_HAND { ARMS[0] } else { ARMS[1] };
            let t = p[hand] + correction;
            two_bone_ik(&mut p, &mut q, arm[0], arm[1], arm[2], &[], t, -DVec3::Y);
            self.last_aim = Some((hand, correction));
        } else {
            self.last_aim = None;
        }
        if let Some((hand, c, k)) = &mut self.aim_fade {
            *k += 1;
            let w = 1.0 - smoothstep(*k as f64 / REACT_BLEND_FRAMES as f64);
            let arm = if *hand == LEFT_HAND { ARMS[0] } else { ARMS[1] };
            let t = p[*hand] + *c * w;
            two_bone_ik(&mut p, &mut q, arm[0], arm[1], arm[2], &[], t, -DVec3::Y);
            if *k >= REACT_BLEND_FRAMES {
                self.aim_fade = None;
            }
        }
        // Foot locking.
        for side in 0..2 {
            let leg = LEGS[side];
            let toe = p[TOES[side]];
            let target = if f.contact[side] {
                let carried = self.release[side]
                    * (1.0 - smoothstep(self.released[side] as f64 / RELEASE_FRAMES as f64));
                let lock = *self.locks[side].get_or_insert(toe + carried);
                self.released[side] = 0;
                // Ease into the lock over a few frames (the clip's toe may still be moving a little).
                self.locked_for[side] += 1;
                let ease = smoothstep(self.locked_for[side] as f64 / LOCK_EASE_FRAMES);
                let lock = (toe + carried).lerp(lock, ease);
                let mut t = DVec3::new(lock.x, toe.y, lock.z);
                if (t - toe).length() > MAX_LOCK_STRETCH_M {
                    // Too far from where the clip puts the foot: drag the lock along (a slide, not a jump).
                    t = toe + (t - toe).clamp_length_max(MAX_LOCK_STRETCH_M);
                    self.locks[side] = Some(t);
                }
                self.release[side] = t - toe;
                t
            } else {
                self.locks[side] = None;
                self.locked_for[side] = 0;
                self.released[side] = (self.released[side] + 1).min(RELEASE_FRAMES);
                toe + self.release[side]
                    * (1.0 - smoothstep(self.released[side] as f64 / RELEASE_FRAMES as f64))
            };
            // Layers that lower the hips keep the feet at the clip's height.
            let target = target + DVec3::Y * (hips_height - f.hips.y);
            if (target - toe).length_squared() > 1e-12 {
                let ankle = target - (toe - p[leg[2]]);
                let fwd = heading * DVec3::Z;
                two_bone_ik(
                    &mut p,
                    &mut q,
                    leg[0],
                    leg[1],
                    leg[2],
                    &[leg[3]],
                    ankle,
                    fwd,
                );
            }
        }
        let mut pose = Pose::default();
        for j in 0..J {
            pose.positions[j] = p[j];
            pose.rotations[j] = DMat3::from_quat(q[j]);
        }
        self.prev_pose = self.pose;
        self.pose = pose;
    }

    /// Weight of the aiming correction on this frame (0 at the entry, 1 at the apex, 0 again when the next
    /// clip takes over), the punching hand and the wrist target.
    fn aim_weight(&self, lib: &Library) -> Option<(f64, usize, DVec3)> {
        let clip = &lib.clips[self.cur.clip];
        let (aim, apex, hand) = (self.aim?, clip.apex?, clip.hand?);
        let k = self.shown as f64;
        let a = apex as f64;
        let e = aim.entry as f64;
        let end = (clip.len() as f64 - BLEND_FRAMES as f64).max(a + 2.0);
        let w = if k <= a {
            smoothstep((k - e) / (a - e).max(1.0))
        } else {
            smoothstep(1.0 - (k - a) / (end - a))
        };
        Some((w, hand, aim.target_wrist))
    }

    /// Key joints of the current pose in the current root frame, for [`Library::best_entry`].
    pub fn key(&self) -> super::library::Key {
        use super::library::MATCH_JOINTS;
        let inv = yaw_quat(self.yaw).inverse();
        let mut key = [DVec3::ZERO; 2 * MATCH_JOINTS.len()];
        for (i, &j) in MATCH_JOINTS.iter().enumerate() {
            key[i] = inv * (self.pose.positions[j] - self.root);
            key[MATCH_JOINTS.len() + i] =
                inv * (self.pose.positions[j] - self.prev_pose.positions[j]) * 3.0;
        }
        key
    }

    /// World position of the fist centre of a hand joint in the current pose.
    pub fn fist(&self, hand: usize) -> DVec3 {
        fist_of(&self.pose, hand)
    }
}

/// Fist centre: the wrist pushed along the forearm.
pub fn fist_of(pose: &Pose, hand: usize) -> DVec3 {
    let elbow = pose.positions[parent(hand).expect("hand has a parent")];
    let wrist = pose.positions[hand];
    wrist + (wrist - elbow).normalize_or_zero() * FIST_OFFSET_M
}

/// Centre of the head sphere.
pub fn head_centre(p: &[DVec3; J]) -> DVec3 {
    p[HEAD] + (p[HEAD] - p[NECK]).normalize_or(DVec3::Y) * HEAD_CENTRE_M
}

/// Blend of two clip frames (`w` = weight of `b`).
fn blend(a: &LibFrame, b: &LibFrame, w: f64) -> LibFrame {
    let mut out = *b;
    for j in 0..J {
        out.local[j] = a.local[j].slerp(b.local[j], w).normalize();
    }
    out.hips = a.hips.lerp(b.hips, w);
    out.d_pos = a.d_pos.lerp(b.d_pos, w);
    out.d_yaw = a.d_yaw * (1.0 - w) + b.d_yaw * w;
    out.contact = if w < 0.5 { a.contact } else { b.contact };
    out
}

/// Forward kinematics with quaternions; `spine_turn` (a world rotation) is applied at Spine and Spine1 (half
/// each), bending the upper body about its own joints.
fn forward_kinematics(
    skel: &Skeleton,
    hips: DVec3,
    hips_rot: DQuat,
    local: &[DQuat; J],
    spine_turn: DQuat,
) -> ([DVec3; J], [DQuat; J]) {
    let mut p = [DVec3::ZERO; J];
    let mut q = [DQuat::IDENTITY; J];
    p[0] = hips;
    q[0] = hips_rot;
    let half = DQuat::IDENTITY.slerp(spine_turn, 0.5);
    for j in 1..J {
        let par = parent(j).expect("non-root");
        p[j] = p[par] + q[par] * skel.offsets[j];
        q[j] = q[par] * local[j];
        if j == 1 || j == 2 {
            q[j] = (half * q[j]).normalize();
        }
    }
    (p, q)
}

/// Two-bone IK: moves joint `c` (its global rotation kept) to `target` by rotating the bones a→b and b→c,
/// keeping the bend plane of the current pose (or `pole` when the chain is straight); `desc` are the joints
/// below `c`, translated with it.
#[allow(clippy::too_many_arguments)]
pub fn two_bone_ik(
    p: &mut [DVec3; J],
    q: &mut [DQuat; J],
    a: usize,
    b: usize,
    c: usize,
    desc: &[usize],
    target: DVec3,
    pole: DVec3,
) {
    let l1 = (p[b] - p[a]).length();
    let l2 = (p[c] - p[b]).length();
    let to = target - p[a];
    let Some(dir) = to.try_normalize() else {
        return;
    };
    let dist = to.length().clamp((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-4);
    let mid = p[b] - p[a];
    let mut bend = mid - dir * mid.dot(dir);
    if bend.length_squared() < 1e-8 {
        bend = pole - dir * pole.dot(dir);
    }
    let Some(bend) = bend.try_normalize() else {
        return;
    };
    let ca = ((l1 * l1 + dist * dist - l2 * l2) / (2.0 * l1 * dist)).clamp(-1.0, 1.0);
    let sa = (1.0 - ca * ca).max(0.0).sqrt();
    let new_b = p[a] + (dir * ca + bend * sa) * l1;
    let new_c = p[a] + dir * dist;
    let (Some(u0), Some(u1)) = (
        (p[b] - p[a]).try_normalize(),
        (new_b - p[a]).try_normalize(),
    ) else {
        return;
    };
    let r1 = DQuat::from_rotation_arc(u0, u1);
    let lower = r1 * (p[c] - p[b]);
    let (Some(v0), Some(v1)) = (lower.try_normalize(), (new_c - new_b).try_normalize()) else {
        return;
    };
    let r2 = DQuat::from_rotation_arc(v0, v1);
    q[a] = (r1 * q[a]).normalize();
    q[b] = (r2 * r1 * q[b]).normalize();
    let delta = new_c - p[c];
    p[b] = new_b;
    p[c] = new_c;
    for &d in desc {
        p[d] += delta;
    }
}

/// The hands of a pose, for contact tests.
pub const HAND_JOINTS: [usize; 2] = [LEFT_HAND, RIGHT_HAND];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bone_ik_reaches_a_reachable_target_and_keeps_lengths() {
        let mut p = [DVec3::ZERO; J];
        let mut q = [DQuat::IDENTITY; J];
        p[6] = DVec3::new(0.0, 1.4, 0.0);
        p[7] = DVec3::new(0.0, 1.1, 0.05);
        p[8] = DVec3::new(0.0, 0.85, 0.0);
        let target = DVec3::new(0.2, 1.3, 0.35);
        two_bone_ik(&mut p, &mut q, 6, 7, 8, &[], target, -DVec3::Y);
        assert!((p[8] - target).length() < 1e-9);
        assert!(((p[7] - p[6]).length() - (0.3f64 * 0.3 + 0.05 * 0.05).sqrt()).abs() < 1e-9);
        // The rotation of the upper bone maps the old bone direction onto the new one.
        let old = DVec3::new(0.0, -0.3, 0.05).normalize();
        assert!((q[6] * old - (p[7] - p[6]).normalize()).length() < 1e-9);
    }
}
