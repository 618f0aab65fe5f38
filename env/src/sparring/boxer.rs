//! The scripted boxer: a behaviour state machine per fighter that reacts to the other one. It keeps range
//! and circles, stays inside the ring, attacks when in range, defends against an incoming punch (block,
//! slip, duck or step back) with a reaction latency and probability drawn from the bout's seeded RNG, and
//! plays a hit reaction (or goes down) when a punch lands. Its parameters are a [`Style`].

use glam::DVec3;
use rand::Rng;
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use super::labels::{Action, Stance};
use super::library::Library;
use super::synthesis::{
    head_centre, wrap_angle, yaw_quat, Aim, Body, Overlay, BLEND_FRAMES, FIST_OFFSET_M,
    FIST_RADIUS_M, HEAD_RADIUS_M, REACT_BLEND_FRAMES, TORSO_RADIUS_M,
};
use super::{FPS, RING_HALF_M};

/// How deep into the target sphere or capsule a punch is aimed, metres.
const AIM_DEPTH_M: f64 = 0.14;

/// A boxer's style: what makes bouts differ. All probabilities are per opportunity.
#[derive(Clone, Debug, Serialize)]
pub struct Style {
    /// Preset the parameters were drawn around: `outboxer`, `pressure`, `counter` or `brawler`.
    pub name: String,
    /// Mean pause between attacks once in range, seconds (exponentially distributed, 0.3 s minimum).
    pub attack_gap_s: f64,
    /// Probability that a punch is followed at once by another (a combination).
    pub combo: f64,
    /// Probability of reacting to an attack onset with a defensive action.
    pub defence: f64,
    /// Reaction latency: mean and standard deviation in seconds (clipped to 0.1..0.45 s).
    pub reaction_mean_s: f64,
    /// Standard deviation of the reaction latency, seconds.
    pub reaction_sd_s: f64,
    /// Shares of the reactions: block (high guard), slip, duck; the rest steps back.
    pub block: f64,
    /// Share of the reactions that slip.
    pub slip: f64,
    /// Share of the reactions that duck.
    pub duck: f64,
    /// Probability of circling (a side step) rather than waiting in guard when in range.
    pub footwork: f64,
    /// Preferred root distance to the opponent, added to the reach of its punches, metres.
    pub range_bias_m: f64,
    /// Standard deviation of the aim error of a punch, metres per axis.
    pub accuracy_m: f64,
    /// Share of landed power punches (cross, hook, uppercut) that cause a heavy hit reaction.
    pub power: f64,
    /// Damage (1 per light hit, 2.5 per heavy) after which a heavy hit may knock this boxer down.
    pub chin: f64,
    /// Weights of jab, cross, lead hook, lead uppercut.
    pub punch_mix: [f64; 4],
    /// Share of punches aimed at the body instead of the head.
    pub body_shots: f64,
}

impl Style {
    /// The four presets.
    pub fn preset(name: &str) -> Option<Style> {
        let base = Style {
            name: name.to_string(),
            attack_gap_s: 2.6,
            combo: 0.25,
            defence: 0.85,
            reaction_mean_s: 0.2,
            reaction_sd_s: 0.05,
            block: 0.45,
            slip: 0.25,
            duck: 0.2,
            footwork: 0.3,
            range_bias_m: 0.0,
            accuracy_m: 0.035,
            power: 0.35,
            chin: 14.0,
            punch_mix: [0.4, 0.25, 0.17, 0.18],
            body_shots: 0.2,
        };
        Some(match name {
            "outboxer" => Style {
                attack_gap_s: 3.1,
                combo: 0.2,
                footwork: 0.45,
                range_bias_m: 0.1,
                punch_mix: [0.55, 0.25, 0.1, 0.1],
                slip: 0.3,
                ..base
            },
            "pressure" => Style {
                attack_gap_s: 2.1,
                combo: 0.35,
                footwork: 0.2,
                range_bias_m: -0.08,
                defence: 0.75,
                block: 0.6,
                slip: 0.15,
                ..base
            },
            "counter" => Style {
                attack_gap_s: 3.2,
                combo: 0.2,
                defence: 0.95,
                reaction_mean_s: 0.17,
                slip: 0.35,
                duck: 0.25,
                block: 0.3,
                ..base
            },
            "brawler" => Style {
                attack_gap_s: 2.3,
                combo: 0.4,
                defence: 0.70,
                reaction_mean_s: 0.24,
                accuracy_m: 0.045,
                power: 0.5,
                punch_mix: [0.2, 0.3, 0.27, 0.23],
                body_shots: 0.3,
                ..base
            },
            _ => return None,
        })
    }

