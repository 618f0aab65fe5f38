//! The dynamic mode's settings: physics rate, the balance assist, the joint groups' gains, torque limits
//! and target limits, the glove, the floor and what counts as a fall. Static per bout, validated once.

use serde::Serialize;

use crate::error::{PhysicsError, Result};

/// Standard gravity, m/s².
pub const GRAVITY_MPS2: f64 = 9.81;

/// Mass of a 10 oz boxing glove, kg (283 g).
pub const GLOVE_10OZ_KG: f64 = 0.283;

/// Natural frequency of the contacts between moving bodies (the fighters' links), Hz (Rapier's default is
/// 30; its contacts with the fixed floor and ropes keep its stiffer static default). Rapier makes a contact
/// soft in proportion to the masses it joins, and with every link a body of its own a glove is a 0.9 kg
/// body: at 30 Hz a punch sinks a glove 3 cm into a head; at 90 Hz under 1 cm, still stable at 240 Hz.
/// MuJoCo's model (`mjcf`) uses it, as a time constant, for every contact.
pub const CONTACT_FREQUENCY_HZ: f64 = 90.0;
/// Friction of the body capsules against each other and the ropes (gloves glance off).
pub const BODY_FRICTION: f64 = 0.3;
/// Friction of the ropes.
pub const ROPE_FRICTION: f64 = 0.2;
/// Height of the rope walls, metres.
pub const ROPE_HEIGHT_M: f64 = 1.6;

/// The ropes as four walls just outside the ring's edge: each one's centre on the floor (x, z) and its
/// half extents along x and z, metres; they stand [`ROPE_HEIGHT_M`] high. In float32, Rapier's.
pub fn rope_walls(ring_half_side_m: f64) -> [(f32, f32, f32, f32); 4] {
    let h = ring_half_side_m as f32;
    [(h + 0.1, 0.0, 0.1, h + 0.2), (-h - 0.1, 0.0, 0.1, h + 0.2), (0.0, h + 0.1, h + 0.2, 0.1), (0.0, -h - 0.1, h + 0.2, 0.1)]
}

/// The joints that share gains and a torque limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum JointGroup {
    /// Spine and Spine1.
    Spine,
    /// Neck and Head (the nod of the head).
    Neck,
    /// The clavicle joints (Left/RightShoulder) and the shoulders (Left/RightArm).
    Shoulder,
    /// The elbows (Left/RightForeArm).
    Elbow,
    /// The wrists (Left/RightHand), which carry the gloves.
    Wrist,
    /// The hips (Left/RightUpLeg).
    Hip,
    /// The knees (Left/RightLeg).
    Knee,
    /// The ankles (Left/RightFoot); the toe bases have no joint of their own.
    Ankle,
}

impl JointGroup {
    /// Number of groups.
    pub const COUNT: usize = 8;
    /// Every group, in [`JointGroup::index`] order.
    pub const ALL: [JointGroup; JointGroup::COUNT] = [
        JointGroup::Spine,
        JointGroup::Neck,
        JointGroup::Shoulder,
        JointGroup::Elbow,
        JointGroup::Wrist,
        JointGroup::Hip,
        JointGroup::Knee,
        JointGroup::Ankle,
    ];

    /// Position in [`JointGroup::ALL`] and in [`DynamicParams::gains`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The group of skeleton joint `j`; `None` for the root (Hips, driven by the assist) and the toe bases.
    pub fn of_joint(j: usize) -> Option<JointGroup> {
        use JointGroup::*;
        match j {
            1 | 2 => Some(Spine),
            3 | 4 => Some(Neck),
            5 | 6 | 9 | 10 => Some(Shoulder),
            7 | 11 => Some(Elbow),
            8 | 12 => Some(Wrist),
            13 | 17 => Some(Hip),
            14 | 18 => Some(Knee),
            15 | 19 => Some(Ankle),
            _ => None,
        }
    }

