//! Command-line arguments (clap derive). Each subcommand's arguments live
//! next to its implementation in `commands/<name>.rs`; adding a subcommand
//! is one file there, one variant here and one arm in `commands::run`.

use clap::{Parser, Subcommand};

use crate::commands;

/// Motion-intention recognition and haptic assistance for teleoperation.
#[derive(Debug, Parser)]
#[command(name = "intent", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the paper's experiment in simulation and print the measured tables
    /// beside the paper's; write summary.json, figures and MCAP logs.
    Demo(commands::demo::Args),
    /// Show the channels, schemas, encodings, message counts and time range
    /// of an MCAP log, and which topic `replay` would use.
    Inspect(commands::inspect::Args),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inspect_parses_file_and_json_flag() {
        let cli = Cli::try_parse_from(["intent", "inspect", "a.mcap", "--json"]);
        let Ok(Cli {
            command: Command::Inspect(args),
        }) = cli
        else {
            panic!("did not parse: {cli:?}");
        };
        assert_eq!(args.log, std::path::PathBuf::from("a.mcap"));
        assert!(args.json);
    }

    #[test]
    fn missing_file_is_a_usage_error() {
        let err = Cli::try_parse_from(["intent", "inspect"]).unwrap_err();
        assert_eq!(err.kind(), clap::error::ErrorKind::MissingRequiredArgument);
    }

    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        Cli::command().debug_assert();
    }
}
