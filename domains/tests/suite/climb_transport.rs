//! Climb-Transport dynamics against the reference facts (ivntr-reference §3.5) and the
//! geometry the spec documents.

use crate::common::*;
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
    scene_with_stairs(1)
}

/// `scene()` with `stairs` stairs; stair1 (applied to no target) is on the ground at (-1.5, 4).
fn scene_with_stairs(stairs: usize) -> (Domain, State) {
    let d = domain("climb-transport");
    let placed = [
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
            poses: &[("pose", pose3(1.0, 1.0, 0.1, 0.0, 0.0))],
            features: &[("object_id", 0.0), ("stair_id", -1.0)],
        },
        Placed {
            name: "target1",
            poses: &[("pose", pose3(1.0, 3.5, 1.0, 0.0, 0.0))],
            features: &[("object_id", 1.0), ("stair_id", 0.0)],
        },
        Placed {
            name: "stair0",
            poses: &[("pose", pose3(3.0, 0.0, GROUND_Z + 0.25, 0.0, 0.0))],
            features: &[("object_id", 0.0), ("height", 0.25)],
        },
        Placed {
            name: "stair1",
            poses: &[("pose", pose3(-1.5, 4.0, GROUND_Z + 0.25, 0.0, 0.0))],
            features: &[("object_id", 1.0), ("height", 0.25)],
        },
    ];
    // stair1 exists only with two stairs.
    let n = if stairs > 1 { 5 } else { 4 };
    let s = scene_of(
        &d,
        &[("robot", 1), ("target", 2), ("stair", stairs)],
        &placed[..n],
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

// ---- every controller's success and failure conditions

const PI: f64 = std::f64::consts::PI;
const STOW: [f64; 6] = [0.0, -3.0, 3.0, 0.0, 0.0, 0.0];
const HOLD: [f64; 6] = [0.0, -1.8, 1.8, 0.0, 0.0, 0.0];
const TRANS_NOISE: f64 = 0.02;
const ANGLE_NOISE: f64 = 0.03;
const SEEDS: std::ops::Range<u64> = 0..20;

fn pose_of(d: &Domain, s: &State, o: &str, f: &str) -> nalgebra::Isometry3<f64> {
    iso(&get_floats(d, s, o, f, 7))
}

fn wrap(a: f64) -> f64 {
    ivntr_compiler::builtins::wrap_angle(a)
}

/// Asserts the body stands at `xy` facing `yaw`, both within the move noise, at height `z`.
fn assert_body_at(d: &Domain, s: &State, xy: [f64; 2], yaw: f64, z: f64) {
    let b = get_floats(d, s, R, "body", 7);
    let off = (b[0] - xy[0]).hypot(b[1] - xy[1]);
    assert!(off <= TRANS_NOISE + 1e-9, "body {off} m from {xy:?}");
    let turn = wrap(yaw_of(&b) - yaw);
    assert!(turn.abs() <= ANGLE_NOISE + 1e-9, "body yaw off by {turn}");
    assert!((b[2] - z).abs() < 1e-12, "body at height {}, not {z}", b[2]);
}

/// Asserts the hand is at the arm's forward kinematics for joint angles `q` from the body.
fn assert_hand_at_joints(d: &Domain, s: &State, q: &[f64; 6]) {
    let want = ivntr_domains::spot_arm::hand_in_world(&pose_of(d, s, R, "body"), q);
    assert!(same_pose(&pose_of(d, s, R, "hand"), &want, 1e-9), "hand");
}

/// The hand relative to the body (what a move that "carries the hand" keeps).
fn hand_in_body(d: &Domain, s: &State) -> nalgebra::Isometry3<f64> {
    pose_of(d, s, R, "body").inverse() * pose_of(d, s, R, "hand")
}

/// `s` with target0 in the hand (held, gripper closed), as after a Grasp.
fn holding_target0(d: &Domain, s: &State) -> State {
    let mut s = s.clone();
    set(d, &mut s, "target0", &[("held", 1.0)]);
    set(d, &mut s, R, &[("gripper_open", 0.0)]);
    assert!(holds(d, &s, "HoldingTgt", &[R, "target0"]));
    s
}

/// `s` with `stair` in the hand (held, gripper closed), wherever it stands.
fn holding_stair(d: &Domain, s: &State, stair: &str) -> State {
    let mut s = s.clone();
    set(d, &mut s, stair, &[("held", 1.0)]);
    set(d, &mut s, R, &[("gripper_open", 0.0)]);
    assert!(holds(d, &s, "HoldingStair", &[R, stair]));
    s
}

/// stair0 on the ground 0.6 m in front of target1, x-axis along +x (where MoveToPlaceStair
/// 1.4 m in front puts it), and the robot 0.75 m beyond it, facing it: Near and Reachable hold.
fn at_stair_before_target1(d: &Domain, s: &State) -> State {
    let mut s = s.clone();
    set_floats(
        d,
        &mut s,
        "stair0",
        "pose",
        &pose3(1.6, 3.5, GROUND_Z + 0.25, 0.0, 0.0),
    );
    let m = run(
        d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(d, &m.state, "Near", &["stair0", "target1"]));
    assert!(holds(d, &m.state, "Reachable", &[R, "stair0"]));
    m.state
}

/// Grasp: with the hand seeing the assigned target and empty, the target becomes held, the
/// gripper closes and the arm stows; nothing else changes (the target's pose goes stale). A
/// no-op with the gripper already closed.
#[test]
fn grasp_takes_the_target_into_a_stowed_hand() {
    let (d, s) = scene();
    let seen = seeing_target0(&d, &s);
    let g = run(&d, &seen, "Grasp", &[R, "target0"], &[]);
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
    let mut closed = seen.clone();
    set(&d, &mut closed, R, &[("gripper_open", 0.0)]);
    assert!(holds(&d, &closed, "HandSees", &[R, "target0"]));
    assert_noop(
        &d,
        &closed,
        "Grasp",
        &[R, "target0"],
        &[],
        "the hand is not empty",
    );
}

/// HandViewObject: the hand goes to `hand_view(t, d, theta, phi)` exactly when the arm's IK
/// reaches it from the body, holding a target or not; only the hand changes. Any stair in the
/// hand makes it a no-op even in reach.
#[test]
fn hand_view_needs_reach_and_no_stair_in_hand() {
    let (d, s) = scene();
    let m = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target0"],
        &[0.9, 0.0, 0.0],
    );
    // Holding target0 does not block viewing (here target0 itself, whose stale pose is used).
    let full = holding_target0(&d, &m.state);
    let t = pose_of(&d, &m.state, "target0", "pose");
    let c = t.translation.vector;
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
                let want = look_at(c + dist * dir, c, t.rotation * nalgebra::Vector3::z());
                let ik =
                    ivntr_domains::spot_arm::reachable(&pose_of(&d, &m.state, R, "body"), &want);
                for from in [&m.state, &full] {
                    let r = run(
                        &d,
                        from,
                        "HandViewObject",
                        &[R, "target0"],
                        &[dist, theta, phi],
                    );
                    assert_eq!(r.applied, ik, "d {dist} theta {theta} phi {phi}");
                    if r.applied {
                        assert!(same_pose(&pose_of(&d, &r.state, R, "hand"), &want, 1e-9));
                        assert_changes_only(&d, from, &r.state, &[(R, "hand", 7)]);
                    } else {
                        assert_eq!(r.state.data, from.data);
                    }
                }
                if ik {
                    reached += 1;
                } else {
                    refused += 1;
                }
            }
        }
    }
    assert!(
        reached > 0 && refused > 0,
        "{reached} reached, {refused} refused"
    );
    let carrying = holding_stair(&d, &m.state, "stair0");
    assert_noop(
        &d,
        &carrying,
        "HandViewObject",
        &[R, "target0"],
        &[0.25, 0.0, 0.0],
        "a stair is held",
    );
}

