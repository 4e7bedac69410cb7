//! Advice on hand-made atoms: an operator whose preconditions never held together where it was
//! demonstrated is flagged; one whose preconditions held is not.

use crate::common::{demos, domain};
use ivntr_compiler::ir::LiftedAtom;
use ivntr_learner::advice::{Advice, advise};
use ivntr_planner::LiftedOperator;
use std::collections::BTreeSet;

#[test]
fn preconditions_that_never_held_together_are_flagged() {
    let d = domain("satellites");
    let ds = demos(&d, 30);
    let calibrate = d
        .controllers
        .iter()
        .position(|c| c.name == "Calibrate")
        .unwrap();
    let op = |pre: Vec<LiftedAtom>| LiftedOperator {
        name: "Op0_Calibrate".into(),
        controller: calibrate,
        vars: d.controllers[calibrate].args.clone(),
        pre,
        distinct: Vec::new(),
        add: vec![LiftedAtom {
            pred: 0,
            args: vec![0],
        }],
        del: Vec::new(),
    };
    // Predicate 1 holds of the satellite in every state, predicate 2 in none.
    // Per demonstration, per state, the atoms (predicate, arguments) that hold.
    type Atoms = BTreeSet<(usize, Vec<u32>)>;
    let atoms: Vec<Vec<Atoms>> = ds
        .iter()
        .map(|demo| {
            demo.states
                .iter()
                .map(|s| {
                    s.objects
                        .by_type
                        .get(d.type_id("satellite").unwrap())
                        .into_iter()
                        .flatten()
                        .map(|&o| (1usize, vec![o]))
                        .collect()
                })
                .collect()
        })
        .collect();
    let names = vec!["A".to_string(), "B".into(), "C".into()];
    let held = op(vec![LiftedAtom {
        pred: 1,
        args: vec![0],
    }]);
    let never = op(vec![
        LiftedAtom {
            pred: 1,
            args: vec![0],
        },
        LiftedAtom {
            pred: 2,
            args: vec![0],
        },
    ]);
    let flagged = |o: LiftedOperator| {
        advise(&d, &ds, &names, &[o], &atoms)
            .into_iter()
            .filter(|a| matches!(a, Advice::PreconditionsRarelyHeld { .. }))
            .collect::<Vec<_>>()
    };
    assert!(flagged(held).is_empty());
    let f = flagged(never);
    assert_eq!(f.len(), 1, "{f:?}");
    let Advice::PreconditionsRarelyHeld { held, steps, .. } = &f[0] else {
        unreachable!()
    };
    assert_eq!(*held, 0);
    assert!(*steps >= 30, "every demonstration calibrates");
}
