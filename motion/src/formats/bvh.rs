//! BVH (Biovision Hierarchy) motion files over any hierarchy: reader, writer and forward kinematics.
//!
//! The model keeps the file's own units and degrees; conversion to metres and Y-up happens only in
//! [`Bvh::global_transforms`], so a read followed by a write reproduces the file.
//!
//! Semantics, as the common BVH readers use them:
//! - A joint's local rotation is the product of its rotation channels **in the listed order, left to
//!   right**: `CHANNELS 3 Zrotation Xrotation Yrotation` gives R = R_z · R_x · R_y. Any order and any
//!   number of rotation channels are accepted.
//! - A joint's position channels **replace** the matching components of its OFFSET for that frame (a
//!   joint with `Xposition Yposition Zposition` ignores its offset; one with only `Yposition` keeps the
//!   offset's x and z). Position channels are allowed on any joint, not just the root.
//! - Global transforms: R_j = R_parent · R_local, p_j = p_parent + R_parent · t_j.
//! - Several `ROOT`s, `End Site`s, CRLF line ends, a UTF-8 BOM and keyword case are tolerated. Frame
//!   data are read one frame per line, exactly as many as `Frames:` declares.
//!
//! Joints are stored in file order, a depth-first pre-order: every parent precedes its children and a
//! joint's subtree is contiguous. [`Bvh::validate`] checks this for hand-built values.

use std::collections::HashSet;
use std::fmt;
use std::path::Path;

use glam::{DMat3, DVec3};

use crate::error::{MotionError, Result};
use crate::formats::atomic_write::write_file_atomically;
use crate::formats::limits::fps_problem;
use crate::rotation::Axis;

/// One channel of a joint's motion.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// Translation along X, in file units.
    Xposition,
    /// Translation along Y, in file units.
    Yposition,
    /// Translation along Z, in file units.
    Zposition,
    /// Rotation about X, in degrees.
    Xrotation,
    /// Rotation about Y, in degrees.
    Yrotation,
    /// Rotation about Z, in degrees.
    Zrotation,
}

impl Channel {
    /// Every channel, in the order of the variants.
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The name as written in a file.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a channel name, ignoring ASCII case (some exporters write `XPOSITION`).
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// The axis the channel translates along or rotates about.
    pub fn axis(self) -> Axis {
        match self {
            Channel::Xposition | Channel::Xrotation => Axis::X,
            Channel::Yposition | Channel::Yrotation => Axis::Y,
            Channel::Zposition | Channel::Zrotation => Axis::Z,
        }
    }

    /// Whether the channel is a rotation (degrees) rather than a translation (file units).
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }
}

/// One joint of the hierarchy.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// The joint's name as written after `ROOT` or `JOINT`.
    pub name: String,
    /// Index of the parent joint in [`Bvh::joints`]; `None` for a root.
    pub parent: Option<usize>,
    /// Position in the parent's frame, in file units.
    pub offset: DVec3,
    /// The joint's channels, in the order its values appear in each frame line.
    pub channels: Vec<Channel>,
    /// Offset of the joint's `End Site`, in file units, in the joint's frame.
    pub end_site: Option<DVec3>,
}

impl BvhJoint {
    /// Local translation and rotation for this joint's slice of a frame (`values` in file units and degrees).
    fn local_transform(&self, values: &[f64]) -> (DVec3, DMat3) {
        let mut translation = self.offset;
        let mut rotation = DMat3::IDENTITY;
        for (&channel, &v) in self.channels.iter().zip(values) {
            if channel.is_rotation() {
                rotation *= channel.axis().rotation(v.to_radians());
            } else {
                match channel.axis() {
                    Axis::X => translation.x = v,
                    Axis::Y => translation.y = v,
                    Axis::Z => translation.z = v,
                }
            }
        }
        (translation, rotation)
    }
}

/// A parsed BVH file.
#[derive(Clone, Debug, PartialEq)]
pub struct Bvh {
    /// Joints in file order (depth-first pre-order).
    pub joints: Vec<BvhJoint>,
    /// Seconds per frame (`Frame Time:`).
    pub frame_time_s: f64,
    /// Raw channel values of each frame, joints in order and each joint's channels in order;
    /// positions in file units, rotations in degrees.
    pub frames: Vec<Vec<f64>>,
    /// Non-empty lines after the frames that `Frames:` declares, which are not read: a file that disagrees
    /// with itself when there is more than one (some exporters, the bundled capture's among them, write one
    /// frame more than they declare).
    pub undeclared_frame_lines: usize,
}

/// The up axis of a file. Z-up files are turned Y-up with T = `[[1,0,0],[0,0,1],[0,-1,0]]`, the proper
/// rotation mapping (x, y, z) to (x, z, −y) that the reference uses for its Z-up data (spec §1.3):
/// positions p -> T p and global rotations R -> T R Tᵀ. The rotations are conjugated, not only turned
/// (T R): a Z-up file is the same motion written in other axes (Blender's Z-up export re-expresses the rest
/// offsets and every local rotation that way), so reading it back must give the Y-up original's rotations,
/// not ones off by a constant 90° about X. Y-up, the BVH convention and the project's, is the default.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum UpAxis {
    /// Y-up: the BVH convention and the project's; nothing is turned.
    #[default]
    Y,
    /// Z-up (Blender's and the reference data's convention): turned Y-up as described above.
    Z,
}

impl UpAxis {
    /// The rotation taking this file's frame to the project's Y-up frame.
    pub fn to_y_up(self) -> DMat3 {
        match self {
            UpAxis::Y => DMat3::IDENTITY,
            // Columns are the images of x, y, z: x -> x, y -> -z, z -> y.
            UpAxis::Z => DMat3::from_cols(DVec3::X, DVec3::NEG_Z, DVec3::Y),
        }
    }
}

/// Length unit of a file's offsets and positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Unit {
    /// Centimetres (most motion-capture exports).
    Centimetre,
    /// Metres.
    Metre,
    /// Inches.
    Inch,
    /// Millimetres.
    Millimetre,
}

