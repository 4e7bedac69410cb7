//! Negated and quantified variants of an accepted binary predicate (reference §2.3.8), with
//! their effect vectors distilled from the classifier's behaviour on the transitions.
//!
//! For a base `P(x, y)`: `¬P(x, y)`, and `Q z. [¬]P` quantifying argument 0, argument 1 or
//! both, for `Q` ∈ {∀, ∃}, over the objects of the argument's type other than the free one.
//! A variant with one free argument is bound, in turn, to each controller-argument index of its
//! type. Its effect vector is, per controller, the most frequent of {none, add, delete} at the
//! operated grounding; its guidance is the entropy of that distribution alone.

use crate::group::Group;
use crate::labels::{Effect, EffectVector, groundings};
use crate::search::entropy;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use std::collections::HashMap;

/// A quantifier over one argument of a binary predicate; on disk `forall` or `exists`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Quantifier {
    /// Holds for every object.
    Forall,
    /// Holds for some object.
    Exists,
}

/// How a pool predicate is computed from its base classifier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Form {
    /// The base value is negated (inside any quantifier).
    pub negated: bool,
    /// A quantifier per base argument, `None` where the argument stays free.
    pub quantified: [Option<Quantifier>; 2],
}

impl Form {
    /// The base predicate itself.
    pub const BASIC: Form = Form {
        negated: false,
        quantified: [None, None],
    };

    /// Every variant of a binary base: negation, then one or both arguments quantified.
    pub fn variants() -> Vec<Form> {
        let mut out = vec![Form {
            negated: true,
            quantified: [None, None],
        }];
        for q in [Quantifier::Forall, Quantifier::Exists] {
            for quantified in [[Some(q), None], [None, Some(q)], [Some(q), Some(q)]] {
                for negated in [false, true] {
                    out.push(Form {
                        negated,
                        quantified,
                    });
                }
            }
        }
        out
    }

    /// The indices of the base arguments left free.
    pub fn free(&self, arity: usize) -> Vec<usize> {
        (0..arity)
            .filter(|&k| self.quantified.get(k).copied().flatten().is_none())
            .collect()
    }

    /// The formula over a base name, its free arguments named `?a`, `?b` in order:
    /// `forall x. not P3(x, ?a)`.
    pub fn describe(&self, base: &str, arity: usize) -> String {
        let vars = ["x", "y"];
        let free = ["?a", "?b"];
        let mut prefix = String::new();
        let mut args = Vec::new();
        let mut next_free = 0;
        for (k, q) in self.quantified.iter().enumerate().take(arity) {
            match q {
                Some(q) => {
                    let word = if *q == Quantifier::Forall {
                        "forall"
                    } else {
                        "exists"
                    };
                    prefix.push_str(&format!("{word} {}. ", vars[k]));
                    args.push(vars[k].to_string());
                }
                None => {
                    args.push(free[next_free].to_string());
                    next_free += 1;
                }
            }
        }
        let not = if self.negated { "not " } else { "" };
        format!("{prefix}{not}{base}({})", args.join(", "))
    }
}

/// The base classifier's truth values over every grounding of its group in one state.
#[derive(Clone, Debug, Default)]
pub struct Table {
    values: HashMap<Vec<ObjId>, bool>,
}

impl Table {
    /// A table from groundings and their values.
    pub fn new(groundings: Vec<Vec<ObjId>>, values: Vec<bool>) -> Self {
        Table {
            values: groundings.into_iter().zip(values).collect(),
        }
    }

    /// The value of a variant at a grounding of its free arguments.
    pub fn value(&self, group: &Group, form: &Form, state: &State, free: &[ObjId]) -> bool {
        let base = |g: &[ObjId]| self.values.get(g).copied().unwrap_or(false) != form.negated;
        let arity = group.types.len();
        if form.quantified.iter().take(arity).all(Option::is_none) {
            return base(free);
        }
        // Bind the free arguments, enumerate the quantified ones.
        let mut fixed: [Option<ObjId>; 2] = [None, None];
        for (k, &o) in form.free(arity).iter().zip(free) {
            fixed[*k] = Some(o);
        }
        let q = form.quantified.iter().flatten().next().copied();
        let mut any = false;
        let mut all = true;
        for g in groundings(group, state) {
            if (0..arity).any(|k| fixed[k].is_some_and(|o| o != g[k])) {
                continue;
            }
            let v = base(&g);
            any |= v;
            all &= v;
        }
        match q {
            Some(Quantifier::Exists) => any,
            _ => all,
        }
    }
}

