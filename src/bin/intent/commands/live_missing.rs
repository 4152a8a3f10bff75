//! `intent live` in a build without the feature `live`: says how to build
//! it instead of clap's "unrecognized subcommand".

use super::{Outcome, UsageError};

/// Whatever was given to `intent live`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The arguments of `intent live` (not read: this build has no loop).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub rest: Vec<String>,
}

/// The command that builds `intent live`.
pub const BUILD_LIVE: &str = "cargo build --release --features live";

/// Exit 2 with the build command.
pub fn run(_: &Args) -> anyhow::Result<Outcome> {
    Err(UsageError(format!(
        "this intent was built without the ROS 2 loop (feature `live`); build it with: {BUILD_LIVE}"
    ))
    .into())
}
