//! Predicate selection (reference §2.7.2–2.7.3): hill climbing over sets of pool predicates,
//! each set scored by the planning objective J — the expected number of nodes our A* + LM-cut
//! expands to find each demonstration's skeleton with operators learned from the set.
//!
//! For demo d and the k-th goal-reaching skeleton (up to `max_skeletons`):
//! `ρ(Δ) = p (1 − p)^Δ` with `p = 1 − 10⁻⁵` and Δ its distance to the demonstrated skeleton —
//! the steps whose controller or objects differ plus the difference in length (the reference
//! compares lengths only, which a skeleton padded with a useless step satisfies: Satellites
//! then scored HasChemY as not worth selecting, and its infrared readings failed);
//! `p_k = P_notfound · ρ`; J gains `p_k · expanded` (plus `p_k · 10³` for k > 0) and
//! `P_notfound ← P_notfound (1 − ρ)`; finally J gains `P_notfound · 10⁵`. A demo whose task
//! cannot be grounded, or whose heuristic cannot be built, adds `10⁵` and is skipped (the
//! reference keeps planning with a stale heuristic there).

use crate::feasibility::Feasibility;
use crate::labels::EffectVector;
use crate::operators::{
    AtomStep, GroundAtom, OperatorPredicate, OperatorRules, learn_operators_with,
};
use ivntr_compiler::Role;
use ivntr_compiler::eval::{Machine, RuntimeError};
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use ivntr_planner::abstraction::goal_atoms;
use ivntr_planner::demos::Demo;
use ivntr_planner::ground::AbstractTask;
use ivntr_planner::heuristic::HeuristicKind;
use ivntr_planner::search::{Algorithm, SkeletonSearch};
use ivntr_planner::{Abstraction, LiftedOperator};
use std::collections::BTreeSet;

/// Expected nodes charged for a demonstration not solved (reference
/// `neupi_aaai_expected_nodes_upper_bound`).
pub const UPPER_BOUND: f64 = 1e5;

/// A demonstration's skeleton stream stops once the probability that the demonstrated skeleton
/// was not yet found is below this for both distances (after the first skeleton with the
/// demonstration's steps and length, it is 10⁻⁵).
pub const MISS_STOP: f64 = 1e-4;

/// Default [`SelectConfig::max_expanded`]. A demonstration's skeletons take tens to hundreds of
/// expansions under a useful predicate set; sets that leave the goal unreachable in few steps
/// are charged the upper bound once this is spent.
pub const DEFAULT_MAX_EXPANDED: u64 = 5_000;

/// A predicate selection may choose or must keep.
#[derive(Clone, Debug, PartialEq)]
pub struct Choice {
    /// Its name.
    pub name: String,
    /// Argument types.
    pub types: Vec<TypeId>,
    /// Effect vector and binding (invented predicates), or `None` (the spec's given ones:
    /// effects read off the data).
    pub effects: Option<(EffectVector, Vec<usize>)>,
}

/// Selection settings.
#[derive(Clone, Debug, PartialEq)]
pub struct SelectConfig {
    /// Skeletons considered per demonstration.
    pub max_skeletons: u64,
    /// Search nodes expanded per demonstration at most, over all its skeletons. A node budget,
    /// not a deadline, so that J — and the selected set — is the same on a busy machine as on
    /// an idle one.
    pub max_expanded: u64,
    /// Stop once J is below this (reference `domain_aaai_thresh`).
    pub good_enough: f64,
    /// Seed of the search's tie-breaking.
    pub seed: u64,
    /// Demonstrations scored at most (the first ones; default all): J plans each one per
    /// candidate set.
    pub max_demos: usize,
    /// A predicate is added only if it lowers J by more than this many expected nodes per
    /// scored demonstration ([`Score::improves`]): gains below it are noise in the objective,
    /// and each added predicate is one more classifier that can be wrong on new states.
    pub min_gain: f64,
    /// Worker threads scoring the candidates of a round (the result does not depend on it).
    pub threads: usize,
    /// How the candidate sets' operators are learned.
    pub operators: OperatorRules,
    /// Whether the planning cost uses the steps distance (ours) or, ablated
    /// ([`crate::ablation::Ablation::StepsDistance`]), the reference's length distance.
    pub steps_distance: bool,
}

impl Default for SelectConfig {
    fn default() -> Self {
        SelectConfig {
            max_skeletons: 8,
            max_expanded: DEFAULT_MAX_EXPANDED,
            good_enough: 0.0,
            seed: 0,
            max_demos: usize::MAX,
            min_gain: 0.01,
            threads: 1,
            operators: OperatorRules::default(),
            steps_distance: true,
        }
    }
}

/// The spec predicates given to the learner (goal, static, given), by id.
pub fn given_predicates(domain: &Domain) -> Vec<usize> {
    (0..domain.predicates.len())
        .filter(|&p| domain.predicates[p].role != Role::Oracle)
        .collect()
}

/// The true atoms of every state of every demonstration over a list of choices: the given
/// spec predicates first (indices `0..given.len()`), then the pool's.
#[derive(Clone, Debug)]
pub struct AtomTable {
    /// Per demonstration, per state.
    pub atoms: Vec<Vec<BTreeSet<GroundAtom>>>,
}

