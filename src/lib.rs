//! The `ringside` command line as a library: the commands that need no policy (shared by the `ringside`
//! binary and by `ringside-full`, which adds the rest), how input files are opened, progress bars and the
//! error message.

#![warn(missing_docs)]

pub mod cli;
pub mod input;
pub mod progress;

/// Lets a closed pipe end the process quietly, as it ends `cat` (`ringside study DIR --json | head -c 1`):
/// Rust ignores SIGPIPE, so every print to a closed pipe would fail, and `println!` panics on that.
pub fn quiet_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: restores the default disposition of one signal at start-up, before any thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// `RINGSIDE_PARSE_ONLY` set: a command line is parsed (and refused if clap refuses it), not run; the docs'
/// tests check every command the README and the book show this way.
pub fn parse_only() -> bool {
    std::env::var_os("RINGSIDE_PARSE_ONLY").is_some()
}

/// The error and its causes joined by `: `, each said once: an error that wraps another usually repeats its
/// text (`path: No such file` over `No such file`), which anyhow's `{:#}` would print twice.
pub fn error_message(e: &anyhow::Error) -> String {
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

/// Prints the outcome of a command as the CLI does: nothing on success, `ringside: error: …` and status 1
/// on failure.
pub fn exit_code(result: anyhow::Result<()>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ringside: error: {}", error_message(&e));
            std::process::ExitCode::FAILURE
        }
    }
}