/// Height used to guess a file's unit: a standing adult.
const TYPICAL_HEIGHT_M: f64 = 1.7;

impl Unit {
    /// Every standard unit, in the order the guess considers them.
    pub const ALL: [Unit; 4] = [Unit::Centimetre, Unit::Metre, Unit::Inch, Unit::Millimetre];

    /// Metres per file unit.
    pub fn metres(self) -> f64 {
        match self {
            Unit::Centimetre => 0.01,
            Unit::Metre => 1.0,
            Unit::Inch => 0.0254,
            Unit::Millimetre => 0.001,
        }
    }

    /// Guesses the length unit from the rest pose (offsets only, End Sites included): the unit under
    /// which the largest side of its bounding box is closest, on a log scale, to a 1.7 m person.
    ///
    /// The boundaries fall at about 10.7 (metres below), 107 (inches below) and 537 (centimetres below,
    /// millimetres above) file units. A figure that is not a whole standing body (a hand, a child, a
    /// crouched rest pose) can be guessed wrong, so callers can override the guess.
    pub fn guess(bvh: &Bvh) -> Unit {
        let extent = bvh.rest_extent();
        let cost = |u: &Unit| (extent * u.metres() / TYPICAL_HEIGHT_M).ln().abs();
        Unit::ALL.into_iter().min_by(|a, b| cost(a).total_cmp(&cost(b))).unwrap_or(Unit::Centimetre)
    }
}

/// Rest heights (largest side of the rest pose) that a standard unit must give to be believed, metres: an
/// adult or a tall teenager, not a doll or a giant.
pub const PLAUSIBLE_HEIGHT_M: (f64, f64) = (1.2, 2.3);

/// How a file's lengths become metres, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// A standard unit, given or guessed.
    Unit(Unit),
    /// Metres per file unit, given (`--scale`) or guessed because no standard unit gives a plausible height.
    MetresPerUnit(f64),
}

/// The CMU motion-capture database's BVH conversion (the "cgspeed" files): 1 unit = 1/0.45 inch, as the
/// conversion's notes give it.
pub const CMU_METRES_PER_UNIT: f64 = 0.0254 / 0.45;

/// Joint names only the CMU database's 31-joint skeleton has (its hip, lower-back and hand joints).
const CMU_JOINTS: [&str; 5] = ["LHipJoint", "RHipJoint", "LowerBack", "LeftFingerBase", "RThumb"];

impl Scale {
    /// The documented scale of a skeleton recognised by its joint names, and whose it is: the CMU
    /// database's ([`CMU_METRES_PER_UNIT`]). `None` for any other skeleton.
    pub fn of_known_skeleton(bvh: &Bvh) -> Option<(f64, &'static str)> {
        let has = |name: &str| bvh.joints.iter().any(|j| j.name == name);
        CMU_JOINTS.iter().all(|n| has(n)).then_some((CMU_METRES_PER_UNIT, "the CMU motion-capture database's skeleton"))
    }

    /// Metres per file unit.
    pub fn metres(self) -> f64 {
        match self {
            Scale::Unit(u) => u.metres(),
            Scale::MetresPerUnit(m) => m,
        }
    }

    /// The standard unit that gives the rest pose the height closest to 1.7 m, when that height is plausible
    /// ([`PLAUSIBLE_HEIGHT_M`]); else the scale that makes it 1.7 m. A recognised skeleton is read at its
    /// documented scale instead ([`Scale::of_known_skeleton`]). `None` for a rest pose with no extent.
    pub fn guess(bvh: &Bvh) -> Option<Scale> {
        if let Some((m, _)) = Scale::of_known_skeleton(bvh) {
            return Some(Scale::MetresPerUnit(m));
        }
        let extent = bvh.rest_extent();
        if !(extent.is_finite() && extent > 0.0) {
            return None;
        }
        let unit = Unit::guess(bvh);
        let height = extent * unit.metres();
        Some(if (PLAUSIBLE_HEIGHT_M.0..=PLAUSIBLE_HEIGHT_M.1).contains(&height) {
            Scale::Unit(unit)
        } else {
            Scale::MetresPerUnit(TYPICAL_HEIGHT_M / extent)
        })
    }
}

impl Bvh {
    /// Reads and parses a BVH file.
    pub fn read(path: &Path) -> Result<Bvh> {
        let text = std::fs::read_to_string(path).map_err(|e| MotionError::io(path, e))?;
        Bvh::parse(&text, path)
    }

