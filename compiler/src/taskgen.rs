//! Task generation from the spec's `tasks` section.
//!
//! Task `i` of seed `s` is drawn from its own ChaCha8 stream (`seed = s`, `stream = i`), so a
//! task does not depend on how many tasks are generated with it and `--task I` replays exactly.
//! Within a task: object counts are drawn first, then `init` runs on an all-zero state (the
//! whole block is redrawn when a `require` outside any retrying loop fails), then `goal` runs;
//! a goal that is empty or already holds in the initial state is redrawn too.

use crate::abstraction::goal_holds;
use crate::eval::{Effects, Flow, Machine, Rng, RuntimeError, Target, unit};
use crate::ir::{Counts, Dist, Domain};
use crate::state::{Objects, State, Task};
use rand::SeedableRng;
use std::sync::Arc;

/// Why tasks could not be generated.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TaskGenError {
    /// More tasks than one call generates.
    #[error("{0} tasks asked for; at most {MAX_TASKS} are generated at once")]
    TooMany(u64),
    /// The spec defines no such distribution.
    #[error("the spec has no `{0}` distribution")]
    NoDistribution(&'static str),
    /// The spec has no goal block.
    #[error("the spec's tasks have no `goal` block")]
    NoGoal,
    /// Every try of a block was rejected.
    #[error(
        "task {task}: `{block}` was rejected {tries} times; loosen its `require`s or raise `tries`"
    )]
    Exhausted {
        /// Which block.
        block: &'static str,
        /// Its tries.
        tries: u64,
        /// The task's index.
        task: u64,
    },
    /// `init` left a feature NaN or infinite.
    #[error("task {task}: `init` set `{object}.{feature}` to {value}; features must be finite")]
    NotFinite {
        /// The task's index.
        task: u64,
        /// The object.
        object: String,
        /// The feature.
        feature: String,
        /// Its value.
        value: f64,
    },
    /// The spec's expressions failed.
    #[error("task {task}: {error}")]
    Runtime {
        /// The task's index.
        task: u64,
        /// The failure.
        error: RuntimeError,
    },
}

/// The RNG of task `index` under `seed`.
pub fn task_rng(seed: u64, index: u64) -> Rng {
    let mut rng = Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// The most tasks [`generate`] makes in one call: every task is held in memory, and a count
/// far beyond any experiment (`-n 1000000000`) should be an error, not an allocator abort.
pub const MAX_TASKS: u64 = 1_000_000;

/// Generates tasks `0..n` of a distribution (at most [`MAX_TASKS`]).
pub fn generate(domain: &Domain, dist: Dist, n: u64, seed: u64) -> Result<Vec<Task>, TaskGenError> {
    if n > MAX_TASKS {
        return Err(TaskGenError::TooMany(n));
    }
    (0..n)
        .map(|i| generate_one(domain, dist, seed, i))
        .collect()
}

/// Generates task `index` of a distribution.
pub fn generate_one(
    domain: &Domain,
    dist: Dist,
    seed: u64,
    index: u64,
) -> Result<Task, TaskGenError> {
    let counts = match dist {
        Dist::Train => domain.tasks.train.as_ref(),
        Dist::Test => domain.tasks.test.as_ref(),
    }
    .ok_or(TaskGenError::NoDistribution(dist.name()))?;
    generate_with_counts(domain, counts, seed, index)
}

/// Generates task `index` with object counts of the caller's choosing (benchmarks of larger
/// problems, for instance) and the spec's `init` and `goal` blocks.
pub fn generate_with_counts(
    domain: &Domain,
    counts: &Counts,
    seed: u64,
    index: u64,
) -> Result<Task, TaskGenError> {
    let goal_prog = domain.tasks.goal.as_ref().ok_or(TaskGenError::NoGoal)?;
    let mut rng = task_rng(seed, index);
    let mut n = vec![0usize; domain.types.len()];
    for &(t, lo, hi) in &counts.0 {
        let k = lo + ((hi - lo + 1) as f64 * unit(&mut rng)) as u64;
        n[t] = k.min(hi) as usize;
    }
    let objects = Arc::new(Objects::new(domain, &n));
    let mut machine = Machine::new(domain);
    // One budget for the whole task: retries must not multiply it.
    machine.refuel();
    let rt = |error| TaskGenError::Runtime { task: index, error };

    let mut state = State::zeroed(objects.clone());
    if let Some(init) = &domain.tasks.init {
        let mut done = false;
        for _ in 0..init.tries {
            state = State::zeroed(objects.clone());
            let base = machine.push_frame([], init.slots);
            let mut goal = Vec::new();
            let mut fx = Effects {
                target: Target::Write(&mut state),
                goal: &mut goal,
            };
            let flow = machine.exec(&init.body, base, &mut fx, &mut rng);
            machine.pop_frame(base);
            if flow.map_err(rt)? == Flow::Done {
                done = true;
                break;
            }
        }
        if !done {
            return Err(TaskGenError::Exhausted {
                block: "init",
                tries: init.tries,
                task: index,
            });
        }
        if let Some(i) = state.data.iter().position(|x| !x.is_finite()) {
            let o = objects
                .offsets
                .iter()
                .rposition(|&off| off <= i)
                .unwrap_or(0);
            let ty = &domain.types[objects.types[o]];
            let at = i - objects.offsets[o];
            let feature = ty
                .features
                .iter()
                .rev()
                .find(|f| f.offset <= at)
                .map(|f| f.name.clone())
                .unwrap_or_default();
            let (object, value) = (objects.names[o].clone(), state.data[i]);
            return Err(TaskGenError::NotFinite {
                task: index,
                object,
                feature,
                value,
            });
        }
    }
    for _ in 0..goal_prog.tries {
        let base = machine.push_frame([], goal_prog.slots);
        let mut goal = Vec::new();
        let mut fx = Effects {
            target: Target::Read(&state),
            goal: &mut goal,
        };
        let flow = machine.exec(&goal_prog.body, base, &mut fx, &mut rng);
        machine.pop_frame(base);
        if flow.map_err(rt)? == Flow::Done
            && !goal.is_empty()
            && !goal_holds(&mut machine, &state, &goal).map_err(rt)?
        {
            return Ok(Task { init: state, goal });
        }
    }
    Err(TaskGenError::Exhausted {
        block: "goal",
        tries: goal_prog.tries,
        task: index,
    })
}
