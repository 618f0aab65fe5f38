//! The contact-impact analysis of the paper's Table 13 (Ready-to-React, spec §6.8), with design.md's
//! definitions for what the paper leaves open.
//!
//! For each frame `t` and each role direction (agent = fighter 0 against opponent = fighter 1, and swapped):
//!
//! - **Contact**: a hand joint of the agent (`skeleton::HANDS`: LeftHand, RightHand) is within
//!   `contact_distance_m` (default 5 cm, inclusive) of the opponent's bone-prism mesh: the Euclidean distance
//!   from the joint to the union of the opponent's 20 prisms ([`crate::prisms`]), 0 inside a prism.
//! - **Root motion**: a fighter's root is its Hips joint projected to the ground (y = 0). Its displacement this
//!   frame is `g(t) − g(t−1)`; its forward motion is that displacement's component along the unit vector from
//!   its own root to the other fighter's root, both taken at frame `t − 1` (the direction at the start of the
//!   step). "Moves forward" means forward motion > `forward_threshold_m` (default 0); "moves backward" means
//!   forward motion < −`forward_threshold_m`. When the two roots coincide at `t − 1` neither holds.
//! - **#OF**: contact frames `t ≥ 1` where the opponent's root moves forward (toward the agent).
//!   **#OF-AB**: those of them where the agent's root also moves backward. **Ratio** = #OF-AB / #OF, `None`
//!   when #OF is 0. Frame 0 has no previous frame, so it can be a contact frame but never an OF frame.
//!
//! The report gives both directions and the two pooled (sums of the counts, ratio of the sums).

use glam::DVec3;
use ringside_motion::skeleton::{HANDS, HIPS};
use ringside_motion::Pose;
use serde::Serialize;

use crate::prisms::{BodyPrisms, GeometryError};

/// A hand within this distance of the other body's prisms is a contact (metres).
pub const CONTACT_DISTANCE_M: f64 = 0.05;
/// A root moves forward when its displacement toward the other root exceeds this (metres per frame).
pub const DEFAULT_FORWARD_THRESHOLD_M: f64 = 0.0;

/// Parameters of the analysis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ImpactConfig {
    /// A hand within this distance of the other body's prisms is a contact, metres.
    pub contact_distance_m: f64,
    /// A root moves forward or backward only beyond this much motion per frame, metres.
    pub forward_threshold_m: f64,
}

impl Default for ImpactConfig {
    fn default() -> Self {
        ImpactConfig { contact_distance_m: CONTACT_DISTANCE_M, forward_threshold_m: DEFAULT_FORWARD_THRESHOLD_M }
    }
}

impl ImpactConfig {
    /// Checks that both distances are finite and not negative.
    pub fn validate(&self) -> Result<(), GeometryError> {
        if !(self.contact_distance_m.is_finite() && self.contact_distance_m >= 0.0) {
            return Err(GeometryError::InvalidConfig {
                field: "contact_distance_m",
                value: self.contact_distance_m,
                reason: "must be finite and >= 0",
            });
        }
        if !(self.forward_threshold_m.is_finite() && self.forward_threshold_m >= 0.0) {
            return Err(GeometryError::InvalidConfig {
                field: "forward_threshold_m",
                value: self.forward_threshold_m,
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }
}

/// Counts of one role direction.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DirectionReport {
    /// Fighter index of the agent (whose hands make the contact) and of the opponent.
    pub agent: usize,
    /// Fighter index of the opponent.
    pub opponent: usize,
    /// Frames (including frame 0) where a hand of the agent touches the opponent.
    pub contact_frames: usize,
    /// #OF: contact frames where the opponent's root moves toward the agent.
    pub of: usize,
    /// #OF-AB: #OF frames where the agent's root also moves away from the opponent.
    pub of_ab: usize,
    /// #OF-AB / #OF; `None` when #OF is 0.
    pub ratio: Option<f64>,
    /// The frame indices counted in #OF and in #OF-AB.
    pub of_frames: Vec<usize>,
    /// The frame indices counted in #OF-AB.
    pub of_ab_frames: Vec<usize>,
}

/// Both directions pooled: sums of the counts and the ratio of the sums.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PooledReport {
    /// Contact frames, summed over both directions.
    pub contact_frames: usize,
    /// #OF, summed over both directions.
    pub of: usize,
    /// #OF-AB, summed over both directions.
    pub of_ab: usize,
    /// Pooled #OF-AB / #OF; `None` when #OF is 0.
    pub ratio: Option<f64>,
}

/// The contact-impact analysis of a two-fighter sequence.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImpactReport {
    /// Frames in the sequence.
    pub frames: usize,
    /// The parameters the analysis ran with.
    pub config: ImpactConfig,
    /// `[agent 0 vs opponent 1, agent 1 vs opponent 0]`.
    pub directions: [DirectionReport; 2],
    /// Both directions pooled.
    pub pooled: PooledReport,
}

