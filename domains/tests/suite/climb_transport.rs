//! Climb-Transport dynamics against the reference facts (ivntr-reference §3.5) and the
//! geometry the spec documents. What it shares with Climb-Measure (walks, hand view, pick,
//! tasks) is checked in `climb.rs`; the scene and the helpers are `common::climb`'s.

use crate::common::climb::*;
use crate::common::*;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::Step;
use ivntr_compiler::state::State;

/// Carrying stair0 1.4 m in front of target1 (or walking there with no stair in the hand).
const PLACE: Call = ("MoveToPlaceStair", &STAIR0_TO_TARGET1, &[1.4, 0.0, 0.0]);

/// Grasp of target0, the target the scene's robot is assigned.
fn grasp_target0(d: &Domain, s: &State) -> Step {
    run(d, s, "Grasp", &[R, "target0"], &[])
}

#[test]
fn grasp_needs_sight_the_assigned_target_and_an_empty_hand() {
    let (d, s) = TRANSPORT.scene();
    assert!(!grasp_target0(&d, &s).applied, "not seen");
    let seen = seeing_target0(&d, &s);
    let g = grasp_target0(&d, &seen);
    assert!(g.applied);
    // A held target is in the hand: neither seen nor viewable, and the view is clear.
    assert_facts(
        &d,
        &g.state,
        &[
            ("HoldingTgt", &[R, "target0"], true),
            ("HandEmpty", &[R], false),
            ("HandSees", &[R, "target0"], false),
            ("ViewableArm", &[R, "target0"], false),
            ("ViewClear", &[R], true),
        ],
    );
    // Only the assigned target can be grasped.
    let mut other = seen.clone();
    set(&d, &mut other, R, &[("calibration_obj_id", 1.0)]);
    assert!(!grasp_target0(&d, &other).applied);
}

#[test]
fn put_achieves_the_goal_only_with_the_held_target_over_a_seen_one() {
    let (d, s) = TRANSPORT.scene();
    let seen = seeing_target0(&d, &s);
    let g = grasp_target0(&d, &seen);
    // Put needs the hand to see the other target: here it sees nothing. Putting target0 onto
    // itself is refused (and, held, it is not seen either).
    for onto in ["target1", "target0"] {
        let put = run(&d, &g.state, "Put", &[R, "target0", onto], &[]);
        assert!(!put.applied, "target0 onto {onto}");
    }
    // The high target is out of the arm's reach from the ground in front of it.
    let low = run(
        &d,
        &g.state,
        "MoveToHandViewObject",
        &[R, "target1"],
        &[0.9, 0.0, 0.0],
    );
    assert!(!holds(&d, &low.state, "ViewableArm", &[R, "target1"]));
    // Holding a target, the hand is not empty: no stair pick, even in reach.
    let m = at_stair0(&d, &g.state);
    assert!(!run(&d, &m, "PickObjectFromTop", &[R, "stair0"], &[]).applied);
    // Bring it into view from its stair: carry the stair 1.4 m in front of it.
    let p = TRANSPORT.picked_stair0(&d, &s);
    let pl = assert_step(&d, &p, PLACE, &STAIR0_PUT_BEFORE_TARGET1);
    let sp = get_floats(&d, &pl, "stair0", "pose", 7);
    assert!((sp[2] - STAIR_Z).abs() < 1e-9, "the stair is on the ground");
    assert!(
        (sp[0] - 1.6).abs() < 0.03 && (sp[1] - 3.5).abs() < 0.03,
        "{sp:?}"
    );
    // Grasp target0 (low) from the ground, then climb and put it onto target1.
    let away = run(
        &d,
        &pl,
        "MoveAwayFromOffStair",
        &[R, "stair0"],
        &[2.5, -1.2],
    );
    assert!(holds(&d, &away.state, "SurroundingClear", &[R]));
    let seen = seeing_target0(&d, &away.state);
    let g = grasp_target0(&d, &seen);
    let back = at_stair0(&d, &g.state);
    let up = assert_step(
        &d,
        &back,
        CLIMB,
        &[
            ("OnStair", &[R, "stair0"], true),
            ("ViewableArm", &[R, "target1"], true),
        ],
    );
    let v = run(
        &d,
        &up,
        "HandViewObject",
        &[R, "target1"],
        &[0.25, 0.0, 0.0],
    );
    assert_facts(
        &d,
        &v.state,
        &[
            ("HandSees", &[R, "target1"], true),
            ("GoalAchieved", &["target0", "target1"], false),
        ],
    );
    // The goal is ordered: target0 is on top.
    assert_step(
        &d,
        &v.state,
        ("Put", &[R, "target0", "target1"], &[]),
        &[
            ("GoalAchieved", &["target0", "target1"], true),
            ("GoalAchieved", &["target1", "target0"], false),
            ("HandEmpty", &[R], true),
        ],
    );
}

