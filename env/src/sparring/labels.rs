//! Action labels and the reviewed cut-point file of the capture (`assets/mocap/Boxing_Toes.labels.json`).

use std::path::Path;

use anyhow::{bail, Context, Result};
use serde::Deserialize;

/// Every action a synthetic fighter can be labelled with, in label-id order (the `action_labels` array of a
/// bout stores `Action as i32`; the names are in the bout metadata under `action_label_names`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Action {
    /// In guard, standing.
    Guard = 0,
    /// A step forward.
    StepForward,
    /// A step back.
    StepBack,
    /// A step to the fighter's left.
    StepLeft,
    /// A step to the fighter's right.
    StepRight,
    /// A turn on the spot.
    Pivot,
    /// A lead-hand straight punch.
    Jab,
    /// A rear-hand straight punch.
    Cross,
    /// A lead-hand hook.
    LeadHook,
    /// A lead-hand uppercut.
    LeadUppercut,
    /// A high guard against a punch.
    Block,
    /// A slip: the head moved sideways out of the punch's line.
    Slip,
    /// A duck under the punch.
    Duck,
    /// The reaction to a light hit.
    HitLight,
    /// The reaction to a heavy hit.
    HitHeavy,
    /// Going down, knocked down.
    Down,
    /// Getting up after a knockdown.
    GetUp,
}

impl Action {
    /// Every action, in id order.
    pub const ALL: [Action; 17] = [
        Action::Guard,
        Action::StepForward,
        Action::StepBack,
        Action::StepLeft,
        Action::StepRight,
        Action::Pivot,
        Action::Jab,
        Action::Cross,
        Action::LeadHook,
        Action::LeadUppercut,
        Action::Block,
        Action::Slip,
        Action::Duck,
        Action::HitLight,
        Action::HitHeavy,
        Action::Down,
        Action::GetUp,
    ];

    /// The label's name, as the bout metadata and the labels file write it.
    pub fn name(self) -> &'static str {
        match self {
            Action::Guard => "guard",
            Action::StepForward => "step_forward",
            Action::StepBack => "step_back",
            Action::StepLeft => "step_left",
            Action::StepRight => "step_right",
            Action::Pivot => "pivot",
            Action::Jab => "jab",
            Action::Cross => "cross",
            Action::LeadHook => "lead_hook",
            Action::LeadUppercut => "lead_uppercut",
            Action::Block => "block",
            Action::Slip => "slip",
            Action::Duck => "duck",
            Action::HitLight => "hit_light",
            Action::HitHeavy => "hit_heavy",
            Action::Down => "down",
            Action::GetUp => "get_up",
        }
    }

    /// The action of a label name.
    pub fn from_name(name: &str) -> Option<Action> {
        Action::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The label id a bout stores.
    pub fn id(self) -> i32 {
        self as i32
    }

    /// The action of a label id.
    pub fn from_id(id: i32) -> Option<Action> {
        Action::ALL.get(usize::try_from(id).ok()?).copied()
    }

    /// Punches: the attack onsets of the reaction statistics.
    pub fn is_attack(self) -> bool {
        matches!(
            self,
            Action::Jab | Action::Cross | Action::LeadHook | Action::LeadUppercut
        )
    }

    /// Defensive actions: what the reaction statistics look for after an attack onset.
    pub fn is_defence(self) -> bool {
        matches!(self, Action::Block | Action::Slip | Action::Duck)
    }

    /// Actions with no clip of their own: a guard clip with a procedural layer (see the labels file).
    pub fn is_procedural(self) -> bool {
        self.is_defence()
    }

    /// Steps: the footwork clips.
    pub fn is_step(self) -> bool {
        matches!(
            self,
            Action::StepForward
                | Action::StepBack
                | Action::StepLeft
                | Action::StepRight
                | Action::Pivot
        )
    }

    /// The names of all labels, in id order.
    pub fn names() -> Vec<&'static str> {
        Action::ALL.iter().map(|a| a.name()).collect()
    }
}

/// Which hand throws a punch, relative to the stance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StanceHand {
    /// The lead hand (left for orthodox).
    Lead,
    /// The rear hand (right for orthodox).
    Rear,
}

