//! Agreement between two contact engines on the same capsules (Rapier against MuJoCo).
//!
//! Each engine's contacts are reduced to the deepest depth per capsule pair. A pair counts for an engine
//! when its depth exceeds `min_depth_m` (1 mm by default). Precision is the fraction of Rapier's pairs
//! that MuJoCo also finds penetrating (any depth > 0), recall the fraction of MuJoCo's pairs that Rapier
//! finds penetrating: a pair at 1.0004 mm in one engine and 0.9996 mm in the other is an agreement, not a
//! disagreement. Depth differences are taken over the pairs both engines find penetrating.

use serde::Serialize;

use crate::world::Contact;

/// Pairs shallower than this (metres) are not required to agree.
pub const DEFAULT_MIN_DEPTH_M: f64 = 1e-3;

/// The deepest penetration of one (fighter 0 capsule, fighter 1 capsule) pair.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PairDepth {
    /// Capsule index of fighter 0.
    pub capsule_a: usize,
    /// Capsule index of fighter 1.
    pub capsule_b: usize,
    /// Penetration depth, metres (> 0 penetrating).
    pub depth_m: f64,
}

/// Deepest penetrating depth per pair, sorted by pair.
pub fn deepest_per_pair(items: impl IntoIterator<Item = PairDepth>) -> Vec<PairDepth> {
    let mut v: Vec<PairDepth> = items.into_iter().filter(|p| p.depth_m > 0.0).collect();
    v.sort_by(|x, y| (x.capsule_a, x.capsule_b).cmp(&(y.capsule_a, y.capsule_b)).then(y.depth_m.total_cmp(&x.depth_m)));
    v.dedup_by(|later, first| (later.capsule_a, later.capsule_b) == (first.capsule_a, first.capsule_b));
    v
}

/// Rapier's contacts as pair depths.
pub fn pairs_of_contacts(contacts: &[Contact]) -> Vec<PairDepth> {
    deepest_per_pair(
        contacts.iter().map(|c| PairDepth { capsule_a: c.capsule_a, capsule_b: c.capsule_b, depth_m: c.depth_m }),
    )
}

/// Running agreement over many frames.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Agreement {
    /// Frames compared.
    pub frames: usize,
    /// Rapier pairs deeper than the threshold, and how many of them MuJoCo also finds penetrating.
    pub rapier_pairs: usize,
    /// Of `rapier_pairs`, how many MuJoCo also finds penetrating.
    pub rapier_confirmed: usize,
    /// MuJoCo pairs deeper than the threshold, and how many of them Rapier also finds penetrating.
    pub mujoco_pairs: usize,
    /// Of `mujoco_pairs`, how many Rapier also finds penetrating.
    pub mujoco_confirmed: usize,
    /// Depth differences over pairs both find penetrating, metres.
    pub matched: usize,
    /// Largest depth difference over the matched pairs, metres.
    pub max_depth_diff_m: f64,
    /// Sum of the depth differences over the matched pairs, metres (see [`Agreement::mean_depth_diff_m`]).
    pub sum_depth_diff_m: f64,
}

impl Agreement {
    /// Adds one frame's pairs (both sorted by pair, as [`deepest_per_pair`] returns them).
    pub fn add_frame(&mut self, rapier: &[PairDepth], mujoco: &[PairDepth], min_depth_m: f64) {
        self.frames += 1;
        let find = |set: &[PairDepth], p: &PairDepth| {
            set.binary_search_by(|q| (q.capsule_a, q.capsule_b).cmp(&(p.capsule_a, p.capsule_b))).ok().map(|i| set[i])
        };
        for p in rapier.iter().filter(|p| p.depth_m > min_depth_m) {
            self.rapier_pairs += 1;
            self.rapier_confirmed += find(mujoco, p).is_some() as usize;
        }
        for p in mujoco.iter().filter(|p| p.depth_m > min_depth_m) {
            self.mujoco_pairs += 1;
            self.mujoco_confirmed += find(rapier, p).is_some() as usize;
        }
        for p in rapier.iter().filter(|p| p.depth_m > min_depth_m) {
            if let Some(q) = find(mujoco, p) {
                let d = (p.depth_m - q.depth_m).abs();
                self.matched += 1;
                self.sum_depth_diff_m += d;
                self.max_depth_diff_m = self.max_depth_diff_m.max(d);
            }
        }
    }

    /// Share of Rapier's pairs that MuJoCo confirms (1 when Rapier found none).
    pub fn precision(&self) -> f64 {
        ratio(self.rapier_confirmed, self.rapier_pairs)
    }

    /// Share of MuJoCo's pairs that Rapier finds (1 when MuJoCo found none).
    pub fn recall(&self) -> f64 {
        ratio(self.mujoco_confirmed, self.mujoco_pairs)
    }

    /// Mean depth difference over the matched pairs, metres (0 when none matched).
    pub fn mean_depth_diff_m(&self) -> f64 {
        if self.matched == 0 {
            0.0
        } else {
            self.sum_depth_diff_m / self.matched as f64
        }
    }

    /// Adds the counts of `o` (another run or bout) to these.
    pub fn merge(&mut self, o: &Agreement) {
        self.frames += o.frames;
        self.rapier_pairs += o.rapier_pairs;
        self.rapier_confirmed += o.rapier_confirmed;
        self.mujoco_pairs += o.mujoco_pairs;
        self.mujoco_confirmed += o.mujoco_confirmed;
        self.matched += o.matched;
        self.sum_depth_diff_m += o.sum_depth_diff_m;
        self.max_depth_diff_m = self.max_depth_diff_m.max(o.max_depth_diff_m);
    }
}

/// 1 when there is nothing to agree on.
fn ratio(n: usize, d: usize) -> f64 {
    if d == 0 {
        1.0
    } else {
        n as f64 / d as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(a: usize, b: usize, d: f64) -> PairDepth {
        PairDepth { capsule_a: a, capsule_b: b, depth_m: d }
    }

    #[test]
    fn deepest_per_pair_keeps_one_penetrating_entry_per_pair() {
        let v = deepest_per_pair([p(3, 1, 0.002), p(1, 2, 0.01), p(3, 1, 0.005), p(0, 0, -0.001)]);
        assert_eq!(v, vec![p(1, 2, 0.01), p(3, 1, 0.005)]);
    }

    #[test]
    fn agreement_counts_precision_recall_and_depth_differences() {
        let mut a = Agreement::default();
        let rapier = deepest_per_pair([p(1, 2, 0.010), p(3, 4, 0.0012), p(5, 6, 0.004)]);
        let mujoco = deepest_per_pair([p(1, 2, 0.0104), p(3, 4, 0.0008), p(7, 8, 0.003)]);
        a.add_frame(&rapier, &mujoco, 1e-3);
        assert_eq!((a.rapier_pairs, a.rapier_confirmed), (3, 2)); // (5,6) is missing in MuJoCo
        assert_eq!((a.mujoco_pairs, a.mujoco_confirmed), (2, 1)); // (7,8) is missing in Rapier
        assert!((a.precision() - 2.0 / 3.0).abs() < 1e-12);
        assert!((a.recall() - 0.5).abs() < 1e-12);
        assert_eq!(a.matched, 2);
        assert!((a.max_depth_diff_m - 0.0004).abs() < 1e-12);
    }
}
