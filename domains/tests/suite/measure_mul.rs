//! Measure-Mul dynamics against the reference facts (ivntr-reference §3.3).

use crate::common::*;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::sampler::sample;
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::State;
use ivntr_compiler::taskgen::generate;
use rand::SeedableRng;
use std::f64::consts::PI;

/// The robot standing 1.2 m in front of target0 (target at (4, 4), facing +x), facing it; the
/// hand 0.4 m along the target's x-axis, looking back at it. target1 is far away.
fn scene() -> (Domain, State) {
    let d = domain("measure-mul");
    let s = scene_of(
        &d,
        &[("robot", 1), ("target", 2)],
        &[
            Placed {
                name: "robot0",
                poses: &[
                    ("body", pose3(5.2, 4.0, 0.94, 0.0, PI)),
                    ("hand", pose3(4.4, 4.0, 1.1, 0.0, PI)),
                ],
                features: &[("calibration_obj_id", 0.0)],
            },
            Placed {
                name: "target0",
                poses: &[("pose", pose3(4.0, 4.0, 1.1, 0.0, 0.0))],
                features: &[("object_id", 0.0)],
            },
            Placed {
                name: "target1",
                poses: &[("pose", pose3(1.0, 7.0, 1.1, 0.0, 0.5))],
                features: &[("object_id", 1.0)],
            },
        ],
    );
    (d, s)
}

const R: &str = "robot0";

#[test]
fn hand_sees_needs_distance_and_alignment() {
    let (d, mut s) = scene();
    assert!(holds(&d, &s, "HandSees", &[R, "target0"]));
    assert!(!holds(&d, &s, "HandSees", &[R, "target1"]));
    // 0.6 m is beyond the camera's [0.3, 0.5].
    set_floats(&d, &mut s, R, "hand", &pose3(4.6, 4.0, 1.1, 0.0, PI));
    assert!(!holds(&d, &s, "HandSees", &[R, "target0"]));
    // 0.25 m is too close.
    set_floats(&d, &mut s, R, "hand", &pose3(4.25, 4.0, 1.1, 0.0, PI));
    assert!(!holds(&d, &s, "HandSees", &[R, "target0"]));
    // In range, but turned 7° away from the target's reversed x-axis; 3° is within tolerance.
    set_floats(
        &d,
        &mut s,
        R,
        "hand",
        &pose3(4.4, 4.0, 1.1, 0.0, PI + 7f64.to_radians()),
    );
    assert!(!holds(&d, &s, "HandSees", &[R, "target0"]));
    set_floats(
        &d,
        &mut s,
        R,
        "hand",
        &pose3(4.4, 4.0, 1.1, 0.0, PI + 3f64.to_radians()),
    );
    assert!(holds(&d, &s, "HandSees", &[R, "target0"]));
}

#[test]
fn viewable_needs_reach_and_facing_the_front() {
    let (d, mut s) = scene();
    assert!(holds(&d, &s, "Viewable", &[R, "target0"]));
    assert!(!holds(&d, &s, "ViewClear", &[R]));
    // Beyond 0.5 + 0.83 m.
    set_floats(&d, &mut s, R, "body", &pose3(5.4, 4.0, 0.94, 0.0, PI));
    assert!(!holds(&d, &s, "Viewable", &[R, "target0"]));
    assert!(holds(&d, &s, "ViewClear", &[R]));
    // Close, but the body faces the same way as the target (its back).
    set_floats(&d, &mut s, R, "body", &pose3(5.2, 4.0, 0.94, 0.0, 0.1));
    assert!(!holds(&d, &s, "Viewable", &[R, "target0"]));
    // The yaw difference counts modulo 2π: −π + 0.1 is as much "facing" as π − 0.1.
    set_floats(
        &d,
        &mut s,
        R,
        "body",
        &pose3(5.2, 4.0, 0.94, 0.0, -PI + 0.1),
    );
    assert!(holds(&d, &s, "Viewable", &[R, "target0"]));
}

