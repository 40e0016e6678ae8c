//! The manipulation application's loop on both simulated arms: the in-process simulator
//! (`--arm sim`) and the real ARX driver over the virtual CAN bus (`--arm arx-virtual`), each
//! with the shipped CoPRE model. On each arm the detector stops the arm at the cup and at a
//! neighbouring book's spine, the retry succeeds, and the same seed gives the same summary; a
//! near-fit graze is felt through; without a detector the cup is pushed past its bound.

use copre_sim::RobotKind;
use copre_sim::cup::CupScene;
use copre_sim::shelf::ShelfScene;
use copre_sim::workcell::Workcell;
use copre_tasks::app::arms::ArmChoice;
use copre_tasks::app::episode::EpisodeSpec;
use copre_tasks::app::insert::{self, InsertScene};
use copre_tasks::app::models::{DetectorChoice, LoadedModel};
use copre_tasks::app::place::{self, PlaceScene};
use copre_tasks::app::recorder::Outputs;

fn spec(arm: ArmChoice, seed: u64) -> EpisodeSpec {
    EpisodeSpec {
        arm,
        can: None,
        seed,
        instance_seed: 7,
        max_attempts: 5,
        rehearsal_stops: 0,
        outputs: Outputs::default(),
    }
}

fn copre() -> LoadedModel {
    LoadedModel::load(DetectorChoice::Copre, None).unwrap()
}

#[test]
fn on_both_arms_the_detector_stops_at_the_cup_and_the_retry_places_the_block() {
    let scene = PlaceScene {
        cup: CupScene::new(),
        with_cup: true,
    };
    for arm in [ArmChoice::Sim, ArmChoice::ArxVirtual] {
        let a = place::run(&spec(arm, 1), &scene, &copre()).unwrap();
        assert!(a.success, "{}", a.text());
        assert!(
            a.report.contacts >= 1 && a.report.attempts >= 2,
            "{}",
            a.text()
        );
        // The detector confirmed the contact after the block first touched the cup.
        let touched = a.first_true_contact_secs.unwrap();
        assert!(
            a.report.detector.first_detection_secs.unwrap() > touched,
            "{}",
            a.text()
        );
        let b = place::run(&spec(arm, 1), &scene, &copre()).unwrap();
        assert_eq!(
            a.text(),
            b.text(),
            "{}: the same seed, another summary",
            arm.name()
        );
    }
}

#[test]
fn on_both_arms_without_a_detector_the_cup_is_pushed_past_its_bound() {
    let scene = PlaceScene {
        cup: CupScene::new(),
        with_cup: true,
    };
    let none = LoadedModel::load(DetectorChoice::None, None).unwrap();
    for arm in [ArmChoice::Sim, ArmChoice::ArxVirtual] {
        let s = place::run(&spec(arm, 1), &scene, &none).unwrap();
        assert!(!s.success, "{}", s.text());
        assert_eq!(s.report.contacts, 0);
        assert!(s.cup_max_tilt_deg.unwrap() > 10.0, "{}", s.text());
    }
}

#[test]
fn on_both_arms_the_detector_feels_a_spine_and_the_retry_inserts_the_book() {
    // The gap 7 mm from where it is believed: the first insertion meets a spine.
    let base = ShelfScene::new();
    let shelf = ShelfScene::with_layout(
        base.believed_gap_y_m,
        0.007,
        0.024,
        &[0.020, 0.024, 0.018],
        &[0.022, 0.018, 0.020],
    );
    let scene = InsertScene {
        shelf,
        with_books: true,
    };
    for arm in [ArmChoice::Sim, ArmChoice::ArxVirtual] {
        let a = insert::run(&spec(arm, 2), &scene, &copre()).unwrap();
        assert!(a.success, "{}", a.text());
        assert!(a.report.contacts >= 1, "{}", a.text());
        assert!(a.peak_contact_force_n.unwrap() < 5.0, "{}", a.text());
        let b = insert::run(&spec(arm, 2), &scene, &copre()).unwrap();
        assert_eq!(
            a.text(),
            b.text(),
            "{}: the same seed, another summary",
            arm.name()
        );
    }
}

/// A scene of the development range 3000–3049 whose entrance only the side search gets
/// through with the shipped model (3011 and 3043 do; 3020 did with the model shipped before
/// December 2026, which was trained on an older recording of the same seeds).
const SIDE_SEARCH_SEED: u64 = 3011;

#[test]
fn a_push_blocked_at_the_entrance_searches_sideways_and_inserts_the_book() {
    // `tasks insert-book --seed SIDE_SEARCH_SEED`: the first pushes meet a neighbour's spine at
    // the row's entrance and turn it a little, so the entrance is narrower than the gap. With
    // the side search a blocked push moves a few millimetres across in place and goes on to
    // depth; without it (the same task with no side steps) all five attempts end in a contact.
    let scene = InsertScene {
        shelf: ShelfScene::randomized(SIDE_SEARCH_SEED),
        with_books: true,
    };
    let cell = Workcell::of(RobotKind::Arx);
    let with_search = insert::believed_task(&scene.shelf, &cell);
    assert!(!with_search.entry.as_ref().unwrap().side_steps_m.is_empty());
    let s = insert::run_task(
        &spec(ArmChoice::Sim, SIDE_SEARCH_SEED),
        &scene,
        &copre(),
        &with_search,
    )
    .unwrap();
    assert!(s.success, "{}", s.text());

    let mut without = with_search.clone();
    without.entry.as_mut().unwrap().side_steps_m.clear();
    let s = insert::run_task(
        &spec(ArmChoice::Sim, SIDE_SEARCH_SEED),
        &scene,
        &copre(),
        &without,
    )
    .unwrap();
    assert!(!s.success, "{}", s.text());
    assert_eq!(s.report.contacts, 5, "{}", s.text());
}

#[test]
fn on_both_arms_a_near_fit_graze_is_felt_through_and_the_first_push_inserts_the_book() {
    // The gap 3.2 mm from where it is believed (`tasks insert-book --seed 9 --gap-offset-mm
    // 3.2`): the held book's corner rubs a neighbour's spine at the row's entrance with 1.4 N.
    // The detector confirms the contact; the book keeps advancing under the probes, so the
    // first push goes on to depth. A rub this light is at the detector's limit: the score
    // peaks at 1.1–1.2 γ for a few samples (`copre detect` on the run without a detector), and
    // over seeds 1–30 at a 3 mm offset both the shipped model and the one before it confirm
    // such a rub in 2 or 3 of 60 runs on the two arms, so a rebuilt model may need another
    // scene to show the probes.
    let scene = InsertScene {
        shelf: ShelfScene::randomized(9).with_gap_offset(0.0032),
        with_books: true,
    };
    for arm in [ArmChoice::Sim, ArmChoice::ArxVirtual] {
        let s = insert::run(&spec(arm, 9), &scene, &copre()).unwrap();
        assert!(s.success, "{}", s.text());
        assert_eq!(
            (s.report.attempts, s.report.contacts),
            (1, 0),
            "{}",
            s.text()
        );
        assert!(
            s.report.detector.first_detection_secs.is_some(),
            "the detector never confirmed the graze: {}",
            s.text()
        );
        assert!(s.peak_contact_force_n.unwrap() < 3.0, "{}", s.text());
    }
}
