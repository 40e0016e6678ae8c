//! `copre model ...`: inspect a URDF model.

use std::process::ExitCode;

use clap::Subcommand;

/// Subcommands of `copre model`.
#[derive(Debug, Subcommand)]
pub enum ModelCommand {
    /// Load a URDF and print its joints, limits, mass, tool pose and gravity torques.
    Check {
        /// The URDF file.
        urdf: std::path::PathBuf,
        /// Base link of the chain (default: the URDF's root link).
        #[arg(long)]
        base: Option<String>,
        /// Tip link of the chain (default: the single leaf below the base).
        #[arg(long)]
        tip: Option<String>,
        /// Joint positions in rad, comma separated (default: all zero).
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        q: Option<Vec<f64>>,
    },
}

/// Runs a `copre model` subcommand.
pub fn run(cmd: ModelCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        ModelCommand::Check { .. } => anyhow::bail!("not built yet"),
    }
}
