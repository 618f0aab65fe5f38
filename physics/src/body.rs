//! The capsule body model of one fighter: static, built once from a [`Skeleton`] and shared (`Arc`).
//!
//! # Capsules
//!
//! One capsule per bone of the 20 bones of [`bones()`] (indices 0..20, in that order), **plus three
//! end-effector capsules** that the 20 bones do not cover (indices 20..23): the head and the two gloves.
//! design.md says "a capsule per bone (20 bones)"; hits are defined on hand capsules striking head targets,
//! and the 21-joint skeleton ends at the head joint (the base of the skull) and at the wrists, so without
//! these three there would be no skull and no fist to hit with. This is a deliberate extension.
//!
//! | index | capsule | part | from → to |
//! |---|---|---|---|
//! | 0 | pelvis | Pelvis | Hips → Spine |
//! | 1 | abdomen | Torso | Spine → Spine1 |
//! | 2 | chest | Torso | Spine1 → Neck |
//! | 3 | neck | Neck | Neck → Head |
//! | 4, 8 | left/right inner clavicle | Clavicle | Spine1 → Left/RightShoulder |
//! | 5, 9 | left/right outer clavicle | Clavicle | Left/RightShoulder → Left/RightArm |
//! | 6, 10 | left/right upper arm | UpperArm | Arm → ForeArm |
//! | 7, 11 | left/right forearm | Forearm | ForeArm → Hand (wrist) |
//! | 12, 16 | left/right hip | Pelvis | Hips → Left/RightUpLeg |
//! | 13, 17 | left/right thigh | Thigh | UpLeg → Leg |
//! | 14, 18 | left/right shin | Shin | Leg → Foot |
//! | 15, 19 | left/right foot | Foot | Foot → ToeBase |
//! | 20 | head | Head | joint Head + u·[0.06, 0.14] m, u = R_Head · dir(offset of Head) |
//! | 21, 22 | left/right glove | Hand | wrist + u·[0.02, 0.10] m, u = R_Hand · dir(offset of Hand) |
//!
//! The end-effector axis `u` is the direction of the bone leading to the joint, carried by the joint's
//! own global rotation: with an identity local rotation it continues the bone (Neck → Head, elbow → wrist),
//! and it follows a nod of the head or a flexed wrist. The offsets along `u` (in metres, at the reference
//! size) scale with the part's size factor like the radii.
//!
//! # Radii
//!
//! A radius per body part, at a reference length of the part's characteristic bone for an adult male of
//! about 1.78 m, from the usual anthropometric girths (radius ≈ circumference / 2π, rounded down to leave
//! room for a capsule's rounded ends; the gloves are 12-oz boxing gloves, about 12 cm wide):
//!
//! | part | radius (m) | characteristic length | reference length (m) |
//! |---|---|---|---|
//! | Head | 0.090 | trunk (Hips→Neck, 3 bones) | 0.52 |
//! | Neck | 0.055 | trunk | 0.52 |
//! | Torso | 0.125 | trunk | 0.52 |
//! | Pelvis | 0.110 | trunk | 0.52 |
//! | Clavicle | 0.055 | trunk | 0.52 |
//! | UpperArm | 0.050 | upper arm (mean of both) | 0.29 |
//! | Forearm | 0.042 | forearm (mean of both) | 0.26 |
//! | Hand (glove) | 0.055 | forearm | 0.26 |
//! | Thigh | 0.075 | thigh | 0.43 |
//! | Shin | 0.050 | shin | 0.42 |
//! | Foot | 0.035 | foot (ankle → toe base) | 0.15 |
//!
//! The fighter's radius is `radius × clamp(L / L_ref, 0.75, 1.25)` with `L` the fighter's characteristic
//! length: a small fighter gets thinner limbs, and a degenerate skeleton (a zero bone) cannot give a
//! zero or huge radius. The trunk is used for the axial parts because how a capture splits the spine
//! between Hips, Spine and Spine1 is arbitrary (8 cm / 22 cm / 22 cm in the bundled capture).
//!
//! # Masses
//!
//! Segment mass fractions of de Leva (1996, "Adjustments to Zatsiorsky-Seluyanov's segment inertia
//! parameters", J. Biomech. 29(9), male), for a total of [`DEFAULT_TOTAL_MASS_KG`] = 75 kg unless
//! configured:
//!
//! | segment | % body mass | capsules (our split) |
//! |---|---|---|
//! | head + neck | 6.94 | head 5.55, neck 1.39 |
//! | upper trunk (UPT) | 15.96 | chest 11.96, each of the 4 clavicle capsules 1.00 |
//! | middle trunk (MPT) | 16.33 | abdomen 16.33 |
//! | lower trunk (LPT) | 11.17 | pelvis 5.17, each hip 3.00 |
//! | upper arm | 2.71 | upper arm |
//! | forearm | 1.62 | forearm |
//! | hand | 0.61 | glove |
//! | thigh | 14.16 | thigh |
//! | shank | 4.33 | shin |
//! | foot | 1.37 | foot |
//!
//! The fractions add to 100 %. Each capsule also has an *impact mass*, the mass of the anatomical segment
//! that takes part in a collision through it: head and neck → head + neck (6.94 %); chest and clavicles →
//! UPT; abdomen → MPT; pelvis and hips → LPT; glove and forearm → hand + forearm (2.23 %, the striking or
//! guarding segment); the others their own segment. Hits use the impact masses for the effective mass.