    /// The preset names [`Style::preset`] takes.
    pub const PRESETS: [&'static str; 4] = ["outboxer", "pressure", "counter", "brawler"];

    /// A preset drawn at random with every number jittered by up to ±15 %.
    pub fn sample(rng: &mut Pcg64Mcg) -> Style {
        let name = Style::PRESETS[rng.random_range(0..Style::PRESETS.len())];
        let mut s = Style::preset(name).expect("known preset");
        let mut j = |v: &mut f64| *v *= rng.random_range(0.85..1.15);
        j(&mut s.attack_gap_s);
        j(&mut s.combo);
        j(&mut s.defence);
        j(&mut s.reaction_mean_s);
        j(&mut s.footwork);
        j(&mut s.accuracy_m);
        j(&mut s.power);
        j(&mut s.chin);
        s.defence = s.defence.min(0.95);
        s
    }
}

/// What a boxer is doing, for its decisions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// In guard, waiting.
    Idle,
    /// Stepping (keeping range or circling).
    Step,
    /// Throwing a punch.
    Attack,
    /// Defending (block, slip, duck or step back).
    Defend,
    /// Reacting to a landed hit.
    Hit,
    /// Knocked down.
    Down,
    /// Getting up after a knockdown.
    GetUp,
}

/// A punch in flight.
#[derive(Clone, Copy, Debug)]
pub struct Punch {
    /// The punch's clip in the library.
    pub clip: usize,
    /// The punching hand's joint index.
    pub hand: usize,
    /// Frame of the clip at full extension.
    pub apex: usize,
    /// Aimed at the body rather than the head.
    pub to_body: bool,
    /// Aim error drawn from the style's accuracy, metres.
    pub error: DVec3,
    /// Whether the punch has landed, been blocked or missed.
    pub resolved: bool,
    /// Closest the fist came to the head sphere's surface so far, metres.
    pub closest_head_m: f64,
}

/// Result of a punch, decided by the geometric hand-versus-target test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Landed on the head.
    HitHead,
    /// Landed on the body.
    HitBody,
    /// Met the guard.
    Blocked,
}

/// What the opponent shows a boxer at decision time.
#[derive(Clone, Copy, Debug)]
pub struct View {
    /// The opponent's root position on the ground, metres.
    pub root: DVec3,
    /// The opponent's mode.
    pub mode: Mode,
    /// The opponent began a punch this frame, with this hand joint.
    pub attack_onset: Option<usize>,
    /// The opponent's head centre, metres.
    pub head: DVec3,
    /// The opponent's chest, metres.
    pub chest: DVec3,
    /// Lateral position of the opponent's punching hand in this boxer's root frame (+ = its left).
    pub hand_lateral: f64,
}

/// One fighter: style, synthesised body and behaviour state.
#[derive(Clone, Debug)]
pub struct Boxer {
    /// The boxer's style.
    pub style: Style,
    /// The boxer's stance.
    pub stance: Stance,
    /// The synthesised body: clip playback, root and pose.
    pub body: Body,
    /// The current action label.
    pub action: Action,
    /// What the boxer is doing.
    pub mode: Mode,
    idle_until: usize,
    pending: Option<(usize, f64)>,
    /// The punch in flight, if any.
    pub punch: Option<Punch>,
    next_attack_at: usize,
    combo_next: bool,
    /// The frame of the current decision.
    frame_now: usize,
    /// Punches cut short before their contact window closed (the generator records them as misses).
    pub abandoned: Vec<Punch>,
    /// A punch being set up: clip, and the frame by which it is thrown whatever the heading.
    planned: Option<(usize, usize)>,
    /// Damage taken since the last knockdown (a heavy hit counts more); past the style's `chin`, it goes down.
    pub damage: f64,
    /// Knockdowns so far in the bout.
    pub knockdowns: u32,
    /// The boxer began a punch on this frame (for the opponent and the statistics).
    pub attack_onset: Option<usize>,
    /// The boxer began a new action since the last recorded frame.
    pub began: bool,
    bearing: f64,
}

