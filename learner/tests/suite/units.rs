//! Unit tests on hand-made data: labels of effect vectors, the relational encoder, both losses
//! against hand-computed values, the effect-vector tree on a toy guidance function, and the
//! distillation of variants.

use crate::common::domain;
use candle_core::{Device, Tensor};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::{Objects, State};
use ivntr_compiler::value::ObjId;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Effect, Encoder, Labels};
use ivntr_learner::pairs::{PairKind, Pairs};
use ivntr_learner::search::Tree;
use ivntr_learner::training::{bce, js};
use ivntr_learner::transitions::{Transition, Transitions};
use ivntr_learner::variants::{Form, Quantifier, Table, distil};
use std::sync::Arc;

/// A Blocks state with one robot and three blocks at the given (x, y, z).
fn blocks_state(d: &Domain, poses: [[f64; 3]; 3]) -> (State, Vec<ObjId>, ObjId) {
    let (bt, rt) = (d.type_id("block").unwrap(), d.type_id("robot").unwrap());
    let mut counts = vec![0; d.types.len()];
    counts[bt] = 3;
    counts[rt] = 1;
    let objects = Arc::new(Objects::new(d, &counts));
    let blocks = objects.by_type[bt].clone();
    let robot = objects.by_type[rt][0];
    let mut s = State::zeroed(objects.clone());
    for (b, p) in blocks.iter().zip(poses) {
        let off = objects.offsets[*b as usize];
        s.data[off..off + 3].copy_from_slice(&p);
    }
    (s, blocks, robot)
}

fn controller(d: &Domain, name: &str) -> usize {
    d.controllers.iter().position(|c| c.name == name).unwrap()
}

fn vector(d: &Domain, entries: &[(&str, Effect)]) -> Vec<Effect> {
    let mut v = vec![Effect::None; d.controllers.len()];
    for (n, e) in entries {
        v[controller(d, n)] = *e;
    }
    v
}

/// Stack(robot, b0, b1): b0 goes from the gripper onto b1.
fn stack_transition(d: &Domain) -> (Transitions, Vec<ObjId>) {
    let (before, blocks, robot) = blocks_state(
        d,
        [[1.35, 0.5, 0.7], [1.35, 0.8, 0.2225], [1.35, 1.0, 0.2225]],
    );
    let (after, _, _) = blocks_state(
        d,
        [
            [1.35, 0.8, 0.2675],
            [1.35, 0.8, 0.2225],
            [1.35, 1.0, 0.2225],
        ],
    );
    let t = Transitions {
        all: vec![Transition {
            before,
            after,
            controller: controller(d, "Stack"),
            objects: vec![robot, blocks[0], blocks[1]],
        }],
        train: vec![0],
        val: vec![],
        demo: vec![0],
        val_demos: vec![],
    };
    (t, blocks)
}

#[test]
fn labels_of_a_binary_add_and_of_none() {
    let d = domain("blocks");
    let (t, b) = stack_transition(&d);
    let bt = d.type_id("block").unwrap();
    let group = Group {
        types: vec![bt, bt],
        binding: vec![0, 1],
    };
    let pairs = Pairs::build(&d, &group, &t, &t.train);
    assert_eq!(pairs.len(), 6, "ordered pairs of 3 distinct blocks");
    let operated: Vec<usize> = (0..6)
        .filter(|&i| pairs.kind[i] == PairKind::Operated)
        .collect();
    assert_eq!(operated.len(), 1);
    let l = Labels::new(&pairs, &vector(&d, &[("Stack", Effect::Add)]));
    assert_eq!(l.one, vec![(operated[0], true)]);
    // L_zero: the other pairs whose input changes, i.e. those with the moved block b0.
    let moved: Vec<usize> = (0..6)
        .filter(|&i| i != operated[0] && pairs.changed[i])
        .collect();
    assert_eq!(moved.len(), 3, "(b0, b2), (b1, b0), (b2, b0)");
    assert_eq!(l.zero, moved);
    // The operated grounding is (b0, b1): its input starts with b0's features.
    let w = pairs.width;
    assert_eq!(
        &pairs.before[operated[0] * w..operated[0] * w + 3],
        &[1.35f32, 0.5, 0.7]
    );
    let l = Labels::new(&pairs, &vector(&d, &[("Unstack", Effect::Del)]));
    assert!(
        l.one.is_empty() && l.zero.len() == 4,
        "a zero row: every pair that changes keeps its value"
    );
    let _ = b;
}