use glam::DVec3;
use ringside_motion::skeleton::{bones, Skeleton, BONES};
use ringside_motion::Pose;
use serde::Serialize;

use crate::error::{PhysicsError, Result};

/// Capsules of one fighter: 20 bones + head + two gloves.
pub const N_CAPSULES: usize = BONES + 3;
/// Index of the head capsule.
pub const HEAD_CAPSULE: usize = 20;
/// Index of the glove capsules, left then right.
pub const HAND_CAPSULES: [usize; 2] = [21, 22];
/// Index of the upper-arm capsules, left then right.
pub const UPPER_ARM_CAPSULES: [usize; 2] = [6, 10];
/// Index of the forearm capsules, left then right.
pub const FOREARM_CAPSULES: [usize; 2] = [7, 11];
/// Index of the foot capsules (ankle → toe base), left then right.
pub const FOOT_CAPSULES: [usize; 2] = [15, 19];
/// Shoulder (LeftArm/RightArm), elbow (ForeArm) and wrist (Hand) joints, left then right.
pub const SHOULDER_JOINTS: [usize; 2] = [6, 10];
/// Elbow joints (LeftForeArm, RightForeArm), left then right.
pub const ELBOW_JOINTS: [usize; 2] = [7, 11];
/// Wrist joints (LeftHand, RightHand), left then right.
pub const WRIST_JOINTS: [usize; 2] = [8, 12];

/// Default total body mass of a fighter, kg.
pub const DEFAULT_TOTAL_MASS_KG: f64 = 75.0;

/// Bounds of the size factor applied to the reference radii.
pub const SIZE_FACTOR_RANGE: (f64, f64) = (0.75, 1.25);

/// Body parts, each with its own radius.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum BodyPart {
    /// The head: beyond the Head joint (the base of the skull).
    Head,
    /// The neck: Neck → Head.
    Neck,
    /// The abdomen and chest: Spine → Spine1 → Neck.
    Torso,
    /// The pelvis: Hips → Spine, and Hips → each upper leg.
    Pelvis,
    /// A clavicle: Spine1 → shoulder → upper arm.
    Clavicle,
    /// An upper arm: shoulder → elbow.
    UpperArm,
    /// A forearm: elbow → wrist.
    Forearm,
    /// A gloved hand, beyond the wrist.
    Hand,
    /// A thigh: hip → knee.
    Thigh,
    /// A shin: knee → ankle.
    Shin,
    /// A foot: ankle → toe base.
    Foot,
}

impl BodyPart {
    /// Number of body parts.
    pub const COUNT: usize = 11;
    /// Every body part, in the order of the per-part tables ([`BodyParams::radius_ref_m`], [`BodyModel::size_factor`]).
    pub const ALL: [BodyPart; BodyPart::COUNT] = [
        BodyPart::Head,
        BodyPart::Neck,
        BodyPart::Torso,
        BodyPart::Pelvis,
        BodyPart::Clavicle,
        BodyPart::UpperArm,
        BodyPart::Forearm,
        BodyPart::Hand,
        BodyPart::Thigh,
        BodyPart::Shin,
        BodyPart::Foot,
    ];

