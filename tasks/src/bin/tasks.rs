//! `tasks`: contact-guided manipulation on an arm without force sensors. The arm carries a block
//! to a spot something it cannot see may block (`tasks place`), or pushes a book into a gap that
//! is not quite where it believes (`tasks insert-book`); the CoPRE detector feels contact from the
//! joint signals, the arm stops, retreats, updates its belief of the space and retries elsewhere.
//!
//! Exit codes: 0 success (with `--trials`: the table was printed), 1 the task failed, 2 bad usage
//! or bad input.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use copre_tasks::app;

/// tasks: contact-guided placement and insertion with a proprioceptive contact detector.
#[derive(Debug, Parser)]
#[command(name = "tasks", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Place a carried block on a spot that a cup the robot cannot see may block.
    Place(app::PlaceArgs),
    /// Insert a held book into a gap between standing books that is not where it is believed.
    InsertBook(app::InsertArgs),
}

fn main() -> ExitCode {
    let cli: Cli = copre_tasks::parse_args();
    copre_tasks::install_interrupt_handler();
    copre_tasks::quiet_on_broken_pipe();
    copre_tasks::exit_code(match cli.command {
        Command::Place(a) => app::place(a),
        Command::InsertBook(a) => app::insert_book(a),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_definition_is_consistent() {
        copre_tasks::cli::with_negative_numbers(Cli::command()).debug_assert();
    }
}