#[test]
fn labels_of_a_unary_delete_ignore_the_other_arguments() {
    let d = domain("blocks");
    let (t, b) = stack_transition(&d);
    let group = Group {
        types: vec![d.type_id("block").unwrap()],
        binding: vec![1],
    };
    let pairs = Pairs::build(&d, &group, &t, &t.train);
    assert_eq!(pairs.len(), 3);
    let l = Labels::new(&pairs, &vector(&d, &[("Stack", Effect::Del)]));
    // b1 (the block stacked onto) is operated: true before, false after.
    let i1 = (0..3)
        .find(|&i| pairs.kind[i] == PairKind::Operated)
        .unwrap();
    assert_eq!(l.one, vec![(i1, false)]);
    // b0 is the step's other block argument (Stack has two, so it is the operated grounding's
    // twin): no label unless the entry is a move; b2 does not move, so its value cannot
    // change and it needs no L_zero term.
    assert!(l.zero.is_empty());
    let i0 = (0..3)
        .find(|&i| pairs.kind[i] == PairKind::TwinArgument)
        .unwrap();
    assert!(!l.zero.contains(&i0));
    // As a move-out, b1 is deleted and b0 added.
    let moved = Labels::new(&pairs, &vector(&d, &[("Stack", Effect::MoveOut)]));
    let mut one = moved.one.clone();
    one.sort();
    let mut want = vec![(i1, false), (i0, true)];
    want.sort();
    assert_eq!(one, want);
    let _ = b;
}

#[test]
fn the_binary_encoder_appends_feature_differences_and_their_sizes() {
    let d = domain("blocks");
    let (t, b) = stack_transition(&d);
    let bt = d.type_id("block").unwrap();
    let group = Group {
        types: vec![bt, bt],
        binding: vec![0, 1],
    };
    let e = Encoder::new(&d, &group);
    let w = d.types[bt].width;
    assert_eq!(e.differences.len(), w, "every block feature is shared");
    assert_eq!(e.width(), 4 * w);
    let mut row = Vec::new();
    e.encode(&t.all[0].after, &[b[0], b[1]], &mut row);
    assert_eq!(row.len(), 4 * w);
    // On(b0, b1) after the step: dz = one block size, then the differences' absolute values.
    assert!((row[2 * w + 2] - 0.045).abs() < 1e-6, "{row:?}");
    for k in 0..w {
        assert_eq!(row[3 * w + k], row[2 * w + k].abs(), "{row:?}");
    }
    // Swapping the arguments negates the differences and keeps their absolute values.
    let mut swapped = Vec::new();
    e.encode(&t.all[0].after, &[b[1], b[0]], &mut swapped);
    for k in 0..w {
        assert_eq!(swapped[2 * w + k], -row[2 * w + k]);
        assert_eq!(swapped[3 * w + k], row[3 * w + k]);
    }
    let unary = Encoder::new(
        &d,
        &Group {
            types: vec![bt],
            binding: vec![0],
        },
    );
    assert!(unary.differences.is_empty());
}

fn scalar(t: Tensor) -> Vec<f32> {
    t.to_vec1::<f32>().unwrap()
}

#[test]
fn losses_match_hand_computed_values() {
    let dev = Device::Cpu;
    let z = Tensor::new(&[0f32, 2.0, 100.0, -100.0], &dev).unwrap();
    let y = Tensor::new(&[1f32, 0.0, 1.0, 1.0], &dev).unwrap();
    let l = scalar(bce(&z, &y).unwrap());
    let want = [
        std::f32::consts::LN_2,
        2.0 + (1.0 + (-2f32).exp()).ln(),
        0.0,
        100.0,
    ];
    for (a, b) in l.iter().zip(want) {
        assert!(a.is_finite() && (a - b).abs() < 1e-4, "{l:?} vs {want:?}");
    }
    // p = 0.9 against q = 0.1: KL(p‖m) = 0.9 ln 1.8 + 0.1 ln 0.2 on each side.
    let logit = (0.9f32 / 0.1).ln();
    let za = Tensor::new(&[0f32, logit, 50.0], &dev).unwrap();
    let zb = Tensor::new(&[0f32, -logit, 50.0], &dev).unwrap();
    let j = scalar(js(&za, &zb).unwrap());
    let half = 0.9 * 1.8f32.ln() + 0.1 * 0.2f32.ln();
    assert!(j[0].abs() < 1e-6);
    assert!((j[1] - half).abs() < 1e-4, "{j:?} vs {half}");
    assert!(j[2].abs() < 1e-5 && j[2].is_finite());
}

