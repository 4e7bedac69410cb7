//! Larger tasks: selection's check that a predicate set's operators still reach the goals of
//! tasks with more objects than the demonstrations have.
//!
//! The demonstrations show a routine as often as their tasks need it, and an abstraction can
//! reproduce them with a flag that the routine uses up: on Climb-Measure every training task
//! has at most one stair, so a robot predicate that is true until the robot first climbs (and
//! that every stair operator requires) reproduces each demonstration as well as `OnGround`,
//! which coming down restores. On a task with two high targets the flag leaves the second
//! stair unreachable, and the planner exhausts its search. J cannot tell the two sets apart;
//! a task with one more stair can, and it needs no demonstration: only the task generator of
//! the spec, the set's classifiers on its initial state, and the abstract search.
//!
//! The tasks are drawn from the training distribution's generator with [`larger_counts`] (never
//! from the test distribution, and with a seed no evaluation uses), and a set is charged for
//! each whose goal no skeleton reaches within selection's node budget
//! ([`crate::selection::Score::stuck`]). Reaching the goal abstractly is all that is asked: the
//! set's operators may still promise steps that the simulator refuses, which soundness
//! ([`crate::selection::Score::unsound`]) measures.

use ivntr_compiler::ir::{Counts, Domain};
use ivntr_compiler::state::Task;
use ivntr_compiler::taskgen::generate_with_counts;

/// Larger tasks drawn for selection by default.
pub const LARGER_TASKS: u64 = 10;

/// Added to the learning seed for the larger tasks' generator: evaluation draws its tasks with
/// seed S + 10000 and the demonstrations come from seed S, so this stream is neither.
const SEED_OFFSET: u64 = 0x1A46_E7A5_0000;

/// The training distribution's object counts, one larger where the spec lets them vary: a
/// type whose training count is a range gets its maximum plus one, and every other type keeps
/// its fixed count. The ranges are what the spec's author scales; a count fixed in training
/// (one robot, two targets) is part of what the tasks are, and one more of it can ask for
/// more than any task of the domain does (a third Climb-Measure target makes the robot leave
/// a target it did not calibrate on, which no demonstration or test task needs). `None`
/// without a training distribution or without a range in it.
pub fn larger_counts(domain: &Domain) -> Option<Counts> {
    let train = domain.tasks.train.as_ref()?;
    if train.0.iter().all(|&(_, lo, hi)| lo == hi) {
        return None;
    }
    Some(Counts(
        train
            .0
            .iter()
            .map(|&(t, lo, hi)| {
                if lo == hi {
                    (t, hi, hi)
                } else {
                    (t, hi + 1, hi + 1)
                }
            })
            .collect(),
    ))
}

/// Up to `n` larger tasks of `domain` under the learning seed `seed`, in index order. A task
/// the generator cannot draw with more objects (every placement rejected) is left out, so a
/// spec whose layouts do not fit more objects gets fewer larger tasks, or none.
pub fn larger_tasks(domain: &Domain, n: u64, seed: u64) -> Vec<Task> {
    let Some(counts) = larger_counts(domain) else {
        return Vec::new();
    };
    (0..n)
        .filter_map(|i| {
            generate_with_counts(domain, &counts, seed.wrapping_add(SEED_OFFSET), i).ok()
        })
        .collect()
}