    /// Parses BVH text; `path` only names the source in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Bvh> {
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
        let joints = HierarchyParser::new(path).run(&mut lines)?;
        let channels = joints.iter().map(|j| j.channels.len()).sum();
        let (frame_time_s, frames, undeclared_frame_lines) = parse_motion(path, &mut lines, channels)?;
        Ok(Bvh { joints, frame_time_s, frames, undeclared_frame_lines })
    }

    /// Writes the file as [`crate::formats::atomic_write`] does: whole or not at all, removing its temporary
    /// file on every error (a full disk among them).
    pub fn write(&self, path: &Path) -> Result<()> {
        self.validate()?;
        write_file_atomically(path, self.to_string().as_bytes())
    }

    /// Frames per second.
    pub fn fps(&self) -> f64 {
        1.0 / self.frame_time_s
    }

    /// Number of channel values in each frame.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of the joint called `name`.
    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Whether joint `a` is a strict ancestor of joint `b`. The walk up is bounded by the joint count,
    /// so a hand-built value with a parent cycle answers instead of hanging.
    pub fn is_ancestor(&self, a: usize, b: usize) -> bool {
        let mut j = b;
        for _ in 0..self.joints.len() {
            match self.joints.get(j).and_then(|joint| joint.parent) {
                Some(p) if p == a => return true,
                Some(p) => j = p,
                None => return false,
            }
        }
        false
    }

    /// Checks what [`Bvh::parse`] guarantees, for values built by hand: at least one joint, unique
    /// writable names, depth-first pre-order, finite offsets and values, a positive frame time and
    /// frames of the right length.
    pub fn validate(&self) -> Result<()> {
        let invalid = |reason: String| MotionError::Invalid { what: "BVH".into(), reason };
        if self.joints.is_empty() {
            return Err(invalid("no joints".into()));
        }
        if !(self.frame_time_s.is_finite() && self.frame_time_s > 0.0) {
            return Err(invalid(format!("frame time {} is not positive", self.frame_time_s)));
        }
        if let Some(reason) = fps_problem(1.0 / self.frame_time_s) {
            return Err(invalid(format!("frame time {} s: {reason}", self.frame_time_s)));
        }
        let mut names = HashSet::new();
        let mut open: Vec<usize> = Vec::new();
        for (j, joint) in self.joints.iter().enumerate() {
            // What the reader gives back: words joined by single spaces, none of them a lone `{`.
            let words: Vec<&str> = joint.name.split_whitespace().collect();
            let writable = !words.is_empty() && words.join(" ") == joint.name && !words.contains(&"{");
            if !writable {
                return Err(invalid(format!("joint {j}: name `{}` cannot be written", joint.name)));
            }
            if !names.insert(joint.name.as_str()) {
                return Err(invalid(format!("joint name `{}` is used twice", joint.name)));
            }
            // In pre-order the parent is on the stack of the previous joint's ancestors.
            while open.last().is_some() && open.last().copied() != joint.parent {
                open.pop();
            }
            if open.last().copied() != joint.parent {
                return Err(invalid(format!("joint `{}` is not in depth-first order after its parent", joint.name)));
            }
            open.push(j);
            let finite = joint.offset.is_finite() && joint.end_site.is_none_or(|e| e.is_finite());
            if !finite {
                return Err(invalid(format!("joint `{}` has a non-finite offset", joint.name)));
            }
        }
        let channels = self.channel_count();
        for (t, frame) in self.frames.iter().enumerate() {
            if frame.len() != channels {
                return Err(invalid(format!("frame {t} has {} values, expected {channels}", frame.len())));
            }
            if frame.iter().any(|v| !v.is_finite()) {
                return Err(invalid(format!("frame {t} has a NaN or infinite value")));
            }
        }
        Ok(())
    }

    /// Global position and rotation of every joint on `frame` (which must exist), positions multiplied by
    /// `scale` (metres per file unit) and both turned Y-up by [`UpAxis::to_y_up`].
    pub fn global_transforms(&self, frame: usize, scale: f64, up: UpAxis) -> Vec<(DVec3, DMat3)> {
        let values = &self.frames[frame];
        let mut out: Vec<(DVec3, DMat3)> = Vec::with_capacity(self.joints.len());
        let mut start = 0;
        for joint in &self.joints {
            // Clamped so that a hand-built frame that is too short (see `validate`) leaves the missing
            // channels at rest instead of panicking.
            let end = (start + joint.channels.len()).min(values.len());
            let (t, r) = joint.local_transform(&values[start.min(end)..end]);
            start = end;
            let global = match joint.parent.and_then(|p| out.get(p)) {
                Some(&(pp, pr)) => (pp + pr * t, pr * r),
                None => (t, r),
            };
            out.push(global);
        }
        let basis = up.to_y_up();
        out.into_iter().map(|(p, r)| (basis * (p * scale), basis * r * basis.transpose())).collect()
    }

    /// Largest side of the rest pose's bounding box, in file units.
    pub fn rest_extent(&self) -> f64 {
        let mut points: Vec<DVec3> = Vec::with_capacity(2 * self.joints.len());
        let mut rest: Vec<DVec3> = Vec::with_capacity(self.joints.len());
        for joint in &self.joints {
            let p = joint.parent.and_then(|p| rest.get(p)).copied().unwrap_or(DVec3::ZERO) + joint.offset;
            rest.push(p);
            points.push(p);
            points.extend(joint.end_site.map(|e| p + e));
        }
        let (lo, hi) =
            points.iter().fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(lo, hi), &p| (lo.min(p), hi.max(p)));
        (hi - lo).max_element().max(0.0)
    }
}

/// Writes the file text; [`Bvh::write`] validates first, this does not.
impl fmt::Display for Bvh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "HIERARCHY")?;
        let mut open: Vec<usize> = Vec::new();
        for (j, joint) in self.joints.iter().enumerate() {
            while open.last().is_some() && open.last().copied() != joint.parent {
                self.write_close(f, &mut open)?;
            }
            let depth = open.len();
            let keyword = if joint.parent.is_none() { "ROOT" } else { "JOINT" };
            writeln!(f, "{}{keyword} {}", indent(depth), joint.name)?;
            writeln!(f, "{}{{", indent(depth))?;
            writeln!(f, "{}OFFSET {}", indent(depth + 1), fmt_vec(joint.offset))?;
            let names: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
            writeln!(f, "{}CHANNELS {} {}", indent(depth + 1), names.len(), names.join(" "))?;
            open.push(j);
        }
        while !open.is_empty() {
            self.write_close(f, &mut open)?;
        }
        writeln!(f, "MOTION")?;
        writeln!(f, "Frames: {}", self.frames.len())?;
        // Shortest exact form: the frame rate survives the round trip bit for bit.
        writeln!(f, "Frame Time: {}", self.frame_time_s)?;
        for frame in &self.frames {
            let values: Vec<String> = frame.iter().map(|&v| fmt_num(v)).collect();
            writeln!(f, "{}", values.join(" "))?;
        }
        Ok(())
    }
}

impl Bvh {
    /// Closes the innermost open joint: its End Site, then its brace.
    fn write_close(&self, f: &mut fmt::Formatter<'_>, open: &mut Vec<usize>) -> fmt::Result {
        let Some(j) = open.pop() else { return Ok(()) };
        let depth = open.len();
        if let Some(end) = self.joints[j].end_site {
            writeln!(f, "{}End Site", indent(depth + 1))?;
            writeln!(f, "{}{{", indent(depth + 1))?;
            writeln!(f, "{}OFFSET {}", indent(depth + 2), fmt_vec(end))?;
            writeln!(f, "{}}}", indent(depth + 1))?;
        }
        writeln!(f, "{}}}", indent(depth))
    }
}

