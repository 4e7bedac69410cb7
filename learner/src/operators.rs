//! Operator learning (reference `BeliefAndIntersectSTRIPSLearner`, §2.8): one lifted operator
//! per controller, over the controller's arguments as variables. Effects come from the effect
//! vectors of the chosen predicates, bound to variables by their bindings; for predicates whose
//! vector is not known (the spec's given ones) from the data. Preconditions are the lifted
//! atoms true before the step in (nearly: [`PRE_FRACTION`]) every transition of the controller.

use crate::labels::{Effect, EffectVector};
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use ivntr_planner::LiftedOperator;
use std::collections::BTreeSet;

/// A predicate operators may mention.
#[derive(Clone, Debug, PartialEq)]
pub struct OperatorPredicate {
    /// Argument types.
    pub types: Vec<TypeId>,
    /// Its effect vector with the binding of its arguments to controller arguments, or `None`
    /// to read its effects off the data.
    pub effects: Option<(EffectVector, Vec<usize>)>,
}

/// A ground atom: predicate index and objects.
pub type GroundAtom = (usize, Vec<ObjId>);

/// One step with the atoms true before and after it.
#[derive(Clone, Debug)]
pub struct AtomStep<'a> {
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: &'a [ObjId],
    /// Atoms true before.
    pub before: &'a BTreeSet<GroundAtom>,
    /// Atoms true after.
    pub after: &'a BTreeSet<GroundAtom>,
}

/// A data-read effect needs this fraction of the controller's steps to show it (reference
/// `neupi_given_pred_effect_thresh`).
pub const EFFECT_FRACTION: f64 = 0.8;

/// A precondition must hold before this fraction of the controller's steps. The reference
/// intersects over all of them; with learned classifiers one misclassified state in thousands
/// would then drop a precondition for good (we saw Calibrate lose `Sees` that way), so we
/// tolerate 1%.
pub const PRE_FRACTION: f64 = 0.99;

/// How operators are read off the data: ivntr's rules, or the reference's where ablated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OperatorRules {
    /// A precondition holds before at least this fraction of the controller's steps
    /// ([`PRE_FRACTION`]; 1 is the reference's strict intersection,
    /// [`crate::ablation::Ablation::Tolerant`]).
    pub pre_fraction: f64,
    /// Two arguments of a type that the controller was only ever applied to distinct objects
    /// of are declared distinct (`x != y`; switched off by
    /// [`crate::ablation::Ablation::NotEqual`]).
    pub distinct: bool,
}

impl Default for OperatorRules {
    fn default() -> Self {
        OperatorRules {
            pre_fraction: PRE_FRACTION,
            distinct: true,
        }
    }
}

impl OperatorRules {
    /// The rules with `ablations` switched off.
    pub fn ablated(ablations: &crate::ablation::Ablations) -> Self {
        use crate::ablation::Ablation;
        OperatorRules {
            pre_fraction: if ablations.has(Ablation::Tolerant) {
                1.0
            } else {
                PRE_FRACTION
            },
            distinct: !ablations.has(Ablation::NotEqual),
        }
    }
}

/// The variable a predicate argument of type `ty` with binding `b` names: the `b`-th controller
/// argument of that type, or the first when there are fewer (as in the reference).
fn bound_var(args: &[(String, TypeId)], ty: TypeId, b: usize) -> Option<usize> {
    let of: Vec<usize> = (0..args.len()).filter(|&i| args[i].1 == ty).collect();
    of.get(b).or(of.first()).copied()
}

/// The lifted atoms over the step's objects among `atoms` (every way of naming an object by a
/// variable that holds it).
fn lift(atoms: &BTreeSet<GroundAtom>, objects: &[ObjId]) -> BTreeSet<(usize, Vec<usize>)> {
    let mut out = BTreeSet::new();
    for (p, args) in atoms {
        let choices: Vec<Vec<usize>> = args
            .iter()
            .map(|o| (0..objects.len()).filter(|&i| objects[i] == *o).collect())
            .collect();
        if choices.iter().any(Vec::is_empty) {
            continue;
        }
        let mut combos: Vec<Vec<usize>> = vec![Vec::new()];
        for c in &choices {
            combos = combos
                .into_iter()
                .flat_map(|prefix| {
                    c.iter().map(move |&v| {
                        let mut p = prefix.clone();
                        p.push(v);
                        p
                    })
                })
                .collect();
        }
        for vars in combos {
            out.insert((*p, vars));
        }
    }
    out
}

