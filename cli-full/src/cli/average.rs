//! `ringside average`: the weight average of fine-tunes of one model (implemented in ringside-policy).

pub use ringside_policy::cli::AverageArgs as Args;

pub fn run(args: Args) -> anyhow::Result<()> {
    ringside_policy::cli::run_average(args)
}
