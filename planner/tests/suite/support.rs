//! What several of the planner's test modules share.

use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::Task;
use ivntr_planner::{OracleSampler, PlanResult, Settings, SpecAbstraction, plan};

/// Plans `task` with the spec's oracle abstraction, operators and samplers.
pub fn oracle_plan(domain: &Domain, task: &Task, settings: &Settings) -> PlanResult {
    let ops = SpecAbstraction::oracle_operators(domain);
    plan(
        domain,
        &mut SpecAbstraction::new(domain),
        &ops,
        &mut OracleSampler::new(domain),
        task,
        settings,
    )
    .unwrap()
}
