//! A classifier trained on the supervision of an oracle predicate's true effect vector recovers
//! that predicate on held-out states (≥ 99% of groundings).

mod common;
use common::{agreement, demos, domain};
use ivntr_compiler::ir::Domain;
use ivntr_learner::classifier::{Classifier, TrainConfig};
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Effect, Supervision};
use ivntr_learner::transitions::Transitions;

/// The effect vector of an oracle predicate, read off the oracle operators.
fn oracle_vector(d: &Domain, pred: &str) -> Vec<Effect> {
    let p = d.pred_id(pred).unwrap();
    (0..d.controllers.len())
        .map(|c| {
            let ops: Vec<_> = d.operators.iter().filter(|o| o.controller == c).collect();
            if ops.iter().any(|o| o.add.iter().any(|a| a.pred == p)) {
                Effect::Add
            } else if ops.iter().any(|o| o.del.iter().any(|a| a.pred == p)) {
                Effect::Del
            } else {
                Effect::None
            }
        })
        .collect()
}

fn learn(d: &Domain, t: &Transitions, group: Group, pred: &str) -> f64 {
    let v = oracle_vector(d, pred);
    let train = Supervision::build(d, &group, &v, &t.all, &t.train);
    let val = Supervision::build(d, &group, &v, &t.all, &t.val);
    assert!(train.ones() > 0 && train.zeros() > 0);
    let cfg = if group.types.len() == 2 {
        TrainConfig {
            hidden: 64,
            steps: 800,
            ..TrainConfig::default()
        }
    } else {
        TrainConfig::default()
    };
    let c = Classifier::train(&train, &val, &cfg).unwrap();
    assert!(c.val_loss.is_finite());
    agreement(d, &group, pred, &c, t)
}

/// `(predicate, argument types, binding)` of every predicate the learner must invent.
fn check(name: &str, n_demos: u64, cases: &[(&str, &[&str], &[usize])]) {
    let d = domain(name);
    let t = Transitions::from_demos(&demos(&d, n_demos), 0);
    let mut failures = Vec::new();
    for (pred, types, binding) in cases {
        let group = Group {
            types: types.iter().map(|t| d.type_id(t).unwrap()).collect(),
            binding: binding.to_vec(),
        };
        let a = learn(&d, &t, group, pred);
        eprintln!(
            "{name}: {pred}{types:?} binding {binding:?}: agreement {:.2}%",
            100.0 * a
        );
        if a < 0.99 {
            failures.push(format!("{pred}: {a:.4}"));
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}

#[test]
fn satellites_excluded_predicates_are_recovered_from_their_effect_vectors() {
    check(
        "satellites",
        60,
        &[
            ("Sees", &["satellite", "object"], &[0, 0]),
            ("IsCalibrated", &["satellite"], &[0]),
            ("HasChemX", &["object"], &[0]),
            ("HasChemY", &["object"], &[0]),
        ],
    );
}

#[test]
fn blocks_excluded_predicates_are_recovered_from_their_effect_vectors() {
    check(
        "blocks",
        25,
        &[
            ("OnTable", &["block"], &[0]),
            ("GripperOpen", &["robot"], &[0]),
            ("Holding", &["robot", "block"], &[0, 0]),
        ],
    );
}

#[test]
fn training_is_deterministic_per_seed() {
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 10), 1);
    let group = Group {
        types: vec![d.type_id("satellite").unwrap()],
        binding: vec![0],
    };
    let v = oracle_vector(&d, "IsCalibrated");
    let (tr, va) = (
        Supervision::build(&d, &group, &v, &t.all, &t.train),
        Supervision::build(&d, &group, &v, &t.all, &t.val),
    );
    let cfg = TrainConfig {
        steps: 50,
        ..TrainConfig::default()
    };
    let a = Classifier::train(&tr, &va, &cfg).unwrap();
    let b = Classifier::train(&tr, &va, &cfg).unwrap();
    assert_eq!(a.val_loss.to_bits(), b.val_loss.to_bits());
    let w = |c: &Classifier| {
        c.layers[0]
            .0
            .flatten_all()
            .unwrap()
            .to_vec1::<f32>()
            .unwrap()
    };
    assert_eq!(w(&a), w(&b));
    let c = Classifier::train(&tr, &va, &TrainConfig { seed: 1, ..cfg }).unwrap();
    assert_ne!(w(&a), w(&c));
}
