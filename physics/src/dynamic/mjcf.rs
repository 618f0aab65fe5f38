//! The MJCF (MuJoCo model) of a `dynamic` bout, from the readable template `assets/mjcf/dynamic.xml`: the
//! same links, capsules, masses, soles and ropes as the Rapier world ([`super::world`]), for the
//! cross-check engine (`super::mujoco_world`, cargo feature `mujoco`).

use std::fmt::Write;

use glam::DVec3;
use ringside_motion::skeleton::{parent, JOINT_NAMES, TOES};

use super::articulation::{capsule_in_link, capsule_joint, capsule_mass_kg, parent_link, LINK_JOINTS, N_LINKS, SOLE_RADIUS_M};
use super::params::{rope_walls, DynamicParams, BODY_FRICTION, CONTACT_FREQUENCY_HZ, ROPE_FRICTION, ROPE_HEIGHT_M};
use crate::body::{BodyModel, FOOT_CAPSULES, N_CAPSULES};
use crate::contacts::Ring;

/// The template, with `{{TIMESTEP}}`, `{{CONTACT_TIME_CONSTANT}}`, `{{FLOOR_FRICTION}}`, `{{ROPES}}`,
/// `{{RED}}` and `{{BLUE}}` placeholders.
pub const TEMPLATE: &str = include_str!("../../../assets/mjcf/dynamic.xml");

/// Fighter names used for body, joint and geom names (`red_l3` is link 3 of fighter 0, `red_c3` its
/// capsule 3, `red_sole0` its left sole).
pub const FIGHTERS: [&str; 2] = ["red", "blue"];

/// Contact time constant, s: the Rapier world's contact natural frequency as a time constant,
/// 1 / (2π f).
pub fn contact_time_constant_s() -> f64 {
    1.0 / (2.0 * std::f64::consts::PI * CONTACT_FREQUENCY_HZ)
}

/// MuJoCo steps per Rapier solver substep: one. The joints' stiffness is an explicit force in MuJoCo,
/// and the lightest links (a hand, 0.003 kg·m² about its wrist, at 600 N·m/rad) need steps of well
/// under 2/ω = 4.5 ms; at 240 Hz × 8 = 1920 Hz a step is 0.52 ms.
pub fn mujoco_timestep_s(params: &DynamicParams) -> f64 {
    1.0 / (params.rate_hz * params.solver_substeps as f64)
}

fn v3(v: DVec3) -> String {
    format!("{:.6} {:.6} {:.6}", v.x, v.y, v.z)
}

/// The collision bits of a fighter's capsule and sole.
fn capsule_bits(fighter: usize, capsule: usize) -> (u32, u32) {
    let (own, other) = if fighter == 0 { (1, 2) } else { (2, 1) };
    let env = if FOOT_CAPSULES.contains(&capsule) { 8 } else { 4 | 8 };
    (own, other | env)
}

/// One link's body (and, nested, its children's): its joint, capsules and sole.
fn link_body(out: &mut String, model: &BodyModel, params: &DynamicParams, fighter: usize, l: usize, sole: &[(DVec3, DVec3); 2], depth: usize) {
    let name = FIGHTERS[fighter];
    let j = LINK_JOINTS[l];
    let pad = "  ".repeat(depth + 2);
    let rgba = if fighter == 0 { "0.8 0.2 0.2 1" } else { "0.2 0.3 0.8 1" };
    let pos = if l == 0 { DVec3::ZERO } else { model.skeleton.offsets[j] };
    let _ = writeln!(out, "{pad}<body name=\"{name}_l{l}\" pos=\"{}\"><!-- {} -->", v3(pos), JOINT_NAMES[j]);
    if l == 0 {
        let _ = writeln!(out, "{pad}  <freejoint name=\"{name}_root\"/>");
    } else {
        let g = params.gains_of_link(l);
        // MuJoCo limits a ball joint's whole rotation angle: the cone the targets are clamped to. A limit
        // of half a turn or more is none.
        let range = if g.limit_rad < std::f64::consts::PI { format!(" range=\"0 {:.6}\"", g.limit_rad) } else { String::new() };
        let _ = writeln!(out, "{pad}  <joint name=\"{name}_j{l}\" type=\"ball\" damping=\"{:.6}\"{range}/>", g.kd_nms_per_rad);
    }
    for i in (0..N_CAPSULES).filter(|&i| capsule_joint(model, i) == j) {
        let (a, b) = capsule_in_link(model, i);
        let (contype, conaffinity) = capsule_bits(fighter, i);
        let _ = writeln!(
            out,
            "{pad}  <geom name=\"{name}_c{i}\" type=\"capsule\" fromto=\"{} {}\" size=\"{:.6}\" mass=\"{:.6}\" \
             friction=\"{BODY_FRICTION} 0.005 0.0001\" contype=\"{contype}\" conaffinity=\"{conaffinity}\" rgba=\"{rgba}\"/>",
            v3(a),
            v3(b),
            model.radius(i),
            capsule_mass_kg(model, i, params.glove_mass_kg)
        );
    }
    if let Some(side) = TOES.iter().position(|&t| parent(t) == Some(j)) {
        let (heel, toe) = sole[side];
        let _ = writeln!(
            out,
            "{pad}  <geom name=\"{name}_sole{side}\" type=\"capsule\" fromto=\"{} {}\" size=\"{SOLE_RADIUS_M}\" density=\"0\" \
             friction=\"{} 0.005 0.0001\" contype=\"0\" conaffinity=\"4\" rgba=\"0.1 0.1 0.1 1\"/>",
            v3(heel),
            v3(toe),
            params.floor_friction
        );
    }
    for child in (1..N_LINKS).filter(|&c| parent_link(c) == Some(l)) {
        link_body(out, model, params, fighter, child, sole, depth + 1);
    }
    let _ = writeln!(out, "{pad}</body>");
}