fn indent(depth: usize) -> String {
    "\t".repeat(depth)
}

fn fmt_vec(v: DVec3) -> String {
    format!("{} {} {}", fmt_num(v.x), fmt_num(v.y), fmt_num(v.z))
}

/// Nine decimals, trailing zeros trimmed: 1e-9 of a unit or degree is far below any capture's noise, and
/// values read from a file with fewer decimals are written back unchanged.
fn fmt_num(v: f64) -> String {
    let s = format!("{v:.9}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    match s {
        "-0" => "0".to_string(),
        _ => s.to_string(),
    }
}


/// An open `{ … }` block of the hierarchy.
#[derive(Clone, Copy, Debug)]
enum Block {
    Joint { index: usize, has_offset: bool, has_channels: bool },
    EndSite { joint: usize, has_offset: bool },
}

/// Line-by-line parser of the `HIERARCHY` section, with an explicit stack so that no input can
/// overflow the call stack.
struct HierarchyParser<'a> {
    path: &'a Path,
    joints: Vec<BvhJoint>,
    names: HashSet<String>,
    open: Vec<Block>,
    /// A block declared (`ROOT x`, `JOINT x`, `End Site`) whose `{` has not been read yet.
    pending: Option<Block>,
    seen_header: bool,
}

impl<'a> HierarchyParser<'a> {
    fn new(path: &'a Path) -> Self {
        HierarchyParser {
            path,
            joints: Vec::new(),
            names: HashSet::new(),
            open: Vec::new(),
            pending: None,
            seen_header: false,
        }
    }

    fn err(&self, line: usize, reason: impl Into<String>) -> MotionError {
        MotionError::parse(self.path, line, reason)
    }

    /// Consumes lines up to and including `MOTION`; returns the joints.
    fn run<'t>(mut self, lines: &mut impl Iterator<Item = (usize, &'t str)>) -> Result<Vec<BvhJoint>> {
        let mut last = 0;
        for (n, line) in lines {
            last = n;
            let tokens: Vec<&str> = line.split_whitespace().collect();
            if self.line(n, &tokens)? {
                return Ok(self.joints);
            }
        }
        let reason = match (self.seen_header, self.open.last()) {
            (false, _) => "missing HIERARCHY".to_string(),
            (true, Some(b)) => format!("unbalanced braces: {} is not closed at the end of the file", self.describe(*b)),
            (true, None) => "missing MOTION section".to_string(),
        };
        Err(self.err(last.max(1), reason))
    }

    /// Handles one line; `Ok(true)` once `MOTION` is read.
    fn line(&mut self, n: usize, tokens: &[&str]) -> Result<bool> {
        let mut i = 0;
        while i < tokens.len() {
            let tok = tokens[i];
            if !self.seen_header {
                if !tok.eq_ignore_ascii_case("HIERARCHY") {
                    return Err(self.err(n, format!("expected HIERARCHY, found `{tok}`")));
                }
                self.seen_header = true;
                i += 1;
                continue;
            }
            if tok != "{" {
                if let Some(b) = self.pending {
                    return Err(self.err(n, format!("expected `{{` after {}, found `{tok}`", self.describe(b))));
                }
            }
            i = match tok.to_ascii_uppercase().as_str() {
                "{" => self.open_block(n, i)?,
                "}" => self.close_block(n, i)?,
                "ROOT" | "JOINT" => self.declare_joint(n, tokens, i)?,
                "END" => self.declare_end_site(n, tokens, i)?,
                "OFFSET" => self.offset(n, tokens, i)?,
                "CHANNELS" => self.channels(n, tokens, i)?,
                "MOTION" => return self.motion(n, tokens.len()).map(|_| true),
                _ => return Err(self.err(n, format!("unexpected `{tok}` in the hierarchy"))),
            };
        }
        Ok(false)
    }

    fn describe(&self, block: Block) -> String {
        match block {
            Block::Joint { index, .. } => format!("joint `{}`", self.joints[index].name),
            Block::EndSite { joint, .. } => format!("the End Site of `{}`", self.joints[joint].name),
        }
    }

    fn open_block(&mut self, n: usize, i: usize) -> Result<usize> {
        let block = self.pending.take().ok_or_else(|| self.err(n, "unbalanced braces: unexpected `{`"))?;
        self.open.push(block);
        Ok(i + 1)
    }

    fn close_block(&mut self, n: usize, i: usize) -> Result<usize> {
        let block = self.open.pop().ok_or_else(|| self.err(n, "unbalanced braces: `}` without a matching `{`"))?;
        match block {
            Block::Joint { has_offset: false, .. } | Block::EndSite { has_offset: false, .. } => {
                Err(self.err(n, format!("{} has no OFFSET", self.describe(block))))
            }
            _ => Ok(i + 1),
        }
    }

    /// `ROOT name` or `JOINT name`; the name is the rest of the line up to an optional `{`.
    fn declare_joint(&mut self, n: usize, tokens: &[&str], i: usize) -> Result<usize> {
        let keyword = tokens[i];
        let parent = match (keyword.eq_ignore_ascii_case("ROOT"), self.open.last()) {
            (true, None) => None,
            (false, Some(Block::Joint { index, .. })) => Some(*index),
            (true, Some(_)) => return Err(self.err(n, "ROOT inside another block")),
            (false, _) => return Err(self.err(n, "JOINT outside a joint")),
        };
        let end = tokens[i + 1..].iter().position(|t| *t == "{").map_or(tokens.len(), |k| i + 1 + k);
        let name = tokens[i + 1..end].join(" ");
        if name.is_empty() {
            return Err(self.err(n, format!("{keyword} without a name")));
        }
        if !self.names.insert(name.clone()) {
            return Err(self.err(n, format!("joint name `{name}` is used twice")));
        }
        self.joints.push(BvhJoint { name, parent, offset: DVec3::ZERO, channels: Vec::new(), end_site: None });
        self.pending = Some(Block::Joint { index: self.joints.len() - 1, has_offset: false, has_channels: false });
        Ok(end)
    }

    fn declare_end_site(&mut self, n: usize, tokens: &[&str], i: usize) -> Result<usize> {
        if !tokens.get(i + 1).is_some_and(|t| t.eq_ignore_ascii_case("Site")) {
            return Err(self.err(n, "expected `End Site`"));
        }
        let Some(&Block::Joint { index, .. }) = self.open.last() else {
            return Err(self.err(n, "End Site outside a joint"));
        };
        if self.joints[index].end_site.is_some() {
            return Err(self.err(n, format!("joint `{}` has a second End Site", self.joints[index].name)));
        }
        self.joints[index].end_site = Some(DVec3::ZERO);
        self.pending = Some(Block::EndSite { joint: index, has_offset: false });
        Ok(i + 2)
    }

    fn offset(&mut self, n: usize, tokens: &[&str], i: usize) -> Result<usize> {
        let args = &tokens[i + 1..tokens.len().min(i + 4)];
        if args.len() != 3 {
            return Err(self.err(n, format!("OFFSET needs 3 numbers on its line, got {}", args.len())));
        }
        let mut v = [0.0; 3];
        for (slot, tok) in v.iter_mut().zip(args) {
            *slot = number(self.path, n, tok)?;
        }
        let offset = DVec3::from_array(v);
        match self.open.last_mut() {
            Some(Block::Joint { index, has_offset: has @ false, .. }) => {
                *has = true;
                self.joints[*index].offset = offset;
            }
            Some(Block::EndSite { joint, has_offset: has @ false }) => {
                *has = true;
                self.joints[*joint].end_site = Some(offset);
            }
            Some(_) => return Err(self.err(n, "second OFFSET in one block")),
            None => return Err(self.err(n, "OFFSET outside a joint")),
        }
        Ok(i + 4)
    }

    /// `CHANNELS n name…`: the names are the rest of the line and must number exactly n.
    fn channels(&mut self, n: usize, tokens: &[&str], i: usize) -> Result<usize> {
        let Some(Block::Joint { index, has_channels, .. }) = self.open.last().copied() else {
            return Err(self.err(n, "CHANNELS outside a joint"));
        };
        if has_channels {
            return Err(self.err(n, format!("joint `{}` has a second CHANNELS line", self.joints[index].name)));
        }
        let count_tok = tokens.get(i + 1).copied().unwrap_or("");
        let count: usize = count_tok
            .parse()
            .map_err(|_| self.err(n, format!("CHANNELS count `{count_tok}` is not a whole number")))?;
        let names = tokens.get(i + 2..).unwrap_or(&[]);
        if names.len() != count {
            return Err(self.err(n, format!("CHANNELS declares {count} channels but lists {}", names.len())));
        }
        let channels = names
            .iter()
            .map(|name| {
                Channel::from_name(name).ok_or_else(|| {
                    let known: Vec<&str> = Channel::ALL.iter().map(|c| c.name()).collect();
                    self.err(n, format!("unknown channel `{name}` (expected one of {})", known.join(", ")))
                })
            })
            .collect::<Result<Vec<_>>>()?;
        self.joints[index].channels = channels;
        if let Some(Block::Joint { has_channels, .. }) = self.open.last_mut() {
            *has_channels = true;
        }
        Ok(tokens.len())
    }

    fn motion(&self, n: usize, tokens_on_line: usize) -> Result<()> {
        if let Some(&b) = self.open.last() {
            return Err(self.err(n, format!("unbalanced braces: MOTION while {} is still open", self.describe(b))));
        }
        if tokens_on_line != 1 {
            return Err(self.err(n, "MOTION must be alone on its line"));
        }
        if self.joints.is_empty() {
            return Err(self.err(n, "the hierarchy has no ROOT"));
        }
        Ok(())
    }
}

