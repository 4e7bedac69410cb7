//! The effect-vector search finds, without being told the vectors, candidates that agree with
//! the excluded predicates on held-out states: Satellites' unary ones, and Blocks' relational
//! On with its quantified variant Clear.

use crate::common::{agreement, demos, domain};
use ivntr_learner::group::Group;
use ivntr_learner::search::{GroupData, SearchConfig, induced_vectors, search_group};
use ivntr_learner::transitions::Transitions;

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
        let cfg = SearchConfig::default();
        let data = GroupData::new(&d, &t, &group, &cfg).expect("the group's data builds");
        let allowed = &data.allowed;
        eprintln!(
            "{ty}: rows allowed {:?}",
            names
                .iter()
                .zip(allowed)
                .filter(|(_, a)| **a)
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
        );
        let pool = search_group(&data, &cfg, &|_| {}).unwrap();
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
                .map(|c| agreement(&d, &c.group, pred, &c.classifier, &t))
                .fold(0.0, f64::max);
            eprintln!("{ty}: best accepted match for {pred}: {:.2}%", 100.0 * best);
            assert!(best >= 0.99, "{pred}: {best}");
        }
    }
}

#[test]
fn blocks_on_and_its_quantified_variant_clear_are_invented() {
    use ivntr_learner::pool::{InventConfig, invent};
    let d = domain("blocks");
    let t = Transitions::from_demos(&demos(&d, 100), 0);
    let b = d.type_id("block").unwrap();
    let mut cfg = InventConfig::new(0, 2);
    cfg.groups = Some(vec![Group {
        types: vec![b, b],
        binding: vec![0, 1],
    }]);
    let pool = invent(&d, &t, &cfg, &|_, _, _| {}).unwrap();
    for pred in ["On", "Clear"] {
        let best = pool
            .predicates
            .iter()
            .filter_map(|p| p.agreement.as_ref())
            .filter(|a| a.predicate == pred)
            .map(|a| a.fraction)
            .fold(0.0, f64::max);
        eprintln!("{pred}: {:.2}%", 100.0 * best);
        assert!(best >= 0.99, "{pred}: {best}");
    }
    // Clear is a variant with one free block bound to the second block of Stack/Unstack.
    let clear = pool
        .predicates
        .iter()
        .find(|p| {
            p.agreement
                .as_ref()
                .is_some_and(|a| a.predicate == "Clear" && a.fraction >= 0.99)
        })
        .unwrap();
    assert_eq!(clear.types, vec![b]);
    assert!(clear.form.quantified.iter().any(Option::is_some));
}

/// "The hand sees the target" (Measure-Mul's HandSees: the hand within 0.3–0.5 m of the target,
/// its camera axis within 5° of the target's) is a narrow band of relative poses, which a
/// classifier learns late. With the default 1000 binary steps it is accepted outright on
/// development seed 3 (since ids reach no network: with raw ids it missed acceptance narrowly,
/// 86.6% best agreement, until refined). Here the search trains candidates for a quarter of
/// the steps: HandSees' classifier is then a near miss, and refinement (4×, from the same seed)
/// must recover it.
#[test]
#[ignore = "heavy: searches a binary group of Measure-Mul twice"]
fn heavy_measure_mul_hand_sees_is_invented_once_near_misses_are_refined() {
    use ivntr_learner::pool::{InventConfig, invent};
    let d = domain("measure-mul");
    let seed = 3;
    let (t, group) = robot_target(&d, 500, seed);
    let best_hand_sees = |refine_factor: usize| {
        let mut cfg = InventConfig::new(seed, 2);
        cfg.groups = Some(vec![group.clone()]);
        cfg.binary.refine_factor = refine_factor;
        cfg.binary.train.steps /= 4;
        let pool = invent(&d, &t, &cfg, &|_, _, _| {}).unwrap();
        pool.predicates
            .iter()
            .filter_map(|p| p.agreement.as_ref())
            .filter(|a| a.predicate == "HandSees")
            .map(|a| a.fraction)
            .fold(0.0, f64::max)
    };
    let (without, with) = (best_hand_sees(1), best_hand_sees(4));
    eprintln!(
        "HandSees: {:.1}% without refinement, {:.1}% with",
        100.0 * without,
        100.0 * with
    );
    assert!(with >= 0.98, "{with}");
    assert!(with > without, "{with} vs {without}");
}

