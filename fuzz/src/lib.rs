//! The bodies of the fuzz targets, one function per target, shared by the libFuzzer binaries
//! (`fuzz_targets/`, built by `scripts/fuzz.sh`) and by the regression tests, which run every case the
//! fuzzers found (`fuzz/regressions/<target>/`) and the seed corpus through the same functions.
//!
//! Each function panics only on a bug: a reader may refuse any input with an error, but it may not panic,
//! abort, or accept a file that its own writer then cannot write and read back.

#![warn(missing_docs)]

use std::io::Cursor;
use std::path::Path;

use arbitrary::{Arbitrary, Unstructured};
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::duobox::{parse_duobox, DUOBOX_FPS};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::formats::{npy, pickle};
use ringside_motion::metrics::jitter;
use ringside_motion::resample::resample;

pub mod env_step;
pub use env_step::env_step;

/// BVH text: parsed; what parses must write and parse back to the same hierarchy and frames, and, where a
/// built-in map fits, retarget and resample to 30 fps with finite metrics.
pub fn bvh(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let Ok(bvh) = Bvh::parse(&text, Path::new("fuzz.bvh")) else { return };
    let again = Bvh::parse(&bvh.to_string(), Path::new("fuzz-written.bvh")).expect("a parsed BVH writes readable text");
    assert_eq!(again.joints.len(), bvh.joints.len());
    assert_eq!(again.frames.len(), bvh.frames.len());
    let Some(map) = JointMap::detect(&bvh) else { return };
    for up in [UpAxis::Y, UpAxis::Z] {
        let Ok(clip) = bvh_to_clip(&bvh, &map, Unit::guess(&bvh), up) else { continue };
        let clip = resample(&clip, 30.0, 0.0).expect("a retargeted clip resamples");
        assert!(jitter(&clip.positions(), clip.fps).iter().all(|j| j.is_finite()), "jitter of an accepted clip");
    }
}

/// A bout `.npz`: read from memory; what reads must write and read back with the same frames.
pub fn npz(data: &[u8]) {
    let path = Path::new("fuzz.npz");
    let Ok(bout) = Bout::read_from(Cursor::new(data), path) else { return };
    let bytes = bout.to_npz_bytes(path).expect("a bout that reads can be written");
    let back = Bout::read_from(Cursor::new(bytes), path).expect("a written bout reads back");
    assert_eq!((back.frames(), back.fighters.len()), (bout.frames(), bout.fighters.len()));
    assert_eq!(back.arrays.keys().collect::<Vec<_>>(), bout.arrays.keys().collect::<Vec<_>>());
}

/// One `.npy` array of any dtype, and the same bytes as a DuoBox file (a pickled dict of arrays).
pub fn npy(data: &[u8]) {
    let _ = npy::read_any(data);
    if let Ok(file) = parse_duobox(data, Path::new("fuzz.npy"), DUOBOX_FPS) {
        if let Ok(bout) = file.into_bout() {
            bout.validate(Path::new("fuzz.npy")).expect("a DuoBox bout is valid");
        }
    }
}

/// A raw pickle stream.
pub fn pickle(data: &[u8]) {
    let _ = pickle::loads(data);
}

/// Arbitrary structured input from raw bytes, for targets that want more than bytes.
pub(crate) fn structured<'a, T: Arbitrary<'a>>(data: &'a [u8]) -> Option<T> {
    T::arbitrary(&mut Unstructured::new(data)).ok()
}

#[cfg(test)]
mod regressions {
    //! Every file under `fuzz/regressions/<target>/` and `fuzz/corpus/<target>/` (the seeds) goes through
    //! its target: a case the fuzzers found once stays fixed.

    use std::path::PathBuf;

    fn cases(target: &str) -> Vec<PathBuf> {
        let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
        let mut files = Vec::new();
        for dir in ["regressions", "corpus"] {
            let Ok(entries) = std::fs::read_dir(root.join(dir).join(target)) else { continue };
            files.extend(entries.map(|e| e.unwrap().path()).filter(|p| p.is_file()));
        }
        files.sort();
        files
    }

    fn run(target: &str, body: fn(&[u8])) {
        let files = cases(target);
        assert!(!files.is_empty(), "no seed or regression case for target {target}");
        for file in files {
            let data = std::fs::read(&file).unwrap();
            let outcome = std::panic::catch_unwind(|| body(&data));
            assert!(outcome.is_ok(), "{target}: {} panics", file.display());
        }
    }

    #[test]
    fn bvh_cases() {
        run("bvh", super::bvh);
    }

    #[test]
    fn npz_cases() {
        run("npz", super::npz);
    }

    #[test]
    fn npy_cases() {
        run("npy", super::npy);
    }

    #[test]
    fn pickle_cases() {
        run("pickle", super::pickle);
    }

    #[test]
    fn env_step_cases() {
        run("env_step", super::env_step);
    }
}