    /// Position in [`BodyPart::ALL`].
    pub fn index(self) -> usize {
        self as usize
    }

    /// The hit region of the part.
    pub fn region(self) -> Region {
        match self {
            BodyPart::Head => Region::Head,
            BodyPart::Neck => Region::Neck,
            BodyPart::Torso | BodyPart::Pelvis | BodyPart::Clavicle => Region::Torso,
            BodyPart::UpperArm | BodyPart::Forearm | BodyPart::Hand => Region::Arm,
            BodyPart::Thigh | BodyPart::Shin | BodyPart::Foot => Region::Leg,
        }
    }

    /// The guard: a glove meeting one of these is a block, not a hit.
    pub fn is_guard(self) -> bool {
        matches!(self, BodyPart::Hand | BodyPart::Forearm)
    }

    /// Capsules that correction fixes by moving the arm (wrist IK for the glove and forearm, a swing about
    /// the shoulder for the upper arm) rather than by separating the roots.
    pub fn is_ik_arm(self) -> bool {
        matches!(self, BodyPart::Hand | BodyPart::Forearm | BodyPart::UpperArm)
    }

    /// Lower-case name, as in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            BodyPart::Head => "head",
            BodyPart::Neck => "neck",
            BodyPart::Torso => "torso",
            BodyPart::Pelvis => "pelvis",
            BodyPart::Clavicle => "clavicle",
            BodyPart::UpperArm => "upper_arm",
            BodyPart::Forearm => "forearm",
            BodyPart::Hand => "hand",
            BodyPart::Thigh => "thigh",
            BodyPart::Shin => "shin",
            BodyPart::Foot => "foot",
        }
    }
}

/// Hit regions: head, neck and torso are targets; the arm holds the guard (hand and forearm).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Region {
    /// The head: a target.
    Head,
    /// The neck: a target.
    Neck,
    /// The torso (trunk, pelvis, clavicles): a target.
    Torso,
    /// An arm (upper arm, forearm, glove): holds the guard; a glove or forearm struck is a block, not a hit.
    Arm,
    /// A leg: neither a target nor a guard.
    Leg,
}

impl Region {
    /// A glove landing here (with enough closing speed, at onset) is a hit.
    pub fn is_target(self) -> bool {
        matches!(self, Region::Head | Region::Neck | Region::Torso)
    }
    /// Lower-case name, as in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Region::Head => "head",
            Region::Neck => "neck",
            Region::Torso => "torso",
            Region::Arm => "arm",
            Region::Leg => "leg",
        }
    }
}

/// Left or right (the side of a capsule, or the hand of a hit).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Side {
    /// On the fighter's left.
    Left,
    /// On the fighter's right.
    Right,
    /// On the body's midline (head, neck, trunk).
    Centre,
}

/// A hand, for hits and arm IK.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Hand {
    /// The left hand.
    Left,
    /// The right hand.
    Right,
}

impl Hand {
    /// Both hands, left then right.
    pub const BOTH: [Hand; 2] = [Hand::Left, Hand::Right];
    /// 0 for the left hand, 1 for the right (the index of per-hand arrays).
    pub fn index(self) -> usize {
        match self {
            Hand::Left => 0,
            Hand::Right => 1,
        }
    }
    /// The hand of index `i`: 0 left, anything else right.
    pub fn from_index(i: usize) -> Hand {
        if i == 0 {
            Hand::Left
        } else {
            Hand::Right
        }
    }
    /// The glove capsule.
    pub fn capsule(self) -> usize {
        HAND_CAPSULES[self.index()]
    }
    /// Lower-case name, as in reports and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Hand::Left => "left",
            Hand::Right => "right",
        }
    }
}