/// The root of a pose projected to the ground (Hips with y = 0).
#[inline]
pub fn ground_root(pose: &Pose) -> DVec3 {
    let h = pose.positions[HIPS];
    DVec3::new(h.x, 0.0, h.z)
}

/// Distances (metres) of the agent's two hand joints (`skeleton::HANDS` order) to the opponent's prisms.
pub fn hand_distances(agent: &Pose, opponent: &BodyPrisms) -> [f64; 2] {
    HANDS.map(|j| opponent.distance_to_point(agent.positions[j]))
}

/// Forward motion of a fighter over one frame: its ground-root displacement `prev → cur` along the unit
/// direction from its root to the other fighter's root at the previous frame. `None` when the roots coincide.
pub fn forward_motion(prev: &Pose, cur: &Pose, other_prev: &Pose) -> Option<f64> {
    let from = ground_root(prev);
    let to_other = ground_root(other_prev) - from;
    let len = to_other.length();
    (len > 1e-9).then(|| (ground_root(cur) - from).dot(to_other / len))
}

/// Runs the analysis on two equally long pose sequences (fighter 0 and fighter 1, frame by frame).
pub fn contact_impact(fighter0: &[Pose], fighter1: &[Pose], config: &ImpactConfig) -> Result<ImpactReport, GeometryError> {
    config.validate()?;
    if fighter0.len() != fighter1.len() {
        return Err(GeometryError::LengthMismatch {
            what: "contact-impact analysis".to_string(),
            a: fighter0.len(),
            b: fighter1.len(),
        });
    }
    let seq = [fighter0, fighter1];
    let mut dirs = [0usize, 1].map(|agent| DirectionReport {
        agent,
        opponent: 1 - agent,
        contact_frames: 0,
        of: 0,
        of_ab: 0,
        ratio: None,
        of_frames: Vec::new(),
        of_ab_frames: Vec::new(),
    });
    for t in 0..fighter0.len() {
        let bodies = [
            BodyPrisms::from_positions(&fighter0[t].positions, &format!("fighter 0, frame {t}"))?,
            BodyPrisms::from_positions(&fighter1[t].positions, &format!("fighter 1, frame {t}"))?,
        ];
        // Forward motion of each fighter this frame (None at frame 0).
        let fwd: [Option<f64>; 2] = if t == 0 {
            [None, None]
        } else {
            [0, 1].map(|f| forward_motion(&seq[f][t - 1], &seq[f][t], &seq[1 - f][t - 1]))
        };
        for d in dirs.iter_mut() {
            let (a, o) = (d.agent, d.opponent);
            let touching = hand_distances(&seq[a][t], &bodies[o]).iter().any(|&x| x <= config.contact_distance_m);
            if !touching {
                continue;
            }
            d.contact_frames += 1;
            let opp_forward = fwd[o].is_some_and(|m| m > config.forward_threshold_m);
            if opp_forward {
                d.of += 1;
                d.of_frames.push(t);
                if fwd[a].is_some_and(|m| m < -config.forward_threshold_m) {
                    d.of_ab += 1;
                    d.of_ab_frames.push(t);
                }
            }
        }
    }
    for d in dirs.iter_mut() {
        d.ratio = ratio(d.of_ab, d.of);
    }
    let pooled = PooledReport {
        contact_frames: dirs[0].contact_frames + dirs[1].contact_frames,
        of: dirs[0].of + dirs[1].of,
        of_ab: dirs[0].of_ab + dirs[1].of_ab,
        ratio: ratio(dirs[0].of_ab + dirs[1].of_ab, dirs[0].of + dirs[1].of),
    };
    Ok(ImpactReport { frames: fighter0.len(), config: *config, directions: dirs, pooled })
}

