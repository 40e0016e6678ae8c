//! `copre bench ...`: speed figures printed by commands (no timed assertions live in tests).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Subcommand, ValueEnum};
use copre_detector::bench::{BenchMethod, inference_bench, train_bench};
use copre_detector::dataset::RunData;
use copre_detector::{ModelArtifact, StreamingDetector};

use crate::usage;

/// Subcommands of `copre bench`.
#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The detector's speed: a method's training windows/s at batch 256 (1 and 2 threads),
    /// its single-window prediction latency, and — given a calibrated model and a recording —
    /// the whole streaming step (window assembly, prediction, residual, scoring, decision) per
    /// sample. The shapes are those of the PyTorch references in `shared/bench/`
    /// (`torch_reference.py` for copre, `torch_next.py` for next).
    Detector {
        /// Joints of the synthetic training benchmark (6 = ARX, 7 = G1; 1–16, the chains copre
        /// reads).
        #[arg(long, default_value_t = 6, value_parser = clap::value_parser!(u8).range(1..=16))]
        joints: u8,
        /// The network to time: CoPRE's transformer, the NEXT baseline's LSTM (2×128, history
        /// 50) or the GRU family's.
        #[arg(long, value_enum, default_value_t = MethodArg::Copre)]
        method: MethodArg,
        /// A calibrated model folder, to time the streaming detector.
        #[arg(long, requires = "recording")]
        model: Option<PathBuf>,
        /// A recording to stream through the model.
        #[arg(long, requires = "model")]
        recording: Option<PathBuf>,
    },
}

/// The networks `copre bench detector` times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// CoPRE's transformer.
    Copre,
    /// The NEXT baseline's LSTM.
    Next,
    /// The GRU family.
    Gru,
}

impl From<MethodArg> for BenchMethod {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Copre => Self::Copre,
            MethodArg::Next => Self::Next,
            MethodArg::Gru => Self::Gru,
        }
    }
}

/// Runs a `copre bench` subcommand.
pub fn run(cmd: BenchCommand) -> anyhow::Result<ExitCode> {
    match cmd {
        BenchCommand::Detector {
            joints,
            method,
            model,
            recording,
        } => {
            let joints = usize::from(joints);
            let method = BenchMethod::from(method);
            println!("{}", method.describe(joints));
            for threads in [1, 2] {
                println!("{}", train_bench(method, threads, joints)?);
            }
            println!("{}", inference_bench(method, joints)?);
            if let (Some(model), Some(recording)) = (model, recording) {
                stream_bench(&model, &recording)?;
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn stream_bench(model: &std::path::Path, recording: &std::path::Path) -> anyhow::Result<()> {
    let artifact = ModelArtifact::load(model).map_err(usage)?;
    let chain = artifact.chain().map_err(usage)?;
    let run = RunData::read(recording, None).map_err(usage)?;
    artifact
        .check_joints(&run.path, &run.meta.joint_names)
        .map_err(usage)?;
    let mut det = StreamingDetector::new(artifact, chain).map_err(usage)?;
    let mut micros = Vec::with_capacity(run.samples.len());
    for s in &run.samples {
        let t0 = Instant::now();
        let out = det.push(s)?;
        let dt = t0.elapsed();
        if out.score.is_some() {
            micros.push(dt.as_secs_f64() * 1e6);
        }
    }
    if micros.is_empty() {
        return Err(usage(anyhow::anyhow!(
            "{}: too short to score a single sample",
            recording.display()
        )));
    }
    micros.sort_by(f64::total_cmp);
    let q = |p: f64| micros[((micros.len() - 1) as f64 * p).round() as usize];
    println!(
        "streaming detector step (one thread, {} scored samples): p50 {:.0} µs, p90 {:.0} µs, max {:.0} µs",
        micros.len(),
        q(0.5),
        q(0.9),
        q(1.0)
    );
    Ok(())
}