/// Learns one operator per controller that has steps; names are `Op{i}_{controller}`.
pub fn learn_operators(
    domain: &Domain,
    preds: &[OperatorPredicate],
    steps: &[AtomStep],
) -> Vec<LiftedOperator> {
    learn_operators_with(domain, preds, steps, OperatorRules::default())
}

/// [`learn_operators`] with `rules`.
pub fn learn_operators_with(
    domain: &Domain,
    preds: &[OperatorPredicate],
    steps: &[AtomStep],
    rules: OperatorRules,
) -> Vec<LiftedOperator> {
    let mut out = Vec::new();
    for (c, ctrl) in domain.controllers.iter().enumerate() {
        let mine: Vec<&AtomStep> = steps.iter().filter(|s| s.controller == c).collect();
        if mine.is_empty() {
            continue;
        }
        let vars = ctrl.args.clone();
        let mut add = BTreeSet::new();
        let mut del = BTreeSet::new();
        for (p, pred) in preds.iter().enumerate() {
            let Some((vector, binding)) = &pred.effects else {
                continue;
            };
            let e = vector.get(c).copied().unwrap_or(Effect::None);
            if e == Effect::None {
                continue;
            }
            let args: Option<Vec<usize>> = pred
                .types
                .iter()
                .zip(binding)
                .map(|(&t, &b)| bound_var(&vars, t, b))
                .collect();
            let Some(args) = args else {
                continue;
            };
            let mut put = |effect: Effect, args: Vec<usize>| match effect {
                Effect::Add => {
                    add.insert((p, args));
                }
                Effect::Del => {
                    del.insert((p, args));
                }
                _ => {}
            };
            put(e.at_operated(), args);
            // A move also changes the twin grounding (the other argument of the type the
            // controller has twice).
            if e.at_twin() != Effect::None {
                let group = crate::group::Group {
                    types: pred.types.clone(),
                    binding: binding.clone(),
                };
                if let Some(twin) = group.twin_positions(domain, c) {
                    put(e.at_twin(), twin);
                }
            }
        }
        // Effects of predicates without a vector: what most steps add or delete.
        let n = mine.len() as f64;
        let mut added: std::collections::BTreeMap<(usize, Vec<usize>), usize> = Default::default();
        let mut deleted: std::collections::BTreeMap<(usize, Vec<usize>), usize> =
            Default::default();
        for s in &mine {
            let before = lift(s.before, s.objects);
            let after = lift(s.after, s.objects);
            for a in after.difference(&before) {
                if preds[a.0].effects.is_none() {
                    *added.entry(a.clone()).or_default() += 1;
                }
            }
            for a in before.difference(&after) {
                if preds[a.0].effects.is_none() {
                    *deleted.entry(a.clone()).or_default() += 1;
                }
            }
        }
        add.extend(
            added
                .into_iter()
                .filter(|(_, k)| *k as f64 >= EFFECT_FRACTION * n)
                .map(|(a, _)| a),
        );
        del.extend(
            deleted
                .into_iter()
                .filter(|(_, k)| *k as f64 >= EFFECT_FRACTION * n)
                .map(|(a, _)| a),
        );
        // Preconditions: true before (nearly) every step of the controller.
        let mut count: std::collections::BTreeMap<(usize, Vec<usize>), usize> = Default::default();
        for s in &mine {
            for a in lift(s.before, s.objects) {
                *count.entry(a).or_default() += 1;
            }
        }
        let pre: Vec<(usize, Vec<usize>)> = count
            .into_iter()
            .filter(|(_, k)| *k as f64 >= rules.pre_fraction * n)
            .map(|(a, _)| a)
            .collect();
        let atom = |(pred, args): (usize, Vec<usize>)| LiftedAtom { pred, args };
        // Distinct objects: the controller was only ever applied to distinct objects of a type.
        let mut distinct = Vec::new();
        for i in (0..vars.len()).filter(|_| rules.distinct) {
            for j in i + 1..vars.len() {
                if vars[i].1 == vars[j].1 && mine.iter().all(|s| s.objects[i] != s.objects[j]) {
                    distinct.push((i, j));
                }
            }
        }
        out.push(LiftedOperator {
            name: format!("Op{}_{}", out.len(), ctrl.name),
            controller: c,
            vars,
            pre: pre.into_iter().map(atom).collect(),
            distinct,
            add: add.into_iter().map(atom).collect(),
            del: del.into_iter().map(atom).collect(),
        });
    }
    out
}
