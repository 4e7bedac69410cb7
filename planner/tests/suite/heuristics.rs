//! Heuristics on hand-checked problems, and their ordering on random ones:
//! hmax ≤ LM-cut ≤ h* and hmax ≤ hFF, with h* from breadth-first search.

use ivntr_compiler::state::GroundAtom;
use ivntr_planner::LiftedOperator;
use ivntr_planner::ground::{AbstractTask, GroundOp};
use ivntr_planner::heuristic::{Heuristic, HeuristicKind, INF};
use std::collections::{HashSet, VecDeque};

/// A task over `n` propositional facts; each op is (pre, add, del).
pub(crate) fn task(
    n: usize,
    ops: &[(&[usize], &[usize], &[usize])],
    init: &[usize],
    goal: &[usize],
) -> AbstractTask {
    let facts = (0..n)
        .map(|i| GroundAtom {
            pred: i,
            args: vec![],
        })
        .collect();
    let lifted = vec![LiftedOperator {
        name: "op".into(),
        controller: 0,
        vars: vec![],
        pre: vec![],
        distinct: vec![],
        add: vec![],
        del: vec![],
    }];
    let ops = ops
        .iter()
        .map(|(p, a, d)| GroundOp {
            lifted: 0,
            objects: vec![],
            pre: p.to_vec(),
            add: a.to_vec(),
            del: d.to_vec(),
        })
        .collect();
    AbstractTask::from_parts(facts, ops, lifted, init, goal.to_vec())
}

fn h(kind: HeuristicKind, t: &AbstractTask) -> u32 {
    Heuristic::new(kind, t).eval(&t.init)
}

fn all(t: &AbstractTask) -> [u32; 5] {
    HeuristicKind::ALL.map(|k| h(k, t))
}

/// [goal count, hadd, hmax, hff, lmcut]
#[test]
fn hand_checked_values() {
    // A chain a0 → a1 → a2 → a3.
    let chain = task(
        4,
        &[(&[0], &[1], &[]), (&[1], &[2], &[]), (&[2], &[3], &[])],
        &[0],
        &[3],
    );
    assert_eq!(all(&chain), [1, 3, 3, 3, 3]);
    // Two independent goals.
    let indep = task(2, &[(&[], &[0], &[]), (&[], &[1], &[])], &[], &[0, 1]);
    assert_eq!(all(&indep), [2, 2, 1, 2, 2]);
    // A shared subgoal p for goals g1, g2: hadd counts p twice, hFF and LM-cut once.
    let shared = task(
        3,
        &[(&[], &[0], &[]), (&[0], &[1], &[]), (&[0], &[2], &[])],
        &[],
        &[1, 2],
    );
    assert_eq!(all(&shared), [2, 4, 2, 3, 3]);
    // Two achievers of g, one direct.
    let alt = task(
        2,
        &[(&[], &[1], &[]), (&[0], &[1], &[]), (&[], &[0], &[])],
        &[],
        &[1],
    );
    assert_eq!(all(&alt), [1, 1, 1, 1, 1]);
    // One op achieving both goals at once.
    let both = task(2, &[(&[], &[0, 1], &[])], &[], &[0, 1]);
    assert_eq!(all(&both), [2, 2, 1, 1, 1]);
    // An unreachable goal.
    let dead = task(2, &[(&[], &[0], &[])], &[], &[1]);
    assert_eq!(all(&dead), [1, INF, INF, INF, INF]);
    // The goal already holds.
    let done = task(1, &[], &[0], &[0]);
    assert_eq!(all(&done), [0, 0, 0, 0, 0]);
}

/// Optimal plan length by breadth-first search (deletes respected).
fn optimal(t: &AbstractTask) -> Option<u32> {
    let mut seen = HashSet::new();
    let mut q = VecDeque::from([(t.init.clone(), 0u32)]);
    seen.insert(t.init.clone());
    while let Some((s, g)) = q.pop_front() {
        if t.is_goal(&s) {
            return Some(g);
        }
        for o in 0..t.ops.len() {
            if t.applicable(o, &s) {
                let n = t.apply(o, &s);
                if seen.insert(n.clone()) {
                    q.push_back((n, g + 1));
                }
            }
        }
    }
    None
}

/// A tiny deterministic generator, so the test does not depend on any RNG crate's stream.
pub(crate) struct Lcg(pub(crate) u64);
impl Lcg {
    pub(crate) fn below(&mut self, n: u64) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 33) % n
    }
}

#[test]
fn orderings_hold_on_random_tasks() {
    let mut r = Lcg(7);
    let mut checked = 0;
    for _ in 0..300 {
        let n = 4 + r.below(5) as usize;
        let mut ops = Vec::new();
        for _ in 0..(3 + r.below(8)) {
            let pick = |r: &mut Lcg, k: u64| -> Vec<usize> {
                let mut v: Vec<usize> = (0..k).map(|_| r.below(n as u64) as usize).collect();
                v.sort_unstable();
                v.dedup();
                v
            };
            let (pk, ak, dk) = (r.below(3), 1 + r.below(2), r.below(2));
            ops.push((pick(&mut r, pk), pick(&mut r, ak), pick(&mut r, dk)));
        }
        let ops_ref: Vec<(&[usize], &[usize], &[usize])> = ops
            .iter()
            .map(|(p, a, d)| (&p[..], &a[..], &d[..]))
            .collect();
        let init: Vec<usize> = (0..n).filter(|_| r.below(3) == 0).collect();
        let goal: Vec<usize> = (0..n).filter(|_| r.below(3) == 0).collect();
        let t = task(n, &ops_ref, &init, &goal);
        let [_, hadd, hmax, hff, lmcut] = all(&t);
        assert!(
            hmax <= lmcut && hmax <= hff && hmax <= hadd,
            "{ops:?} {init:?} {goal:?}: {hmax} {lmcut} {hff} {hadd}"
        );
        if lmcut != INF {
            assert!(lmcut <= hff, "LM-cut ≤ h+ ≤ hFF: {lmcut} > {hff}");
        }
        if let Some(star) = optimal(&t) {
            assert!(lmcut <= star, "LM-cut is admissible: {lmcut} > h* = {star}");
            checked += 1;
        }
    }
    assert!(checked > 50, "enough solvable tasks: {checked}");
}
