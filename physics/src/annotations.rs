//! Per-frame physics annotations of a bout, as the named arrays the bout `.npz` stores.
//!
//! | key | shape, float32 unless said | columns |
//! |---|---|---|
//! | `contacts` | (N, 10) | frame, capsule of fighter 0, capsule of fighter 1, depth m (> 0 penetrating), normal xyz (0 → 1), point xyz |
//! | `penetration_before`, `penetration_after` | (T, 3) | count of penetrating pairs, max depth m, total depth m |
//! | `hits` | (H, 12) | frame, attacker, hand (0 left, 1 right), target region (0 head, 1 neck, 2 torso), target capsule, closing speed m/s, effective mass kg, impulse N·s, depth m, point xyz |
//! | `blocks` | (B, 12) | as `hits`, with the blocking capsule's region (3 arm) |
//! | `floor_penetration` | (T, 2) | per fighter, depth of the lowest foot point below y = 0, m |
//! | `ring_violation` | int32 (T, 2) | per fighter, 1 when the written (corrected) pose reaches outside the ring |
//! | `correction_displacement` | (T, 2) | mean and max joint displacement the correction introduced, m (mode `dynamic`: the tracking error, simulated against target) |
//! | `dynamic` | (T, 14), mode `dynamic` only | per fighter (7 columns each, fighter 0 first): residual force N, residual torque N·m, residual force / body weight, residual work J, mean joint tracking error m, worst joint's error m, fallen (1/0) |
//! | `impacts` | (I, 10), mode `dynamic` only | hit frame, attacker, hand, target capsule, peak force N, impulse N·s, glove speed m/s, effective mass kg, head acceleration g, head rotational acceleration rad/s² ([`crate::dynamic::impacts`]) |

use std::collections::BTreeMap;

use ndarray::{ArrayD, IxDyn};

use crate::body::Region;
use crate::contacts::PenetrationSummary;
use crate::dynamic::HitImpact;
use crate::pipeline::FrameReport;

/// Columns of a row of the `contacts` array (see the table above).
pub const CONTACT_COLUMNS: usize = 10;
/// Columns of a row of the `hits` and `blocks` arrays (see the table above).
pub const EVENT_COLUMNS: usize = 12;

/// Region code stored in the `hits` and `blocks` arrays.
pub fn region_code(r: Region) -> f32 {
    match r {
        Region::Head => 0.0,
        Region::Neck => 1.0,
        Region::Torso => 2.0,
        Region::Arm => 3.0,
        Region::Leg => 4.0,
    }
}

/// Collects frame reports into rows.
#[derive(Clone, Debug, Default)]
pub struct Annotations {
    frames: usize,
    contacts: Vec<f32>,
    before: Vec<f32>,
    after: Vec<f32>,
    hits: Vec<f32>,
    blocks: Vec<f32>,
    floor: Vec<f32>,
    ring: Vec<i32>,
    displacement: Vec<f32>,
    dynamic: Vec<f32>,
    impacts: Vec<f32>,
}

/// Columns of a row of the `dynamic` array (see the table above).
pub const DYNAMIC_COLUMNS: usize = 14;
/// Columns of a row of the `impacts` array (see the table above).
pub const IMPACT_COLUMNS: usize = 10;

fn summary_row(out: &mut Vec<f32>, s: &PenetrationSummary) {
    out.extend([s.count as f32, s.max_depth_m as f32, s.total_depth_m as f32]);
}

