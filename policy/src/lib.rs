//! ringside-policy: a Rust (tch) re-implementation of Ready-to-React (ICLR 2025), specified in
//! `shared/reference/ready-to-react.md`: the VQ-VAE motion tokenizer (stage 1), the history encoder, the
//! causal condition transformer, the x0-predicting diffusion head with DDIM, the online motion decoder
//! (stage 2), the sparse-control variant, training, checkpoints, the per-fighter history buffer and
//! `act(own, opponent) -> next 4 frames`.

#![warn(missing_docs)]

pub mod average;
pub mod bench;
pub mod bench_train;
pub mod checkpoint;
pub mod cli;
pub mod condition;
pub mod config;
pub mod data;
pub mod decoder;
pub mod diffusion;
pub mod ema;
pub mod error;
pub mod eval;
pub mod history;
pub mod model;
pub mod numerics;
pub mod optim;
pub mod policy;
pub mod query;
pub mod testutil;
pub mod train;
pub mod transformer;
pub mod vqvae;

pub use config::PolicyConfig;
pub use error::{PolicyError, Result};
pub use history::History;
pub use policy::{Policy, Prediction};
pub use query::{Control, LatentChoice, Query, SignalSource};

/// Sets libtorch's intra-op threads to `n` and inter-op threads to 1 (the recipe: libtorch's OpenMP
/// otherwise competes with the physics loop for the cores).
/// libtorch refuses a second inter-op setting once parallel work has started; that is ignored here.
pub fn set_threads(n: usize) {
    numerics::pin();
    tch::set_num_threads(n.max(1) as i32);
    static INTEROP: std::sync::Once = std::sync::Once::new();
    INTEROP.call_once(|| {
        let _ = std::panic::catch_unwind(|| tch::set_num_interop_threads(1));
    });
}

/// Serialises tests that use libtorch's global RNG (`tch::manual_seed`).
#[cfg(test)]
pub(crate) static TORCH_RNG_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
