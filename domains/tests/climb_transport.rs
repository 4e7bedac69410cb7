//! Climb-Transport dynamics against the reference facts (ivntr-reference §3.5) and the
//! geometry the spec documents.

mod common;
use common::*;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::State;
use ivntr_compiler::taskgen::generate;
use rand::SeedableRng;

const R: &str = "robot0";
const GROUND_Z: f64 = -0.55;
const BODY_Z: f64 = -0.05;

/// target0 low at (1, 1) facing +x (the one to grasp); target1 high at (1, 3.5) facing +x,
/// assigned to stair0 at (3, 0); the robot at (0, -2).
fn scene() -> (Domain, State) {
    let d = domain("climb-transport");
    let mut s = state(&d, &[("robot", 1), ("target", 2), ("stair", 1)]);
    set(
        &d,
        &mut s,
        R,
        &[("gripper_open", 1.0), ("calibration_obj_id", 0.0)],
    );
    set_floats(&d, &mut s, R, "body", &pose3(0.0, -2.0, BODY_Z, 0.0, 0.0));
    set_floats(&d, &mut s, R, "hand", &pose3(0.55, -2.0, 0.26, 0.0, 0.0));
    set_floats(
        &d,
        &mut s,
        "target0",
        "pose",
        &pose3(1.0, 1.0, 0.1, 0.0, 0.0),
    );
    set(
        &d,
        &mut s,
        "target0",
        &[("object_id", 0.0), ("stair_id", -1.0)],
    );
    set_floats(
        &d,
        &mut s,
        "target1",
        "pose",
        &pose3(1.0, 3.5, 1.0, 0.0, 0.0),
    );
    set(
        &d,
        &mut s,
        "target1",
        &[("object_id", 1.0), ("stair_id", 0.0)],
    );
    set_floats(
        &d,
        &mut s,
        "stair0",
        "pose",
        &pose3(3.0, 0.0, GROUND_Z + 0.25, 0.0, 0.0),
    );
    set(
        &d,
        &mut s,
        "stair0",
        &[("object_id", 0.0), ("height", 0.25)],
    );
    (d, s)
}