/// Parses the `MOTION` section after its keyword: `Frames:`, `Frame Time:` and one line per frame.
///
/// Lines after the declared number of frames are not read, as the common readers do (some exporters, the
/// one of the bundled `Boxing_Toes.bvh` among them, write one more frame than they declare); they are
/// counted, so that a reader can say when the file disagrees with itself.
fn parse_motion<'t>(
    path: &Path,
    lines: &mut impl Iterator<Item = (usize, &'t str)>,
    channels: usize,
) -> Result<(f64, Vec<Vec<f64>>, usize)> {
    let mut lines = lines.filter(|(_, l)| !l.trim().is_empty());
    let mut last = 0;
    let mut header = |key: &str| -> Result<(usize, String)> {
        let (n, line) =
            lines.next().ok_or_else(|| MotionError::parse(path, last.max(1), format!("missing `{key}`")))?;
        last = n;
        let normal = line.split_whitespace().collect::<Vec<_>>().join(" ");
        let value = strip_prefix_ignore_case(&normal, key)
            .ok_or_else(|| MotionError::parse(path, n, format!("expected `{key} <value>`, found `{normal}`")))?;
        Ok((n, value.to_string()))
    };
    let (n_frames_line, count) = header("Frames:")?;
    let expected: usize = count
        .parse()
        .map_err(|_| MotionError::parse(path, n_frames_line, format!("frame count `{count}` is not a whole number")))?;
    let (time_line, time) = header("Frame Time:")?;
    let frame_time = number(path, time_line, &time)?;
    if frame_time <= 0.0 {
        return Err(MotionError::parse(path, time_line, format!("Frame Time must be positive, got {time}")));
    }
    if let Some(reason) = fps_problem(1.0 / frame_time) {
        return Err(MotionError::parse(path, time_line, format!("Frame Time {time} s: {reason}")));
    }
    let mut frames = Vec::with_capacity(expected.min(1 << 20));
    let mut last = time_line;
    for (n, line) in lines.by_ref().take(expected) {
        last = n;
        frames.push(parse_frame(path, n, line, channels)?);
    }
    if frames.len() < expected {
        let reason = format!("truncated: expected {expected} frames (`Frames:`), got {}", frames.len());
        return Err(MotionError::parse(path, last, reason));
    }
    Ok((frame_time, frames, lines.count()))
}

