//! Executing a plan in the simulator and checking the goal: how success is counted.

use crate::abstraction::{Abstraction, LiftedOperator, SpecAbstraction};
use crate::refine::Action;
use crate::sampler::{OracleSampler, Sampler};
use crate::sesame::{Outcome, PlanError, PlanResult, Settings, plan};
use ivntr_compiler::abstraction::goal_holds;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::{SimError, step};
use ivntr_compiler::state::{State, Task};
use rand::SeedableRng;

/// The RNG stream execution draws its noise from. Refinement of the k-th skeleton of a call with
/// seed S draws from stream k of S (`sesame::plan`); execution, which must meet noise the plan
/// did not see, draws from this stream, which no skeleton index reaches.
pub const EXECUTION_STREAM: u64 = u64::MAX;

/// The RNG of executing the plan of task `index` of a run with planning seed `seed`: ChaCha8
/// seeded with `seed + index`, stream [`EXECUTION_STREAM`]. Each task meets its own noise, and
/// `ivntr plan --task i --seed S` replays exactly what `ivntr eval --seed S` executed.
pub fn execution_rng(seed: u64, index: u64) -> Rng {
    let mut rng = Rng::seed_from_u64(seed.wrapping_add(index));
    rng.set_stream(EXECUTION_STREAM);
    rng
}

/// Executes `actions` from the task's initial state; returns the final state and whether every
/// goal atom holds in it. Steps whose guard fails are executed as the no-ops they are.
pub fn execute(
    machine: &mut Machine<'_>,
    task: &Task,
    actions: &[Action],
    rng: &mut Rng,
) -> Result<(State, bool), SimError> {
    let mut state = task.init.clone();
    for a in actions {
        state = step(machine, &state, a.controller, &a.objects, &a.params, rng)?.state;
    }
    machine.refuel();
    let ok = goal_holds(machine, &state, &task.goal)?;
    Ok((state, ok))
}

/// Plans `task` with an abstraction, its operators and a sampler, then executes a found plan
/// from the initial state with the noise of task `index` ([`execution_rng`] of the planning
/// seed): the planning result and whether the goal holds after execution (`false` when no plan
/// was found). This is how every approach is measured: success is executed, never predicted.
pub fn plan_and_execute(
    domain: &Domain,
    abstraction: &mut dyn Abstraction,
    operators: &[LiftedOperator],
    sampler: &mut dyn Sampler,
    task: &Task,
    settings: &Settings,
    index: u64,
) -> Result<(PlanResult, bool), PlanError> {
    let result = plan(domain, abstraction, operators, sampler, task, settings)?;
    let reached = execute_found(domain, task, &result, settings, index)?;
    Ok((result, reached))
}

/// Whether executing `result`'s plan (when it found one) reaches the goal of `task`, the
/// `index`-th task of a run, under the noise of [`execution_rng`]: the execution half of
/// [`plan_and_execute`], for planners other than [`plan`] (shooting).
pub fn execute_found(
    domain: &Domain,
    task: &Task,
    result: &PlanResult,
    settings: &Settings,
    index: u64,
) -> Result<bool, SimError> {
    if result.outcome != Outcome::Solved {
        return Ok(false);
    }
    let mut machine = Machine::new(domain);
    let mut rng = execution_rng(settings.seed, index);
    Ok(execute(&mut machine, task, &result.actions, &mut rng)?.1)
}

/// [`plan_and_execute`] with the spec's own oracle: every predicate it declares, its oracle
/// operators and their samplers.
pub fn oracle_plan_and_execute(
    domain: &Domain,
    task: &Task,
    settings: &Settings,
    index: u64,
) -> Result<(PlanResult, bool), PlanError> {
    plan_and_execute(
        domain,
        &mut SpecAbstraction::new(domain),
        &SpecAbstraction::oracle_operators(domain),
        &mut OracleSampler::new(domain),
        task,
        settings,
        index,
    )
}
