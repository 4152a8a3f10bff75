//! The `intent` command line.

use std::process::ExitCode;

fn main() -> ExitCode {
    eprintln!("intent: no commands yet");
    ExitCode::from(1)
}
