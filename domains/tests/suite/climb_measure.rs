//! Climb-Measure dynamics against the reference facts (ivntr-reference §3.4) and the geometry
//! the spec documents.

use crate::common::*;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::simulator::{Step, step};
use ivntr_compiler::state::State;
use ivntr_compiler::taskgen::generate;
use rand::SeedableRng;
use std::f64::consts::PI;

const R: &str = "robot0";
const GROUND_Z: f64 = -0.55;
const BODY_Z: f64 = -0.05;

/// target0 low at (1, 1) facing +x; target1 high at (1, 3) facing +x, assigned to stair0;
/// stair0 on the ground at (3, 0), its x-axis along +x; the robot at (0, -2) with a stowed hand
/// (set by the first move).
fn scene() -> (Domain, State) {
    let d = domain("climb-measure");
    let s = scene_of(
        &d,
        &[("robot", 1), ("target", 2), ("stair", 1)],
        &[
            Placed {
                name: R,
                poses: &[
                    ("body", pose3(0.0, -2.0, BODY_Z, 0.0, 0.0)),
                    ("hand", pose3(0.55, -2.0, 0.26, 0.0, 0.0)),
                ],
                features: &[("gripper_open", 1.0), ("calibration_obj_id", 0.0)],
            },
            Placed {
                name: "target0",
                poses: &[("pose", pose3(1.0, 1.0, 0.55, 0.0, 0.0))],
                features: &[("object_id", 0.0), ("stair_id", -1.0)],
            },
            Placed {
                name: "target1",
                poses: &[("pose", pose3(1.0, 3.0, 1.0, 0.0, 0.0))],
                features: &[("object_id", 1.0), ("stair_id", 0.0)],
            },
            Placed {
                name: "stair0",
                poses: &[("pose", pose3(3.0, 0.0, GROUND_Z + 0.25, 0.0, 0.0))],
                features: &[("object_id", 0.0), ("height", 0.25)],
            },
        ],
    );
    (d, s)
}

fn step_seed(d: &Domain, s: &State, ctrl: &str, args: &[u32], p: &[f64], seed: u64) -> Step {
    step(
        &mut Machine::new(d),
        s,
        d.controller_id(ctrl).unwrap(),
        args,
        p,
        &mut Rng::seed_from_u64(seed),
    )
    .unwrap()
}

fn body(d: &Domain, s: &State) -> nalgebra::Isometry3<f64> {
    iso(&get_floats(d, s, R, "body", 7))
}

#[test]
fn viewable_arm_is_the_arm_ik() {
    let (d, s) = scene();
    assert!(holds(&d, &s, "ViewClear", &[R]));
    // 0.9 m in front of the low target, facing it: its view pose is in reach.
    let r = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    assert!(r.applied);
    assert!(holds(&d, &r.state, "ViewableArm", &[R, "target0"]));
    assert!(holds(&d, &r.state, "Close", &[R, "target0"]));
    assert!(!holds(&d, &r.state, "ViewClear", &[R]));
    // The same spot in front of the high target: out of reach from the ground.
    let r = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target1"],
        &[0.9, 0.0, 0.0],
    );
    assert!(!holds(&d, &r.state, "ViewableArm", &[R, "target1"]));
    // Facing away from the low target, nothing is in reach.
    let r = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, PI],
    );
    assert!(!holds(&d, &r.state, "ViewableArm", &[R, "target0"]));
}

