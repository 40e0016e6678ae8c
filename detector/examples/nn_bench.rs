//! Prints the engine's speed figures: training windows/s at batch 256 (L = 20, H = 3, 6 joints) on
//! 1 and 2 threads, and single-window inference latency. Run with
//! `cargo run --release -p copre_detector --example nn_bench [joints] [--exclusion on|off]
//! [--decoding direct|autoregressive]`; the options pick an ablation variant of the training
//! figures (the inference figure is always the paper's variant).

use std::process::ExitCode;

use copre_detector::nn::bench::{run_inference_bench, run_train_bench_for};
use copre_detector::nn::{Decoding, TransformerConfig};

const USAGE: &str =
    "usage: nn_bench [joints] [--exclusion on|off] [--decoding direct|autoregressive]";

fn parse() -> Result<(usize, TransformerConfig), String> {
    let mut joints = 6;
    let (mut exclusion, mut decoding) = (true, Decoding::Direct);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--exclusion" => {
                exclusion = match args.next().as_deref() {
                    Some("on") => true,
                    Some("off") => false,
                    other => return Err(format!("--exclusion takes on or off, got {other:?}")),
                }
            }
            "--decoding" => {
                decoding = match args.next().as_deref() {
                    Some("direct") => Decoding::Direct,
                    Some("autoregressive") => Decoding::Autoregressive,
                    other => {
                        return Err(format!(
                            "--decoding takes direct or autoregressive, got {other:?}"
                        ));
                    }
                }
            }
            n => match n.parse::<usize>() {
                Ok(j) if j > 0 => joints = j,
                _ => return Err(format!("unexpected argument {n:?}")),
            },
        }
    }
    let cfg = TransformerConfig {
        state_exclusion: exclusion,
        decoding,
        ..TransformerConfig::paper(joints)
    };
    cfg.validate().map_err(|e| e.to_string())?;
    Ok((joints, cfg))
}

fn main() -> ExitCode {
    let (joints, cfg) = match parse() {
        Ok(v) => v,
        Err(e) => {
            eprintln!("{e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    println!(
        "variant: state exclusion {}, {:?} decoding",
        if cfg.state_exclusion { "on" } else { "off" },
        cfg.decoding
    );
    for threads in [1, 2] {
        match run_train_bench_for(threads, &cfg) {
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
