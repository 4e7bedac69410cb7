//! Satellites dynamics against the reference facts (ivntr-reference §3.1).

use crate::common::*;
use std::f64::consts::PI;

/// One satellite at (0.5, 0.5) facing +x, one object straight ahead at distance `d`.
fn scene(d: f64) -> (ivntr_compiler::ir::Domain, ivntr_compiler::state::State) {
    let dom = domain("satellites");
    let mut s = state(&dom, &[("satellite", 1), ("object", 1)]);
    set(
        &dom,
        &mut s,
        "satellite0",
        &[
            ("x", 0.5),
            ("y", 0.5),
            ("theta", 0.0),
            ("instrument", 0.1),
            ("read_obj_id", -1.0),
        ],
    );
    set(
        &dom,
        &mut s,
        "object0",
        &[("id", 0.0), ("x", 0.5 + d), ("y", 0.5)],
    );
    (dom, s)
}

#[test]
fn sees_is_the_view_triangle() {
    let (d, s) = scene(0.10);
    assert!(holds(&d, &s, "Sees", &["satellite0", "object0"]));
    assert!(!holds(&d, &s, "ViewClear", &["satellite0"]));
    // Beyond the triangle's far edge: the apex-to-edge distance is FOV_DIST·cos(π/8) ≈ 0.148.
    let (d, s) = scene(0.15);
    assert!(!holds(&d, &s, "Sees", &["satellite0", "object0"]));
    assert!(holds(&d, &s, "ViewClear", &["satellite0"]));
    // Off-axis by more than π/8.
    let (d, mut s) = scene(0.10);
    set(&d, &mut s, "satellite0", &[("theta", PI / 8.0 + 0.05)]);
    assert!(!holds(&d, &s, "Sees", &["satellite0", "object0"]));
    set(&d, &mut s, "satellite0", &[("theta", PI / 8.0 - 0.05)]);
    assert!(holds(&d, &s, "Sees", &["satellite0", "object0"]));
}

#[test]
fn move_sets_pose_and_faces_the_object() {
    let (d, s) = scene(0.3);
    let r = run(&d, &s, "MoveTo", &["satellite0", "object0"], &[0.8, 0.6]);
    assert!(r.applied);
    assert_eq!(get(&d, &r.state, "satellite0", "x"), 0.8);
    assert_eq!(get(&d, &r.state, "satellite0", "y"), 0.6);
    let theta = get(&d, &r.state, "satellite0", "theta");
    assert!(
        (theta - (-0.1f64).atan2(0.0)).abs() < 1e-12,
        "faces the object at (0.8, 0.5): {theta}"
    );
    assert!(holds(&d, &r.state, "Sees", &["satellite0", "object0"]));
    // MoveAway has the same dynamics.
    let r2 = run(&d, &s, "MoveAway", &["satellite0", "object0"], &[0.8, 0.6]);
    assert_eq!(r.state, r2.state);
}

#[test]
fn move_into_any_entity_is_a_no_op_including_the_satellite_itself() {
    let (d, s) = scene(0.3);
    // Within 2·radius of the object.
    let r = run(
        &d,
        &s,
        "MoveTo",
        &["satellite0", "object0"],
        &[0.8 - 0.03, 0.5],
    );
    assert!(!r.applied);
    assert_eq!(r.state, s);
    // Within 2·radius of its own current position (reference quirk 12).
    let r = run(&d, &s, "MoveTo", &["satellite0", "object0"], &[0.52, 0.51]);
    assert!(!r.applied);
    // Just clear of both.
    let r = run(
        &d,
        &s,
        "MoveTo",
        &["satellite0", "object0"],
        &[0.8 - 0.041, 0.5],
    );
    assert!(r.applied);
}

