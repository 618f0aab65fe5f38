//! Files made to break the readers (lying sizes, zip bombs, absurd frame rates and values): each must be
//! refused with an error that names the file and the field, having allocated little. Peak memory is
//! measured by a counting allocator (bytes, deterministic), never by the clock.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use ndarray::{arr0, ArrayD};
use ndarray_npy::WriteNpyExt;
use ringside_motion::formats::bout::Bout;
use ringside_motion::formats::bvh::Bvh;
use ringside_motion::formats::duobox::read_duobox;
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::formats::bvh::{Unit, UpAxis};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        unsafe { System.dealloc(p, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// One case at a time: the counters are global.
static SERIAL: Mutex<()> = Mutex::new(());

/// The limit of the report: each hostile file is refused with less than this much memory.
const MEMORY_LIMIT_BYTES: usize = 200 << 20;

/// Runs `read` (which must fail) and returns its error, asserting the peak heap it used stays under the
/// limit and the message names `path` and every needle.
fn refused<T>(path: &Path, needles: &[&str], read: impl FnOnce() -> Result<T, ringside_motion::MotionError>) -> String {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let result = read();
    let peak = PEAK.load(Ordering::Relaxed) - before;
    let err = match result {
        Ok(_) => panic!("{} was accepted", path.display()),
        Err(e) => e.to_string(),
    };
    println!("{}: refused using {:.1} MB at peak: {err}", path.display(), peak as f64 / 1e6);
    assert!(peak < MEMORY_LIMIT_BYTES, "{}: {peak} bytes at peak", path.display());
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(err.contains(name.as_ref()), "the error does not name the file: {err}");
    for n in needles {
        assert!(err.contains(n), "`{n}` missing from: {err}");
    }
    err
}

/// A version 1.0 `.npy` header of `descr` and `shape` (Python's tuple syntax), padded as numpy pads it.
fn npy_header(descr: &str, shape: &str) -> Vec<u8> {
    let mut dict = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}").into_bytes();
    while (10 + dict.len() + 1) % 64 != 0 {
        dict.push(b' ');
    }
    dict.push(b'\n');
    let mut header = b"\x93NUMPY\x01\x00".to_vec();
    header.extend((dict.len() as u16).to_le_bytes());
    header.extend(dict);
    header
}

fn npy<T: WriteNpyExt>(array: &T) -> Vec<u8> {
    let mut out = Vec::new();
    array.write_npy(&mut out).unwrap();
    out
}

/// An `.npz` of `(key, bytes, compression)` members.
fn write_npz(path: &Path, members: &[(&str, Vec<u8>, CompressionMethod)]) {
    let mut zip = ZipWriter::new(std::fs::File::create(path).unwrap());
    for (key, bytes, method) in members {
        zip.start_file(format!("{key}.npy"), SimpleFileOptions::default().compression_method(*method)).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

fn small_bout_members(fps: f64) -> Vec<(&'static str, Vec<u8>, CompressionMethod)> {
    let rotations = ArrayD::from_shape_fn(vec![1, 3, 21, 3, 3], |d| f32::from(u8::from(d[3] == d[4])));
    vec![
        ("positions", npy(&ArrayD::<f32>::zeros(vec![1, 3, 21, 3])), CompressionMethod::Stored),
        ("rotations", npy(&rotations), CompressionMethod::Stored),
        ("fps", npy(&arr0(fps)), CompressionMethod::Stored),
    ]
}

#[test]
fn a_member_header_claiming_a_huge_shape_is_refused_before_allocating() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge_shape.npz");
    // The header of a (2, 10^12, 21, 3) float32 array over 64 bytes of data.
    let mut member = npy_header("<f4", "(2, 1000000000000, 21, 3)");
    member.extend([0u8; 64]);
    let mut members = small_bout_members(30.0);
    members[0].1 = member;
    write_npz(&path, &members);
    refused(&path, &["`positions`", "(2, 1000000000000, 21, 3)"], || Bout::read(&path));
}

#[test]
fn a_zip_bomb_member_is_refused_before_it_inflates() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bomb.npz");
    // 504 MB of zeros deflate to about 0.5 MB: positions of (2, 1_000_000, 21, 3) float32.
    let header = npy_header("<f4", "(2, 1000000, 21, 3)");
    let mut zip = ZipWriter::new(std::fs::File::create(&path).unwrap());
    let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated).large_file(true);
    zip.start_file("positions.npy", options).unwrap();
    zip.write_all(&header).unwrap();
    let zeros = vec![0u8; 1 << 20];
    for _ in 0..504_000_000 / zeros.len() {
        zip.write_all(&zeros).unwrap();
    }
    zip.finish().unwrap();
    drop(zeros);
    let size = std::fs::metadata(&path).unwrap().len();
    assert!(size < 1_000_000, "the bomb is {size} bytes");
    refused(&path, &["`positions`", "inflated", "compressed"], || Bout::read(&path));
}

