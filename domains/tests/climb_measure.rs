//! Climb-Measure dynamics against the reference facts (ivntr-reference §3.4) and the geometry
//! the spec documents.

mod common;
use common::*;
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
        &pose3(1.0, 1.0, 0.55, 0.0, 0.0),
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
        &pose3(1.0, 3.0, 1.0, 0.0, 0.0),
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
