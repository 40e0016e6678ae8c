//! Training the benchmark's models: the budget, one job's thread slot and progress, and every
//! model a run needs trained as concurrent jobs.

use std::collections::BTreeMap;
use std::time::Instant;

use anyhow::Context as _;
use copre_detector::ModelArtifact;
use copre_detector::dataset::RunData;
use copre_detector::method::{Method, MethodConfig, train_method};
use copre_detector::nn::window_model::SHARD_WINDOWS;
use copre_robot::Chain;

use crate::report::results::TrainInfo;

use super::{Dataset, ModelSpec, Variant};

/// Training settings of a run.
#[derive(Clone, Copy, Debug)]
pub struct TrainBudget {
    /// Most epochs.
    pub max_epochs: usize,
    /// Patience.
    pub patience: usize,
}

/// A trained model of one seed.
pub struct Trained {
    /// The artefact (uncalibrated).
    pub artifact: ModelArtifact,
    /// Training facts.
    pub info: TrainInfo,
}

/// How one training job runs: its thread count and where its progress bar and summary line go.
#[derive(Clone, Copy, Default)]
pub struct JobSlot<'a> {
    /// Threads of the job (`None`: the machine's).
    pub threads: Option<usize>,
    /// The bars of concurrent jobs (`None`: a bar of its own on stderr).
    pub bars: Option<&'a indicatif::MultiProgress>,
}

impl JobSlot<'_> {
    fn println(&self, line: &str) {
        match self.bars {
            // A failed write to the terminal loses a progress line, nothing else.
            Some(mp) if !mp.is_hidden() => {
                let _ = mp.println(line);
            }
            // Bars are hidden when stderr is not a terminal; the lines still go there.
            _ => eprintln!("{line}"),
        }
    }
}

/// Trains `spec` for `seed` with progress on stderr.
///
/// # Errors
/// The detector's training errors.
pub fn train(
    ds: &Dataset,
    spec: &ModelSpec,
    seed: u64,
    budget: TrainBudget,
    step: &str,
    slot: JobSlot<'_>,
) -> anyhow::Result<Trained> {
    train_on(
        &ds.train,
        &ds.validation,
        &ds.chain,
        spec,
        seed,
        budget,
        step,
        slot,
    )
}

