//! Engrave dynamics against the reference facts (ivntr-reference §3.6): each controller's
//! effects, a failure for each conjunct of its guard, and the clouds moving with their blocks.

use crate::common::*;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_domains::engrave_mesh::{self, POINTS, Relief, TOP_POINTS};

const SIZE: f64 = 0.1;
const TABLE_Z: f64 = 0.05;
const N: usize = 3 * POINTS;

/// Places block `b` at (x, y, z) with a relief, its clouds drawn as the spec draws them.
fn place(d: &Domain, s: &mut State, b: &str, at: [f64; 3], relief: Relief, seed: u64, up: bool) {
    set(
        d,
        s,
        b,
        &[
            ("pose_x", at[0]),
            ("pose_y", at[1]),
            ("pose_z", at[2]),
            ("irr_x", relief.x),
            ("irr_y", relief.y),
            ("irr_h", relief.h),
            ("sigma", relief.sigma),
            ("cloud_seed", seed as f64),
            ("faceup", if up { 1.0 } else { 0.0 }),
        ],
    );
    let flip = if up { 1.0 } else { -1.0 };
    let pts = engrave_mesh::cloud(&relief, seed).unwrap();
    // Face down is pitch π: x and z change sign.
    let pcd: Vec<f64> = pts
        .iter()
        .flat_map(|(p, _)| [flip * p.x + at[0], p.y + at[1], flip * p.z + at[2]])
        .collect();
    let norm: Vec<f64> = pts
        .iter()
        .flat_map(|(_, n)| [flip * n.x, n.y, flip * n.z])
        .collect();
    set_floats(d, s, b, "pcd", &pcd);
    set_floats(d, s, b, "norm", &norm);
}

/// block2 moved onto block1, on the pile at (0.3, 0.3): the pile's top is covered.
fn cover(d: &Domain, s: &mut State) {
    let at = [0.3, 0.3, TABLE_Z + 2.0 * SIZE];
    place(d, s, "block2", at, bump(0.05, 0.05), 3, true);
}

fn bump(x: f64, y: f64) -> Relief {
    Relief {
        x,
        y,
        h: 0.04,
        sigma: 0.005,
    }
}

/// block0 on the table at (0.3, 0.3), block1 face down on it, block2 alone at (0.7, 0.7); the
/// robot waits with its gripper open.
fn scene() -> (Domain, State) {
    let d = domain("engrave");
    let mut s = state(&d, &[("block", 3), ("robot", 1)]);
    place(
        &d,
        &mut s,
        "block0",
        [0.3, 0.3, TABLE_Z],
        bump(0.03, 0.05),
        1,
        true,
    );
    place(
        &d,
        &mut s,
        "block1",
        [0.3, 0.3, TABLE_Z + SIZE],
        bump(0.07, 0.02),
        2,
        false,
    );
    place(
        &d,
        &mut s,
        "block2",
        [0.7, 0.7, TABLE_Z],
        bump(0.05, 0.05),
        3,
        true,
    );
    set(
        &d,
        &mut s,
        "robot0",
        &[
            ("pose_x", 0.5),
            ("pose_y", 0.5),
            ("pose_z", 1.0),
            ("fingers", 1.0),
        ],
    );
    (d, s)
}

fn centroid(c: &[f64]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in c.chunks_exact(3) {
        for i in 0..3 {
            m[i] += p[i] / POINTS as f64;
        }
    }
    m
}

#[test]
fn predicates_of_the_scene() {
    let (d, s) = scene();
    assert!(holds(&d, &s, "On", &["block1", "block0"]));
    assert!(holds(&d, &s, "OnTable", &["block0"]) && !holds(&d, &s, "OnTable", &["block1"]));
    assert!(holds(&d, &s, "FaceDown", &["block1"]) && holds(&d, &s, "FaceUp", &["block0"]));
    assert!(!holds(&d, &s, "FaceUp", &["block1"]));
    for b in ["block0", "block1", "block2"] {
        assert!(holds(&d, &s, "Single", &[b]), "no reliefs fit yet");
    }
    assert!(!holds(&d, &s, "Matched", &["block1", "block0"]));
    assert!(holds(&d, &s, "NotEq", &["block1", "block0"]));
    assert!(!holds(&d, &s, "NotEq", &["block1", "block1"]));
}