#[test]
fn moves_add_bounded_noise_that_is_deterministic_per_seed() {
    let (d, s) = scene();
    let args = [0, 1];
    let a = step_seed(&d, &s, "MoveToHandViewObject", &args, &[0.9, 0.0, 0.0], 4);
    let b = step_seed(&d, &s, "MoveToHandViewObject", &args, &[0.9, 0.0, 0.0], 4);
    let c = step_seed(&d, &s, "MoveToHandViewObject", &args, &[0.9, 0.0, 0.0], 5);
    assert_eq!(a.state.data, b.state.data);
    assert_ne!(a.state.data, c.state.data);
    for seed in 0..50 {
        let r = step_seed(
            &d,
            &s,
            "MoveToHandViewObject",
            &args,
            &[0.9, 0.0, 0.0],
            seed,
        );
        let b = body(&d, &r.state);
        let off = (b.translation.x - 1.9).hypot(b.translation.y - 1.0);
        assert!(off <= 0.02 + 1e-12, "translation noise {off}");
        let yaw = ivntr_compiler::builtins::wrap_angle(b.rotation.euler_angles().2 - PI);
        assert!(yaw.abs() <= 0.03 + 1e-12, "yaw noise {yaw}");
        assert!((b.translation.z - BODY_Z).abs() < 1e-12, "on the ground");
        // The hand moved rigidly with the noisy body (one draw moves both).
        let rel = b.inverse() * iso(&get_floats(&d, &r.state, R, "hand", 7));
        let rel0 = body(&d, &s).inverse() * iso(&get_floats(&d, &s, R, "hand", 7));
        assert!((rel.translation.vector - rel0.translation.vector).norm() < 1e-9);
    }
}

#[test]
fn pick_carry_and_place_a_stair() {
    let (d, s) = scene();
    // Too far to reach the stair: the pick is a no-op.
    assert!(!holds(&d, &s, "Reachable", &[R, "stair0"]));
    assert!(!run(&d, &s, "PickObjectFromTop", &[R, "stair0"], &[]).applied);
    // 0.75 m along the stair's x-axis, facing it.
    let m = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d, &m.state, "Reachable", &[R, "stair0"]));
    assert!(!holds(&d, &m.state, "SurroundingClear", &[R]));
    // Facing 30° off the stair breaks Reachable's facing test.
    let off = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, PI / 6.0],
    );
    assert!(!holds(&d, &off.state, "Reachable", &[R, "stair0"]));
    let p = run(&d, &m.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    assert!(p.applied && holds(&d, &p.state, "Holding", &[R, "stair0"]));
    assert!(!holds(&d, &p.state, "HandEmpty", &[R]));
    // Holding a stair, moves that do not carry it are refused.
    assert!(
        !run(
            &d,
            &p.state,
            "MoveToHandViewObject",
            &[R, "target0"],
            &[0.9, 0.0, 0.0]
        )
        .applied
    );
    // Carried 1.4 m in front of the high target; the stair follows the hand.
    let c = run(
        &d,
        &p.state,
        "MoveToPlaceObject",
        &[R, "stair0", "target1"],
        &[1.4, 0.0, 0.0],
    );
    assert!(c.applied && holds(&d, &c.state, "Close", &[R, "target1"]));
    let sp = get_floats(&d, &c.state, "stair0", "pose", 7);
    let b = body(&d, &c.state);
    let carried = (sp[0] - b.translation.x).hypot(sp[1] - b.translation.y);
    assert!(carried < 1.2 && sp[2] > GROUND_Z + 0.3, "carried: {sp:?}");
    let pl = run(
        &d,
        &c.state,
        "PlaceObjectInFront",
        &[R, "stair0", "target1"],
        &[],
    );
    assert!(pl.applied);
    let sp = get_floats(&d, &pl.state, "stair0", "pose", 7);
    assert!(
        (sp[2] - (GROUND_Z + 0.25)).abs() < 1e-9,
        "on the ground: {sp:?}"
    );
    // 0.8 ahead of the body (which stands at x ≈ 2.4 facing −x), within the noise.
    let b = body(&d, &pl.state);
    assert!((sp[0] - (b.translation.x - 0.8)).abs() < 0.03, "{sp:?}");
    for (pred, args) in [
        ("HandEmpty", vec![R]),
        ("Reachable", vec![R, "stair0"]),
        ("Near", vec!["stair0", "target1"]),
    ] {
        assert!(
            holds(&d, &pl.state, pred, &args),
            "{pred} after the placement"
        );
    }
    assert!(!holds(&d, &pl.state, "Holding", &[R, "stair0"]));
    // Climbing onto the stair puts the high target in reach; it is not on the ground any more.
    let up = run(
        &d,
        &pl.state,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
    );
    assert!(up.applied);
    assert!(holds(&d, &up.state, "OnStair", &[R, "stair0"]));
    assert!(!holds(&d, &up.state, "OnGround", &[R]));
    assert!(holds(&d, &up.state, "ViewableArm", &[R, "target1"]));
    // The climb needs the stair applied to the target: target0 is not stair0's.
    assert!(
        !run(
            &d,
            &pl.state,
            "MoveToOnStairsHandViewObject",
            &[R, "stair0", "target0"],
            &[]
        )
        .applied
    );
}

