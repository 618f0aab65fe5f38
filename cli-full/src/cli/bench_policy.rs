//! `ringside bench policy`: ms per generated frame per fighter, Rust against the PyTorch reference.

pub use ringside_policy::cli::BenchArgs as Args;

pub fn run(args: Args) -> anyhow::Result<()> {
    ringside_policy::cli::run_bench(args)
}
