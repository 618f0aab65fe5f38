//! Reader for the DuoBox raw files (spec §1.2-1.3): an `.npy` of dtype object holding a pickled dict
//! (`np.save` of a dict, read in Python with `np.load(f, allow_pickle=True).item()`), two subjects per file.
//!
//! Keys: `'{sbj}_position'` (T, 21, 3) global joint positions in metres, and `'{sbj}_rotation'`
//! (T, 21, 3, 3) row-major rotations, joint 0's global and joints 1..20 local to their parent. The source is
//! Z-up; like the reference, positions are mapped to Y-up by T = `[[1,0,0],[0,0,1],[0,-1,0]]` ((x, y, z) to
//! (x, z, -y)), the root rotation is left-multiplied by T, local rotations are kept, and forward kinematics
//! of the rotations gives the global ones. Positions come from the data, not from FK.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec3};
use ndarray::ArrayD;

use crate::error::{MotionError, Result};
use crate::formats::bout::{mat3_from_rows, py_shape, Bout};
use crate::formats::npy;
use crate::formats::pickle::{self, ArrayData, NdArray, Value};
use crate::pose::{Clip, Pose};
use crate::skeleton::{parent, J};

/// Frame rate of the DuoBox captures (the reference's `data_fps`).
pub const DUOBOX_FPS: f64 = 120.0;

const POSITION_SUFFIX: &str = "_position";
const ROTATION_SUFFIX: &str = "_rotation";

/// The Z-up to Y-up change of basis, (x, y, z) to (x, z, -y); the reference's `T_z2y`.
pub const Z_UP_TO_Y_UP: DMat3 =
    DMat3::from_cols(DVec3::new(1.0, 0.0, 0.0), DVec3::new(0.0, 0.0, -1.0), DVec3::new(0.0, 1.0, 0.0));

/// The subjects of one DuoBox file, converted to Y-up global poses.
#[derive(Clone, Debug, PartialEq)]
pub struct DuoBoxFile {
    /// The file read, for error messages and metadata.
    pub path: PathBuf,
    /// (name, clip) per subject, sorted by name. The reference collects the names with `list(set(...))`,
    /// whose order changes from run to run; sorting makes "fighter 0" the same subject every time.
    pub subjects: Vec<(String, Clip)>,
}

/// Reads a DuoBox `.npy` captured at `fps` (normally [`DUOBOX_FPS`]).
///
/// Keys that end in neither `_position` nor `_rotation` are ignored; a subject with only one of the two is
/// an error, as are a file with no subject, frame counts that differ between a subject's two arrays, and
/// NaN or infinite values.
pub fn read_duobox(path: impl AsRef<Path>, fps: f64) -> Result<DuoBoxFile> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|e| MotionError::io(path, e))?;
    parse_duobox(&bytes, path, fps)
}

/// [`read_duobox`] of a file's bytes already in memory; `path` names it in the errors.
pub fn parse_duobox(bytes: &[u8], path: &Path, fps: f64) -> Result<DuoBoxFile> {
    if let Some(reason) = crate::formats::limits::fps_problem(fps) {
        return Err(MotionError::Invalid { what: path.display().to_string(), reason });
    }
    let entries = pickled_dict(path, bytes)?;
    let subjects = subjects_from_entries(path, &entries, fps)?;
    Ok(DuoBoxFile { path: path.to_path_buf(), subjects })
}

impl DuoBoxFile {
    /// The two subjects as a bout, in name order, named after the subjects; the metadata records the source.
    pub fn into_bout(self) -> Result<Bout> {
        if self.subjects.len() != 2 {
            let names: Vec<&str> = self.subjects.iter().map(|(n, _)| n.as_str()).collect();
            return Err(MotionError::Invalid {
                what: self.path.display().to_string(),
                reason: format!("a DuoBox bout needs 2 subjects, the file has {}: {names:?}", names.len()),
            });
        }
        let (fighter_names, fighters): (Vec<String>, Vec<Clip>) = self.subjects.into_iter().unzip();
        let bout = Bout {
            fps: fighters[0].fps,
            metadata: serde_json::json!({
                "source": "duobox",
                "source_file": self.path.display().to_string(),
                "subjects": fighter_names,
            }),
            fighters,
            fighter_names,
            arrays: Default::default(),
            int_arrays: Default::default(),
        };
        bout.validate(&self.path)?;
        Ok(bout)
    }
}

