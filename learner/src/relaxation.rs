//! Precondition relaxation: a precondition read off the demonstrations is dropped when the
//! simulator ran the controller without it and the step did what the operator says.
//!
//! Preconditions are the atoms true before (nearly) every demonstrated step of a controller
//! ([`crate::operators`]), so they hold whatever the demonstrator happened to keep true, not
//! only what the controller needs: on Climb-Measure the demonstrator moves away from a target
//! only once it is measured, so the learned MoveAwayFromObject requires `Measured(?t)` and a
//! plan cannot step back from a target to measure another first. The feasibility sample
//! ([`crate::feasibility`]) runs controllers where the demonstrator did not: the random walks'
//! steps, and every grounding that ran in a sampled state while refusals were tried. Such a
//! step is evidence against the preconditions it violated when its abstract change is exactly
//! the operator's: every add effect false before and true after, every delete effect true
//! before and false after, nothing else changed. A step whose change differs (a hand moved to
//! view a target that is not viewable, and sees nothing) says the missing atom is what makes
//! the effect happen, and is no evidence.
//!
//! Each set of violated preconditions shown by at least [`MIN_SUPPORT`] steps is a candidate,
//! tried by support, if the steps that ran with it violated did the operator's change at least
//! [`RATE_FRACTION`] as often as those with every precondition true: a precondition can be
//! sufficient without being necessary, and then the few runs without it that happen to
//! succeed are outnumbered by those that fail. Dropping it lets the operator through where the steps ran, and also where
//! the simulator refuses or the operator mispredicts
//! ([`crate::selection::unsound`]); it is kept when the steps it explains outnumber the
//! promises it adds. Both kinds of error are counted on the same sample, and they cost
//! differently: a precondition too many makes a task unsolvable (search exhausted), one too few
//! costs refinement a skeleton that fails to refine, after which the next one is tried.
//! [`MIN_SUPPORT`] keeps one misclassified atom in a sampled state from removing a
//! precondition for good, as [`crate::operators::PRE_FRACTION`] does in the demonstrations.

use crate::feasibility::Feasibility;
use crate::operators::GroundAtom;
use crate::selection::{restrict, unsound};
use ivntr_compiler::ir::LiftedAtom;
use ivntr_compiler::value::ObjId;
use ivntr_planner::LiftedOperator;
use std::collections::{BTreeMap, BTreeSet};

/// Steps that must show a set of preconditions unnecessary before it is dropped.
pub const MIN_SUPPORT: usize = 3;

/// A set of preconditions is dropped only if the steps that ran without it did what the
/// operator says at least this fraction as often as the steps with every precondition true.
/// Some runs without a precondition can do it where the precondition is sufficient but not
/// necessary: Measure-Mul's HandViewObject (development seed 1) aimed the hand at a target the
/// robot's pose did not count as viewable in 44 sampled steps, and failed to in 1110, and
/// with Viewable dropped its plans skipped walking to the next target (72 / 22 % solved; with
/// the condition, which keeps it, 100 / 100; with no relaxation at all, 98 / 100). Moving away before measuring, which the demonstrator never
/// did, does what MoveAwayFromObject says about as often as after measuring.
pub const RATE_FRACTION: f64 = 0.5;

/// One dropped set of preconditions.
#[derive(Clone, Debug, PartialEq)]
pub struct Relaxed {
    /// The operator's name.
    pub operator: String,
    /// The preconditions dropped.
    pub dropped: Vec<LiftedAtom>,
    /// Sampled steps that ran without them and changed what the operator says.
    pub support: usize,
}