impl AtomTable {
    /// Evaluates the given spec predicates with the interpreter and appends `pool_atoms` (per
    /// state of every demo, in order; pool index `i` becomes `given.len() + i`).
    pub fn new(
        domain: &Domain,
        demos: &[Demo],
        given: &[usize],
        pool_atoms: Vec<BTreeSet<GroundAtom>>,
    ) -> Result<Self, RuntimeError> {
        let states: Vec<&State> = demos.iter().flat_map(|d| d.states.iter()).collect();
        let mut flat = state_atoms(domain, &states, given, pool_atoms)?.into_iter();
        Ok(AtomTable {
            atoms: demos
                .iter()
                .map(|d| flat.by_ref().take(d.states.len()).collect())
                .collect(),
        })
    }
}

/// The true atoms of the given spec predicates (interpreter) and of the pool (`pool_atoms`,
/// one set per state; pool index `i` becomes `given.len() + i`) in each of `states`.
pub fn state_atoms(
    domain: &Domain,
    states: &[&State],
    given: &[usize],
    pool_atoms: Vec<BTreeSet<GroundAtom>>,
) -> Result<Vec<BTreeSet<GroundAtom>>, RuntimeError> {
    let mut m = Machine::new(domain);
    let mut pool = pool_atoms.into_iter();
    let mut out = Vec::with_capacity(states.len());
    for s in states {
        let mut set = BTreeSet::new();
        for (local, &p) in given.iter().enumerate() {
            let types: Vec<TypeId> = domain.predicates[p]
                .params
                .iter()
                .map(|(_, t)| *t)
                .collect();
            for args in tuples(&types, s) {
                if m.predicate(p, &args, s)? {
                    set.insert((local, args));
                }
            }
        }
        for (i, args) in pool.next().unwrap_or_default() {
            set.insert((given.len() + i, args));
        }
        out.push(set);
    }
    Ok(out)
}

/// Every tuple of objects of the given types (repeats allowed, as in grounding).
pub use ivntr_compiler::abstraction::tuples;

/// An abstraction that answers from a precomputed set of true atoms (one state's).
struct TableAbstraction<'a> {
    names: Vec<String>,
    types: Vec<Vec<TypeId>>,
    /// Per spec predicate, its id here.
    spec: Vec<Option<usize>>,
    truth: &'a BTreeSet<GroundAtom>,
}

/// A set of chosen predicates as the planner sees it: each choice's index in the set (`None`
/// outside it), and the names, argument types and goal-predicate ids of its abstractions.
struct SetView {
    local: Vec<Option<usize>>,
    names: Vec<String>,
    types: Vec<Vec<TypeId>>,
    spec: Vec<Option<usize>>,
}

impl SetView {
    fn new(
        domain: &Domain,
        choices: &[Choice],
        chosen: &[usize],
        goal_of: &dyn Fn(usize) -> Option<usize>,
    ) -> Self {
        let mut local = vec![None; choices.len()];
        for (l, &c) in chosen.iter().enumerate() {
            local[c] = Some(l);
        }
        let spec = (0..domain.predicates.len())
            .map(|p| goal_of(p).and_then(|c| local[c]))
            .collect();
        SetView {
            names: chosen.iter().map(|&c| choices[c].name.clone()).collect(),
            types: chosen.iter().map(|&c| choices[c].types.clone()).collect(),
            spec,
            local,
        }
    }

    /// The abstraction of one state whose true atoms (over the set) are `truth`.
    fn abstraction<'a>(&self, truth: &'a BTreeSet<GroundAtom>) -> TableAbstraction<'a> {
        TableAbstraction {
            names: self.names.clone(),
            types: self.types.clone(),
            spec: self.spec.clone(),
            truth,
        }
    }
}

impl Abstraction for TableAbstraction<'_> {
    fn len(&self) -> usize {
        self.names.len()
    }
    fn name(&self, pred: usize) -> &str {
        &self.names[pred]
    }
    fn arg_types(&self, pred: usize) -> &[TypeId] {
        &self.types[pred]
    }
    fn holds(&mut self, pred: usize, args: &[ObjId], _: &State) -> Result<bool, RuntimeError> {
        Ok(self.truth.contains(&(pred, args.to_vec())))
    }
    fn spec_id(&self, spec_pred: usize) -> Option<usize> {
        self.spec.get(spec_pred).copied().flatten()
    }
}

/// Restricts atoms to the chosen predicates, renumbered in the order of `chosen`.
pub(crate) fn restrict(
    set: &BTreeSet<GroundAtom>,
    local: &[Option<usize>],
) -> BTreeSet<GroundAtom> {
    set.iter()
        .filter_map(|(p, a)| local.get(*p).copied().flatten().map(|l| (l, a.clone())))
        .collect()
}

