//! The articulated body of one fighter: which skeleton joints are rigid links, which capsules each link
//! carries, the link masses, and the sole that a standing body needs.
//!
//! Every skeleton joint but the two toe bases is a link (19): a link's frame is its joint's position and
//! global rotation, and it carries the capsules that start at its joint (a bone capsule `parent → child`
//! rides on `parent`; the head and the gloves on their joint). The toe bases carry no capsule and no
//! joint: the foot capsule runs from the ankle to the toe base on the ankle's link. Each non-root link
//! hangs from its parent by a ball joint at its joint's position; the root (Hips) is free.
//!
//! Masses are the capsules' de Leva shares ([`crate::body`]) summed per link, plus a glove on each hand.
//! A capsule's inertia is that of a solid capsule of its mass (Rapier computes it from the collider).
//!
//! # Soles
//! The foot capsule has no heel: a body standing on it stands on the balls of its feet with its centre of
//! mass behind them. Each foot link therefore also carries a sole, a capsule from under the heel to under
//! the toe base whose bottom is the floor in the bout's first frame. The soles, not the foot capsules, meet
//! the floor (a capture's toe base sits about as high as the foot capsule's radius, so the capsule would
//! lift the body off its target); they add no mass.

use glam::DVec3;
use ringside_motion::skeleton::{parent, TOES};
use ringside_motion::Pose;

use crate::body::{BodyModel, Placement, HAND_CAPSULES, N_CAPSULES};

/// Number of rigid links of one fighter.
pub const N_LINKS: usize = 19;

/// The skeleton joint of each link, parents before children (link 0 is the root, Hips).
pub const LINK_JOINTS: [usize; N_LINKS] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 17, 18, 19];

/// Radius of the sole capsule, metres.
pub const SOLE_RADIUS_M: f64 = 0.02;
/// How far the heel reaches behind the ankle, metres.
pub const HEEL_BEHIND_ANKLE_M: f64 = 0.05;

/// The link of skeleton joint `j`; `None` for the toe bases.
pub fn link_of_joint(j: usize) -> Option<usize> {
    LINK_JOINTS.iter().position(|&k| k == j)
}

/// The skeleton joint whose link carries capsule `i`.
pub fn capsule_joint(model: &BodyModel, i: usize) -> usize {
    match model.capsule(i).placement {
        Placement::Bone { parent, .. } => parent,
        Placement::EndEffector { joint, .. } => joint,
    }
}

/// A capsule in its link's frame: endpoints, metres.
pub fn capsule_in_link(model: &BodyModel, i: usize) -> (DVec3, DVec3) {
    match model.capsule(i).placement {
        Placement::Bone { child, .. } => (DVec3::ZERO, model.skeleton.offsets[child]),
        Placement::EndEffector { axis_local, from_m, to_m, .. } => (axis_local * from_m, axis_local * to_m),
    }
}

/// Mass of capsule `i` in the simulated body, kg: its share of the body mass, and the glove on a glove
/// capsule.
pub fn capsule_mass_kg(model: &BodyModel, i: usize, glove_mass_kg: f64) -> f64 {
    model.capsule(i).mass_kg + if HAND_CAPSULES.contains(&i) { glove_mass_kg } else { 0.0 }
}

/// Mass of each link, kg: the masses of the capsules it carries.
pub fn link_masses(model: &BodyModel, glove_mass_kg: f64) -> [f64; N_LINKS] {
    let mut m = [0.0; N_LINKS];
    for i in 0..N_CAPSULES {
        let link = link_of_joint(capsule_joint(model, i)).expect("every capsule rides on a link");
        m[link] += capsule_mass_kg(model, i, glove_mass_kg);
    }
    m
}

/// The link's parent link; `None` for the root.
pub fn parent_link(link: usize) -> Option<usize> {
    parent(LINK_JOINTS[link]).map(|p| link_of_joint(p).expect("a link's parent joint is a link"))
}

/// Each foot's sole in its ankle link's frame (left, right): heel and toe ends, metres. `first` is the
/// bout's first (rigid) pose: the sole lies where that pose's foot capsule meets the floor (y = 0).
pub fn soles(first: &Pose) -> [(DVec3, DVec3); 2] {
    let mut out = [(DVec3::ZERO, DVec3::ZERO); 2];
    for (side, &toe) in TOES.iter().enumerate() {
        let ankle = parent(toe).expect("a toe base has a parent");
        let (pa, pt) = (first.positions[ankle], first.positions[toe]);
        // The sole's bottom is the floor (the first frame stands), unless the ankle is so high or low that
        // the foot cannot be flat on it there.
        let bottom = 0.0f64.clamp(pa.y - 0.15, pa.y - 0.04);
        let y = bottom + SOLE_RADIUS_M;
        let forward = DVec3::new(pt.x - pa.x, 0.0, pt.z - pa.z).try_normalize().unwrap_or(DVec3::Z);
        let heel = DVec3::new(pa.x, y, pa.z) - forward * HEEL_BEHIND_ANKLE_M;
        let toe_end = DVec3::new(pt.x, y, pt.z);
        let inv = first.rotations[ankle].transpose();
        out[side] = (inv * (heel - pa), inv * (toe_end - pa));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::test_skeleton;

    #[test]
    fn the_links_carry_the_whole_body_and_the_gloves() {
        let model = BodyModel::new(&test_skeleton());
        let m = link_masses(&model, 0.283);
        assert!((m.iter().sum::<f64>() - (75.0 + 2.0 * 0.283)).abs() < 1e-9, "{m:?}");
        // Each hand link is the de Leva hand (0.61 %) and its glove.
        for hand in ringside_motion::skeleton::HANDS {
            let l = link_of_joint(hand).unwrap();
            assert!((m[l] - (0.0061 * 75.0 + 0.283)).abs() < 1e-9, "{}", m[l]);
        }
        assert!(m.iter().all(|&x| x > 0.0), "a link without mass: {m:?}");
        // The toe bases have no link; every other joint has one, after its parent's.
        for &t in &TOES {
            assert_eq!(link_of_joint(t), None);
        }
        for l in 1..N_LINKS {
            assert!(parent_link(l).unwrap() < l);
        }
    }
}