#[test]
fn absurd_frame_rates_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (name, fps) in [("tiny_fps.npz", 1e-300), ("huge_fps.npz", 1e300), ("zero_fps.npz", 0.0)] {
        let path = dir.path().join(name);
        write_npz(&path, &small_bout_members(fps));
        refused(&path, &["`fps`", "1..=1000"], || Bout::read(&path));
    }
    let capture = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/mocap/Boxing_Toes.bvh")).unwrap();
    for (name, time) in [("slow.bvh", "1e300"), ("fast.bvh", "1e-300")] {
        let path = dir.path().join(name);
        let text = capture.replace("Frame Time:    0.010000", &format!("Frame Time: {time}"));
        assert_ne!(text, capture, "the capture's frame time line");
        std::fs::write(&path, text).unwrap();
        refused(&path, &["Frame Time", "1..=1000"], || Bvh::read(&path));
    }
}

#[test]
fn values_beyond_what_the_metrics_and_float32_hold_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    // float64 positions of 1e300: finite, but inf as float32 and meaningless as metres.
    let path = dir.path().join("huge_values.npz");
    let mut members = small_bout_members(30.0);
    members[0].1 = npy(&ArrayD::<f64>::from_elem(vec![1, 3, 21, 3], 1e300));
    write_npz(&path, &members);
    refused(&path, &["position of joint 0", "1e300"], || Bout::read(&path));

    let path = dir.path().join("huge_annotation.npz");
    let mut members = small_bout_members(30.0);
    members.push(("contacts", npy(&ArrayD::<f64>::from_elem(vec![1, 3], 1e300)), CompressionMethod::Stored));
    write_npz(&path, &members);
    refused(&path, &["`contacts`", "float32"], || Bout::read(&path));

    // A BVH offset of 1e308: every position below it is out of range.
    let capture = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/mocap/Boxing_Toes.bvh")).unwrap();
    let path = dir.path().join("huge_offset.bvh");
    // The Spine's offset (the root's own is not used by the retargeting).
    let spine_offset = capture.lines().filter(|l| l.trim_start().starts_with("OFFSET")).nth(1).unwrap();
    std::fs::write(&path, capture.replacen(spine_offset, "OFFSET 1e308 0 0", 1)).unwrap();
    let bvh = Bvh::read(&path).unwrap();
    let map = JointMap::detect(&bvh).unwrap();
    let err = refused(&path, &[], || {
        bvh_to_clip(&bvh, &map, Unit::Centimetre, UpAxis::Y)
            .map_err(|e| ringside_motion::MotionError::field(&path, "OFFSET", e.to_string()))
    });
    assert!(err.contains("beyond the accepted"), "{err}");
}

#[test]
fn a_pickle_of_shared_references_is_refused_in_a_duobox_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("laughs.npy");
    // An object-array .npy whose pickle nests one list 2^40 times by reference.
    let mut pickle = b"\x80\x04]\x94".to_vec();
    for k in 0..40u8 {
        pickle.extend([b'h', k, b'h', k, 0x86, 0x94]);
    }
    pickle.push(b'.');
    let mut file = npy_header("|O", "()");
    file.extend(pickle);
    std::fs::write(&path, file).unwrap();
    refused(&path, &["`pickle`", "16 times"], || read_duobox(&path, 120.0));
}
