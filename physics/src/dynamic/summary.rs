//! A simulated bout summed up from its annotation arrays (`dynamic`, `impacts`, `hits`): the assist it
//! needed, how well the bodies tracked their targets, the falls, and the impacts beside the measured
//! punches of Olympic boxers. Read from the arrays, so `ringside bout` and `ringside study` give the same
//! figures for a bout as made and as read back from its file.

use ndarray::ArrayD;
use ringside_motion::formats::bout::Bout;
use serde::Serialize;

use super::impacts::OLYMPIC_PUNCHES;
use crate::annotations::{DYNAMIC_COLUMNS, EVENT_COLUMNS, IMPACT_COLUMNS};
use crate::body::HEAD_CAPSULE;

/// A fall counts as following a hit when the fighter took one within this long before it, s.
pub const FALL_AFTER_HIT_S: f64 = 1.0;

/// One impact measure's distribution beside the Olympic boxers' value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeasureStats {
    /// The measure (as [`OLYMPIC_PUNCHES`] names it).
    pub measure: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Hits measured.
    pub n: usize,
    /// Mean over the hits.
    pub mean: f64,
    /// Standard deviation over the hits (population).
    pub sd: f64,
    /// Median over the hits.
    pub median: f64,
    /// Largest over the hits.
    pub max: f64,
    /// The Olympic boxers' mean (Walilko, Viano and Bir 2005).
    pub olympic_mean: f64,
    /// The Olympic boxers' standard deviation.
    pub olympic_sd: f64,
}

/// What a simulated bout needed and did.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DynamicSummary {
    /// Frames with a `dynamic` row.
    pub frames: usize,
    /// Mean residual root force over body weight, per fighter.
    pub assist_fraction_bw: [f64; 2],
    /// Mean residual root force, N, per fighter.
    pub assist_force_n: [f64; 2],
    /// Mean residual root torque, N·m, per fighter.
    pub assist_torque_nm: [f64; 2],
    /// Residual work over the bout, J, per fighter.
    pub assist_work_j: [f64; 2],
    /// Mean joint tracking error over the bout, mm, per fighter.
    pub tracking_error_mm: [f64; 2],
    /// The worst frame's mean joint tracking error, mm, per fighter.
    pub worst_frame_error_mm: [f64; 2],
    /// Falls (a frame that is down after one that is not), per fighter.
    pub falls: [usize; 2],
    /// Frames spent down, per fighter.
    pub fallen_frames: [usize; 2],
    /// Falls of a fighter who took a hit within [`FALL_AFTER_HIT_S`] before.
    pub falls_after_hit: usize,
    /// Hits measured (`impacts` rows), to any target.
    pub hits_measured: usize,
    /// The five impact measures over the hits to the head, in [`OLYMPIC_PUNCHES`] order.
    pub impacts: Vec<MeasureStats>,
}

fn column(a: &ArrayD<f32>, cols: usize, c: usize) -> Vec<f64> {
    if a.ndim() != 2 || a.shape()[1] != cols {
        return Vec::new();
    }
    (0..a.shape()[0]).map(|r| a[[r, c]] as f64).collect()
}

fn stats(measure: &'static str, unit: &'static str, mean_o: f64, sd_o: f64, mut v: Vec<f64>) -> MeasureStats {
    v.retain(|x| x.is_finite());
    let n = v.len();
    let mean = if n > 0 { v.iter().sum::<f64>() / n as f64 } else { 0.0 };
    let sd = if n > 0 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt() } else { 0.0 };
    v.sort_by(|a, b| a.total_cmp(b));
    let median = if n == 0 { 0.0 } else if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) };
    MeasureStats { measure, unit, n, mean, sd, median, max: v.last().copied().unwrap_or(0.0), olympic_mean: mean_o, olympic_sd: sd_o }
}

/// Columns of the `impacts` array holding the measures of [`OLYMPIC_PUNCHES`], in its order.
const MEASURE_COLUMNS: [usize; 5] = [4, 6, 7, 8, 9];