/// The operators learned from the chosen predicates (indices into `choices`), and the table
/// restricted to them.
pub fn operators_for(
    domain: &Domain,
    demos: &[Demo],
    choices: &[Choice],
    table: &AtomTable,
    chosen: &[usize],
    rules: OperatorRules,
) -> (Vec<LiftedOperator>, Vec<Vec<BTreeSet<GroundAtom>>>) {
    let mut local = vec![None; choices.len()];
    for (l, &c) in chosen.iter().enumerate() {
        local[c] = Some(l);
    }
    let atoms: Vec<Vec<BTreeSet<GroundAtom>>> = table
        .atoms
        .iter()
        .map(|per| per.iter().map(|s| restrict(s, &local)).collect())
        .collect();
    let preds: Vec<OperatorPredicate> = chosen
        .iter()
        .map(|&c| OperatorPredicate {
            types: choices[c].types.clone(),
            effects: choices[c].effects.clone(),
        })
        .collect();
    let steps: Vec<AtomStep> = demos
        .iter()
        .zip(&atoms)
        .flat_map(|(d, per)| {
            d.actions.iter().enumerate().map(move |(i, a)| AtomStep {
                controller: a.controller,
                objects: &a.objects,
                before: &per[i],
                after: &per[i + 1],
            })
        })
        .collect();
    (learn_operators_with(domain, &preds, &steps, rules), atoms)
}

/// The objective of a predicate set, three ways. `by_steps` finds a demonstration when a
/// skeleton has its steps (controllers and objects, in any order); `by_near` is the number of
/// steps by which the closest skeleton found differs from the demonstration's (the whole
/// demonstration when none is found), summed over demonstrations; `by_length`, the reference's
/// J, finds a demonstration when a skeleton has its length; `missed` counts the demonstrations
/// for which no skeleton was found at all.
///
/// Sets compare by `stuck` first (larger tasks whose goal the operators cannot reach,
/// [`crate::larger`]), then by `missed`: a demonstration is proof that its task can be solved,
/// so a set whose operators cannot even reach its goal is wrong about the domain, however few
/// groundings it lets through that the simulator refuses. Then by the planning cost
/// ([`Score::cost`]), `by_steps` × (`unsound` + 1), then `by_near`, then `by_length`.
///
/// Soundness and `by_steps` are weighed against each other rather than ranked, because either
/// strict order failed. Soundness first let Satellites (development seed 2) add a "has not
/// taken a reading yet" flag that every Use* operator deletes and none adds, and a camera
/// precondition on having shot chemical X oneself: both forbid refused groundings, and together
/// they left 28 of the first 100 demonstrations unreachable (the `missed` measure now rejects
/// that); and with 60 or 200 demonstrations (seed 1) it added a binary "not yet calibrated at
/// o" that cut the refused groundings allowed by a fifth but multiplied `by_steps` by 4.7, and
/// whose classifier failed on the larger test tasks (2/10 solved). `by_steps` first, in turn,
/// left out Drones' OnPad and PadFree, wanted for soundness alone (they cut the refused
/// groundings allowed from 1452 to 136, with `by_steps` unchanged), because a "left this pad"
/// predicate moved `by_steps` by 12% first (development seed 1: 60% train, 0% test; with the
/// cost, 100% and 100%). Length alone is satisfied by a skeleton padded with a useless step,
/// which made Satellites' selection skip HasChemY and its infrared readings fail. But
/// `by_steps` moves only once some skeleton reproduces a demonstration exactly, which can take
/// several predicates at once: in a domain whose steps choose among interchangeable objects
/// (which free pad to land on), every set one predicate away from the start had the upper
/// bound for every demonstration, and `by_length` then chose flags that shorten skeletons (a
/// nullary "something flew" predicate) over the predicates the plans need. `by_near` counts
/// each step closer to the demonstration, one predicate at a time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Score {
    /// Larger tasks ([`crate::larger`]) whose goal no skeleton reaches within the node budget:
    /// the set's operators use up what a routine needs, so a task that needs it once more
    /// than a demonstration did cannot be planned.
    pub stuck: f64,
    /// Demonstrations for which no skeleton was found (unreachable, or beyond the search
    /// budget).
    pub missed: f64,
    /// J with the steps distance.
    pub by_steps: f64,
    /// Groundings the simulator refused in sampled demonstration states that the set's
    /// operators allow, plus walked steps that change an atom no applicable operator's
    /// effects mention ([`crate::feasibility`]): both are promises of the abstraction that
    /// refinement cannot keep.
    pub unsound: f64,
    /// Summed distance of the closest skeleton to the demonstration.
    pub by_near: f64,
    /// J with the length distance (the reference's).
    pub by_length: f64,
}

impl Score {
    /// Whether `self` is better than `other` (lexicographic: stuck larger tasks, missed
    /// demonstrations, cost, nearness, length).
    pub fn better(&self, other: &Score) -> bool {
        self.tiers() < other.tiers()
    }

    /// The planning cost: `by_steps` × (`unsound` + 1). The search effort to reach the
    /// demonstrations' skeletons and the groundings allowed that the simulator refuses trade
    /// against each other relatively — halving the refused groundings is worth doubling the
    /// expected nodes — since at planning time each refused grounding the operators allow is a
    /// skeleton branch that refinement must sample and abandon.
    pub fn cost(&self) -> f64 {
        self.by_steps * (self.unsound + 1.0)
    }

    fn tiers(&self) -> [f64; TIERS] {
        [
            self.stuck,
            self.missed,
            self.cost(),
            self.by_near,
            self.by_length,
        ]
    }