fn parse_frame(path: &Path, n: usize, line: &str, channels: usize) -> Result<Vec<f64>> {
    let values = line.split_whitespace().map(|tok| number(path, n, tok)).collect::<Result<Vec<f64>>>()?;
    if values.len() != channels {
        return Err(MotionError::parse(
            path,
            n,
            format!("frame line: expected {channels} values, got {}", values.len()),
        ));
    }
    Ok(values)
}

fn strip_prefix_ignore_case<'s>(s: &'s str, prefix: &str) -> Option<&'s str> {
    let head = s.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix).then(|| s[prefix.len()..].trim())
}

/// A finite number; NaN and infinities are rejected because they would poison every pose below the joint.
fn number(path: &Path, line: usize, tok: &str) -> Result<f64> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(MotionError::parse(path, line, format!("value `{tok}` is not finite"))),
        Err(_) => Err(MotionError::parse(path, line, format!("`{tok}` is not a number"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    const BOXING_TOES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/mocap/Boxing_Toes.bvh");

    /// A root with six channels and one child joint with an End Site; `order` names the root's rotation
    /// channels and `frame` its six values.
    fn two_joints(order: &str, frame: &str) -> String {
        format!(
            "HIERARCHY\n\
                ROOT Root\n\
                {{\n\
                  OFFSET 0 0 0\n\
                  CHANNELS 6 Xposition Yposition Zposition {order}\n\
                  JOINT Child\n\
                  {{\n\
                    OFFSET 1 0 0\n\
                    CHANNELS 0\n\
                    End Site\n\
                    {{\n\
                      OFFSET 0 2 0\n\
                    }}\n\
                  }}\n\
                }}\n\
                MOTION\n\
                Frames: 1\n\
                Frame Time: 0.5\n\
                {frame}\n\
                "
        )
    }

    fn parse(text: &str) -> Bvh {
        Bvh::parse(text, Path::new("test.bvh")).unwrap_or_else(|e| panic!("{e}"))
    }

    fn parse_err(text: &str) -> String {
        Bvh::parse(text, Path::new("test.bvh")).expect_err("must fail").to_string()
    }

    fn child_position(order: &str, angles: [f64; 3]) -> DVec3 {
        let frame = format!("0 0 0 {} {} {}", angles[0], angles[1], angles[2]);
        parse(&two_joints(order, &frame)).global_transforms(0, 1.0, UpAxis::Y)[1].0
    }

    #[test]
    fn rotation_orders_multiply_left_to_right() {
        // XYZ with X = 90°, Y = 90°: Rx·Ry·x = Rx·(0,0,−1) = (0,1,0).
        assert!((child_position("Xrotation Yrotation Zrotation", [90.0, 90.0, 0.0]) - DVec3::Y).length() < 1e-12);
        // ZYX with Y = 90°, X = 90°: Rz·Ry·Rx·x = Ry·x = (0,0,−1).
        assert!((child_position("Zrotation Yrotation Xrotation", [0.0, 90.0, 90.0]) - DVec3::NEG_Z).length() < 1e-12);
        // All six orders against the explicit product.
        let angles = [30.0, -50.0, 75.0];
        for order in ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"] {
            let names: Vec<String> = order.chars().map(|c| format!("{c}rotation")).collect();
            let bvh = parse(&two_joints(&names.join(" "), &format!("0 0 0 {} {} {}", angles[0], angles[1], angles[2])));
            let expect = order.chars().zip(angles).fold(DMat3::IDENTITY, |m, (c, a)| {
                let axis = match c {
                    'X' => Axis::X,
                    'Y' => Axis::Y,
                    _ => Axis::Z,
                };
                m * axis.rotation(f64::to_radians(a))
            });
            let (p, r) = bvh.global_transforms(0, 1.0, UpAxis::Y)[1];
            assert!(r.abs_diff_eq(expect, 1e-12), "{order}");
            assert!((p - expect * DVec3::X).length() < 1e-12, "{order}");
        }
    }

    #[test]
    fn position_channels_replace_offset_components_on_any_joint() {
        let text = "HIERARCHY\n\
            ROOT A\n\
            {\n\
             OFFSET 0 0 0\n\
             CHANNELS 1 Zrotation\n\
             JOINT B\n\
             {\n\
              OFFSET 1 2 3\n\
              CHANNELS 2 Yposition Xrotation\n\
              End Site\n\
              {\n\
               OFFSET 0 0 1\n\
              }\n\
             }\n\
            }\n\
            MOTION\n\
            Frames: 2\n\
            Frame Time: 0.01\n\
            0 5 0\n\
            90 5 90\n\
            ";
        let bvh = parse(text);
        assert_eq!(bvh.joints[1].channels, vec![Channel::Yposition, Channel::Xrotation]);
        let g0 = bvh.global_transforms(0, 1.0, UpAxis::Y);
        // y replaced by the channel, x and z kept from the offset.
        assert!((g0[1].0 - DVec3::new(1.0, 5.0, 3.0)).length() < 1e-12);
        // Root Rz(90): (1,5,3) -> (−5,1,3); child Rx(90) folded into its rotation.
        let g1 = bvh.global_transforms(1, 1.0, UpAxis::Y);
        assert!((g1[1].0 - DVec3::new(-5.0, 1.0, 3.0)).length() < 1e-12);
        let expect = DMat3::from_rotation_z(FRAC_PI_2) * DMat3::from_rotation_x(FRAC_PI_2);
        assert!(g1[1].1.abs_diff_eq(expect, 1e-12));
    }

    #[test]
    fn end_sites_crlf_and_multiple_roots() {
        let text = two_joints("Zrotation Xrotation Yrotation", "1 2 3 0 0 0").replace('\n', "\r\n");
        let bvh = parse(&text);
        assert_eq!(bvh.joints[1].end_site, Some(DVec3::new(0.0, 2.0, 0.0)));
        assert_eq!(bvh.joints[0].end_site, None);
        assert_eq!(bvh.frames, vec![vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0]]);
        assert!((bvh.fps() - 2.0).abs() < 1e-12);
        let two = "HIERARCHY\n\
            ROOT A {\n\
            OFFSET 0 0 0\n\
            CHANNELS 0\n\
            }\n\
            ROOT B {\n\
            OFFSET 1 0 0\n\
            CHANNELS 0\n\
            }\n\
            MOTION\n\
            Frames: 0\n\
            Frame Time: 1\n\
            ";
        let bvh = parse(two);
        assert_eq!(bvh.joints[1].parent, None);
        assert_eq!(bvh.joints[1].offset, DVec3::X);
    }

    #[test]
    fn z_up_conversion_and_inch_unit() {
        let bvh = parse(&two_joints("Zrotation Xrotation Yrotation", "1 2 3 0 0 90"));
        let g = bvh.global_transforms(0, Unit::Inch.metres(), UpAxis::Z);
        // (x, y, z) -> (x, z, −y), in metres.
        assert!((g[0].0 - DVec3::new(1.0, 3.0, -2.0) * 0.0254).length() < 1e-12);
        let t = UpAxis::Z.to_y_up();
        assert!((t.determinant() - 1.0).abs() < 1e-12);
        // Rotations are conjugated: Ry(90°) about the file's Y is, in Y-up axes, a rotation about T·Y = −Z.
        assert!(g[0].1.abs_diff_eq(t * DMat3::from_rotation_y(FRAC_PI_2) * t.transpose(), 1e-12));
        assert!(g[0].1.abs_diff_eq(DMat3::from_rotation_z(-FRAC_PI_2), 1e-12));
        // Child: root Ry(90)·(1,0,0) = (0,0,−1), down in the Z-up file and so (0,−1,0) once Y-up.
        assert!((g[1].0 - g[0].0 - DVec3::NEG_Y * 0.0254).length() < 1e-12);
        assert_eq!(Unit::Inch.metres(), 0.0254);
    }

    #[test]
    fn unit_guess_from_rest_height() {
        let with_height = |h: f64| {
            parse(&format!(
                "HIERARCHY\n\
                    ROOT A\n\
                    {{\n\
                    OFFSET 0 0 0\n\
                    CHANNELS 0\n\
                    End Site\n\
                    {{\n\
                    OFFSET 0 {h} 0\n\
                    }}\n\
                    }}\n\
                    MOTION\n\
                    Frames: 0\n\
                    Frame Time: 1\n\
                    "
            ))
        };
        assert_eq!(Unit::guess(&with_height(1.8)), Unit::Metre);
        assert_eq!(Unit::guess(&with_height(67.0)), Unit::Inch);
        assert_eq!(Unit::guess(&with_height(170.0)), Unit::Centimetre);
        assert_eq!(Unit::guess(&with_height(1750.0)), Unit::Millimetre);
        assert_eq!(Unit::guess(&Bvh::read(Path::new(BOXING_TOES)).unwrap()), Unit::Centimetre);
    }

    #[test]
    fn real_capture_round_trips_through_a_file() {
        let bvh = Bvh::read(Path::new(BOXING_TOES)).unwrap();
        assert_eq!(bvh.frames.len(), 3069);
        assert_eq!(bvh.joints.len(), 21);
        assert!((bvh.fps() - 100.0).abs() < 1e-9);
        assert_eq!(bvh.joints[0].channels.len(), 6);
        assert_eq!(bvh.channel_count(), 6 + 20 * 3);
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("copy.bvh");
        bvh.write(&out).unwrap();
        let again = Bvh::read(&out).unwrap();
        assert_eq!(again.joints, bvh.joints);
        assert_eq!(again.frame_time_s, bvh.frame_time_s);
        let scale = Unit::Centimetre.metres();
        for t in 0..bvh.frames.len() {
            let a = bvh.global_transforms(t, scale, UpAxis::Y);
            let b = again.global_transforms(t, scale, UpAxis::Y);
            for (j, (pa, pb)) in a.iter().zip(&b).enumerate() {
                assert!((pa.0 - pb.0).length() < 1e-4, "frame {t}, joint {j}");
            }
        }
        // Only the final file is left in the directory.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn writer_output_reparses_to_the_same_values() {
        let bvh = parse(&two_joints("Yrotation Xrotation Zrotation", "1.25 -2 3 10.123456789 -0.5 0"));
        let text = bvh.to_string();
        assert!(text.contains("CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation"), "{text}");
        assert!(text.contains("1.25 -2 3 10.123456789 -0.5 0"), "{text}");
        assert_eq!(parse(&text), bvh);
    }

    #[test]
    fn validate_rejects_hand_built_values_that_cannot_be_written() {
        let mut bvh = parse(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0"));
        bvh.frames[0].pop();
        let dir = tempfile::tempdir().unwrap();
        let err = bvh.write(&dir.path().join("x.bvh")).expect_err("short frame").to_string();
        assert!(err.contains("frame 0 has 5 values, expected 6"), "{err}");
        let mut bvh = parse(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0"));
        bvh.joints[1].parent = Some(5);
        assert!(bvh.validate().unwrap_err().to_string().contains("depth-first"));
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = Bvh::read(Path::new("/nonexistent/dir/none.bvh")).expect_err("missing");
        assert!(matches!(err, MotionError::Io { .. }));
        assert!(err.to_string().contains("/nonexistent/dir/none.bvh"), "{err}");
    }

    #[test]
    fn frame_lines_beyond_the_declared_count_are_counted_not_read() {
        let one = "0 0 0 0 0 0";
        let text = two_joints("Zrotation Xrotation Yrotation", &format!("{one}\n{one}\n{one}")).replace("Frames: 1", "Frames: 0");
        let bvh = parse(&text);
        assert_eq!((bvh.frames.len(), bvh.undeclared_frame_lines), (0, 3));
        assert_eq!(parse(&two_joints("Zrotation Xrotation Yrotation", one)).undeclared_frame_lines, 0);
    }

    #[test]
    fn the_cmu_skeleton_is_read_at_its_documented_scale_and_others_are_not() {
        let mut bvh = parse(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0"));
        assert_eq!(Scale::of_known_skeleton(&bvh), None);
        for name in CMU_JOINTS {
            bvh.joints.push(BvhJoint { name: name.to_string(), parent: Some(0), offset: DVec3::X, channels: vec![], end_site: None });
        }
        let (m, whose) = Scale::of_known_skeleton(&bvh).unwrap();
        assert!((m - 0.056444).abs() < 1e-6 && whose.contains("CMU"), "{m} {whose}");
        assert_eq!(Scale::guess(&bvh), Some(Scale::MetresPerUnit(CMU_METRES_PER_UNIT)));
    }

    #[test]
    fn truncated_file_names_expected_and_got() {
        let text = two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0").replace("Frames: 1", "Frames: 3");
        let err = parse_err(&text);
        assert!(err.starts_with("test.bvh:19:") && err.contains("expected 3 frames") && err.contains("got 1"), "{err}");
        // A frame cut short.
        let err = parse_err(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0"));
        assert!(err.starts_with("test.bvh:19:") && err.contains("expected 6 values, got 5"), "{err}");
        // A file cut inside the hierarchy.
        let cut: Vec<&str> = text.lines().take(9).collect();
        let err = parse_err(&cut.join("\n"));
        assert!(err.starts_with("test.bvh:9:") && err.contains("joint `Child` is not closed"), "{err}");
    }

    #[test]
    fn non_numeric_and_non_finite_values_name_line_and_token() {
        let err = parse_err(&two_joints("Zrotation Xrotation Yrotation", "0 0 abc 0 0 0"));
        assert!(err.starts_with("test.bvh:19:") && err.contains("`abc` is not a number"), "{err}");
        let err = parse_err(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 NaN 0 0"));
        assert!(err.starts_with("test.bvh:19:") && err.contains("`NaN` is not finite"), "{err}");
        let err = parse_err(&two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 inf 0"));
        assert!(err.starts_with("test.bvh:19:") && err.contains("`inf`"), "{err}");
        let err = parse_err(
            &two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0").replace("OFFSET 1 0 0", "OFFSET 1 x 0"),
        );
        assert!(err.starts_with("test.bvh:8:") && err.contains("`x`"), "{err}");
    }

    #[test]
    fn bad_channel_declarations() {
        let err = parse_err(&two_joints("Zrotation Xrotation", "0 0 0 0 0"));
        assert!(err.starts_with("test.bvh:5:") && err.contains("declares 6 channels but lists 5"), "{err}");
        let err = parse_err(&two_joints("Zrotation Xrotation Wrotation", "0 0 0 0 0 0"));
        assert!(err.starts_with("test.bvh:5:") && err.contains("unknown channel `Wrotation`"), "{err}");
    }

    #[test]
    fn structural_errors_name_the_line() {
        let good = two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0");
        let err = parse_err(&good.replacen("}\nMOTION", "MOTION", 1));
        assert!(err.starts_with("test.bvh:15:") && err.contains("unbalanced braces"), "{err}");
        let err = parse_err(&good.replacen("}\nMOTION", "}\n}\nMOTION", 1));
        assert!(err.starts_with("test.bvh:16:") && err.contains("unbalanced braces"), "{err}");
        let err = parse_err(&good.replace("MOTION\nFrames: 1\nFrame Time: 0.5\n0 0 0 0 0 0\n", ""));
        assert!(err.starts_with("test.bvh:15:") && err.contains("missing MOTION"), "{err}");
        let err = parse_err(&good.replace("Frame Time: 0.5", ""));
        assert!(err.starts_with("test.bvh:19:") && err.contains("Frame Time:"), "{err}");
        let err = parse_err(&good.replace("Frame Time: 0.5", "Frame Time: 0"));
        assert!(err.starts_with("test.bvh:18:") && err.contains("must be positive"), "{err}");
        let err = parse_err(&good.replace("Frame Time: 0.5", "Frame Time: -0.01"));
        assert!(err.contains("must be positive"), "{err}");
        let err = parse_err(&good.replace("Frames: 1", "Frames: lots"));
        assert!(err.starts_with("test.bvh:17:") && err.contains("`lots`"), "{err}");
        // Frame lines beyond the declared count are ignored.
        assert_eq!(parse(&format!("{good}0 0 0 0 0 0\nnot even numbers\n")).frames.len(), 1);
    }

    #[test]
    fn arbitrary_input_never_panics() {
        let good = two_joints("Zrotation Xrotation Yrotation", "0 0 0 0 0 0");
        // Every prefix, and every line dropped, must give a value or an error.
        for end in 0..good.len() {
            let _ = Bvh::parse(&good[..end], Path::new("p.bvh"));
        }
        let lines: Vec<&str> = good.lines().collect();
        for skip in 0..lines.len() {
            let text: Vec<&str> = lines.iter().enumerate().filter(|(i, _)| *i != skip).map(|(_, l)| *l).collect();
            let _ = Bvh::parse(&text.join("\n"), Path::new("p.bvh"));
        }
        for junk in
            ["", "{", "}", "HIERARCHY\n{", "HIERARCHY\nEnd Site {", "HIERARCHY ROOT", "HIERARCHY\nROOT a { OFFSET"]
        {
            assert!(Bvh::parse(junk, Path::new("p.bvh")).is_err(), "{junk:?}");
        }
        let deep = format!(
            "HIERARCHY\n{}",
            "ROOT a {\n".to_string() + &(0..100_000).map(|i| format!("JOINT b{i} {{\n")).collect::<String>()
        );
        assert!(Bvh::parse(&deep, Path::new("p.bvh")).is_err());
    }
}