fn draw_clip(lib: &Library, action: Action, stance: Stance, rng: &mut Pcg64Mcg) -> usize {
    let list = lib.clips_of(action, stance);
    list[rng.random_range(0..list.len())]
}

/// Clips a boxer may step with.
const STEPS: [Action; 4] = [
    Action::StepForward,
    Action::StepBack,
    Action::StepLeft,
    Action::StepRight,
];
const PUNCHES: [Action; 4] = [
    Action::Jab,
    Action::Cross,
    Action::LeadHook,
    Action::LeadUppercut,
];

impl Boxer {
    /// A boxer of `style` and `stance`, starting in guard at `root` facing `yaw` (radians).
    pub fn new(
        lib: &Library,
        style: Style,
        stance: Stance,
        root: DVec3,
        yaw: f64,
        rng: &mut Pcg64Mcg,
    ) -> Boxer {
        let clip = draw_clip(lib, Action::Guard, stance, rng);
        let start = rng.random_range(0..lib.clips[clip].len() / 2);
        let body = Body::new(lib, clip, start, root, yaw);
        let bearing = lib.opponent_bearing[lib.stance_index(stance)];
        let gap = (style.attack_gap_s * FPS) as usize;
        Boxer {
            style,
            stance,
            body,
            action: Action::Guard,
            mode: Mode::Idle,
            idle_until: rng.random_range(5..20),
            pending: None,
            punch: None,
            next_attack_at: rng.random_range(gap / 2..gap + 1),
            combo_next: false,
            planned: None,
            abandoned: Vec::new(),
            frame_now: 0,
            damage: 0.0,
            knockdowns: 0,
            attack_onset: None,
            began: true,
            bearing,
        }
    }

    /// Heading that points the boxer's punches at `opponent`.
    pub fn facing_yaw(&self, opponent: DVec3) -> f64 {
        let d = opponent - self.body.root;
        wrap_angle(d.x.atan2(d.z) - self.bearing)
    }

    /// Whether the boxer steers its heading this frame.
    /// Not while down, and not during a punch: a thrown punch follows its clip's own root motion, so that
    /// the aim computed at the launch holds.
    pub fn steers(&self) -> bool {
        !matches!(self.mode, Mode::Down | Mode::GetUp | Mode::Attack)
    }

    /// Preferred distance for a punch clip: its reach plus the fist, the target's radius (less a little
    /// depth) and how far the opponent's head sits in front of its root.
    pub fn punch_distance(lib: &Library, clip: usize) -> f64 {
        lib.clips[clip].reach + FIST_OFFSET_M + FIST_RADIUS_M + HEAD_RADIUS_M - 0.04 + 0.08
    }

    fn start(&mut self, lib: &Library, action: Action, clip: usize, frame: usize, mode: Mode) {
        let reactive = matches!(mode, Mode::Defend | Mode::Hit | Mode::Down);
        if mode != Mode::Attack {
            self.body.yaw_offset_goal = 0.0;
            self.planned = None;
        }
        self.body.play_with(
            clip,
            frame,
            if reactive {
                REACT_BLEND_FRAMES
            } else {
                BLEND_FRAMES
            },
            mode == Mode::Attack,
        );
        self.action = action;
        self.mode = mode;
        if let Some(p) = self.punch.take() {
            if !p.resolved {
                self.abandoned.push(p);
            }
        }
        self.body.cut_layer();
        self.began = true;
        debug_assert!(frame < lib.clips[clip].len());
    }

