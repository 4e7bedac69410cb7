//! Predicate selection by the planning objective: from the oracle predicates offered as
//! candidates, hill climbing finds a set under which A* + LM-cut finds every demonstration's
//! skeleton, far below the score of the given predicates alone.

use crate::common::{demos, domain, given_then_oracle, spec_choices};
use ivntr_learner::feasibility::Feasibility;
use ivntr_learner::selection::{
    AtomTable, SelectConfig, UPPER_BOUND, given_predicates, score, select,
};

fn check(name: &str, n: u64) {
    let d = domain(name);
    let demos = demos(&d, n);
    let given = given_predicates(&d);
    // Offer the oracle predicates as if they were the pool.
    let all = given_then_oracle(&d);
    let choices = spec_choices(&d, &all);
    let table = AtomTable::new(&d, &demos, &all, Vec::new()).unwrap();
    let goal_of = |pred: usize| all.iter().position(|&p| p == pred);
    let start: Vec<usize> = (0..given.len()).collect();
    let candidates: Vec<usize> = (given.len()..all.len()).collect();
    let cfg = SelectConfig::default();
    // No refused groundings: soundness ties every set, and J decides.
    let none = Feasibility::default();
    let base = score(&d, &demos, &choices, &table, &start, &goal_of, &none, &cfg);
    let (chosen, best, steps) = select(
        &d,
        &demos,
        &choices,
        &table,
        &start,
        &candidates,
        &goal_of,
        &none,
        &cfg,
    );
    let names: Vec<&str> = steps
        .iter()
        .map(|s| choices[s.added].name.as_str())
        .collect();
    eprintln!("{name}: J {base:?} → {best:?}, added {names:?}");
    assert!(
        base.by_steps >= UPPER_BOUND * demos.len() as f64 * 0.5,
        "given alone cannot plan"
    );
    assert!(
        best.by_steps < UPPER_BOUND,
        "every demo's steps are found: J {best:?} over {} demos",
        demos.len()
    );
    assert!(chosen.len() > start.len());
}

#[test]
fn satellites_selection_recovers_a_planning_abstraction() {
    check("satellites", 20);
}

#[test]
fn blocks_selection_recovers_a_planning_abstraction() {
    check("blocks", 20);
}

/// The planning cost weighs soundness against J by steps relatively, on the scores the two
/// strict orders got wrong (development seeds; `ARCHITECTURE.md` § selection).
#[test]
fn soundness_and_steps_trade_by_the_planning_cost() {
    use ivntr_learner::selection::{Score, Tolerance};
    let s = |by_steps: f64, unsound: f64| Score {
        stuck: 0.0,
        missed: 0.0,
        by_steps,
        unsound,
        by_near: 0.0,
        by_length: by_steps,
    };
    // Drones, seed 1, after Over: OnPad cuts the refused groundings allowed from 1452 to 136
    // with J by steps unchanged; "left this pad" cuts J by steps by 12% alone.
    let base = s(50e6, 1452.0);
    let tol = Tolerance::new(&base, 500, 0, 0.01);
    let (on_pad, left_pad) = (s(50e6, 136.0), s(43.86e6, 1452.0));
    assert_eq!(on_pad.gain(&base, &tol), Some(2));
    assert_eq!(left_pad.gain(&base, &tol), Some(2));
    assert!(
        on_pad.cost() < left_pad.cost(),
        "OnPad is the better addition"
    );
    // Satellites, 60 demonstrations, seed 1: a binary that cuts the refused groundings by a
    // fifth but multiplies J by steps by 4.7 is no gain; one at equal J with fewer refused
    // groundings is.
    let base = Score {
        by_near: 10.0,
        ..s(819.0, 61.0)
    };
    let tol = Tolerance::new(&base, 60, 0, 0.01);
    assert_eq!(s(3825.0, 47.0).gain(&base, &tol), None);
    assert_eq!(s(819.0, 54.0).gain(&base, &tol), Some(2));
    // Within the tolerance the next measure decides.
    let nearer = Score {
        by_near: 5.0,
        ..s(820.0, 61.0)
    };
    assert_eq!(nearer.gain(&base, &tol), Some(3));
}

/// A walked step that changes an atom no applicable operator mentions counts against a set:
/// without ViewClear, Measure-Mul's learned MoveToHandViewObject is applicable while a first
/// target is still viewable, and walking to a second one makes the first unviewable, which a
/// STRIPS operator over (robot, second target) cannot say. With ViewClear the operator is not
/// applicable there, and the step says nothing against the set.
#[test]
fn walked_steps_an_operator_mispredicts_count_as_unsound() {
    use ivntr_compiler::eval::{Machine, Rng};
    use ivntr_compiler::simulator::step;
    use ivntr_learner::feasibility::Walked;
    use ivntr_learner::selection::state_atoms;
    use rand::SeedableRng;

    let d = domain("measure-mul");
    let demos = demos(&d, 10);
    let given = given_predicates(&d);
    let names = ["HandSees", "Viewable", "Calibrated", "ViewClear"];
    let oracle: Vec<usize> = names
        .iter()
        .map(|n| d.predicates.iter().position(|p| p.name == *n).unwrap())
        .collect();
    let all: Vec<usize> = given.iter().chain(&oracle).copied().collect();
    let choices = spec_choices(&d, &all);
    let table = AtomTable::new(&d, &demos, &all, Vec::new()).unwrap();
    let goal_of = |pred: usize| all.iter().position(|&p| p == pred);

    // From the state after a demonstration's first MoveToHandViewObject, walk to the target
    // of its second one, with that step's parameters (they are relative to the target).
    let view = d.controller_id("MoveToHandViewObject").unwrap();
    let (demo, first, second) = demos
        .iter()
        .find_map(|demo| {
            let mut at = demo
                .actions
                .iter()
                .enumerate()
                .filter(|(_, a)| a.controller == view);
            let (i, _) = at.next()?;
            let (_, b) = at.next()?;
            Some((demo, i, b))
        })
        .expect("a demonstration that views two targets");
    let before = demo.states[first + 1].clone();
    let mut machine = Machine::new(&d);
    let walked = step(
        &mut machine,
        &before,
        view,
        &second.objects,
        &second.params,
        &mut Rng::seed_from_u64(0),
    )
    .unwrap();
    assert!(walked.applied, "the second walk runs from there");
    let states = vec![before, walked.state];
    let refs: Vec<_> = states.iter().collect();
    let feasibility = Feasibility {
        atoms: state_atoms(&d, &refs, &all, vec![Default::default(); 2]).unwrap(),
        states,
        walked: vec![Walked {
            before: 0,
            controller: view,
            objects: second.objects.clone(),
            after: 1,
        }],
        ..Feasibility::default()
    };
    let cfg = SelectConfig::default();
    let set = |k: usize| -> Vec<usize> { (0..given.len() + k).collect() };
    let without = score(
        &d,
        &demos,
        &choices,
        &table,
        &set(3),
        &goal_of,
        &feasibility,
        &cfg,
    );
    let with = score(
        &d,
        &demos,
        &choices,
        &table,
        &set(4),
        &goal_of,
        &feasibility,
        &cfg,
    );
    assert_eq!(without.unsound, 1.0, "{without:?}");
    assert_eq!(with.unsound, 0.0, "{with:?}");
}