#[test]
fn hand_view_needs_the_arm_to_reach() {
    let (d, s) = scene();
    // From the start pose the low target's view pose is out of reach: a no-op.
    let r = run(&d, &s, "HandViewObject", &[R, "target0"], &[0.25, 0.0, 0.0]);
    assert!(!r.applied);
    let m = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    let v = run(
        &d,
        &m.state,
        "HandViewObject",
        &[R, "target0"],
        &[0.25, 0.0, 0.0],
    );
    assert!(v.applied && holds(&d, &v.state, "HandSees", &[R, "target0"]));
    // 0.4 m is beyond the camera's [0.15, 0.35].
    let far = run(
        &d,
        &m.state,
        "HandViewObject",
        &[R, "target0"],
        &[0.34, 0.0, 0.3],
    );
    assert!(!holds(&d, &far.state, "HandSees", &[R, "target0"]));
    let c = run(&d, &v.state, "Calibrate", &[R, "target0"], &[]);
    let me = run(&d, &c.state, "Measure", &[R, "target0"], &[]);
    assert!(me.applied && holds(&d, &me.state, "Measured", &["target0"]));
}

#[test]
fn tasks_have_high_targets_for_their_stairs() {
    let d = domain("climb-measure");
    for (dist, lo, hi) in [(Dist::Train, 0, 1), (Dist::Test, 1, 2)] {
        for t in generate(&d, dist, 20, 3).unwrap() {
            let names = &t.init.objects.names;
            let stairs = names.iter().filter(|n| n.starts_with("stair")).count();
            assert!((lo..=hi).contains(&stairs), "{stairs} stairs");
            assert!(holds(&d, &t.init, "SurroundingClear", &[R]));
            assert!(holds(&d, &t.init, "ViewClear", &[R]));
            for i in 0..2 {
                let tn = format!("target{i}");
                let z = get_floats(&d, &t.init, &tn, "pose", 7)[2];
                if i < stairs {
                    assert!((GROUND_Z + 1.5..=GROUND_Z + 1.75).contains(&z), "high: {z}");
                    assert!(holds(
                        &d,
                        &t.init,
                        "AppliedTo",
                        &[&format!("stair{i}"), &tn]
                    ));
                    assert!(!holds(&d, &t.init, "DirectViewable", &[&tn]));
                } else {
                    assert!((GROUND_Z + 1.0..=GROUND_Z + 1.2).contains(&z), "low: {z}");
                    assert!(holds(&d, &t.init, "DirectViewable", &[&tn]));
                }
            }
        }
    }
}

// ---- every controller's success and failure conditions

const STOW: [f64; 6] = [0.0, -3.0, 3.0, 0.0, 0.0, 0.0];
const HOLD: [f64; 6] = [0.0, -1.8, 1.8, 0.0, 0.0, 0.0];
const TRANS_NOISE: f64 = 0.02;
const ANGLE_NOISE: f64 = 0.03;
const SEEDS: std::ops::Range<u64> = 0..20;

fn pose_of(d: &Domain, s: &State, o: &str, f: &str) -> nalgebra::Isometry3<f64> {
    iso(&get_floats(d, s, o, f, 7))
}

/// Asserts the body stands at `xy` facing `yaw`, both within the move noise, at height `z`.
fn assert_body_at(d: &Domain, s: &State, xy: [f64; 2], yaw: f64, z: f64) {
    let b = get_floats(d, s, R, "body", 7);
    let off = (b[0] - xy[0]).hypot(b[1] - xy[1]);
    assert!(off <= TRANS_NOISE + 1e-9, "body {off} m from {xy:?}");
    let turn = ivntr_compiler::builtins::wrap_angle(yaw_of(&b) - yaw);
    assert!(turn.abs() <= ANGLE_NOISE + 1e-9, "body yaw off by {turn}");
    assert!((b[2] - z).abs() < 1e-12, "body at height {}, not {z}", b[2]);
}

