//! Per-dimension normalisation statistics (spec §2.6): mean and unbiased std over all training frames,
//! saved as a (2, C) `.npy` (row 0 mean, row 1 std); a std below 1e-4 is replaced by 1 when used.

use std::path::Path;

use ndarray::Array2;
use ndarray_npy::{read_npy, WriteNpyExt};

use crate::error::MotionError;

/// Standard deviations below this are treated as 1 (constant dimensions such as the Hips' x and z).
pub const MIN_STD: f32 = 1e-4;

/// Per-dimension normalisation statistics: `(x - mean) / std` and back.
#[derive(Clone, Debug, PartialEq)]
pub struct Normalizer {
    /// Mean of each dimension over the training frames.
    pub mean: Vec<f32>,
    /// Already floored: entries below [`MIN_STD`] are 1.
    pub std: Vec<f32>,
}

impl Normalizer {
    /// Fits the statistics to rows of equal length (at least two rows).
    pub fn fit<R: AsRef<[f32]>>(rows: &[R]) -> Result<Normalizer, MotionError> {
        let invalid = |reason: String| MotionError::Invalid { what: "normalisation statistics".into(), reason };
        if rows.len() < 2 {
            return Err(invalid(format!("need at least 2 rows, got {}", rows.len())));
        }
        let c = rows[0].as_ref().len();
        let mut sum = vec![0f64; c];
        for (i, r) in rows.iter().enumerate() {
            let r = r.as_ref();
            if r.len() != c {
                return Err(invalid(format!("row {i} has {} values, expected {c}", r.len())));
            }
            for (s, x) in sum.iter_mut().zip(r) {
                if !x.is_finite() {
                    return Err(invalid(format!("row {i} holds a NaN or infinite value")));
                }
                *s += *x as f64;
            }
        }
        let n = rows.len() as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let mut var = vec![0f64; c];
        for r in rows {
            for ((v, x), m) in var.iter_mut().zip(r.as_ref()).zip(&mean) {
                let d = *x as f64 - m;
                *v += d * d;
            }
        }
        let std = var.iter().map(|v| (v / (n - 1.0)).sqrt() as f32).collect();
        Ok(Normalizer::from_raw(mean.iter().map(|m| *m as f32).collect(), std))
    }

    /// Builds from raw statistics, applying the std floor.
    pub fn from_raw(mean: Vec<f32>, std: Vec<f32>) -> Normalizer {
        let std = std.into_iter().map(|s| if s < MIN_STD { 1.0 } else { s }).collect();
        Normalizer { mean, std }
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Normalises `x` in place: `(x - mean) / std`.
    pub fn normalize(&self, x: &mut [f32]) {
        for ((v, m), s) in x.iter_mut().zip(&self.mean).zip(&self.std) {
            *v = (*v - m) / s;
        }
    }

    /// Undoes [`Normalizer::normalize`] in place: `x * std + mean`.
    pub fn denormalize(&self, x: &mut [f32]) {
        for ((v, m), s) in x.iter_mut().zip(&self.mean).zip(&self.std) {
            *v = *v * s + m;
        }
    }

    /// Saves as a (2, C) float32 `.npy`, written to a temporary name and renamed.
    pub fn save(&self, path: &Path) -> Result<(), MotionError> {
        let c = self.dim();
        let mut a = Array2::<f32>::zeros((2, c));
        for i in 0..c {
            a[[0, i]] = self.mean[i];
            a[[1, i]] = self.std[i];
        }
        let mut bytes = Vec::new();
        a.write_npy(&mut bytes).map_err(|e| MotionError::field(path, "statistics", e.to_string()))?;
        crate::formats::atomic_write::write_file_atomically(path, &bytes)
    }

    /// Loads a (2, C) `.npy` of mean and std, checking the dimension if one is expected.
    pub fn load(path: &Path, expected_dim: Option<usize>) -> Result<Normalizer, MotionError> {
        if !path.exists() {
            return Err(MotionError::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")));
        }
        let a: Array2<f32> = read_npy(path).map_err(|e| MotionError::field(path, "statistics", e.to_string()))?;
        let (rows, c) = a.dim();
        if rows != 2 {
            return Err(MotionError::field(path, "statistics", format!("expected shape (2, C), got ({rows}, {c})")));
        }
        if let Some(d) = expected_dim {
            if d != c {
                return Err(MotionError::field(path, "statistics", format!("expected {d} dimensions, got {c}")));
            }
        }
        if a.iter().any(|x| !x.is_finite()) {
            return Err(MotionError::field(path, "statistics", "holds NaN or infinite values"));
        }
        Ok(Normalizer::from_raw(a.row(0).to_vec(), a.row(1).to_vec()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_uses_unbiased_std_and_floors_constant_dims() {
        let rows = vec![vec![1.0f32, 5.0], vec![3.0, 5.0]];
        let n = Normalizer::fit(&rows).unwrap();
        assert_eq!(n.mean, vec![2.0, 5.0]);
        assert!((n.std[0] - 2f32.sqrt()).abs() < 1e-6);
        assert_eq!(n.std[1], 1.0);
        let mut x = vec![3.0f32, 6.0];
        n.normalize(&mut x);
        assert!((x[0] - 1.0 / 2f32.sqrt()).abs() < 1e-6 && x[1] == 1.0);
        n.denormalize(&mut x);
        assert!((x[0] - 3.0).abs() < 1e-6 && (x[1] - 6.0).abs() < 1e-6);
    }

    #[test]
    fn save_load_round_trip_and_errors() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("stats.npy");
        let n = Normalizer::from_raw(vec![0.5, -1.0, 2.0], vec![1.5, 0.0, 3.0]);
        n.save(&p).unwrap();
        assert_eq!(Normalizer::load(&p, Some(3)).unwrap(), n);
        let e = Normalizer::load(&p, Some(256)).unwrap_err().to_string();
        assert!(e.contains("stats.npy") && e.contains("expected 256"), "{e}");
        let e = Normalizer::load(&dir.path().join("missing.npy"), None).unwrap_err().to_string();
        assert!(e.contains("missing.npy"), "{e}");
        assert!(Normalizer::fit(&[vec![1.0f32]]).is_err());
    }
}
