//! The figures the sparring issue asks for, pooled over bouts: RO (spec §6.3), foot sliding (§6.4) and
//! jitter (§6.2) from the motion crate's metrics, ring and distance constraints, reaction structure and
//! landed hits.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;
use ringside_motion::metrics::{fast_punches, foot_slide, jitter, root_orient_flags, FAST_PUNCH_SPEED_MPS};
use ringside_motion::pose::joint_positions;
use ringside_motion::Clip;
use serde::Serialize;

use super::generator::SynthBout;
use super::labels::Action;
use super::{FPS, RING_HALF_M};

/// Window after an attack onset in which a defensive onset counts as a reaction: 0.5 s.
pub const REACTION_WINDOW_S: f64 = 0.5;
/// Random probe times per attack onset, for the baseline.
const PROBES_PER_ONSET: usize = 10;

/// Sums over one or more bouts; [`Stats::add`] pools them.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Stats {
    /// Bouts pooled.
    pub bouts: usize,
    /// Frames pooled.
    pub frames: usize,
    /// Seconds pooled.
    pub seconds: f64,
    /// Frames with the root orientation flagged (spec §6.3).
    pub ro_flagged: usize,
    /// Sum of the foot slides, cm.
    pub fs_sum_cm: f64,
    /// Foot contacts the slides were summed over.
    pub fs_contacts: usize,
    /// Sum of the jitter values (units of 10 m/s³).
    pub jitter_sum: f64,
    /// Jitter values summed.
    pub jitter_values: usize,
    /// Frames with both roots inside the ring; with every joint of both fighters inside.
    pub in_ring_roots: usize,
    /// Frames with every joint of both fighters inside the ring.
    pub in_ring_joints: usize,
    /// Closest the two roots came, metres.
    pub min_root_distance_m: f64,
    /// Attack onsets.
    pub attack_onsets: usize,
    /// Attack onsets followed by a defensive onset of the opponent within [`REACTION_WINDOW_S`].
    pub reacted: usize,
    /// Random probe times, the baseline for the reactions.
    pub probes: usize,
    /// Probe times followed by a defensive onset within [`REACTION_WINDOW_S`].
    pub probes_reacted: usize,
    /// Per fighter (red, blue): punches thrown, landed, blocked.
    pub thrown: [usize; 2],
    /// Per fighter: punches that landed.
    pub landed: [usize; 2],
    /// Per fighter: punches that were blocked.
    pub blocked: [usize; 2],
    /// Per fighter: hand approaches on the opponent's head faster than [`FAST_PUNCH_SPEED_MPS`].
    pub fast_punches: [usize; 2],
    /// Per fighter: knockdowns.
    pub knockdowns: [u32; 2],
}

/// The reduced figures.
#[derive(Clone, Debug, Serialize)]
pub struct Figures {
    /// Bouts pooled.
    pub bouts: usize,
    /// Seconds of motion.
    pub seconds: f64,
    /// Frames with the root orientation flagged, %.
    pub ro_percent: f64,
    /// Mean foot slide, cm per frame of contact.
    pub fs_cm_per_frame: f64,
    /// Mean jitter, units of 10 m/s³.
    pub jitter: f64,
    /// Frames with both roots inside the ring, %.
    pub in_ring_roots_percent: f64,
    /// Frames with every joint of both fighters inside the ring, %.
    pub in_ring_joints_percent: f64,
    /// Closest the two roots came, metres.
    pub min_root_distance_m: f64,
    /// Attack onsets followed by a defensive reaction, %.
    pub reaction_after_onset_percent: f64,
    /// Random probe times followed by a defensive onset, %: the chance baseline of the reactions.
    pub reaction_after_random_percent: f64,
    /// Attack onsets.
    pub attack_onsets: usize,
    /// Punches landed per fighter per minute.
    pub landed_per_fighter_minute: [f64; 2],
    /// Punches thrown per fighter per minute.
    pub thrown_per_fighter_minute: [f64; 2],
    /// Punches blocked per fighter per minute.
    pub blocked_per_fighter_minute: [f64; 2],
    /// Hand approaches faster than [`FAST_PUNCH_SPEED_MPS`] per fighter per minute.
    pub fast_punches_per_fighter_minute: [f64; 2],
    /// Knockdowns per fighter.
    pub knockdowns: [u32; 2],
}

/// Frames where a fighter begins an action (the `action_onsets` array of a bout).
pub fn defensive_onsets(b: &SynthBout, i: usize) -> Vec<usize> {
    (0..b.frames())
        .filter(|&t| {
            b.onsets[i][t] && Action::from_id(b.labels[i][t]).is_some_and(Action::is_defence)
        })
        .collect()
}