/// MoveToHandViewObject and MoveToReachObject: the body walks to its object's position plus
/// (dx, dy), facing the object turned by dyaw, on the ground, within the noise; the hand keeps
/// its pose relative to the body; only the body and hand change, so a held target stays held.
/// Any stair in the hand makes both no-ops.
#[test]
fn walks_to_view_and_reach_need_no_stair_in_hand() {
    let (d, s) = scene();
    let (dx, dy, dyaw): (f64, f64, f64) = (0.5, -0.7, 0.2);
    let face = (-dy).atan2(-dx) + dyaw;
    for (ctrl, obj, c) in [
        ("MoveToHandViewObject", "target1", [1.0, 3.5]),
        ("MoveToReachObject", "stair0", [3.0, 0.0]),
    ] {
        for from in [s.clone(), holding_target0(&d, &s)] {
            for seed in SEEDS {
                let r = run_seeded(&d, &from, ctrl, &[R, obj], &[dx, dy, dyaw], seed);
                assert!(r.applied, "{ctrl}");
                assert_body_at(&d, &r.state, [c[0] + dx, c[1] + dy], face, BODY_Z);
                assert!(same_pose(
                    &hand_in_body(&d, &r.state),
                    &hand_in_body(&d, &from),
                    1e-9
                ));
                assert_changes_only(&d, &from, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
            }
        }
        let carrying = holding_stair(&d, &s, "stair0");
        assert_noop(
            &d,
            &carrying,
            ctrl,
            &[R, obj],
            &[dx, dy, dyaw],
            "a stair is held",
        );
    }
}

/// MoveAwayFromOffStair (from beside the stair) and MoveAwayFromOnStair (down from it, holding
/// the target): the body goes `d` from the stair in direction `angle`, facing it, on the
/// ground, within the noise, and the hand stows; only the body and hand change. Any stair in the
/// hand makes both no-ops.
#[test]
fn away_moves_leave_the_stair_with_a_stowed_hand() {
    let (d, s) = scene();
    let at = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d, &at.state, "Reachable", &[R, "stair0"]));
    let (dist, angle) = (2.5f64, -1.2f64);
    for seed in SEEDS {
        let r = run_seeded(
            &d,
            &at.state,
            "MoveAwayFromOffStair",
            &[R, "stair0"],
            &[dist, angle],
            seed,
        );
        assert!(r.applied);
        let want = [3.0 + dist * angle.cos(), dist * angle.sin()];
        assert_body_at(&d, &r.state, want, angle + PI, BODY_Z);
        assert_hand_at_joints(&d, &r.state, &STOW);
        assert_changes_only(&d, &at.state, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert!(holds(&d, &r.state, "SurroundingClear", &[R]));
        assert!(!holds(&d, &r.state, "Reachable", &[R, "stair0"]));
    }
    assert_noop(
        &d,
        &holding_stair(&d, &at.state, "stair0"),
        "MoveAwayFromOffStair",
        &[R, "stair0"],
        &[dist, angle],
        "a stair is held",
    );
    // On the stair before target1 with target0 in the hand; down 2.5 m along +x.
    let ready = holding_target0(&d, &at_stair_before_target1(&d, &s));
    let up = run(
        &d,
        &ready,
        "MoveToOnStairsHandViewObject",
        &[R, "stair0", "target1"],
        &[],
    );
    assert!(up.applied && holds(&d, &up.state, "OnStair", &[R, "stair0"]));
    let args = [R, "stair0", "target0"];
    for seed in SEEDS {
        let r = run_seeded(
            &d,
            &up.state,
            "MoveAwayFromOnStair",
            &args,
            &[2.5, 0.0],
            seed,
        );
        assert!(r.applied);
        assert_body_at(&d, &r.state, [1.6 + 2.5, 3.5], PI, BODY_Z);
        assert_hand_at_joints(&d, &r.state, &STOW);
        assert_changes_only(&d, &up.state, &r.state, &[(R, "body", 7), (R, "hand", 7)]);
        for (pred, a) in [
            ("OnGround", vec![R]),
            ("SurroundingClear", vec![R]),
            ("HoldingTgt", vec![R, "target0"]),
        ] {
            assert!(holds(&d, &r.state, pred, &a), "{pred}");
        }
        assert!(!holds(&d, &r.state, "OnStair", &[R, "stair0"]));
    }
    assert_noop(
        &d,
        &holding_stair(&d, &up.state, "stair0"),
        "MoveAwayFromOnStair",
        &args,
        &[2.5, 0.0],
        "a stair is held",
    );
}

