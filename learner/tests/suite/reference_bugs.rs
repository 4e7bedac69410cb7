//! The eight bugs a later re-implementation found in the reference fork (each changed its
//! results; `shared/reference/unipred.md`), and a test for each counterpart here where one
//! applies:
//!
//! 1. last weights instead of the best validation ones → [`best_validation_weights_are_kept`];
//! 2. `equiv_effect` counted atoms that did not change → [`unchanged_atoms_are_no_effect`];
//! 3. an unseeded reshuffle → [`the_split_is_seeded_and_by_demonstration`];
//! 4. one torch thread per core: not applicable (training threads are ours, and results do not
//!    depend on their number: `training_is_deterministic_per_seed_and_independent_of_the_stack`
//!    in `classifiers.rs`, `same_seed_same_model_bytes_busy_or_idle_at_any_thread_count` at the
//!    root);
//! 5. Fast Downward's plan file in a shared directory: one directory per call, tested with the
//!    real planner in `tests/external_planners.rs`
//!    (`concurrent_fast_downward_calls_do_not_share_files`);
//! 6. object ids reaching samplers unclamped → [`inputs_beyond_the_training_range_are_clamped`];
//! 7. the planning-effort score skipped the last demonstration →
//!    [`selection_scores_every_demonstration`];
//! 8. a cap on accepted vectors kept a useless one → [`every_accepted_vector_of_a_group_is_kept`].

use crate::common::{demos, domain};
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Effect, Labels, oracle_vector};
use ivntr_learner::pairs::Normaliser;
use ivntr_learner::pool::{InventConfig, invent};
use ivntr_learner::search::{GroupData, SearchConfig};
use ivntr_learner::selection::{AtomTable, SelectConfig, given_predicates, score};
use ivntr_learner::training::{Job, TrainConfig, train_stack};
use ivntr_learner::transitions::Transitions;
use ivntr_learner::variants::distil;

#[test]
fn best_validation_weights_are_kept() {
    // The same seed trains along the same trajectory; with the best weights kept, a longer run
    // can only find an equal or lower validation loss. Returning the last weights (the
    // reference's bug) would let it rise as the network overfits.
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 30), 0);
    let group = Group {
        types: vec![d.type_id("satellite").unwrap()],
        binding: vec![0],
    };
    // A vector the data cannot support, so training overfits and the validation loss moves.
    let mut v = oracle_vector(&d, d.pred_id("HasCamera").unwrap());
    v[0] = Effect::Add;
    let data =
        GroupData::new(&d, &t, &group, &SearchConfig::default()).expect("the group's data builds");
    let job = || Job {
        train: Labels::new(&data.train, &v),
        val: Labels::new(&data.val, &v),
        seed: 7,
    };
    let mut last = f32::INFINITY;
    for steps in [50, 150, 400, 1000] {
        let cfg = TrainConfig {
            steps,
            ..TrainConfig::default()
        };
        let c = train_stack(&data.train, &data.val, &data.normaliser, &[job()], &cfg)
            .unwrap()
            .remove(0);
        assert!(
            c.val_loss <= last,
            "{steps} steps: validation loss {} above the {last} of a shorter run",
            c.val_loss
        );
        last = c.val_loss;
    }
}

#[test]
fn unchanged_atoms_are_no_effect() {
    // A variant true before and after every step of a controller has no effect there, however
    // often it holds: only changes count.
    let steps = [
        (0, true, true),
        (0, true, true),
        (1, false, true),
        (1, false, true),
    ];
    let d = distil(2, &steps);
    assert_eq!(d.vector, vec![Effect::None, Effect::Add]);
}

#[test]
fn the_split_is_seeded_and_by_demonstration() {
    let d = domain("satellites");
    let ds = demos(&d, 40);
    let a = Transitions::from_demos(&ds, 3);
    let b = Transitions::from_demos(&ds, 3);
    let c = Transitions::from_demos(&ds, 4);
    assert_eq!(
        (&a.train, &a.val),
        (&b.train, &b.val),
        "same seed, same split"
    );
    assert_ne!(a.val_demos, c.val_demos, "another seed, another split");
    assert_eq!(
        a.val_demos.len(),
        8,
        "a fifth of the demonstrations held out"
    );
    // Every transition of a held-out demonstration is a validation transition, and no other.
    for (i, &k) in a.demo.iter().enumerate() {
        assert_eq!(a.val.contains(&i), a.val_demos.contains(&k));
    }
}

#[test]
fn inputs_beyond_the_training_range_are_clamped() {
    // Satellites object ids run 0–1 in training and reach 2 in test tasks.
    let n = Normaliser::of_rows(2, [[0.0f32, 0.5, 1.0, 0.25].as_slice()]);
    assert_eq!(n.apply(&[2.0, 0.5]), n.apply(&[1.0, 0.5]));
    assert_eq!(n.apply(&[-5.0, 9.0]), vec![0.0, 1.0]);
}

#[test]
fn selection_scores_every_demonstration() {
    // J with the spec's given predicates only cannot reach a demonstration's goal cheaply; the
    // objective is a sum over demonstrations, so each one, the last included, adds to it.
    let d = domain("satellites");
    let ds = demos(&d, 6);
    let given = given_predicates(&d);
    let choices = crate::common::spec_choices(&d, &given);
    let chosen: Vec<usize> = (0..given.len()).collect();
    let goal_of = |pred: usize| given.iter().position(|&p| p == pred);
    let cfg = SelectConfig::default();
    let j = |n: usize| {
        let table = AtomTable::new(&d, &ds[..n], &given, Vec::new()).unwrap();
        let none = ivntr_learner::feasibility::Feasibility::default();
        score(
            &d,
            &ds[..n],
            &choices,
            &table,
            &chosen,
            &goal_of,
            &none,
            &cfg,
        )
    };
    let (five, six) = (j(5), j(6));
    assert!(
        six.by_steps > five.by_steps,
        "the sixth demonstration added nothing: {five:?} vs {six:?}"
    );
}

#[test]
fn every_accepted_vector_of_a_group_is_kept() {
    // Each accepted effect vector of a group becomes a base of the pool: nothing caps a group
    // at its first acceptance.
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 40), 0);
    let mut cfg = InventConfig::new(0, 2);
    cfg.unary.budget = 12;
    cfg.variants = false;
    cfg.groups = Some(vec![Group {
        types: vec![d.type_id("object").unwrap()],
        binding: vec![0],
    }]);
    let pool = invent(&d, &t, &cfg, &|_, _, _| {}).unwrap();
    let accepted = pool.groups[0].accepted;
    assert!(accepted >= 2, "{:?}", pool.groups[0].tried);
    assert_eq!(pool.bases.len(), accepted);
}
