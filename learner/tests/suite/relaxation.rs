//! Precondition relaxation: a precondition goes when enough sampled steps ran without it and did
//! what the operator says, and stays when the steps did something else, when too few show it,
//! or when dropping it lets more refused groundings through than steps it explains.

use crate::common::{demos, domain};
use ivntr_compiler::ir::LiftedAtom;
use ivntr_compiler::state::State;
use ivntr_learner::feasibility::{Feasibility, Refused, Walked};
use ivntr_learner::operators::GroundAtom;
use ivntr_learner::relaxation::{MIN_SUPPORT, relax_preconditions};
use ivntr_planner::LiftedOperator;
use std::collections::BTreeSet;

fn atom(pred: usize, args: &[usize]) -> LiftedAtom {
    LiftedAtom {
        pred,
        args: args.to_vec(),
    }
}

/// `Op(a, b)`: requires `P0(a)` and `P1(a, b)`, adds `P2(b)`.
fn operator() -> LiftedOperator {
    let d = domain("blocks");
    let block = d.type_id("block").unwrap();
    LiftedOperator {
        name: "Op0_Test".into(),
        controller: 0,
        vars: vec![("a".into(), block), ("b".into(), block)],
        pre: vec![atom(0, &[0]), atom(1, &[0, 1])],
        distinct: vec![(0, 1)],
        add: vec![atom(2, &[1])],
        del: Vec::new(),
    }
}

/// Walked steps of controller 0 on objects (1, 2), from states with `before` true to states
/// with `after` true, `n` of each kind.
fn sample(kinds: &[(Vec<GroundAtom>, Vec<GroundAtom>, usize)]) -> Feasibility {
    let d = domain("blocks");
    let state: State = demos(&d, 1)[0].states[0].clone();
    let mut f = Feasibility::default();
    for (before, after, n) in kinds {
        for _ in 0..*n {
            let b = f.states.len();
            f.states.push(state.clone());
            f.atoms
                .push(before.iter().cloned().collect::<BTreeSet<_>>());
            f.states.push(state.clone());
            f.atoms.push(after.iter().cloned().collect::<BTreeSet<_>>());
            f.walked.push(Walked {
                before: b,
                controller: 0,
                objects: vec![1, 2],
                after: b + 1,
            });
        }
    }
    f
}

#[test]
fn a_precondition_the_walks_ran_without_is_dropped_when_the_effects_are_as_said() {
    let p0 = (0, vec![1]);
    let p2 = (2, vec![2]);
    // P1(1, 2) false before, and the step added P2(2) as the operator says.
    let f = sample(&[(vec![p0.clone()], vec![p0.clone(), p2.clone()], MIN_SUPPORT)]);
    let mut ops = vec![operator()];
    let relaxed = relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true);
    assert_eq!(ops[0].pre, vec![atom(0, &[0])]);
    assert_eq!(relaxed.len(), 1);
    assert_eq!(relaxed[0].dropped, vec![atom(1, &[0, 1])]);
    assert_eq!(relaxed[0].support, MIN_SUPPORT);
    // Groundings that ran while refusals were tried count as the walks' steps do.
    let mut f = f;
    f.ran = std::mem::take(&mut f.walked);
    let mut ops = vec![operator()];
    assert_eq!(
        relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true),
        relaxed
    );
}

#[test]
fn a_precondition_stays_when_the_walks_did_something_else_or_too_rarely() {
    let p0 = (0, vec![1]);
    let p1 = (1, vec![1, 2]);
    let p2 = (2, vec![2]);
    // Without P0 the step changed nothing: P0 is what makes the effect happen.
    let f = sample(&[(vec![p1.clone()], vec![p1.clone()], 2 * MIN_SUPPORT)]);
    let mut ops = vec![operator()];
    assert!(relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true).is_empty());
    assert_eq!(ops[0].pre, operator().pre);
    // Without P1 it did what the operator says, but too few times.
    let f = sample(&[(
        vec![p0.clone()],
        vec![p0.clone(), p2.clone()],
        MIN_SUPPORT - 1,
    )]);
    assert!(relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true).is_empty());
    // And a step that also changed an atom the operator does not mention is no evidence.
    let other = (0, vec![2]);
    let f = sample(&[(vec![p0.clone()], vec![p0, p2, other], MIN_SUPPORT)]);
    assert!(relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true).is_empty());
    assert_eq!(ops[0].pre, operator().pre);
}