    /// How `self` improves on `other` within `tol`: the first of the five measures that differs
    /// by more than its tolerance decides — `Some(k)` if it is lower there (k = 0 stuck,
    /// 1 missed, 2 cost, 3 nearness, 4 length), `None` if it is higher or none differs. Differences
    /// within the tolerance are noise of the estimate: the next measure then tells the sets
    /// apart.
    pub fn gain(&self, other: &Score, tol: &Tolerance) -> Option<usize> {
        let (a, b, t) = (self.tiers(), other.tiers(), tol.tiers());
        for k in 0..TIERS {
            if a[k] < b[k] - t[k] {
                return Some(k);
            }
            if a[k] > b[k] + t[k] {
                return None;
            }
        }
        None
    }
}

/// How much each measure of a [`Score`] must improve to count (see [`Score::gain`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// For `stuck`.
    pub stuck: f64,
    /// For `missed`.
    pub missed: f64,
    /// For the planning cost ([`Score::cost`]).
    pub cost: f64,
    /// For `by_near`.
    pub near: f64,
    /// For `by_length`.
    pub length: f64,
}

impl Tolerance {
    /// `min_gain` per scored demonstration, and for the two expected-node measures at least
    /// [`RELATIVE_TOLERANCE`] of the current value: with interchangeable objects (which free pad
    /// to land on, which drone photographs which site) whether a demonstration's exact skeleton
    /// is among the first few found is partly luck of the search order, and a set that makes
    /// skeletons much nearer the demonstrations could lose a demonstration or two to it. The
    /// cost scales `by_steps` by the refused groundings allowed, and so does its absolute
    /// tolerance. Missed demonstrations: [`MISSED_TOLERANCE`] of those scored, or one,
    /// whichever is more, so that a classifier wrong in one demonstration's state does not
    /// keep the right predicate out. Stuck larger tasks: [`STUCK_TOLERANCE`] of `larger`, or
    /// none (half a task), whichever is more.
    pub fn new(best: &Score, demos: usize, larger: usize, min_gain: f64) -> Self {
        let abs = min_gain * demos as f64;
        Tolerance {
            stuck: (STUCK_TOLERANCE * larger as f64).max(0.5),
            missed: (MISSED_TOLERANCE * demos as f64).max(0.5),
            cost: (abs * (best.unsound + 1.0)).max(RELATIVE_TOLERANCE * best.cost()),
            near: abs,
            length: abs.max(RELATIVE_TOLERANCE * best.by_length),
        }
    }

    fn tiers(&self) -> [f64; TIERS] {
        [self.stuck, self.missed, self.cost, self.near, self.length]
    }
}

/// The measures of a [`Score`], in the order they decide.
const TIERS: usize = 5;

/// The index of the planning cost among [`Score`]'s measures.
const COST_TIER: usize = 2;

/// Differences in stuck larger tasks up to this fraction of them count as ties: a classifier
/// wrong on one larger task's initial state (more objects than it was trained on) should not
/// keep the right predicate out, while a set that uses up a routine is stuck on every task
/// that needs the routine twice.
pub const STUCK_TOLERANCE: f64 = 0.1;

/// Differences of J below this fraction count as ties ([`Tolerance::new`]).
pub const RELATIVE_TOLERANCE: f64 = 0.01;

/// Differences in missed demonstrations below this fraction of the scored ones count as ties.
pub const MISSED_TOLERANCE: f64 = 0.01;

/// J of a set of chosen predicates. `goal_of` maps a spec predicate id to its choice index.
#[allow(clippy::too_many_arguments)]
pub fn score(
    domain: &Domain,
    demos: &[Demo],
    choices: &[Choice],
    table: &AtomTable,
    chosen: &[usize],
    goal_of: &dyn Fn(usize) -> Option<usize>,
    feasibility: &Feasibility,
    cfg: &SelectConfig,
) -> Score {
    score_within(
        domain,
        demos,
        choices,
        table,
        chosen,
        goal_of,
        feasibility,
        cfg,
        f64::INFINITY,
        &|_, _| Bound::Full,
    )
    .unwrap_or(Score {
        stuck: f64::INFINITY,
        missed: f64::INFINITY,
        by_steps: f64::INFINITY,
        unsound: f64::INFINITY,
        by_near: f64::INFINITY,
        by_length: f64::INFINITY,
    })
}

