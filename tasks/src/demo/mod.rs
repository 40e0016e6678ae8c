//! The contact-guided manipulation demos against the simulator: `copre place --scene cup`,
//! `copre insert-book`, and their `--trials` tables.

pub mod attempts;
pub mod detector;
pub mod exec;
pub mod insert;
pub mod place;
pub mod trials;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, ValueEnum};

use self::detector::{DetectorChoice, LoadedModel, model_dir};
use self::insert::{InsertSetup, run_insert};
use self::place::{DEFAULT_INSTANCE_SEED, Outputs, PlaceSetup, run_place};
use self::trials::{print_table, run_trials};
use crate::usage;

/// The scenes `copre place` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlaceScene {
    /// A 450 g mug standing where it partly blocks the placement spot.
    Cup,
    /// The same table without the cup: contact-free episodes whose first attempts (none, one
    /// or two, by the seed) stop on their approach as if a contact had been confirmed, so that
    /// `--mcap` records the stop, retreat and retry motions of the task for training and
    /// calibration.
    Free,
}

/// The arguments both demos take.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// The contact detector(s): with `--trials`, a comma-separated list gives one table row
    /// each.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "copre")]
    pub detector: Vec<DetectorChoice>,
    /// The detector's calibrated model folder (default: the shipped models/arx-DETECTOR/);
    /// with several detectors, leave it out.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// The scene's seed (with `--trials`, the first of consecutive seeds).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write a Rerun recording of the episode.
    #[arg(long)]
    pub rrd: Option<PathBuf>,
    /// Write an MCAP recording of the arm's signals and the demo's events.
    #[arg(long)]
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

impl DemoArgs {
    /// Checks the flags both demos share and loads the detectors' models.
    ///
    /// # Errors
    /// Usage errors for no attempts, no trials, outputs with `--trials`, or bad model folders.
    fn models(&self) -> anyhow::Result<Vec<LoadedModel>> {
        if self.max_attempts == 0 {
            return Err(usage(anyhow::anyhow!("--max-attempts must be at least 1")));
        }
        if self.trials == Some(0) {
            return Err(usage(anyhow::anyhow!("--trials must be at least 1")));
        }
        if self.trials.is_some() && (self.rrd.is_some() || self.mcap.is_some()) {
            return Err(usage(anyhow::anyhow!(
                "--rrd and --mcap record one episode; drop them with --trials"
            )));
        }
        load_models(&self.detector, self.model.as_deref())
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

    /// The outputs of a single episode (its notes printed as it runs).
    fn outputs(&self) -> Outputs {
        Outputs {
            rrd: self.rrd.clone(),
            mcap: self.mcap.clone(),
            echo: true,
        }
    }
}

/// Arguments of `copre place`.
#[derive(Debug, Args)]
pub struct PlaceArgs {
    /// The scene.
    #[arg(long, value_enum, default_value = "cup")]
    pub scene: PlaceScene,
    /// What both demos take.
    #[command(flatten)]
    pub demo: DemoArgs,
    /// Use the default scene (the cup 2 cm past the spot) instead of the seeded random one.
    #[arg(long)]
    pub nominal_scene: bool,
    /// Stand the cup's centre at this offset from the placement spot, `ALONG,ACROSS` in metres
    /// (along the approach, +x; across it, +y), instead of the seeded random position.
    #[arg(long, value_name = "ALONG,ACROSS", value_parser = parse_offset, allow_hyphen_values = true)]
    pub cup_at: Option<[f64; 2]>,
}

/// Prints an episode's summary, its wall time and its recording; exit code 0 on success, 1
/// on failure.
fn report(text: &str, success: bool, start: Instant, rrd: Option<&std::path::Path>) -> ExitCode {
    print!("{text}");
    println!("wall time: {:.2} s", start.elapsed().as_secs_f64());
    if let Some(p) = rrd {
        println!("rerun recording: {}", p.display());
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
            "expected two offsets in metres as ALONG,ACROSS, got {text:?}"
        ));
    };
    let parse = |v: &str| {
        v.parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && x.abs() <= 0.3)
            .ok_or_else(|| format!("expected an offset within ±0.3 m, got {v:?}"))
    };
    Ok([parse(a)?, parse(b)?])
}

/// `copre place`.
///
/// # Errors
/// Usage errors (exit 2) for bad arguments or model folders; simulator failures (exit 1).
pub fn place(args: PlaceArgs) -> anyhow::Result<ExitCode> {
    let with_cup = args.scene == PlaceScene::Cup;
    if !with_cup && (args.cup_at.is_some() || args.nominal_scene) {
        return Err(usage(anyhow::anyhow!(
            "--cup-at and --nominal-scene place the cup; --scene free has none"
        )));
    }
    let models = args.demo.models()?;
    if let Some(trials) = args.demo.trials {
        return print_table(&models, "cup tipped", |model| {
            run_trials(model.choice(), args.demo.seed, trials, |seed| {
                let setup = PlaceSetup {
                    cup: copre_sim::cup::CupScene::randomized(seed),
                    with_cup,
                    planned_stops: 0,
                    seed,
                    instance_seed: args.demo.instance_seed,
                    max_attempts: args.demo.max_attempts,
                };
                run_place(&setup, model, &Outputs::default())
            })
        });
    }
    let model = DemoArgs::one(&models)?;
    let cup = match (&args.cup_at, args.nominal_scene) {
        (Some(_), true) => {
            return Err(usage(anyhow::anyhow!(
                "--cup-at and --nominal-scene both choose the scene; give one"
            )));
        }
        (Some(at), false) => {
            let mut c = copre_sim::cup::CupScene::new();
            c.cup_xy_m = [c.goal_xy_m[0] + at[0], c.goal_xy_m[1] + at[1]];
            c
        }
        (None, true) => copre_sim::cup::CupScene::new(),
        (None, false) => copre_sim::cup::CupScene::randomized(args.demo.seed),
    };
    let start = Instant::now();
    let setup = PlaceSetup {
        cup,
        with_cup,
        // None, one or two planned stops without the cup, by the seed.
        planned_stops: (args.demo.seed % 3) as usize,
        seed: args.demo.seed,
        instance_seed: args.demo.instance_seed,
        max_attempts: args.demo.max_attempts,
    };
    let summary = run_place(&setup, model, &args.demo.outputs())?;
    Ok(report(
        &summary.text(),
        summary.success,
        start,
        args.demo.rrd.as_deref(),
    ))
}