/// Frames where fighter `i` begins a punch.
pub fn attack_onsets(b: &SynthBout, i: usize) -> Vec<usize> {
    (0..b.frames())
        .filter(|&t| {
            b.onsets[i][t] && Action::from_id(b.labels[i][t]).is_some_and(Action::is_attack)
        })
        .collect()
}

fn inside(p: glam::DVec3) -> bool {
    p.x.abs() <= RING_HALF_M && p.z.abs() <= RING_HALF_M
}

impl Stats {
    /// Empty sums (the closest root distance starts at infinity).
    pub fn new() -> Stats {
        Stats {
            min_root_distance_m: f64::INFINITY,
            ..Default::default()
        }
    }

    /// Adds one bout.
    pub fn add(&mut self, b: &SynthBout) {
        let t = b.frames();
        self.bouts += 1;
        self.frames += t;
        self.seconds += t as f64 / FPS;
        if let Ok(flags) = root_orient_flags(&b.fighters[0], &b.fighters[1]) {
            self.ro_flagged += flags.iter().filter(|&&f| f).count();
        }
        let positions = [joint_positions(&b.fighters[0]), joint_positions(&b.fighters[1])];
        for (att, pos) in positions.iter().enumerate() {
            if let Ok(n) = fast_punches(pos, &positions[1 - att], FPS, FAST_PUNCH_SPEED_MPS) {
                self.fast_punches[att] += n;
            }
            let fs = foot_slide(&pos);
            self.fs_sum_cm += fs.iter().sum::<f64>();
            self.fs_contacts += fs.len();
            let jit = jitter(&pos, FPS);
            self.jitter_sum += jit.iter().sum::<f64>();
            self.jitter_values += jit.len();
        }
        for k in 0..t {
            let (a, c) = (&b.fighters[0][k], &b.fighters[1][k]);
            let ra = glam::DVec3::new(a.positions[0].x, 0.0, a.positions[0].z);
            let rc = glam::DVec3::new(c.positions[0].x, 0.0, c.positions[0].z);
            if inside(ra) && inside(rc) {
                self.in_ring_roots += 1;
            }
            if a.positions
                .iter()
                .chain(c.positions.iter())
                .all(|&p| inside(p))
            {
                self.in_ring_joints += 1;
            }
            self.min_root_distance_m = self.min_root_distance_m.min((ra - rc).length());
        }
        let window = (REACTION_WINDOW_S * FPS).round() as usize;
        let mut rng = Pcg64Mcg::seed_from_u64(b.seed ^ 0x57a7_5000);
        for att in 0..2 {
            let def = 1 - att;
            let defences = defensive_onsets(b, def);
            let reacts = |t0: usize| defences.iter().any(|&d| d > t0 && d <= t0 + window);
            let onsets = attack_onsets(b, att);
            self.attack_onsets += onsets.len();
            self.reacted += onsets.iter().filter(|&&t0| reacts(t0)).count();
            if t > window + 1 {
                for _ in 0..onsets.len() * PROBES_PER_ONSET {
                    let t0 = rng.random_range(0..t - window);
                    self.probes += 1;
                    if reacts(t0) {
                        self.probes_reacted += 1;
                    }
                }
            }
            self.thrown[att] += b.punches.iter().filter(|p| p.attacker == att).count();
            self.landed[att] += b.landed(att);
            self.blocked[att] += b
                .punches
                .iter()
                .filter(|p| p.attacker == att && p.outcome == Some(super::boxer::Outcome::Blocked))
                .count();
            self.knockdowns[att] += b.knockdowns[att];
        }
    }

    /// Reduces the sums to the figures.
    pub fn figures(&self) -> Figures {
        let pct = |a: usize, b: usize| {
            if b == 0 {
                f64::NAN
            } else {
                100.0 * a as f64 / b as f64
            }
        };
        let per_min = |n: usize| n as f64 / (self.seconds / 60.0);
        Figures {
            bouts: self.bouts,
            seconds: self.seconds,
            ro_percent: pct(self.ro_flagged, self.frames),
            fs_cm_per_frame: self.fs_sum_cm / self.fs_contacts as f64,
            jitter: self.jitter_sum / self.jitter_values as f64,
            in_ring_roots_percent: pct(self.in_ring_roots, self.frames),
            in_ring_joints_percent: pct(self.in_ring_joints, self.frames),
            min_root_distance_m: self.min_root_distance_m,
            reaction_after_onset_percent: pct(self.reacted, self.attack_onsets),
            reaction_after_random_percent: pct(self.probes_reacted, self.probes),
            attack_onsets: self.attack_onsets,
            landed_per_fighter_minute: [per_min(self.landed[0]), per_min(self.landed[1])],
            thrown_per_fighter_minute: [per_min(self.thrown[0]), per_min(self.thrown[1])],
            blocked_per_fighter_minute: [per_min(self.blocked[0]), per_min(self.blocked[1])],
            fast_punches_per_fighter_minute: [per_min(self.fast_punches[0]), per_min(self.fast_punches[1])],
            knockdowns: self.knockdowns,
        }
    }
}