/// MoveToOnStairsHandViewObject: the body goes onto the stair (0.5 m above its top centre,
/// facing back along its x-axis, within the noise) and the hand stows; only the body and hand
/// change, and the high target comes into the arm's reach. A no-op with any stair in the hand,
/// with a stair not applied to the target, not near it, or not reachable from the body.
#[test]
fn climb_onto_stair_needs_its_target_near_and_reachable() {
    let (d, s) = scene_with_stairs(2);
    let ready = at_stair_before_target1(&d, &s);
    let sp = get_floats(&d, &ready, "stair0", "pose", 7);
    let args = [R, "stair0", "target1"];
    for seed in SEEDS {
        let up = run_seeded(&d, &ready, "MoveToOnStairsHandViewObject", &args, &[], seed);
        assert!(up.applied);
        assert_body_at(&d, &up.state, [sp[0], sp[1]], yaw_of(&sp) + PI, sp[2] + 0.5);
        assert_hand_at_joints(&d, &up.state, &STOW);
        assert_changes_only(&d, &ready, &up.state, &[(R, "body", 7), (R, "hand", 7)]);
        assert!(holds(&d, &up.state, "OnStair", &[R, "stair0"]));
        assert!(!holds(&d, &up.state, "OnGround", &[R]));
        assert!(holds(&d, &up.state, "ViewableArm", &[R, "target1"]));
    }
    // stair1 in the hand: stair0 is still reachable and near, but no stair may be held.
    let carrying = holding_stair(&d, &ready, "stair1");
    assert!(holds(&d, &carrying, "Reachable", &[R, "stair0"]));
    let ctrl = "MoveToOnStairsHandViewObject";
    assert_noop(&d, &carrying, ctrl, &args, &[], "stair1 is held");
    let mut other = ready.clone();
    set(&d, &mut other, "target1", &[("stair_id", 1.0)]);
    assert_noop(
        &d,
        &other,
        ctrl,
        &args,
        &[],
        "stair0 is not applied to target1",
    );
    // Beside stair0 where it starts, 3.6 m from target1: reachable, not near.
    let far = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    assert!(holds(&d, &far.state, "Reachable", &[R, "stair0"]));
    assert_noop(
        &d,
        &far.state,
        ctrl,
        &args,
        &[],
        "stair0 is not near target1",
    );
    // The stair near target1 but the robot back at its start: near, not reachable.
    let mut away = ready.clone();
    set_floats(&d, &mut away, R, "body", &get_floats(&d, &s, R, "body", 7));
    set_floats(&d, &mut away, R, "hand", &get_floats(&d, &s, R, "hand", 7));
    assert!(holds(&d, &away, "Near", &["stair0", "target1"]));
    assert_noop(&d, &away, ctrl, &args, &[], "stair0 is out of reach");
}