fn ratio(num: usize, den: usize) -> Option<f64> {
    (den > 0).then(|| num as f64 / den as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ringside_motion::skeleton::{LEFT_HAND, RIGHT_HAND};

    const SPINE1: usize = 2;

    /// A standing figure with its root at ground position (x, z), facing +z (`facing = 1`) or −z (−1), arms
    /// hanging at its sides (hands 20 cm out, at hip height).
    fn standing(x: f64, z: f64, facing: f64) -> Pose {
        let rel: [(f64, f64, f64); 21] = [
            (0.0, 0.95, 0.0),
            (0.0, 1.05, 0.0),
            (0.0, 1.25, 0.0),
            (0.0, 1.47, 0.0),
            (0.0, 1.60, 0.0),
            (0.05, 1.42, 0.0),
            (0.18, 1.42, 0.0),
            (0.21, 1.15, 0.0),
            (0.22, 0.90, 0.0),
            (-0.05, 1.42, 0.0),
            (-0.18, 1.42, 0.0),
            (-0.21, 1.15, 0.0),
            (-0.22, 0.90, 0.0),
            (0.09, 0.90, 0.0),
            (0.09, 0.50, 0.0),
            (0.09, 0.08, 0.0),
            (0.09, 0.02, 0.12),
            (-0.09, 0.90, 0.0),
            (-0.09, 0.50, 0.0),
            (-0.09, 0.08, 0.0),
            (-0.09, 0.02, 0.12),
        ];
        let mut pose = Pose::default();
        for (j, &(rx, ry, rz)) in rel.iter().enumerate() {
            pose.positions[j] = DVec3::new(x + facing * rx, ry, z + facing * rz);
        }
        pose
    }

    /// A scripted exchange. Fighter 0 stands near z = 0 facing +z, fighter 1 near z = 0.8 facing −z.
    /// Root z per frame:      t = 0     1      2      3      4      5
    ///   fighter 0 (agent):       0.00  0.00  −0.01  −0.02  −0.01  −0.03   (still, back, back, fwd, back)
    ///   fighter 1 (opponent):    0.80  0.78   0.76   0.76   0.77   0.75   (fwd, fwd, still, back, fwd)
    /// Fighter 0's right hand is on fighter 1's chest at t = 0, 1, 2, 3, 5; fighter 1's left hand is on
    /// fighter 0's chest at t = 3, 4.
    fn exchange() -> (Vec<Pose>, Vec<Pose>) {
        let z0 = [0.0, 0.0, -0.01, -0.02, -0.01, -0.03];
        let z1 = [0.80, 0.78, 0.76, 0.76, 0.77, 0.75];
        let mut f0: Vec<Pose> = z0.iter().map(|&z| standing(0.0, z, 1.0)).collect();
        let mut f1: Vec<Pose> = z1.iter().map(|&z| standing(0.0, z, -1.0)).collect();
        for t in [0, 1, 2, 3, 5] {
            f0[t].positions[RIGHT_HAND] = f1[t].positions[SPINE1];
        }
        for t in [3, 4] {
            // About 3 cm in front of the chest prisms' front faces (2.5 cm in front of the spine): within 5 cm.
            f1[t].positions[LEFT_HAND] = f0[t].positions[SPINE1] + DVec3::new(0.0, 0.0, 0.055);
        }
        (f0, f1)
    }

    #[test]
    fn scripted_exchange_gives_the_constructed_counts() {
        let (f0, f1) = exchange();
        let r = contact_impact(&f0, &f1, &ImpactConfig::default()).unwrap();
        let d0 = &r.directions[0];
        assert_eq!((d0.agent, d0.opponent), (0, 1));
        assert_eq!(d0.contact_frames, 5);
        // Opponent forward at 1, 2, 5 (frame 3: still; frame 0: no previous frame).
        assert_eq!(d0.of_frames, vec![1, 2, 5]);
        // Agent backward at 2 and 5 (frame 1: still).
        assert_eq!(d0.of_ab_frames, vec![2, 5]);
        assert_eq!((d0.of, d0.of_ab), (3, 2));
        assert!((d0.ratio.unwrap() - 2.0 / 3.0).abs() < 1e-12);
        let d1 = &r.directions[1];
        assert_eq!(d1.contact_frames, 2);
        // Fighter 0 moves toward fighter 1 only at frame 4, while fighter 1 retreats.
        assert_eq!(d1.of_frames, vec![4]);
        assert_eq!(d1.of_ab_frames, vec![4]);
        assert_eq!(d1.ratio, Some(1.0));
        assert_eq!(r.pooled, PooledReport { contact_frames: 7, of: 4, of_ab: 3, ratio: Some(0.75) });
        fn serializable<T: Serialize>(_: &T) {}
        serializable(&r);
    }

    #[test]
    fn the_forward_threshold_applies_to_both_roots() {
        let (f0, f1) = exchange();
        let cfg = ImpactConfig { forward_threshold_m: 0.015, ..ImpactConfig::default() };
        let r = contact_impact(&f0, &f1, &cfg).unwrap();
        // 2 cm steps pass 1.5 cm, 1 cm steps do not.
        assert_eq!(r.directions[0].of_frames, vec![1, 2, 5]);
        assert_eq!(r.directions[0].of_ab_frames, vec![5]);
        assert_eq!(r.directions[1].of, 0);
        assert_eq!(r.directions[1].ratio, None);
    }

    #[test]
    fn no_contact_gives_zero_counts_even_while_advancing() {
        let (z0, z1) = ([0.0, -0.02, -0.04, -0.06], [0.8, 0.7, 0.6, 0.5]);
        let f0: Vec<Pose> = z0.iter().map(|&z| standing(0.0, z, 1.0)).collect();
        let f1: Vec<Pose> = z1.iter().map(|&z| standing(0.0, z, -1.0)).collect();
        let r = contact_impact(&f0, &f1, &ImpactConfig::default()).unwrap();
        for d in &r.directions {
            assert_eq!((d.contact_frames, d.of, d.of_ab, d.ratio), (0, 0, 0, None));
        }
        assert_eq!(r.pooled.ratio, None);
    }

    #[test]
    fn contact_distance_is_measured_to_the_prism_surface() {
        let body = BodyPrisms::from_pose(&standing(0.0, 0.8, -1.0)).unwrap();
        let mut agent = standing(0.0, 0.0, 1.0);
        // Straight in front of the opponent's Spine1 (its chest prisms' front is about 2.5–5 cm off the axis).
        let chest = DVec3::new(0.0, 1.25, 0.8);
        agent.positions[RIGHT_HAND] = chest;
        assert_eq!(hand_distances(&agent, &body)[1], 0.0);
        for gap in [0.01, 0.049, 0.051, 0.2] {
            // Walk out along −z until the distance to the body is `gap`, by bisection on the distance itself.
            let (mut lo, mut hi) = (0.0, 1.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if body.distance_to_point(chest - DVec3::Z * mid) < gap { lo = mid } else { hi = mid }
            }
            agent.positions[RIGHT_HAND] = chest - DVec3::Z * hi;
            let d = hand_distances(&agent, &body)[1];
            assert!((d - gap).abs() < 1e-9, "{d} vs {gap}");
            let f0 = vec![agent, agent];
            let f1 = vec![standing(0.0, 0.8, -1.0), standing(0.0, 0.8, -1.0)];
            let r = contact_impact(&f0, &f1, &ImpactConfig::default()).unwrap();
            assert_eq!(r.directions[0].contact_frames == 2, gap <= 0.05, "gap {gap}");
        }
    }

    #[test]
    fn bad_input_is_rejected() {
        let (f0, mut f1) = exchange();
        assert!(matches!(
            contact_impact(&f0, &f1[..3], &ImpactConfig::default()),
            Err(GeometryError::LengthMismatch { a: 6, b: 3, .. })
        ));
        let cfg = ImpactConfig { contact_distance_m: f64::NAN, ..ImpactConfig::default() };
        assert!(contact_impact(&f0, &f1, &cfg).is_err());
        f1[4].positions[RIGHT_HAND].x = f64::INFINITY;
        let e = contact_impact(&f0, &f1, &ImpactConfig::default()).unwrap_err();
        assert_eq!(e.to_string(), "fighter 1, frame 4: position of joint 12 (RightHand) is not finite");
    }
}
