//! The contact-guided manipulation demos against the simulator: `copre place --scene cup`,
//! `copre insert-book`, and their `--trials` tables.

pub mod detector;
pub mod exec;
pub mod insert;
pub mod place;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, ValueEnum};

use self::detector::{DetectorChoice, LoadedModel, model_dir};
use self::insert::{InsertSetup, run_insert, run_insert_trials};
use self::place::{DEFAULT_INSTANCE_SEED, Outputs, PlaceSetup, run_place, run_trials};
use crate::usage;

/// The scenes `copre place` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PlaceScene {
    /// A light cup near the placement spot.
    Cup,
    /// The same table without the cup: contact-free episodes whose first attempts (none, one
    /// or two, by the seed) stop on their approach as if a contact had been confirmed, so that
    /// `--mcap` records the stop, retreat and retry motions of the task for training and
    /// calibration.
    Free,
}

/// Arguments of `copre place`.
#[derive(Debug, Args)]
pub struct PlaceArgs {
    /// The scene.
    #[arg(long, value_enum, default_value = "cup")]
    pub scene: PlaceScene,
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
    /// Use the default scene (cup 4 cm past the spot) instead of the seeded random one.
    #[arg(long)]
    pub nominal_scene: bool,
    /// Stand the cup's centre at this offset from the placement spot, `ALONG,ACROSS` in metres
    /// (along the approach, +x; across it, +y), instead of the seeded random position.
    #[arg(long, value_name = "ALONG,ACROSS", value_parser = parse_offset, allow_hyphen_values = true)]
    pub cup_at: Option<[f64; 2]>,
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
    if args.max_attempts == 0 {
        return Err(usage(anyhow::anyhow!("--max-attempts must be at least 1")));
    }
    let models = load_models(&args.detector, args.model.as_deref())?;
    if let Some(trials) = args.trials {
        if trials == 0 {
            return Err(usage(anyhow::anyhow!("--trials must be at least 1")));
        }
        if args.rrd.is_some() || args.mcap.is_some() {
            return Err(usage(anyhow::anyhow!(
                "--rrd and --mcap record one episode; drop them with --trials"
            )));
        }
        println!("| detector | trials | success | cup tipped | attempts | sim s/scene | wall s |");
        println!("|---|---|---|---|---|---|---|");
        let mut all_ok = true;
        for model in &models {
            let base = PlaceSetup {
                cup: copre_sim::cup::CupScene::new(),
                with_cup,
                planned_stops: 0,
                seed: args.seed,
                instance_seed: args.instance_seed,
                max_attempts: args.max_attempts,
            };
            let row = run_trials(model, &base, trials, |s| {
                eprintln!(
                    "seed {} {}: success {} attempts {} contacts {} cup tilt {:.1} deg",
                    s.seed,
                    s.detector.name(),
                    s.success,
                    s.attempts,
                    s.contacts,
                    s.cup_max_tilt_deg
                );
            })?;
            all_ok &= row.successes == row.trials;
            println!(
                "| {} | {} | {:.0} % | {:.0} % | {:.2} | {:.1} | {:.1} |",
                row.detector.name(),
                row.trials,
                100.0 * row.successes as f64 / row.trials as f64,
                100.0 * row.tipped as f64 / row.trials as f64,
                row.mean_attempts,
                row.mean_sim_secs,
                row.wall_secs
            );
        }
        return Ok(if all_ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    let [model] = models.as_slice() else {
        return Err(usage(anyhow::anyhow!(
            "one episode runs one detector; give several only with --trials"
        )));
    };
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
        (None, false) => copre_sim::cup::CupScene::randomized(args.seed),
    };
    let start = Instant::now();
    let setup = PlaceSetup {
        cup,
        with_cup,
        // None, one or two planned stops without the cup, by the seed.
        planned_stops: (args.seed % 3) as usize,
        seed: args.seed,
        instance_seed: args.instance_seed,
        max_attempts: args.max_attempts,
    };
    let summary = run_place(
        &setup,
        model,
        &Outputs {
            rrd: args.rrd.clone(),
            mcap: args.mcap.clone(),
            echo: true,
        },
    )?;
    print!("{}", summary.text());
    println!("wall time: {:.2} s", start.elapsed().as_secs_f64());
    if let Some(p) = &args.rrd {
        println!("rerun recording: {}", p.display());
    }
    Ok(if summary.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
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
    /// Run this many randomised shelves per detector and print a table.
    #[arg(long)]
    pub trials: Option<usize>,
    /// Attempts allowed per scene.
    #[arg(long, default_value_t = 5)]
    pub max_attempts: usize,
    /// The simulated robot instance (see `copre place --help`).
    #[arg(long, default_value_t = DEFAULT_INSTANCE_SEED)]
    pub instance_seed: u64,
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
    if args.max_attempts == 0 {
        return Err(usage(anyhow::anyhow!("--max-attempts must be at least 1")));
    }
    let with_books = args.scene == InsertScene::Books;
    if let Some(mm) = args.gap_offset_mm
        && !(mm.is_finite() && mm.abs() <= 30.0)
    {
        return Err(usage(anyhow::anyhow!(
            "--gap-offset-mm {mm}: expected a finite offset within ±30 mm"
        )));
    }
    let models = load_models(&args.detector, args.model.as_deref())?;
    if let Some(trials) = args.trials {
        if trials == 0 {
            return Err(usage(anyhow::anyhow!("--trials must be at least 1")));
        }
        if args.rrd.is_some() || args.mcap.is_some() || args.gap_offset_mm.is_some() {
            return Err(usage(anyhow::anyhow!(
                "--rrd, --mcap and --gap-offset-mm are for one episode; drop them with --trials"
            )));
        }
        println!(
            "| detector | trials | success | books tilted | attempts | peak force N | wall s |"
        );
        println!("|---|---|---|---|---|---|---|");
        let mut all_ok = true;
        for model in &models {
            let base = InsertSetup {
                shelf: ShelfScene::new(),
                with_books,
                planned_stops: 0,
                seed: args.seed,
                instance_seed: args.instance_seed,
                max_attempts: args.max_attempts,
            };
            let row = run_insert_trials(model, &base, trials, |s| {
                eprintln!(
                    "seed {} {}: success {} attempts {} contacts {} gap offset {:+.1} mm peak \
                     force {:.2} N",
                    s.seed,
                    s.detector.name(),
                    s.success,
                    s.attempts,
                    s.contacts,
                    1e3 * s.gap_offset_m,
                    s.peak_contact_force_n
                );
            })?;
            all_ok &= row.successes == row.trials;
            println!(
                "| {} | {} | {:.0} % | {:.0} % | {:.2} | {:.2} | {:.1} |",
                row.detector.name(),
                row.trials,
                100.0 * row.successes as f64 / row.trials as f64,
                100.0 * row.disturbed as f64 / row.trials as f64,
                row.mean_attempts,
                row.mean_peak_force_n,
                row.wall_secs
            );
        }
        return Ok(if all_ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(1)
        });
    }
    let [model] = models.as_slice() else {
        return Err(usage(anyhow::anyhow!(
            "one episode runs one detector; give several only with --trials"
        )));
    };
    let mut shelf = ShelfScene::randomized(args.seed);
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
        planned_stops: (args.seed % 3) as usize,
        seed: args.seed,
        instance_seed: args.instance_seed,
        max_attempts: args.max_attempts,
    };
    let start = Instant::now();
    let summary = run_insert(
        &setup,
        model,
        &Outputs {
            rrd: args.rrd.clone(),
            mcap: args.mcap.clone(),
            echo: true,
        },
    )?;
    print!("{}", summary.text());
    println!("wall time: {:.2} s", start.elapsed().as_secs_f64());
    if let Some(p) = &args.rrd {
        println!("rerun recording: {}", p.display());
    }
    Ok(if summary.success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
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
