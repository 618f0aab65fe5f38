//! Where bouts start: the bundled real capture at 30 fps, the action statistics fitted to it, and the
//! placement of two fighters facing each other.

use std::path::{Path, PathBuf};
use std::sync::{Arc, OnceLock};

use glam::{DMat3, DVec3};
use ringside_motion::features::agent_series;
use ringside_motion::formats::bvh::{Bvh, Unit, UpAxis};
use ringside_motion::formats::retarget::{bvh_to_clip, JointMap};
use ringside_motion::normalize::Normalizer;
use ringside_motion::resample::resample;
use ringside_motion::root::root_frame;
use ringside_motion::{Clip, Pose};

/// The bundled capture, relative to the assets folder (found by [`ringside_motion::assets`]).
pub const CAPTURE: &str = ringside_motion::assets::CAPTURE;

/// The capture's boxing before the knockdown (assets/mocap/Boxing_Toes.labels.json: "down" starts at
/// frame 2262 of 100 fps), in 30 fps frames: replays start and loop inside it, so a replayed fighter does not
/// go down every 30 seconds.
pub const STANDING_FRAMES_30FPS: usize = 2230 * 30 / 100;

/// What every bout of a process shares: the capture at 30 fps (and its mirror) and the statistics that
/// normalise `pose` actions (mean and std of the capture's Eq. 2 features).
#[derive(Debug)]
pub struct Assets {
    /// The bundled capture, as a clip.
    pub capture: Arc<Clip>,
    /// The capture mirrored left to right (the other stance).
    pub mirror: Arc<Clip>,
    /// Mean and standard deviation of the capture's agent features, for `pose` actions.
    pub action_stats: Normalizer,
}

fn capture_path() -> Result<PathBuf, String> {
    ringside_motion::assets::path(CAPTURE)
}

impl Assets {
    /// Loads a capture BVH (with a built-in joint map) as the assets.
    pub fn load(path: &Path) -> Result<Assets, String> {
        let bvh = Bvh::read(path).map_err(|e| e.to_string())?;
        let map = JointMap::detect(&bvh).ok_or_else(|| format!("{}: no built-in joint map fits", path.display()))?;
        let clip = bvh_to_clip(&bvh, &map, Unit::guess(&bvh), UpAxis::Y).map_err(|e| e.to_string())?;
        let capture = resample(&clip, 30.0, 0.0).map_err(|e| e.to_string())?;
        let mirror = Clip::new(capture.fps, capture.poses.iter().map(Pose::mirrored).collect());
        let action_stats = Normalizer::fit(&agent_series(&capture.poses, capture.fps)).map_err(|e| e.to_string())?;
        Ok(Assets { capture: Arc::new(capture), mirror: Arc::new(mirror), action_stats })
    }

    /// The bundled assets, loaded once per process.
    pub fn bundled() -> Result<Arc<Assets>, String> {
        static CELL: OnceLock<Result<Arc<Assets>, String>> = OnceLock::new();
        CELL.get_or_init(|| Assets::load(&capture_path()?).map(Arc::new)).clone()
    }
}

/// A rigid motion of the ground plane: a yaw about +Y then a translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The yaw, about +Y.
    pub rotation: DMat3,
    /// The translation on the ground, metres.
    pub translation: DVec3,
}

impl Placement {
    /// The placement that puts `pose`'s root at `at` (on the ground) facing the yaw `yaw` (radians).
    pub fn putting(pose: &Pose, at: DVec3, yaw: f64) -> Placement {
        let r = root_frame(pose);
        let rotation = DMat3::from_rotation_y(yaw) * r.rotation.transpose();
        Placement { rotation, translation: DVec3::new(at.x, 0.0, at.z) - rotation * r.position }
    }

    /// `pose` placed by this motion.
    pub fn apply(&self, pose: &Pose) -> Pose {
        pose.rotated(&self.rotation).translated(self.translation)
    }
}