    /// Reacts to a landed punch: a hit reaction, or going down.
    pub fn take_hit(&mut self, lib: &Library, heavy: bool, from: DVec3, rng: &mut Pcg64Mcg) {
        self.damage += if heavy { 2.5 } else { 1.0 };
        let away = DVec3::new(self.body.root.x - from.x, 0.0, self.body.root.z - from.z)
            .normalize_or_zero();
        self.pending = None;
        if heavy
            && self.damage > self.style.chin
            && rng.random_bool(0.35)
            && !lib.clips_of(Action::Down, self.stance).is_empty()
        {
            let clip = draw_clip(lib, Action::Down, self.stance, rng);
            self.start(lib, Action::Down, clip, 0, Mode::Down);
            self.body.impulse = away * 0.6;
            self.knockdowns += 1;
            self.damage = 0.0;
            return;
        }
        let action = if heavy && !lib.clips_of(Action::HitHeavy, self.stance).is_empty() {
            Action::HitHeavy
        } else {
            Action::HitLight
        };
        let clip = draw_clip(lib, action, self.stance, rng);
        self.start(lib, action, clip, 0, Mode::Hit);
        self.body.impulse = away * if heavy { 1.0 } else { 0.6 };
    }

    /// Chooses what to do next, at the end of frame `f` (the choice shows from frame f + 1).
    pub fn decide(&mut self, lib: &Library, f: usize, opp: &View, rng: &mut Pcg64Mcg) {
        self.attack_onset = None;
        self.frame_now = f;
        // Schedule a defence against an attack that begins now.
        if opp.attack_onset.is_some()
            && self.pending.is_none()
            && rng.random_bool(self.style.defence)
        {
            let lat: f64 = self.style.reaction_mean_s + self.style.reaction_sd_s * gaussian(rng);
            let lat = lat.clamp(0.1, 0.45);
            self.pending = Some((f + (lat * FPS).round() as usize, opp.hand_lateral));
        }
        let remaining = self.body.remaining(lib);
        let near_end = remaining <= BLEND_FRAMES;
        match self.mode {
            Mode::Down => {
                if near_end {
                    let clip = draw_clip(lib, Action::GetUp, self.stance, rng);
                    self.start(lib, Action::GetUp, clip, 0, Mode::GetUp);
                }
                return;
            }
            Mode::GetUp | Mode::Hit => {
                if !near_end {
                    return;
                }
                self.pending = None;
            }
            Mode::Attack => {
                // A punch runs at least until its contact window is over.
                let window_open = self.punch.is_some_and(|p| !p.resolved);
                if !near_end || window_open {
                    return;
                }
                if self.combo_next {
                    self.combo_next = false;
                    if self.try_attack(lib, f, opp, rng, 3) {
                        return;
                    }
                }
            }
            Mode::Defend => {
                // A defence already under way can be renewed against the next punch of a combination.
                let renew = self.pending.is_some_and(|(at, _)| f >= at)
                    && self.body.overlay.is_some_and(|o| o.frame >= 6);
                if self.body.layer_active() && !near_end && !renew {
                    return;
                }
            }
            Mode::Idle | Mode::Step => {}
        }
        // A due defence interrupts guard and footwork.
        if let Some((at, lateral)) = self.pending {
            if f > at + 3 {
                // Too late to matter: the chance is gone.
                self.pending = None;
            } else if f >= at {
                self.pending = None;
                if matches!(
                    self.mode,
                    Mode::Idle | Mode::Step | Mode::Hit | Mode::GetUp | Mode::Attack | Mode::Defend
                ) && opp.mode == Mode::Attack
                {
                    self.defend(lib, lateral, opp, rng);
                    return;
                }
            }
        }
        if let Some((clip, deadline)) = self.planned {
            let err =
                wrap_angle(self.facing_yaw(opp.root) + self.body.yaw_offset_goal - self.body.yaw);
            if err.abs() < 8f64.to_radians() || f >= deadline {
                self.planned = None;
                self.launch(lib, clip, opp, rng);
            } else if near_end && matches!(self.mode, Mode::Idle | Mode::Step) {
                // Keep the guard moving while turning into the punch.
                let goal = self.body.yaw_offset_goal;
                let (g, start) = lib.best_entry(
                    Action::Guard,
                    self.stance,
                    &self.body.key(),
                    BLEND_FRAMES + 12,
                );
                self.start(lib, Action::Guard, g, start, Mode::Idle);
                self.planned = Some((clip, deadline));
                self.body.yaw_offset_goal = goal;
            }
            return;
        }
        let busy = match self.mode {
            Mode::Idle => f < self.idle_until && !near_end,
            Mode::Step | Mode::Defend => !near_end,
            _ => false,
        };
        if busy {
            return;
        }
        self.choose(lib, f, opp, rng);
    }

