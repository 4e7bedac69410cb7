//! Oracle demonstrations and agreement with an oracle predicate, for the learner's tests.
#![allow(dead_code)]

use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::Domain;
use ivntr_learner::classifier::Classifier;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Encoder, groundings};
use ivntr_learner::transitions::Transitions;
use ivntr_planner::demos::Demo;

pub fn domain(name: &str) -> Domain {
    ivntr_domains::compile_bundled(name).expect("a bundled domain that compiles")
}

/// The example domain `examples/{name}.ivn`, compiled.
pub fn example(name: &str) -> Domain {
    let path = format!("{}/../examples/{name}.ivn", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap();
    ivntr_compiler::compile(&text, &ivntr_domains::natives())
        .domain
        .unwrap()
}

/// Oracle demonstrations on train tasks `0..n` of seed 0: the solved ones, as `ivntr demos`
/// collects them (planned, executed, goal checked).
pub fn demos(d: &Domain, n: u64) -> Vec<Demo> {
    ivntr_planner::demos::oracle_demos(d, n, 0)
        .unwrap()
        .into_demos()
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

/// The given predicates (selection's start) followed by the oracle ones, by spec id: the
/// oracle abstraction offered to selection as if it were the pool.
pub fn given_then_oracle(d: &Domain) -> Vec<usize> {
    let given = ivntr_learner::selection::given_predicates(d);
    let oracle =
        (0..d.predicates.len()).filter(|&p| d.predicates[p].role == ivntr_compiler::Role::Oracle);
    given.into_iter().chain(oracle).collect()
}

/// The spec predicates `preds`, offered to selection as if they were the pool.
pub fn spec_choices(d: &Domain, preds: &[usize]) -> Vec<ivntr_learner::selection::Choice> {
    preds
        .iter()
        .map(|&p| ivntr_learner::selection::Choice {
            name: d.predicates[p].name.clone(),
            types: d.predicates[p].params.iter().map(|(_, t)| *t).collect(),
            effects: None,
        })
        .collect()
}

/// A parameter regressor per controller, trained with `cfg` on the demonstrations' steps (as
/// the learner trains them before selection).
pub fn regressors(
    d: &Domain,
    demos: &[Demo],
    cfg: &ivntr_learner::training::TrainConfig,
) -> Vec<Option<ivntr_learner::samplers::GaussianSampler>> {
    (0..d.controllers.len())
        .map(|c| {
            let steps: Vec<ivntr_learner::samplers::SamplerStep> = demos
                .iter()
                .flat_map(|demo| {
                    demo.actions
                        .iter()
                        .enumerate()
                        .filter(move |(_, a)| a.controller == c)
                        .map(move |(i, a)| {
                            (&demo.states[i], a.objects.as_slice(), a.params.as_slice())
                        })
                })
                .collect();
            ivntr_learner::samplers::GaussianSampler::train(d, c, &steps, cfg, c as u64, true)
                .unwrap()
        })
        .collect()
}
