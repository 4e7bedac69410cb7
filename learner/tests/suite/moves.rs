//! Predicates that move between the two arguments of one type (a robot's room with
//! Move(r, from, to)): the twin grounding, the labels of a move-in, distillation of a variant
//! that moves, and the operator effects a move gives.

use ivntr_compiler::ir::Domain;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Effect, Labels};
use ivntr_learner::operators::{AtomStep, OperatorPredicate, learn_operators};
use ivntr_learner::pairs::{PairKind, Pairs};
use ivntr_learner::transitions::{Transition, Transitions};
use ivntr_learner::variants::distil_moves;
use std::collections::BTreeSet;

fn rooms() -> Domain {
    crate::common::example("rooms")
}

fn controller(d: &Domain, name: &str) -> usize {
    d.controllers.iter().position(|c| c.name == name).unwrap()
}

#[test]
fn the_twin_is_the_other_argument_of_the_type_the_controller_has_twice() {
    let d = rooms();
    let (robot, room) = (d.type_id("robot").unwrap(), d.type_id("room").unwrap());
    let at_to = Group {
        types: vec![robot, room],
        binding: vec![0, 1],
    };
    let mv = controller(&d, "Move"); // Move(r, from, to)
    assert_eq!(at_to.positions(&d, mv), Some(vec![0, 2]));
    assert_eq!(at_to.twin_positions(&d, mv), Some(vec![0, 1]));
    assert_eq!(at_to.twin(&d, mv, &[7, 3, 4]), Some(vec![7, 3]));
    // Pick(r, b, m) has one room: no twin.
    let at = Group {
        types: vec![robot, room],
        binding: vec![0, 0],
    };
    assert_eq!(at.twin_positions(&d, controller(&d, "Pick")), None);
    // A group of two rooms in Move has two arguments of a type twice: ambiguous, no twin.
    let rooms2 = Group {
        types: vec![room, room],
        binding: vec![0, 1],
    };
    assert_eq!(rooms2.twin_positions(&d, mv), None);
}

#[test]
fn a_move_in_labels_the_operated_grounding_added_and_its_twin_deleted() {
    let d = rooms();
    let task = ivntr_compiler::taskgen::generate_with_counts(
        &d,
        &ivntr_compiler::ir::Counts(vec![
            (d.type_id("robot").unwrap(), 1, 1),
            (d.type_id("room").unwrap(), 3, 3),
            (d.type_id("ball").unwrap(), 1, 1),
        ]),
        0,
        0,
    )
    .unwrap();
    let before = task.init.clone();
    let objs = &before.objects;
    let r = objs.by_type[d.type_id("robot").unwrap()][0];
    let rooms = &objs.by_type[d.type_id("room").unwrap()];
    // The robot walks from the room it is in to another one.
    let mut m = ivntr_compiler::eval::Machine::new(&d);
    let at = d.pred_id("At").unwrap();
    let from = *rooms
        .iter()
        .find(|&&x| m.predicate(at, &[r, x], &before).unwrap())
        .unwrap();
    let to = *rooms.iter().find(|&&x| x != from).unwrap();
    let mv = controller(&d, "Move");
    let mut rng = <ivntr_compiler::eval::Rng as rand::SeedableRng>::seed_from_u64(0);
    let after =
        ivntr_compiler::simulator::step(&mut m, &before, mv, &[r, from, to], &[0.0, 0.0], &mut rng)
            .unwrap();
    assert!(after.applied);
    let t = Transitions {
        all: vec![Transition {
            before,
            after: after.state,
            controller: mv,
            objects: vec![r, from, to],
        }],
        train: vec![0],
        val: vec![],
        demo: vec![0],
        val_demos: vec![],
    };
    let group = Group {
        types: vec![d.type_id("robot").unwrap(), d.type_id("room").unwrap()],
        binding: vec![0, 1],
    };
    let pairs = Pairs::build(&d, &group, &t, &[0]);
    let mut v = vec![Effect::None; d.controllers.len()];
    v[mv] = Effect::MoveIn;
    let labels = Labels::new(&pairs, &v);
    let kind_of = |i: usize| pairs.kind[i];
    let mut ones: Vec<(PairKind, bool)> =
        labels.one.iter().map(|&(i, a)| (kind_of(i), a)).collect();
    ones.sort_by_key(|x| format!("{x:?}"));
    assert_eq!(
        ones,
        vec![(PairKind::Operated, true), (PairKind::Twin, false)]
    );
    // With a plain add, the twin is one of the groundings that must keep its value.
    v[mv] = Effect::Add;
    let plain = Labels::new(&pairs, &v);
    assert_eq!(plain.one.len(), 1);
    assert!(plain.zero.iter().any(|&i| pairs.kind[i] == PairKind::Twin));
}

#[test]
fn a_variant_whose_twin_changes_the_other_way_distils_to_a_move() {
    // Controller 0: the operated grounding goes false→true and its twin true→false.
    let steps = [
        (0, false, true, Some((true, false))),
        (0, false, true, Some((true, false))),
        (1, true, false, Some((false, true))),
        (2, false, true, None),
    ];
    let d = distil_moves(3, &steps);
    assert_eq!(d.vector, vec![Effect::MoveIn, Effect::MoveOut, Effect::Add]);
    assert!(d.precondition, "moves add and delete");
}

#[test]
fn a_move_adds_the_operated_atom_and_deletes_the_twin() {
    let d = rooms();
    let (robot, room) = (d.type_id("robot").unwrap(), d.type_id("room").unwrap());
    let mv = controller(&d, "Move");
    let mut v = vec![Effect::None; d.controllers.len()];
    v[mv] = Effect::MoveIn;
    let preds = [OperatorPredicate {
        types: vec![robot, room],
        effects: Some((v, vec![0, 1])),
    }];
    let (before, after) = (BTreeSet::new(), BTreeSet::new());
    let objects = [0u32, 1, 2];
    let steps = [AtomStep {
        controller: mv,
        objects: &objects,
        before: &before,
        after: &after,
    }];
    let ops = learn_operators(&d, &preds, &steps);
    let op = ops.iter().find(|o| o.controller == mv).unwrap();
    let atoms = |v: &[ivntr_compiler::ir::LiftedAtom]| -> Vec<Vec<usize>> {
        v.iter().map(|a| a.args.clone()).collect()
    };
    assert_eq!(atoms(&op.add), vec![vec![0, 2]], "At(r, to)");
    assert_eq!(atoms(&op.del), vec![vec![0, 1]], "not At(r, from)");
}