/// The string-keyed entries of the dict pickled in the `.npy` file, in stream order.
fn pickled_dict(path: &Path, bytes: &[u8]) -> Result<Vec<(String, Value)>> {
    let mut data = bytes;
    let (_, descr) = npy::read_header(&mut data).map_err(|e| MotionError::field(path, "header", e))?;
    let bad = |reason: String| MotionError::field(path, "pickle", reason);
    if descr != "|O" {
        return Err(bad(format!("expected a pickled dict (dtype '|O'), got an array of dtype '{descr}'")));
    }
    let mut objects = match pickle::loads(data).map_err(|e| bad(e.to_string()))? {
        Value::Array(NdArray { data: ArrayData::Objects(objects), .. }) => objects,
        other => return Err(bad(format!("expected an object array, got {}", other.type_name()))),
    };
    match (objects.pop(), objects.is_empty()) {
        (Some(Value::Dict(entries)), true) => Ok(entries
            .into_iter()
            .filter_map(|(key, value)| match key {
                Value::Str(key) => Some((key, value)),
                _ => None,
            })
            .collect()),
        _ => Err(bad("expected an object array holding one dict".into())),
    }
}

/// The float array under `key` as float64; when a key is set twice the later value counts, as in Python.
fn float_entry(path: &Path, entries: &[(String, Value)], key: &str) -> Result<ArrayD<f64>> {
    match entries.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v) {
        Some(Value::Array(array)) => array.to_f64().map_err(|e| MotionError::field(path, key, e)),
        Some(other) => Err(MotionError::field(path, key, format!("expected a float array, got {}", other.type_name()))),
        None => Err(MotionError::field(path, key, "missing")),
    }
}

/// Every subject's clip, in name order.
fn subjects_from_entries(path: &Path, entries: &[(String, Value)], fps: f64) -> Result<Vec<(String, Clip)>> {
    let mut subjects = Vec::new();
    for name in subject_names(entries) {
        let positions = float_entry(path, entries, &format!("{name}{POSITION_SUFFIX}"))?;
        let rotations = float_entry(path, entries, &format!("{name}{ROTATION_SUFFIX}"))?;
        let clip = subject_clip(path, &name, fps, &positions, &rotations)?;
        clip.check_values(&format!("{}: subject `{name}`", path.display()))?;
        subjects.push((name, clip));
    }
    if subjects.is_empty() {
        return Err(MotionError::field(path, "{sbj}_position", "no subject in the file"));
    }
    Ok(subjects)
}

/// Subject names, sorted and without repeats: every key ending in `_position` or `_rotation`, suffix removed.
fn subject_names(entries: &[(String, Value)]) -> Vec<String> {
    let mut names: Vec<String> = entries
        .iter()
        .filter_map(|(key, _)| key.strip_suffix(POSITION_SUFFIX).or_else(|| key.strip_suffix(ROTATION_SUFFIX)))
        .map(str::to_string)
        .collect();
    names.sort();
    names.dedup();
    names
}

/// One subject's Y-up global poses from its (T, 21, 3) positions and (T, 21, 3, 3) root-global, local
/// rotations.
fn subject_clip(path: &Path, name: &str, fps: f64, positions: &ArrayD<f64>, rotations: &ArrayD<f64>) -> Result<Clip> {
    let frames = match positions.shape() {
        &[t, J, 3] => t,
        got => {
            return Err(MotionError::field(
                path,
                format!("{name}{POSITION_SUFFIX}"),
                format!("expected shape (T, 21, 3), got {}", py_shape(got)),
            ))
        }
    };
    if rotations.shape() != [frames, J, 3, 3] {
        return Err(MotionError::field(
            path,
            format!("{name}{ROTATION_SUFFIX}"),
            format!("expected shape ({frames}, 21, 3, 3) to match the positions, got {}", py_shape(rotations.shape())),
        ));
    }
    let positions: Vec<f64> = positions.iter().copied().collect();
    let rotations: Vec<f64> = rotations.iter().copied().collect();
    let poses =
        positions.chunks_exact(J * 3).zip(rotations.chunks_exact(J * 9)).map(|(p, r)| y_up_pose(p, r)).collect();
    Ok(Clip::new(fps, poses))
}