    fn defend(&mut self, lib: &Library, lateral: f64, opp: &View, rng: &mut Pcg64Mcg) {
        let s = &self.style;
        let r = rng.random_range(0.0..1.0);
        let kind = if r < s.block {
            Action::Block
        } else if r < s.block + s.slip {
            Action::Slip
        } else if r < s.block + s.slip + s.duck {
            Action::Duck
        } else {
            Action::StepBack
        };
        if kind == Action::StepBack {
            self.start_step(lib, (self.body.root - opp.root).normalize_or_zero(), rng);
            return;
        }
        let duration = rng.random_range(15..19usize);
        let (clip, start) =
            lib.best_entry(Action::Guard, self.stance, &self.body.key(), duration + 2);
        self.start(lib, kind, clip, start, Mode::Defend);
        // Slip away from the punching hand: a hand on the boxer's left (+) means leaning right (+1).
        let side = if lateral >= 0.0 { 1.0 } else { -1.0 };
        self.body.overlay = Some(Overlay::new(kind, side, duration));
    }

    /// Starts the step clip best matching `dir`, entered at the frame closest to the current pose within
    /// its first quarter.
    fn start_step(&mut self, lib: &Library, dir: DVec3, rng: &mut Pcg64Mcg) {
        let clip = self.best_step(lib, dir, rng);
        let action = lib.clips[clip].action;
        let len = lib.clips[clip].len();
        let entry = lib.best_frame(clip, &self.body.key(), (len / 4).min(len.saturating_sub(BLEND_FRAMES + 8)));
        self.start(lib, action, clip, entry, Mode::Step);
    }

    /// Step clip whose travel, turned into the world, best follows `dir` (random among near ties).
    fn best_step(&self, lib: &Library, dir: DVec3, rng: &mut Pcg64Mcg) -> usize {
        let heading = yaw_quat(self.body.yaw);
        let mut best = (f64::NEG_INFINITY, 0usize);
        for action in STEPS {
            for c in lib.clips_of(action, self.stance) {
                let travel: DVec3 = lib.clips[c].frames.iter().map(|f| f.d_pos).sum();
                let score = (heading * travel).dot(dir) + rng.random_range(0.0..0.04);
                if score > best.0 {
                    best = (score, c);
                }
            }
        }
        best.1
    }

    /// Chooses a punch that fits the distance and starts turning so that its apex points at the opponent;
    /// [`Boxer::decide`] throws it once the heading is within 8° or after `max_wait` frames.
    fn try_attack(
        &mut self,
        lib: &Library,
        f: usize,
        opp: &View,
        rng: &mut Pcg64Mcg,
        max_wait: usize,
    ) -> bool {
        let dist = (opp.root - self.body.root).length();
        // Heading error now: how far the body must still turn for a punch along the mean direction.
        let now = wrap_angle(self.facing_yaw(opp.root) - self.body.yaw);
        let mut options: Vec<(usize, f64)> = Vec::new();
        for (i, action) in PUNCHES.iter().enumerate() {
            for c in lib.clips_of(*action, self.stance) {
                let d = Boxer::punch_distance(lib, c);
                let turn = wrap_angle(now + self.bearing - lib.clips[c].apex_angle);
                if (-0.25..0.02).contains(&(dist - d)) && turn.abs() < 60f64.to_radians() {
                    // Prefer punches that fit the distance and need little turning.
                    let fit = (-((dist - d + 0.1) / 0.1).powi(2)
                        - (turn / 30f64.to_radians()).powi(2))
                    .exp();
                    options.push((c, self.style.punch_mix[i] * fit));
                }
            }
        }
        let total: f64 = options.iter().map(|o| o.1).sum();
        if total <= 0.0 {
            return false;
        }
        let mut r = rng.random_range(0.0..total);
        let mut clip = options[0].0;
        for (c, w) in options {
            if r < w {
                clip = c;
                break;
            }
            r -= w;
        }
        self.planned = Some((clip, f + max_wait));
        self.body.yaw_offset_goal = wrap_angle(self.bearing - lib.clips[clip].apex_angle);
        true
    }