/// Reference radius (m), characteristic length and reference length (m) of each part, in [`BodyPart::ALL`] order.
pub const PART_TABLE: [(BodyPart, f64, CharLength, f64); BodyPart::COUNT] = [
    (BodyPart::Head, 0.090, CharLength::Trunk, 0.52),
    (BodyPart::Neck, 0.055, CharLength::Trunk, 0.52),
    (BodyPart::Torso, 0.125, CharLength::Trunk, 0.52),
    (BodyPart::Pelvis, 0.110, CharLength::Trunk, 0.52),
    (BodyPart::Clavicle, 0.055, CharLength::Trunk, 0.52),
    (BodyPart::UpperArm, 0.050, CharLength::UpperArm, 0.29),
    (BodyPart::Forearm, 0.042, CharLength::Forearm, 0.26),
    (BodyPart::Hand, 0.055, CharLength::Forearm, 0.26),
    (BodyPart::Thigh, 0.075, CharLength::Thigh, 0.43),
    (BodyPart::Shin, 0.050, CharLength::Shin, 0.42),
    (BodyPart::Foot, 0.035, CharLength::Foot, 0.15),
];

/// The fighter's length a part's radius scales with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CharLength {
    /// Hips → Spine → Spine1 → Neck.
    Trunk,
    /// Shoulder → elbow, mean of both sides.
    UpperArm,
    /// Elbow → wrist, mean of both sides.
    Forearm,
    /// Hip → knee, mean of both sides.
    Thigh,
    /// Knee → ankle, mean of both sides.
    Shin,
    /// Ankle → toe base.
    Foot,
}

impl CharLength {
    fn measure(self, s: &Skeleton) -> f64 {
        let mean = |l: usize, r: usize| 0.5 * (s.bone_length(l) + s.bone_length(r));
        match self {
            CharLength::Trunk => s.bone_length(1) + s.bone_length(2) + s.bone_length(3),
            CharLength::UpperArm => mean(7, 11),
            CharLength::Forearm => mean(8, 12),
            CharLength::Thigh => mean(14, 18),
            CharLength::Shin => mean(15, 19),
            CharLength::Foot => mean(16, 20),
        }
    }
}

/// Head capsule along its axis from the head joint, metres at the reference size.
pub const HEAD_SPAN_M: (f64, f64) = (0.06, 0.14);
/// Glove capsule along its axis from the wrist, metres at the reference size.
pub const GLOVE_SPAN_M: (f64, f64) = (0.02, 0.10);

/// Mass fraction (%) of each capsule, in capsule order (see the module documentation).
pub const MASS_PERCENT: [f64; N_CAPSULES] = [
    5.17, 16.33, 11.96, 1.39, // pelvis, abdomen, chest, neck
    1.00, 1.00, 2.71, 1.62, // left clavicles, upper arm, forearm
    1.00, 1.00, 2.71, 1.62, // right
    3.00, 14.16, 4.33, 1.37, // left hip, thigh, shin, foot
    3.00, 14.16, 4.33, 1.37, // right
    5.55, 0.61, 0.61, // head, gloves
];

/// Impact (anatomical segment) mass fraction (%) of each capsule, in capsule order.
pub const IMPACT_MASS_PERCENT: [f64; N_CAPSULES] = [
    11.17, 16.33, 15.96, 6.94, // pelvis → LPT, abdomen → MPT, chest → UPT, neck → head + neck
    15.96, 15.96, 2.71, 2.23, // clavicles → UPT, upper arm, forearm → forearm + hand
    15.96, 15.96, 2.71, 2.23,
    11.17, 14.16, 4.33, 1.37, // hip → LPT, thigh, shank, foot
    11.17, 14.16, 4.33, 1.37,
    6.94, 2.23, 2.23, // head → head + neck, gloves → hand + forearm
];

const CAPSULE_NAMES: [&str; N_CAPSULES] = [
    "pelvis",
    "abdomen",
    "chest",
    "neck",
    "left_inner_clavicle",
    "left_outer_clavicle",
    "left_upper_arm",
    "left_forearm",
    "right_inner_clavicle",
    "right_outer_clavicle",
    "right_upper_arm",
    "right_forearm",
    "left_hip",
    "left_thigh",
    "left_shin",
    "left_foot",
    "right_hip",
    "right_thigh",
    "right_shin",
    "right_foot",
    "head",
    "left_glove",
    "right_glove",
];

const CAPSULE_PARTS: [BodyPart; N_CAPSULES] = {
    use BodyPart::*;
    [
        Pelvis, Torso, Torso, Neck, Clavicle, Clavicle, UpperArm, Forearm, Clavicle, Clavicle, UpperArm, Forearm, Pelvis,
        Thigh, Shin, Foot, Pelvis, Thigh, Shin, Foot, Head, Hand, Hand,
    ]
};

