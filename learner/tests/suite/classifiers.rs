//! A classifier trained on the supervision of an oracle predicate's true effect vector recovers
//! that predicate on held-out states (≥ 99% of groundings).

use crate::common::{agreement, demos, domain};
use ivntr_compiler::ir::Domain;
use ivntr_learner::classifier::Classifier;
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Labels, oracle_vector};
use ivntr_learner::search::{GroupData, SearchConfig};
use ivntr_learner::training::{Job, TrainConfig, train_stack};
use ivntr_learner::transitions::Transitions;

fn learn(d: &Domain, t: &Transitions, group: Group, pred: &str) -> f64 {
    let v = oracle_vector(d, d.pred_id(pred).unwrap());
    let data =
        GroupData::new(d, t, &group, &SearchConfig::default()).expect("the group's data builds");
    let job = Job {
        train: Labels::new(&data.train, &v),
        val: Labels::new(&data.val, &v),
        seed: 0,
    };
    assert!(!job.train.one.is_empty());
    let cfg = if group.types.len() == 2 {
        TrainConfig {
            hidden: 64,
            steps: 3000,
            ..TrainConfig::default()
        }
    } else {
        TrainConfig::default()
    };
    let start = std::time::Instant::now();
    let c = train_stack(&data.train, &data.val, &data.normaliser, &[job], &cfg)
        .unwrap()
        .remove(0);
    eprintln!("  trained in {:.2} s", start.elapsed().as_secs_f64());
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
        150,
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

fn weights(c: &Classifier) -> Vec<f32> {
    c.layers
        .iter()
        .flat_map(|(w, b)| {
            let mut v = w.flatten_all().unwrap().to_vec1::<f32>().unwrap();
            v.extend(b.to_vec1::<f32>().unwrap());
            v
        })
        .collect()
}

#[test]
fn training_is_deterministic_per_seed_and_independent_of_the_stack() {
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 10), 1);
    let group = Group {
        types: vec![d.type_id("satellite").unwrap()],
        binding: vec![0],
    };
    let data =
        GroupData::new(&d, &t, &group, &SearchConfig::default()).expect("the group's data builds");
    let job = |pred: &str, seed: u64| {
        let v = oracle_vector(&d, d.pred_id(pred).unwrap());
        Job {
            train: Labels::new(&data.train, &v),
            val: Labels::new(&data.val, &v),
            seed,
        }
    };
    let cfg = TrainConfig {
        steps: 50,
        ..TrainConfig::default()
    };
    let train =
        |jobs: &[Job]| train_stack(&data.train, &data.val, &data.normaliser, jobs, &cfg).unwrap();
    let a = train(&[job("IsCalibrated", 0)]).remove(0);
    let b = train(&[job("IsCalibrated", 0)]).remove(0);
    assert_eq!(a.val_loss.to_bits(), b.val_loss.to_bits());
    assert_eq!(weights(&a), weights(&b));
    let c = train(&[job("IsCalibrated", 1)]).remove(0);
    assert_ne!(weights(&a), weights(&c));
    // Stacked with other networks, a job trains to the same weights as alone.
    let stack = train(&[job("ViewClear", 5), job("IsCalibrated", 0), job("Sees", 3)]);
    assert_eq!(weights(&stack[1]), weights(&a));
    assert_eq!(stack[1].val_loss.to_bits(), a.val_loss.to_bits());
}