#[test]
fn engrave_carves_a_bump_and_its_mirror_dent() {
    let (d, s) = scene();
    let (u, v) = (0.25, 0.75);
    let r = run(&d, &s, "Engrave", &["robot0", "block1", "block0"], &[u, v]);
    assert!(r.applied);
    let (ex, ey) = (0.012 + 0.076 * u, 0.012 + 0.076 * v);
    let g = |b: &str, f: &str| get(&d, &r.state, b, f);
    assert!((g("block1", "irr_x") - ex).abs() < 1e-12 && (g("block1", "irr_y") - ey).abs() < 1e-12);
    assert_eq!(g("block1", "irr_h"), 0.04);
    assert!((g("block0", "irr_x") - (0.1 - ex)).abs() < 1e-12);
    assert!((g("block0", "irr_y") - ey).abs() < 1e-12);
    assert_eq!(g("block0", "irr_h"), -0.04);
    for b in ["block0", "block1"] {
        assert!((0.004..=0.007).contains(&g(b, "sigma")));
    }
    assert!(holds(&d, &r.state, "Matched", &["block1", "block0"]));
    assert!(
        !holds(&d, &r.state, "Matched", &["block0", "block1"]),
        "the bump is the top's"
    );
    assert!(!holds(&d, &r.state, "Single", &["block1"]));
    assert!(!holds(&d, &r.state, "Single", &["block0"]));
    assert!(holds(&d, &r.state, "Single", &["block2"]));
    // The clouds are sampled anew: the top's bump points down, into the bottom's dent, at
    // the same place of the world.
    let top = get_floats(&d, &r.state, "block1", "pcd", N);
    let bottom = get_floats(&d, &r.state, "block0", "pcd", N);
    let lowest = top[..3 * TOP_POINTS]
        .chunks_exact(3)
        .min_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap();
    let deepest = bottom[..3 * TOP_POINTS]
        .chunks_exact(3)
        .min_by(|a, b| a[2].total_cmp(&b[2]))
        .unwrap();
    assert!(
        lowest[2] < TABLE_Z + SIZE / 2.0 - 0.02,
        "the bump reaches below the face"
    );
    assert!(
        deepest[2] < TABLE_Z + SIZE / 2.0 - 0.02,
        "the dent sinks into the face"
    );
    let apart = ((lowest[0] - deepest[0]).powi(2) + (lowest[1] - deepest[1]).powi(2)).sqrt();
    assert!(apart < 0.01, "bump over dent: {apart}");
    assert_ne!(top, get_floats(&d, &s, "block1", "pcd", N));
    // Every conjunct of the guard.
    let fails = |s: &State, why: &str| {
        assert_noop(
            &d,
            s,
            "Engrave",
            &["robot0", "block1", "block0"],
            &[u, v],
            why,
        )
    };
    fails(&r.state, "both already matched, not single");
    let mut covered = s.clone();
    cover(&d, &mut covered);
    fails(&covered, "the top is not clear");
    let mut apart_scene = s.clone();
    set(&d, &mut apart_scene, "block1", &[("pose_x", 0.6)]);
    fails(&apart_scene, "the top is not on the bottom");
    let mut raised = s.clone();
    for (b, z) in [("block0", TABLE_Z + SIZE), ("block1", TABLE_Z + 2.0 * SIZE)] {
        set(&d, &mut raised, b, &[("pose_z", z)]);
    }
    fails(&raised, "the bottom is not on the table");
    // A bottom matched with another block (block2 carrying the bump) is not single.
    let mut taken = s.clone();
    set(
        &d,
        &mut taken,
        "block0",
        &[("irr_x", 0.1 - 0.05), ("irr_y", 0.05), ("irr_h", -0.04)],
    );
    assert!(holds(&d, &taken, "Matched", &["block2", "block0"]));
    fails(&taken, "the bottom is not single");
    let mut top_taken = s.clone();
    set(
        &d,
        &mut top_taken,
        "block1",
        &[("irr_x", 0.1 - 0.05), ("irr_y", 0.05), ("irr_h", -0.04)],
    );
    fails(&top_taken, "the top is not single");
}