/// The scenes `copre insert-book` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InsertScene {
    /// A row of standing books with a gap a few millimetres from where it is believed.
    Books,
    /// The same motions without the books: contact-free episodes whose first attempts (none,
    /// one or two, by the seed) stop on their way in, for training and calibration recordings.
    Free,
}

/// Arguments of `copre insert-book`.
#[derive(Debug, Args)]
pub struct InsertArgs {
    /// The scene.
    #[arg(long, value_enum, default_value = "books")]
    pub scene: InsertScene,
    /// What both demos take.
    #[command(flatten)]
    pub demo: DemoArgs,
    /// Put the gap this far from where the robot believes it, in millimetres (default: the
    /// seeded random offset, U(−12, 12) mm).
    #[arg(long, allow_hyphen_values = true)]
    pub gap_offset_mm: Option<f64>,
}

/// Loads the models of `choices`.
fn load_models(
    choices: &[DetectorChoice],
    model: Option<&std::path::Path>,
) -> anyhow::Result<Vec<LoadedModel>> {
    if model.is_some()
        && choices
            .iter()
            .filter(|&&c| c != DetectorChoice::None)
            .count()
            > 1
    {
        return Err(usage(anyhow::anyhow!(
            "--model names one folder; with several detectors leave it out and each loads its \
             shipped models/arx-DETECTOR/"
        )));
    }
    let mut models = Vec::new();
    for &choice in choices {
        let dir = model_dir(choice, model)?;
        models.push(LoadedModel::load(choice, dir.as_deref())?);
    }
    Ok(models)
}

/// `copre insert-book`.
///
/// # Errors
/// Usage errors (exit 2) for bad arguments or model folders; simulator failures (exit 1).
pub fn insert_book(args: InsertArgs) -> anyhow::Result<ExitCode> {
    use copre_sim::shelf::ShelfScene;
    let with_books = args.scene == InsertScene::Books;
    if let Some(mm) = args.gap_offset_mm
        && !(mm.is_finite() && mm.abs() <= 30.0)
    {
        return Err(usage(anyhow::anyhow!(
            "--gap-offset-mm {mm}: expected a finite offset within ±30 mm"
        )));
    }
    let models = args.demo.models()?;
    if let Some(trials) = args.demo.trials {
        if args.gap_offset_mm.is_some() {
            return Err(usage(anyhow::anyhow!(
                "--gap-offset-mm sets one scene; drop it with --trials"
            )));
        }
        return print_table(&models, "books tilted", |model| {
            run_trials(model.choice(), args.demo.seed, trials, |seed| {
                let setup = InsertSetup {
                    shelf: ShelfScene::randomized(seed),
                    with_books,
                    planned_stops: 0,
                    seed,
                    instance_seed: args.demo.instance_seed,
                    max_attempts: args.demo.max_attempts,
                };
                run_insert(&setup, model, &Outputs::default())
            })
        });
    }
    let model = DemoArgs::one(&models)?;
    let mut shelf = ShelfScene::randomized(args.demo.seed);
    if let Some(mm) = args.gap_offset_mm {
        let base = ShelfScene::new();
        shelf = ShelfScene::with_layout(
            base.believed_gap_y_m,
            1e-3 * mm,
            shelf.gap_width_m,
            &side_thicknesses(&shelf, true),
            &side_thicknesses(&shelf, false),
        );
    }
    let setup = InsertSetup {
        shelf,
        with_books,
        planned_stops: (args.demo.seed % 3) as usize,
        seed: args.demo.seed,
        instance_seed: args.demo.instance_seed,
        max_attempts: args.demo.max_attempts,
    };
    let start = Instant::now();
    let summary = run_insert(&setup, model, &args.demo.outputs())?;
    Ok(report(
        &summary.text(),
        summary.success,
        start,
        args.demo.rrd.as_deref(),
    ))
}

/// The thicknesses of the books on one side of `shelf`'s gap, outward from it.
fn side_thicknesses(shelf: &copre_sim::shelf::ShelfScene, left: bool) -> Vec<f64> {
    let mut side: Vec<&copre_sim::shelf::StandingBook> = shelf
        .books
        .iter()
        .filter(|b| (b.y_m < shelf.gap_y_m) == left)
        .collect();
    side.sort_by(|a, b| {
        (a.y_m - shelf.gap_y_m)
            .abs()
            .total_cmp(&(b.y_m - shelf.gap_y_m).abs())
    });
    side.iter().map(|b| b.thickness_m).collect()
}
