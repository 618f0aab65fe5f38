//! ringside-env: the bout loop that couples the fighters' controllers and the physics ([`Env`]: `reset`,
//! `step`), its observations and rewards, a batched [`VecEnv`], and the scripted boxer and synthetic
//! sparring generator ([`sparring`]).

#![warn(missing_docs)]

pub mod body;
pub mod body_observation;
pub mod brain;
pub mod chunk_blend;
pub mod config;
pub mod contact_view;
pub mod env;
pub mod fighter;
pub mod observation;
pub mod render;
pub mod shaping;
pub mod sparring;
pub mod start;
pub mod vec_env;

pub use config::{ActionMode, ControllerKind, EnvConfig, PolicyFeedback, RewardWeights};
pub use fighter::{Fighter, Opponent};
pub use body_observation::BODY_STATE_DIM;
pub use env::{obs_dim, Env, EnvError, RewardTerms, Step, StepInfo, FIGHTER_NAMES, FPS};
pub use observation::OBS_DIM;
pub use vec_env::{VecEnv, VecStep};