/// One frame: positions mapped by T, the root rotation left-multiplied by T, then
/// R_glob[j] = R_glob[parent] · R_loc[j].
fn y_up_pose(positions: &[f64], rotations: &[f64]) -> Pose {
    let mut pose = Pose::default();
    for j in 0..J {
        pose.positions[j] = Z_UP_TO_Y_UP * DVec3::from_slice(&positions[j * 3..j * 3 + 3]);
        let rotation = mat3_from_rows(&rotations[j * 9..j * 9 + 9]);
        pose.rotations[j] = match parent(j) {
            None => Z_UP_TO_Y_UP * rotation,
            Some(p) => pose.rotations[p] * rotation,
        };
    }
    pose
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::EulerRot;
    use ndarray::Array;

    /// `np.save(f, d)` by numpy 2.4 of d = {'zed_position': (0, 21, 3) float32, 'zed_rotation': (0, 21, 3, 3)
    /// float64, 'amy_position', 'amy_rotation' likewise}: the real layout (object array, dict, shared
    /// memoized dtypes and data), with no frames to keep it short. The conversion is tested on arrays below.
    const EMPTY_SUBJECTS_NPY: &[u8] = b"\x93NUMPY\x01\x00v\x00{'descr': '|O', 'fortran_order': False, 'shape': (), }                                                               \n\x80\x04\x95\x97\x01\x00\x00\x00\x00\x00\x00\x8c\x16numpy._core.multiarray\x94\x8c\x0c_reconstruct\x94\x93\x94\x8c\x05numpy\x94\x8c\x07ndarray\x94\x93\x94K\x00\x85\x94C\x01b\x94\x87\x94R\x94(K\x01)h\x03\x8c\x05dtype\x94\x93\x94\x8c\x02O8\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01|\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK?t\x94b\x89]\x94}\x94(\x8c\x0czed_position\x94h\x02h\x05K\x00\x85\x94h\x07\x87\x94R\x94(K\x01K\x00K\x15K\x03\x87\x94h\x0b\x8c\x02f4\x94\x89\x88\x87\x94R\x94(K\x03\x8c\x01<\x94NNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89C\x00\x94t\x94b\x8c\x0czed_rotation\x94h\x02h\x05K\x00\x85\x94h\x07\x87\x94R\x94(K\x01(K\x00K\x15K\x03K\x03t\x94h\x0b\x8c\x02f8\x94\x89\x88\x87\x94R\x94(K\x03h\x1bNNNJ\xff\xff\xff\xffJ\xff\xff\xff\xffK\x00t\x94b\x89h\x1dt\x94b\x8c\x0camy_position\x94h\x02h\x05K\x00\x85\x94h\x07\x87\x94R\x94(K\x01K\x00K\x15K\x03\x87\x94h\x1a\x89h\x1dt\x94b\x8c\x0camy_rotation\x94h\x02h\x05K\x00\x85\x94h\x07\x87\x94R\x94(K\x01(K\x00K\x15K\x03K\x03t\x94h&\x89h\x1dt\x94buat\x94b.";

    fn write_temp(name: &str, bytes: &[u8]) -> (tempfile::TempDir, PathBuf) {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        (dir, path)
    }

    #[test]
    fn reads_a_numpy_file_and_sorts_the_subjects() {
        let (_dir, path) = write_temp("bout.npy", EMPTY_SUBJECTS_NPY);
        let file = read_duobox(&path, DUOBOX_FPS).unwrap();
        let names: Vec<&str> = file.subjects.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, ["amy", "zed"]);
        assert!(file.subjects.iter().all(|(_, c)| c.fps == 120.0 && c.is_empty()));
        let bout = file.into_bout().unwrap();
        assert_eq!(bout.fighter_names, ["amy", "zed"]);
        assert_eq!(bout.metadata["source"], "duobox");
    }

    /// Root-global, parent-local rotations and positions of one Z-up frame, as the file stores them.
    fn z_up_frame(frames: usize) -> (ArrayD<f64>, ArrayD<f64>, Vec<[DMat3; J]>) {
        let local: Vec<[DMat3; J]> = (0..frames)
            .map(|t| {
                std::array::from_fn(|j| {
                    DMat3::from_euler(EulerRot::ZXY, 0.1 * j as f64 + t as f64, 0.2, -0.03 * j as f64)
                })
            })
            .collect();
        let positions =
            Array::from_shape_fn((frames, J, 3), |(t, j, k)| (t * 100 + j * 3 + k) as f64 * 0.01).into_dyn();
        let rotations = Array::from_shape_fn((frames, J, 3, 3), |(t, j, r, c)| local[t][j].col(c)[r]).into_dyn();
        (positions, rotations, local)
    }

    #[test]
    fn converts_z_up_to_y_up_and_chains_local_rotations() {
        let (positions, rotations, local) = z_up_frame(2);
        let clip = subject_clip(Path::new("x.npy"), "amy", 120.0, &positions, &rotations).unwrap();
        assert_eq!(clip.len(), 2);
        for (t, pose) in clip.poses.iter().enumerate() {
            for j in 0..J {
                let (x, y, z) = (positions[[t, j, 0]], positions[[t, j, 1]], positions[[t, j, 2]]);
                assert_eq!(pose.positions[j], DVec3::new(x, z, -y));
                let expected = match parent(j) {
                    None => Z_UP_TO_Y_UP * local[t][0],
                    Some(p) => pose.rotations[p] * local[t][j],
                };
                assert!(pose.rotations[j].abs_diff_eq(expected, 1e-12), "frame {t} joint {j}");
            }
        }
        // With identity rotations the source's up axis (+z) becomes +y.
        let identity = Array::from_shape_fn((1, J, 3, 3), |(_, _, r, c)| f64::from(u8::from(r == c))).into_dyn();
        let clip = subject_clip(
            Path::new("x.npy"),
            "amy",
            120.0,
            &positions.slice_move(ndarray::s![..1, .., ..]).into_dyn(),
            &identity,
        )
        .unwrap();
        assert!((clip.poses[0].rotations[20] * DVec3::Z - DVec3::Y).length() < 1e-12);
        assert!(Z_UP_TO_Y_UP
            .abs_diff_eq(DMat3::from_cols_array_2d(&[[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]), 0.0));
    }

    fn entry(key: &str, array: ArrayD<f64>) -> (String, Value) {
        let raw = array.iter().flat_map(|v| v.to_le_bytes()).collect();
        let dtype = pickle::Dtype { kind: 'f', itemsize: 8, big_endian: false };
        (
            key.to_string(),
            Value::Array(NdArray { shape: array.shape().to_vec(), dtype, fortran: false, data: ArrayData::Raw(raw) }),
        )
    }

    #[test]
    fn bad_subjects_name_the_file_and_key() {
        let path = Path::new("data/duo.npy");
        let (positions, rotations, _) = z_up_frame(3);
        let err = |entries: Vec<(String, Value)>| subjects_from_entries(path, &entries, 120.0).unwrap_err().to_string();

        let e = err(vec![entry("amy_position", positions.clone())]);
        assert!(e.contains("data/duo.npy") && e.contains("`amy_rotation`: missing"), "{e}");

        let short = rotations.slice(ndarray::s![..2, .., .., ..]).to_owned().into_dyn();
        let e = err(vec![entry("amy_position", positions.clone()), entry("amy_rotation", short)]);
        assert!(e.contains("`amy_rotation`") && e.contains("(3, 21, 3, 3)") && e.contains("got (2, 21, 3, 3)"), "{e}");

        let mut nan = positions.clone();
        nan[[1, 4, 2]] = f64::NAN;
        let e = err(vec![entry("amy_position", nan), entry("amy_rotation", rotations.clone())]);
        assert!(e.contains("data/duo.npy") && e.contains("subject `amy`") && e.contains("joint 4"), "{e}");

        let e = err(vec![("amy_position".into(), Value::Str("oops".into())), entry("amy_rotation", rotations.clone())]);
        assert!(e.contains("`amy_position`") && e.contains("got str"), "{e}");

        let e = err(vec![entry("notes", positions.clone())]);
        assert!(e.contains("no subject"), "{e}");
    }

    #[test]
    fn files_that_are_not_duobox_name_the_file() {
        let plain = {
            let mut bytes = Vec::new();
            ndarray_npy::WriteNpyExt::write_npy(&ArrayD::<f32>::zeros(vec![2, 21, 3]), &mut bytes).unwrap();
            bytes
        };
        let (_dir, path) = write_temp("plain.npy", &plain);
        let e = read_duobox(&path, DUOBOX_FPS).unwrap_err().to_string();
        assert!(e.contains("plain.npy") && e.contains("'<f4'"), "{e}");

        let (_dir, path) = write_temp("garbage.npy", b"not numpy at all");
        assert!(read_duobox(&path, DUOBOX_FPS).unwrap_err().to_string().contains("garbage.npy"));

        let truncated = &EMPTY_SUBJECTS_NPY[..EMPTY_SUBJECTS_NPY.len() - 10];
        let (_dir, path) = write_temp("cut.npy", truncated);
        let e = read_duobox(&path, DUOBOX_FPS).unwrap_err().to_string();
        assert!(e.contains("cut.npy") && e.contains("pickle"), "{e}");

        let e = read_duobox("/nonexistent/duo.npy", DUOBOX_FPS).unwrap_err().to_string();
        assert!(e.contains("/nonexistent/duo.npy"), "{e}");
        let (_dir, path) = write_temp("ok.npy", EMPTY_SUBJECTS_NPY);
        assert!(read_duobox(&path, 0.0).is_err());
    }

    #[test]
    fn a_bout_needs_exactly_two_subjects() {
        let (positions, rotations, _) = z_up_frame(2);
        let entries = vec![entry("solo_position", positions), entry("solo_rotation", rotations)];
        let subjects = subjects_from_entries(Path::new("solo.npy"), &entries, 120.0).unwrap();
        let file = DuoBoxFile { path: "solo.npy".into(), subjects };
        let e = file.into_bout().unwrap_err().to_string();
        assert!(e.contains("solo.npy") && e.contains("2 subjects"), "{e}");
    }
}