#[test]
fn stair_placement_noise_is_deterministic_per_seed() {
    let (d, s) = TRANSPORT.scene();
    let p = TRANSPORT.picked_stair0(&d, &s);
    assert_noise_follows_the_seed(&d, &p, PLACE, 8);
}

/// Each generated task (the layout is checked in `climb.rs`) has one goal: the target the
/// robot is assigned to grasp, onto the other one.
#[test]
fn tasks_pick_the_assigned_target_onto_the_other() {
    let d = domain(TRANSPORT.name);
    for (_, t) in TRANSPORT.tasks(&d, 4) {
        let names = &t.init.objects.names;
        assert_eq!(t.goal.len(), 1);
        let g = &t.goal[0];
        let (a, b) = (&names[g.args[0] as usize], &names[g.args[1] as usize]);
        assert_ne!(a, b);
        assert!(holds(&d, &t.init, "GraspingTgt", &[R, a]));
    }
}

// ---- every controller's success and failure conditions (the shared ones in `climb.rs`)

/// Grasp: with the hand seeing the assigned target and empty, the target becomes held, the
/// gripper closes and the arm stows; nothing else changes (the target's pose goes stale). A
/// no-op with the gripper already closed.
#[test]
fn grasp_takes_the_target_into_a_stowed_hand() {
    let (d, s) = TRANSPORT.scene();
    let seen = seeing_target0(&d, &s);
    let g = grasp_target0(&d, &seen);
    assert!(g.applied);
    assert_eq!(get(&d, &g.state, "target0", "held"), 1.0);
    assert_eq!(get(&d, &g.state, R, "gripper_open"), 0.0);
    assert_hand_at_joints(&d, &g.state, &STOW);
    assert_changes_only(
        &d,
        &seen,
        &g.state,
        &[
            ("target0", "held", 1),
            (R, "gripper_open", 1),
            (R, "hand", 7),
        ],
    );
    let closed = closed(&d, &seen);
    assert!(holds(&d, &closed, "HandSees", &[R, "target0"]));
    let why = "the hand is not empty";
    assert_noop(&d, &closed, "Grasp", &[R, "target0"], &[], why);
}

/// MoveAwayFromOffStair (from beside the stair) and MoveAwayFromOnStair (down from it, holding
/// the target): the body goes `d` from the stair in direction `angle`, facing it, on the
/// ground, within the noise, and the hand stows; only the body and hand change. Any stair in the
/// hand makes both no-ops.
#[test]
fn away_moves_leave_the_stair_with_a_stowed_hand() {
    let (d, s) = TRANSPORT.scene();
    let at = at_stair0(&d, &s);
    let (dist, angle) = (2.5f64, -1.2f64);
    let off: Call = ("MoveAwayFromOffStair", &[R, "stair0"], &[dist, angle]);
    assert_walks_away(
        &d,
        &at,
        off,
        ([3.0 + dist * angle.cos(), dist * angle.sin()], angle + PI),
        &[
            ("SurroundingClear", &[R], true),
            ("Reachable", &[R, "stair0"], false),
        ],
    );
    // On the stair before target1 with target0 in the hand; down 2.5 m along +x.
    let ready = holding_target0(&d, &at_stair0(&d, &TRANSPORT.stair0_before_target1(&d, &s)));
    let up = assert_step(&d, &ready, CLIMB, &[("OnStair", &[R, "stair0"], true)]);
    let down: Call = (
        "MoveAwayFromOnStair",
        &[R, "stair0", "target0"],
        &[2.5, 0.0],
    );
    assert_walks_away(
        &d,
        &up,
        down,
        ([1.6 + 2.5, 3.5], PI),
        &[
            ("OnGround", &[R], true),
            ("SurroundingClear", &[R], true),
            ("HoldingTgt", &[R, "target0"], true),
            ("OnStair", &[R, "stair0"], false),
        ],
    );
    for (from, call) in [(&at, off), (&up, down)] {
        let carrying = TRANSPORT.holding_stair(&d, from, "stair0");
        assert_refused(&d, &carrying, call, "a stair is held");
    }
}

/// MoveToOnStairsHandViewObject: the body goes onto the stair (0.5 m above its top centre,
/// facing back along its x-axis, within the noise) and the hand stows; only the body and hand
/// change, and the high target comes into the arm's reach. A no-op with any stair in the hand,
/// with a stair not applied to the target, not near it, or not reachable from the body.
#[test]
fn climb_onto_stair_needs_its_target_near_and_reachable() {
    let (d, s) = TRANSPORT.scene_with_stairs(2);
    let placed = TRANSPORT.stair0_before_target1(&d, &s);
    let ready = at_stair0(&d, &placed);
    assert_climbs_onto_stair0(&d, &ready);
    // stair1 in the hand: stair0 is still reachable and near, but no stair may be held.
    let carrying = TRANSPORT.holding_stair(&d, &ready, "stair1");
    assert!(holds(&d, &carrying, "Reachable", &[R, "stair0"]));
    assert_refused(&d, &carrying, CLIMB, "stair1 is held");
    assert_climb_needs_stair0_applied(&d, &ready);
    // Beside stair0 where it starts, 3.6 m from target1: reachable, not near.
    let far = at_stair0(&d, &s);
    assert_refused(&d, &far, CLIMB, "stair0 is not near target1");
    // The stair near target1 but the robot at its start: near, not reachable (where
    // Climb-Measure's climb, which does not check reach, goes ahead).
    assert!(!holds(&d, &placed, "Reachable", &[R, "stair0"]));
    assert_refused(&d, &placed, CLIMB, "stair0 is out of reach");
}