/// How many of the refused groundings the operators `ops` of the set `chosen` allow, plus how
/// many walked steps ([`crate::feasibility::Walked`]) change an atom that no applicable
/// operator's effects mention.
pub(crate) fn unsound(
    ops: &[LiftedOperator],
    choices: usize,
    chosen: &[usize],
    feasibility: &Feasibility,
) -> f64 {
    let mut local = vec![None; choices];
    for (l, &c) in chosen.iter().enumerate() {
        local[c] = Some(l);
    }
    let mut truth: Vec<Option<BTreeSet<GroundAtom>>> = vec![None; feasibility.states.len()];
    let mut n = 0usize;
    for r in &feasibility.refused {
        let Some(all) = feasibility.atoms.get(r.state) else {
            continue;
        };
        let t = truth[r.state].get_or_insert_with(|| restrict(all, &local));
        let allowed = ops.iter().any(|op| {
            op.controller == r.controller
                && op
                    .distinct
                    .iter()
                    .all(|&(i, j)| r.objects[i] != r.objects[j])
                && op.pre.iter().all(|a| {
                    let args: Vec<ObjId> = a.args.iter().map(|&v| r.objects[v]).collect();
                    t.contains(&(a.pred, args))
                })
        });
        n += allowed as usize;
    }
    // A walked step that every applicable operator of its controller mispredicts: an atom
    // changed that the operator's effects do not mention. (A step no operator allows, or one
    // whose add effects did not happen, is the abstraction's incompleteness or the proposal's
    // failure, which refinement answers by not taking it or by sampling again.)
    for w in &feasibility.walked {
        let (Some(b), Some(a)) = (
            feasibility.atoms.get(w.before),
            feasibility.atoms.get(w.after),
        ) else {
            continue;
        };
        truth[w.before].get_or_insert_with(|| restrict(b, &local));
        truth[w.after].get_or_insert_with(|| restrict(a, &local));
        let (Some(before), Some(after)) = (&truth[w.before], &truth[w.after]) else {
            continue;
        };
        let changed: Vec<&GroundAtom> = before.symmetric_difference(after).collect();
        if changed.is_empty() {
            continue;
        }
        let ground = |l: &LiftedAtom| -> GroundAtom {
            (l.pred, l.args.iter().map(|&v| w.objects[v]).collect())
        };
        let mut applicable = false;
        let mut predicted = false;
        for op in ops.iter().filter(|op| op.controller == w.controller) {
            let holds = op
                .distinct
                .iter()
                .all(|&(i, j)| w.objects[i] != w.objects[j])
                && op.pre.iter().all(|l| before.contains(&ground(l)));
            if !holds {
                continue;
            }
            applicable = true;
            let mentioned: BTreeSet<GroundAtom> =
                op.add.iter().chain(&op.del).map(ground).collect();
            if changed.iter().all(|g| mentioned.contains(*g)) {
                predicted = true;
                break;
            }
        }
        n += (applicable && !predicted) as usize;
    }
    n as f64
}

/// How many of the feasibility sample's larger tasks ([`crate::larger`]) the operators `ops`
/// of the set `chosen` cannot plan: a goal atom without a predicate, no skeleton (a goal atom
/// unreachable), none within `cfg.max_expanded` nodes, or a rehearsed step there that the set
/// does not keep ([`keeps`]). Counting stops once it exceeds `give_up`, which the caller would
/// reject anyway.
#[allow(clippy::too_many_arguments)]
pub(crate) fn stuck(
    domain: &Domain,
    ops: &[LiftedOperator],
    choices: &[Choice],
    chosen: &[usize],
    goal_of: &dyn Fn(usize) -> Option<usize>,
    feasibility: &Feasibility,
    cfg: &SelectConfig,
    give_up: f64,
) -> f64 {
    if feasibility.larger.is_empty() {
        return 0.0;
    }
    let view = SetView::new(domain, choices, chosen, goal_of);
    let mut unkept = BTreeSet::new();
    for trial in &feasibility.trials {
        if !unkept.contains(&trial.task) && !keeps(ops, &view.local, feasibility, trial) {
            unkept.insert(trial.task);
        }
    }
    let mut n = 0.0;
    for (i, t) in feasibility.larger.iter().enumerate() {
        if unkept.contains(&i) || larger_plan(domain, ops, &view, feasibility, t, cfg).is_none() {
            n += 1.0;
            if n > give_up {
                break;
            }
        }
    }
    n
}

/// Whether the operators `ops` (over the set whose choices `local` numbers) keep what they
/// promise at the rehearsed step `trial` ([`crate::rehearsal`]): no operator of its controller
/// applies in the state before it, or one that applies is kept by one of the proposals that
/// ran: its add effects true after it and its delete effects false, what refinement checks of
/// a step. (Atoms the operator does not mention may change: with more objects a move changes
/// atoms of objects outside its arguments, which no lifted operator over them can state, and
/// refinement minds them only where a later step needs them.) A set that promises a step which
/// none of the regressors' proposals delivers is one whose refinement fails there, as the
/// learned planner's would on such a task.
fn keeps(
    ops: &[LiftedOperator],
    local: &[Option<usize>],
    feasibility: &Feasibility,
    trial: &crate::feasibility::Trial,
) -> bool {
    let truth = |i: usize| feasibility.atoms.get(i).map(|all| restrict(all, local));
    let Some(before) = truth(trial.before) else {
        return true;
    };
    let ground = |l: &LiftedAtom| -> Option<GroundAtom> {
        let args: Option<Vec<ObjId>> = l
            .args
            .iter()
            .map(|&v| trial.objects.get(v).copied())
            .collect();
        Some((l.pred, args?))
    };
    let applicable: Vec<&LiftedOperator> = ops
        .iter()
        .filter(|op| {
            op.controller == trial.controller
                && op.vars.len() == trial.objects.len()
                && op
                    .distinct
                    .iter()
                    .all(|&(i, j)| trial.objects[i] != trial.objects[j])
                && op
                    .pre
                    .iter()
                    .all(|l| ground(l).is_some_and(|g| before.contains(&g)))
        })
        .collect();
    if applicable.is_empty() {
        return true;
    }
    let afters: Vec<BTreeSet<GroundAtom>> = trial.afters.iter().filter_map(|&i| truth(i)).collect();
    applicable.iter().any(|op| {
        let add: BTreeSet<GroundAtom> = op.add.iter().filter_map(ground).collect();
        let del: BTreeSet<GroundAtom> = op.del.iter().filter_map(ground).collect();
        afters.iter().any(|after| {
            add.iter().all(|g| after.contains(g)) && del.iter().all(|g| !after.contains(g))
        })
    })
}

