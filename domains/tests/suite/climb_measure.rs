//! Climb-Measure dynamics against the reference facts (ivntr-reference §3.4) and the geometry
//! the spec documents. What it shares with Climb-Transport (walks, hand view, pick, tasks) is
//! checked in `climb.rs`; the scene and the helpers are `common::climb`'s.

use crate::common::climb::*;
use crate::common::*;
use ivntr_compiler::builtins::wrap_angle;
use ivntr_compiler::state::State;

/// Carrying stair0 1.4 m in front of target1 (or walking there with an empty hand).
const CARRY: Call = ("MoveToPlaceObject", &STAIR0_TO_TARGET1, &[1.4, 0.0, 0.0]);
/// Putting the held stair0 down ahead.
const PLACE: Call = ("PlaceObjectInFront", &STAIR0_TO_TARGET1, &[]);

#[test]
fn viewable_arm_is_the_arm_ik() {
    let (d, s) = MEASURE.scene();
    assert!(holds(&d, &s, "ViewClear", &[R]));
    // 0.9 m in front of the low target, facing it: its view pose is in reach.
    let r = before_target0(&d, &s);
    assert_facts(
        &d,
        &r,
        &[("Close", &[R, "target0"], true), ("ViewClear", &[R], false)],
    );
    // The same spot in front of the high target is out of reach from the ground; facing away
    // from the low target, nothing is in reach.
    for (target, dyaw) in [("target1", 0.0), ("target0", PI)] {
        let r = run(
            &d,
            &s,
            "MoveToHandViewObject",
            &[R, target],
            &[0.9, 0.0, dyaw],
        );
        let why = format!("0.9 m in front of {target} turned by {dyaw}");
        assert!(!holds(&d, &r.state, "ViewableArm", &[R, target]), "{why}");
    }
}

#[test]
fn moves_add_bounded_noise_that_is_deterministic_per_seed() {
    let (d, s) = MEASURE.scene();
    let view: Call = ("MoveToHandViewObject", &[R, "target0"], &[0.9, 0.0, 0.0]);
    assert_noise_follows_the_seed(&d, &s, view, 4);
    let (ctrl, args, params) = view;
    let rel0 = hand_in_body(&d, &s);
    for seed in 0..50 {
        let r = run_seeded(&d, &s, ctrl, args, params, seed);
        // Tighter than `assert_body_at`: the bounds themselves, to rounding.
        let b = body(&d, &r.state);
        let off = (b.translation.x - 1.9).hypot(b.translation.y - 1.0);
        assert!(off <= TRANS_NOISE + 1e-12, "translation noise {off}");
        let yaw = wrap_angle(b.rotation.euler_angles().2 - PI);
        assert!(yaw.abs() <= ANGLE_NOISE + 1e-12, "yaw noise {yaw}");
        assert!((b.translation.z - BODY_Z).abs() < 1e-12, "on the ground");
        // The hand moved rigidly with the noisy body (one draw moves both).
        let rel = hand_in_body(&d, &r.state);
        assert!((rel.translation.vector - rel0.translation.vector).norm() < 1e-9);
    }
}

#[test]
fn pick_carry_and_place_a_stair() {
    let (d, s) = MEASURE.scene();
    // Too far to reach the stair: the pick is a no-op.
    assert!(!holds(&d, &s, "Reachable", &[R, "stair0"]));
    assert!(!run(&d, &s, "PickObjectFromTop", &[R, "stair0"], &[]).applied);
    // 0.75 m along the stair's x-axis, facing it: Reachable, and no longer clear of it.
    let m = at_stair0(&d, &s);
    assert!(!holds(&d, &m, "SurroundingClear", &[R]));
    // Facing 30° off the stair breaks Reachable's facing test.
    let off = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, PI / 6.0],
    );
    assert!(!holds(&d, &off.state, "Reachable", &[R, "stair0"]));
    let pick: Call = ("PickObjectFromTop", &[R, "stair0"], &[]);
    let p = assert_step(
        &d,
        &m,
        pick,
        &[
            ("Holding", &[R, "stair0"], true),
            ("HandEmpty", &[R], false),
        ],
    );
    // Holding a stair, moves that do not carry it are refused.
    let view = run(
        &d,
        &p,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    assert!(!view.applied);
    // Carried 1.4 m in front of the high target; the stair follows the hand.
    let c = assert_step(&d, &p, CARRY, &[("Close", &[R, "target1"], true)]);
    let sp = get_floats(&d, &c, "stair0", "pose", 7);
    let b = body(&d, &c);
    let carried = (sp[0] - b.translation.x).hypot(sp[1] - b.translation.y);
    assert!(carried < 1.2 && sp[2] > GROUND_Z + 0.3, "carried: {sp:?}");
    let pl = assert_step(&d, &c, PLACE, &STAIR0_PUT_BEFORE_TARGET1);
    assert!(!holds(&d, &pl, "Holding", &[R, "stair0"]));
    let sp = get_floats(&d, &pl, "stair0", "pose", 7);
    assert!((sp[2] - STAIR_Z).abs() < 1e-9, "on the ground: {sp:?}");
    // 0.8 ahead of the body (which stands at x ≈ 2.4 facing −x), within the noise.
    let b = body(&d, &pl);
    assert!((sp[0] - (b.translation.x - 0.8)).abs() < 0.03, "{sp:?}");
    // Climbing onto the stair puts the high target in reach; it is not on the ground any more.
    assert_step(
        &d,
        &pl,
        CLIMB,
        &[
            ("OnStair", &[R, "stair0"], true),
            ("OnGround", &[R], false),
            ("ViewableArm", &[R, "target1"], true),
        ],
    );
    // The climb needs the stair applied to the target: target0 is not stair0's.
    assert!(!run(&d, &pl, CLIMB.0, &[R, "stair0", "target0"], &[]).applied);
}