/// The impact measures of the `impacts` rows of hits to the head (the Olympic boxers' figures are of
/// punches to the face).
pub fn impact_stats(impacts: &ArrayD<f32>) -> Vec<MeasureStats> {
    let head: Vec<bool> = column(impacts, IMPACT_COLUMNS, 3).iter().map(|&c| c as usize == HEAD_CAPSULE).collect();
    OLYMPIC_PUNCHES
        .iter()
        .zip(MEASURE_COLUMNS)
        .map(|((name, mean, sd, unit), c)| {
            let v = column(impacts, IMPACT_COLUMNS, c).into_iter().zip(&head).filter(|(_, h)| **h).map(|(v, _)| v).collect();
            stats(name, unit, *mean, *sd, v)
        })
        .collect()
}

/// Sums up a bout from its `dynamic` rows (one per annotated frame, the first being frame
/// `first_frame`), its `impacts` and its `hits` (frame in column 0, attacker in column 1), at `fps`.
pub fn summarize(dynamic: &ArrayD<f32>, impacts: &ArrayD<f32>, hits: Option<&ArrayD<f32>>, first_frame: usize, fps: f64) -> DynamicSummary {
    let hits_measured = if impacts.ndim() == 2 { impacts.shape()[0] } else { 0 };
    let mut s = DynamicSummary { impacts: impact_stats(impacts), hits_measured, ..Default::default() };
    if dynamic.ndim() != 2 || dynamic.shape()[1] != DYNAMIC_COLUMNS {
        return s;
    }
    let n = dynamic.shape()[0];
    s.frames = n;
    let window = (FALL_AFTER_HIT_S * fps).round() as i64;
    let taken: Vec<(i64, usize)> = hits
        .map(|h| column(h, EVENT_COLUMNS, 0).into_iter().zip(column(h, EVENT_COLUMNS, 1)).map(|(f, a)| (f as i64, 1 - a as usize)).collect())
        .unwrap_or_default();
    for f in 0..2 {
        let c = |k: usize| column(dynamic, DYNAMIC_COLUMNS, 7 * f + k);
        let mean = |v: &[f64]| if v.is_empty() { 0.0 } else { v.iter().sum::<f64>() / v.len() as f64 };
        s.assist_force_n[f] = mean(&c(0));
        s.assist_torque_nm[f] = mean(&c(1));
        s.assist_fraction_bw[f] = mean(&c(2));
        s.assist_work_j[f] = c(3).iter().sum();
        let err = c(4);
        s.tracking_error_mm[f] = 1e3 * mean(&err);
        s.worst_frame_error_mm[f] = 1e3 * err.iter().cloned().fold(0.0, f64::max);
        let down = c(6);
        let mut was = false;
        for (row, &d) in down.iter().enumerate() {
            let is = d > 0.5;
            s.fallen_frames[f] += is as usize;
            if is && !was {
                s.falls[f] += 1;
                let frame = (first_frame + row) as i64;
                if taken.iter().any(|&(t, d)| d == f && t <= frame && frame - t <= window) {
                    s.falls_after_hit += 1;
                }
            }
            was = is;
        }
    }
    s
}

/// The summary of a bout file made with physics `dynamic` (its `dynamic`, `impacts` and `hits` arrays, its
/// metadata's `annotations_first_frame`); `None` for a bout that was not simulated.
pub fn summarize_bout(bout: &Bout) -> Option<DynamicSummary> {
    let (dynamic, impacts) = (bout.arrays.get("dynamic")?, bout.arrays.get("impacts")?);
    Some(summarize(dynamic, impacts, bout.arrays.get("hits"), annotations_first_frame(bout), bout.fps))
}

/// The stored frame of a bout file's first annotation row (its metadata's `annotations_first_frame`: 1 for
/// the env's bouts, whose starting frame is not annotated; 0 when absent).
pub fn annotations_first_frame(bout: &Bout) -> usize {
    bout.metadata.get("annotations_first_frame").and_then(|v| v.as_u64()).unwrap_or(0) as usize
}