/// Toy guidance toward a hidden vector: 0 for a right entry, 1 for a wrong non-zero one, 0.5
/// for a missing one.
fn toy(truth: &[Effect], v: &[Effect]) -> Vec<f64> {
    truth
        .iter()
        .zip(v)
        .map(|(t, e)| match (t, e) {
            (a, b) if a == b => 0.0,
            (_, Effect::None) => 0.5,
            _ => 1.0,
        })
        .collect()
}

#[test]
fn the_tree_accumulates_zero_guidance_and_finds_the_toy_vector() {
    let truth = vec![Effect::Add, Effect::None, Effect::None, Effect::Del];
    let mut tree = Tree::new(vec![true, false, true, true], 1, 0.1);
    let first = tree.propose().unwrap();
    assert_eq!(
        first,
        vec![Effect::Add, Effect::None, Effect::None, Effect::None]
    );
    let g = toy(&truth, &first);
    tree.update(&first, &g);
    assert_eq!(
        tree.r,
        vec![0.0, 0.0, 0.0, 0.5],
        "R gains the guidance of zero entries only"
    );
    // The child just made is preferred and expanded at the entry of greatest R, add first.
    let second = tree.propose().unwrap();
    assert_eq!(
        second,
        vec![Effect::Add, Effect::None, Effect::None, Effect::Add]
    );
    let mut proposed = vec![first, second.clone()];
    tree.update(&second, &toy(&truth, &second));
    while let Some(v) = tree.propose() {
        tree.update(&v, &toy(&truth, &v));
        proposed.push(v);
        assert!(proposed.len() < 40, "the tree is finite");
    }
    let at = proposed.iter().position(|v| *v == truth);
    assert!(at.is_some_and(|i| i < 5), "found early: {proposed:?}");
    assert!(
        proposed.iter().all(|v| v[1] == Effect::None),
        "row 1 is not allowed"
    );
    // Three rows give 6 vectors of one entry and 12 of two: pruning the nodes with a wrong
    // entry (guidance 1) leaves some never proposed.
    assert!(proposed.len() < 18, "{proposed:?}");
    assert_eq!(tree.frontier_len(), 0);
}

/// A suggested vector ([`Tree::suggest`], what a probe induced) is proposed before anything
/// else, once however often it is suggested, and joins the frontier although it lies past the
/// level cap: the three-entry vector next to it is then found among the first proposals, where
/// the cap alone would first exhaust every vector of one and two entries.
#[test]
fn suggested_vectors_come_first_and_their_children_are_searched() {
    let truth = vec![
        Effect::Add,
        Effect::Del,
        Effect::None,
        Effect::Del,
        Effect::None,
    ];
    let hint = vec![
        Effect::Add,
        Effect::Del,
        Effect::None,
        Effect::None,
        Effect::None,
    ];
    let search = |suggest: bool| {
        let mut tree = Tree::new(vec![true; 5], 1, 0.1);
        if suggest {
            tree.suggest(&hint);
            tree.suggest(&hint);
        }
        let mut proposed = Vec::new();
        while let Some(v) = tree.propose() {
            tree.update(&v, &toy(&truth, &v));
            proposed.push(v);
            if proposed.len() >= 200 {
                break;
            }
        }
        proposed
    };
    let with = search(true);
    assert_eq!(with[0], hint);
    assert_eq!(
        with.iter().filter(|v| **v == hint).count(),
        1,
        "proposed once"
    );
    let at = |p: &[Vec<Effect>]| p.iter().position(|v| *v == truth).unwrap_or(usize::MAX);
    let without = search(false);
    eprintln!(
        "truth proposed at {} with the hint, {} without",
        at(&with),
        at(&without)
    );
    assert!(at(&with) < 10, "{with:?}");
    assert!(at(&without) > 20, "{without:?}");
}