/// Drops preconditions of `ops` (learned over `chosen`, indices into the `choices` predicate
/// choices) that the feasibility sample shows unnecessary, and says which. Deterministic:
/// operators in order, each one's candidates by support, then in the order of their atoms.
/// `rate`: whether the rate condition ([`RATE_FRACTION`]) applies (`--ablate relax-rate`
/// switches it off).
pub fn relax_preconditions(
    ops: &mut [LiftedOperator],
    choices: usize,
    chosen: &[usize],
    feasibility: &Feasibility,
    rate: bool,
) -> Vec<Relaxed> {
    let mut local = vec![None; choices];
    for (l, &c) in chosen.iter().enumerate() {
        local[c] = Some(l);
    }
    let truth: Vec<BTreeSet<GroundAtom>> = feasibility
        .atoms
        .iter()
        .map(|all| restrict(all, &local))
        .collect();
    let mut base = unsound(ops, choices, chosen, feasibility);
    let mut out = Vec::new();
    for k in 0..ops.len() {
        // Per set of violated preconditions (indices into `pre`), the sampled steps that ran
        // with exactly those violated and did what the operator says, and those that ran with
        // them violated and did something else; the same two counts for the steps with every
        // precondition true (key: the empty set).
        let mut violated: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
        let mut otherwise: BTreeMap<Vec<usize>, usize> = BTreeMap::new();
        let op = &ops[k];
        let steps = feasibility.walked.iter().chain(&feasibility.ran);
        for w in steps.filter(|w| w.controller == op.controller) {
            let (Some(before), Some(after)) = (truth.get(w.before), truth.get(w.after)) else {
                continue;
            };
            if !op
                .distinct
                .iter()
                .all(|&(i, j)| w.objects[i] != w.objects[j])
            {
                continue;
            }
            let ground = |l: &LiftedAtom| -> GroundAtom {
                (
                    l.pred,
                    l.args.iter().map(|&v| w.objects[v]).collect::<Vec<ObjId>>(),
                )
            };
            let adds: BTreeSet<GroundAtom> = op.add.iter().map(ground).collect();
            let dels: BTreeSet<GroundAtom> = op.del.iter().map(ground).collect();
            // Exactly the operator's change: every add false before and true after, every
            // delete true before and false after, nothing else. An effect that already held
            // is no evidence that the operator's change happened: Blocks' Unstack(b, o) runs
            // from the table with any o (the controller lifts b wherever it is), and with
            // `Clear(o)` already true it would have shown `On(b, o)` unnecessary.
            let changed: BTreeSet<&GroundAtom> = before.symmetric_difference(after).collect();
            let as_said = !changed.is_empty()
                && adds
                    .iter()
                    .all(|g| !before.contains(g) && after.contains(g))
                && dels
                    .iter()
                    .all(|g| adds.contains(g) || (before.contains(g) && !after.contains(g)))
                && changed
                    .iter()
                    .all(|g| adds.contains(*g) || dels.contains(*g));
            let missing: Vec<usize> = (0..op.pre.len())
                .filter(|&i| !before.contains(&ground(&op.pre[i])))
                .collect();
            let tally = if as_said {
                &mut violated
            } else {
                &mut otherwise
            };
            *tally.entry(missing).or_default() += 1;
        }
        // How often a step does what the operator says: with these preconditions violated,
        // against with all of them true.
        let said = |key: &[usize]| {
            let yes = violated.get(key).copied().unwrap_or(0) as f64;
            let no = otherwise.get(key).copied().unwrap_or(0) as f64;
            yes / (yes + no).max(1.0)
        };
        let with_all = said(&[]);
        let mut candidates: Vec<(Vec<usize>, usize)> = violated
            .iter()
            .filter(|(missing, n)| {
                !missing.is_empty()
                    && **n >= MIN_SUPPORT
                    && (!rate || said(missing) >= RATE_FRACTION * with_all)
            })
            .map(|(missing, n)| (missing.clone(), *n))
            .collect();
        candidates.sort_by(|a, b| b.1.cmp(&a.1).then_with(|| a.0.cmp(&b.0)));
        // Dropped atoms, by value: indices shift as atoms go.
        let original = ops[k].pre.clone();
        for (missing, support) in candidates {
            let drop: Vec<&LiftedAtom> = missing.iter().map(|&i| &original[i]).collect();
            let kept: Vec<LiftedAtom> = ops[k]
                .pre
                .iter()
                .filter(|a| !drop.contains(a))
                .cloned()
                .collect();
            if kept.len() == ops[k].pre.len() {
                continue;
            }
            let saved = std::mem::replace(&mut ops[k].pre, kept);
            let now = unsound(ops, choices, chosen, feasibility);
            if now < base + support as f64 {
                base = now;
                let dropped: Vec<LiftedAtom> = saved
                    .iter()
                    .filter(|a| !ops[k].pre.contains(a))
                    .cloned()
                    .collect();
                out.push(Relaxed {
                    operator: ops[k].name.clone(),
                    dropped,
                    support,
                });
            } else {
                ops[k].pre = saved;
            }
        }
    }
    out
}
