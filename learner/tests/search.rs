//! The effect-vector search finds, without being told the vectors, candidates that agree with
//! the excluded Satellites unary predicates on held-out states.

use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{features, groundings};
use ivntr_learner::search::{Candidate, SearchConfig, allowed_rows, search_group};
use ivntr_learner::transitions::Transitions;
use ivntr_planner::demos::Demo;
use ivntr_planner::{OracleSampler, Outcome, Settings, SpecAbstraction, plan};

fn domain(name: &str) -> Domain {
    ivntr_compiler::compile(
        ivntr_domains::find(name).unwrap().source,
        &ivntr_domains::natives(),
    )
    .domain
    .unwrap()
}

fn demos(d: &Domain, n: u64) -> Vec<Demo> {
    let ops = SpecAbstraction::oracle_operators(d);
    (0..n)
        .filter_map(|i| {
            let task = generate_one(d, Dist::Train, 0, i).unwrap();
            let r = plan(
                d,
                &mut SpecAbstraction::new(d),
                &ops,
                &mut OracleSampler::new(d),
                &task,
                &Settings::from_domain(d, 0),
            )
            .unwrap();
            (r.outcome == Outcome::Solved).then_some(Demo {
                task,
                states: r.states,
                actions: r.actions,
            })
        })
        .collect()
}

fn agreement(d: &Domain, c: &Candidate, pred: &str, t: &Transitions) -> f64 {
    let p = d.pred_id(pred).unwrap();
    let mut m = Machine::new(d);
    let (mut same, mut total) = (0usize, 0usize);
    for &i in &t.val {
        for s in [&t.all[i].before, &t.all[i].after] {
            let gs = groundings(&c.group, s);
            let mut rows = Vec::new();
            for g in &gs {
                features(s, g, &mut rows);
            }
            for (g, v) in gs.iter().zip(c.classifier.predict(&rows).unwrap()) {
                total += 1;
                same += (m.predicate(p, g, s).unwrap() == v) as usize;
            }
        }
    }
    same as f64 / total.max(1) as f64
}

#[test]
fn satellites_unary_predicates_are_invented() {
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 60), 0);
    let names: Vec<&str> = d.controllers.iter().map(|c| c.name.as_str()).collect();
    for (ty, preds) in [
        ("satellite", &["IsCalibrated"][..]),
        ("object", &["HasChemX", "HasChemY"][..]),
    ] {
        let group = Group {
            types: vec![d.type_id(ty).unwrap()],
            binding: vec![0],
        };
        let allowed = allowed_rows(&d, &t, &group);
        eprintln!(
            "{ty}: rows allowed {:?}",
            names
                .iter()
                .zip(&allowed)
                .filter(|(_, a)| **a)
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
        );
        let pool = search_group(&d, &t, &group, &SearchConfig::default()).unwrap();
        for c in &pool {
            let v: Vec<String> = names
                .iter()
                .zip(&c.vector)
                .filter(|(_, e)| **e != ivntr_learner::labels::Effect::None)
                .map(|(n, e)| format!("{n}:{e:?}"))
                .collect();
            eprintln!(
                "  {:?} guidance {:.3} loss {:.3} accepted {}",
                v,
                c.guidance.iter().sum::<f64>(),
                c.classifier.val_loss,
                c.accepted
            );
        }
        for pred in preds {
            let best = pool
                .iter()
                .filter(|c| c.accepted)
                .map(|c| agreement(&d, c, pred, &t))
                .fold(0.0, f64::max);
            eprintln!("{ty}: best accepted match for {pred}: {:.2}%", 100.0 * best);
            assert!(best >= 0.99, "{pred}: {best}");
        }
    }
}
