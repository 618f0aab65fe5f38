//! The bout file: one `.npz` with both fighters' global poses and every annotation other crates add, which
//! numpy opens with a plain `np.load(path)` (no pickles).
//!
//! Keys: `positions` float32 (F, T, 21, 3) in metres, Y-up; `rotations` float32 (F, T, 21, 3, 3), global,
//! row-major (`[..., r, c]` is row r, column c of the matrix); `fps` float64 0-d; `joint_names` unicode (21,);
//! `parents` int32 (21,); `fighter_names` unicode (F,); `metadata` a 0-d unicode array holding JSON
//! (`json.loads(str(z['metadata']))`); and each annotation array under its own key, among them, when a bout was
//! recorded with them, its controllers' proposals (`target_positions`, `target_rotations`, shaped as
//! `positions` and `rotations`: [`Bout::set_targets`]).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, Cursor, Read, Seek, Write};
use std::path::Path;

use glam::{DMat3, DVec3};
use ndarray::{arr0, Array, Array1, ArrayD};
use ndarray_npy::WriteNpyExt;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipArchive, ZipWriter};

use crate::error::{MotionError, Result};
use crate::formats::digest::sha256_words;
use crate::formats::atomic_write::write_file_atomically;
use crate::formats::limits::{self, fps_problem};
use crate::formats::npy::{self, NpyArray};
use crate::pose::{Clip, Pose};
use crate::skeleton::{J, JOINT_NAMES, PARENTS};

/// Key of the controllers' proposed positions (F, T, 21, 3), when a bout carries them ([`Bout::set_targets`]).
pub const TARGET_POSITIONS: &str = "target_positions";
/// Key of the controllers' proposed rotations (F, T, 21, 3, 3), row-major.
pub const TARGET_ROTATIONS: &str = "target_rotations";

/// Keys of the bout itself; annotation arrays may not use them.
pub const RESERVED_KEYS: [&str; 7] =
    ["positions", "rotations", "fps", "joint_names", "parents", "fighter_names", "metadata"];

/// Fighter names of a file that has none: the env's agent names.
pub const DEFAULT_FIGHTER_NAMES: [&str; 2] = ["red", "blue"];

/// One or two fighters over the same frames, with their per-frame annotations.
#[derive(Clone, Debug, PartialEq)]
pub struct Bout {
    /// Frames per second of every clip.
    pub fps: f64,
    /// One or two clips of the same length, at `fps`.
    pub fighters: Vec<Clip>,
    /// One name per fighter, e.g. `["red", "blue"]`.
    pub fighter_names: Vec<String>,
    /// Float annotations (contacts, hits, penetration...), stored as float32 under their key.
    pub arrays: BTreeMap<String, ArrayD<f32>>,
    /// Integer annotations (action labels...), stored as int32 under their key.
    pub int_arrays: BTreeMap<String, ArrayD<i32>>,
    /// Seed, model, modes, versions.
    pub metadata: serde_json::Value,
}

impl Bout {
    /// A bout of one fighter, named `red`, with no annotations.
    pub fn single(clip: Clip) -> Bout {
        Bout {
            fps: clip.fps,
            fighters: vec![clip],
            fighter_names: vec![DEFAULT_FIGHTER_NAMES[0].to_string()],
            arrays: BTreeMap::new(),
            int_arrays: BTreeMap::new(),
            metadata: serde_json::json!({}),
        }
    }

    /// Number of frames (of every fighter).
    pub fn frames(&self) -> usize {
        self.fighters.first().map_or(0, Clip::len)
    }

