//! The `intent` command line. `main` is the one place where outcomes become
//! exit codes: 0 ok, 1 error, 2 usage (clap, or a missing interpreter or
//! package: nothing ran), 3 finished with warnings (for example a truncated
//! log read up to the fault); `intent study` passes its runner's code through.

mod cli;
mod commands;

use std::process::ExitCode;

use clap::Parser;

use commands::Outcome;

/// Exit code when the command finished but reported warnings.
const EXIT_WARNINGS: u8 = 3;
/// Exit code for errors.
const EXIT_ERROR: u8 = 1;
/// Exit code for usage errors (the same as clap's own).
const EXIT_USAGE: u8 = 2;

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are "errors" to clap that go to stdout.
            let code = if e.use_stderr() { EXIT_USAGE } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match commands::run(cli) {
        Ok(Outcome::Success) => ExitCode::SUCCESS,
        Ok(Outcome::Warnings) => ExitCode::from(EXIT_WARNINGS),
        Ok(Outcome::Exit(code)) => ExitCode::from(code),
        Err(e) => {
            eprintln!("intent: error: {}", message(&e));
            if e.is::<commands::UsageError>() {
                ExitCode::from(EXIT_USAGE)
            } else {
                ExitCode::from(EXIT_ERROR)
            }
        }
    }
}

/// The error and its causes joined by ": ", leaving out a cause whose text
/// the message already holds (many errors print their source in their own
/// message and also return it as `source()`).
fn message(error: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if out.contains(&text) {
            continue;
        }
        if !out.is_empty() {
            out.push_str(": ");
        }
        out.push_str(&text);
    }
    out
}
