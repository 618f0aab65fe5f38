//! What the readers accept, so that a file can never make them allocate more than it could honestly hold,
//! and what the writers refuse to write, so that every file written can be read back.
//!
//! A reader checks each declared size (an array's shape, a zip member's inflated size, a BVH's `Frames:`)
//! against the bytes actually present before it allocates anything for it, and every number against the
//! ranges below. The ranges are wide enough for any real capture and far narrower than what breaks the
//! arithmetic downstream (resampling to 30 fps, metrics in cm, f32 storage).

/// Frame rates a motion file may declare, frames per second. Captures run at 24 to 480 fps; a rate below 1
/// would make resampling to the models' 30 fps allocate without bound.
pub const FPS_RANGE: std::ops::RangeInclusive<f64> = 1.0..=1000.0;

/// The largest coordinate a joint may have, metres: far beyond any ring, far below where squared
/// differences (jitter, speeds) overflow or f32 loses the centimetres.
pub const MAX_COORDINATE_M: f64 = 1.0e5;

/// The largest magnitude of a rotation-matrix element that is read. A rotation's elements lie in [-1, 1]; the
/// margin admits the f32 rounding and the slightly non-orthonormal matrices of real files.
pub const MAX_ROTATION_ELEMENT: f64 = 1.0e3;

/// Every zip member of an `.npz` may inflate to at most this many bytes plus [`MAX_INFLATION_RATIO`] times
/// its compressed size. Real motion compresses about 1.1 to 3 times, all-zero annotations of a long bout a
/// few MB; a member past the bound is refused before it is inflated.
pub const MEMBER_INFLATION_ALLOWANCE_BYTES: u64 = 64 << 20;

/// See [`MEMBER_INFLATION_ALLOWANCE_BYTES`].
pub const MAX_INFLATION_RATIO: u64 = 200;

/// All members of one `.npz` together inflate to at most this many bytes (a two-fighter bout of about 2.5
/// million frames, 23 hours at 30 fps).
pub const MAX_ARCHIVE_INFLATED_BYTES: u64 = 4 << 30;

/// The inflated size a member of `compressed` bytes may have.
pub fn member_inflation_cap(compressed: u64) -> u64 {
    MEMBER_INFLATION_ALLOWANCE_BYTES.saturating_add(compressed.saturating_mul(MAX_INFLATION_RATIO))
}

/// `Some(reason)` when `fps` is outside [`FPS_RANGE`] or not a number.
pub fn fps_problem(fps: f64) -> Option<String> {
    if FPS_RANGE.contains(&fps) {
        None
    } else {
        // Scientific notation for the absurd values, which plain notation prints with 300 digits.
        let shown = if (1e-3..1e6).contains(&fps.abs()) || fps == 0.0 { format!("{fps}") } else { format!("{fps:e}") };
        Some(format!("frame rate {shown} fps is outside the accepted {}..={} fps", FPS_RANGE.start(), FPS_RANGE.end()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fps_outside_the_range_or_nan_is_a_problem() {
        assert_eq!(fps_problem(30.0), None);
        assert_eq!(fps_problem(1000.0), None);
        for bad in [0.0, 1e-300, 0.5, 1000.5, 1e300, f64::NAN, f64::INFINITY, -30.0] {
            let reason = fps_problem(bad).expect("refused");
            assert!(reason.contains("1..=1000"), "{reason}");
        }
    }

    #[test]
    fn the_inflation_cap_grows_with_the_compressed_size_and_saturates() {
        assert_eq!(member_inflation_cap(0), MEMBER_INFLATION_ALLOWANCE_BYTES);
        assert_eq!(member_inflation_cap(1 << 20), MEMBER_INFLATION_ALLOWANCE_BYTES + 200 * (1 << 20));
        assert_eq!(member_inflation_cap(u64::MAX), u64::MAX);
        // The zip bomb of the report: 0.5 MB of deflated zeros inflating to 504 MB.
        assert!(504_000_000 > member_inflation_cap(500_000));
    }
}
