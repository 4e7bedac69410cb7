//! The Grammar baseline's enumeration: single-feature inequalities, negations and universal
//! quantifications, ordered by cost, bounded, equivalence-pruned, written and read back as any
//! pool.

use crate::common::{demos, domain};
use ivntr_learner::grammar::{GrammarConfig, enumerate};
use ivntr_learner::pool_file;
use ivntr_learner::transitions::Transitions;

#[test]
fn satellites_grammar_recovers_the_unary_flags_and_round_trips() {
    let d = domain("satellites");
    let t = Transitions::from_demos(&demos(&d, 40), 0);
    let pool = enumerate(&d, &t, &GrammarConfig::default()).unwrap();
    assert!(!pool.predicates.is_empty());
    // The boolean features the oracle's unary predicates read are single-feature inequalities.
    for oracle in ["IsCalibrated", "HasChemX", "HasChemY"] {
        let best = pool
            .predicates
            .iter()
            .filter_map(|p| p.agreement.as_ref())
            .filter(|a| a.predicate == oracle)
            .map(|a| a.fraction)
            .fold(0.0, f64::max);
        assert!(best > 0.999, "{oracle}: best agreement {best}");
    }
    for p in &pool.predicates {
        assert!(p.types.len() <= 1, "{}: {:?}", p.name, p.types);
        assert!(p.guidance < GrammarConfig::default().guidance_thresh);
    }
    // Same inputs, same pool; and it survives the pool file.
    let again = enumerate(&d, &t, &GrammarConfig::default()).unwrap();
    assert_eq!(
        pool_file::weights(&pool).unwrap(),
        pool_file::weights(&again).unwrap()
    );
    let body = pool_file::body(&d, &pool);
    let weights = pool_file::weights(&pool).unwrap();
    let loaded = ivntr_learner::tensors::Loaded::parse(&weights, "pool.safetensors").unwrap();
    let back = pool_file::decode(&d, &body, &loaded, "pool.json").unwrap();
    assert_eq!(
        serde_json::to_string(&pool_file::body(&d, &back)).unwrap(),
        serde_json::to_string(&body).unwrap()
    );
    // The bound holds, cheapest first.
    let small = enumerate(
        &d,
        &t,
        &GrammarConfig {
            max_candidates: 2,
            ..GrammarConfig::default()
        },
    )
    .unwrap();
    assert_eq!(small.predicates.len(), 2.min(pool.predicates.len()));
    assert_eq!(small.predicates[0].form, pool.predicates[0].form);
}

#[test]
fn blocks_grammar_quantifies_unary_bases_into_nullary_flags() {
    let d = domain("blocks");
    let t = Transitions::from_demos(&demos(&d, 40), 0);
    let pool = enumerate(&d, &t, &GrammarConfig::default()).unwrap();
    let nullary = pool
        .predicates
        .iter()
        .filter(|p| p.types.is_empty())
        .count();
    assert!(nullary > 0, "no quantified candidate");
    let body = pool_file::body(&d, &pool);
    let weights = pool_file::weights(&pool).unwrap();
    let loaded = ivntr_learner::tensors::Loaded::parse(&weights, "pool.safetensors").unwrap();
    pool_file::decode(&d, &body, &loaded, "pool.json").unwrap();
}