#[test]
fn calibrate_needs_sight_and_the_calibration_target() {
    let (d, mut s) = scene(0.1);
    set(&d, &mut s, "satellite0", &[("calibration_obj_id", 0.0)]);
    let r = run(&d, &s, "Calibrate", &["satellite0", "object0"], &[]);
    assert!(r.applied);
    assert_eq!(get(&d, &r.state, "satellite0", "is_calibrated"), 1.0);
    assert!(holds(&d, &r.state, "IsCalibrated", &["satellite0"]));
    // Wrong target (|id difference| ≥ 0.1).
    set(&d, &mut s, "satellite0", &[("calibration_obj_id", 0.1)]);
    assert!(!run(&d, &s, "Calibrate", &["satellite0", "object0"], &[]).applied);
    set(&d, &mut s, "satellite0", &[("calibration_obj_id", 0.09)]);
    assert!(run(&d, &s, "Calibrate", &["satellite0", "object0"], &[]).applied);
    // Not seen.
    let (d, mut s) = scene(0.3);
    set(&d, &mut s, "satellite0", &[("calibration_obj_id", 0.0)]);
    assert!(!run(&d, &s, "Calibrate", &["satellite0", "object0"], &[]).applied);
}

#[test]
fn shooting_needs_the_chemical_and_sight() {
    let (d, mut s) = scene(0.1);
    assert!(!run(&d, &s, "ShootChemX", &["satellite0", "object0"], &[]).applied);
    set(&d, &mut s, "satellite0", &[("shoots_chem_x", 1.0)]);
    let r = run(&d, &s, "ShootChemX", &["satellite0", "object0"], &[]);
    assert!(r.applied);
    assert!(holds(&d, &r.state, "HasChemX", &["object0"]));
    assert!(!holds(&d, &r.state, "HasChemY", &["object0"]));
    assert!(!run(&d, &s, "ShootChemY", &["satellite0", "object0"], &[]).applied);
    set(&d, &mut s, "satellite0", &[("shoots_chem_y", 1.0)]);
    assert!(holds(
        &d,
        &run(&d, &s, "ShootChemY", &["satellite0", "object0"], &[]).state,
        "HasChemY",
        &["object0"]
    ));
    let (d, mut s) = scene(0.3);
    set(&d, &mut s, "satellite0", &[("shoots_chem_x", 1.0)]);
    assert!(!run(&d, &s, "ShootChemX", &["satellite0", "object0"], &[]).applied);
}

#[test]
fn readings_need_calibration_and_the_instruments_chemical() {
    for (instrument, chem, goal) in [
        (0.1, Some("has_chem_x"), "CameraReadingTaken"),
        (0.5, Some("has_chem_y"), "InfraredReadingTaken"),
        (0.9, None, "GeigerReadingTaken"),
    ] {
        let (d, mut s) = scene(0.1);
        set(&d, &mut s, "satellite0", &[("instrument", instrument)]);
        // Not calibrated: every Use* controller is a no-op.
        for c in ["UseCamera", "UseInfraRed", "UseGeiger"] {
            assert!(!run(&d, &s, c, &["satellite0", "object0"], &[]).applied);
        }
        set(&d, &mut s, "satellite0", &[("is_calibrated", 1.0)]);
        if let Some(chem) = chem {
            assert!(
                !run(&d, &s, "UseCamera", &["satellite0", "object0"], &[]).applied,
                "{goal} without {chem}"
            );
            set(&d, &mut s, "object0", &[(chem, 1.0)]);
        }
        let r = run(&d, &s, "UseCamera", &["satellite0", "object0"], &[]);
        assert!(r.applied, "{goal}");
        assert_eq!(get(&d, &r.state, "satellite0", "read_obj_id"), 0.0);
        assert!(holds(&d, &r.state, goal, &["satellite0", "object0"]));
        for other in [
            "CameraReadingTaken",
            "InfraredReadingTaken",
            "GeigerReadingTaken",
        ] {
            if other != goal {
                assert!(!holds(&d, &r.state, other, &["satellite0", "object0"]));
            }
        }
    }
}

#[test]
fn parameters_outside_the_box_are_rejected() {
    let (d, s) = scene(0.3);
    let mut m = ivntr_compiler::eval::Machine::new(&d);
    let c = d.controller_id("MoveTo").unwrap();
    let err = ivntr_compiler::simulator::step(
        &mut m,
        &s,
        c,
        &[0, 1],
        &[1.5, 0.5],
        &mut rand::SeedableRng::seed_from_u64(0),
    );
    assert!(matches!(
        err,
        Err(ivntr_compiler::simulator::SimError::ParamOutOfBox { .. })
    ));
}
