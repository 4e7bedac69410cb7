//! How well invented predicates match the spec's oracle predicates on a set of states: for each
//! pool predicate its best match (an oracle predicate of the same argument types, under the
//! argument order that fits best), with the confusion counts over every grounding. Invention
//! never reads this; reports do, on states the learner did not train on (held-out
//! demonstrations, test-distribution plans).

use crate::classifier::Error;
use crate::pool::{Pool, free_groundings, tables};
use crate::variants::Table;
use ivntr_compiler::Role;
use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use std::collections::{BTreeMap, BTreeSet};

/// Counts over groundings: the invented predicate against the oracle one.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Confusion {
    /// Both true.
    pub tp: u64,
    /// Invented true, oracle false.
    pub fp: u64,
    /// Invented false, oracle true.
    pub fn_: u64,
    /// Both false.
    pub tn: u64,
}

impl Confusion {
    /// Groundings counted.
    pub fn total(&self) -> u64 {
        self.tp + self.fp + self.fn_ + self.tn
    }
    /// Fraction of groundings on which the two agree (1 for none).
    pub fn accuracy(&self) -> f64 {
        if self.total() == 0 {
            return 1.0;
        }
        (self.tp + self.tn) as f64 / self.total() as f64
    }
    /// Of the groundings the invented predicate calls true, the fraction the oracle does (1 when
    /// it calls none true).
    pub fn precision(&self) -> f64 {
        if self.tp + self.fp == 0 {
            return 1.0;
        }
        self.tp as f64 / (self.tp + self.fp) as f64
    }
    /// Of the oracle's true groundings, the fraction the invented predicate finds (1 when there
    /// are none).
    pub fn recall(&self) -> f64 {
        if self.tp + self.fn_ == 0 {
            return 1.0;
        }
        self.tp as f64 / (self.tp + self.fn_) as f64
    }
}

/// A pool predicate's match with an oracle predicate.
#[derive(Clone, Debug, PartialEq)]
pub struct Match {
    /// The oracle predicate's id in the spec.
    pub oracle: usize,
    /// For each of the oracle predicate's arguments, which pool-predicate argument it is.
    pub order: Vec<usize>,
    /// Counts over every grounding of the states.
    pub confusion: Confusion,
}

/// The spec's oracle predicates' true groundings per state (interpreter, evaluated once).
struct OracleTruth {
    /// Per state, per oracle predicate id, its true argument tuples.
    truth: Vec<BTreeMap<usize, BTreeSet<Vec<ObjId>>>>,
}

impl OracleTruth {
    fn new(domain: &Domain, states: &[&State]) -> Self {
        let mut m = Machine::new(domain);
        let truth = states
            .iter()
            .map(|s| {
                let mut per = BTreeMap::new();
                for (pid, p) in domain.predicates.iter().enumerate() {
                    if p.role != Role::Oracle {
                        continue;
                    }
                    let types: Vec<usize> = p.params.iter().map(|(_, t)| *t).collect();
                    let set: BTreeSet<Vec<ObjId>> = crate::selection::tuples(&types, s)
                        .into_iter()
                        .filter(|args| m.predicate(pid, args, s).unwrap_or(false))
                        .collect();
                    per.insert(pid, set);
                }
                per
            })
            .collect();
        OracleTruth { truth }
    }
}

/// The candidate's value at every grounding of its types in each state.
type Values = Vec<Vec<(Vec<ObjId>, bool)>>;

fn values(pool: &Pool, pi: usize, states: &[&State], tab: &[Table]) -> Values {
    let p = &pool.predicates[pi];
    let b = &pool.bases[p.base];
    states
        .iter()
        .zip(tab)
        .map(|(s, t)| {
            free_groundings(&p.types, s)
                .into_iter()
                .map(|g| {
                    let v = t.value(&b.group, &p.form, s, &g);
                    (g, v)
                })
                .collect()
        })
        .collect()
}