#[test]
fn hand_view_needs_the_arm_to_reach() {
    let (d, s) = MEASURE.scene();
    // From the start pose the low target's view pose is out of reach: a no-op.
    let r = run(&d, &s, "HandViewObject", &[R, "target0"], &[0.25, 0.0, 0.0]);
    assert!(!r.applied);
    // In front of it, the hand views it (seeing_target0 checks HandSees).
    let v = seeing_target0(&d, &s);
    // 0.34 m off, within the camera's [0.15, 0.35], but at azimuth 0.3 rad (17°) from the
    // target's axis: the arm gets there, outside the camera's 15° cone.
    let far = run(
        &d,
        &before_target0(&d, &s),
        "HandViewObject",
        &[R, "target0"],
        &[0.34, 0.0, 0.3],
    );
    assert!(far.applied, "in the arm's reach");
    assert!(!holds(&d, &far.state, "HandSees", &[R, "target0"]));
    let c = run(&d, &v, "Calibrate", &[R, "target0"], &[]).state;
    let measure: Call = ("Measure", &[R, "target0"], &[]);
    assert_step(&d, &c, measure, &[("Measured", &["target0"], true)]);
}

// ---- every controller's success and failure conditions (the shared ones in `climb.rs`)

/// Calibrate: with the hand seeing the calibration target it sets `calibrated` and nothing else;
/// not seen, or seen but not the calibration target, it is a no-op.
#[test]
fn calibrate_needs_the_hand_on_the_calibration_target() {
    let (d, s) = MEASURE.scene();
    let args = [R, "target0"];
    assert_noop(
        &d,
        &s,
        "Calibrate",
        &args,
        &[],
        "the hand does not see target0",
    );
    let seen = seeing_target0(&d, &s);
    let c = run(&d, &seen, "Calibrate", &args, &[]);
    assert!(c.applied);
    assert_eq!(get(&d, &c.state, R, "calibrated"), 1.0);
    assert_changes_only(&d, &seen, &c.state, &[(R, "calibrated", 1)]);
    // The robot's id names target1 now: seeing target0 is not enough.
    let mut other = seen.clone();
    set(&d, &mut other, R, &[("calibration_obj_id", 1.0)]);
    let why = "target0 is not the calibration target";
    assert_noop(&d, &other, "Calibrate", &args, &[], why);
}

/// Measure: seen and calibrated, it sets the target's `measured` and nothing else; uncalibrated,
/// or calibrated without the hand seeing the target, it is a no-op.
#[test]
fn measure_needs_sight_and_calibration() {
    let (d, s) = MEASURE.scene();
    let args = [R, "target0"];
    let seen = seeing_target0(&d, &s);
    let calibrated = |s: &State| {
        let mut s = s.clone();
        set(&d, &mut s, R, &[("calibrated", 1.0)]);
        s
    };
    for (from, why) in [
        (seen.clone(), "the robot is not calibrated"),
        (calibrated(&s), "the hand does not see target0"),
    ] {
        assert_noop(&d, &from, "Measure", &args, &[], why);
    }
    let ready = calibrated(&seen);
    let m = run(&d, &ready, "Measure", &args, &[]);
    assert!(m.applied);
    assert_eq!(get(&d, &m.state, "target0", "measured"), 1.0);
    assert_changes_only(&d, &ready, &m.state, &[("target0", "measured", 1)]);
    assert!(!holds(&d, &m.state, "Measured", &["target1"]));
}