/// Asserts the hand is at the arm's forward kinematics for joint angles `q` from the body.
fn assert_hand_at_joints(d: &Domain, s: &State, q: &[f64; 6]) {
    let want = ivntr_domains::spot_arm::hand_in_world(&body(d, s), q);
    assert!(same_pose(&pose_of(d, s, R, "hand"), &want, 1e-9), "hand");
}

/// The hand relative to the body (what a move that "carries the hand" keeps).
fn hand_in_body(d: &Domain, s: &State) -> nalgebra::Isometry3<f64> {
    body(d, s).inverse() * pose_of(d, s, R, "hand")
}

/// The robot 0.9 m in front of target0, facing it, its hand viewing it from 0.25 m.
fn seeing_target0(d: &Domain, s: &State) -> State {
    let m = run(
        d,
        s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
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

/// stair0 on the ground 0.6 m in front of target1, its x-axis along +x (where carrying it 1.4 m
/// in front of the target and putting it down puts it), so Near(stair0, target1) holds.
fn stair_before_target1(d: &Domain, s: &State) -> State {
    let mut s = s.clone();
    set_floats(
        d,
        &mut s,
        "stair0",
        "pose",
        &pose3(1.6, 3.0, GROUND_Z + 0.25, 0.0, 0.0),
    );
    assert!(holds(d, &s, "Near", &["stair0", "target1"]));
    s
}

/// Calibrate: with the hand seeing the calibration target it sets `calibrated` and nothing else;
/// not seen, or seen but not the calibration target, it is a no-op.
#[test]
fn calibrate_needs_the_hand_on_the_calibration_target() {
    let (d, s) = scene();
    assert_noop(
        &d,
        &s,
        "Calibrate",
        &[R, "target0"],
        &[],
        "the hand does not see target0",
    );
    let seen = seeing_target0(&d, &s);
    let c = run(&d, &seen, "Calibrate", &[R, "target0"], &[]);
    assert!(c.applied);
    assert_eq!(get(&d, &c.state, R, "calibrated"), 1.0);
    assert_changes_only(&d, &seen, &c.state, &[(R, "calibrated", 1)]);
    // The robot's id names target1 now: seeing target0 is not enough.
    let mut other = seen.clone();
    set(&d, &mut other, R, &[("calibration_obj_id", 1.0)]);
    assert_noop(
        &d,
        &other,
        "Calibrate",
        &[R, "target0"],
        &[],
        "target0 is not the calibration target",
    );
}

/// Measure: seen and calibrated, it sets the target's `measured` and nothing else; uncalibrated,
/// or calibrated without the hand seeing the target, it is a no-op.
#[test]
fn measure_needs_sight_and_calibration() {
    let (d, s) = scene();
    let seen = seeing_target0(&d, &s);
    assert_noop(
        &d,
        &seen,
        "Measure",
        &[R, "target0"],
        &[],
        "the robot is not calibrated",
    );
    let mut calibrated = s.clone();
    set(&d, &mut calibrated, R, &[("calibrated", 1.0)]);
    assert_noop(
        &d,
        &calibrated,
        "Measure",
        &[R, "target0"],
        &[],
        "the hand does not see target0",
    );
    let mut ready = seen.clone();
    set(&d, &mut ready, R, &[("calibrated", 1.0)]);
    let m = run(&d, &ready, "Measure", &[R, "target0"], &[]);
    assert!(m.applied);
    assert_eq!(get(&d, &m.state, "target0", "measured"), 1.0);
    assert_changes_only(&d, &ready, &m.state, &[("target0", "measured", 1)]);
    assert!(!holds(&d, &m.state, "Measured", &["target1"]));
}

/// HandViewObject: the hand goes to `hand_view(t, d, theta, phi)` (d from the target at
/// elevation theta and azimuth phi, looking at it) exactly when the arm's IK reaches that pose
/// from the body; nothing else changes. A closed gripper makes it a no-op even in reach.
#[test]
fn hand_view_goes_wherever_the_arm_reaches() {
    let (d, s) = scene();
    let m = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    let t = pose_of(&d, &m.state, "target0", "pose");
    let (mut reached, mut refused) = (0, 0);
    for dist in [0.15f64, 0.25, 0.35] {
        for theta in [-1.2f64, -0.6, 0.0, 0.6, 1.2] {
            for k in -4..4 {
                let phi = k as f64 * PI / 4.0;
                let dir = nalgebra::Vector3::new(
                    theta.cos() * phi.cos(),
                    theta.cos() * phi.sin(),
                    theta.sin(),
                );
                let c = t.translation.vector;
                let want = look_at(c + dist * dir, c, t.rotation * nalgebra::Vector3::z());
                let r = run(
                    &d,
                    &m.state,
                    "HandViewObject",
                    &[R, "target0"],
                    &[dist, theta, phi],
                );
                let ik = ivntr_domains::spot_arm::reachable(&body(&d, &m.state), &want);
                assert_eq!(r.applied, ik, "d {dist} theta {theta} phi {phi}");
                if r.applied {
                    reached += 1;
                    assert!(same_pose(&pose_of(&d, &r.state, R, "hand"), &want, 1e-9));
                    assert_changes_only(&d, &m.state, &r.state, &[(R, "hand", 7)]);
                } else {
                    refused += 1;
                    assert_eq!(r.state.data, m.state.data);
                }
            }
        }
    }
    // Some of these views are out of the arm's reach and some in it, so the guard is exercised
    // both ways.
    assert!(
        reached > 0 && refused > 0,
        "{reached} reached, {refused} refused"
    );
    let mut closed = m.state.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "HandViewObject",
        &[R, "target0"],
        &[0.25, 0.0, 0.0],
        "the hand is not empty",
    );
}

/// MoveToHandViewObject and MoveToReachObject: the body walks to its object's position plus
/// (dx, dy), facing the object turned by dyaw, on the ground, within the noise; the hand keeps
/// its pose relative to the body; only the body and hand change. A closed gripper (carrying a
/// stair) makes both no-ops.
#[test]
fn walks_to_view_and_reach_go_relative_to_their_object() {
    let (d, s) = scene();
    let (dx, dy, dyaw): (f64, f64, f64) = (0.5, -0.7, 0.2);
    let face = (-dy).atan2(-dx) + dyaw;
    for (ctrl, obj, c) in [
        ("MoveToHandViewObject", "target0", [1.0, 1.0]),
        ("MoveToReachObject", "stair0", [3.0, 0.0]),
    ] {
        for seed in SEEDS {
            let r = run_seeded(&d, &s, ctrl, &[R, obj], &[dx, dy, dyaw], seed);
            assert!(r.applied, "{ctrl}");
            assert_body_at(&d, &r.state, [c[0] + dx, c[1] + dy], face, BODY_Z);
            assert!(same_pose(
                &hand_in_body(&d, &r.state),
                &hand_in_body(&d, &s),
                1e-9
            ));
            assert_changes_only(&d, &s, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        }
        let mut closed = s.clone();
        set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
        assert_noop(
            &d,
            &closed,
            ctrl,
            &[R, obj],
            &[dx, dy, dyaw],
            "the hand is not empty",
        );
    }
}

/// MoveAwayFromObject (from the ground) and MoveAwayFromObjectStair (down from the stair): the
/// body goes `d` from the target in direction `angle`, facing it, on the ground, within the
/// noise, and the hand is stowed; only the body and hand change. A closed gripper makes both
/// no-ops.
#[test]
fn away_moves_stow_the_hand_far_from_the_target() {
    let (d, s) = scene();
    let seen = seeing_target0(&d, &s);
    let (dist, angle) = (2.0, -PI / 2.0);
    for seed in SEEDS {
        let r = run_seeded(
            &d,
            &seen,
            "MoveAwayFromObject",
            &[R, "target0"],
            &[dist, angle],
            seed,
        );
        assert!(r.applied);
        assert_body_at(&d, &r.state, [1.0, 1.0 - dist], angle + PI, BODY_Z);
        assert_hand_at_joints(&d, &r.state, &STOW);
        assert_changes_only(&d, &seen, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert!(holds(&d, &r.state, "ViewClear", &[R]));
        assert!(!holds(&d, &r.state, "Close", &[R, "target0"]));
        assert!(!holds(&d, &r.state, "HandSees", &[R, "target0"]));
    }
    // Down from the stair in front of target1: on the ground again, 2.5 m off along +x, which
    // clears the stair (0.6 m in front of the target) by more than 1.5 m.
    let placed = stair_before_target1(&d, &s);
    let up = run(
        &d,
        &placed,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
    );
    assert!(up.applied && holds(&d, &up.state, "OnStair", &[R, "stair0"]));
    for seed in SEEDS {
        let r = run_seeded(
            &d,
            &up.state,
            "MoveAwayFromObjectStair",
            &[R, "stair0", "target1"],
            &[2.5, 0.0],
            seed,
        );
        assert!(r.applied);
        assert_body_at(&d, &r.state, [3.5, 3.0], PI, BODY_Z);
        assert_hand_at_joints(&d, &r.state, &STOW);
        assert_changes_only(&d, &up.state, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        for (pred, args) in [
            ("OnGround", vec![R]),
            ("SurroundingClear", vec![R]),
            ("ViewClear", vec![R]),
        ] {
            assert!(holds(&d, &r.state, pred, &args), "{pred}");
        }
        assert!(!holds(&d, &r.state, "OnStair", &[R, "stair0"]));
    }
    let mut closed = seen.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "MoveAwayFromObject",
        &[R, "target0"],
        &[dist, angle],
        "the hand is not empty",
    );
    let mut closed = up.state.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "MoveAwayFromObjectStair",
        &[R, "stair0", "target1"],
        &[2.5, 0.0],
        "the hand is not empty",
    );
}

/// PickObjectFromTop: from a reachable stair with an empty hand, the arm goes to the holding
/// joints, the gripper closes, the stair is held 0.2 m below the hand facing away from the
/// body; the body does not move and no noise is drawn. A no-op with a closed gripper, or when
/// the stair is not reachable: too far, faced 30° off, or lifted off the ground.
#[test]
fn pick_from_top_needs_an_empty_hand_and_a_reachable_stair() {
    let (d, s) = scene();
    let at = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d, &at.state, "Reachable", &[R, "stair0"]));
    let p = run(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    assert!(p.applied);
    assert_eq!(
        p.state.data,
        run_seeded(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[], 7)
            .state
            .data,
        "a pick draws no noise"
    );
    assert_hand_at_joints(&d, &p.state, &HOLD);
    assert_eq!(get(&d, &p.state, R, "gripper_open"), 0.0);
    assert_eq!(get(&d, &p.state, "stair0", "held"), 1.0);
    let hand = get_floats(&d, &p.state, R, "hand", 7);
    let sp = get_floats(&d, &p.state, "stair0", "pose", 7);
    assert!((sp[0] - hand[0]).abs() < 1e-12 && (sp[1] - hand[1]).abs() < 1e-12);
    assert!(
        (sp[2] - (hand[2] - 0.2)).abs() < 1e-12,
        "0.2 m below the hand"
    );
    let turn = ivntr_compiler::builtins::wrap_angle(
        yaw_of(&sp) - yaw_of(&get_floats(&d, &p.state, R, "body", 7)) - PI,
    );
    assert!(turn.abs() < 1e-9, "the stair faces away from the body");
    assert_changes_only(
        &d,
        &at.state,
        &p.state,
        &[
            (R, "hand", 7),
            (R, "gripper_open", 1),
            ("stair0", "held", 1),
            ("stair0", "pose", 7),
        ],
    );
    assert!(holds(&d, &p.state, "Holding", &[R, "stair0"]));
    assert!(!holds(&d, &p.state, "Reachable", &[R, "stair0"]));

    let mut closed = at.state.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the hand is not empty",
    );
    assert_noop(
        &d,
        &s,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the stair is 3.6 m away",
    );
    let turned = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, PI / 6.0],
    );
    assert_noop(
        &d,
        &turned.state,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the body faces 30° off the stair",
    );
    // Lifted 0.1 m, its top is above Reachable's ground band (0.3 m above the ground).
    let mut lifted = at.state.clone();
    set_floats(
        &d,
        &mut lifted,
        "stair0",
        "pose",
        &pose3(3.0, 0.0, GROUND_Z + 0.35, 0.0, 0.0),
    );
    assert_noop(
        &d,
        &lifted,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the stair is off the ground",
    );
}

