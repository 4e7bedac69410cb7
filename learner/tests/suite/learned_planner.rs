//! A learned model plans and solves tasks: classifiers trained on the oracle predicates'
//! effect vectors form a pool, selection picks from it, operators and samplers are
//! learned from the demonstrations, and SeSamE plans with them on held-out train tasks, beside
//! the oracle through the same evaluation ([`ivntr_learner::approach::evaluate`]); every plan
//! is executed in the simulator and the goal checked.

use crate::common::{demos, domain};
use ivntr_compiler::ir::Dist;
use ivntr_compiler::state::Task;
use ivntr_compiler::taskgen::generate_one;
use ivntr_learner::approach::{Approach, Ivntr, Oracle, evaluate};
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Labels, oracle_vector};
use ivntr_learner::model::{LearnConfig, LearnedAbstraction, learn};
use ivntr_learner::pool::{Base, Invented, Pool};
use ivntr_learner::search::{GroupData, SearchConfig};
use ivntr_learner::training::{Job, TrainConfig, train_stack};
use ivntr_learner::transitions::Transitions;
use ivntr_learner::variants::{Form, Quantifier};
use ivntr_planner::{Abstraction, Settings};

#[test]
fn a_learned_satellites_model_solves_train_tasks() {
    solves_train_tasks(domain("satellites"));
}

/// The spec with its declarations reordered (types reversed, oracle predicates first, given
/// ones interleaved, goal predicates last): the learned model's predicate ids then differ from
/// the spec's, and the goal must cross over by name, not by id (planning with the spec's ids
/// saw the goal as already true and returned the empty plan).
#[test]
fn a_learned_model_of_a_reordered_spec_solves_train_tasks() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../tests/fixtures/reordered/satellites.ivn"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let d = ivntr_compiler::compile(&text, &ivntr_domains::natives())
        .domain
        .unwrap();
    let oracle = d.pred_id("Sees").unwrap();
    let goal = d.pred_id("CameraReadingTaken").unwrap();
    assert!(
        oracle < goal,
        "the fixture declares an oracle predicate first"
    );
    solves_train_tasks(d);
}

