//! The `ringside` command line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cli;
mod input;
mod progress;

#[derive(Parser)]
#[command(name = "ringside", version, about = "Physics-coupled two-fighter boxing: motion files, bouts and reports")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Describe a motion file: format, frame rate, frames, joints and how they map onto the 21-joint skeleton.
    Inspect(cli::inspect::Args),
    /// Convert between BVH and the bout .npz (one fighter or two), optionally resampled.
    Convert(cli::convert::Args),
    /// Motion-quality metrics of a file at the model rate: jitter, foot sliding, root orientation, feature round trip.
    Report(cli::report::Args),
    /// Generate the synthetic sparring set: N bouts of two scripted boxers on the real capture, with labels.
    Synth(cli::synth::Args),
    /// Train the reaction policy (VQ-VAE or stage 2) on two-fighter bouts.
    Train(cli::train::Args),
    /// Generate a two-fighter bout through the coupled loop (the main job) and summarise it.
    Bout(cli::bout::Args),
    /// Run the physics over a two-fighter bout: contacts, penetration, hits, blocks; correct it (mode resolve).
    Physics(cli::physics::Args),
    /// Compare Rapier's contacts with MuJoCo's on the same capsules.
    Crosscheck(cli::crosscheck::Args),
    /// Benchmarks that print their figures and the ratio against a peer measured in the same run.
    #[command(subcommand)]
    Bench(cli::bench::Which),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Convert(a) => cli::convert::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Synth(a) => cli::synth::run(a),
        Command::Train(a) => cli::train::run(a),
        Command::Bout(a) => cli::bout::run(a),
        Command::Physics(a) => cli::physics::run(a),
        Command::Crosscheck(a) => cli::crosscheck::run(a),
        Command::Bench(w) => cli::bench::run(w),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ringside: error: {}", error_message(&e));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes joined by `: `, each said once: an error that wraps another usually repeats its
/// text (`path: No such file` over `No such file`), which anyhow's `{:#}` would print twice.
fn error_message(e: &anyhow::Error) -> String {
    let mut message = String::new();
    for cause in e.chain() {
        let text = cause.to_string();
        if !message.contains(&text) {
            if !message.is_empty() {
                message.push_str(": ");
            }
            message.push_str(&text);
        }
    }
    message
}
