//! What the planner plans over: predicates it can evaluate on states, and lifted operators
//! over them. The oracle abstraction comes from the spec; learned ones implement the same trait.

use ivntr_compiler::eval::{Machine, RuntimeError};
use ivntr_compiler::ir::{Domain, LiftedAtom, Operator};
use ivntr_compiler::state::{GroundAtom, State};
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;

/// A set of predicates the planner can evaluate. Predicate ids are `0..len()`.
pub trait Abstraction {
    /// How many predicates.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// A predicate's name (PDDL-safe).
    fn name(&self, pred: usize) -> &str;
    /// Its argument types.
    fn arg_types(&self, pred: usize) -> &[TypeId];
    /// Whether `pred(args)` holds in `state`.
    fn holds(&mut self, pred: usize, args: &[ObjId], state: &State) -> Result<bool, RuntimeError>;
    /// This abstraction's id of the spec's predicate `spec_pred` (an index into
    /// `Domain::predicates`), if it has that predicate. Task goals are stated in the spec's ids;
    /// an abstraction numbers its own predicates (a learned one: the given predicates without
    /// the oracle ones, then invented ones), so every goal crosses over through this.
    fn spec_id(&self, spec_pred: usize) -> Option<usize>;
}

/// A goal stated in the spec's predicate ids, in `abstraction`'s ids; the error names the first
/// goal predicate the abstraction lacks.
pub fn goal_atoms(
    domain: &Domain,
    abstraction: &dyn Abstraction,
    goal: &[GroundAtom],
) -> Result<Vec<GroundAtom>, String> {
    goal.iter()
        .map(|g| match abstraction.spec_id(g.pred) {
            Some(pred) => Ok(GroundAtom {
                pred,
                args: g.args.clone(),
            }),
            None => Err(format!(
                "the abstraction has no predicate for the goal predicate `{}`",
                domain
                    .predicates
                    .get(g.pred)
                    .map_or("?", |p| p.name.as_str())
            )),
        })
        .collect()
}

/// A lifted operator: the controller it explains, typed variables (the controller's arguments
/// first), and STRIPS preconditions and effects over an abstraction's predicates.
#[derive(Clone, Debug)]
pub struct LiftedOperator {
    /// Its name (PDDL-safe).
    pub name: String,
    /// The controller.
    pub controller: usize,
    /// Variable names and types.
    pub vars: Vec<(String, TypeId)>,
    /// Preconditions.
    pub pre: Vec<LiftedAtom>,
    /// Pairs of variables that must name different objects.
    pub distinct: Vec<(usize, usize)>,
    /// Add effects.
    pub add: Vec<LiftedAtom>,
    /// Delete effects.
    pub del: Vec<LiftedAtom>,
}

impl From<&Operator> for LiftedOperator {
    fn from(op: &Operator) -> Self {
        LiftedOperator {
            name: op.name.clone(),
            controller: op.controller,
            vars: op.vars.clone(),
            pre: op.pre.clone(),
            distinct: op.distinct.clone(),
            add: op.add.clone(),
            del: op.del.clone(),
        }
    }
}

/// The spec's own predicates (every role), evaluated by the interpreter.
pub struct SpecAbstraction<'d> {
    machine: Machine<'d>,
    types: Vec<Vec<TypeId>>,
}

impl<'d> SpecAbstraction<'d> {
    /// The abstraction of every predicate the spec declares.
    pub fn new(domain: &'d Domain) -> Self {
        let types = domain
            .predicates
            .iter()
            .map(|p| p.params.iter().map(|(_, t)| *t).collect())
            .collect();
        SpecAbstraction {
            machine: Machine::new(domain),
            types,
        }
    }

    /// The spec's oracle operators over it.
    pub fn oracle_operators(domain: &Domain) -> Vec<LiftedOperator> {
        domain.operators.iter().map(LiftedOperator::from).collect()
    }
}

impl Abstraction for SpecAbstraction<'_> {
    fn len(&self) -> usize {
        self.types.len()
    }
    fn name(&self, pred: usize) -> &str {
        &self.machine.domain.predicates[pred].name
    }
    fn arg_types(&self, pred: usize) -> &[TypeId] {
        &self.types[pred]
    }
    fn holds(&mut self, pred: usize, args: &[ObjId], state: &State) -> Result<bool, RuntimeError> {
        self.machine.predicate(pred, args, state)
    }
    fn spec_id(&self, spec_pred: usize) -> Option<usize> {
        (spec_pred < self.types.len()).then_some(spec_pred)
    }
}
