//! The contact-guided manipulation application, `tasks place` and `tasks insert-book`, on the
//! simulated ARX, the ARX driver over a virtual bus, or a real ARX; with `--trials`, a table of
//! detectors over randomised scenes.
//!
//! From `main` a reader reaches the loop in three calls: [`place`] → [`place::run`] (the scene
//! set-up and the evaluation) → `copre_manip::run_place` (the loop, on any `robot::Arm`).

pub mod arms;
pub mod episode;
pub mod insert;
pub mod models;
pub mod place;
pub mod recorder;
pub mod trials;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, ValueEnum};
use copre_sim::cup::CupScene;
use copre_sim::shelf::ShelfScene;

use self::arms::ArmChoice;
use self::episode::EpisodeSpec;
use self::insert::InsertScene;
use self::models::{DetectorChoice, LoadedModel, load_models};
use self::place::PlaceScene;
use self::recorder::Outputs;
use self::trials::{print_table, run_trials};
use crate::usage;

/// The robot instance the shipped models were recorded on (`copre sim record`'s default seed).
pub const DEFAULT_INSTANCE_SEED: u64 = 7;

/// The scenes `tasks place` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlaceSceneChoice {
    /// A 450 g mug standing where it partly blocks the placement spot.
    Cup,
    /// The same table without the cup: contact-free episodes whose first attempts (none, one
    /// or two, by the seed) stop on their approach as if a contact had been confirmed, so that
    /// `--mcap` records the stop, retreat and retry motions of the task for training and
    /// calibration.
    Free,
}

/// The scenes `tasks insert-book` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InsertSceneChoice {
    /// A row of standing books with a gap a few millimetres from where it is believed.
    Books,
    /// The same motions without the books: contact-free episodes whose first attempts (none,
    /// one or two, by the seed) stop on their way in, for training and calibration recordings.
    Free,
}

/// The arguments both tasks take.
#[derive(Debug, Args)]
pub struct TaskArgs {
    /// The arm: the simulated ARX L5, the ARX driver over a virtual CAN bus to the same
    /// simulated arm, or a real ARX L5 (with `--can`).
    #[arg(long, value_enum, default_value = "sim")]
    pub arm: ArmChoice,
    /// The CAN interface of a real arm (`--arm arx`), e.g. `can0`.
    #[arg(long, value_name = "IFACE")]
    pub can: Option<String>,
    /// The contact detector(s): with `--trials`, a comma-separated list gives one table row
    /// each.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "copre")]
    pub detector: Vec<DetectorChoice>,
    /// The detectors' calibrated model folders: `DIR` for a single detector, or
    /// `copre=DIR,next=DIR,...` (default: the ARX models shipped in the binary).
    #[arg(long, value_delimiter = ',', value_name = "[NAME=]DIR")]
    pub model: Vec<String>,
    /// The scene's seed (with `--trials`, the first of consecutive seeds).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write a Rerun recording of the episode (open it with the Rerun viewer 0.36).
    #[arg(long, value_name = "FILE.rrd")]
    pub rrd: Option<PathBuf>,
    /// Write an MCAP recording of the arm's signals and the episode's events.
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Run this many randomised scenes per detector and print a table.
    #[arg(long)]
    pub trials: Option<usize>,
    /// The simulated robot instance (friction, readout gains, model mismatch): a detector
    /// works on the instance its training data was recorded on (`copre sim record --seed`).
    #[arg(long, default_value_t = DEFAULT_INSTANCE_SEED)]
    pub instance_seed: u64,
    /// Attempts allowed per scene.
    #[arg(long, default_value_t = 5)]
    pub max_attempts: usize,
}

/// The most scenes `--trials` runs per detector: far more than a table needs (200 give a
/// ±3 % interval), and already hours of simulation.
pub const MAX_TRIALS: usize = 100_000;

