//! The Random baseline (reference `random_nsrt`, §4.2): shooting with uniformly random
//! applicable dummy operators and IVNTR's learned samplers.
//!
//! A dummy operator per controller carries only static-predicate preconditions and no effects
//! (the reference writes them by hand per domain): ours are a learned model's operators with
//! every precondition that is not over a static spec predicate dropped, and the effects
//! dropped; their distinct-argument constraints are kept (a controller never demonstrated on
//! one object twice is not tried so). The continuous parameters come from the same model's
//! samplers, as for every baseline of Table I, so Random measures what planning adds over
//! sampling the right controller's parameters at random moments.

use crate::approach::Approach;
use crate::model::{LearnedAbstraction, LearnedSampler, Model, Source};
use ivntr_compiler::Role;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::Task;
use ivntr_planner::execute::execute_found;
use ivntr_planner::sesame::PlanError;
use ivntr_planner::shooting::{Policy, UniformPolicy, shoot};
use ivntr_planner::{LiftedOperator, PlanResult, Settings};

/// Random shooting over a model's dummy operators with its samplers.
pub struct Random<'d> {
    domain: &'d Domain,
    model: Model,
    dummies: Vec<LiftedOperator>,
}

/// `model`'s operators as dummy operators: static-predicate preconditions only, no effects.
pub fn dummy_operators(domain: &Domain, model: &Model) -> Vec<LiftedOperator> {
    let is_static = |pred: usize| match model.predicates[pred].0 {
        Source::Spec(p) => domain.predicates[p].role == Role::Static,
        Source::Invented(_) => false,
    };
    model
        .operators
        .iter()
        .map(|op| LiftedOperator {
            pre: op
                .pre
                .iter()
                .filter(|a| is_static(a.pred))
                .cloned()
                .collect(),
            add: Vec::new(),
            del: Vec::new(),
            ..op.clone()
        })
        .collect()
}

/// Plans `task` by shooting with `policy` over `dummies` with `model`'s samplers, one
/// candidate per step (the reference restarts a shot at the first step that makes no
/// progress), and executes the plan found under the execution noise of task `index`, as every
/// approach's plan is: what a shooting baseline's [`Approach::solve`] does.
pub(crate) fn shoot_and_execute(
    domain: &Domain,
    model: &Model,
    dummies: &[LiftedOperator],
    policy: &mut dyn Policy,
    task: &Task,
    settings: &Settings,
    index: u64,
) -> Result<(PlanResult, bool), PlanError> {
    let result = shoot(
        domain,
        &mut LearnedAbstraction::new(domain, model),
        dummies,
        &mut LearnedSampler::new(model),
        policy,
        1,
        task,
        settings,
    )?;
    let reached = execute_found(domain, task, &result, settings, index)?;
    Ok((result, reached))
}

impl<'d> Random<'d> {
    /// Random over the dummy operators and samplers of `model` (a model of `domain`).
    pub fn new(domain: &'d Domain, model: Model) -> Self {
        let dummies = dummy_operators(domain, &model);
        Random {
            domain,
            model,
            dummies,
        }
    }

    /// The dummy operators it shoots with.
    pub fn operators(&self) -> &[LiftedOperator] {
        &self.dummies
    }
}

impl Approach for Random<'_> {
    fn name(&self) -> &'static str {
        "random"
    }

    fn solve(
        &self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError> {
        shoot_and_execute(
            self.domain,
            &self.model,
            &self.dummies,
            &mut UniformPolicy,
            task,
            settings,
            index,
        )
    }
}
