//! Synthetic sparring: a scripted two-fighter boxing generator built on the real capture
//! (`assets/mocap/Boxing_Toes.bvh`), and the scripted boxer that drives it.
//!
//! - [`labels`]: action labels and the reviewed cut-point file `assets/mocap/Boxing_Toes.labels.json`;
//! - [`library`]: clips cut from the capture and its left-right mirror, at 30 fps, root-relative;
//! - [`synthesis`]: playing clips along a steered root, 0.2 s cross-fades, procedural block/slip/duck,
//!   IK aiming of punches, foot locking;
//! - [`boxer`]: the behaviour state machine and its [`boxer::Style`];
//! - [`generator`]: a bout of N seconds, deterministic by seed, and its bout `.npz`;
//! - [`stats`]: the figures of the issue (RO, FS, jitter, ring, distance, reactions, hits).
//!
//! Contacts use a geometric hand-versus-target test until the physics crate's hit detection exists.

pub mod boxer;
pub mod generator;
pub mod labels;
pub mod library;
pub mod set;
pub mod stats;
pub mod synthesis;

/// Frame rate of the generated bouts (the models' rate).
pub const FPS: f64 = 30.0;
/// The ring: a square of side 4.9 m centred at the origin.
pub const RING_HALF_M: f64 = 2.45;
/// The roots of the two fighters are never closer than this.
pub const MIN_ROOT_DISTANCE_M: f64 = 0.5;

pub use boxer::{Boxer, Style};
pub use generator::{bout_seed, generate, BoutOptions, SynthBout};
pub use labels::{Action, LabelFile};
pub use library::Library;
