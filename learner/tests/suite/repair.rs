//! Repair's decisions ([`ivntr_learner::repair::repair`]): which predicate is blamed, what is
//! banned with it, where the climb starts again, and which model is kept. The planning is a
//! stand-in here (what each set "solves" is a rule of the test), so that every branch is
//! reached; `check` itself is the learned planner, exercised by every learning test of a
//! domain with larger tasks.

use ivntr_learner::classifier::Error;
use ivntr_learner::model::{Model, Source};
use ivntr_learner::pool::{Invented, Pool};
use ivntr_learner::repair::{Candidate, Check, ROUNDS, Round, repair};
use ivntr_learner::selection::{Score, Step};
use ivntr_learner::variants::Form;
use std::collections::BTreeMap;

/// One given predicate (choice 0), then pool candidates P0..P4 (choices 1..=5) on bases
/// 0, 0, 1, 2, 3: P0 and P1 share a classifier, as a predicate and its negation do.
const GIVEN: usize = 1;
const BASES: [usize; 5] = [0, 0, 1, 2, 3];
const TASKS: usize = 10;

fn pool() -> Pool {
    Pool {
        predicates: BASES
            .iter()
            .enumerate()
            .map(|(i, &base)| Invented {
                name: format!("P{i}"),
                base,
                form: Form::BASIC,
                types: Vec::new(),
                binding: Vec::new(),
                vector: Vec::new(),
                guidance: 0.0,
                agreement: None,
            })
            .collect(),
        ..Pool::default()
    }
}

fn model_of(chosen: &[usize], climb: Vec<Step>) -> Model {
    Model {
        predicates: chosen
            .iter()
            .map(|&c| {
                let source = if c < GIVEN {
                    Source::Spec(c)
                } else {
                    Source::Invented(c - GIVEN)
                };
                (source, format!("C{c}"), Vec::new())
            })
            .collect(),
        operators: Vec::new(),
        samplers: Vec::new(),
        pool: pool(),
        selection: (Score::default(), climb),
        ablations: Default::default(),
        rehearsed: false,
        excluded: Vec::new(),
        repaired: Vec::new(),
    }
}

/// The choices of a model, from its predicates' sources.
fn chosen_of(m: &Model) -> Vec<usize> {
    m.predicates
        .iter()
        .map(|(s, _, _)| match s {
            Source::Spec(p) => *p,
            Source::Invented(i) => GIVEN + i,
        })
        .collect()
}

/// What a set solves of the larger tasks, and how often each choice in it broke.
type Rule = dyn Fn(&[usize]) -> (usize, Vec<(usize, u64)>);

/// The kept set, the blamed names it was climbed without, the rounds, and each climb's start
/// set and banned choices.
type Repairs = (
    Vec<usize>,
    Vec<String>,
    Vec<Round>,
    Vec<(Vec<usize>, Vec<usize>)>,
);

/// Runs repair from `first` with a stand-in planner (`rule`: the set → solved tasks and the
/// breaks by choice) and a stand-in climb that adds the first of `offers` neither in the start
/// set nor banned. Returns what was kept, the rounds, and every climb's (start, banned).
fn run(first: &[usize], offers: &[usize], rule: &Rule) -> Repairs {
    let mut climbs = Vec::new();
    let mut check = |m: Model| -> Result<(Check, Model), Error> {
        let chosen = chosen_of(&m);
        let (solved, breaks) = rule(&chosen);
        let mut broken = BTreeMap::new();
        for (c, n) in breaks {
            // Keyed by the model's predicate index, as the planner counts.
            if let Some(p) = chosen.iter().position(|&x| x == c) {
                broken.insert(p, n);
            }
        }
        Ok((Check { solved, broken }, m))
    };
    let mut climb = |start: &[usize], banned: &[usize]| {
        climbs.push((start.to_vec(), banned.to_vec()));
        let mut set = start.to_vec();
        let mut steps = Vec::new();
        if let Some(&c) = offers
            .iter()
            .find(|c| !start.contains(c) && !banned.contains(c))
        {
            set.push(c);
            steps.push(Step {
                added: c,
                score: Score::default(),
            });
        }
        (set, Score::default(), steps)
    };
    let mut assemble =
        |chosen: &[usize], _: Score, climb: Vec<Step>| Ok((model_of(chosen, climb), Vec::new()));
    let first_steps = first[GIVEN..]
        .iter()
        .map(|&c| Step {
            added: c,
            score: Score::default(),
        })
        .collect();
    let repaired = repair(
        TASKS,
        Candidate {
            chosen: first.to_vec(),
            model: model_of(first, first_steps),
            advice: Vec::new(),
        },
        GIVEN,
        &mut check,
        &mut climb,
        &mut assemble,
    )
    .unwrap();
    assert_eq!(repaired.kept.chosen, chosen_of(&repaired.kept.model));
    (
        repaired.kept.chosen,
        repaired.banned,
        repaired.rounds,
        climbs,
    )
}

