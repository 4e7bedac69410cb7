//! Oracle demonstrations and agreement with an oracle predicate, for the learner's tests.
#![allow(dead_code)]

use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_learner::classifier::Classifier;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Encoder, groundings};
use ivntr_learner::transitions::Transitions;
use ivntr_planner::demos::Demo;
use ivntr_planner::{OracleSampler, Outcome, Settings, SpecAbstraction, plan};

pub fn domain(name: &str) -> Domain {
    ivntr_compiler::compile(
        ivntr_domains::find(name).unwrap().source,
        &ivntr_domains::natives(),
    )
    .domain
    .unwrap()
}

/// Oracle demonstrations on train tasks `0..n` of seed 0.
pub fn demos(d: &Domain, n: u64) -> Vec<Demo> {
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

/// Agreement of a classifier of `group` with an oracle predicate on every grounding of the
/// held-out transitions' states.
pub fn agreement(d: &Domain, group: &Group, pred: &str, c: &Classifier, t: &Transitions) -> f64 {
    let p = d.pred_id(pred).unwrap();
    let mut m = Machine::new(d);
    let encoder = Encoder::new(d, group);
    let (mut same, mut total) = (0usize, 0usize);
    for &i in &t.val {
        for s in [&t.all[i].before, &t.all[i].after] {
            let gs = groundings(group, s);
            let mut rows = Vec::new();
            for g in &gs {
                encoder.encode(s, g, &mut rows);
            }
            for (g, v) in gs.iter().zip(c.predict(&rows).unwrap()) {
                total += 1;
                same += (m.predicate(p, g, s).unwrap() == v) as usize;
            }
        }
    }
    same as f64 / total.max(1) as f64
}
