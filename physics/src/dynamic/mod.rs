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

/// The joint-limit tests of both engines: two test fighters in guard 2 m apart, facing, and the default
/// settings with the neck group's limit at `neck_limit_rad`.
#[cfg(test)]
pub(crate) fn guards_with_neck_limit(neck_limit_rad: f64) -> ([std::sync::Arc<crate::body::BodyModel>; 2], DynamicParams, [ringside_motion::Pose; 2]) {
    use crate::synthetic;
    let skel = synthetic::test_skeleton();
    let model = std::sync::Arc::new(crate::body::BodyModel::new(&skel));
    let pose = [
        synthetic::guard_pose(&skel, glam::DVec3::new(-1.0, 0.95, 0.0), 0.0),
        synthetic::guard_pose(&skel, glam::DVec3::new(1.0, 0.95, 0.0), std::f64::consts::PI),
    ];
    let mut params = DynamicParams::default();
    params.gains[JointGroup::Neck.index()].limit_rad = neck_limit_rad;
    ([model.clone(), model], params, pose)
}

/// The largest of `angle` (rad) read after every physics step of half a second holding `pose`.
#[cfg(test)]
pub(crate) fn widest_in_half_a_second<W: SimulatedBodies>(world: &mut W, pose: &[ringside_motion::Pose; 2], rate_hz: f64, angle: impl Fn(&W) -> f64) -> f64 {
    let mut out = *pose;
    let mut widest = 0.0f64;
    for _ in 0..(0.5 * rate_hz) as usize {
        world.step(pose, 1.0 / rate_hz, &mut out).unwrap();
        widest = widest.max(angle(world));
    }
    widest
}

/// `neck_swing(limit_rad)`, the widest swing of a struck neck, passes a free neck far beyond 1 rad and
/// stops a limited one at its limit, give or take the softness of the limit's constraint.
#[cfg(test)]
pub(crate) fn assert_the_neck_limit_holds(neck_swing: impl Fn(f64) -> f64) {
    let free = neck_swing(std::f64::consts::PI);
    let limited = neck_swing(0.6);
    assert!(free > 1.0, "without a limit the blow swings the neck far: {free:.2} rad");
    assert!(limited < 0.6 + 0.15, "the 0.6 rad limit holds the neck: {limited:.2} rad (free {free:.2})");
}
