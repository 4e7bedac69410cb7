//! Grounding: the abstract planning task of one concrete task.
//!
//! Every lifted operator is grounded over the task's objects (repeated objects allowed, as in
//! the reference), pruning early on static preconditions: a predicate no operator adds or
//! deletes keeps its initial truth, so a grounding whose static precondition is false in the
//! initial state can never apply. Relaxed reachability then drops operators that can never
//! become applicable, and a goal outside the relaxed reachable set is reported as unreachable
//! before any search.

use crate::abstraction::{Abstraction, LiftedOperator};
use fixedbitset::FixedBitSet;
use ivntr_compiler::eval::RuntimeError;
use ivntr_compiler::ir::LiftedAtom;
use ivntr_compiler::state::{GroundAtom, State};
use ivntr_compiler::value::ObjId;
use std::collections::HashMap;

/// Index of a fact (a ground atom) of an [`AbstractTask`].
pub type FactId = usize;
/// Index of a ground operator of an [`AbstractTask`].
pub type OpId = usize;

/// A ground operator.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GroundOp {
    /// The lifted operator.
    pub lifted: usize,
    /// Objects bound to its variables, in order.
    pub objects: Vec<ObjId>,
    /// Preconditions (static ones included: refinement checks them).
    pub pre: Vec<FactId>,
    /// Add effects.
    pub add: Vec<FactId>,
    /// Delete effects (adds win when both).
    pub del: Vec<FactId>,
}

/// An abstract state: which facts hold.
pub type AbstractState = FixedBitSet;

/// The abstract task: facts, ground operators, initial state, goal.
#[derive(Clone, Debug)]
pub struct AbstractTask {
    /// Facts by id.
    pub facts: Vec<GroundAtom>,
    index: HashMap<GroundAtom, FactId>,
    /// Ground operators that are relaxed-reachable and change something.
    pub ops: Vec<GroundOp>,
    /// The lifted operators they come from.
    pub lifted: Vec<LiftedOperator>,
    /// The initial abstract state.
    pub init: AbstractState,
    /// Goal facts.
    pub goal: Vec<FactId>,
}

/// Why there is no abstract task to search.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GroundError {
    /// The goal is not reachable even ignoring delete effects.
    #[error("the goal is unreachable: {missing} cannot be achieved by any operator")]
    Unreachable {
        /// The first unreachable goal atom, named.
        missing: String,
    },
    /// A classifier failed.
    #[error("{0}")]
    Runtime(#[from] RuntimeError),
}

impl AbstractTask {
    /// The fact of an atom, if it is one of this task's facts.
    pub fn fact(&self, atom: &GroundAtom) -> Option<FactId> {
        self.index.get(atom).copied()
    }

    /// A task from ground parts, for callers that ground elsewhere (and for tests). Facts are
    /// `facts`; operators refer to them by index.
    pub fn from_parts(
        facts: Vec<GroundAtom>,
        ops: Vec<GroundOp>,
        lifted: Vec<LiftedOperator>,
        init: &[FactId],
        goal: Vec<FactId>,
    ) -> Self {
        let index = facts
            .iter()
            .cloned()
            .enumerate()
            .map(|(i, f)| (f, i))
            .collect();
        let mut bits = FixedBitSet::with_capacity(facts.len());
        for &f in init {
            bits.insert(f);
        }
        AbstractTask {
            facts,
            index,
            ops,
            lifted,
            init: bits,
            goal,
        }
    }

    /// Whether `op` applies in `s`.
    pub fn applicable(&self, op: OpId, s: &AbstractState) -> bool {
        self.ops[op].pre.iter().all(|&f| s.contains(f))
    }

    /// The successor of `s` under `op`: deletes first, then adds.
    pub fn apply(&self, op: OpId, s: &AbstractState) -> AbstractState {
        let mut next = s.clone();
        for &f in &self.ops[op].del {
            next.set(f, false);
        }
        for &f in &self.ops[op].add {
            next.insert(f);
        }
        next
    }

    /// Whether the goal holds in `s`.
    pub fn is_goal(&self, s: &AbstractState) -> bool {
        self.goal.iter().all(|&f| s.contains(f))
    }

    /// `name(obj ...)` of a ground operator, with the task's object names.
    pub fn op_name(&self, op: OpId, names: &[String]) -> String {
        let g = &self.ops[op];
        let mut s = self.lifted[g.lifted].name.clone();
        for &o in &g.objects {
            s.push(' ');
            s.push_str(&names[o as usize]);
        }
        s
    }