/// A variant's distilled effect vector and entropy guidance.
#[derive(Clone, Debug, PartialEq)]
pub struct Distilled {
    /// The effect vector.
    pub vector: EffectVector,
    /// Sum over controllers of the entropy of its {none, add, delete} distribution.
    pub guidance: f64,
    /// Usable as a precondition (as in [`crate::search::usable_as_precondition`]).
    pub precondition: bool,
}

/// The operated grounding of a variant's free arguments for a step, or `None` when the step
/// has no objects to bind them.
pub fn operated_free(
    domain: &Domain,
    types: &[TypeId],
    binding: &[usize],
    controller: usize,
    objects: &[ObjId],
) -> Option<Vec<ObjId>> {
    if types.is_empty() {
        return Some(Vec::new());
    }
    Group {
        types: types.to_vec(),
        binding: binding.to_vec(),
    }
    .operated(domain, controller, objects)
}

/// Distils a variant's effect vector from its values before and after each step at the
/// operated grounding: `(controller, before, after)` triples.
pub fn distil(controllers: usize, steps: &[(usize, bool, bool)]) -> Distilled {
    let with: Vec<TwinStep> = steps.iter().map(|&(a, b, f)| (a, b, f, None)).collect();
    distil_moves(controllers, &with)
}

/// One step for [`distil_moves`]: controller, value before and after at the operated grounding,
/// and the twin's values before and after where the step has a twin.
pub type TwinStep = (usize, bool, bool, Option<(bool, bool)>);

/// [`distil`], with the values at the operated grounding's twin where the step has one: an
/// entry is then a move when the operated grounding and its twin change in opposite
/// directions (the negation of a base that moves in moves out).
pub fn distil_moves(controllers: usize, steps: &[TwinStep]) -> Distilled {
    let class = |b: bool, f: bool| match (b, f) {
        (false, true) => Effect::Add,
        (true, false) => Effect::Del,
        _ => Effect::None,
    };
    const ORDER: [Effect; 5] = [
        Effect::None,
        Effect::Add,
        Effect::Del,
        Effect::MoveIn,
        Effect::MoveOut,
    ];
    let mut counts = vec![[0f64; 5]; controllers];
    for &(a, b, f, twin) in steps {
        let here = class(b, f);
        let there = twin.map_or(Effect::None, |(tb, tf)| class(tb, tf));
        let e = Effect::from_parts(here, there);
        let k = ORDER.iter().position(|x| *x == e).unwrap_or(0);
        counts[a][k] += 1.0;
    }
    let mut vector = vec![Effect::None; controllers];
    let mut guidance = 0.0;
    for (a, c) in counts.iter().enumerate() {
        let n: f64 = c.iter().sum();
        if n == 0.0 {
            continue;
        }
        let p: Vec<f64> = c.iter().map(|x| x / n).collect();
        guidance += entropy(&p);
        let best = (0..5).max_by(|&i, &j| p[i].total_cmp(&p[j]).then(j.cmp(&i)));
        vector[a] = ORDER[best.unwrap_or(0)];
    }
    let adds = vector.iter().any(|e| e.adds());
    let dels = vector.iter().any(|e| e.deletes());
    let precondition = (adds && dels)
        || (0..controllers).any(|a| {
            let befores: Vec<bool> = steps.iter().filter(|s| s.0 == a).map(|s| s.1).collect();
            vector[a] == Effect::None
                && !befores.is_empty()
                && befores.iter().filter(|&&x| x).count() as f64 >= 0.999 * befores.len() as f64
        });
    Distilled {
        vector,
        guidance,
        precondition,
    }
}
