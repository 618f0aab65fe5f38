//! The `ringside` command line. The commands that need no policy run here, without libtorch, so they start
//! in milliseconds; `bout`, `synth`, `train`, `average`, `bench` and `numerics` are handed, with their arguments, to the
//! `ringside-full` binary beside this one (it links libtorch through the policy and the env).

use std::ffi::OsString;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use ringside_cli::cli;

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
    /// Run the physics over a two-fighter bout: contacts, penetration, hits, blocks; correct it (mode resolve).
    Physics(cli::physics::Args),
    /// Track one fighter's motion with a simulated body (mode dynamic's): joint error, the assist it needs, falls.
    Track(cli::track::Args),
    /// Compare Rapier's contacts with MuJoCo's on the same capsules.
    Crosscheck(cli::crosscheck::Args),
    /// Physical-plausibility figures of sets of bouts (files or folders), per bout and pooled, side by side with --against.
    Study(cli::study::Args),
    /// Write a bout as one self-contained HTML page: the capsule bodies moving, contacts and hits marked, the series beside.
    View(cli::view::Args),
    /// Cut the stretches of bouts around their punches into bouts of their own (training data from a policy's own bouts).
    Windows(cli::windows::Args),
    /// Generate the synthetic sparring set: N bouts of two scripted boxers on the real capture, with labels.
    #[command(disable_help_flag = true)]
    Synth(Forwarded),
    /// Train the reaction policy (VQ-VAE or stage 2) on two-fighter bouts.
    #[command(disable_help_flag = true)]
    Train(Forwarded),
    /// Average the weights of fine-tunes of one model (and that model): WiSE-FT, model soups.
    #[command(disable_help_flag = true)]
    Average(Forwarded),
    /// Generate a two-fighter bout through the coupled loop (the main job) and summarise it.
    #[command(disable_help_flag = true)]
    Bout(Forwarded),
    /// Benchmarks that print their figures and the ratio against a peer measured in the same run.
    #[command(disable_help_flag = true)]
    Bench(Forwarded),
    /// Which numerics the policy runs here (pinned or native), and whether they compute the reference bits.
    #[command(disable_help_flag = true)]
    Numerics(Forwarded),
}

/// The arguments of a command that `ringside-full` runs, passed on as they are (`--help` included).
#[derive(clap::Args)]
struct Forwarded {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<OsString>,
}

fn main() -> ExitCode {
    ringside_cli::quiet_on_broken_pipe();
    let cli = Cli::parse();
    let result = match cli.command {
        // ringside-full parses these itself, RINGSIDE_PARSE_ONLY or not.
        Command::Synth(f) => forward("synth", f),
        Command::Train(f) => forward("train", f),
        Command::Average(f) => forward("average", f),
        Command::Bout(f) => forward("bout", f),
        Command::Bench(f) => forward("bench", f),
        Command::Numerics(f) => forward("numerics", f),
        _ if ringside_cli::parse_only() => Ok(()),
        Command::Inspect(a) => cli::inspect::run(a),
        Command::Convert(a) => cli::convert::run(a),
        Command::Report(a) => cli::report::run(a),
        Command::Physics(a) => cli::physics::run(a),
        Command::Crosscheck(a) => cli::crosscheck::run(a),
        Command::Track(a) => cli::track::run(a),
        Command::Study(a) => cli::study::run(a),
        Command::View(a) => cli::view::run(a),
        Command::Windows(a) => cli::windows::run(a),
    };
    ringside_cli::exit_code(result)
}

/// The `ringside-full` binary: beside this one, or where `RINGSIDE_FULL` points.
fn full_binary() -> Result<PathBuf> {
    if let Some(path) = std::env::var_os("RINGSIDE_FULL") {
        return Ok(PathBuf::from(path));
    }
    let me = std::env::current_exe().context("cannot find the ringside binary's own path")?;
    Ok(me.with_file_name(format!("ringside-full{}", std::env::consts::EXE_SUFFIX)))
}

/// Replaces this process with `ringside-full COMMAND ARGS...`; returns only on failure.
fn forward(command: &str, f: Forwarded) -> Result<()> {
    let full = full_binary()?;
    if !full.is_file() {
        anyhow::bail!(
            "`ringside {command}` runs in {}, which is missing (build it: cargo build --release -p ringside-full)",
            full.display()
        );
    }
    let mut cmd = std::process::Command::new(&full);
    cmd.arg(command).args(&f.args);
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        Err(e).with_context(|| format!("cannot start {}", full.display()))
    }
    #[cfg(not(unix))]
    {
        let status = cmd.status().with_context(|| format!("cannot start {}", full.display()))?;
        std::process::exit(status.code().unwrap_or(1));
    }
}
