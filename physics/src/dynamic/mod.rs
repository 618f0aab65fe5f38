//! Dynamic physics (mode `dynamic`): each fighter is an articulated body with mass, its joints driven by
//! PD motors towards the controller's pose, its root held by a capped residual force, on a floor inside
//! the ropes. What the simulation does is the frame's pose.
//!
//! [`params`] (rates, gains, assist, falls) → [`articulation`] (links, masses, soles) → `control` (the
//! laws both engines share: targets, static torques, the residual, falls) → [`world`] (the Rapier bodies
//! and joints, one frame's step) → [`impacts`] (the physics of each hit) → [`summary`] (a bout's assist,
//! tracking, falls and impact table, from its annotation arrays). The cross-check engine (feature
//! `mujoco`): [`mjcf`] (the same bodies as MuJoCo's model) → `mujoco_world` (MuJoCo's step) → `engines`
//! (one bout in both, compared).

pub mod articulation;
pub mod mjcf;
#[cfg(feature = "mujoco")]
pub mod mujoco_world;
#[cfg(feature = "mujoco")]
pub mod engines;
mod control;
pub mod impacts;
pub mod params;
pub mod summary;
pub mod world;

pub use params::{DynamicParams, Gains, JointGroup, GLOVE_10OZ_KG, GRAVITY_MPS2};
pub use impacts::{HitImpact, ImpactTracker, IMPACT_WINDOW_FRAMES, OLYMPIC_PUNCHES};
pub use summary::{summarize, summarize_bout, DynamicSummary, MeasureStats};
pub use world::{DynamicFrame, DynamicWorld, PairImpulse};

/// What a bout needs of an engine's simulated bodies: the Rapier world, or MuJoCo's to cross-check it.
pub trait SimulatedBodies {
    /// Simulates one frame of `dt_s` seconds towards `targets` and writes the simulated poses into `out`.
    fn step(&mut self, targets: &[ringside_motion::Pose; 2], dt_s: f64, out: &mut [ringside_motion::Pose; 2]) -> crate::error::Result<&DynamicFrame>;
    /// Each fighter's simulated mass, kg (body and gloves).
    fn mass_kg(&self) -> [f64; 2];
    /// Each fighter's glove speeds (left, right), m/s.
    fn glove_speeds_mps(&self) -> [[f64; 2]; 2];
}

macro_rules! simulated_bodies {
    ($t:ty) => {
        impl SimulatedBodies for $t {
            fn step(&mut self, targets: &[ringside_motion::Pose; 2], dt_s: f64, out: &mut [ringside_motion::Pose; 2]) -> crate::error::Result<&DynamicFrame> {
                <$t>::step(self, targets, dt_s, out)
            }
            fn mass_kg(&self) -> [f64; 2] {
                <$t>::mass_kg(self)
            }
            fn glove_speeds_mps(&self) -> [[f64; 2]; 2] {
                <$t>::glove_speeds_mps(self)
            }
        }
    };
}
simulated_bodies!(DynamicWorld);
#[cfg(feature = "mujoco")]
simulated_bodies!(mujoco_world::MujocoDynamicWorld);
