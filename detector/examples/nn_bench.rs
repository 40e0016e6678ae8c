//! Prints the engine's speed figures: training windows/s at batch 256 (L = 20, H = 3, 6 joints) on
//! 1 and 2 threads, and single-window inference latency. Run with
//! `cargo run --release -p copre_detector --example nn_bench [joints]`.

use std::process::ExitCode;

use copre_detector::nn::bench::{run_inference_bench, run_train_bench};

fn main() -> ExitCode {
    let joints = match std::env::args().nth(1).map(|a| a.parse::<usize>()) {
        None => 6,
        Some(Ok(j)) if j > 0 => j,
        Some(_) => {
            eprintln!("usage: nn_bench [joints]");
            return ExitCode::from(2);
        }
    };
    for threads in [1, 2] {
        match run_train_bench(threads, joints) {
            Ok(f) => println!("{f}"),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    match run_inference_bench(joints) {
        Ok(f) => println!("{f}"),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    ExitCode::SUCCESS
}