#[test]
fn rotate_down_turns_the_held_block_over_about_its_centre() {
    let (d, s) = scene();
    let held = run(&d, &s, "PickFromTable", &["robot0", "block2"], &[]);
    assert!(held.applied);
    let r = run(&d, &held.state, "RotateDown", &["robot0", "block2"], &[]);
    assert!(r.applied);
    assert!(holds(&d, &r.state, "FaceDown", &["block2"]));
    let before = get_floats(&d, &held.state, "block2", "pcd", N);
    let after = get_floats(&d, &r.state, "block2", "pcd", N);
    let c = centroid(&before);
    let c2 = centroid(&after);
    assert!((c[0] - 0.7 - (0.7 - c2[0])).abs() < 1e-9 && (c[2] - 1.0 + (c2[2] - 1.0)).abs() < 1e-9);
    // The top face's points now lie below the block's centre and their normals point down.
    let normals = get_floats(&d, &r.state, "block2", "norm", N);
    for i in 0..TOP_POINTS {
        assert!(after[3 * i + 2] < 1.0 - SIZE / 2.0 + 1e-9);
        assert!(normals[3 * i + 2] < 0.0);
    }
    // Turned twice, it is face up again, with the points where they were.
    let back = run(&d, &r.state, "RotateDown", &["robot0", "block2"], &[]);
    assert!(holds(&d, &back.state, "FaceUp", &["block2"]));
    let again = get_floats(&d, &back.state, "block2", "pcd", N);
    assert!(
        again
            .iter()
            .zip(&before)
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    assert_noop(
        &d,
        &s,
        "RotateDown",
        &["robot0", "block2"],
        &[],
        "not holding it",
    );
}

#[test]
fn clouds_move_with_picks_puts_and_stacks() {
    let (d, s) = scene();
    let picked = run(&d, &s, "PickFromTable", &["robot0", "block2"], &[]);
    assert!(picked.applied && holds(&d, &picked.state, "Holding", &["robot0", "block2"]));
    let dz = |a: &State, b: &State, blk: &str| {
        let (p, q) = (
            get_floats(&d, a, blk, "pcd", N),
            get_floats(&d, b, blk, "pcd", N),
        );
        let (c, c2) = (centroid(&p), centroid(&q));
        [c2[0] - c[0], c2[1] - c[1], c2[2] - c[2]]
    };
    let m = dz(&s, &picked.state, "block2");
    assert!(m[0].abs() < 1e-9 && m[1].abs() < 1e-9 && (m[2] - (1.0 - TABLE_Z)).abs() < 1e-9);
    assert_eq!(
        get_floats(&d, &s, "block2", "norm", N),
        get_floats(&d, &picked.state, "block2", "norm", N),
        "moving does not turn the normals"
    );
    // PutOnTable needs the block face up and a free spot; it carries the cloud along.
    let put = run(
        &d,
        &picked.state,
        "PutOnTable",
        &["robot0", "block2"],
        &[0.9, 0.1],
    );
    assert!(put.applied && holds(&d, &put.state, "OnTable", &["block2"]));
    let m = dz(&picked.state, &put.state, "block2");
    assert!((m[0] - 0.2).abs() < 1e-9 && (m[1] + 0.6).abs() < 1e-9);
    assert_noop(
        &d,
        &picked.state,
        "PutOnTable",
        &["robot0", "block2"],
        &[0.35, 0.3],
        "next to the pile at (0.3, 0.3)",
    );
    assert_noop(
        &d,
        &s,
        "PutOnTable",
        &["robot0", "block2"],
        &[0.9, 0.1],
        "not holding",
    );
    // Stack snaps the held block onto a clear one.
    let stacked = run(
        &d,
        &picked.state,
        "Stack",
        &["robot0", "block2", "block1"],
        &[],
    );
    assert!(stacked.applied && holds(&d, &stacked.state, "On", &["block2", "block1"]));
    let m = dz(&picked.state, &stacked.state, "block2");
    assert!((m[0] + 0.4).abs() < 1e-9 && (m[2] - (TABLE_Z + 2.0 * SIZE - 1.0)).abs() < 1e-9);
    assert_noop(
        &d,
        &picked.state,
        "Stack",
        &["robot0", "block2", "block0"],
        &[],
        "covered",
    );
    assert_noop(
        &d,
        &picked.state,
        "Stack",
        &["robot0", "block2", "block2"],
        &[],
        "itself",
    );
    assert_noop(
        &d,
        &s,
        "Stack",
        &["robot0", "block2", "block1"],
        &[],
        "not holding",
    );
    // Unstack and pick need an open gripper and a clear block.
    assert_noop(
        &d,
        &picked.state,
        "Unstack",
        &["robot0", "block1", "block0"],
        &[],
        "gripper",
    );
    assert_noop(
        &d,
        &s,
        "Unstack",
        &["robot0", "block0", "block1"],
        &[],
        "covered",
    );
    assert_noop(
        &d,
        &s,
        "PickFromTable",
        &["robot0", "block0"],
        &[],
        "covered",
    );
    let un = run(&d, &s, "Unstack", &["robot0", "block1", "block0"], &[]);
    assert!(un.applied && holds(&d, &un.state, "Clear", &["block0"]));
}

#[test]
fn achieve_goal_needs_a_matched_face_down_top_on_a_face_up_bottom() {
    let (d, s) = scene();
    let engraved = run(
        &d,
        &s,
        "Engrave",
        &["robot0", "block1", "block0"],
        &[0.5, 0.5],
    )
    .state;
    let r = run(
        &d,
        &engraved,
        "AchieveGoal",
        &["robot0", "block1", "block0"],
        &[],
    );
    assert!(r.applied);
    assert!(holds(&d, &r.state, "GoalAchieved", &["block1", "block0"]));
    let fails = |s: &State, why: &str| {
        assert_noop(
            &d,
            s,
            "AchieveGoal",
            &["robot0", "block1", "block0"],
            &[],
            why,
        )
    };
    fails(&s, "not matched");
    let mut up = engraved.clone();
    set(&d, &mut up, "block1", &[("faceup", 1.0)]);
    fails(&up, "the top face up");
    let mut down = engraved.clone();
    set(&d, &mut down, "block0", &[("faceup", 0.0)]);
    fails(&down, "the bottom face down");
    let mut off = engraved.clone();
    set(&d, &mut off, "block1", &[("pose_x", 0.5)]);
    fails(&off, "the top not on the bottom");
    let mut covered = engraved.clone();
    cover(&d, &mut covered);
    fails(&covered, "the top not clear");
}
