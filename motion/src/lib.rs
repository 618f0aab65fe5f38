//! ringside-motion: the 21-joint skeleton, poses and clips, forward kinematics, the character root frame,
//! 6D rotations, the policy features of Ready-to-React (Eq. 2, 3, 5 and sparse control) and their inverse,
//! resampling, retargeting, file formats (BVH, DuoBox `.npy`, bout `.npz`) and the motion-quality metrics.
//!
//! Units: metres, seconds, radians; Y-up, right-handed, ground at y = 0. Characters face +Z in their root frame.

#![warn(missing_docs)]

pub mod assets;
pub mod error;
pub mod features;
pub mod formats;
pub mod kinematics;
pub mod looping;
pub mod metrics;
pub mod normalize;
pub mod pose;
pub mod reconstruct;
pub mod resample;
pub mod root;
pub mod rigid;
pub mod rotation;
pub mod skeleton;
#[cfg(test)]
pub(crate) mod test_poses;

pub use error::{MotionError, Result};
pub use pose::{Clip, Pose};
pub use root::RootFrame;
pub use skeleton::{Skeleton, J};