#[test]
fn variants_quantify_and_distil() {
    let d = domain("blocks");
    let (t, b) = stack_transition(&d);
    let bt = d.type_id("block").unwrap();
    let group = Group {
        types: vec![bt, bt],
        binding: vec![0, 1],
    };
    // A base that is exactly On: true only for (b0, b1) after the step.
    let s = &t.all[0].after;
    let gs = ivntr_learner::labels::groundings(&group, s);
    let vals: Vec<bool> = gs.iter().map(|g| g == &vec![b[0], b[1]]).collect();
    let table = Table::new(gs, vals);
    let clear = Form {
        negated: true,
        quantified: [Some(Quantifier::Forall), None],
    };
    assert_eq!(clear.describe("B1", 2), "forall x. not B1(x, ?a)");
    assert!(!table.value(&group, &clear, s, &[b[1]]), "b1 has b0 on it");
    assert!(table.value(&group, &clear, s, &[b[0]]));
    assert!(table.value(&group, &clear, s, &[b[2]]));
    let some = Form {
        negated: false,
        quantified: [Some(Quantifier::Exists), Some(Quantifier::Exists)],
    };
    assert!(table.value(&group, &some, s, &[]));
    // Distillation: controller 0 always adds, 1 always deletes, 2 mixes, 3 never changes.
    let steps = [
        (0, false, true),
        (0, false, true),
        (1, true, false),
        (2, true, true),
        (2, false, true),
        (3, true, true),
    ];
    let dd = distil(4, &steps);
    assert_eq!(
        dd.vector,
        vec![Effect::Add, Effect::Del, Effect::None, Effect::None]
    );
    // Only controller 2 is uncertain: entropy of (1/2, 1/2, 0) in base 3.
    assert!(
        (dd.guidance - 2f64.ln() / 3f64.ln()).abs() < 1e-9,
        "{}",
        dd.guidance
    );
    assert!(dd.precondition, "adds and deletes");
}

/// Measure-Mul's (robot, target) input: the ids' own floats read 0 and one float says whether
/// the robot's calibration id names the target, however large the ids grow.
#[test]
fn the_encoder_compares_ids_and_hides_their_values() {
    let d = domain("measure-mul");
    let (rt, tt) = (d.type_id("robot").unwrap(), d.type_id("target").unwrap());
    let mut counts = vec![0; d.types.len()];
    counts[rt] = 1;
    counts[tt] = 6;
    let objects = Arc::new(Objects::new(&d, &counts));
    let robot = objects.by_type[rt][0];
    let targets = objects.by_type[tt].clone();
    let mut s = State::zeroed(objects.clone());
    let at = |o: ObjId, name: &str| {
        let ty = &d.types[objects.types[o as usize]];
        objects.offsets[o as usize] + ty.feature(name).unwrap().offset
    };
    s.data[at(robot, "calibration_obj_id")] = 5.0;
    for (i, &t) in targets.iter().enumerate() {
        s.data[at(t, "object_id")] = i as f64;
    }
    let e = Encoder::new(
        &d,
        &Group {
            types: vec![rt, tt],
            binding: vec![0, 0],
        },
    );
    let rows: Vec<Vec<f32>> = targets
        .iter()
        .map(|&t| {
            let mut row = Vec::new();
            e.encode(&s, &[robot, t], &mut row);
            row
        })
        .collect();
    assert_eq!(rows[0].len(), e.width());
    // One id pair (calibration_obj_id, object_id): the input's last float.
    let last: Vec<f32> = rows.iter().map(|r| *r.last().unwrap()).collect();
    assert_eq!(last, [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let rw = d.types[rt].width;
    let calib = d.types[rt].feature("calibration_obj_id").unwrap().offset;
    let id = d.types[tt].feature("object_id").unwrap().offset;
    for r in &rows {
        assert_eq!((r[calib], r[rw + id]), (0.0, 0.0), "ids read as 0");
    }
    // Besides the equality, targets 4 and 5 (same pose, different ids) look the same.
    let n = rows[4].len() - 1;
    assert_eq!(rows[4][..n], rows[5][..n]);
}
