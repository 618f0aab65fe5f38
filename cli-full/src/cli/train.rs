//! `ringside train vqvae|policy`: the reaction policy's training (implemented in ringside-policy).

pub use ringside_policy::cli::TrainArgs as Args;

pub fn run(args: Args) -> anyhow::Result<()> {
    ringside_policy::cli::run_train(args)
}
