//! One module per subcommand; each exposes `Args` (clap) and `run`.

pub mod adapt;
pub mod choice;
mod common;
pub mod demo;
pub mod eval;
pub mod inspect;
#[cfg(feature = "live")]
pub mod live;
#[cfg(not(feature = "live"))]
pub mod live_missing;
mod reference;
pub mod replay;
pub mod sim;
pub mod study;
pub mod train;

use crate::cli::{Cli, Command};

/// How a command that did not fail finished.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Everything as expected (exit 0).
    Success,
    /// Finished, but warnings were printed (exit 3).
    Warnings,
    /// A child process's own exit code, passed through (`intent study`).
    Exit(u8),
}

/// An error of how the command was called or of its environment (a
/// missing interpreter or Python package): exit 2, as clap's usage errors,
/// since nothing was run.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

impl Outcome {
    /// `Warnings` when `warned`, else `Success`.
    pub fn from_warnings(warned: bool) -> Self {
        if warned {
            Self::Warnings
        } else {
            Self::Success
        }
    }
}

/// Runs the chosen subcommand.
pub fn run(cli: Cli) -> anyhow::Result<Outcome> {
    match cli.command {
        Command::Adapt(args) => adapt::run(&args),
        Command::Demo(args) => demo::run(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Sim(args) => sim::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Eval(args) => eval::run(&args),
        Command::Study(args) => study::run(&args),
        #[cfg(feature = "live")]
        Command::Live(args) => live::run(&args),
        #[cfg(not(feature = "live"))]
        Command::Live(args) => live_missing::run(&args),
    }
}