impl Annotations {
    /// Appends one frame; `frame` is the frame's index in the bout.
    pub fn push(&mut self, frame: usize, r: &FrameReport) {
        self.frames += 1;
        let f = frame as f32;
        for c in &r.contacts {
            self.contacts.extend([f, c.capsule_a as f32, c.capsule_b as f32, c.depth_m as f32]);
            self.contacts.extend([c.normal.x, c.normal.y, c.normal.z, c.point.x, c.point.y, c.point.z].map(|v| v as f32));
        }
        summary_row(&mut self.before, &r.penetration_before);
        summary_row(&mut self.after, &r.penetration_after);
        for h in &r.hits {
            self.hits.extend([f, h.attacker as f32, h.hand.index() as f32, region_code(h.target.region), h.target.capsule as f32]);
            self.hits.extend([h.closing_speed_mps, h.effective_mass_kg, h.impulse_ns, h.depth_m].map(|v| v as f32));
            self.hits.extend([h.point.x, h.point.y, h.point.z].map(|v| v as f32));
        }
        for b in &r.blocks {
            self.blocks.extend([f, b.attacker as f32, b.hand.index() as f32, region_code(b.blocker.region), b.blocker.capsule as f32]);
            self.blocks.extend([b.closing_speed_mps, b.effective_mass_kg, b.impulse_ns, b.depth_m].map(|v| v as f32));
            self.blocks.extend([b.point.x, b.point.y, b.point.z].map(|v| v as f32));
        }
        self.floor.extend(r.floor.penetration_m.map(|v| v as f32));
        self.ring.extend(r.ring.violation.map(|v| v as i32));
        self.displacement.extend([r.mean_joint_displacement_m as f32, r.max_joint_displacement_m as f32]);
        if let Some(d) = &r.dynamic {
            for f in 0..2 {
                self.dynamic.extend([d.assist_force_n[f], d.assist_torque_nm[f], d.assist_fraction_bw[f], d.assist_work_j[f]].map(|v| v as f32));
                self.dynamic.extend([d.tracking_error_m[f] as f32, d.max_joint_error_m[f] as f32, d.fallen[f] as u8 as f32]);
            }
        }
        self.push_impacts(&r.impacts);
    }

    /// Appends the physics of hits (a frame's closed windows, or those still open at the bout's end).
    pub fn push_impacts(&mut self, impacts: &[HitImpact]) {
        for i in impacts {
            self.impacts.extend([i.frame as f32, i.attacker as f32, i.hand.index() as f32, i.target.capsule as f32]);
            self.impacts.extend(
                [i.peak_force_n, i.impulse_ns, i.glove_speed_mps, i.effective_mass_kg, i.head_accel_g, i.head_rot_accel_radps2].map(|v| v as f32),
            );
        }
    }

    /// Number of frames pushed so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// The float arrays and the integer arrays, keyed as the module doc lists them.
    pub fn into_arrays(self) -> (BTreeMap<String, ArrayD<f32>>, BTreeMap<String, ArrayD<i32>>) {
        let t = self.frames;
        let table = |v: Vec<f32>, cols: usize| {
            ArrayD::from_shape_vec(IxDyn(&[v.len() / cols, cols]), v).expect("rows are pushed whole")
        };
        let mut f = BTreeMap::new();
        f.insert("contacts".to_string(), table(self.contacts, CONTACT_COLUMNS));
        f.insert("penetration_before".to_string(), table(self.before, 3));
        f.insert("penetration_after".to_string(), table(self.after, 3));
        f.insert("hits".to_string(), table(self.hits, EVENT_COLUMNS));
        f.insert("blocks".to_string(), table(self.blocks, EVENT_COLUMNS));
        f.insert("floor_penetration".to_string(), table(self.floor, 2));
        f.insert("correction_displacement".to_string(), table(self.displacement, 2));
        if !self.dynamic.is_empty() {
            f.insert("dynamic".to_string(), table(self.dynamic, DYNAMIC_COLUMNS));
            f.insert("impacts".to_string(), table(self.impacts, IMPACT_COLUMNS));
        }
        let mut i = BTreeMap::new();
        i.insert(
            "ring_violation".to_string(),
            ArrayD::from_shape_vec(IxDyn(&[t, 2]), self.ring).expect("two flags per frame"),
        );
        (f, i)
    }
}