/// The steps of the first skeleton that the operators `ops` of the set `chosen` find for the
/// larger task `task` within `cfg.max_expanded` nodes, each the lifted operator and the objects
/// bound to its variables, or `None` where [`stuck`] counts the task unplanned.
#[allow(clippy::too_many_arguments)]
pub(crate) fn larger_skeleton_of(
    domain: &Domain,
    ops: &[LiftedOperator],
    choices: &[Choice],
    chosen: &[usize],
    goal_of: &dyn Fn(usize) -> Option<usize>,
    feasibility: &Feasibility,
    task: &crate::feasibility::LargerTask,
    cfg: &SelectConfig,
) -> Option<Vec<(LiftedOperator, Vec<ObjId>)>> {
    let view = SetView::new(domain, choices, chosen, goal_of);
    let (task, plan) = larger_plan(domain, ops, &view, feasibility, task, cfg)?;
    Some(
        plan.iter()
            .map(|&o| {
                let g = &task.ops[o];
                (task.lifted[g.lifted].clone(), g.objects.clone())
            })
            .collect(),
    )
}

/// The abstract task of the larger task `t` under the set `view` and the first skeleton its
/// operators find there, as ground operator ids of that task.
fn larger_plan(
    domain: &Domain,
    ops: &[LiftedOperator],
    view: &SetView,
    feasibility: &Feasibility,
    t: &crate::feasibility::LargerTask,
    cfg: &SelectConfig,
) -> Option<(AbstractTask, Vec<usize>)> {
    let all = feasibility.atoms.get(t.state)?;
    let state = feasibility.states.get(t.state)?;
    let truth = restrict(all, &view.local);
    let mut abs = view.abstraction(&truth);
    let goal = goal_atoms(domain, &abs, &t.goal).ok()?;
    let task = AbstractTask::new(&mut abs, ops, state, &goal).ok()?;
    let mut search = SkeletonSearch::new(
        &task,
        HeuristicKind::LmCut,
        Algorithm::Astar,
        cfg.seed,
        1,
        domain.plan.horizon,
    );
    search.limit_expansions(cfg.max_expanded);
    let plan = search.next_skeleton(None).ok()?;
    drop(search);
    Some((task, plan))
}

/// The controller and objects of ground operator `o` of `task` (its arguments beyond the
/// controller's, if any, left out).
fn step_of(domain: &Domain, task: &AbstractTask, o: usize) -> (usize, Vec<ObjId>) {
    let g = &task.ops[o];
    let c = task.lifted[g.lifted].controller;
    let n = domain.controllers[c].args.len().min(g.objects.len());
    (c, g.objects[..n].to_vec())
}

/// What one demonstration contributes to J is a function of its abstract task and its steps:
/// the initial atoms, the goal, the objects and the demonstrated steps. Demonstrations that
/// agree on all four are planned once.
type DemoKey = (
    BTreeSet<GroundAtom>,
    Vec<(usize, Vec<ObjId>)>,
    Vec<TypeId>,
    Vec<(usize, Vec<ObjId>)>,
);

/// How far to score a set: in full, not at all, or until its partial `by_steps` or its partial
/// `missed` exceeds a bound (both only grow with each demonstration, so such a set cannot beat
/// it).
pub(crate) enum Bound {
    /// Score every demonstration.
    Full,
    /// Score none: the set has lost already.
    Abandon,
    /// Abandon once `by_steps` exceeds the first or `missed` the second.
    Steps(f64, f64),
    /// Abandon once `missed` exceeds this.
    Missed(f64),
}