/// MoveToPlaceStair: a walk relative to the target. Carrying this stair, it is put down 0.8 m
/// ahead of the body, on the ground, facing the body (within the noise), unheld, the gripper
/// opens and the arm stows. With no stair in the hand, only the body and hand move (a held
/// target stays held). A no-op while another stair is held.
#[test]
fn move_to_place_stair_puts_a_held_stair_down_ahead() {
    let (d, s) = scene_with_stairs(2);
    let at = run(
        &d,
        &s,
        "MoveToReachObject",
        &[R, "stair0"],
        &[0.75, 0.0, 0.0],
    );
    let p = run(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    assert!(p.applied);
    let args = [R, "stair0", "target1"];
    let params = [1.4, 0.0, 0.0];
    for seed in SEEDS {
        let pl = run_seeded(&d, &p.state, "MoveToPlaceStair", &args, &params, seed);
        assert!(pl.applied);
        assert_body_at(&d, &pl.state, [2.4, 3.5], PI, BODY_Z);
        let b = get_floats(&d, &pl.state, R, "body", 7);
        let yaw = yaw_of(&b);
        let sp = get_floats(&d, &pl.state, "stair0", "pose", 7);
        let off = (sp[0] - (b[0] + 0.8 * yaw.cos())).hypot(sp[1] - (b[1] + 0.8 * yaw.sin()));
        assert!(off <= TRANS_NOISE + 1e-9, "{off} m from 0.8 m ahead");
        let turn = wrap(yaw_of(&sp) - yaw - PI);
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
            &p.state,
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
        let w = run(&d, &from, "MoveToPlaceStair", &args, &params);
        assert!(w.applied);
        assert_body_at(&d, &w.state, [2.4, 3.5], PI, BODY_Z);
        assert!(same_pose(
            &hand_in_body(&d, &w.state),
            &hand_in_body(&d, &from),
            1e-9
        ));
        assert_changes_only(&d, &from, &w.state, &[(R, "body", 7), (R, "hand", 7)]);
    }
    assert_noop(
        &d,
        &holding_stair(&d, &s, "stair1"),
        "MoveToPlaceStair",
        &args,
        &params,
        "stair1 is held",
    );
}

/// PickObjectFromTop: from a reachable stair with an empty hand, the arm goes to the holding
/// joints, the gripper closes, the stair is held 0.2 m below the hand facing away from the
/// body; the body does not move. A no-op with a closed gripper (holding target0) or a stair out
/// of reach.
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
    let p = run(&d, &at.state, "PickObjectFromTop", &[R, "stair0"], &[]);
    assert!(p.applied);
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
    let body_yaw = yaw_of(&get_floats(&d, &p.state, R, "body", 7));
    assert!(wrap(yaw_of(&sp) - body_yaw - PI).abs() < 1e-9);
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
    assert!(holds(&d, &p.state, "HoldingStair", &[R, "stair0"]));
    let full = holding_target0(&d, &at.state);
    assert_noop(
        &d,
        &full,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the hand holds target0",
    );
    assert_noop(
        &d,
        &s,
        "PickObjectFromTop",
        &[R, "stair0"],
        &[],
        "the stair is 3.6 m away",
    );
}