impl TaskArgs {
    /// Checks the flags both tasks share and loads the detectors' models.
    ///
    /// # Errors
    /// Usage errors for no attempts, no trials, outputs with `--trials`, `--can` without
    /// `--arm arx`, or bad model folders.
    fn models(&self) -> anyhow::Result<Vec<LoadedModel>> {
        if self.max_attempts == 0 {
            return Err(usage(anyhow::anyhow!("--max-attempts must be at least 1")));
        }
        if let Some(n) = self.trials {
            if !(1..=MAX_TRIALS).contains(&n) {
                return Err(usage(anyhow::anyhow!(
                    "--trials {n}: expected 1 to {MAX_TRIALS} scenes per detector"
                )));
            }
            if self.seed.checked_add(n as u64 - 1).is_none() {
                return Err(usage(anyhow::anyhow!(
                    "--seed {} with --trials {n}: the seeds would run past {}; give a smaller \
                     first seed",
                    self.seed,
                    u64::MAX
                )));
            }
        }
        for (i, d) in self.detector.iter().enumerate() {
            if self.detector[..i].contains(d) {
                return Err(usage(anyhow::anyhow!(
                    "--detector names {} twice; give each detector once",
                    d.name()
                )));
            }
        }
        if self.trials.is_some() && (self.rrd.is_some() || self.mcap.is_some()) {
            return Err(usage(anyhow::anyhow!(
                "--rrd and --mcap record one episode; drop them with --trials"
            )));
        }
        if self.can.is_some() && self.arm != ArmChoice::Arx {
            return Err(usage(anyhow::anyhow!(
                "--can names a real arm's CAN interface; add --arm arx"
            )));
        }
        // No output over a model's files or over the other output.
        let model_files: Vec<PathBuf> = self
            .model
            .iter()
            .map(|m| m.split_once('=').map_or(m.as_str(), |(_, d)| d))
            .flat_map(|d| crate::model_files(std::path::Path::new(d)))
            .collect();
        let inputs: Vec<&std::path::Path> = model_files.iter().map(PathBuf::as_path).collect();
        let outputs: Vec<(&str, &std::path::Path)> = [("--rrd", &self.rrd), ("--mcap", &self.mcap)]
            .into_iter()
            .filter_map(|(flag, out)| out.as_deref().map(|o| (flag, o)))
            .collect();
        crate::check_distinct_outputs(&outputs)?;
        for (flag, out) in &outputs {
            crate::check_output(flag, out, &inputs)?;
        }
        if self.arm == ArmChoice::Arx && self.trials.is_some() {
            return Err(usage(anyhow::anyhow!(
                "--trials runs randomised simulated scenes; a real arm runs one episode"
            )));
        }
        load_models(&self.detector, &self.model)
    }

    /// The one model of a single episode.
    ///
    /// # Errors
    /// A usage error when several detectors were given.
    fn one(models: &[LoadedModel]) -> anyhow::Result<&LoadedModel> {
        match models {
            [model] => Ok(model),
            _ => Err(usage(anyhow::anyhow!(
                "one episode runs one detector; give several only with --trials"
            ))),
        }
    }

    /// The episode of scene seed `seed`; `single` for one episode (outputs, echo, and the
    /// contact-free scene's rehearsal stops: none, one or two by the seed).
    fn spec(&self, seed: u64, single: bool) -> EpisodeSpec {
        EpisodeSpec {
            arm: self.arm,
            can: self.can.clone(),
            seed,
            instance_seed: self.instance_seed,
            max_attempts: self.max_attempts,
            rehearsal_stops: if single { (seed % 3) as usize } else { 0 },
            outputs: if single {
                Outputs {
                    rrd: self.rrd.clone(),
                    mcap: self.mcap.clone(),
                    echo: true,
                }
            } else {
                Outputs::default()
            },
        }
    }
}

/// Arguments of `tasks place`.
#[derive(Debug, Args)]
pub struct PlaceArgs {
    /// The scene.
    #[arg(long, value_enum, default_value = "cup")]
    pub scene: PlaceSceneChoice,
    /// What both tasks take.
    #[command(flatten)]
    pub task: TaskArgs,
    /// Use the default scene (the cup 2 cm past the spot) instead of the seeded random one.
    #[arg(long)]
    pub nominal_scene: bool,
    /// Stand the cup's centre at this offset from the placement spot, `ALONG,ACROSS` in metres
    /// (along the approach, +x; across it, +y), instead of the seeded random position.
    #[arg(long, value_name = "ALONG,ACROSS", value_parser = parse_offset, allow_hyphen_values = true)]
    pub cup_at: Option<[f64; 2]>,
}

/// Arguments of `tasks insert-book`.
#[derive(Debug, Args)]
pub struct InsertArgs {
    /// The scene.
    #[arg(long, value_enum, default_value = "books")]
    pub scene: InsertSceneChoice,
    /// What both tasks take.
    #[command(flatten)]
    pub task: TaskArgs,
    /// Put the gap this far from where the robot believes it, in millimetres (default: the
    /// seeded random offset, U(−12, 12) mm).
    #[arg(long, allow_hyphen_values = true)]
    pub gap_offset_mm: Option<f64>,
}

/// Prints an episode's summary, its wall time and its recordings; exit code 0 on success, 1
/// on failure.
fn report(text: &str, success: bool, start: Instant, outputs: &Outputs) -> ExitCode {
    print!("{text}");
    println!("wall time: {:.2} s", start.elapsed().as_secs_f64());
    if let Some(p) = &outputs.rrd {
        println!(
            "rerun recording: {} (open it with `rerun {}`, the Rerun viewer 0.36.3)",
            p.display(),
            p.display()
        );
    }
    if let Some(p) = &outputs.mcap {
        println!(
            "mcap recording: {} (the arm's signals and the task's events; `copre log info {}` \
             lists its channels, Foxglove and `rerun` open it)",
            p.display(),
            p.display()
        );
    }
    if success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

/// Parses `ALONG,ACROSS` (metres, each finite and within ±0.3 m).
fn parse_offset(text: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b] = parts.as_slice() else {
        return Err(format!(
            "expected two offsets in metres as ALONG,ACROSS, got `{text}`"
        ));
    };
    let parse = |v: &str| {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && x.abs() <= 0.3)
            .ok_or_else(|| format!("expected an offset within ±0.3 m, got `{v}`"))
    };
    Ok([parse(a)?, parse(b)?])
}

