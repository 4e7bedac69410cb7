//! Operators learned from the oracle predicates' truth values on demonstrations match the
//! oracle operators: the same effects, and preconditions that include the oracle's.

use crate::common::{demos, domain};
use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::state::State;
use ivntr_learner::labels::Effect;
use ivntr_learner::operators::{AtomStep, GroundAtom, OperatorPredicate, learn_operators};
use ivntr_learner::transitions::Transitions;
use std::collections::BTreeSet;

fn atoms(d: &Domain, m: &mut Machine, s: &State) -> BTreeSet<GroundAtom> {
    let mut out = BTreeSet::new();
    for (p, pred) in d.predicates.iter().enumerate() {
        let mut tuples: Vec<Vec<u32>> = vec![Vec::new()];
        for (_, t) in &pred.params {
            let objs = s.objects.by_type[*t].clone();
            tuples = tuples
                .into_iter()
                .flat_map(|pre| {
                    objs.iter().map(move |&o| {
                        let mut v = pre.clone();
                        v.push(o);
                        v
                    })
                })
                .collect();
        }
        for args in tuples {
            if m.predicate(p, &args, s).unwrap() {
                out.insert((p, args));
            }
        }
    }
    out
}

fn set(v: &[LiftedAtom]) -> BTreeSet<(usize, Vec<usize>)> {
    v.iter().map(|a| (a.pred, a.args.clone())).collect()
}

fn check(name: &str, n: u64) {
    let d = domain(name);
    let t = Transitions::from_demos(&demos(&d, n), 0);
    let mut m = Machine::new(&d);
    let tables: Vec<(BTreeSet<GroundAtom>, BTreeSet<GroundAtom>)> = t
        .all
        .iter()
        .map(|tr| (atoms(&d, &mut m, &tr.before), atoms(&d, &mut m, &tr.after)))
        .collect();
    let steps: Vec<AtomStep> = t
        .all
        .iter()
        .zip(&tables)
        .map(|(tr, (b, a))| AtomStep {
            controller: tr.controller,
            objects: &tr.objects,
            before: b,
            after: a,
        })
        .collect();
    // Every predicate's effects read off the data.
    let preds: Vec<OperatorPredicate> = d
        .predicates
        .iter()
        .map(|p| OperatorPredicate {
            types: p.params.iter().map(|(_, t)| *t).collect(),
            effects: None,
        })
        .collect();
    let learned = learn_operators(&d, &preds, &steps);
    for op in &d.operators {
        let ours: Vec<_> = learned
            .iter()
            .filter(|l| l.controller == op.controller)
            .collect();
        if d.operators
            .iter()
            .filter(|o| o.controller == op.controller)
            .count()
            > 1
        {
            continue; // several oracle operators share the controller (Satellites' Use*)
        }
        assert_eq!(ours.len(), 1, "{}", op.name);
        let ours = ours[0];
        let k = d.controllers[op.controller].args.len();
        let within = |v: &[LiftedAtom]| -> BTreeSet<(usize, Vec<usize>)> {
            set(v)
                .into_iter()
                .filter(|(_, a)| a.iter().all(|&i| i < k))
                .collect()
        };
        assert_eq!(set(&ours.add), within(&op.add), "{}: add", op.name);
        assert_eq!(set(&ours.del), within(&op.del), "{}: del", op.name);
        let pre = set(&ours.pre);
        for a in within(&op.pre) {
            assert!(
                pre.contains(&a),
                "{}: oracle precondition {a:?} missing",
                op.name
            );
        }
    }
    // Given vectors instead: an oracle predicate's add rows bind through its binding.
    if let Some(sees) = d.pred_id("Sees") {
        let mut preds = preds.clone();
        let mut v = vec![Effect::None; d.controllers.len()];
        for op in &d.operators {
            if op.add.iter().any(|a| a.pred == sees) {
                v[op.controller] = Effect::Add;
            }
            if op.del.iter().any(|a| a.pred == sees) {
                v[op.controller] = Effect::Del;
            }
        }
        preds[sees].effects = Some((v, vec![0, 0]));
        let with = learn_operators(&d, &preds, &steps);
        let move_to = d
            .controllers
            .iter()
            .position(|c| c.name == "MoveTo")
            .unwrap();
        let op = with.iter().find(|o| o.controller == move_to).unwrap();
        assert!(set(&op.add).contains(&(sees, vec![0, 1])));
    }
}

#[test]
fn satellites_operators_match_the_oracle() {
    check("satellites", 40);
}

#[test]
fn blocks_operators_match_the_oracle() {
    check("blocks", 40);
}