    fn launch(&mut self, lib: &Library, clip: usize, opp: &View, rng: &mut Pcg64Mcg) {
        // Hold the heading reached: the aim below is computed for it, and the IK takes the rest.
        let goal = wrap_angle(self.body.yaw - self.facing_yaw(opp.root) - self.body.twist);
        self.body.yaw_offset = goal;
        let lc = &lib.clips[clip];
        let apex = lc.apex.expect("punch has an apex");
        let entry = lib.best_frame(
            clip,
            &self.body.key(),
            (lc.len() / 6).min(apex.saturating_sub(5)),
        );
        self.start(lib, lc.action, clip, entry, Mode::Attack);
        self.body.yaw_offset_goal = goal;
        let to_body = rng.random_bool(self.style.body_shots);
        let e = self.style.accuracy_m;
        let error = DVec3::new(gaussian(rng) * e, gaussian(rng) * e, gaussian(rng) * e);
        let hand = lc.hand.expect("punch has a hand");
        self.punch = Some(Punch {
            clip,
            hand,
            apex,
            to_body,
            error,
            resolved: false,
            closest_head_m: f64::INFINITY,
        });
        let nominal = self.body.root + yaw_quat(self.body.yaw) * lc.apex_wrist_from(entry);
        self.body.aim = Some(Aim {
            nominal_apex: nominal,
            target_wrist: nominal,
            entry,
        });
        self.aim_at(opp);
        self.attack_onset = Some(hand);
        self.combo_next = rng.random_bool(self.style.combo);
        // The pause to the next attack counts from this launch, however this punch ends.
        let gap = (self.style.attack_gap_s * exp_sample(rng)).max(0.3) + lc.duration_s();
        self.next_attack_at = self
            .next_attack_at
            .max(self.frame_now + (gap * FPS) as usize);
    }

    /// Points the punch at the opponent's head (or chest) as it is launched.
    fn aim_at(&mut self, opp: &View) {
        let (Some(_), Some(aim)) = (self.punch, self.body.aim) else {
            return;
        };
        let target = self.wrist_target(opp);
        self.body.aim = Some(Aim {
            target_wrist: target,
            ..aim
        });
    }

    /// Follows the target with a lag (30 % of the gap per frame) until 0.1 s before the apex: a defender who
    /// moves late makes the punch miss, one who moves early is partly followed.
    pub fn track(&mut self, opp: &View) {
        let (Some(p), Some(aim)) = (self.punch, self.body.aim) else {
            return;
        };
        if p.resolved || self.body.shown + 3 >= p.apex {
            return;
        }
        let target = self.wrist_target(opp);
        self.body.aim = Some(Aim {
            target_wrist: aim.target_wrist.lerp(target, 0.3),
            ..aim
        });
    }

    fn wrist_target(&self, opp: &View) -> DVec3 {
        let p = self.punch.expect("a punch in flight");
        let (centre, radius) = if p.to_body {
            (opp.chest, TORSO_RADIUS_M)
        } else {
            (opp.head, HEAD_RADIUS_M)
        };
        let shoulder = self.body.pose.positions[ringside_motion::skeleton::parent(
            ringside_motion::skeleton::parent(p.hand).unwrap(),
        )
        .unwrap()];
        let u = (centre - shoulder).normalize_or(DVec3::Z);
        let fist = centre - u * (radius + FIST_RADIUS_M - AIM_DEPTH_M) + p.error;
        fist - u * FIST_OFFSET_M
    }