    /// Checks what `write` needs: 1 or 2 fighters of the same length at the bout's positive frame rate, one
    /// name each, finite values, annotation keys that are neither reserved nor used twice. `path` names the
    /// bout in the errors.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |field: &str, reason: String| Err(MotionError::field(path, field, reason));
        if !(1..=2).contains(&self.fighters.len()) {
            return bad("positions", format!("a bout has 1 or 2 fighters, got {}", self.fighters.len()));
        }
        if self.fighter_names.len() != self.fighters.len() {
            return bad(
                "fighter_names",
                format!("{} names for {} fighters", self.fighter_names.len(), self.fighters.len()),
            );
        }
        if let Some(reason) = fps_problem(self.fps) {
            return bad("fps", reason);
        }
        for (clip, name) in self.fighters.iter().zip(&self.fighter_names) {
            if clip.fps != self.fps {
                return bad("fps", format!("fighter `{name}` is at {} fps, the bout at {}", clip.fps, self.fps));
            }
            if clip.len() != self.frames() {
                return bad(
                    "positions",
                    format!("fighter `{name}` has {} frames, the first fighter {}", clip.len(), self.frames()),
                );
            }
            clip.check_values(&format!("{}: fighter `{name}`", path.display()))?;
        }
        for key in self.arrays.keys().chain(self.int_arrays.keys()) {
            check_annotation_key(path, key)?;
        }
        if let Some(key) = self.arrays.keys().find(|k| self.int_arrays.contains_key(*k)) {
            return bad(key, "is both a float and an integer annotation".into());
        }
        if let Some((key, _)) = self.arrays.iter().find(|(_, a)| a.iter().any(|v| !v.is_finite())) {
            return bad(key, "holds NaN or infinite values".into());
        }
        Ok(())
    }

    /// Validates, then writes the bout as [`crate::formats::atomic_write`] does: an existing file is replaced
    /// whole or not at all, and nothing but a regular file (or a link to one) is replaced. The archive is built
    /// in memory first, so a full disk fails one plain write and leaves no half-finished archive behind.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.validate(path)?;
        let bytes = self.npz_bytes(path)?;
        write_file_atomically(path, &bytes)
    }

    /// The `.npz` archive [`Bout::write`] writes, as bytes (validated); `path` names the bout in the errors.
    pub fn to_npz_bytes(&self, path: &Path) -> Result<Vec<u8>> {
        self.validate(path)?;
        self.npz_bytes(path)
    }

    fn npz_bytes(&self, path: &Path) -> Result<Vec<u8>> {
        let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
        let options = SimpleFileOptions::default().compression_method(CompressionMethod::Deflated);
        let mut put = |key: &str, write: &dyn Fn(&mut dyn Write) -> Result<(), String>| {
            zip.start_file(format!("{key}.npy"), options)
                .map_err(|e| e.to_string())
                .and_then(|()| write(&mut zip))
                .map_err(|e| MotionError::field(path, key, format!("cannot write: {e}")))
        };
        let numeric = |e: ndarray_npy::WriteNpyError| e.to_string();
        put("positions", &|w| self.positions_array().write_npy(w).map_err(numeric))?;
        put("rotations", &|w| self.rotations_array().write_npy(w).map_err(numeric))?;
        put("fps", &|w| arr0(self.fps).write_npy(w).map_err(numeric))?;
        put("joint_names", &|w| npy::write_unicode(w, &strings(&JOINT_NAMES)))?;
        put("parents", &|w| {
            PARENTS.iter().map(|&p| i32::from(p)).collect::<Array1<i32>>().write_npy(w).map_err(numeric)
        })?;
        put("fighter_names", &|w| npy::write_unicode(w, &strings(&self.fighter_names)))?;
        put("metadata", &|w| npy::write_unicode(w, &arr0(self.metadata.to_string()).into_dyn()))?;
        for (key, array) in &self.arrays {
            put(key, &|w| array.write_npy(w).map_err(numeric))?;
        }
        for (key, array) in &self.int_arrays {
            put(key, &|w| array.write_npy(w).map_err(numeric))?;
        }
        let finish =
            |e: &dyn std::fmt::Display| MotionError::field(path, "(zip)", format!("cannot finish the archive: {e}"));
        Ok(zip.finish().map_err(|e| finish(&e))?.into_inner())
    }

    /// The SHA-256 of every numeric array as the file stores it (positions and rotations as float32, the
    /// annotations float32 or int32), by key: the hash of the array's little-endian bytes in C order, which
    /// is `hashlib.sha256(np.load(path)[key].tobytes()).hexdigest()` in numpy. Two bouts with the same
    /// digests hold the same numbers, bit for bit; the golden files compare these.
    pub fn digests(&self) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        out.insert("positions".to_string(), self.positions_digest());
        out.insert("rotations".to_string(), sha256_words(self.rotations_array().iter().map(|v| v.to_le_bytes())));
        for (key, a) in &self.arrays {
            out.insert(key.clone(), sha256_words(a.as_standard_layout().iter().map(|v| v.to_le_bytes())));
        }
        for (key, a) in &self.int_arrays {
            out.insert(key.clone(), sha256_words(a.as_standard_layout().iter().map(|v| v.to_le_bytes())));
        }
        out
    }

    /// [`Bout::digests`]'s `positions` alone: the digest that names a bout.
    pub fn positions_digest(&self) -> String {
        sha256_words(self.positions_array().iter().map(|v| v.to_le_bytes()))
    }

    fn positions_array(&self) -> ArrayD<f32> {
        positions_array(&self.fighters)
    }

    fn rotations_array(&self) -> ArrayD<f32> {
        rotations_array(&self.fighters)
    }

    /// Stores what each fighter's controller proposed on every frame, before the physics corrected or
    /// simulated it, under [`TARGET_POSITIONS`] and [`TARGET_ROTATIONS`]: one clip per fighter, as long as
    /// the bout's own.
    pub fn set_targets(&mut self, targets: &[Clip]) -> Result<()> {
        if targets.len() != self.fighters.len() || targets.iter().any(|c| c.poses.len() != self.frames()) {
            let got: Vec<usize> = targets.iter().map(|c| c.poses.len()).collect();
            let reason = format!("one clip of {} frames per fighter ({}), got frames {got:?}", self.frames(), self.fighters.len());
            return Err(MotionError::field("(the bout being built)", TARGET_POSITIONS, reason));
        }
        self.arrays.insert(TARGET_POSITIONS.to_string(), positions_array(targets));
        self.arrays.insert(TARGET_ROTATIONS.to_string(), rotations_array(targets));
        Ok(())
    }

    /// The controllers' proposals the bout carries ([`Bout::set_targets`]), one clip per fighter; `None`
    /// when it has none. Arrays of the wrong shape, or only one of the two, are an error naming `path`.
    pub fn targets(&self, path: &Path) -> Result<Option<Vec<Clip>>> {
        let (positions, rotations) = match (self.arrays.get(TARGET_POSITIONS), self.arrays.get(TARGET_ROTATIONS)) {
            (None, None) => return Ok(None),
            (Some(p), Some(r)) => (p, r),
            (Some(_), None) => return Err(MotionError::field(path, TARGET_ROTATIONS, format!("missing beside {TARGET_POSITIONS}"))),
            (None, Some(_)) => return Err(MotionError::field(path, TARGET_POSITIONS, format!("missing beside {TARGET_ROTATIONS}"))),
        };
        let (f, t) = (self.fighters.len(), self.frames());
        if positions.shape() != [f, t, J, 3] {
            return Err(shape_error(path, TARGET_POSITIONS, &format!("({f}, {t}, 21, 3) to match positions"), positions.shape()));
        }
        if rotations.shape() != [f, t, J, 3, 3] {
            return Err(shape_error(path, TARGET_ROTATIONS, &format!("({f}, {t}, 21, 3, 3) to match positions"), rotations.shape()));
        }
        for (key, array) in [(TARGET_POSITIONS, positions), (TARGET_ROTATIONS, rotations)] {
            if array.iter().any(|v| !v.is_finite()) {
                return Err(MotionError::field(path, key, "holds a value that is not finite"));
            }
        }
        let (p, r) = (positions.mapv(f64::from), rotations.mapv(f64::from));
        Ok(Some(clips_from_arrays(self.fps, &p, &r, f, t)))
    }

    /// Reads a bout written by [`Bout::write`], or by numpy's `np.savez` with float32 or float64 `positions`
    /// and `rotations` and an `fps`. `joint_names` and `parents`, when present, must be the policy skeleton's;
    /// missing `fighter_names` default to `red`, `blue` and missing `metadata` to `{}`. Other keys become
    /// annotations: float arrays (float64 narrowed to float32) in `arrays`; int32, int64 (that fit int32) and
    /// bool arrays in `int_arrays`.
    pub fn read(path: impl AsRef<Path>) -> Result<Bout> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|e| MotionError::io(path, e))?;
        if file.metadata().is_ok_and(|m| m.is_file() && m.len() == 0) {
            return Err(MotionError::Invalid { what: path.display().to_string(), reason: "empty file (0 bytes)".into() });
        }
        Bout::read_from(BufReader::new(file), path)
    }

    /// [`Bout::read`] of an archive already open (or in memory); `path` names it in the errors.
    pub fn read_from(archive: impl Read + Seek, path: &Path) -> Result<Bout> {
        let mut entries = read_entries(archive, path)?;
        let mut take = |key: &str| entries.remove(key);

        let positions = take("positions").ok_or_else(|| MotionError::field(path, "positions", "missing"))?;
        let positions = float_field(path, "positions", positions)?;
        let (fighters, frames) = match positions.shape() {
            &[f @ 1..=2, t, J, 3] => (f, t),
            got => return Err(shape_error(path, "positions", "(F, T, 21, 3) with F = 1 or 2", got)),
        };
        let rotations = take("rotations").ok_or_else(|| MotionError::field(path, "rotations", "missing"))?;
        let rotations = float_field(path, "rotations", rotations)?;
        if rotations.shape() != [fighters, frames, J, 3, 3] {
            let expected = format!("({fighters}, {frames}, 21, 3, 3) to match positions");
            return Err(shape_error(path, "rotations", &expected, rotations.shape()));
        }
        let fps = read_fps(path, take("fps"))?;
        check_skeleton(path, take("joint_names"), take("parents"))?;
        let fighter_names = read_fighter_names(path, take("fighter_names"), fighters)?;
        let metadata = read_metadata(path, take("metadata"))?;
        let (arrays, int_arrays) = annotations(path, entries)?;

        let clips = clips_from_arrays(fps, &positions, &rotations, fighters, frames);
        for (clip, name) in clips.iter().zip(&fighter_names) {
            clip.check_values(&format!("{}: fighter `{name}`", path.display()))?;
        }
        Ok(Bout { fps, fighters: clips, fighter_names, arrays, int_arrays, metadata })
    }
}

