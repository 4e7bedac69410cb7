//! Predicate selection by the planning objective: from the oracle predicates offered as
//! candidates, hill climbing finds a set under which A* + LM-cut finds every demonstration's
//! skeleton, far below the score of the given predicates alone.

mod common;
use common::{demos, domain};
use ivntr_compiler::Role;
use ivntr_learner::feasibility::Feasibility;
use ivntr_learner::selection::{
    AtomTable, Choice, SelectConfig, UPPER_BOUND, given_predicates, score, select,
};

fn check(name: &str, n: u64) {
    let d = domain(name);
    let demos = demos(&d, n);
    let given = given_predicates(&d);
    let oracle: Vec<usize> = (0..d.predicates.len())
        .filter(|&p| d.predicates[p].role == Role::Oracle)
        .collect();
    // Offer the oracle predicates as if they were the pool.
    let all: Vec<usize> = given.iter().chain(&oracle).copied().collect();
    let choices: Vec<Choice> = all
        .iter()
        .map(|&p| Choice {
            name: d.predicates[p].name.clone(),
            types: d.predicates[p].params.iter().map(|(_, t)| *t).collect(),
            effects: None,
        })
        .collect();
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