/// Put: holding `a` with the hand seeing `b`, `a` is set 0.1 m above `b` (in `b`'s frame, with
/// its orientation), unheld, both achieved, the gripper opens; nothing else changes. A no-op
/// when `a` is not held (flag or gripper) or `b` is not seen. `a != b` cannot fail alone: a held
/// target is never seen.
#[test]
fn put_sets_the_held_target_on_the_seen_one() {
    let (d, s) = scene();
    let seen = seeing_target0(&d, &s);
    let mut full = seen.clone();
    set(&d, &mut full, "target1", &[("held", 1.0)]);
    set(&d, &mut full, R, &[("gripper_open", 0.0)]);
    assert!(holds(&d, &full, "HoldingTgt", &[R, "target1"]));
    assert!(holds(&d, &full, "HandSees", &[R, "target0"]));
    let args = [R, "target1", "target0"];
    let put = run(&d, &full, "Put", &args, &[]);
    assert!(put.applied);
    let want = pose_of(&d, &full, "target0", "pose") * nalgebra::Translation3::new(0.0, 0.0, 0.1);
    assert!(same_pose(
        &pose_of(&d, &put.state, "target1", "pose"),
        &want,
        1e-12
    ));
    assert_eq!(get(&d, &put.state, "target1", "held"), 0.0);
    assert_eq!(get(&d, &put.state, "target1", "achieved"), 1.0);
    assert_eq!(get(&d, &put.state, "target0", "achieved"), 1.0);
    assert_eq!(get(&d, &put.state, R, "gripper_open"), 1.0);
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
    assert!(holds(
        &d,
        &put.state,
        "GoalAchieved",
        &["target1", "target0"]
    ));
    assert!(!holds(
        &d,
        &put.state,
        "GoalAchieved",
        &["target0", "target1"]
    ));

    let mut open = full.clone();
    set(&d, &mut open, R, &[("gripper_open", 1.0)]);
    assert_noop(&d, &open, "Put", &args, &[], "the gripper is open");
    let mut unheld = full.clone();
    set(&d, &mut unheld, "target1", &[("held", 0.0)]);
    assert_noop(&d, &unheld, "Put", &args, &[], "target1 is not held");
    let mut blind = full.clone();
    set_floats(&d, &mut blind, R, "hand", &get_floats(&d, &s, R, "hand", 7));
    assert_noop(
        &d,
        &blind,
        "Put",
        &args,
        &[],
        "the hand does not see target0",
    );
    assert_noop(
        &d,
        &full,
        "Put",
        &[R, "target1", "target1"],
        &[],
        "a target onto itself",
    );
}