    /// Lower-case name, as in the docs' gain table.
    pub fn name(self) -> &'static str {
        match self {
            JointGroup::Spine => "spine",
            JointGroup::Neck => "neck",
            JointGroup::Shoulder => "shoulder",
            JointGroup::Elbow => "elbow",
            JointGroup::Wrist => "wrist",
            JointGroup::Hip => "hip",
            JointGroup::Knee => "knee",
            JointGroup::Ankle => "ankle",
        }
    }
}

/// The PD law of one joint group, applied on each of a ball joint's three axes.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Gains {
    /// Stiffness, N·m per rad of rotation error.
    pub kp_nm_per_rad: f64,
    /// Damping, N·m·s per rad of angular-velocity error.
    pub kd_nms_per_rad: f64,
    /// Most torque the joint's muscles give about one axis, N·m.
    pub max_torque_nm: f64,
    /// Largest rotation of the joint away from the skeleton's rest orientation that a target may ask for,
    /// rad (targets beyond it are turned back onto it).
    pub limit_rad: f64,
}

const fn gains(kp: f64, max_torque_nm: f64, limit_rad: f64) -> Gains {
    // kd = kp / 20. DeepMimic and ScaDiver use kp / 10; with Rapier's implicit motors that makes every
    // joint a 0.1 s lag (the motor's time constant is kd / kp), and kp / 20 tracks the capture closer
    // (docs/dynamic.md).
    Gains { kp_nm_per_rad: kp, kd_nms_per_rad: kp * 0.05, max_torque_nm, limit_rad }
}

/// Settings of the dynamic mode. `Default` gives the documented defaults.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DynamicParams {
    /// Physics steps per second, Hz (default 240; 60 to 2400). A 30 fps frame is then 8 steps, and the
    /// controller's targets are interpolated across them.
    pub rate_hz: f64,
    /// Rapier's solver substeps of each physics step (default 8; 1 to 32). The joint motors are soft
    /// constraints solved and integrated on every substep; with fewer, a chain of light links on a heavy
    /// trunk (the arms) does not converge to its targets within a step.
    pub solver_substeps: u32,
    /// Cap of the residual root force that keeps a fighter on its feet, as a fraction of its body weight
    /// (default 1; 0 is pure physics). The residual torque's cap is the same fraction of body weight
    /// times 1 m (N·m).
    pub assist: f64,
    /// PD gains, torque limits and target limits per joint group, in [`JointGroup::ALL`] order.
    pub gains: [Gains; JointGroup::COUNT],
    /// Stiffness of the residual root force per kg of body mass, N/(m·kg) = 1/s² (default 400).
    pub root_kp_per_s2: f64,
    /// Damping of the residual root force per kg of body mass, N·s/(m·kg) = 1/s (default 40).
    pub root_kd_per_s: f64,
    /// Stiffness of the residual root torque, N·m/rad (default 3000).
    pub root_rot_kp_nm_per_rad: f64,
    /// Damping of the residual root torque, N·m·s/rad (default 100).
    pub root_rot_kd_nms_per_rad: f64,
    /// Whether the controllers' poses are first made to not overlap (mode `resolve`'s correction: the
    /// ropes, the arms' IK and the roots' separation) before the bodies track them (default true). A
    /// body tracking a target inside its opponent is pressed into it by its motors and its assist, and
    /// two fighters whose targets overlap shove each other round the ring.
    pub resolve_targets: bool,
    /// Mass of each glove, kg, added to the hand (default 0.283: 10 oz).
    pub glove_mass_kg: f64,
    /// Friction coefficient of the soles on the canvas (default 1.0).
    pub floor_friction: f64,
    /// A fighter has fallen when its head joint is lower than this, metres (default 0.8).
    pub fall_head_height_m: f64,
    /// ... or when its trunk (Hips → Neck) tilts from the vertical by more than this, rad (default 1.05:
    /// 60°).
    pub fall_tilt_rad: f64,
}