/// How a capsule's segment is placed from a pose.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Placement {
    /// From joint `parent` to joint `child`.
    Bone {
        /// The joint the segment starts at.
        parent: usize,
        /// The joint the segment ends at.
        child: usize,
    },
    /// Beyond joint `joint`: from `joint + u·from_m` to `joint + u·to_m`, `u = R_joint · axis_local`.
    EndEffector {
        /// The joint the segment extends beyond (Head or a wrist).
        joint: usize,
        /// Unit direction in the joint's own frame: the direction of the bone leading to the joint.
        axis_local: DVec3,
        /// Distance from the joint to the segment's start along `u`, metres.
        from_m: f64,
        /// Distance from the joint to the segment's end along `u`, metres.
        to_m: f64,
    },
}

/// One capsule of the body model.
#[derive(Clone, Debug, PartialEq)]
pub struct CapsuleSpec {
    /// Name of the capsule in snake case, e.g. `"left_forearm"` (see the table above).
    pub name: &'static str,
    /// The body part, which sets its radius.
    pub part: BodyPart,
    /// Which side of the body it is on.
    pub side: Side,
    /// How its segment is placed from a pose.
    pub placement: Placement,
    /// Radius, metres.
    pub radius_m: f64,
    /// This capsule's share of the body mass, kg.
    pub mass_kg: f64,
    /// Mass of the anatomical segment that collides through this capsule, kg (for impulses).
    pub impact_mass_kg: f64,
}

/// A capsule's segment in world coordinates, metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Segment {
    /// First end point, metres.
    pub a: DVec3,
    /// Second end point, metres.
    pub b: DVec3,
}

impl Segment {
    /// The segment from `a` to `b`.
    pub fn new(a: DVec3, b: DVec3) -> Segment {
        Segment { a, b }
    }
    /// `a + t (b − a)`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.a + (self.b - self.a) * t
    }
    /// Parameter in [0, 1] of the point of the segment closest to `p`.
    #[inline]
    pub fn closest_param(&self, p: DVec3) -> f64 {
        let d = self.b - self.a;
        let l2 = d.length_squared();
        if l2 <= 1e-18 {
            0.0
        } else {
            ((p - self.a).dot(d) / l2).clamp(0.0, 1.0)
        }
    }
    /// Length from `a` to `b`, metres.
    pub fn length(&self) -> f64 {
        (self.b - self.a).length()
    }
}

/// Parameters of a body model; `Default` gives the documented tables for a 75 kg fighter.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyParams {
    /// Total body mass, kg, shared out among the capsules.
    pub total_mass_kg: f64,
    /// Reference radius per part, metres, in [`BodyPart::ALL`] order.
    pub radius_ref_m: [f64; BodyPart::COUNT],
}

impl Default for BodyParams {
    fn default() -> Self {
        BodyParams { total_mass_kg: DEFAULT_TOTAL_MASS_KG, radius_ref_m: PART_TABLE.map(|(_, r, _, _)| r) }
    }
}

/// The static capsule body of one fighter.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyModel {
    /// The skeleton (bone lengths) the capsules were sized from.
    pub skeleton: Skeleton,
    /// The capsules, in the order that capsule indices refer to.
    pub capsules: Vec<CapsuleSpec>,
    /// Total body mass, kg.
    pub total_mass_kg: f64,
    /// Size factor of each part (the clamped `L / L_ref`), in [`BodyPart::ALL`] order.
    pub size_factor: [f64; BodyPart::COUNT],
}

impl BodyModel {
    /// The documented default body (75 kg) of a skeleton.
    pub fn new(skeleton: &Skeleton) -> BodyModel {
        BodyModel::with_params(skeleton, &BodyParams::default()).expect("default body parameters are valid")
    }