/// The file's arrays by key (numpy's `.npy` suffix stripped). Each member's inflated size is bounded by
/// [`limits::member_inflation_cap`] of its compressed size and all of them by
/// [`limits::MAX_ARCHIVE_INFLATED_BYTES`], checked on the sizes the archive declares before inflating and
/// enforced while inflating, so a zip bomb or a lying size is refused within its first bytes.
fn read_entries(archive: impl Read + Seek, path: &Path) -> Result<BTreeMap<String, NpyArray>> {
    let mut zip = ZipArchive::new(archive).map_err(|e| MotionError::Invalid {
        what: path.display().to_string(),
        reason: format!("not a readable .npz (zip) archive: {e}"),
    })?;
    let mut entries = BTreeMap::new();
    let mut inflated = 0u64;
    for i in 0..zip.len() {
        let (key, array) =
            read_entry(&mut zip, i, &mut inflated).map_err(|(key, reason)| MotionError::field(path, key, reason))?;
        if entries.contains_key(&key) {
            return Err(MotionError::field(path, key, "appears twice in the archive"));
        }
        entries.insert(key, array);
    }
    Ok(entries)
}

/// Entry `i` of the archive; errors carry the entry's key. `inflated` is the running total of the archive.
fn read_entry<R: Read + Seek>(
    zip: &mut ZipArchive<R>,
    i: usize,
    inflated: &mut u64,
) -> Result<(String, NpyArray), (String, String)> {
    let entry = zip.by_index(i).map_err(|e| (format!("(zip entry {i})"), format!("corrupt archive: {e}")))?;
    let name = entry.name();
    let key = name.strip_suffix(".npy").unwrap_or(name).to_string();
    let (declared, compressed) = (entry.size(), entry.compressed_size());
    let cap = limits::member_inflation_cap(compressed);
    if declared > cap {
        return Err((
            key,
            format!(
                "declares {declared} bytes inflated from {compressed} compressed, more than the {cap} accepted \
                 ({} MiB plus {}x the compressed size)",
                limits::MEMBER_INFLATION_ALLOWANCE_BYTES >> 20,
                limits::MAX_INFLATION_RATIO
            ),
        ));
    }
    *inflated = inflated.saturating_add(declared);
    if *inflated > limits::MAX_ARCHIVE_INFLATED_BYTES {
        return Err((
            key,
            format!(
                "the archive's members inflate to more than the {} GiB accepted",
                limits::MAX_ARCHIVE_INFLATED_BYTES >> 30
            ),
        ));
    }
    // One byte past the declared size tells a member that inflates to more than it declares.
    let mut bytes = Vec::new();
    if let Err(e) = entry.take(declared.saturating_add(1)).read_to_end(&mut bytes) {
        return Err((key, format!("corrupt archive: {e}")));
    }
    if bytes.len() as u64 != declared {
        return Err((key, format!("inflates to {} bytes or more, its header declares {declared}", bytes.len())));
    }
    match npy::read_any(&bytes) {
        Ok(array) => Ok((key, array)),
        Err(reason) => Err((key, reason)),
    }
}