/// MoveToPlaceObject: a walk relative to the target; a held stair goes with the hand (0.2 m
/// below it, facing away from the body), an unheld one stays put. A no-op when the gripper is
/// closed on something other than this stair (neither disjunct of the guard holds).
#[test]
fn move_to_place_carries_only_a_held_stair() {
    let (d, s) = scene();
    let (dx, dy, dyaw) = (1.4, 0.0, 0.0);
    // Empty hand: the robot walks, the stair stays.
    let w = run(
        &d,
        &s,
        "MoveToPlaceObject",
        &[R, "stair0", "target1"],
        &[dx, dy, dyaw],
    );
    assert!(w.applied);
    assert_body_at(&d, &w.state, [2.4, 3.0], PI, BODY_Z);
    assert!(same_pose(
        &hand_in_body(&d, &w.state),
        &hand_in_body(&d, &s),
        1e-9
    ));
    assert_changes_only(&d, &s, &w.state, &[(R, "body", 7), (R, "hand", 7)]);
    // Holding the stair: it follows the hand.
    let at = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    let p = run(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    for seed in SEEDS {
        let c = run_seeded(
            &d,
            &p.state,
            "MoveToPlaceObject",
            &[R, "stair0", "target1"],
            &[dx, dy, dyaw],
            seed,
        );
        assert!(c.applied);
        assert_body_at(&d, &c.state, [2.4, 3.0], PI, BODY_Z);
        assert!(same_pose(
            &hand_in_body(&d, &c.state),
            &hand_in_body(&d, &p.state),
            1e-9
        ));
        let hand = get_floats(&d, &c.state, R, "hand", 7);
        let sp = get_floats(&d, &c.state, "stair0", "pose", 7);
        assert!((sp[0] - hand[0]).abs() < 1e-12 && (sp[1] - hand[1]).abs() < 1e-12);
        assert!((sp[2] - (hand[2] - 0.2)).abs() < 1e-12);
        let body_yaw = yaw_of(&get_floats(&d, &c.state, R, "body", 7));
        assert!(ivntr_compiler::builtins::wrap_angle(yaw_of(&sp) - body_yaw - PI).abs() < 1e-9);
        assert_changes_only(
            &d,
            &p.state,
            &c.state,
            &[(R, "body", 7), (R, "hand", 7), ("stair0", "pose", 7)],
        );
        assert!(holds(&d, &c.state, "Holding", &[R, "stair0"]));
        assert!(holds(&d, &c.state, "Close", &[R, "target1"]));
    }
    let mut closed = s.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "MoveToPlaceObject",
        &[R, "stair0", "target1"],
        &[dx, dy, dyaw],
        "the hand is closed and stair0 is not held",
    );
}

