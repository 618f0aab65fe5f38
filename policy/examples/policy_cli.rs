//! Stand-alone runner of the `ringside train` / `ringside average` / `ringside bench policy` subcommands, usable before the root
//! CLI wires them: `cargo run -p ringside-policy --release --example policy_cli -- train vqvae --data D ...`.
use clap::{Parser, Subcommand};
use ringside_policy::cli;

#[derive(Parser)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    Train(cli::TrainArgs),
    Average(cli::AverageArgs),
    Bench(cli::BenchArgs),
}

fn main() -> std::process::ExitCode {
    let r = match Cli::parse().cmd {
        Cmd::Train(a) => cli::run_train(a),
        Cmd::Average(a) => cli::run_average(a),
        Cmd::Bench(a) => cli::run_bench(a),
    };
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ringside: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