    /// A body with the given mass and reference radii; rejects non-finite or non-positive values and a
    /// non-finite skeleton.
    pub fn with_params(skeleton: &Skeleton, params: &BodyParams) -> Result<BodyModel> {
        if !(params.total_mass_kg.is_finite() && params.total_mass_kg > 0.0) {
            return Err(PhysicsError::body("total_mass_kg", params.total_mass_kg, "must be finite and positive"));
        }
        for (k, &r) in params.radius_ref_m.iter().enumerate() {
            if !(r.is_finite() && r > 0.0 && r < 1.0) {
                return Err(PhysicsError::body(
                    "radius_ref_m",
                    format!("{r} ({})", BodyPart::ALL[k].name()),
                    "must be finite, positive and below 1 m",
                ));
            }
        }
        if let Some(j) = (0..ringside_motion::J).find(|&j| !skeleton.offsets[j].is_finite()) {
            return Err(PhysicsError::body("skeleton.offsets", format!("joint {j}"), "is NaN or infinite"));
        }
        let mut size_factor = [1.0; BodyPart::COUNT];
        for (k, (_, _, len, l_ref)) in PART_TABLE.iter().enumerate() {
            size_factor[k] = (len.measure(skeleton) / l_ref).clamp(SIZE_FACTOR_RANGE.0, SIZE_FACTOR_RANGE.1);
        }
        let m = params.total_mass_kg;
        let bone_list = bones();
        let capsules = (0..N_CAPSULES)
            .map(|i| {
                let part = CAPSULE_PARTS[i];
                let s = size_factor[part.index()];
                let placement = if i < BONES {
                    let (parent, child) = bone_list[i];
                    Placement::Bone { parent, child }
                } else {
                    let (joint, span) = match i {
                        HEAD_CAPSULE => (ringside_motion::skeleton::HEAD, HEAD_SPAN_M),
                        _ => (WRIST_JOINTS[i - HAND_CAPSULES[0]], GLOVE_SPAN_M),
                    };
                    let fallback = if i == HEAD_CAPSULE { DVec3::Y } else { DVec3::X };
                    let axis_local = skeleton.offsets[joint].try_normalize().unwrap_or(fallback);
                    Placement::EndEffector { joint, axis_local, from_m: span.0 * s, to_m: span.1 * s }
                };
                let name = CAPSULE_NAMES[i];
                let side = if name.starts_with("left") {
                    Side::Left
                } else if name.starts_with("right") {
                    Side::Right
                } else {
                    Side::Centre
                };
                CapsuleSpec {
                    name,
                    part,
                    side,
                    placement,
                    radius_m: params.radius_ref_m[part.index()] * s,
                    mass_kg: m * MASS_PERCENT[i] / 100.0,
                    impact_mass_kg: m * IMPACT_MASS_PERCENT[i] / 100.0,
                }
            })
            .collect();
        Ok(BodyModel { skeleton: skeleton.clone(), capsules, total_mass_kg: m, size_factor })
    }

    /// The model of a fighter measured from one of its poses (see [`Skeleton::measure`]).
    pub fn from_pose(pose: &Pose) -> BodyModel {
        BodyModel::new(&Skeleton::measure(pose))
    }

    /// The capsule of index `i`.
    #[inline]
    pub fn capsule(&self, i: usize) -> &CapsuleSpec {
        &self.capsules[i]
    }

    /// The body part of capsule `i`.
    #[inline]
    pub fn part(&self, i: usize) -> BodyPart {
        self.capsules[i].part
    }

    /// Radius of capsule `i`, metres.
    #[inline]
    pub fn radius(&self, i: usize) -> f64 {
        self.capsules[i].radius_m
    }

    /// The hand whose arm (glove, forearm or upper arm) capsule `i` is, if any.
    pub fn arm_of(i: usize) -> Option<Hand> {
        match i {
            6 | 7 | 21 => Some(Hand::Left),
            10 | 11 | 22 => Some(Hand::Right),
            _ => None,
        }
    }

    /// The segment of capsule `i` for `pose`.
    #[inline]
    pub fn segment(&self, i: usize, pose: &Pose) -> Segment {
        match self.capsules[i].placement {
            Placement::Bone { parent, child } => Segment::new(pose.positions[parent], pose.positions[child]),
            Placement::EndEffector { joint, axis_local, from_m, to_m } => {
                let p = pose.positions[joint];
                let u = pose.rotations[joint] * axis_local;
                Segment::new(p + u * from_m, p + u * to_m)
            }
        }
    }

    /// Places every capsule for `pose`: segment endpoints in world metres, in capsule order.
    pub fn place(&self, pose: &Pose, out: &mut [Segment; N_CAPSULES]) {
        for (i, s) in out.iter_mut().enumerate() {
            *s = self.segment(i, pose);
        }
    }