fn shape_error(path: &Path, field: &str, expected: &str, got: &[usize]) -> MotionError {
    MotionError::field(path, field, format!("expected shape {expected}, got {}", py_shape(got)))
}

/// A shape as Python prints it: `(2, 10, 21, 3)`, `(21,)`, `()`.
pub(crate) fn py_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!("({})", shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// A float32 or float64 field, as float64.
fn float_field(path: &Path, field: &str, array: NpyArray) -> Result<ArrayD<f64>> {
    match array {
        NpyArray::F32(a) => Ok(a.mapv(f64::from)),
        NpyArray::F64(a) => Ok(a),
        other => {
            Err(MotionError::field(path, field, format!("expected float32 or float64, got {}", other.dtype_name())))
        }
    }
}

fn read_fps(path: &Path, array: Option<NpyArray>) -> Result<f64> {
    let array = array.ok_or_else(|| MotionError::field(path, "fps", "missing"))?;
    let value = match array.to_f64() {
        Some(a) if a.ndim() == 0 => a.first().copied(),
        _ => None,
    };
    match value {
        Some(fps) => match fps_problem(fps) {
            None => Ok(fps),
            Some(reason) => Err(MotionError::field(path, "fps", reason)),
        },
        None => Err(MotionError::field(
            path,
            "fps",
            format!("expected a 0-d number, got {} of shape {}", array.dtype_name(), py_shape(array.shape())),
        )),
    }
}

/// Refuses a file on another skeleton: its joint names and parents, where given, must be the policy's.
fn check_skeleton(path: &Path, names: Option<NpyArray>, parents: Option<NpyArray>) -> Result<()> {
    if let Some(names) = names {
        let ok = matches!(&names, NpyArray::Unicode(a) if a.iter().map(String::as_str).eq(JOINT_NAMES));
        if !ok {
            return Err(MotionError::field(
                path,
                "joint_names",
                format!("expected the 21 joints {JOINT_NAMES:?}, got {names:?}"),
            ));
        }
    }
    if let Some(parents) = parents {
        let ok = match &parents {
            NpyArray::I32(a) => a.iter().map(|&p| i64::from(p)).eq(PARENTS.iter().map(|&p| i64::from(p))),
            NpyArray::I64(a) => a.iter().copied().eq(PARENTS.iter().map(|&p| i64::from(p))),
            _ => false,
        };
        if !ok {
            return Err(MotionError::field(
                path,
                "parents",
                format!("expected integer parents {PARENTS:?}, got {parents:?}"),
            ));
        }
    }
    Ok(())
}

fn read_fighter_names(path: &Path, names: Option<NpyArray>, fighters: usize) -> Result<Vec<String>> {
    match names {
        None => Ok(DEFAULT_FIGHTER_NAMES[..fighters].iter().map(|s| s.to_string()).collect()),
        Some(NpyArray::Unicode(a)) if a.shape() == [fighters] => Ok(a.iter().cloned().collect()),
        Some(other) => Err(MotionError::field(
            path,
            "fighter_names",
            format!(
                "expected {fighters} unicode names, got {} of shape {}",
                other.dtype_name(),
                py_shape(other.shape())
            ),
        )),
    }
}

fn read_metadata(path: &Path, metadata: Option<NpyArray>) -> Result<serde_json::Value> {
    match metadata {
        None => Ok(serde_json::json!({})),
        Some(NpyArray::Unicode(a)) if a.ndim() == 0 => {
            let text = a.first().map_or("", String::as_str);
            serde_json::from_str(text).map_err(|e| MotionError::field(path, "metadata", format!("not JSON: {e}")))
        }
        Some(other) => Err(MotionError::field(
            path,
            "metadata",
            format!(
                "expected a 0-d unicode JSON string, got {} of shape {}",
                other.dtype_name(),
                py_shape(other.shape())
            ),
        )),
    }
}

type Annotations = (BTreeMap<String, ArrayD<f32>>, BTreeMap<String, ArrayD<i32>>);

/// An annotation key the bout file can hold: not one of the bout's own, non-empty and without `/` (a zip
/// member of a folder). The reader checks it as the writer does, so every bout read can be written back.
fn check_annotation_key(path: &Path, key: &str) -> Result<()> {
    if RESERVED_KEYS.contains(&key) {
        return Err(MotionError::field(path, key, "is reserved for the bout itself; choose another annotation key"));
    }
    if key.is_empty() || key.contains('/') {
        return Err(MotionError::field(path, key, "annotation keys must be non-empty and contain no `/`"));
    }
    Ok(())
}

/// Sorts the remaining arrays into float and integer annotations.
fn annotations(path: &Path, entries: BTreeMap<String, NpyArray>) -> Result<Annotations> {
    let (mut floats, mut ints) = (BTreeMap::new(), BTreeMap::new());
    for (key, array) in entries {
        check_annotation_key(path, &key)?;
        match array {
            NpyArray::F32(a) => {
                if a.iter().any(|v| !v.is_finite()) {
                    return Err(MotionError::field(path, &key, "holds NaN or infinite values"));
                }
                floats.insert(key, a);
            }
            NpyArray::F64(a) => {
                if a.iter().any(|v| !(v.abs() <= f64::from(f32::MAX))) {
                    return Err(MotionError::field(path, &key, "holds NaN, infinite or values beyond float32's range"));
                }
                floats.insert(key, a.mapv(|v| v as f32));
            }
            NpyArray::I32(a) => drop(ints.insert(key, a)),
            NpyArray::Bool(a) => drop(ints.insert(key, a.mapv(i32::from))),
            NpyArray::I64(a) => {
                if a.iter().any(|&v| i32::try_from(v).is_err()) {
                    return Err(MotionError::field(path, &key, "int64 values outside the int32 range"));
                }
                ints.insert(key, a.mapv(|v| v as i32));
            }
            NpyArray::Unicode(_) => {
                return Err(MotionError::field(path, &key, "string annotations are not supported (use integer labels)"))
            }
        }
    }
    Ok((floats, ints))
}

/// Positions of every clip as float32 (F, T, 21, 3).
fn positions_array(clips: &[Clip]) -> ArrayD<f32> {
    let frames = clips.first().map_or(0, |c| c.poses.len());
    Array::from_shape_fn((clips.len(), frames, J, 3), |(f, t, j, k)| clips[f].poses[t].positions[j][k] as f32).into_dyn()
}

/// Rotations of every clip as float32 (F, T, 21, 3, 3), row-major.
fn rotations_array(clips: &[Clip]) -> ArrayD<f32> {
    let frames = clips.first().map_or(0, |c| c.poses.len());
    Array::from_shape_fn((clips.len(), frames, J, 3, 3), |(f, t, j, r, c)| clips[f].poses[t].rotations[j].col(c)[r] as f32).into_dyn()
}

/// The clips of `fighters` × `frames` poses from (F, T, 21, 3) positions and (F, T, 21, 3, 3) row-major rotations.
fn clips_from_arrays(
    fps: f64,
    positions: &ArrayD<f64>,
    rotations: &ArrayD<f64>,
    fighters: usize,
    frames: usize,
) -> Vec<Clip> {
    let positions: Vec<f64> = positions.iter().copied().collect();
    let rotations: Vec<f64> = rotations.iter().copied().collect();
    let mut poses = positions.chunks_exact(J * 3).zip(rotations.chunks_exact(J * 9)).map(|(p, r)| pose_from_rows(p, r));
    (0..fighters).map(|_| Clip::new(fps, poses.by_ref().take(frames).collect())).collect()
}

/// One pose from 21 × 3 positions and 21 row-major 3 × 3 matrices.
fn pose_from_rows(positions: &[f64], rotations: &[f64]) -> Pose {
    let mut pose = Pose::default();
    for j in 0..J {
        pose.positions[j] = DVec3::from_slice(&positions[j * 3..j * 3 + 3]);
        pose.rotations[j] = mat3_from_rows(&rotations[j * 9..j * 9 + 9]);
    }
    pose
}

/// A matrix from its 9 elements in row-major order (the file layout; glam stores columns).
pub(crate) fn mat3_from_rows(m: &[f64]) -> DMat3 {
    DMat3::from_cols_slice(m).transpose()
}

fn strings<S: AsRef<str>>(items: &[S]) -> ArrayD<String> {
    items.iter().map(|s| s.as_ref().to_string()).collect::<Array1<String>>().into_dyn()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::EulerRot;
    use std::fs;
    use ndarray::{Array2, Array3};

    fn clip(frames: usize, shift: f64) -> Clip {
        let poses = (0..frames)
            .map(|t| {
                let mut pose = Pose::default();
                for j in 0..J {
                    let s = shift + 0.01 * (t * J + j) as f64;
                    pose.positions[j] = DVec3::new(s, 1.0 + 0.5 * s, -s);
                    pose.rotations[j] = DMat3::from_euler(EulerRot::ZXY, s, 0.3 - s, 2.0 * s);
                }
                pose
            })
            .collect();
        Clip::new(30.0, poses)
    }

    fn two_fighter_bout() -> Bout {
        let mut bout = Bout::single(clip(4, 0.0));
        bout.fighters.push(clip(4, 0.7));
        bout.fighter_names.push("blue".into());
        bout.arrays.insert(
            "contacts".into(),
            Array3::from_shape_fn((2, 4, 2), |(f, t, h)| (f + t * h) as f32 * 0.5).into_dyn(),
        );
        bout.int_arrays
            .insert("actions".into(), Array2::from_shape_fn((2, 4), |(f, t)| (f * 10 + t) as i32 - 3).into_dyn());
        bout.metadata = serde_json::json!({"seed": 42, "model": "react", "modes": ["two-agent"], "version": "0.1.0"});
        bout
    }

    fn assert_close(a: &Bout, b: &Bout) {
        assert_eq!(
            (a.fps, &a.fighter_names, &a.arrays, &a.int_arrays, &a.metadata),
            (b.fps, &b.fighter_names, &b.arrays, &b.int_arrays, &b.metadata)
        );
        assert_eq!(a.fighters.len(), b.fighters.len());
        for (ca, cb) in a.fighters.iter().zip(&b.fighters) {
            assert_eq!((ca.fps, ca.len()), (cb.fps, cb.len()));
            for (pa, pb) in ca.poses.iter().zip(&cb.poses) {
                for j in 0..J {
                    assert!((pa.positions[j] - pb.positions[j]).abs().max_element() < 1e-6);
                    assert!(pa.rotations[j].abs_diff_eq(pb.rotations[j], 1e-6), "joint {j}");
                }
            }
        }
    }

    #[test]
    fn write_then_read_round_trips_two_fighters_and_annotations() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bout.npz");
        let bout = two_fighter_bout();
        bout.write(&path).unwrap();
        let back = Bout::read(&path).unwrap();
        assert_close(&bout, &back);
        assert_eq!(back.frames(), 4);
        // Nothing but the file itself is left in the directory.
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn targets_round_trip_and_bad_ones_name_the_field() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bout.npz");
        let mut bout = two_fighter_bout();
        assert!(bout.targets(&path).unwrap().is_none(), "a bout without proposals has none");
        let targets = [clip(4, 0.3), clip(4, 1.1)];
        bout.set_targets(&targets).unwrap();
        bout.write(&path).unwrap();
        let back = Bout::read(&path).unwrap().targets(&path).unwrap().expect("the proposals were written");
        for (want, got) in targets.iter().zip(&back) {
            for (a, b) in want.poses.iter().zip(&got.poses) {
                for j in 0..J {
                    assert!((a.positions[j] - b.positions[j]).abs().max_element() < 1e-6);
                    assert!(a.rotations[j].abs_diff_eq(b.rotations[j], 1e-6), "joint {j}");
                }
            }
        }
        // One clip short, or one array alone, is refused with the key in the message.
        let e = two_fighter_bout().set_targets(&targets[..1]).unwrap_err().to_string();
        assert!(e.contains(TARGET_POSITIONS), "{e}");
        let mut half = two_fighter_bout();
        half.set_targets(&targets).unwrap();
        half.arrays.remove(TARGET_ROTATIONS);
        let e = half.targets(&path).unwrap_err().to_string();
        assert!(e.contains(TARGET_ROTATIONS) && e.contains("bout.npz"), "{e}");
        let mut nan = two_fighter_bout();
        nan.set_targets(&targets).unwrap();
        nan.arrays.get_mut(TARGET_POSITIONS).unwrap()[[1, 2, 3, 0]] = f32::NAN;
        let e = nan.targets(&path).unwrap_err().to_string();
        assert!(e.contains("not finite") && e.contains(TARGET_POSITIONS), "{e}");
        let mut nan = two_fighter_bout();
        nan.set_targets(&targets).unwrap();
        nan.arrays.get_mut(TARGET_ROTATIONS).unwrap()[[0, 1, 2, 0, 1]] = f32::INFINITY;
        let e = nan.targets(&path).unwrap_err().to_string();
        assert!(e.contains("not finite") && e.contains(TARGET_ROTATIONS), "{e}");
    }

    #[test]
    fn rotations_are_stored_row_major() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bout.npz");
        let mut bout = Bout::single(clip(1, 0.0));
        let m = DMat3::from_cols(DVec3::new(1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 6.0), DVec3::new(7.0, 8.0, 9.0));
        bout.fighters[0].poses[0].rotations[3] = m;
        bout.write(&path).unwrap();
        let mut entries = read_entries(BufReader::new(File::open(&path).unwrap()), &path).unwrap();
        let Some(NpyArray::F32(rot)) = entries.remove("rotations") else { panic!("rotations not float32") };
        // Row 0 of the matrix is the x components of its columns.
        assert_eq!(rot[[0, 0, 3, 0, 1]], 4.0);
        assert_eq!(rot[[0, 0, 3, 1, 0]], 2.0);
        assert_eq!(Bout::read(&path).unwrap().fighters[0].poses[0].rotations[3], m);
    }

    #[test]
    fn writing_into_a_missing_directory_fails_and_names_the_path() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/dir/bout.npz");
        let err = Bout::single(clip(2, 0.0)).write(&path).unwrap_err().to_string();
        assert!(err.contains("no/such/dir/bout.npz"), "{err}");
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_intact() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bout.npz");
        let good = two_fighter_bout();
        good.write(&path).unwrap();
        let before = fs::read(&path).unwrap();

        let mut bad = good.clone();
        bad.fighters[1].poses[2].positions[5].y = f64::NAN;
        let err = bad.write(&path).unwrap_err().to_string();
        assert!(err.contains("bout.npz") && err.contains("position of joint 5"), "{err}");

        let mut reserved = good.clone();
        reserved.arrays.insert("fps".into(), ArrayD::zeros(vec![1]));
        let err = reserved.write(&path).unwrap_err().to_string();
        assert!(err.contains("bout.npz") && err.contains("`fps`") && err.contains("reserved"), "{err}");

        assert_eq!(fs::read(&path).unwrap(), before);
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1, "temporary files are removed");
    }

    #[test]
    fn validation_names_the_field() {
        let path = Path::new("out/bout.npz");
        let mut bout = two_fighter_bout();
        bout.fighters[1].poses.pop();
        let err = bout.validate(path).unwrap_err().to_string();
        assert!(err.contains("out/bout.npz") && err.contains("`positions`") && err.contains("3 frames"), "{err}");

        let mut bout = two_fighter_bout();
        bout.fighter_names.pop();
        assert!(bout.validate(path).unwrap_err().to_string().contains("`fighter_names`"));

        let mut bout = two_fighter_bout();
        bout.fps = 0.0;
        assert!(bout.validate(path).unwrap_err().to_string().contains("`fps`"));

        let mut bout = two_fighter_bout();
        bout.arrays.insert("actions".into(), ArrayD::zeros(vec![2]));
        assert!(bout.validate(path).unwrap_err().to_string().contains("`actions`"));

        let mut bout = two_fighter_bout();
        bout.arrays.insert("hits".into(), ArrayD::from_elem(vec![2], f32::INFINITY));
        assert!(bout.validate(path).unwrap_err().to_string().contains("`hits`"));
    }

    /// Writes an `.npz` with the given entries, the way `np.savez` does (stored `.npy` members).
    fn write_raw_npz(path: &Path, entries: &[(&str, Vec<u8>)]) {
        let mut zip = ZipWriter::new(File::create(path).unwrap());
        for (key, bytes) in entries {
            zip.start_file(
                format!("{key}.npy"),
                SimpleFileOptions::default().compression_method(CompressionMethod::Stored),
            )
            .unwrap();
            zip.write_all(bytes).unwrap();
        }
        zip.finish().unwrap();
    }

    fn npy<T: WriteNpyExt>(array: &T) -> Vec<u8> {
        let mut out = Vec::new();
        array.write_npy(&mut out).unwrap();
        out
    }

    #[test]
    fn reads_numpy_savez_with_float64_and_defaults() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("np.npz");
        let mut positions = ArrayD::<f64>::zeros(vec![1, 2, J, 3]);
        positions[[0, 1, 4, 1]] = 1.75;
        let rotations = Array::from_shape_fn((1, 2, J, 3, 3), |(_, _, _, r, c)| f64::from(u8::from(r == c))).into_dyn();
        let labels = ndarray::Array1::from(vec![1i64, 2]).into_dyn();
        write_raw_npz(
            &path,
            &[
                ("positions", npy(&positions)),
                ("rotations", npy(&rotations)),
                ("fps", npy(&arr0(120i64))),
                ("labels", npy(&labels)),
            ],
        );
        let bout = Bout::read(&path).unwrap();
        assert_eq!((bout.fps, bout.frames(), bout.fighter_names.clone()), (120.0, 2, vec!["red".to_string()]));
        assert_eq!(bout.fighters[0].poses[1].positions[4].y, 1.75);
        assert_eq!(bout.fighters[0].poses[1].rotations[7], DMat3::IDENTITY);
        assert_eq!(bout.int_arrays["labels"], ndarray::Array1::from(vec![1i32, 2]).into_dyn());
        assert_eq!(bout.metadata, serde_json::json!({}));
    }

    /// The error of reading a file made of `entries`; it must name the file and `field`.
    fn read_error(entries: &[(&str, Vec<u8>)], field: &str) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("broken.npz");
        write_raw_npz(&path, entries);
        let err = Bout::read(&path).unwrap_err().to_string();
        assert!(err.contains("broken.npz") && err.contains(field), "{err}");
        err
    }

    #[test]
    fn bad_files_give_errors_naming_the_file_and_field() {
        let pos = || npy(&ArrayD::<f32>::zeros(vec![2, 3, J, 3]));
        let rot = || npy(&ArrayD::<f32>::zeros(vec![2, 3, J, 3, 3]));
        let fps = || npy(&arr0(30.0f64));

        read_error(&[("rotations", rot()), ("fps", fps())], "`positions`: missing");
        read_error(&[("positions", pos()), ("fps", fps())], "`rotations`: missing");
        read_error(&[("positions", pos()), ("rotations", rot())], "`fps`: missing");
        let err = read_error(
            &[("positions", npy(&ArrayD::<f32>::zeros(vec![2, 3, 20, 3]))), ("rotations", rot()), ("fps", fps())],
            "`positions`",
        );
        assert!(err.contains("expected shape (F, T, 21, 3)") && err.contains("got (2, 3, 20, 3)"), "{err}");
        let err = read_error(
            &[("positions", pos()), ("rotations", npy(&ArrayD::<f32>::zeros(vec![2, 4, J, 3, 3]))), ("fps", fps())],
            "`rotations`",
        );
        assert!(err.contains("(2, 3, 21, 3, 3)") && err.contains("got (2, 4, 21, 3, 3)"), "{err}");
        read_error(
            &[("positions", npy(&ArrayD::<i32>::zeros(vec![2, 3, J, 3]))), ("rotations", rot()), ("fps", fps())],
            "expected float32 or float64, got int32",
        );
        read_error(&[("positions", pos()), ("rotations", rot()), ("fps", npy(&arr0(-1.0f64)))], "`fps`");
        let nan = {
            let mut a = ArrayD::<f32>::zeros(vec![2, 3, J, 3]);
            a[[1, 2, 0, 0]] = f32::NAN;
            npy(&a)
        };
        read_error(&[("positions", nan), ("rotations", rot()), ("fps", fps())], "position of joint 0");
        let flat_parents = npy(&Array1::from(vec![0i32; J]));
        read_error(
            &[("positions", pos()), ("rotations", rot()), ("fps", fps()), ("parents", flat_parents)],
            "`parents`",
        );
        read_error(
            &[("positions", pos()), ("rotations", rot()), ("fps", fps()), ("metadata", npy(&arr0(1.0f32)))],
            "`metadata`",
        );
        read_error(
            &[("positions", pos()), ("rotations", rot()), ("fps", fps()), ("junk", b"not an npy".to_vec())],
            "`junk`",
        );
    }

    #[test]
    fn missing_and_corrupt_files_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let missing = dir.path().join("absent.npz");
        assert!(Bout::read(&missing).unwrap_err().to_string().contains("absent.npz"));

        let garbage = dir.path().join("garbage.npz");
        fs::write(&garbage, b"this is not a zip archive").unwrap();
        let err = Bout::read(&garbage).unwrap_err().to_string();
        assert!(err.contains("garbage.npz") && err.contains("zip"), "{err}");

        // A truncated archive: the central directory is lost.
        let good = dir.path().join("good.npz");
        two_fighter_bout().write(&good).unwrap();
        let bytes = fs::read(&good).unwrap();
        let cut = dir.path().join("cut.npz");
        fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        assert!(Bout::read(&cut).unwrap_err().to_string().contains("cut.npz"));

        // Flipped bytes inside a member: the checksum or the npy header catches it.
        let mut flipped = bytes.clone();
        for b in &mut flipped[200..260] {
            *b ^= 0x5a;
        }
        let corrupt = dir.path().join("corrupt.npz");
        fs::write(&corrupt, &flipped).unwrap();
        assert!(Bout::read(&corrupt).unwrap_err().to_string().contains("corrupt.npz"));
    }
}