impl Default for DynamicParams {
    fn default() -> Self {
        use JointGroup::*;
        let mut g = [gains(0.0, 0.0, 0.0); JointGroup::COUNT];
        g[Spine.index()] = gains(6000.0, 300.0, 1.2);
        g[Neck.index()] = gains(1800.0, 100.0, 1.2);
        g[Shoulder.index()] = gains(3000.0, 150.0, std::f64::consts::PI);
        g[Elbow.index()] = gains(2400.0, 150.0, 2.8);
        g[Wrist.index()] = gains(600.0, 50.0, 1.6);
        g[Hip.index()] = gains(6000.0, 300.0, 2.6);
        g[Knee.index()] = gains(6000.0, 300.0, 2.8);
        g[Ankle.index()] = gains(3600.0, 300.0, 1.4);
        DynamicParams {
            rate_hz: 240.0,
            solver_substeps: 8,
            assist: 1.0,
            gains: g,
            root_kp_per_s2: 400.0,
            root_kd_per_s: 40.0,
            root_rot_kp_nm_per_rad: 3000.0,
            root_rot_kd_nms_per_rad: 100.0,
            resolve_targets: true,
            glove_mass_kg: GLOVE_10OZ_KG,
            floor_friction: 1.0,
            fall_head_height_m: 0.8,
            fall_tilt_rad: 60f64.to_radians(),
        }
    }
}

impl DynamicParams {
    /// The gains of the joint that drives non-root link `l` (its group's).
    pub fn gains_of_link(&self, l: usize) -> Gains {
        let group = JointGroup::of_joint(super::articulation::LINK_JOINTS[l]).expect("a non-root link has a group");
        self.gains[group.index()]
    }

    /// Checks every field; the error names the first bad one and its value.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &'static str, v: f64, lo: f64, hi: f64| -> Result<()> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(PhysicsError::config(field, v, format!("must be finite and in [{lo}, {hi}]")))
            }
        };
        check("dynamic.rate_hz", self.rate_hz, 60.0, 2400.0)?;
        check("dynamic.solver_substeps", self.solver_substeps as f64, 1.0, 32.0)?;
        check("dynamic.assist", self.assist, 0.0, 10.0)?;
        for g in JointGroup::ALL {
            let p = &self.gains[g.index()];
            let named = |field: &'static str, v: f64, lo: f64, hi: f64| -> Result<()> {
                if v.is_finite() && v >= lo && v <= hi {
                    Ok(())
                } else {
                    Err(PhysicsError::config(field, format!("{v} ({} joints)", g.name()), format!("must be finite and in [{lo}, {hi}]")))
                }
            };
            named("dynamic.gains.kp_nm_per_rad", p.kp_nm_per_rad, 0.0, 1e5)?;
            named("dynamic.gains.kd_nms_per_rad", p.kd_nms_per_rad, 0.0, 1e4)?;
            named("dynamic.gains.max_torque_nm", p.max_torque_nm, 0.0, 1e4)?;
            named("dynamic.gains.limit_rad", p.limit_rad, 0.0, std::f64::consts::PI)?;
        }
        check("dynamic.root_kp_per_s2", self.root_kp_per_s2, 0.0, 1e5)?;
        check("dynamic.root_kd_per_s", self.root_kd_per_s, 0.0, 1e3)?;
        check("dynamic.root_rot_kp_nm_per_rad", self.root_rot_kp_nm_per_rad, 0.0, 1e5)?;
        check("dynamic.root_rot_kd_nms_per_rad", self.root_rot_kd_nms_per_rad, 0.0, 1e4)?;
        check("dynamic.glove_mass_kg", self.glove_mass_kg, 0.0, 2.0)?;
        check("dynamic.floor_friction", self.floor_friction, 0.0, 10.0)?;
        check("dynamic.fall_head_height_m", self.fall_head_height_m, 0.0, 3.0)?;
        check("dynamic.fall_tilt_rad", self.fall_tilt_rad, 0.0, std::f64::consts::PI)?;
        Ok(())
    }
}