/// [`score`], abandoned (`None`) where `bound`, given the set's soundness and its stuck larger
/// tasks (both known before any demonstration is planned), says so.
#[allow(clippy::too_many_arguments)]
fn score_within(
    domain: &Domain,
    demos: &[Demo],
    choices: &[Choice],
    table: &AtomTable,
    chosen: &[usize],
    goal_of: &dyn Fn(usize) -> Option<usize>,
    feasibility: &Feasibility,
    cfg: &SelectConfig,
    max_stuck: f64,
    bound: &dyn Fn(f64, f64) -> Bound,
) -> Option<Score> {
    let (ops, atoms) = operators_for(domain, demos, choices, table, chosen, cfg.operators);
    let refused = unsound(&ops, choices.len(), chosen, feasibility);
    let stuck = stuck(
        domain,
        &ops,
        choices,
        chosen,
        goal_of,
        feasibility,
        cfg,
        max_stuck,
    );
    let (limit, max_missed) = match bound(refused, stuck) {
        Bound::Full => (f64::INFINITY, f64::INFINITY),
        Bound::Abandon => return None,
        Bound::Steps(b, m) => (b, m),
        Bound::Missed(m) => (f64::INFINITY, m),
    };
    let mut memo: std::collections::HashMap<DemoKey, (f64, f64, f64, f64)> = Default::default();
    let view = SetView::new(domain, choices, chosen, goal_of);
    let p: f64 = 1.0 - 1e-5;
    let mut total = Score {
        stuck,
        unsound: refused,
        ..Score::default()
    };
    for (d, per) in demos.iter().zip(&atoms) {
        if total.by_steps > limit || total.missed > max_missed {
            return None;
        }
        // The demonstration's steps as a multiset of (controller, objects).
        let mut demo: Vec<(usize, Vec<ObjId>)> = d
            .actions
            .iter()
            .map(|a| (a.controller, a.objects.clone()))
            .collect();
        demo.sort();
        let key: DemoKey = (
            per[0].clone(),
            d.task
                .goal
                .iter()
                .map(|g| (g.pred, g.args.clone()))
                .collect(),
            d.states[0].objects.types.clone(),
            demo.clone(),
        );
        if let Some(&(by_steps, by_near, by_length, missed)) = memo.get(&key) {
            total.by_steps += by_steps;
            total.by_near += by_near;
            total.by_length += by_length;
            total.missed += missed;
            continue;
        }
        let contribution = (|| {
            let mut abs = view.abstraction(&per[0]);
            let Ok(goal) = goal_atoms(domain, &abs, &d.task.goal) else {
                return (UPPER_BOUND, demo.len() as f64, UPPER_BOUND, 1.0);
            };
            let Ok(task) = AbstractTask::new(&mut abs, &ops, &d.states[0], &goal) else {
                return (UPPER_BOUND, demo.len() as f64, UPPER_BOUND, 1.0);
            };
            let mut search = SkeletonSearch::new(
                &task,
                HeuristicKind::LmCut,
                Algorithm::Astar,
                cfg.seed,
                cfg.max_skeletons,
                domain.plan.horizon,
            );
            search.limit_expansions(cfg.max_expanded);
            let (mut miss_len, mut miss_set) = (1.0, 1.0);
            let (mut exp_len, mut exp_set) = (0.0, 0.0);
            let mut near = demo.len();
            let mut k = 0;
            // Once both distances have found the demonstration (each miss probability below
            // MISS_STOP), further skeletons change this demonstration's J by less than
            // MISS_STOP · (nodes + 10³) each; the stream stops there instead of running to
            // `max_skeletons`, which made selection enumerate ~40 skeletons per demonstration.
            while miss_len >= MISS_STOP || miss_set >= MISS_STOP {
                let Ok(plan) = search.next_skeleton(None) else {
                    break;
                };
                let nodes = search.stats.expanded as f64;
                let backtrack = if k > 0 { 1e3 } else { 0.0 };
                // The reference's distance: the difference in length.
                let rho = p * (1.0 - p).powi(plan.len().abs_diff(d.actions.len()) as i32);
                let pk = miss_len * rho;
                exp_len += pk * (nodes + backtrack);
                miss_len *= 1.0 - rho;
                // Ours: steps in one skeleton and not the other (as multisets, so a reordering of
                // independent steps still matches).
                let mut steps: Vec<(usize, Vec<ObjId>)> =
                    plan.iter().map(|&o| step_of(domain, &task, o)).collect();
                steps.sort();
                let delta = multiset_distance(&steps, &demo);
                near = near.min(delta);
                let rho = p * (1.0 - p).powi(delta as i32);
                let pk = miss_set * rho;
                exp_set += pk * (nodes + backtrack);
                miss_set *= 1.0 - rho;
                k += 1;
            }

            let by_length = exp_len + miss_len * UPPER_BOUND;
            (
                if cfg.steps_distance {
                    exp_set + miss_set * UPPER_BOUND
                } else {
                    by_length
                },
                near as f64,
                by_length,
                if k == 0 { 1.0 } else { 0.0 },
            )
        })();
        memo.insert(key, contribution);
        total.by_steps += contribution.0;
        total.by_near += contribution.1;
        total.by_length += contribution.2;
        total.missed += contribution.3;
    }
    Some(total)
}

/// Elements in one sorted list and not the other, with multiplicity.
fn multiset_distance<T: Ord>(a: &[T], b: &[T]) -> usize {
    let (mut i, mut j, mut n) = (0, 0, 0);
    while i < a.len() && j < b.len() {
        match a[i].cmp(&b[j]) {
            std::cmp::Ordering::Equal => {
                i += 1;
                j += 1;
            }
            std::cmp::Ordering::Less => {
                n += 1;
                i += 1;
            }
            std::cmp::Ordering::Greater => {
                n += 1;
                j += 1;
            }
        }
    }
    n + (a.len() - i) + (b.len() - j)
}

/// One step of the hill climb, for a report.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The choice added.
    pub added: usize,
    /// The objective after adding it.
    pub score: Score,
}