/// The MJCF text of a dynamic bout: the two body models with their soles (`articulation::soles` of each
/// fighter's first target: heel and toe ends in the ankle link's frame), under `params`, in `ring`.
pub fn dynamic_mjcf(models: [&BodyModel; 2], sole_ends: [&[(DVec3, DVec3); 2]; 2], params: &DynamicParams, ring: &Ring) -> String {
    let mut fighters = [String::new(), String::new()];
    for f in 0..2 {
        link_body(&mut fighters[f], models[f], params, f, 0, sole_ends[f], 0);
    }
    let mut ropes = String::new();
    for (k, (x, z, hx, hz)) in rope_walls(ring.half_side_m).into_iter().enumerate() {
        let half_h = ROPE_HEIGHT_M / 2.0;
        let _ = writeln!(
            ropes,
            "    <geom name=\"rope{k}\" type=\"box\" pos=\"{x:.4} {half_h:.4} {z:.4}\" size=\"{hx:.4} {half_h:.4} {hz:.4}\" \
             friction=\"{ROPE_FRICTION} 0.005 0.0001\" contype=\"8\" conaffinity=\"0\" rgba=\"0.9 0.9 0.9 0.3\"/>"
        );
    }
    TEMPLATE
        .replace("{{TIMESTEP}}", &format!("{:.9}", mujoco_timestep_s(params)))
        .replace("{{CONTACT_TIME_CONSTANT}}", &format!("{:.6}", contact_time_constant_s()))
        .replace("{{FLOOR_FRICTION}}", &format!("{}", params.floor_friction))
        .replace("{{ROPES}}", ropes.trim_end())
        .replace("{{RED}}", fighters[0].trim_end())
        .replace("{{BLUE}}", fighters[1].trim_end())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamic::articulation::soles;
    use crate::synthetic;

    #[test]
    fn each_fighter_is_one_tree_of_links_with_every_capsule_and_two_soles() {
        let skel = synthetic::test_skeleton();
        let model = BodyModel::new(&skel);
        let pose = synthetic::guard_pose(&skel, DVec3::new(0.0, 0.95, 0.0), 0.0);
        let xml = dynamic_mjcf([&model, &model], [&soles(&pose), &soles(&pose)], &DynamicParams::default(), &Ring::default());
        assert!(!xml.contains("{{"), "a placeholder was left");
        assert_eq!(xml.matches("<freejoint").count(), 2);
        assert_eq!(xml.matches("type=\"ball\"").count(), 2 * (N_LINKS - 1));
        assert_eq!(xml.matches("<body ").count(), 2 * N_LINKS);
        let params = DynamicParams::default();
        let limited = (1..N_LINKS)
            .filter(|&l| params.gains_of_link(l).limit_rad < std::f64::consts::PI)
            .count();
        assert!(limited > 0 && limited < N_LINKS - 1, "the defaults limit some joints (the shoulders are free): {limited}");
        assert_eq!(xml.matches("range=\"0 ").count(), 2 * limited, "every limited ball joint has its cone");
        assert_eq!(xml.matches("_sole").count(), 4);
        for f in FIGHTERS {
            for i in 0..N_CAPSULES {
                assert_eq!(xml.matches(&format!("\"{f}_c{i}\"")).count(), 1, "{f} capsule {i}");
            }
        }
        // The masses written are the body's and its gloves.
        let total: f64 = xml
            .split("mass=\"")
            .skip(1)
            .map(|s| s.split('"').next().unwrap().parse::<f64>().unwrap())
            .sum();
        assert!((total - 2.0 * (model.total_mass_kg + 2.0 * 0.283)).abs() < 1e-4, "{total}");
    }
}
