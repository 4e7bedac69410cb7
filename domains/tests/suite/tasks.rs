//! Task distributions: sizes, invariants and determinism per seed.

use crate::common::*;
use ivntr_compiler::abstraction::goal_holds;
use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::Dist;
use ivntr_compiler::taskgen::{generate, generate_one};

fn count(d: &ivntr_compiler::ir::Domain, t: &ivntr_compiler::state::Task, ty: &str) -> usize {
    t.init.objects.by_type[d.type_id(ty).unwrap()].len()
}

#[test]
fn satellites_sizes_and_placement() {
    let d = domain("satellites");
    for (dist, n) in [(Dist::Train, 2), (Dist::Test, 3)] {
        for t in generate(&d, dist, 40, 7).unwrap() {
            assert_eq!(count(&d, &t, "satellite"), n);
            assert_eq!(count(&d, &t, "object"), n);
            assert_eq!(t.goal.len(), n, "one reading per satellite");
            let pos = |name: &str| (get(&d, &t.init, name, "x"), get(&d, &t.init, name, "y"));
            for i in 0..n {
                for j in 0..n {
                    let (a, b) = (pos(&format!("satellite{i}")), pos(&format!("object{j}")));
                    assert!(((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt() > 0.22);
                }
            }
            let shoots =
                |f: &str| (0..n).any(|i| get(&d, &t.init, &format!("satellite{i}"), f) > 0.5);
            assert!(shoots("shoots_chem_x") && shoots("shoots_chem_y"));
        }
    }
}

#[test]
fn blocks_sizes_piles_and_goals() {
    let d = domain("blocks");
    let mut m = Machine::new(&d);
    for (dist, lo, hi) in [(Dist::Train, 4, 5), (Dist::Test, 6, 7)] {
        let tasks = generate(&d, dist, 60, 3).unwrap();
        let mut sizes = std::collections::BTreeSet::new();
        for t in &tasks {
            let n = count(&d, t, "block");
            sizes.insert(n);
            assert!((lo..=hi).contains(&n));
            let tables = (0..n)
                .filter(|i| holds(&d, &t.init, "OnTable", &[&format!("block{i}")]))
                .count();
            assert!((1..=2).contains(&tables), "at most two piles");
            assert_eq!(t.goal.len(), n / 2, "one goal per full pair");
            assert!(!goal_holds(&mut m, &t.init, &t.goal).unwrap());
        }
        assert_eq!(sizes.len(), 2, "both sizes occur");
    }
}

#[test]
fn tasks_are_deterministic_per_seed_and_independent_of_n() {
    for name in ivntr_domains::BUNDLED.iter().map(|b| b.name) {
        let d = domain(name);
        let a = generate(&d, Dist::Test, 10, 42).unwrap();
        let b = generate(&d, Dist::Test, 10, 42).unwrap();
        assert_eq!(a, b);
        assert_eq!(generate_one(&d, Dist::Test, 42, 7).unwrap(), a[7]);
        let c = generate(&d, Dist::Test, 10, 43).unwrap();
        assert_ne!(a, c);
    }
}

#[test]
fn a_rejected_attempt_takes_back_its_goal_atoms() {
    let src = "domain leak
        type block { v: real }
        goal Pair(a: block, b: block) = a.v > 0.5 && a != b
        oracle P(a: block) = a.v > 0.5
        controller Mark(a: block) { effect { a.v = 1 } oracle { add P(a) } }
        tasks {
          train { block: 3 } test { block: 3 }
          init { for b: block { b.v = 0 } }
          goal { for b: block tries 1000 { let c = choice(objects(block)); achieve Pair(b, c); require c != b } }
        }";
    let d = ivntr_compiler::compile(src, &ivntr_domains::natives())
        .domain
        .expect("compiles");
    for t in generate(&d, Dist::Train, 30, 0).unwrap() {
        assert_eq!(
            t.goal.len(),
            3,
            "one atom per block, none left from rejected attempts"
        );
        assert!(t.goal.iter().all(|g| g.args[0] != g.args[1]));
    }
}