fn solves_train_tasks(d: ivntr_compiler::ir::Domain) {
    let demos = demos(&d, 100);
    let t = Transitions::from_demos(&demos, 0);
    let (sat, obj) = (
        d.type_id("satellite").unwrap(),
        d.type_id("object").unwrap(),
    );
    let mut pool = Pool::default();
    for (pred, types, hidden, steps) in [
        ("Sees", vec![sat, obj], 64, 1000),
        ("IsCalibrated", vec![sat], 32, 400),
        ("HasChemX", vec![obj], 32, 400),
        ("HasChemY", vec![obj], 32, 400),
    ] {
        let group = Group {
            binding: vec![0; types.len()],
            types,
        };
        let v = oracle_vector(&d, d.pred_id(pred).unwrap());
        let data = GroupData::new(&d, &t, &group, &SearchConfig::default())
            .expect("the group's data builds");
        let job = Job {
            train: Labels::new(&data.train, &v),
            val: Labels::new(&data.val, &v),
            seed: 0,
        };
        let cfg = TrainConfig {
            hidden,
            steps,
            ..TrainConfig::default()
        };
        let classifier = train_stack(&data.train, &data.val, &data.normaliser, &[job], &cfg)
            .unwrap()
            .remove(0);
        let base = pool.bases.len();
        pool.predicates.push(Invented {
            name: format!("P{}", pool.predicates.len() + 1),
            base,
            form: Form::BASIC,
            types: group.types.clone(),
            binding: group.binding.clone(),
            vector: v.clone(),
            guidance: 0.0,
            agreement: None,
        });
        if pred == "Sees" {
            // ViewClear as the variant ∀o ¬Sees(s, o).
            pool.predicates.push(Invented {
                name: format!("P{}", pool.predicates.len() + 1),
                base,
                form: Form {
                    negated: true,
                    quantified: [None, Some(Quantifier::Forall)],
                },
                types: vec![sat],
                binding: vec![0],
                vector: oracle_vector(&d, d.pred_id("ViewClear").unwrap()),
                guidance: 0.0,
                agreement: None,
            });
        }
        pool.bases.push(Base {
            group,
            vector: v,
            classifier,
            input: Default::default(),
        });
    }
    let model = learn(&d, &demos, pool, &LearnConfig::for_domain(&d, 0)).unwrap();
    let names: Vec<&str> = model.predicates.iter().map(|p| p.1.as_str()).collect();
    for op in &model.operators {
        let show = |v: &[ivntr_compiler::ir::LiftedAtom]| -> Vec<String> {
            v.iter()
                .map(|a| format!("{}{:?}", model.predicates[a.pred].1, a.args))
                .collect()
        };
        eprintln!(
            "{}: pre {:?} add {:?} del {:?} sampler {:?}",
            op.name,
            show(&op.pre),
            show(&op.add),
            show(&op.del),
            model.samplers[model
                .operators
                .iter()
                .position(|o| o.name == op.name)
                .unwrap()]
            .as_ref()
            .map(|s| (s.gaussian.loss, s.acceptor.as_ref().map(|a| a.val_loss)))
        );
    }
    eprintln!("selected {names:?}, J {:?}", model.selection.0);
    assert!(
        model.selection.0.by_steps < 3e5,
        "at most 3 of 100 demos not reproduced"
    );

    // The abstraction's per-state tables answer as the pool's one-atom-at-a-time evaluation,
    // with the state switching between queries (every other query on another state).
    let mut abs = LearnedAbstraction::new(&d, &model);
    let states: Vec<&ivntr_compiler::state::State> =
        demos.iter().flat_map(|x| &x.states).take(40).collect();
    let mut checked = 0;
    for (k, (source, _, types)) in model.predicates.iter().enumerate() {
        let ivntr_learner::model::Source::Invented(i) = *source else {
            continue;
        };
        for pair in states.chunks(2) {
            for args in ivntr_learner::selection::tuples(types, pair[0]) {
                for s in pair {
                    assert_eq!(
                        abs.holds(k, &args, s).unwrap(),
                        model.pool.holds(&d, i, &args, s).unwrap()
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "{checked} atoms compared");

    // The evaluation tasks of seed 0, never a demonstration task, planned by the learned model
    // and by the oracle through the same evaluation.
    let n = 10;
    let tasks: Vec<Task> = (0..n)
        .map(|i| {
            generate_one(
                &d,
                Dist::Train,
                ivntr_planner::protocol::eval_seed(0).unwrap(),
                i,
            )
            .unwrap()
        })
        .collect();
    // The Random baseline's dummy operators: the learned ones with their static
    // preconditions only, no effects.
    let dummies = ivntr_learner::random::dummy_operators(&d, &model);
    assert_eq!(dummies.len(), model.operators.len());
    let mut statics = 0;
    for (dummy, op) in dummies.iter().zip(&model.operators) {
        assert!(dummy.add.is_empty() && dummy.del.is_empty(), "{dummy:?}");
        assert_eq!(dummy.distinct, op.distinct);
        for a in &dummy.pre {
            assert!(op.pre.contains(a));
            let ivntr_learner::model::Source::Spec(p) = model.predicates[a.pred].0 else {
                panic!("an invented precondition on {}", dummy.name)
            };
            assert_eq!(d.predicates[p].role, ivntr_compiler::Role::Static);
            statics += 1;
        }
    }
    assert!(statics > 0, "CalibrationTarget and HasCamera are kept");

    let settings = Settings::from_domain(&d, 0);
    let (learned, oracle) = (Ivntr::new(&d, model), Oracle::new(&d));
    let mut solved = Vec::new();
    for approach in [&learned as &dyn Approach, &oracle] {
        let name = approach.name();
        let e = evaluate(approach, &tasks, &settings, 1, &mut |i, r, reached| {
            eprintln!(
                "{name} task {i}: {:?} {:?}, goal {reached}",
                r.outcome, r.detail
            )
        })
        .unwrap();
        assert_eq!(e.tasks, n);
        assert_eq!(e.plan_seconds.len() as u64, n);
        assert_eq!(e.solved + e.failures.len() as u64, n);
        eprintln!("{name}: solved {}/{n}", e.solved);
        solved.push(e.solved);
    }
    let (solved, oracle_solved) = (solved[0], solved[1]);
    assert!(oracle_solved >= 9, "the oracle: {oracle_solved}/{n}");
    // A floor, not the target (Table I: 99.2% train): these classifiers see only 100
    // demonstrations, and a MoveTo proposal the Sees classifier misjudges fails Calibrate's
    // guard (8/10 when written).
    assert!(solved >= 7, "{solved}/{n}");
}