/// One labelled segment of the capture, frames at the file's rate, `end` exclusive.
#[derive(Clone, Debug, Deserialize)]
pub struct Segment {
    /// The action label's name.
    pub label: String,
    /// First frame, at the capture's rate.
    pub start: usize,
    /// End frame (exclusive), at the capture's rate.
    pub end: usize,
    /// Frame of the punch's full extension (punches only).
    #[serde(default)]
    pub apex: Option<usize>,
    /// Punches: the punching hand.
    #[serde(default)]
    pub hand: Option<StanceHand>,
    /// The reviewer's notes.
    #[serde(default)]
    pub notes: String,
}

/// Stance of the capture: which foot leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Stance {
    /// Left foot and hand forward.
    Orthodox,
    /// Right foot and hand forward.
    Southpaw,
}

impl Stance {
    /// The stance's name.
    pub fn name(self) -> &'static str {
        match self {
            Stance::Orthodox => "orthodox",
            Stance::Southpaw => "southpaw",
        }
    }
    /// The other stance (the capture mirrored left to right).
    pub fn mirrored(self) -> Stance {
        match self {
            Stance::Orthodox => Stance::Southpaw,
            Stance::Southpaw => Stance::Orthodox,
        }
    }
}

/// The reviewed labels file.
#[derive(Clone, Debug, Deserialize)]
pub struct LabelFile {
    /// The capture the labels are for.
    pub source: String,
    /// Frame rate of the capture, frames per second.
    pub fps: f64,
    /// Frames of the capture.
    pub frames: usize,
    /// The stance of the capture's boxer.
    pub stance: Stance,
    /// The labelled segments, in order.
    pub segments: Vec<Segment>,
}

impl LabelFile {
    /// Reads and parses a labels file.
    pub fn read(path: &Path) -> Result<LabelFile> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        let file: LabelFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a sparring labels file", path.display()))?;
        Ok(file)
    }

    /// Checks every segment against a capture of `frames` frames at `fps`: known label, non-empty range inside
    /// the capture, punches with an apex inside their range and a hand, no apex or hand on other labels.
    pub fn validate(&self, frames: usize, fps: f64, what: &str) -> Result<()> {
        if (self.fps - fps).abs() > 1e-6 {
            bail!(
                "{what}: labels are at {} fps, the capture at {fps}",
                self.fps
            );
        }
        if self.frames != frames {
            bail!(
                "{what}: labels are for {} frames, the capture has {frames}",
                self.frames
            );
        }
        for (i, s) in self.segments.iter().enumerate() {
            let at = || format!("{what}: segment {i} (`{}` {}..{})", s.label, s.start, s.end);
            let Some(action) = Action::from_name(&s.label) else {
                bail!(
                    "{}: unknown label; known: {}",
                    at(),
                    Action::names().join(", ")
                );
            };
            if action.is_procedural() {
                bail!("{}: `{}` is procedural and has no segment", at(), s.label);
            }
            if s.start >= s.end || s.end > frames {
                bail!("{}: range must be non-empty and inside 0..{frames}", at());
            }
            if s.end - s.start < 10 {
                bail!("{}: shorter than 0.1 s", at());
            }
            match (action.is_attack(), s.apex, s.hand) {
                (true, Some(a), Some(_)) if a > s.start && a < s.end => {}
                (true, Some(_), Some(_)) => bail!("{}: apex outside the segment", at()),
                (true, _, _) => bail!("{}: a punch needs `apex` and `hand`", at()),
                (false, None, None) => {}
                (false, _, _) => bail!("{}: only punches have `apex` and `hand`", at()),
            }
        }
        for action in [
            Action::Guard,
            Action::StepForward,
            Action::StepBack,
            Action::HitLight,
        ] {
            if !self.segments.iter().any(|s| s.label == action.name()) {
                bail!(
                    "{what}: no `{}` segment; the scripted boxer needs one",
                    action.name()
                );
            }
        }
        if !self
            .segments
            .iter()
            .any(|s| Action::from_name(&s.label).is_some_and(Action::is_attack))
        {
            bail!("{what}: no punch segment");
        }
        Ok(())
    }
}