/// Every oracle predicate compared with every one of `which` (pool predicate indices) on
/// `states`: per pool predicate, per oracle predicate (ids ascending), the best argument order,
/// or `None` where the types differ.
pub fn compare(
    domain: &Domain,
    pool: &Pool,
    which: &[usize],
    states: &[&State],
) -> Result<Vec<Vec<Option<Match>>>, Error> {
    let oracle = OracleTruth::new(domain, states);
    let oracles: Vec<usize> = (0..domain.predicates.len())
        .filter(|&o| domain.predicates[o].role == Role::Oracle)
        .collect();
    let mut tabs: BTreeMap<usize, Vec<Table>> = BTreeMap::new();
    let mut out = Vec::new();
    for &pi in which {
        let p = &pool.predicates[pi];
        if let std::collections::btree_map::Entry::Vacant(e) = tabs.entry(p.base) {
            e.insert(tables(domain, &pool.bases[p.base], states)?);
        }
        let vals = values(pool, pi, states, &tabs[&p.base]);
        let mut row = Vec::new();
        for &oid in &oracles {
            let o = &domain.predicates[oid];
            let orders: Vec<Vec<usize>> = match (o.params.len(), p.types.len()) {
                (2, 2) => vec![vec![0, 1], vec![1, 0]],
                (1, 1) => vec![vec![0]],
                (0, 0) => vec![Vec::new()],
                _ => Vec::new(),
            };
            let mut best: Option<Match> = None;
            for order in orders {
                if order
                    .iter()
                    .zip(&o.params)
                    .any(|(&k, (_, ty))| p.types[k] != *ty)
                {
                    continue;
                }
                let mut c = Confusion::default();
                for (per, vs) in oracle.truth.iter().zip(&vals) {
                    let set = &per[&oid];
                    for (g, ours) in vs {
                        let args: Vec<ObjId> = order.iter().map(|&k| g[k]).collect();
                        match (*ours, set.contains(&args)) {
                            (true, true) => c.tp += 1,
                            (true, false) => c.fp += 1,
                            (false, true) => c.fn_ += 1,
                            (false, false) => c.tn += 1,
                        }
                    }
                }
                if best
                    .as_ref()
                    .is_none_or(|b| c.accuracy() > b.confusion.accuracy())
                {
                    best = Some(Match {
                        oracle: oid,
                        order,
                        confusion: c,
                    });
                }
            }
            row.push(best);
        }
        out.push(row);
    }
    Ok(out)
}

/// For each of `which`, its best match among the oracle predicates (by accuracy; the first on
/// ties; `None` when the spec has none of its types).
pub fn best_matches(
    domain: &Domain,
    pool: &Pool,
    which: &[usize],
    states: &[&State],
) -> Result<Vec<Option<Match>>, Error> {
    Ok(compare(domain, pool, which, states)?
        .into_iter()
        .map(|row| {
            row.into_iter()
                .flatten()
                .fold(None, |best: Option<Match>, m| match best {
                    Some(b) if b.confusion.accuracy() >= m.confusion.accuracy() => Some(b),
                    _ => Some(m),
                })
        })
        .collect())
}

/// How one oracle predicate was recovered: the best-matching predicate among a set.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovery {
    /// The oracle predicate's id.
    pub oracle: usize,
    /// The pool predicate (index) that matches it best, with the match.
    pub best: Option<(usize, Match)>,
}

/// For every oracle predicate (ids ascending), the one of `among` (pool predicate indices) that
/// matches it best (by accuracy; the first on ties).
pub fn recovery(
    domain: &Domain,
    pool: &Pool,
    among: &[usize],
    states: &[&State],
) -> Result<Vec<Recovery>, Error> {
    let table = compare(domain, pool, among, states)?;
    let oracles: Vec<usize> = (0..domain.predicates.len())
        .filter(|&o| domain.predicates[o].role == Role::Oracle)
        .collect();
    Ok(oracles
        .iter()
        .enumerate()
        .map(|(j, &oracle)| {
            let mut best: Option<(usize, Match)> = None;
            for (row, &pi) in table.iter().zip(among) {
                if let Some(m) = &row[j]
                    && best
                        .as_ref()
                        .is_none_or(|(_, b)| m.confusion.accuracy() > b.confusion.accuracy())
                {
                    best = Some((pi, m.clone()));
                }
            }
            Recovery { oracle, best }
        })
        .collect())
}