/// The best of `left` to add to `chosen` (its index in `left`, and J with it), among those
/// that improve on `best` ([`Score::gain`]): an improvement in an earlier measure beats one in
/// a later; within a measure the lower value, then the later measures, then the lower index.
/// `None` when none improves.
///
/// Candidates are scored on `cfg.threads` workers. Each score is abandoned part way once its
/// partial cost exceeds what could still win — the round's winner's when that one improves the
/// cost itself, else what is within the tolerance of `best` — which is exact, as soundness is
/// known before any demonstration is planned and J only grows demonstration by demonstration:
/// the answer is the same for every thread count and order of completion.
#[allow(clippy::too_many_arguments)]
fn best_addition(
    domain: &Domain,
    demos: &[Demo],
    choices: &[Choice],
    table: &AtomTable,
    chosen: &[usize],
    left: &[usize],
    goal_of: &(dyn Fn(usize) -> Option<usize> + Sync),
    feasibility: &Feasibility,
    cfg: &SelectConfig,
    best: &Score,
    tol: &Tolerance,
) -> Option<(usize, Score)> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    // The round's winner: index, score and the measure it improves.
    let round: std::sync::Mutex<Option<(usize, Score, usize)>> = std::sync::Mutex::new(None);
    let ceiling = best.cost() + tol.cost;
    let rank = |j: &Score, k: usize, i: usize| {
        let t = j.tiers();
        (k, t[k], t[0], t[1], t[2], t[3], t[4], i)
    };
    // Stuck larger tasks are the first measure and known before any demonstration is
    // planned: a set stuck on more than this cannot gain, and one stuck on fewer than
    // `stuck_floor` gains there whatever its other measures.
    let max_stuck = best.stuck + tol.stuck;
    let stuck_floor = best.stuck - tol.stuck;
    // A set that misses more demonstrations than this cannot gain (missed is the first measure,
    // and only grows with each demonstration). One that misses fewer than `floor` gains there
    // whatever its other measures, so it is scored in full; `floor` is below zero, and the
    // bounds on soundness and steps are exact, whenever `best` misses at most the tolerance.
    let max_missed = best.missed + tol.missed;
    let floor = best.missed - tol.missed;
    let work = || {
        loop {
            let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let Some(&c) = left.get(i) else { break };
            let bound = |unsound: f64, stuck: f64| {
                if stuck > max_stuck {
                    return Bound::Abandon;
                }
                if stuck < stuck_floor {
                    return Bound::Full;
                }
                if floor > 0.0 {
                    // Could gain on missed demonstrations whatever its other measures.
                    return Bound::Missed(max_missed);
                }
                // Missed cannot gain, so a set wins only by improving the cost, or by tying it
                // (within the tolerance) and improving a later measure: either way its cost
                // stays under the ceiling, or under the round winner's when that one improves
                // the cost itself. With its soundness known, that bounds its `by_steps`.
                let r = round.lock().unwrap_or_else(|p| p.into_inner());
                let cost = match *r {
                    Some((_, b, COST_TIER)) => b.cost(),
                    _ => ceiling,
                };
                Bound::Steps(cost / (unsound + 1.0), max_missed)
            };
            let mut with = chosen.to_vec();
            with.push(c);
            let Some(j) = score_within(
                domain,
                demos,
                choices,
                table,
                &with,
                goal_of,
                feasibility,
                cfg,
                max_stuck,
                &bound,
            ) else {
                continue;
            };
            let Some(k) = j.gain(best, tol) else {
                continue;
            };
            let mut r = round.lock().unwrap_or_else(|p| p.into_inner());
            let wins = match *r {
                None => true,
                Some((w, b, kb)) => {
                    let (x, y) = (rank(&j, k, i), rank(&b, kb, w));
                    x.partial_cmp(&y) == Some(std::cmp::Ordering::Less)
                }
            };
            if wins {
                *r = Some((i, j, k));
            }
        }
    };
    std::thread::scope(|s| {
        for _ in 1..cfg.threads.max(1) {
            s.spawn(work);
        }
        work();
    });
    let r = round.into_inner().unwrap_or_else(|p| p.into_inner());
    r.map(|(i, j, _)| (i, j))
}

/// Hill climbing from `start` (always kept): at each level add the candidate that improves the
/// objective most ([`Score::better`]), if it improves it by more than `cfg.min_gain` per
/// demonstration ([`Score::improves`]); stop when none does or `by_steps` is good enough.
/// Returns the chosen indices, the final objective and the climb.
#[allow(clippy::too_many_arguments)]
pub fn select(
    domain: &Domain,
    demos: &[Demo],
    choices: &[Choice],
    table: &AtomTable,
    start: &[usize],
    candidates: &[usize],
    goal_of: &(dyn Fn(usize) -> Option<usize> + Sync),
    feasibility: &Feasibility,
    cfg: &SelectConfig,
) -> (Vec<usize>, Score, Vec<Step>) {
    // Score on the first demonstrations only: the reference scores all of them, which on 500
    // demonstrations made one climb take many minutes here for the same choices.
    let k = demos.len().min(cfg.max_demos.max(1));
    let (demos, table) = (
        &demos[..k],
        &AtomTable {
            atoms: table.atoms[..k].to_vec(),
        },
    );
    let mut chosen = start.to_vec();
    let mut best = score(
        domain,
        demos,
        choices,
        table,
        &chosen,
        goal_of,
        feasibility,
        cfg,
    );
    let mut steps = Vec::new();
    let mut left: Vec<usize> = candidates.to_vec();
    while best.by_steps > cfg.good_enough && !left.is_empty() {
        let tol = Tolerance::new(&best, demos.len(), feasibility.larger.len(), cfg.min_gain);
        let round = best_addition(
            domain,
            demos,
            choices,
            table,
            &chosen,
            &left,
            goal_of,
            feasibility,
            cfg,
            &best,
            &tol,
        );
        match round {
            Some((i, j)) => {
                let c = left.remove(i);
                chosen.push(c);
                best = j;
                steps.push(Step { added: c, score: j });
            }
            _ => break,
        }
    }
    (chosen, best, steps)
}
