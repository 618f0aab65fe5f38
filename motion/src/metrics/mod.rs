//! Motion-quality metrics of Ready-to-React, computed the way the reference evaluator does
//! (`reactive_mocon_evaluator.py`, `eval_utils.py`; spec §6).
//!
//! | Metric | Function | Unit | Reference convention |
//! |---|---|---|---|
//! | Jitter | [`jitter`] | 10 m/s³ | GVHMR: per frame n, mean over the 21 joints of `‖(p[n+3] − 3p[n+2] + 3p[n+1] − p[n])·fps³‖`, divided by 10; N−3 values per sequence (GT 21.332) |
//! | Foot sliding (FS) | [`foot_slide`] | cm per frame | Toes (16, 20) only. A contact is a (frame, toe) with y < min(y over the sequence and both toes) + 0.05 m; its slide is ‖p_t − p_{t−1}‖·100, 0 at t = 0. The mean is over all contacts pooled (GT 0.97) |
//! | Root orient (RO) | [`root_orient_flags`], [`root_orient`] | fraction of frames (×100 for %) | Heading only: R_rel = R_root1ᵀ·R_root2, f = normalised xz of its z-column; flagged when arccos(f·(0,−1)) > π/4. No clamping, so a NaN counts as not flagged (GT 24.7 %) |
//! | APD | [`apd`] | units of the features (per-frame FID feature: 6D, dimensionless) | K samples (10 in the reference): per frame, the sum of L2 distances over the K(K−1) ordered pairs divided by K(K−1), then the mean over frames; callers average over sequences |
//! | Fast punches | [`fast_punches`], [`per_minute`] | punches (per minute) | Beyond the paper: local maxima above [`FAST_PUNCH_SPEED_MPS`] of a hand's closing speed on the opponent's Head joint, both hands |
//! | FID | [`frechet_distance`] on [`perframe_feature`], [`pertrans_feature`], [`perclip_feature`] (two-agent: [`twoagent_perframe_feature`] …) | squared feature units | ‖μ₁−μ₂‖² + Tr(Σ₁+Σ₂−2(Σ₁Σ₂)^{1/2}), `np.cov` (unbiased); hand-crafted features, no learned extractor |
//!
//! Conventions shared by every function:
//! - Input sequences are at the frame rate given by `fps` wherever a unit depends on it. The reference
//!   hard-codes 30 fps (its data rate); pass 30.0 to reproduce its numbers. Foot sliding is "per frame"
//!   and takes no fps: it is only comparable between sequences at the same frame rate (30 fps in the paper).
//! - Functions return per-frame (or per-contact) values so callers can pool them over a test set, as the
//!   reference does (it list-extends everything, then takes `np.mean`); [`mean`] and [`fraction`] reduce them.
//!   In two-agent mode the reference pools both agents for jitter and FS.
//! - The reference evaluates the full output sequences, including the 4 GT seed frames.
//! - Functions of two sequences (RO, two-agent features) return [`MotionError::Invalid`](crate::MotionError)
//!   when the sequences differ in length.

mod fid;
mod punching;
mod quality;

pub use fid::{
    frechet_distance, frechet_distance_rows, frechet_distance_stats, frechet_distances, perclip_feature, perframe_feature, pertrans_feature,
    twoagent_perclip_feature, twoagent_perframe_feature, twoagent_pertrans_feature, FeatureStats, PERCLIP_DIM,
    PERCLIP_HALF_WINDOW, PERCLIP_OFFSETS, PERFRAME_DIM, PERTRANS_DIM,
};
pub use punching::{closing_speeds, fast_punches, per_minute, FAST_PUNCH_SPEED_MPS};
pub use quality::{
    apd, foot_slide, jitter, root_orient, root_orient_flag, root_orient_flags, FOOT_CONTACT_MARGIN_M, JITTER_DIVISOR,
    ROOT_ORIENT_MAX_ANGLE,
};

/// Arithmetic mean, NaN for an empty slice (like `np.mean` of an empty list).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// Fraction of `true` values, NaN for an empty slice (the mean of the flags as 0/1).
pub fn fraction(flags: &[bool]) -> f64 {
    if flags.is_empty() {
        return f64::NAN;
    }
    flags.iter().filter(|&&f| f).count() as f64 / flags.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_fraction_of_empty_are_nan() {
        assert!(mean(&[]).is_nan());
        assert!(fraction(&[]).is_nan());
        assert_eq!(mean(&[1.0, 2.0, 6.0]), 3.0);
        assert_eq!(fraction(&[true, false, false, true]), 0.5);
    }
}
