//! What an author can act on after learning: facts about the demonstrations and the learned
//! model that predict planning failures before any task is planned — a controller the
//! demonstrations never use (no operator is learned for it, so no plan can use it), one used
//! in too few steps to learn its effects and sampler, a predicate the model carries that no
//! operator mentions, an operator whose learned preconditions seldom all held where it was
//! demonstrated.

use crate::operators::GroundAtom;
use ivntr_compiler::ir::Domain;
use ivntr_planner::LiftedOperator;
use ivntr_planner::demos::Demo;
use std::collections::BTreeSet;

/// Fewer demonstrated steps than this make a controller's operator and sampler unreliable: a
/// fifth is held out for the sampler's early stopping, and one atom misjudged in a handful of
/// steps decides a precondition.
pub const FEW_STEPS: usize = 20;

/// An operator whose preconditions all held before fewer than this fraction of its
/// demonstrated steps is flagged: each one is kept when it held before 99% of them, so jointly
/// they should hold almost always; far less means they contradict each other on the data.
pub const PRECONDITIONS_HELD: f64 = 0.9;

/// One piece of advice.
#[derive(Clone, Debug, PartialEq)]
pub enum Advice {
    /// No demonstration uses the controller: the model has no operator for it.
    NeverDemonstrated {
        /// The controller.
        controller: String,
    },
    /// The controller occurs in only a few demonstrated steps.
    FewSteps {
        /// The controller.
        controller: String,
        /// Its steps.
        steps: usize,
    },
    /// A predicate of the model that no operator's preconditions or effects mention.
    UnusedPredicate {
        /// The predicate.
        predicate: String,
    },
    /// An operator whose preconditions all held before only some of its demonstrated steps.
    PreconditionsRarelyHeld {
        /// The operator.
        operator: String,
        /// Steps before which every precondition held.
        held: usize,
        /// Its demonstrated steps.
        steps: usize,
    },
    /// Preconditions read off the demonstrations that the feasibility walks showed
    /// unnecessary, dropped ([`crate::relaxation`]).
    RelaxedPreconditions {
        /// The operator.
        operator: String,
        /// The dropped preconditions, as `Pred(?var, …)`.
        dropped: Vec<String>,
        /// Walked steps that ran without them and changed what the operator says.
        support: usize,
    },
}

impl std::fmt::Display for Advice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Advice::NeverDemonstrated { controller } => write!(
                f,
                "controller `{controller}` never occurs in the demonstrations: no operator is learned for it, and no plan can use it; make the train tasks need it"
            ),
            Advice::FewSteps { controller, steps } => write!(
                f,
                "controller `{controller}` is demonstrated in only {steps} steps (fewer than {FEW_STEPS}): its operator and sampler rest on little data; more demonstrations, or train tasks that need it more often, help"
            ),
            Advice::UnusedPredicate { predicate } => write!(
                f,
                "predicate `{predicate}` is in the model but no operator requires, adds or deletes it"
            ),
            Advice::PreconditionsRarelyHeld {
                operator,
                held,
                steps,
            } => write!(
                f,
                "operator `{operator}`'s preconditions all held before only {held} of its {steps} demonstrated steps: the learned predicates disagree with what the demonstrations did, and plans needing it will be scarce"
            ),
            Advice::RelaxedPreconditions {
                operator,
                dropped,
                support,
            } => write!(
                f,
                "operator `{operator}` no longer requires {}: it held before the demonstrated steps, but {support} steps sampled in the simulator ran without it and changed what the operator says",
                dropped.join(", ")
            ),
        }
    }
}

/// The advice on `demos` and a model of `names` (its predicates) with `operators`, given the
/// model's true atoms in every demonstration state (`atoms[d][i]`, predicate ids as the
/// operators use them).
pub fn advise(
    domain: &Domain,
    demos: &[Demo],
    names: &[String],
    operators: &[LiftedOperator],
    atoms: &[Vec<BTreeSet<GroundAtom>>],
) -> Vec<Advice> {
    let mut out = Vec::new();
    let mut steps = vec![0usize; domain.controllers.len()];
    for d in demos {
        for a in &d.actions {
            if let Some(n) = steps.get_mut(a.controller) {
                *n += 1;
            }
        }
    }
    for (c, &n) in steps.iter().enumerate() {
        let controller = domain.controllers[c].name.clone();
        if n == 0 {
            out.push(Advice::NeverDemonstrated { controller });
        } else if n < FEW_STEPS {
            out.push(Advice::FewSteps {
                controller,
                steps: n,
            });
        }
    }
    let mut used = vec![false; names.len()];
    for op in operators {
        for a in op.pre.iter().chain(&op.add).chain(&op.del) {
            if let Some(u) = used.get_mut(a.pred) {
                *u = true;
            }
        }
    }
    for (name, u) in names.iter().zip(&used) {
        if !u {
            out.push(Advice::UnusedPredicate {
                predicate: name.clone(),
            });
        }
    }
    for op in operators {
        let (mut held, mut total) = (0usize, 0usize);
        for (d, per) in demos.iter().zip(atoms) {
            for (i, a) in d.actions.iter().enumerate() {
                if a.controller != op.controller {
                    continue;
                }
                total += 1;
                let all = op.pre.iter().all(|p| {
                    let args: Option<Vec<_>> =
                        p.args.iter().map(|&v| a.objects.get(v).copied()).collect();
                    args.is_some_and(|args| per.get(i).is_some_and(|s| s.contains(&(p.pred, args))))
                });
                held += all as usize;
            }
        }
        if total > 0 && (held as f64) < PRECONDITIONS_HELD * total as f64 {
            out.push(Advice::PreconditionsRarelyHeld {
                operator: op.name.clone(),
                held,
                steps: total,
            });
        }
    }
    out
}