#[test]
fn a_model_that_solves_every_larger_task_is_kept_without_a_climb() {
    let (kept, banned, rounds, climbs) = run(&[0, 1, 3], &[4], &|_| (TASKS, vec![(1, 5)]));
    assert_eq!(kept, vec![0, 1, 3]);
    assert!(banned.is_empty() && climbs.is_empty());
    assert_eq!(
        rounds,
        vec![Round {
            tasks: TASKS,
            solved: TASKS,
            blamed: None
        }]
    );
}

#[test]
fn the_most_broken_predicate_is_banned_with_every_candidate_on_its_classifier() {
    // P0 (choice 1) breaks most; any set holding a candidate on base 0 solves 2, any other 10.
    let rule = |set: &[usize]| {
        if set.iter().any(|&c| c == 1 || c == 2) {
            (2, vec![(1, 40), (3, 7), (2, 40)])
        } else {
            (TASKS, Vec::new())
        }
    };
    // The climb would take P1 (choice 2, the same classifier as P0) first if it could.
    let (kept, banned, rounds, climbs) = run(&[0, 1, 3], &[2, 4], &rule);
    assert_eq!(climbs.len(), 1);
    assert_eq!(
        climbs[0],
        (vec![0, 3], vec![1, 2]),
        "start without P0, P0 and P1 banned"
    );
    assert_eq!(kept, vec![0, 3, 4]);
    assert_eq!(banned, vec!["C1".to_string()]);
    assert_eq!(rounds.len(), 2);
    assert_eq!(rounds[0].blamed, Some(("C1".into(), 2)));
    assert_eq!((rounds[1].solved, &rounds[1].blamed), (TASKS, &None));
}

#[test]
fn a_repair_that_solves_no_more_is_not_kept_and_the_rounds_are_bounded() {
    // Every set solves 3 and its last invented predicate breaks: each round bans one more
    // base, none gains, the climb's own set is kept.
    let rule = |set: &[usize]| (3, vec![(*set.last().unwrap(), 9)]);
    let (kept, banned, rounds, climbs) = run(&[0, 1], &[3, 4, 5, 2], &rule);
    assert_eq!(kept, vec![0, 1]);
    assert!(
        banned.is_empty(),
        "the kept set was climbed without nothing"
    );
    assert_eq!(climbs.len(), ROUNDS);
    assert_eq!(rounds.len(), ROUNDS + 1);
    assert!(rounds[..ROUNDS].iter().all(|r| r.blamed.is_some()));
    assert_eq!(rounds[ROUNDS].blamed, None);
}

#[test]
fn a_given_predicate_is_never_blamed() {
    // Only the given predicate breaks: nothing to ban, no climb.
    let (kept, _, rounds, climbs) = run(&[0, 3], &[4], &|_| (1, vec![(0, 99)]));
    assert_eq!(kept, vec![0, 3]);
    assert!(climbs.is_empty());
    assert_eq!(rounds.len(), 1);
}

#[test]
fn the_best_of_later_rounds_is_kept_with_what_its_climbs_banned() {
    // Round 1 (without base 1) solves 6, round 2 (also without base 2) solves 4.
    let rule = |set: &[usize]| {
        if set.contains(&3) {
            (2, vec![(3, 10)])
        } else if set.contains(&4) {
            (6, vec![(4, 10)])
        } else {
            (4, vec![(5, 10)])
        }
    };
    let (kept, banned, rounds, _) = run(&[0, 3], &[4, 5], &rule);
    assert_eq!(kept, vec![0, 4]);
    assert_eq!(banned, vec!["C3".to_string()]);
    assert_eq!(
        rounds.iter().map(|r| r.solved).collect::<Vec<_>>(),
        vec![2, 6, 4, 4]
    );
}
