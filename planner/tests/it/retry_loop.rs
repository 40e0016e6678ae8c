//! A headless retreat-and-retry placement: a hidden box stands in for the cup, a bounding-box
//! overlap stands in for the detector, and the planner, belief and state machine do the rest.

use copre_belief::{BeliefConfig, BeliefGrid, ContactObservation, RigidGeometry};
use copre_planner::candidates::{PlacementConfig, placement_spots};
use copre_planner::primitives::{MotionPrimitive, PrimitiveConfig, swept_poses};
use copre_planner::rank::{RankConfig, rank};
use copre_planner::{Event, FailedAttempt, RetryMachine, RetryPolicy, State, TaskKind};
use copre_robot::math::{Isometry3, Vector3};

/// The hidden obstacle: an axis-aligned box (centre, half extents), m.
struct Hidden {
    center: Vector3,
    half: Vector3,
}

impl Hidden {
    fn touches(&self, geometry: &RigidGeometry, pose: &Isometry3) -> bool {
        let (lo, hi) = geometry.aabb_m(pose).unwrap();
        (0..3)
            .all(|a| lo[a] < self.center[a] + self.half[a] && hi[a] > self.center[a] - self.half[a])
    }
}

struct Outcome {
    state: State,
    final_target: Isometry3,
    belief: BeliefGrid,
}

/// Runs the placement task: the block (4 cm cube) rides at the tool origin.
fn run_placement(cup: &Hidden) -> Outcome {
    let block = RigidGeometry::cuboid(&Vector3::new(0.02, 0.02, 0.02)).unwrap();
    let mut config = BeliefConfig::default();
    config.grid.min_corner_m = [0.1, -0.25, 0.0];
    config.grid.max_corner_m = [0.5, 0.25, 0.35];
    let mut belief = BeliefGrid::new(config).unwrap();
    let prim = PrimitiveConfig::default();
    let home = Isometry3::translation(0.2, 0.0, 0.25);
    // The block's centre rests 2 cm above the table top at z = 0.03.
    let goal = Isometry3::translation(0.3, 0.0, 0.05);
    let candidates = placement_spots(&goal, &PlacementConfig::default()).unwrap();
    let plan = |target: &Isometry3| {
        let pre = MotionPrimitive::pre_place_pose(target, &prim);
        vec![
            MotionPrimitive::approach(&home, &pre, &prim).unwrap(),
            MotionPrimitive::place(target, &prim).unwrap(),
        ]
    };
    let mut failures: Vec<FailedAttempt> = Vec::new();
    let mut machine = RetryMachine::new(TaskKind::Place, RetryPolicy { max_attempts: 4 }).unwrap();
    let mut target = candidates[0].world_from_target;
    loop {
        let primitives = plan(&target);
        // Execute the approach, then the place, stopping at the first touching waypoint.
        let mut traversed: Vec<Isometry3> = Vec::new();
        let mut contact = None;
        'exec: for p in &primitives {
            for w in &p.waypoints {
                if cup.touches(&block, w) {
                    contact = Some(*w);
                    break 'exec;
                }
                traversed.push(*w);
            }
            let done = if p.waypoints.last() == traversed.last() {
                match p.kind {
                    copre_planner::PrimitiveKind::Approach => Event::ApproachDone,
                    _ => Event::TaskDone,
                }
            } else {
                unreachable!("a primitive ended without contact before its last waypoint")
            };
            machine.on_event(done).unwrap();
        }
        if machine.state().is_terminal() {
            return Outcome {
                state: machine.state().clone(),
                final_target: target,
                belief,
            };
        }
        let at = contact.expect("the attempt neither finished nor touched");
        assert_eq!(machine.on_event(Event::Contact).unwrap(), &State::Stopped);
        assert_eq!(machine.on_event(Event::Halted).unwrap(), &State::Retreat);
        let retreat = MotionPrimitive::retreat(&traversed, &prim).unwrap();
        assert!(retreat.waypoints.iter().all(|w| !cup.touches(&block, w)));
        assert_eq!(
            machine.on_event(Event::RetreatDone).unwrap(),
            &State::UpdateBelief
        );
        let motion = at.translation.vector - traversed.last().unwrap().translation.vector;
        belief.observe_free_path(&block, &traversed).unwrap();
        belief
            .observe_contact(&ContactObservation::new(&block, at, motion))
            .unwrap();
        failures.push(FailedAttempt {
            world_from_target: target,
        });
        if machine
            .on_event(Event::BeliefUpdated)
            .unwrap()
            .is_terminal()
        {
            return Outcome {
                state: machine.state().clone(),
                final_target: target,
                belief,
            };
        }
        let ranked = rank(
            &candidates,
            &belief,
            &block,
            |c| swept_poses(&plan(&c.world_from_target)),
            &failures,
            &RankConfig::default(),
        )
        .unwrap();
        target = ranked[0].candidate.world_from_target;
        machine.on_event(Event::CandidateSelected).unwrap();
    }
}

#[test]
fn a_blocked_placement_retreats_and_succeeds_at_the_next_ranked_spot() {
    // A cup 6 cm wide and 10 cm tall standing just +x of the goal, overlapping its footprint.
    let cup = Hidden {
        center: Vector3::new(0.335, 0.01, 0.08),
        half: Vector3::new(0.03, 0.03, 0.05),
    };
    let out = run_placement(&cup);
    let State::Done(success) = out.state else {
        panic!("placement failed: {:?}", out.state);
    };
    assert!(
        success.attempts >= 2 && success.attempts <= 3,
        "{success:?}"
    );
    assert_eq!(success.contacts, success.attempts - 1);
    let spot = out.final_target.translation.vector;
    assert!((spot - Vector3::new(0.3, 0.0, 0.05)).norm() <= 0.12 + 1e-9);
    // The belief's most likely obstacle lies at the cup.
    let region = out.belief.most_likely_obstacle(0.5).unwrap();
    let d = region.center_m - cup.center;
    assert!(
        d.x.abs() < cup.half.x + 0.03 && d.y.abs() < cup.half.y + 0.03,
        "{region:?}"
    );
}

#[test]
fn an_unblocked_placement_succeeds_at_once() {
    let cup = Hidden {
        center: Vector3::new(0.3, 0.2, 0.08),
        half: Vector3::new(0.03, 0.03, 0.05),
    };
    let out = run_placement(&cup);
    assert_eq!(
        out.state,
        State::Done(copre_planner::Success {
            attempts: 1,
            contacts: 0
        })
    );
}