/// Climb-Measure's HandSees has three entries among the 9 rows its (robot, target) group
/// allows (+HandViewObject, −MoveAwayFromObject, −MoveAwayFromObjectStair): the tree reaches
/// three-entry vectors only after the two-entry level, past the default budget. A probe of
/// +HandViewObject alone, its other rows left free, learns where the hand sees the target and
/// then deletes it where the robot walks away: probing induces the whole vector (or that of
/// its negation, which the variants then flip). Without probes the search of this group on
/// development seed 1 never proposed it in its 128 candidates (best HandSees agreement 90.5%).
#[test]
fn climb_measure_hand_sees_is_induced_by_probing_one_entry() {
    use ivntr_learner::labels::{Effect, oracle_vector};
    let d = domain("climb-measure");
    let seed = 1;
    let (t, group) = robot_target(&d, 300, seed);
    let cfg = ivntr_learner::pool::InventConfig::new(seed, 2).binary;
    let data = GroupData::new(&d, &t, &group, &cfg).expect("the group's data builds");
    let induced = induced_vectors(&data, &cfg).unwrap();
    let want = oracle_vector(&d, d.pred_id("HandSees").unwrap());
    let negated: Vec<Effect> = want
        .iter()
        .map(|e| match e {
            Effect::Add => Effect::Del,
            Effect::Del => Effect::Add,
            e => *e,
        })
        .collect();
    let names: Vec<&str> = d.controllers.iter().map(|c| c.name.as_str()).collect();
    for v in induced.iter() {
        let v: Vec<String> = names
            .iter()
            .zip(v)
            .filter(|(_, e)| **e != Effect::None)
            .map(|(n, e)| format!("{n}:{e:?}"))
            .collect();
        eprintln!("induced {v:?}");
    }
    assert!(
        induced.contains(&want) || induced.contains(&negated),
        "{want:?} not induced"
    );
}

/// Climb-Transport's Reachable(robot, stair) has five entries (+MoveToReachObject,
/// +MoveToPlaceStair, −PickObjectFromTop, −MoveAwayFromOffStair, −MoveToOnStairsHandViewObject),
/// and no single probe induces it: each learns the simplest separation of its own rows ("next
/// to the stair", which stays true on it; "not on the stair"; "not holding it"). Their
/// conjunction is Reachable's vector, read off the probes' truth without training; without
/// conjunctions no probe proposes it.
#[test]
fn climb_transport_reachable_is_induced_by_a_conjunction_of_probes() {
    let d = domain("climb-transport");
    let (t, group) = pair(&d, "robot", "stair", 120, 0);
    let cfg = SearchConfig {
        conjunctions: true,
        ..ivntr_learner::pool::InventConfig::new(0, 2).binary
    };
    let data = GroupData::new(&d, &t, &group, &cfg).expect("the group's data builds");
    let induced = induced_vectors(&data, &cfg).unwrap();
    let want = ivntr_learner::labels::oracle_vector(&d, d.pred_id("Reachable").unwrap());
    assert_eq!(want.iter().filter(|e| e.adds() || e.deletes()).count(), 5);
    assert!(
        induced.conjoined.contains(&want),
        "{want:?} not in {induced:?}"
    );
    let single = SearchConfig {
        conjunctions: false,
        ..cfg.clone()
    };
    let alone = induced_vectors(&data, &single).unwrap();
    assert!(!alone.contains(&want), "a single probe induced {want:?}");
    assert!(alone.conjoined.is_empty());
    assert_eq!(alone.probed, induced.probed);
}

/// A binary group's budget grows with the square of the rows its data allows: Climb-Measure's
/// (robot, target) group allows 9 of the 11 controllers' rows and gets 3 · 9², a group of 5
/// rows keeps the fixed 128, and a budget set by hand (`rows_budget` 0) is every group's.
#[test]
fn a_binary_groups_budget_grows_with_its_rows() {
    let d = domain("climb-measure");
    let (t, group) = robot_target(&d, 20, 0);
    let cfg = ivntr_learner::pool::InventConfig::new(0, 1).binary;
    let data = GroupData::new(&d, &t, &group, &cfg).expect("the group's data builds");
    let rows = data.allowed.iter().filter(|&&a| a).count();
    assert_eq!(
        rows, 9,
        "every controller but MoveToReachObject and PickObjectFromTop"
    );
    assert_eq!(cfg.for_group(rows).budget, 243);
    assert_eq!(cfg.for_group(5).budget, 128);
    let fixed = SearchConfig {
        rows_budget: 0,
        ..cfg.clone()
    };
    assert_eq!(fixed.for_group(rows).budget, 128);
    assert_eq!(
        ivntr_learner::pool::InventConfig::new(0, 1)
            .unary
            .for_group(rows)
            .budget,
        96
    );
}

/// The transitions of `n` oracle demonstrations of `seed`, and the (robot, target) group with
/// both arguments bound to the controllers' first of each type.
fn robot_target(d: &ivntr_compiler::ir::Domain, n: u64, seed: u64) -> (Transitions, Group) {
    pair(d, "robot", "target", n, seed)
}

/// The transitions of `n` oracle demonstrations and the group of types `a`, `b` bound to each
/// step's first argument of each.
fn pair(
    d: &ivntr_compiler::ir::Domain,
    a: &str,
    b: &str,
    n: u64,
    seed: u64,
) -> (Transitions, Group) {
    let demos = ivntr_planner::demos::oracle_demos(d, n, seed)
        .unwrap()
        .into_demos();
    let group = Group {
        types: vec![d.type_id(a).unwrap(), d.type_id(b).unwrap()],
        binding: vec![0, 0],
    };
    (Transitions::from_demos(&demos, seed), group)
}