/// PlaceObjectInFront: the held stair goes down 0.8 m ahead of the body, on the ground (its
/// height above it), facing the body, within the noise; the gripper opens and the hand stows;
/// the body does not move. A no-op with the gripper closed but the stair's flag clear, or the
/// flag set but the gripper open (Holding needs both).
#[test]
fn place_in_front_puts_the_held_stair_down_ahead() {
    let (d, s) = scene();
    let at = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    let p = run(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    let c = run(
        &d,
        &p.state,
        "MoveToPlaceObject",
        &[R, "stair0", "target1"],
        &[1.4, 0.0, 0.0],
    );
    for seed in SEEDS {
        let pl = run_seeded(
            &d,
            &c.state,
            "PlaceObjectInFront",
            &[R, "stair0", "target1"],
            &[],
            seed,
        );
        assert!(pl.applied);
        let b = get_floats(&d, &pl.state, R, "body", 7);
        let yaw = yaw_of(&b);
        let sp = get_floats(&d, &pl.state, "stair0", "pose", 7);
        let off = (sp[0] - (b[0] + 0.8 * yaw.cos())).hypot(sp[1] - (b[1] + 0.8 * yaw.sin()));
        assert!(off <= TRANS_NOISE + 1e-9, "{off} m from 0.8 m ahead");
        let turn = ivntr_compiler::builtins::wrap_angle(yaw_of(&sp) - yaw - PI);
        assert!(
            turn.abs() <= ANGLE_NOISE + 1e-9,
            "facing the body, off by {turn}"
        );
        assert!((sp[2] - (GROUND_Z + 0.25)).abs() < 1e-12, "on the ground");
        assert_eq!(get(&d, &pl.state, "stair0", "held"), 0.0);
        assert_eq!(get(&d, &pl.state, R, "gripper_open"), 1.0);
        assert_hand_at_joints(&d, &pl.state, &STOW);
        assert_changes_only(
            &d,
            &c.state,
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
    let mut unheld = c.state.clone();
    set(&d, &mut unheld, "stair0", &[("held", 0.0)]);
    assert_noop(
        &d,
        &unheld,
        "PlaceObjectInFront",
        &[R, "stair0", "target1"],
        &[],
        "stair0 is not held",
    );
    let mut open = c.state.clone();
    set(&d, &mut open, R, &[("gripper_open", 1.0)]);
    assert_noop(
        &d,
        &open,
        "PlaceObjectInFront",
        &[R, "stair0", "target1"],
        &[],
        "the gripper is open",
    );
}

/// MoveToOnStairsHandViewObject: the body goes onto the stair (0.5 m above its top centre,
/// facing back along its x-axis, within the noise) and the hand stows; only the body and hand
/// change, and the high target comes into the arm's reach. A no-op with a closed gripper, with a
/// stair not applied to the target, or with the stair not near the target.
#[test]
fn climb_onto_stair_needs_an_empty_hand_its_target_and_near() {
    let (d, s) = scene();
    // The robot stays at its start, 5 m from the stair: unlike Climb-Transport's, this guard
    // does not check that the stair is reachable (only the oracle's Reachable precondition does).
    let placed = stair_before_target1(&d, &s);
    let sp = get_floats(&d, &placed, "stair0", "pose", 7);
    for seed in SEEDS {
        let up = run_seeded(
            &d,
            &placed,
            "MoveToOnStairsHandViewObject",
            &[R, "stair0", "target1"],
            &[],
            seed,
        );
        assert!(up.applied);
        assert_body_at(&d, &up.state, [sp[0], sp[1]], yaw_of(&sp) + PI, sp[2] + 0.5);
        assert_hand_at_joints(&d, &up.state, &STOW);
        assert_changes_only(&d, &placed, &up.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert!(holds(&d, &up.state, "OnStair", &[R, "stair0"]));
        assert!(!holds(&d, &up.state, "OnGround", &[R]));
        assert!(holds(&d, &up.state, "ViewableArm", &[R, "target1"]));
    }
    let mut closed = placed.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert_noop(
        &d,
        &closed,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
        "the hand is not empty",
    );
    // Still near, but target1 now wants a stair with id 1.
    let mut other = placed.clone();
    set(&d, &mut other, "target1", &[("stair_id", 1.0)]);
    assert!(holds(&d, &other, "Near", &["stair0", "target1"]));
    assert_noop(
        &d,
        &other,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
        "stair0 is not applied to target1",
    );
    // stair0 where it starts, 3.6 m from target1.
    assert!(holds(&d, &s, "AppliedTo", &["stair0", "target1"]));
    assert_noop(
        &d,
        &s,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
        "stair0 is not near target1",
    );
}
