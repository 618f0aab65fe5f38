//! Synthetic sparring: a scripted two-fighter boxing generator built on the real capture
//! (`assets/mocap/Boxing_Toes.bvh`), and the scripted boxer that drives it.
//!
//! - [`labels`]: action labels and the reviewed cut-point file `assets/mocap/Boxing_Toes.labels.json`;
//! - [`library`]: clips cut from the capture and its left-right mirror, at 30 fps, root-relative;
//! - [`synthesis`]: playing clips along a root steered to face the opponent, cross-fades (0.23 s into
//!   reactions, 0.3 s otherwise: the capture's clips are short, and shorter fades put the jitter above 1.5x
//!   the capture's), procedural block/slip/duck, two-bone IK aiming of punches (with a lean when the target
//!   is out of reach), foot locking;
//! - [`boxer`]: the behaviour state machine and its [`boxer::Style`];
//! - [`scripted`]: the per-frame stages of one boxer, and [`scripted::ScriptedFighter`], the scripted boxer
//!   as a step-wise controller of the coupled environment (reacting to the opponent's corrected pose,
//!   whatever drives it);
//! - [`generator`]: a bout of N seconds, deterministic by seed, and its bout `.npz`;
//! - [`stats`]: the figures of the issue (RO, FS, jitter, ring, distance, reactions, hits);
//! - [`set`]: N bouts written with a `manifest.json`.
//!
//! Both fighters of a bout share a stance (drawn per bout: the capture's southpaw or its mirror, orthodox):
//! the capture's punches leave the root frame about 50° to the side, so an orthodox-against-southpaw pair
//! would stand turned by twice that relative to each other and fail RO (spec §6.3).
//!
//! Contacts (hit, block or miss) are decided by the physics crate's capsule bodies and `HitDetector` by
//! default, or by a geometric fist-versus-target test ([`generator::ContactModel`]).
//!
//! The acceptance figures of the issue are printed by
//! `ringside synth --bouts 20 --seconds 60 --seed 0 --out out/sparring --stats`.

pub mod boxer;
pub mod generator;
pub mod labels;
pub mod library;
pub mod scripted;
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
pub use scripted::{Cues, ScriptedFighter};
