//! Rehearsal: the chosen set's skeletons for the larger tasks refined in the simulator, so
//! that a proxy that held on every demonstration is caught where a longer plan breaks it.

use crate::common::{demos, domain, given_then_oracle, regressors, spec_choices};
use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_learner::feasibility::Feasibility;
use ivntr_learner::larger::larger_tasks;
use ivntr_learner::operators::GroundAtom;
use ivntr_learner::rehearsal::rehearse;
use ivntr_learner::samplers::GaussianSampler;
use ivntr_learner::selection::{
    AtomTable, Choice, SelectConfig, operators_for, score, state_atoms,
};
use ivntr_learner::training::TrainConfig;
use std::collections::BTreeSet;

/// The proxy (pool index 0) in a state: (r, s) for every stair s while robot r can reach
/// every stair.
fn reaches_all(d: &Domain, s: &State) -> BTreeSet<GroundAtom> {
    let [robot, stair] = ["robot", "stair"].map(|n| d.type_id(n).unwrap());
    let reachable = d.pred_id("Reachable").unwrap();
    let mut machine = Machine::new(d);
    let mut atoms = BTreeSet::new();
    for &r in &s.objects.by_type[robot] {
        let stairs = &s.objects.by_type[stair];
        if stairs
            .iter()
            .all(|&st| machine.predicate(reachable, &[r, st], s).unwrap())
        {
            for &st in stairs {
                atoms.insert((0, vec![r, st]));
            }
        }
    }
    atoms
}

/// Climb-Measure's oracle set, and beside it the same set with `Reachable(r, s)` replaced by
/// a proxy, "the robot reaches every stair", for every stair: on the demonstrations (at most
/// one stair) the two are the same atoms, so selection's demonstration terms cannot tell them
/// apart, and both sets plan the larger tasks (two stairs). Refined, the proxy set's move to a
/// stair does not give what its operator promises where a second stair stands elsewhere, as
/// Climb-Transport's selected quantified predicates did not: the rehearsal counts larger tasks
/// stuck for the proxy set, and fewer for the oracle set.
#[test]
fn a_rehearsal_charges_a_proxy_that_a_second_stair_breaks() {
    let d = domain("climb-measure");
    let demos = demos(&d, 40);
    let all = given_then_oracle(&d);
    let mut choices = spec_choices(&d, &all);
    let [robot_t, stair_t] = ["robot", "stair"].map(|n| d.type_id(n).unwrap());
    choices.push(Choice {
        name: "ReachesAll".into(),
        types: vec![robot_t, stair_t],
        effects: None,
    });
    let proxy = all.len();
    let reach = all
        .iter()
        .position(|&p| p == d.pred_id("Reachable").unwrap())
        .unwrap();
    let demo_column: Vec<BTreeSet<GroundAtom>> = demos
        .iter()
        .flat_map(|demo| demo.states.iter())
        .map(|s| reaches_all(&d, s))
        .collect();
    let table = AtomTable::new(&d, &demos, &all, demo_column).unwrap();

    let mut feasibility = Feasibility::default();
    feasibility.add_larger(larger_tasks(&d, 4, 0));
    let refs: Vec<&State> = feasibility.states.iter().collect();
    let pool: Vec<_> = refs.iter().map(|s| reaches_all(&d, s)).collect();
    feasibility.atoms = state_atoms(&d, &refs, &all, pool).unwrap();

    let goal_of = |pred: usize| all.iter().position(|&p| p == pred);
    let cfg = SelectConfig::default();
    let oracle_set: Vec<usize> = (0..all.len()).collect();
    let proxy_set: Vec<usize> = (0..all.len())
        .filter(|&c| c != reach)
        .chain([proxy])
        .collect();
    let judge = |set: &[usize], f: &Feasibility| {
        score(&d, &demos, &choices, &table, set, &goal_of, f, &cfg)
    };
    let (oracle_before, proxy_before) = (
        judge(&oracle_set, &feasibility),
        judge(&proxy_set, &feasibility),
    );
    assert_eq!(
        oracle_before.missed, proxy_before.missed,
        "the demonstrations alone cannot tell the two sets apart"
    );
    assert_eq!(
        proxy_before.stuck, 0.0,
        "the proxy set plans the larger tasks"
    );

    let trained = regressors(
        &d,
        &demos,
        &TrainConfig {
            hidden: 64,
            steps: 2000,
            batch_zero: 256,
            ..TrainConfig::default()
        },
    );
    let proposers: Vec<Option<&GaussianSampler>> = trained.iter().map(Option::as_ref).collect();
    let (ops, _) = operators_for(&d, &demos, &choices, &table, &proxy_set, cfg.operators);
    let rehearsed = |f: &mut Feasibility| {
        let mut evaluate = |states: &[&State]| {
            let pool: Vec<_> = states.iter().map(|s| reaches_all(&d, s)).collect();
            Ok(state_atoms(&d, states, &all, pool).unwrap())
        };
        rehearse(
            &d,
            &ops,
            &choices,
            &proxy_set,
            &goal_of,
            f,
            &proposers,
            &mut evaluate,
            &cfg,
            0,
        )
        .unwrap()
    };
    let mut again = feasibility.clone();
    let steps = rehearsed(&mut feasibility);
    assert!(steps > 0, "the rehearsal tried no step");
    assert_eq!(feasibility.trials.len(), steps);
    assert_eq!(feasibility.atoms.len(), feasibility.states.len());
    assert!(
        feasibility.trials.iter().any(|t| !t.afters.is_empty()),
        "no rehearsed step ran"
    );
    assert_eq!(
        rehearsed(&mut again),
        steps,
        "the same steps from the same seed"
    );
    assert_eq!(again.states, feasibility.states, "deterministic per seed");
    assert_eq!(again.trials, feasibility.trials);

    let (oracle_after, proxy_after) = (
        judge(&oracle_set, &feasibility),
        judge(&proxy_set, &feasibility),
    );
    assert!(
        proxy_after.stuck > proxy_before.stuck && oracle_after.stuck < proxy_after.stuck,
        "the rehearsal charges the proxy set, and the oracle set less: proxy stuck {} → {}, \
         oracle {} → {}",
        proxy_before.stuck,
        proxy_after.stuck,
        oracle_before.stuck,
        oracle_after.stuck
    );
}