#[test]
fn a_precondition_stays_when_dropping_it_lets_more_refused_groundings_through_than_it_explains() {
    let p0 = (0, vec![1]);
    let p2 = (2, vec![2]);
    let with_refusals = |n: usize| {
        let mut f = sample(&[(vec![p0.clone()], vec![p0.clone(), p2.clone()], MIN_SUPPORT)]);
        // The simulator refused the grounding in other states where only P1 forbids it.
        for _ in 0..n {
            f.states.push(f.states[0].clone());
            f.atoms.push([p0.clone()].into_iter().collect());
            f.refused.push(Refused {
                state: f.states.len() - 1,
                controller: 0,
                objects: vec![1, 2],
            });
        }
        f
    };
    let mut ops = vec![operator()];
    let f = with_refusals(MIN_SUPPORT);
    assert!(relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true).is_empty());
    assert_eq!(ops[0].pre, operator().pre);
    // Fewer refusals than steps run without it: the precondition goes.
    let f = with_refusals(MIN_SUPPORT - 1);
    assert_eq!(
        relax_preconditions(&mut ops, 3, &[0, 1, 2], &f, true).len(),
        1
    );
    assert_eq!(ops[0].pre, vec![atom(0, &[0])]);
}

/// Steps that ran without a precondition and did what the operator says are evidence only
/// beside those that ran without it and did not: where the precondition is sufficient but not
/// necessary (Measure-Mul's Viewable for HandViewObject), a few runs without it succeed and
/// many fail, and it stays; where it is the demonstrator's habit, runs without it succeed
/// about as often as with it, and it goes.
#[test]
fn a_precondition_stays_when_steps_without_it_rarely_do_what_the_operator_says() {
    let p0 = (0, vec![1]);
    let p1 = (1, vec![1, 2]);
    let p2 = (2, vec![2]);
    let with_all = (
        vec![p0.clone(), p1.clone()],
        vec![p0.clone(), p1.clone(), p2.clone()],
    );
    let as_said_without_p1 = (vec![p0.clone()], vec![p0.clone(), p2.clone()]);
    let nothing_without_p1 = (vec![p0.clone()], vec![p0.clone()]);
    let mixed = |said: usize, failed: usize| {
        sample(&[
            (with_all.0.clone(), with_all.1.clone(), 10),
            (
                as_said_without_p1.0.clone(),
                as_said_without_p1.1.clone(),
                said,
            ),
            (
                nothing_without_p1.0.clone(),
                nothing_without_p1.1.clone(),
                failed,
            ),
        ])
    };
    // 3 of 30 runs without P1 did it (10 %), every run with it did (100 %): P1 stays.
    let mut ops = vec![operator()];
    assert!(relax_preconditions(&mut ops, 3, &[0, 1, 2], &mixed(MIN_SUPPORT, 27), true).is_empty());
    assert_eq!(ops[0].pre, operator().pre);
    // Without the rate condition (`--ablate relax-rate`) the three runs drop it.
    let mut old = vec![operator()];
    assert_eq!(
        relax_preconditions(&mut old, 3, &[0, 1, 2], &mixed(MIN_SUPPORT, 27), false).len(),
        1
    );
    // 6 of 8 (75 %): more than half as often as with it, so P1 goes.
    let relaxed = relax_preconditions(&mut ops, 3, &[0, 1, 2], &mixed(6, 2), true);
    assert_eq!(relaxed.len(), 1, "{relaxed:?}");
    assert_eq!(ops[0].pre, vec![atom(0, &[0])]);
}