/// Trains `spec` with `seed` on `train` (checkpoints chosen on `validation`) for `chain`,
/// showing progress under `step`.
///
/// # Errors
/// Training errors.
#[allow(clippy::too_many_arguments)]
pub fn train_on(
    train: &[RunData],
    validation: &[RunData],
    chain: &Chain,
    spec: &ModelSpec,
    seed: u64,
    budget: TrainBudget,
    step: &str,
    slot: JobSlot<'_>,
) -> anyhow::Result<Trained> {
    // The arm's windows in seconds at the runs' rate: the paper's samples on the simulated arms.
    let windows = copre_detector::windows_for(train)?;
    let mut cfg = MethodConfig::with_seed(seed).with_windows(&windows, Some(spec.horizon));
    let max_epochs = budget.max_epochs;
    cfg.train.max_epochs = max_epochs;
    cfg.train.patience = budget.patience;
    cfg.train.state_exclusion = spec.state_exclusion;
    cfg.train.decoding = spec.decoding;
    cfg.train.threads = slot.threads;
    let start = Instant::now();
    let epochs = crate::cmd_detect::trains_by_epochs(spec.method);
    let bar = if epochs {
        let bar = indicatif::ProgressBar::new(max_epochs as u64);
        match slot.bars {
            Some(mp) => mp.add(bar),
            None => bar,
        }
    } else {
        // The model-based baselines are fitted in one pass: no epochs to count.
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} {bar:25} epoch {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(step.to_owned());
    let artifact = train_method(spec.method, train, validation, &cfg, chain, &mut |e| {
        bar.set_position(e.epoch as u64);
        bar.set_message(format!(
            "val {:.5} (best {:.5})",
            e.val_loss, e.best_val_loss
        ));
    })
    .with_context(|| format!("training {} (seed {seed})", spec.key()))?;
    bar.finish_and_clear();
    let s = &artifact.config.training;
    let info = TrainInfo {
        seed,
        epochs: s.epochs,
        best_epoch: s.best_epoch,
        best_val_loss: s.best_val_loss,
        train_windows: s.train_windows,
        secs: start.elapsed().as_secs_f64(),
    };
    if epochs {
        slot.println(&format!(
            "{step} trained in {:.1} s ({}, best validation loss {:.5})",
            info.secs,
            crate::report::figures::plural(info.epochs, "epoch"),
            info.best_val_loss
        ));
    } else {
        slot.println(&format!(
            "{step} fitted in {:.1} s (one pass over the training runs, nothing iterated; \
             validation loss {:.5})",
            info.secs, info.best_val_loss
        ));
    }
    Ok(Trained { artifact, info })
}

/// One model to train: its spec, seed and progress label.
struct TrainJob {
    spec: ModelSpec,
    seed: u64,
    step: String,
}

/// How long a method's training takes, roughly, for ordering the jobs longest first: the
/// recurrent networks' sequential steps, then the transformer's, then the rest.
fn training_weight(method: Method) -> u8 {
    match method {
        Method::Next | Method::Gru => 3,
        Method::Copre | Method::Transformer => 2,
        Method::Mlp => 1,
        _ => 0,
    }
}

/// Every distinct model the variants need, longest to train first.
fn training_jobs(variants: &[Variant], seeds: &[u64]) -> Vec<TrainJob> {
    let mut jobs: Vec<TrainJob> = Vec::new();
    for v in variants {
        let v_seeds = if v.model.method.is_seeded() {
            seeds
        } else {
            &seeds[..seeds.len().min(1)]
        };
        for &seed in v_seeds {
            if jobs
                .iter()
                .any(|j| j.seed == seed && j.spec.key() == v.model.key())
            {
                continue;
            }
            jobs.push(TrainJob {
                spec: v.model.clone(),
                seed,
                step: format!("{} seed {seed}", v.label),
            });
        }
    }
    jobs.sort_by_key(|j| std::cmp::Reverse(training_weight(j.spec.method)));
    jobs
}

/// Trains every model the variants need, longest first, as concurrent jobs when the machine has
/// more cores than one job can use. A batch of 256 windows is 8 shards of
/// [`SHARD_WINDOWS`], so a job uses at most 8 threads; each job gets
/// `min(cores, 8)` and `cores / that` jobs run at once. On two cores that is one job at a time
/// on both: the engine trains 1.76× (NEXT) to 1.92× (CoPRE) faster on two threads than on one
/// (`copre bench detector`), and two one-thread jobs measured slower end to end (the quick ARX
/// benchmark 28.9 s against 23.4 s, unloaded). Training is bitwise independent of the thread
/// count, so the models are the same either way.
///
/// # Errors
/// The first training error, in job order.
pub fn train_all(
    ds: &Dataset,
    variants: &[Variant],
    seeds: &[u64],
    budget: TrainBudget,
) -> anyhow::Result<BTreeMap<(String, u64), Trained>> {
    let jobs = training_jobs(variants, seeds);
    let cores = crate::cmd_benchmark::default_jobs();
    let per_job = cores.clamp(1, MethodConfig::default().train.batch_size / SHARD_WINDOWS);
    let workers = (cores / per_job).clamp(1, jobs.len().max(1));
    let slot_threads = per_job;
    let bars = indicatif::MultiProgress::new();
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failed = std::sync::atomic::AtomicBool::new(false);
    let done: std::sync::Mutex<Vec<(usize, anyhow::Result<Trained>)>> =
        std::sync::Mutex::new(Vec::new());
    let total = jobs.len();
    std::thread::scope(|scope| {
        for _ in 0..workers {
            scope.spawn(|| {
                use std::sync::atomic::Ordering;
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= total || failed.load(Ordering::SeqCst) {
                        break;
                    }
                    let job = &jobs[i];
                    let step = format!("[training {}/{total}] {}", i + 1, job.step);
                    let slot = JobSlot {
                        threads: Some(slot_threads),
                        bars: Some(&bars),
                    };
                    let r = train(ds, &job.spec, job.seed, budget, &step, slot);
                    if r.is_err() {
                        failed.store(true, Ordering::SeqCst);
                    }
                    done.lock()
                        .unwrap_or_else(std::sync::PoisonError::into_inner)
                        .push((i, r));
                }
            });
        }
    });
    let mut done = done
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    done.sort_by_key(|(i, _)| *i);
    let mut models = BTreeMap::new();
    for (i, r) in done {
        let job = &jobs[i];
        models.insert((job.spec.key(), job.seed), r?);
    }
    Ok(models)
}