    fn choose(&mut self, lib: &Library, f: usize, opp: &View, rng: &mut Pcg64Mcg) {
        let to_opp = DVec3::new(
            opp.root.x - self.body.root.x,
            0.0,
            opp.root.z - self.body.root.z,
        );
        let dist = to_opp.length();
        let u = to_opp.normalize_or(DVec3::Z);
        let range = self.preferred_range(lib);
        let centre_pull = {
            let r = self.body.root;
            let edge = r.x.abs().max(r.z.abs());
            if edge > 0.55 * RING_HALF_M {
                -DVec3::new(r.x, 0.0, r.z).normalize_or_zero()
                    * ((edge - 0.55 * RING_HALF_M) / (0.3 * RING_HALF_M)).min(1.5)
            } else {
                DVec3::ZERO
            }
        };
        let opp_down = matches!(opp.mode, Mode::Down | Mode::GetUp);
        let want = if opp_down { range + 0.8 } else { range };
        let radial = (dist - want) / 0.3;
        if !opp_down
            && radial.abs() < 1.0
            && f >= self.next_attack_at
            && centre_pull.length() < 0.8
            && self.try_attack(lib, f, opp, rng, 15)
        {
            return;
        }
        let mut dir = u * radial.clamp(-1.5, 1.5) + centre_pull;
        // After a step, settle in guard unless the range or the ring really asks for another.
        let settle = self.mode == Mode::Step && radial.abs() < 1.6 && centre_pull.length() < 0.5;
        if settle {
            dir = DVec3::ZERO;
        }
        let circle = !settle && rng.random_bool(self.style.footwork);
        if circle {
            let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
            dir += DVec3::Y.cross(u) * side;
        }
        if dir.length() > 0.6 {
            self.start_step(lib, dir.normalize(), rng);
        } else {
            let hold = rng.random_range(18..45usize);
            if self.mode != Mode::Idle || self.body.remaining(lib) <= BLEND_FRAMES {
                let (clip, start) = lib.best_entry(
                    Action::Guard,
                    self.stance,
                    &self.body.key(),
                    BLEND_FRAMES + 12,
                );
                self.start(lib, Action::Guard, clip, start, Mode::Idle);
            }
            self.idle_until = f + hold;
        }
    }

    /// The distance this boxer keeps: the median punch distance of its library plus its range bias.
    pub fn preferred_range(&self, lib: &Library) -> f64 {
        let mut d: Vec<f64> = PUNCHES
            .iter()
            .flat_map(|a| lib.clips_of(*a, self.stance))
            .map(|c| Boxer::punch_distance(lib, c))
            .collect();
        d.sort_by(f64::total_cmp);
        d.get(d.len() / 2).copied().unwrap_or(1.0) - 0.1 + self.style.range_bias_m
    }

    /// The view of this boxer that its opponent gets.
    pub fn view_for(&self, other_root: DVec3, other_yaw: f64) -> View {
        let p = &self.body.pose.positions;
        let hand_lateral = match self.attack_onset {
            Some(h) => {
                let local = yaw_quat(other_yaw).inverse() * (p[h] - other_root);
                local.x
            }
            None => 0.0,
        };
        View {
            root: self.body.root,
            mode: self.mode,
            attack_onset: self.attack_onset,
            head: head_centre(p),
            chest: p[2],
            hand_lateral,
        }
    }
}

/// A standard normal draw (Box–Muller) from the bout's RNG.
pub fn gaussian(rng: &mut Pcg64Mcg) -> f64 {
    let u1: f64 = rng.random_range(f64::EPSILON..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// An exponential draw with mean 1.
pub fn exp_sample(rng: &mut Pcg64Mcg) -> f64 {
    -rng.random_range(f64::EPSILON..1.0).ln()
}