#[test]
fn body_moves_face_the_target_and_carry_the_hand() {
    let (d, s) = scene();
    let rel_before =
        iso(&get_floats(&d, &s, R, "body", 7)).inverse() * iso(&get_floats(&d, &s, R, "hand", 7));
    let r = run(
        &d,
        &s,
        "MoveToHandViewObject",
        &[R, "target1"],
        &[1.2, PI / 2.0],
    );
    assert!(r.applied);
    let body = get_floats(&d, &r.state, R, "body", 7);
    assert!(
        (body[0] - 1.0).abs() < 1e-9 && (body[1] - 8.2).abs() < 1e-9,
        "{body:?}"
    );
    assert_eq!(body[2], 0.94, "the body keeps its height");
    let b = iso(&body);
    assert!(
        (b.rotation.euler_angles().2 + PI / 2.0).abs() < 1e-9,
        "faces the target"
    );
    let rel_after = b.inverse() * iso(&get_floats(&d, &r.state, R, "hand", 7));
    assert!((rel_after.translation.vector - rel_before.translation.vector).norm() < 1e-9);
    assert!(rel_after.rotation.angle_to(&rel_before.rotation) < 1e-9);
    // The move is relative to target1, so target1 becomes viewable; MoveAway clears it.
    assert!(holds(&d, &r.state, "Viewable", &[R, "target1"]));
    let away = run(
        &d,
        &r.state,
        "MoveAwayFromObject",
        &[R, "target1"],
        &[2.5, 0.0],
    );
    assert!(away.applied);
    assert!(holds(&d, &away.state, "ViewClear", &[R]));
    // Parameters outside the box are rejected.
    let out = step(
        &mut Machine::new(&d),
        &s,
        d.controller_id("MoveToHandViewObject").unwrap(),
        &[0, 1],
        &[2.0, 0.0],
        &mut Rng::seed_from_u64(0),
    );
    assert!(out.map(|r| !r.applied).unwrap_or(true));
}

#[test]
fn hand_view_places_the_camera_on_the_target_axis() {
    let (d, mut s) = scene();
    set_floats(&d, &mut s, R, "hand", &pose3(5.6, 4.0, 1.2, PI / 6.0, PI));
    assert!(!holds(&d, &s, "HandSees", &[R, "target0"]));
    let r = run(&d, &s, "HandViewObject", &[R, "target0"], &[0.4, 0.0, 0.0]);
    assert!(holds(&d, &r.state, "HandSees", &[R, "target0"]));
    let hand = get_floats(&d, &r.state, R, "hand", 7);
    assert!(
        (hand[0] - 4.4).abs() < 1e-9 && (hand[2] - 1.1).abs() < 1e-9,
        "{hand:?}"
    );
    // Off the axis by 10° of azimuth the camera still looks at the target, but not along its
    // reversed x-axis.
    let r = run(
        &d,
        &s,
        "HandViewObject",
        &[R, "target0"],
        &[0.4, 0.0, 10f64.to_radians()],
    );
    assert!(!holds(&d, &r.state, "HandSees", &[R, "target0"]));
    // Looking straight down (elevation π/2) is a valid pose, not an error.
    let r = run(
        &d,
        &s,
        "HandViewObject",
        &[R, "target0"],
        &[0.4, PI / 2.0, 0.0],
    );
    assert!(r.applied);
}