/// The robot looking at target0 from 0.9 m with its hand at the view pose.
fn seeing_target0(d: &Domain, s: &State) -> State {
    let m = run(
        d,
        s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    assert!(holds(d, &m.state, "ViewableArm", &[R, "target0"]));
    let v = run(
        d,
        &m.state,
        "HandViewObject",
        &[R, "target0"],
        &[0.25, 0.0, 0.0],
    );
    assert!(v.applied && holds(d, &v.state, "HandSees", &[R, "target0"]));
    v.state
}

#[test]
fn grasp_needs_sight_the_assigned_target_and_an_empty_hand() {
    let (d, s) = scene();
    assert!(
        !run(&d, &s, "Grasp", &[R, "target0"], &[]).applied,
        "not seen"
    );
    let seen = seeing_target0(&d, &s);
    let g = run(&d, &seen, "Grasp", &[R, "target0"], &[]);
    assert!(g.applied);
    assert!(holds(&d, &g.state, "HoldingTgt", &[R, "target0"]));
    assert!(!holds(&d, &g.state, "HandEmpty", &[R]));
    // A held target is in the hand: neither seen nor viewable, and the view is clear.
    assert!(!holds(&d, &g.state, "HandSees", &[R, "target0"]));
    assert!(!holds(&d, &g.state, "ViewableArm", &[R, "target0"]));
    assert!(holds(&d, &g.state, "ViewClear", &[R]));
    // Only the assigned target can be grasped.
    let mut other = seen.clone();
    set(&d, &mut other, R, &[("calibration_obj_id", 1.0)]);
    assert!(!run(&d, &other, "Grasp", &[R, "target0"], &[]).applied);
}

#[test]
fn put_achieves_the_goal_only_with_the_held_target_over_a_seen_one() {
    let (d, s) = scene();
    let seen = seeing_target0(&d, &s);
    let g = run(&d, &seen, "Grasp", &[R, "target0"], &[]);
    // Put needs the hand to see the other target: here it sees nothing.
    assert!(!run(&d, &g.state, "Put", &[R, "target0", "target1"], &[]).applied);
    // Putting target0 onto itself is refused (and, held, it is not seen either).
    assert!(!run(&d, &g.state, "Put", &[R, "target0", "target0"], &[]).applied);
    // The high target is out of the arm's reach from the ground in front of it.
    let low = run(
        &d,
        &g.state,
        "MoveToHandViewObject",
        &[R, "target1"],
        &[0.9, 0.0, 0.0],
    );
    assert!(!holds(&d, &low.state, "ViewableArm", &[R, "target1"]));
    // Bring it into view from its stair: carry the stair 1.4 m in front of it.
    let m = run(
        &d,
        &g.state,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d, &m.state, "Reachable", &[R, "stair0"]));
    // Holding a target, the hand is not empty: no stair pick.
    assert!(!run(&d, &m.state, "PickObjectFromTop", &[R, "stair0"], &[]).applied);
    let (d2, s2) = scene();
    let m = run(
        &d2,
        &s2,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    let p = run(&d2, &m.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    assert!(holds(&d2, &p.state, "HoldingStair", &[R, "stair0"]));
    let pl = run(
        &d2,
        &p.state,
        "MoveToPlaceStair",
        &[R, "stair0", "target1"],
        &[1.4, 0.0, 0.0],
    );
    assert!(pl.applied);
    for (pred, args) in [
        ("HandEmpty", vec![R]),
        ("Reachable", vec![R, "stair0"]),
        ("Near", vec!["stair0", "target1"]),
    ] {
        assert!(
            holds(&d2, &pl.state, pred, &args),
            "{pred} after MoveToPlaceStair"
        );
    }
    let sp = get_floats(&d2, &pl.state, "stair0", "pose", 7);
    assert!(
        (sp[2] - (GROUND_Z + 0.25)).abs() < 1e-9,
        "the stair is on the ground"
    );
    assert!(
        (sp[0] - 1.6).abs() < 0.03 && (sp[1] - 3.5).abs() < 0.03,
        "{sp:?}"
    );
    // Grasp target0 (low) from the ground, then climb and put it onto target1.
    let away = run(
        &d2,
        &pl.state,
        "MoveAwayFromOffStair",
        &[R, "stair0"],
        &[2.5, -1.2],
    );
    assert!(holds(&d2, &away.state, "SurroundingClear", &[R]));
    let seen = seeing_target0(&d2, &away.state);
    let g = run(&d2, &seen, "Grasp", &[R, "target0"], &[]);
    let back = run(
        &d2,
        &g.state,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d2, &back.state, "Reachable", &[R, "stair0"]));
    let up = run(
        &d2,
        &back.state,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
    );
    assert!(up.applied && holds(&d2, &up.state, "OnStair", &[R, "stair0"]));
    assert!(holds(&d2, &up.state, "ViewableArm", &[R, "target1"]));
    let v = run(
        &d2,
        &up.state,
        "HandViewObject",
        &[R, "target1"],
        &[0.25, 0.0, 0.0],
    );
    assert!(holds(&d2, &v.state, "HandSees", &[R, "target1"]));
    assert!(!holds(
        &d2,
        &v.state,
        "GoalAchieved",
        &["target0", "target1"]
    ));
    let put = run(&d2, &v.state, "Put", &[R, "target0", "target1"], &[]);
    assert!(put.applied);
    assert!(holds(
        &d2,
        &put.state,
        "GoalAchieved",
        &["target0", "target1"]
    ));
    // The goal is ordered: target0 is on top.
    assert!(!holds(
        &d2,
        &put.state,
        "GoalAchieved",
        &["target1", "target0"]
    ));
    assert!(holds(&d2, &put.state, "HandEmpty", &[R]));
}

#[test]
fn stair_placement_noise_is_deterministic_per_seed() {
    let (d, s) = scene();
    let m = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    let p = run(&d, &m.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    let ctrl = d.controller_id("MoveToPlaceStair").unwrap();
    let place = |seed| {
        step(
            &mut Machine::new(&d),
            &p.state,
            ctrl,
            &[0, 3, 2],
            &[1.4, 0.0, 0.0],
            &mut Rng::seed_from_u64(seed),
        )
        .unwrap()
        .state
        .data
    };
    assert_eq!(place(8), place(8));
    assert_ne!(place(8), place(9));
}

#[test]
fn tasks_pick_the_assigned_target_onto_the_other() {
    let d = domain("climb-transport");
    for (dist, lo, hi) in [(Dist::Train, 0, 1), (Dist::Test, 1, 2)] {
        for t in generate(&d, dist, 20, 4).unwrap() {
            let names = &t.init.objects.names;
            let stairs = names.iter().filter(|n| n.starts_with("stair")).count();
            assert!((lo..=hi).contains(&stairs));
            assert_eq!(t.goal.len(), 1);
            let g = &t.goal[0];
            let (a, b) = (&names[g.args[0] as usize], &names[g.args[1] as usize]);
            assert_ne!(a, b);
            assert!(holds(&d, &t.init, "GraspingTgt", &[R, a]));
            for i in 0..2 {
                let z = get_floats(&d, &t.init, &format!("target{i}"), "pose", 7)[2];
                let (zlo, zhi) = if i < stairs { (1.5, 1.75) } else { (0.5, 0.7) };
                assert!(
                    (GROUND_Z + zlo..=GROUND_Z + zhi).contains(&z),
                    "target{i} at {z}"
                );
            }
        }
    }
}
