//! Detection on a bout as its file stores it. With physics `resolve` the hits and blocks that score are
//! found on the proposed poses, before the correction moves them; the file holds the corrected poses.
//! [`StoredDetector`] runs a second, detect-only pipeline over the poses exactly as the bout `.npz` keeps them
//! (float32) from the file's first frame, with the body models built from that frame, which is what
//! `ringside physics FILE --mode detect` does when it reads the file: its annotations (`stored_*` keys)
//! describe the stored motion and re-detecting the file reproduces them exactly.

use std::collections::BTreeMap;
use std::sync::Arc;

use ndarray::ArrayD;
use ringside_motion::Pose;

use crate::annotations::Annotations;
use crate::correction::Mode;
use crate::error::PhysicsError;
use crate::pipeline::{Physics, PhysicsConfig};
use crate::BodyModel;

/// The annotations of the stored motion kept in a bout file, each under `stored_<key>`.
pub const STORED_KEYS: [&str; 4] = ["contacts", "hits", "blocks", "penetration_before"];

/// A pose as a bout `.npz` stores it: every number rounded to float32.
pub fn as_stored(p: &Pose) -> Pose {
    let mut q = *p;
    for j in 0..q.positions.len() {
        q.positions[j] = q.positions[j].as_vec3().as_dvec3();
        let c = q.rotations[j].to_cols_array().map(|v| v as f32 as f64);
        q.rotations[j] = glam::DMat3::from_cols_array(&c);
    }
    q
}

/// Detect-only physics over the stored poses, frame by frame from the file's first frame.
pub struct StoredDetector {
    physics: Physics,
    annotations: Annotations,
    frame: usize,
    dt_s: f64,
}

impl StoredDetector {
    /// Starts on the file's first frame (detected at once); `fps` is the file's rate. `simulated`: the
    /// bout runs mode `dynamic`, whose gloves touch within the contact margin
    /// ([`PhysicsConfig::touch_within_margin`]).
    pub fn new(first: &[Pose; 2], fps: f64, simulated: bool) -> Result<StoredDetector, PhysicsError> {
        let first = [as_stored(&first[0]), as_stored(&first[1])];
        let models = [Arc::new(BodyModel::from_pose(&first[0])), Arc::new(BodyModel::from_pose(&first[1]))];
        let physics = Physics::new(models[0].clone(), models[1].clone(), PhysicsConfig { mode: Mode::Detect, touch_within_margin: simulated, ..PhysicsConfig::default() })?;
        let mut d = StoredDetector { physics, annotations: Annotations::default(), frame: 0, dt_s: 1.0 / fps };
        d.push(&first)?;
        Ok(d)
    }

    /// The next stored frame.
    pub fn push(&mut self, poses: &[Pose; 2]) -> Result<(), PhysicsError> {
        let mut q = [as_stored(&poses[0]), as_stored(&poses[1])];
        let r = self.physics.step(&mut q, self.dt_s)?;
        self.annotations.push(self.frame, r);
        self.frame += 1;
        Ok(())
    }

    /// The `stored_*` arrays (rows from the file's frame 0).
    pub fn arrays(&self) -> BTreeMap<String, ArrayD<f32>> {
        let (floats, _) = self.annotations.clone().into_arrays();
        floats.into_iter().filter(|(k, _)| STORED_KEYS.contains(&k.as_str())).map(|(k, v)| (format!("stored_{k}"), v)).collect()
    }
}
