//! The commands that need no policy, one module each: they start without loading libtorch. The others
//! (`bout`, `synth`, `train`, `bench`) live in `cli-full/` and run in the `ringside-full` binary, which
//! `ringside` starts for them.

pub mod convert;
pub mod crosscheck;
pub mod crosscheck_dynamic;
pub mod inspect;
pub mod physics;
pub mod report;
pub mod study;
pub mod study_plots;
pub mod track;
pub mod view;
pub mod windows;
