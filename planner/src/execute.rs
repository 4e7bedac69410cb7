//! Executing a plan in the simulator and checking the goal: how success is counted.

use crate::refine::Action;
use ivntr_compiler::abstraction::goal_holds;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::simulator::{SimError, step};
use ivntr_compiler::state::{State, Task};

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