    /// Grounds `operators` over `state`'s objects for `goal`.
    pub fn new(
        abstraction: &mut dyn Abstraction,
        operators: &[LiftedOperator],
        state: &State,
        goal: &[GroundAtom],
    ) -> Result<Self, GroundError> {
        let objects = &state.objects;
        // Predicates some operator changes; every other predicate is static.
        let mut dynamic = vec![false; abstraction.len()];
        for op in operators {
            for a in op.add.iter().chain(&op.del) {
                dynamic[a.pred] = true;
            }
        }
        let mut task = AbstractTask {
            facts: Vec::new(),
            index: HashMap::new(),
            ops: Vec::new(),
            lifted: operators.to_vec(),
            init: FixedBitSet::new(),
            goal: Vec::new(),
        };
        // Truth of ground atoms in the initial state, evaluated lazily.
        let mut truth: HashMap<GroundAtom, bool> = HashMap::new();
        let mut holds =
            |abstraction: &mut dyn Abstraction, atom: &GroundAtom| -> Result<bool, RuntimeError> {
                if let Some(&t) = truth.get(atom) {
                    return Ok(t);
                }
                let t = abstraction.holds(atom.pred, &atom.args, state)?;
                truth.insert(atom.clone(), t);
                Ok(t)
            };
        let mut init_facts = Vec::new();
        for (li, op) in operators.iter().enumerate() {
            let domains: Vec<&[ObjId]> = op
                .vars
                .iter()
                .map(|(_, t)| objects.by_type.get(*t).map(|v| v.as_slice()).unwrap_or(&[]))
                .collect();
            // Static preconditions, keyed by the last variable they mention, prune the search.
            let statics: Vec<&LiftedAtom> = op.pre.iter().filter(|a| !dynamic[a.pred]).collect();
            let mut binding: Vec<ObjId> = Vec::with_capacity(op.vars.len());
            let mut stack: Vec<usize> = vec![0];
            // Iterative depth-first enumeration of bindings.
            while let Some(&i) = stack.last() {
                let depth = binding.len();
                if depth == op.vars.len() {
                    // A full binding: build the ground operator.
                    let ground = |a: &LiftedAtom| GroundAtom {
                        pred: a.pred,
                        args: a.args.iter().map(|&v| binding[v]).collect(),
                    };
                    let mut pre = Vec::new();
                    for a in &op.pre {
                        pre.push(task.intern(ground(a)));
                    }
                    let add: Vec<FactId> = op.add.iter().map(|a| task.intern(ground(a))).collect();
                    let del: Vec<FactId> = op.del.iter().map(|a| task.intern(ground(a))).collect();
                    let g = GroundOp {
                        lifted: li,
                        objects: binding.clone(),
                        pre: dedup(pre),
                        add: dedup(add),
                        del: dedup(del),
                    };
                    if !g.add.is_empty() || !g.del.is_empty() {
                        task.ops.push(g);
                    }
                    stack.pop();
                    binding.pop();
                    continue;
                }
                if i >= domains[depth].len() {
                    stack.pop();
                    binding.pop();
                    continue;
                }
                *stack.last_mut().expect("non-empty") += 1;
                binding.push(domains[depth][i]);
                let bound = binding.len();
                let mut ok = !op
                    .distinct
                    .iter()
                    .any(|&(a, b)| b == bound - 1 && binding[a] == binding[b]);
                for a in &statics {
                    if !ok {
                        break;
                    }
                    if a.args.iter().all(|&v| v < bound) && a.args.iter().any(|&v| v == bound - 1) {
                        let atom = GroundAtom {
                            pred: a.pred,
                            args: a.args.iter().map(|&v| binding[v]).collect(),
                        };
                        if !holds(abstraction, &atom)? {
                            ok = false;
                            break;
                        }
                    }
                }
                if ok {
                    stack.push(0);
                } else {
                    binding.pop();
                }
            }
        }
        // Goal facts, then the truth of every fact in the initial state.
        for g in goal {
            let f = task.intern(g.clone());
            task.goal.push(f);
        }
        task.goal = dedup(std::mem::take(&mut task.goal));
        for f in 0..task.facts.len() {
            let atom = task.facts[f].clone();
            if holds(abstraction, &atom)? {
                init_facts.push(f);
            }
        }
        task.init = FixedBitSet::with_capacity(task.facts.len());
        for f in init_facts {
            task.init.insert(f);
        }
        task.prune_unreachable(abstraction, &objects.names)?;
        Ok(task)
    }

    fn intern(&mut self, atom: GroundAtom) -> FactId {
        if let Some(&f) = self.index.get(&atom) {
            return f;
        }
        let f = self.facts.len();
        self.index.insert(atom.clone(), f);
        self.facts.push(atom);
        f
    }

    /// Relaxed reachability: keep operators whose preconditions can all become true.
    fn prune_unreachable(
        &mut self,
        abstraction: &dyn Abstraction,
        names: &[String],
    ) -> Result<(), GroundError> {
        let mut reached = self.init.clone();
        reached.grow(self.facts.len());
        let mut usable = vec![false; self.ops.len()];
        let mut changed = true;
        while changed {
            changed = false;
            for (i, op) in self.ops.iter().enumerate() {
                if !usable[i] && op.pre.iter().all(|&f| reached.contains(f)) {
                    usable[i] = true;
                    changed = true;
                    for &f in &op.add {
                        reached.insert(f);
                    }
                }
            }
        }
        if let Some(&missing) = self.goal.iter().find(|&&f| !reached.contains(f)) {
            let a = &self.facts[missing];
            let args: Vec<&str> = a.args.iter().map(|&o| names[o as usize].as_str()).collect();
            return Err(GroundError::Unreachable {
                missing: format!("{}({})", abstraction.name(a.pred), args.join(", ")),
            });
        }
        let mut keep = usable.iter();
        self.ops.retain(|_| *keep.next().expect("one flag per op"));
        Ok(())
    }
}

fn dedup(mut v: Vec<FactId>) -> Vec<FactId> {
    v.sort_unstable();
    v.dedup();
    v
}
