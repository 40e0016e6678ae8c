//! The `copre` command-line tool: a thin layer over the library crates.
//!
//! Exit codes: 0 success, 1 the task ran and failed, 2 bad usage or bad input.

mod cmd_ablate;
mod cmd_bench;
mod cmd_benchmark;
mod cmd_detect;
mod cmd_eval;
mod cmd_import;
mod cmd_log;
mod cmd_model;
mod cmd_sim;
mod import_map;
mod logs_bench;
mod model_check;
mod model_fit;
mod report;
mod velocity_fit;

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use copre_tasks::app;
pub use copre_tasks::{UsageError, usage};

/// copre: weak-contact detection from joint signals, and contact-guided manipulation.
#[derive(Debug, Parser)]
#[command(name = "copre", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect robot models.
    #[command(subcommand)]
    Model(cmd_model::ModelCommand),
    /// Inspect recordings.
    #[command(subcommand)]
    Log(cmd_log::LogCommand),
    /// Import logs of any arm (CSV through a column map) as copre recordings.
    #[command(subcommand)]
    Import(cmd_import::ImportCommand),
    /// Simulate the arms and their scenes.
    #[command(subcommand)]
    Sim(cmd_sim::SimCommand),
    /// Print speed figures.
    #[command(subcommand)]
    Bench(cmd_bench::BenchCommand),
    /// Train the detector's predictor on contact-free recordings.
    Train(cmd_detect::TrainArgs),
    /// Calibrate a model's threshold on contact-free recordings.
    Calibrate(cmd_detect::CalibrateArgs),
    /// Run a model over a recording: contact events, and optionally a copy with its output.
    Detect(cmd_detect::DetectArgs),
    /// The paper's detection benchmark on the simulated arms: report.md, results.json, plots.
    Benchmark(cmd_benchmark::BenchmarkArgs),
    /// One ablation study of the paper (same outputs as `benchmark`).
    Ablate(cmd_ablate::AblateArgs),
    /// Event recall, latency and FA_t of a model on labelled logs.
    Eval(cmd_eval::EvalArgs),
    /// Contact-guided placement of a carried block near a cup the robot cannot see (the same
    /// as `tasks place`, the manipulation application's command).
    Place(app::PlaceArgs),
    /// Contact-guided insertion of a held book into a gap between standing books (the same as
    /// `tasks insert-book`).
    InsertBook(app::InsertArgs),
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Model(cmd) => cmd_model::run(cmd),
        Command::Log(cmd) => cmd_log::run(cmd),
        Command::Import(cmd) => cmd_import::run(cmd),
        Command::Sim(cmd) => cmd_sim::run(cmd),
        Command::Bench(cmd) => cmd_bench::run(cmd),
        Command::Train(a) => cmd_detect::train(a),
        Command::Calibrate(a) => cmd_detect::calibrate(a),
        Command::Detect(a) => cmd_detect::detect(a),
        Command::Benchmark(a) => cmd_benchmark::run(a),
        Command::Ablate(a) => cmd_ablate::run(a),
        Command::Eval(a) => cmd_eval::run(a),
        Command::Place(a) => app::place(a),
        Command::InsertBook(a) => app::insert_book(a),
    }
}

fn main() -> ExitCode {
    let cli = copre_tasks::parse_args();
    copre_tasks::install_interrupt_handler();
    copre_tasks::quiet_on_broken_pipe();
    copre_tasks::exit_code(run(cli))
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
