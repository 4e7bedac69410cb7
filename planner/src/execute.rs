//! Executing a plan in the simulator and checking the goal: how success is counted.

use crate::refine::Action;
use ivntr_compiler::abstraction::goal_holds;
use ivntr_compiler::eval::{Machine, Rng};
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
