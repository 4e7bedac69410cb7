//! Blocks dynamics against the reference facts (ivntr-reference §3.2).

use crate::common::*;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;

const TABLE_Z: f64 = 0.2225;

/// block0 on the table at y = 0.5, block1 on top of it, block2 alone at y = 0.9; the robot
/// waits with its gripper open.
fn scene() -> (Domain, State) {
    let d = domain("blocks");
    let mut s = state(&d, &[("block", 3), ("robot", 1)]);
    set(
        &d,
        &mut s,
        "block0",
        &[("pose_x", 1.35), ("pose_y", 0.5), ("pose_z", TABLE_Z)],
    );
    set(
        &d,
        &mut s,
        "block1",
        &[
            ("pose_x", 1.35),
            ("pose_y", 0.5),
            ("pose_z", TABLE_Z + 0.045),
        ],
    );
    set(
        &d,
        &mut s,
        "block2",
        &[("pose_x", 1.35), ("pose_y", 0.9), ("pose_z", TABLE_Z)],
    );
    set(
        &d,
        &mut s,
        "robot0",
        &[
            ("pose_x", 1.35),
            ("pose_y", 0.75),
            ("pose_z", 0.7),
            ("fingers", 1.0),
        ],
    );
    (d, s)
}

#[test]
fn predicates_of_the_scene() {
    let (d, s) = scene();
    assert!(holds(&d, &s, "On", &["block1", "block0"]));
    assert!(!holds(&d, &s, "On", &["block0", "block1"]));
    assert!(holds(&d, &s, "OnTable", &["block0"]));
    assert!(!holds(&d, &s, "OnTable", &["block1"]));
    assert!(holds(&d, &s, "Clear", &["block1"]));
    assert!(!holds(&d, &s, "Clear", &["block0"]));
    assert!(holds(&d, &s, "GripperOpen", &["robot0"]));
}

#[test]
fn pick_lifts_a_clear_block_with_an_open_gripper() {
    let (d, s) = scene();
    let r = run(&d, &s, "Unstack", &["robot0", "block1", "block0"], &[]);
    assert!(r.applied);
    assert_eq!(get(&d, &r.state, "block1", "pose_z"), 0.7);
    assert_eq!(get(&d, &r.state, "robot0", "fingers"), 0.0);
    assert!(holds(&d, &r.state, "Holding", &["robot0", "block1"]));
    assert!(holds(&d, &r.state, "Clear", &["block0"]));
    assert!(!holds(&d, &r.state, "GripperOpen", &["robot0"]));
    // A covered block cannot be picked.
    assert!(!run(&d, &s, "PickFromTable", &["robot0", "block0"], &[]).applied);
    // Nothing can be picked with the gripper closed.
    assert!(!run(&d, &r.state, "PickFromTable", &["robot0", "block2"], &[]).applied);
}

#[test]
fn put_on_table_needs_a_free_spot() {
    let (d, s) = scene();
    let held = run(&d, &s, "Unstack", &["robot0", "block1", "block0"], &[]).state;
    // v maps y onto [0.4, 1.1]; y = 0.4 + 0.7 v. Next to block2 (y 0.9): blocked.
    let v_near = (0.9 - 0.05 - 0.4) / 0.7;
    assert!(
        !run(
            &d,
            &held,
            "PutOnTable",
            &["robot0", "block1"],
            &[0.5, v_near]
        )
        .applied
    );
    // More than 2·size (0.09) from every other block in y: free.
    let v_free = (0.7 - 0.4) / 0.7;
    let r = run(
        &d,
        &held,
        "PutOnTable",
        &["robot0", "block1"],
        &[0.5, v_free],
    );
    assert!(r.applied);
    assert!((get(&d, &r.state, "block1", "pose_y") - 0.7).abs() < 1e-12);
    assert_eq!(get(&d, &r.state, "block1", "pose_z"), TABLE_Z);
    assert!(holds(&d, &r.state, "OnTable", &["block1"]));
    assert!(holds(&d, &r.state, "GripperOpen", &["robot0"]));
    // Without holding the block: no-op.
    assert!(!run(&d, &s, "PutOnTable", &["robot0", "block1"], &[0.5, v_free]).applied);
}

#[test]
fn stack_needs_a_clear_distinct_target() {
    let (d, s) = scene();
    let held = run(&d, &s, "Unstack", &["robot0", "block1", "block0"], &[]).state;
    let r = run(&d, &held, "Stack", &["robot0", "block1", "block2"], &[]);
    assert!(r.applied);
    assert!(holds(&d, &r.state, "On", &["block1", "block2"]));
    assert!(!holds(&d, &r.state, "Clear", &["block2"]));
    assert!(holds(&d, &r.state, "GripperOpen", &["robot0"]));
    assert!(
        !run(&d, &held, "Stack", &["robot0", "block1", "block1"], &[]).applied,
        "onto itself"
    );
    let (d, s) = scene();
    let held2 = run(&d, &s, "PickFromTable", &["robot0", "block2"], &[]).state;
    assert!(
        !run(&d, &held2, "Stack", &["robot0", "block2", "block0"], &[]).applied,
        "covered target"
    );
    assert!(
        !run(&d, &s, "Stack", &["robot0", "block2", "block1"], &[]).applied,
        "not holding"
    );
}

#[test]
fn achieve_goal_marks_a_clear_stacked_pair() {
    let (d, s) = scene();
    let r = run(&d, &s, "AchieveGoal", &["block1", "block0"], &[]);
    assert!(r.applied);
    assert_eq!(get(&d, &r.state, "block1", "goal_achieved"), 0.5);
    assert_eq!(get(&d, &r.state, "block0", "goal_achieved"), 1.0);
    assert!(holds(&d, &r.state, "GoalAchieved", &["block1", "block0"]));
    assert!(!holds(&d, &r.state, "GoalAchieved", &["block0", "block1"]));
    assert!(
        !run(&d, &s, "AchieveGoal", &["block2", "block0"], &[]).applied,
        "not stacked"
    );
    assert!(!run(&d, &s, "AchieveGoal", &["block0", "block2"], &[]).applied);
}