#[test]
fn calibrate_and_measure_guards() {
    let (d, mut s) = scene();
    // Measure needs calibration first.
    let r = run(&d, &s, "Measure", &[R, "target0"], &[]);
    assert!(!r.applied);
    // Calibrate needs the calibration target: target1 is not it (and is not seen).
    assert!(!run(&d, &s, "Calibrate", &[R, "target1"], &[]).applied);
    let c = run(&d, &s, "Calibrate", &[R, "target0"], &[]);
    assert!(c.applied && holds(&d, &c.state, "Calibrated", &[R]));
    let m = run(&d, &c.state, "Measure", &[R, "target0"], &[]);
    assert!(m.applied && holds(&d, &m.state, "Measured", &["target0"]));
    // Without the hand seeing it, neither applies.
    set_floats(&d, &mut s, R, "hand", &pose3(5.6, 4.0, 1.2, 0.0, PI));
    assert!(!run(&d, &s, "Calibrate", &[R, "target0"], &[]).applied);
    // The calibration target is whichever target the robot's id names.
    set(&d, &mut s, R, &[("calibration_obj_id", 1.0)]);
    assert!(holds(&d, &s, "CalibrationTgt", &[R, "target1"]));
    assert!(!holds(&d, &s, "CalibrationTgt", &[R, "target0"]));
}

#[test]
fn oracle_samplers_reach_their_effects() {
    let d = domain("measure-mul");
    let mut m = Machine::new(&d);
    let mut rng = Rng::seed_from_u64(3);
    let op = |n: &str| d.operators.iter().find(|o| o.name == n).unwrap();
    let (mut tried, mut viewable, mut sees) = (0, 0, 0);
    for t in generate(&d, Dist::Test, 20, 2).unwrap() {
        let target = 1u32; // the first target
        let tname = t.init.objects.names[target as usize].clone();
        let mv = op("MoveToHandView");
        let p = sample(&mut m, mv, &[0, target], &t.init, &mut rng).unwrap();
        let p = clamp(&d, mv.controller, p);
        let r = step(&mut m, &t.init, mv.controller, &[0, target], &p, &mut rng).unwrap();
        tried += 1;
        if !holds(&d, &r.state, "Viewable", &[R, &tname]) {
            continue;
        }
        viewable += 1;
        let hv = op("HandViewObject");
        let p = sample(&mut m, hv, &[0, target], &r.state, &mut rng).unwrap();
        let p = clamp(&d, hv.controller, p);
        let h = step(&mut m, &r.state, hv.controller, &[0, target], &p, &mut rng).unwrap();
        sees += holds(&d, &h.state, "HandSees", &[R, &tname]) as usize;
    }
    // A target near a wall may leave no standing point that faces its front; the jittered hand
    // view misses the 5° cone in about a fifth of draws.
    assert!(viewable * 10 >= tried * 8, "{viewable}/{tried}");
    assert!(sees * 10 >= viewable * 6, "{sees}/{viewable}");
}

fn clamp(d: &Domain, c: usize, mut p: Vec<f64>) -> Vec<f64> {
    for (v, b) in p.iter_mut().zip(&d.controllers[c].params) {
        *v = v.clamp(b.lo, b.hi);
    }
    p
}

#[test]
fn tasks_follow_the_reference_distributions() {
    let d = domain("measure-mul");
    for (dist, lo, hi) in [(Dist::Train, 2, 3), (Dist::Test, 3, 4)] {
        for t in generate(&d, dist, 20, 0).unwrap() {
            let n = t.init.objects.names.len() - 1;
            assert!((lo..=hi).contains(&n), "{n} targets");
            assert_eq!(t.goal.len(), n, "every target is to be measured");
            let body = get_floats(&d, &t.init, R, "body", 7);
            assert!((0.0..=6.0).contains(&body[0]) && (0.0..=6.0).contains(&body[1]));
            for i in 0..n {
                let p = get_floats(&d, &t.init, &format!("target{i}"), "pose", 7);
                assert!((p[0] - body[0]).hypot(p[1] - body[1]) > 2.0);
                assert!((1.0..=1.2).contains(&p[2]));
            }
            let id = get(&d, &t.init, R, "calibration_obj_id");
            assert!(id >= 0.0 && id < n as f64 && id.fract() == 0.0);
        }
    }
}