/// MoveAwayFromObject (from the ground) and MoveAwayFromObjectStair (down from the stair): the
/// body goes `d` from the target in direction `angle`, facing it, on the ground, within the
/// noise, and the hand is stowed; only the body and hand change. A closed gripper makes both
/// no-ops.
#[test]
fn away_moves_stow_the_hand_far_from_the_target() {
    let (d, s) = MEASURE.scene();
    let seen = seeing_target0(&d, &s);
    let (dist, angle) = (2.0, -PI / 2.0);
    let away: Call = ("MoveAwayFromObject", &[R, "target0"], &[dist, angle]);
    assert_walks_away(
        &d,
        &seen,
        away,
        ([1.0, 1.0 - dist], angle + PI),
        &[
            ("ViewClear", &[R], true),
            ("Close", &[R, "target0"], false),
            ("HandSees", &[R, "target0"], false),
        ],
    );
    // Down from the stair in front of target1: on the ground again, 2.5 m off along +x, which
    // clears the stair (0.6 m in front of the target) by more than 1.5 m.
    let placed = MEASURE.stair0_before_target1(&d, &s);
    let up = assert_step(&d, &placed, CLIMB, &[("OnStair", &[R, "stair0"], true)]);
    let down: Call = ("MoveAwayFromObjectStair", &STAIR0_TO_TARGET1, &[2.5, 0.0]);
    assert_walks_away(
        &d,
        &up,
        down,
        ([3.5, 3.0], PI),
        &[
            ("OnGround", &[R], true),
            ("SurroundingClear", &[R], true),
            ("ViewClear", &[R], true),
            ("OnStair", &[R, "stair0"], false),
        ],
    );
    for (from, call) in [(&seen, away), (&up, down)] {
        assert_refused(&d, &closed(&d, from), call, "the hand is not empty");
    }
}

/// MoveToPlaceObject: a walk relative to the target; a held stair goes with the hand (0.2 m
/// below it, facing away from the body), an unheld one stays put. A no-op when the gripper is
/// closed on something other than this stair (neither disjunct of the guard holds).
#[test]
fn move_to_place_carries_only_a_held_stair() {
    let (d, s) = MEASURE.scene();
    let to = ([2.4, 3.0], PI);
    // Empty hand: the robot walks, the stair stays.
    assert_walk_carries_hand(&d, &s, CARRY, 0, to, &[]);
    // Holding the stair: it follows the hand.
    let p = MEASURE.picked_stair0(&d, &s);
    for seed in SEEDS {
        let c = assert_walk_carries_hand(&d, &p, CARRY, seed, to, &[("stair0", "pose", 7)]);
        assert_stair0_below_hand(&d, &c);
        assert_facts(
            &d,
            &c,
            &[
                ("Holding", &[R, "stair0"], true),
                ("Close", &[R, "target1"], true),
            ],
        );
    }
    let why = "the hand is closed and stair0 is not held";
    assert_refused(&d, &closed(&d, &s), CARRY, why);
}

/// PlaceObjectInFront: the held stair goes down 0.8 m ahead of the body, on the ground (its
/// height above it), facing the body, within the noise; the gripper opens and the hand stows;
/// the body does not move. A no-op with the gripper closed but the stair's flag clear, or the
/// flag set but the gripper open (Holding needs both).
#[test]
fn place_in_front_puts_the_held_stair_down_ahead() {
    let (d, s) = MEASURE.scene();
    let p = MEASURE.picked_stair0(&d, &s);
    let c = assert_step(&d, &p, CARRY, &[]);
    let (place, args, params) = PLACE;
    for seed in SEEDS {
        let pl = run_seeded(&d, &c, place, args, params, seed);
        assert!(pl.applied);
        assert_stair0_put_down_ahead(&d, &pl.state);
        assert_changes_only(
            &d,
            &c,
            &pl.state,
            &[
                ("stair0", "pose", 7),
                ("stair0", "held", 1),
                (R, "gripper_open", 1),
                (R, "hand", 7),
            ],
        );
    }
    // Holding needs both the stair's flag and a closed gripper: each alone is not enough.
    for (o, f, v, why) in [
        ("stair0", "held", 0.0, "stair0 is not held"),
        (R, "gripper_open", 1.0, "the gripper is open"),
    ] {
        let mut half = c.clone();
        set(&d, &mut half, o, &[(f, v)]);
        assert_refused(&d, &half, PLACE, why);
    }
}

/// MoveToOnStairsHandViewObject: the body goes onto the stair (0.5 m above its top centre,
/// facing back along its x-axis, within the noise) and the hand stows; only the body and hand
/// change, and the high target comes into the arm's reach. A no-op with a closed gripper, with a
/// stair not applied to the target, or with the stair not near the target.
#[test]
fn climb_onto_stair_needs_an_empty_hand_its_target_and_near() {
    let (d, s) = MEASURE.scene();
    // The robot stays at its start, 5 m from the stair: unlike Climb-Transport's, this guard
    // does not check that the stair is reachable (only the oracle's Reachable precondition does).
    let placed = MEASURE.stair0_before_target1(&d, &s);
    assert_climbs_onto_stair0(&d, &placed);
    assert_refused(&d, &closed(&d, &placed), CLIMB, "the hand is not empty");
    assert_climb_needs_stair0_applied(&d, &placed);
    // stair0 where it starts, 3.6 m from target1.
    assert!(holds(&d, &s, "AppliedTo", &["stair0", "target1"]));
    assert_refused(&d, &s, CLIMB, "stair0 is not near target1");
}
