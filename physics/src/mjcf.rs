//! The MJCF (MuJoCo model) of a bout, generated from the same body models as the Rapier world, from the
//! readable template `assets/mjcf/bout.xml`.

use std::fmt::Write;

use glam::{DMat3, DVec3};
use ringside_motion::kinematics::forward_kinematics;
use ringside_motion::{Pose, J};

use crate::body::{BodyModel, N_CAPSULES};

/// The template, with `{{RED}}`, `{{BLUE}}` and `{{RING_HALF_SIDE}}` placeholders.
pub const TEMPLATE: &str = include_str!("../../assets/mjcf/bout.xml");

/// Fighter names used for body and geom names (`red_c3` is capsule 3 of fighter 0).
pub const FIGHTERS: [&str; 2] = ["red", "blue"];

/// Geom id of the first capsule: the floor is geom 0, then fighter 0's capsules, then fighter 1's.
pub const FIRST_CAPSULE_GEOM: usize = 1;

/// Capsule half-length in the skeleton's rest pose; the cross-check sets each frame's own.
fn half_length(model: &BodyModel, rest: &Pose, capsule: usize) -> f64 {
    (0.5 * model.segment(capsule, rest).length()).max(1e-3)
}

/// The bodies of one fighter: one free body and one capsule geom per capsule, in capsule order.
fn fighter_bodies(model: &BodyModel, fighter: usize) -> String {
    let name = FIGHTERS[fighter];
    let (contype, conaffinity) = if fighter == 0 { (1, 2) } else { (2, 1) };
    let rgba = if fighter == 0 { "0.8 0.2 0.2 1" } else { "0.2 0.3 0.8 1" };
    let rest = forward_kinematics(&model.skeleton, DVec3::ZERO, &[DMat3::IDENTITY; J]);
    let mut out = String::new();
    for c in 0..N_CAPSULES {
        let part = model.part(c).name();
        let _ = writeln!(
            out,
            "    <body name=\"{name}_c{c}\"><freejoint/><geom name=\"{name}_{part}_{c}\" type=\"capsule\" \
             size=\"{:.6} {:.6}\" contype=\"{contype}\" conaffinity=\"{conaffinity}\" rgba=\"{rgba}\"/></body>",
            model.radius(c),
            half_length(model, &rest, c)
        );
    }
    out
}

/// The MJCF text of a bout between two body models in a square ring of `ring_half_side_m`.
pub fn bout_mjcf(models: [&BodyModel; 2], ring_half_side_m: f64) -> String {
    TEMPLATE
        .replace("{{RING_HALF_SIDE}}", &format!("{ring_half_side_m:.4}"))
        .replace("{{RED}}", &fighter_bodies(models[0], 0))
        .replace("{{BLUE}}", &fighter_bodies(models[1], 1))
}

/// (fighter, capsule) of a geom id of [`bout_mjcf`]'s model; `None` for the floor.
pub fn capsule_of_geom(geom: usize) -> Option<(usize, usize)> {
    let k = geom.checked_sub(FIRST_CAPSULE_GEOM)?;
    (k < 2 * N_CAPSULES).then(|| (k / N_CAPSULES, k % N_CAPSULES))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic;

    #[test]
    fn the_model_has_one_capsule_body_per_capsule_in_order() {
        let skel = synthetic::test_skeleton();
        let model = BodyModel::new(&skel);
        let xml = bout_mjcf([&model, &model], 2.45);
        assert!(!xml.contains("{{"), "a placeholder was left");
        assert_eq!(xml.matches("type=\"capsule\"").count(), 2 * N_CAPSULES);
        assert_eq!(xml.matches("<freejoint/>").count(), 2 * N_CAPSULES);
        let first_blue = xml.find("blue_c0").unwrap();
        assert!(xml.find(&format!("red_c{}", N_CAPSULES - 1)).unwrap() < first_blue);
        assert_eq!(capsule_of_geom(0), None);
        assert_eq!(capsule_of_geom(1), Some((0, 0)));
        assert_eq!(capsule_of_geom(1 + N_CAPSULES), Some((1, 0)));
        assert_eq!(capsule_of_geom(1 + 2 * N_CAPSULES), None);
    }
}