/// `tasks place`.
///
/// # Errors
/// Usage errors (exit 2) for bad arguments or model folders; simulator or driver failures
/// (exit 1).
pub fn place(args: PlaceArgs) -> anyhow::Result<ExitCode> {
    let with_cup = args.scene == PlaceSceneChoice::Cup;
    if !with_cup && (args.cup_at.is_some() || args.nominal_scene) {
        return Err(usage(anyhow::anyhow!(
            "--cup-at and --nominal-scene place the cup; --scene free has none"
        )));
    }
    if args.cup_at.is_some() && args.nominal_scene {
        return Err(usage(anyhow::anyhow!(
            "--cup-at and --nominal-scene both choose the scene; give one"
        )));
    }
    let models = args.task.models()?;
    if let Some(trials) = args.task.trials {
        let words = trials::TableWords {
            success: "success (cup < 10°)",
            harm: "cup tipped (> 20°)",
            legend: "success: the block released upright on the table and the cup never tilted \
                     past 10°; cup tipped: the cup tilted past 20° at some time (a cup between \
                     10° and 20° is neither a success nor tipped); peak force: the engine's \
                     contact force averaged over 32 ms, mean over the trials",
        };
        print_table(&models, &words, true, |model| {
            run_trials(model.choice(), args.task.seed, trials, |seed| {
                let scene = PlaceScene {
                    cup: CupScene::randomized(seed),
                    with_cup,
                };
                place::run(&args.task.spec(seed, false), &scene, model)
            })
        })?;
        return Ok(ExitCode::SUCCESS);
    }
    let model = TaskArgs::one(&models)?;
    let cup = match (&args.cup_at, args.nominal_scene) {
        (Some(at), _) => {
            let mut c = CupScene::new();
            c.cup_xy_m = [c.goal_xy_m[0] + at[0], c.goal_xy_m[1] + at[1]];
            c
        }
        (None, true) => CupScene::new(),
        (None, false) => CupScene::randomized(args.task.seed),
    };
    let start = Instant::now();
    let spec = args.task.spec(args.task.seed, true);
    let summary = place::run(&spec, &PlaceScene { cup, with_cup }, model)?;
    Ok(report(
        &summary.text(),
        summary.success,
        start,
        &spec.outputs,
    ))
}

/// `tasks insert-book`.
///
/// # Errors
/// Usage errors (exit 2) for bad arguments or model folders; simulator or driver failures
/// (exit 1).
pub fn insert_book(args: InsertArgs) -> anyhow::Result<ExitCode> {
    let with_books = args.scene == InsertSceneChoice::Books;
    if let Some(mm) = args.gap_offset_mm
        && !(mm.is_finite() && mm.abs() <= 30.0)
    {
        return Err(usage(anyhow::anyhow!(
            "--gap-offset-mm {mm}: expected a finite offset within ±30 mm"
        )));
    }
    let models = args.task.models()?;
    if let Some(trials) = args.task.trials {
        if args.gap_offset_mm.is_some() {
            return Err(usage(anyhow::anyhow!(
                "--gap-offset-mm sets one scene; drop it with --trials"
            )));
        }
        let words = trials::TableWords {
            success: "success",
            harm: "books tilted (≥ 10°)",
            legend: "success: the released book stands 5 cm deep and every book is upright \
                     (tilted under 10°); books tilted: some book tilted 10° or more; peak \
                     force: the engine's contact force averaged over 32 ms, mean over the trials",
        };
        print_table(&models, &words, false, |model| {
            run_trials(model.choice(), args.task.seed, trials, |seed| {
                let scene = InsertScene {
                    shelf: ShelfScene::randomized(seed),
                    with_books,
                };
                insert::run(&args.task.spec(seed, false), &scene, model)
            })
        })?;
        return Ok(ExitCode::SUCCESS);
    }
    let model = TaskArgs::one(&models)?;
    let mut shelf = ShelfScene::randomized(args.task.seed);
    if let Some(mm) = args.gap_offset_mm {
        shelf = shelf.with_gap_offset(1e-3 * mm);
    }
    let start = Instant::now();
    let spec = args.task.spec(args.task.seed, true);
    let summary = insert::run(&spec, &InsertScene { shelf, with_books }, model)?;
    Ok(report(
        &summary.text(),
        summary.success,
        start,
        &spec.outputs,
    ))
}
