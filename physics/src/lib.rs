//! ringside-physics: the capsule body model of a fighter, the Rapier contact world, cross-fighter contacts,
//! penetration, hits and blocks, correction of poses, the paper's penetration volume and contact-impact
//! analysis, and the MuJoCo cross-check (cargo feature `mujoco`).
//!
//! Units: metres, seconds, kilograms. Poses come from ringside-motion (global, Y-up).
//!
//! Stages, one file each: [`body`] (capsules, radii, masses) → [`world`] (Rapier contacts) → [`contacts`]
//! (penetration, floor, ring) → [`hits`] (hits and blocks) → [`correction`] (IK, root separation,
//! push-back) → [`pipeline`] ([`Physics::step`], one frame of a bout). [`bench`](mod@bench) times detect and resolve.

#![warn(missing_docs)]

pub mod annotations;
pub mod bench;
pub mod body;
pub mod carry;
pub mod contacts;
pub mod correction;
pub mod crosscheck;
pub mod dynamic;
pub mod error;
pub mod hits;
pub mod impact;
pub mod mjcf;
#[cfg(feature = "mujoco")]
pub mod mujoco;
pub mod pipeline;
mod polytope; // convex polytope clipping for prisms and volume (private)
pub mod prisms;
pub mod ropes;
pub mod stored;
pub mod synthetic;
pub mod volume;
pub mod world;

pub use body::{BodyModel, BodyPart, Hand, Region, Segment, N_CAPSULES};
pub use contacts::{PenetrationSummary, Ring};
pub use correction::Mode;
pub use error::PhysicsError;
pub use hits::{defender_of, Block, Hit, HitDetector};
pub use pipeline::{FrameReport, Physics, PhysicsConfig};
pub use world::{Contact, ContactWorld};