    /// [`BodyModel::place`] into a new array.
    pub fn placed(&self, pose: &Pose) -> [Segment; N_CAPSULES] {
        let mut out = [Segment::default(); N_CAPSULES];
        self.place(pose, &mut out);
        out
    }

    /// Sum of the capsule masses (equals `total_mass_kg` up to rounding).
    pub fn capsule_mass_sum(&self) -> f64 {
        self.capsules.iter().map(|c| c.mass_kg).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::{standing_pose, test_skeleton};

    #[test]
    fn table_sums_and_parts() {
        let total: f64 = MASS_PERCENT.iter().sum();
        assert!((total - 100.0).abs() < 1e-9, "mass fractions add to {total}");
        let model = BodyModel::new(&test_skeleton());
        assert_eq!(model.capsules.len(), N_CAPSULES);
        assert!((model.capsule_mass_sum() - 75.0).abs() < 1e-9);
        assert_eq!(model.part(HEAD_CAPSULE), BodyPart::Head);
        assert_eq!(model.part(HAND_CAPSULES[1]), BodyPart::Hand);
        assert_eq!(model.part(FOREARM_CAPSULES[0]), BodyPart::Forearm);
        assert_eq!(model.part(FOOT_CAPSULES[1]), BodyPart::Foot);
        // Every bone of the chains is one capsule, in bones() order.
        for (i, (p, c)) in bones().iter().enumerate() {
            assert_eq!(model.capsule(i).placement, Placement::Bone { parent: *p, child: *c });
        }
        // Impact masses: glove = hand + forearm of a 75 kg fighter.
        assert!((model.capsule(21).impact_mass_kg - 75.0 * 0.0223).abs() < 1e-9);
        assert_eq!(BodyPart::Clavicle.region(), Region::Torso);
        assert!(Region::Head.is_target() && !Region::Arm.is_target());
    }

    #[test]
    fn radii_scale_with_bone_length_and_clamp() {
        let skel = test_skeleton();
        let base = BodyModel::new(&skel);
        let mut big = skel.clone();
        big.offsets[14] *= 1.1;
        big.offsets[18] *= 1.1;
        let bigger = BodyModel::new(&big);
        let f = bigger.radius(13) / base.radius(13);
        let expect = (CharLength::Thigh.measure(&big) / 0.43).clamp(0.75, 1.25)
            / (CharLength::Thigh.measure(&skel) / 0.43).clamp(0.75, 1.25);
        assert!((f - expect).abs() < 1e-12 && f > 1.0, "{f} vs {expect}");
        let mut tiny = skel.clone();
        tiny.offsets[8] = DVec3::ZERO;
        tiny.offsets[12] = DVec3::ZERO;
        let m = BodyModel::new(&tiny);
        assert!((m.radius(7) - 0.042 * 0.75).abs() < 1e-12);
        let bad = BodyParams { total_mass_kg: -1.0, ..Default::default() };
        let err = BodyModel::with_params(&skel, &bad).unwrap_err().to_string();
        assert!(err.contains("total_mass_kg"), "{err}");
    }

    #[test]
    fn end_effectors_continue_their_bones() {
        let skel = test_skeleton();
        let model = BodyModel::new(&skel);
        let pose = standing_pose(&skel, DVec3::ZERO, 0.0);
        let seg = model.placed(&pose);
        // The head capsule continues the neck bone.
        let neck_dir = (pose.positions[4] - pose.positions[3]).normalize();
        let h = seg[HEAD_CAPSULE];
        assert!(((h.a - pose.positions[4]).normalize() - neck_dir).length() < 1e-9);
        assert!(((h.b - h.a).normalize() - neck_dir).length() < 1e-9);
        // The glove continues the forearm when the wrist is straight.
        let fore = (pose.positions[8] - pose.positions[7]).normalize();
        let g = seg[HAND_CAPSULES[0]];
        assert!(((g.b - g.a).normalize() - fore).length() < 1e-9);
        assert!((g.a - pose.positions[8] - fore * GLOVE_SPAN_M.0 * model.size_factor[BodyPart::Hand.index()]).length() < 1e-9);
    }
}
