//! Dynamic physics (mode `dynamic`): each fighter is an articulated body with mass, its joints driven by
//! PD motors towards the controller's pose, its root held by a capped residual force, on a floor inside
//! the ropes. What the simulation does is the frame's pose.
//!
//! [`params`] (rates, gains, assist, falls) → [`articulation`] (links, masses, soles) → [`world`] (the
//! Rapier bodies and joints, one frame's step) → [`impacts`] (the physics of each hit) → [`summary`] (a
//! bout's assist, tracking, falls and impact table, from its annotation arrays).

pub mod articulation;
pub mod impacts;
pub mod params;
pub mod summary;
pub mod world;

pub use params::{DynamicParams, Gains, JointGroup, GLOVE_10OZ_KG, GRAVITY_MPS2};
pub use impacts::{HitImpact, ImpactTracker, IMPACT_WINDOW_FRAMES, OLYMPIC_PUNCHES};
pub use summary::{summarize, summarize_bout, DynamicSummary, MeasureStats};
pub use world::{DynamicFrame, DynamicWorld, PairImpulse};
