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

/// Plans the first train task of `domain` (task 0 of seed 0) with its oracle.
pub fn oracle_plan_first_task(domain: &Domain, settings: &Settings) -> PlanResult {
    let task = ivntr_compiler::taskgen::generate_one(domain, ivntr_compiler::ir::Dist::Train, 0, 0)
        .unwrap();
    oracle_plan(domain, &task, settings)
}

/// `r` without its wall time, which differs between any two calls: what two calls that must
/// be the same are compared by.
pub fn timeless(r: &PlanResult) -> PlanResult {
    PlanResult {
        stats: ivntr_planner::sesame::Stats {
            seconds: 0.0,
            ..r.stats.clone()
        },
        ..r.clone()
    }
}

/// The domain of a spec that must compile (a test's own), with the bundled natives.
pub fn compile(src: &str) -> Domain {
    let out = ivntr_compiler::compile(src, &ivntr_domains::natives());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}