/// Foot sliding (cm/frame) and jitter of the real capture at 30 fps, by the same code.
pub fn capture_reference(capture_30fps: &Clip) -> (f64, f64) {
    let pos = capture_30fps.positions();
    let fs = foot_slide(&pos);
    let jit = jitter(&pos, capture_30fps.fps);
    (
        fs.iter().sum::<f64>() / fs.len() as f64,
        jit.iter().sum::<f64>() / jit.len() as f64,
    )
}

/// The acceptance figures as a plain-text table; `generation_x` is generated seconds per wall second.
pub fn table(fig: &Figures, capture: (f64, f64), generation_x: Option<f64>) -> String {
    let ok = |b: bool| if b { "ok" } else { "FAIL" };
    let mut s = String::new();
    let mut row = |name: &str, value: String, target: &str, pass: bool| {
        s.push_str(&format!(
            "{name:<44} {value:>22}  {target:<26} {}\n",
            ok(pass)
        ));
    };
    row(
        "bouts x seconds",
        format!(
            "{} x {:.0} s",
            fig.bouts,
            fig.seconds / fig.bouts.max(1) as f64
        ),
        "",
        true,
    );
    row(
        "RO, % of frames",
        format!("{:.1}", fig.ro_percent),
        "<= 30",
        fig.ro_percent <= 30.0,
    );
    row(
        "FS, cm/frame (real capture)",
        format!("{:.3} ({:.3})", fig.fs_cm_per_frame, capture.0),
        "<= 2",
        fig.fs_cm_per_frame <= 2.0,
    );
    let ratio = fig.jitter / capture.1;
    row(
        "jitter, 10 m/s^3 (real capture; ratio)",
        format!("{:.2} ({:.2}; {:.2}x)", fig.jitter, capture.1, ratio),
        "within 1.5x",
        (1.0 / 1.5..=1.5).contains(&ratio),
    );
    row(
        "both roots inside the ring, % of frames",
        format!("{:.2}", fig.in_ring_roots_percent),
        ">= 99",
        fig.in_ring_roots_percent >= 99.0,
    );
    row(
        "every joint inside the ring, % of frames",
        format!("{:.2}", fig.in_ring_joints_percent),
        "(stricter, info)",
        true,
    );
    row(
        "closest roots, m",
        format!("{:.3}", fig.min_root_distance_m),
        ">= 0.5",
        fig.min_root_distance_m >= 0.5,
    );
    row(
        "defence within 0.5 s of an attack onset, %",
        format!(
            "{:.1} (n={})",
            fig.reaction_after_onset_percent, fig.attack_onsets
        ),
        ">= 40",
        fig.reaction_after_onset_percent >= 40.0,
    );
    row(
        "defence within 0.5 s of a random time, %",
        format!("{:.1}", fig.reaction_after_random_percent),
        "<= 10",
        fig.reaction_after_random_percent <= 10.0,
    );
    let lo = fig.landed_per_fighter_minute[0].min(fig.landed_per_fighter_minute[1]);
    let hi = fig.landed_per_fighter_minute[0].max(fig.landed_per_fighter_minute[1]);
    row(
        "landed hits per minute (red, blue)",
        format!(
            "{:.1}, {:.1}",
            fig.landed_per_fighter_minute[0], fig.landed_per_fighter_minute[1]
        ),
        "5..40 each",
        lo >= 5.0 && hi <= 40.0,
    );
    row(
        "thrown / blocked per minute (red, blue)",
        format!(
            "{:.0}/{:.0}, {:.0}/{:.0}",
            fig.thrown_per_fighter_minute[0],
            fig.blocked_per_fighter_minute[0],
            fig.thrown_per_fighter_minute[1],
            fig.blocked_per_fighter_minute[1]
        ),
        "(info)",
        true,
    );
    row(
        &format!("fast punches per minute (> {FAST_PUNCH_SPEED_MPS} m/s; red, blue)"),
        format!("{:.1}, {:.1}", fig.fast_punches_per_fighter_minute[0], fig.fast_punches_per_fighter_minute[1]),
        "(info)",
        true,
    );
    row(
        "knockdowns (red, blue)",
        format!("{}, {}", fig.knockdowns[0], fig.knockdowns[1]),
        "(info)",
        true,
    );
    if let Some(x) = generation_x {
        row(
            "generation speed, x real time (one core)",
            format!("{x:.0}"),
            ">= 100",
            x >= 100.0,
        );
    }
    s
}
