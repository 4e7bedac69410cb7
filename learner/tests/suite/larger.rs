//! Larger tasks in selection: a set whose operators use up a routine reproduces every
//! demonstration, and only a task with one more stair than the demonstrations tells it apart.

use crate::common::{demos, domain, given_then_oracle, spec_choices};
use ivntr_learner::feasibility::Feasibility;
use ivntr_learner::larger::{larger_counts, larger_tasks};
use ivntr_learner::operators::GroundAtom;
use ivntr_learner::selection::{AtomTable, Choice, SelectConfig, score, state_atoms};
use std::collections::BTreeSet;

#[test]
fn larger_counts_add_one_of_each_type_whose_count_varies() {
    let d = domain("climb-measure");
    let counts = larger_counts(&d).unwrap();
    let of = |name: &str| {
        let t = d.type_id(name).unwrap();
        counts.0.iter().find(|c| c.0 == t).map(|c| (c.1, c.2))
    };
    // Training tasks: one robot, two targets, zero or one stair.
    assert_eq!(of("robot"), Some((1, 1)));
    assert_eq!(of("target"), Some((2, 2)));
    assert_eq!(of("stair"), Some((2, 2)));
    // Satellites' training counts are fixed: nothing to scale.
    assert!(larger_counts(&domain("satellites")).is_none());
    let tasks = larger_tasks(&d, 4, 0);
    assert_eq!(tasks.len(), 4, "Climb-Measure's map holds two stairs");
    for t in &tasks {
        assert_eq!(t.init.objects.types.len(), 5);
    }
    assert_eq!(tasks, larger_tasks(&d, 4, 0), "deterministic per seed");
    assert_ne!(tasks, larger_tasks(&d, 4, 1));
}

/// Climb-Measure's oracle predicates, and beside them a robot flag `Fresh` that is true until
/// the robot first climbs a stair: every stair operator learned with it requires it, and the
/// climb deletes it for good. On the demonstrations (at most one stair) the flag costs
/// nothing; on larger tasks (two stairs, both needed) the set is stuck, and the oracle set is
/// not.
#[test]
fn a_flag_the_first_climb_uses_up_is_stuck_on_larger_tasks() {
    let d = domain("climb-measure");
    let demos = demos(&d, 12);
    let all = given_then_oracle(&d);
    let mut choices = spec_choices(&d, &all);
    choices.push(Choice {
        name: "Fresh".into(),
        types: vec![d.type_id("robot").unwrap()],
        effects: None,
    });
    let fresh = all.len();
    let climb = d.controller_id("MoveToOnStairsHandViewObject").unwrap();
    assert!(
        demos
            .iter()
            .any(|demo| demo.actions.iter().any(|a| a.controller == climb)),
        "some demonstration climbs"
    );
    let robot = |s: &ivntr_compiler::state::State| -> u32 {
        let t = d.type_id("robot").unwrap();
        s.objects.types.iter().position(|&x| x == t).unwrap() as u32
    };
    // The flag (pool index 0) in each demonstration state: true up to the first climb.
    let mut column: Vec<BTreeSet<GroundAtom>> = Vec::new();
    for demo in &demos {
        let first = demo.actions.iter().position(|a| a.controller == climb);
        for (i, s) in demo.states.iter().enumerate() {
            let fresh_here = first.is_none_or(|f| i <= f);
            column.push(if fresh_here {
                BTreeSet::from([(0, vec![robot(s)])])
            } else {
                BTreeSet::new()
            });
        }
    }
    let table = AtomTable::new(&d, &demos, &all, column).unwrap();
    let mut feasibility = Feasibility::default();
    feasibility.add_larger(larger_tasks(&d, 4, 0));
    let refs: Vec<_> = feasibility.states.iter().collect();
    let initial: Vec<BTreeSet<GroundAtom>> = refs
        .iter()
        .map(|s| BTreeSet::from([(0, vec![robot(s)])]))
        .collect();
    feasibility.atoms = state_atoms(&d, &refs, &all, initial).unwrap();
    let goal_of = |pred: usize| all.iter().position(|&p| p == pred);
    let cfg = SelectConfig::default();
    let oracle_set: Vec<usize> = (0..all.len()).collect();
    let mut flagged = oracle_set.clone();
    flagged.push(fresh);
    let plain = score(
        &d,
        &demos,
        &choices,
        &table,
        &oracle_set,
        &goal_of,
        &feasibility,
        &cfg,
    );
    let with_flag = score(
        &d,
        &demos,
        &choices,
        &table,
        &flagged,
        &goal_of,
        &feasibility,
        &cfg,
    );
    assert_eq!(
        plain.stuck, 0.0,
        "the oracle set plans every larger task: {plain:?}"
    );
    assert_eq!(
        with_flag.stuck, 4.0,
        "the flag leaves the second stair out of reach: {with_flag:?}"
    );
    assert_eq!(
        with_flag.missed, plain.missed,
        "the demonstrations alone cannot tell the two sets apart"
    );
}
