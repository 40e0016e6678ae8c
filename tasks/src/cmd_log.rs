//! `copre log ...`: inspect a recording.

use std::process::ExitCode;

use clap::Subcommand;

/// Subcommands of `copre log`.
#[derive(Debug, Subcommand)]
pub enum LogCommand {
    /// Print a recording's channels, message counts, duration and rate.
    Info {
        /// The MCAP file.
        file: std::path::PathBuf,
    },
}

/// Runs a `copre log` subcommand.
pub fn run(cmd: LogCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        LogCommand::Info { .. } => anyhow::bail!("not built yet"),
    }
}
