//! Which tasks a seed draws: the seeds of the evaluation protocol.
//!
//! Seed S's demonstrations are oracle plans of train tasks drawn with seed S itself
//! ([`crate::demos::oracle_demos`]); its evaluation tasks, of either distribution, are drawn
//! with seed S + [`EVAL_SEED_OFFSET`], as in the reference, so they never coincide with a
//! demonstration task of the same seed. (They do for seeds [`EVAL_SEED_OFFSET`] apart: the
//! demonstrations of seed 10 000 plan the train evaluation tasks of seed 0.)

/// Evaluation tasks of seed S are drawn with seed S + this.
pub const EVAL_SEED_OFFSET: u64 = 10_000;

/// The generator seed of the evaluation tasks of seed `seed`; `None` when it would overflow
/// (`seed` above `u64::MAX - EVAL_SEED_OFFSET`).
pub fn eval_seed(seed: u64) -> Option<u64> {
    seed.checked_add(EVAL_SEED_OFFSET)
}