/// MoveToPlaceStair: a walk relative to the target. Carrying this stair, it is put down 0.8 m
/// ahead of the body, on the ground, facing the body (within the noise), unheld, the gripper
/// opens and the arm stows. With no stair in the hand, only the body and hand move (a held
/// target stays held). A no-op while another stair is held.
#[test]
fn move_to_place_stair_puts_a_held_stair_down_ahead() {
    let (d, s) = TRANSPORT.scene_with_stairs(2);
    let p = TRANSPORT.picked_stair0(&d, &s);
    let (ctrl, args, params) = PLACE;
    for seed in SEEDS {
        let pl = run_seeded(&d, &p, ctrl, args, params, seed);
        assert!(pl.applied);
        assert_body_at(&d, &pl.state, [2.4, 3.5], PI, BODY_Z);
        assert_stair0_put_down_ahead(&d, &pl.state);
        assert_changes_only(
            &d,
            &p,
            &pl.state,
            &[
                (R, "body", 7),
                (R, "hand", 7),
                (R, "gripper_open", 1),
                ("stair0", "pose", 7),
                ("stair0", "held", 1),
            ],
        );
    }
    // Nothing held, or only a target: a walk that carries the hand; the stair stays put and the
    // gripper keeps its state.
    for from in [s.clone(), holding_target0(&d, &s)] {
        assert_walk_carries_hand(&d, &from, PLACE, 0, ([2.4, 3.5], PI), &[]);
    }
    let carrying = TRANSPORT.holding_stair(&d, &s, "stair1");
    assert_refused(&d, &carrying, PLACE, "stair1 is held");
}

/// Put: holding `a` with the hand seeing `b`, `a` is set 0.1 m above `b` (in `b`'s frame, with
/// its orientation), unheld, both achieved, the gripper opens; nothing else changes. A no-op
/// when `a` is not held (flag or gripper) or `b` is not seen. `a != b` cannot fail alone: a held
/// target is never seen.
#[test]
fn put_sets_the_held_target_on_the_seen_one() {
    let (d, s) = TRANSPORT.scene();
    let seen = seeing_target0(&d, &s);
    let mut full = closed(&d, &seen);
    set(&d, &mut full, "target1", &[("held", 1.0)]);
    assert_facts(
        &d,
        &full,
        &[
            ("HoldingTgt", &[R, "target1"], true),
            ("HandSees", &[R, "target0"], true),
        ],
    );
    let args = [R, "target1", "target0"];
    let put = run(&d, &full, "Put", &args, &[]);
    assert!(put.applied);
    let want = pose_of(&d, &full, "target0", "pose") * nalgebra::Translation3::new(0.0, 0.0, 0.1);
    assert!(same_pose(
        &pose_of(&d, &put.state, "target1", "pose"),
        &want,
        1e-12
    ));
    for (o, f, v) in [
        ("target1", "held", 0.0),
        ("target1", "achieved", 1.0),
        ("target0", "achieved", 1.0),
        (R, "gripper_open", 1.0),
    ] {
        assert_eq!(get(&d, &put.state, o, f), v, "{o}.{f}");
    }
    assert_changes_only(
        &d,
        &full,
        &put.state,
        &[
            ("target1", "pose", 7),
            ("target1", "held", 1),
            ("target1", "achieved", 1),
            ("target0", "achieved", 1),
            (R, "gripper_open", 1),
        ],
    );
    assert_facts(
        &d,
        &put.state,
        &[
            ("GoalAchieved", &["target1", "target0"], true),
            ("GoalAchieved", &["target0", "target1"], false),
        ],
    );

    // Each guard conjunct broken alone.
    let mut open = full.clone();
    set(&d, &mut open, R, &[("gripper_open", 1.0)]);
    let mut unheld = full.clone();
    set(&d, &mut unheld, "target1", &[("held", 0.0)]);
    let mut blind = full.clone();
    set_floats(&d, &mut blind, R, "hand", &get_floats(&d, &s, R, "hand", 7));
    for (from, why) in [
        (open, "the gripper is open"),
        (unheld, "target1 is not held"),
        (blind, "the hand does not see target0"),
    ] {
        assert_noop(&d, &from, "Put", &args, &[], why);
    }
    let onto_itself = [R, "target1", "target1"];
    assert_noop(&d, &full, "Put", &onto_itself, &[], "a target onto itself");
}
