//! Neural predicate invention (IVNTR, paper §IV-A/B): predicate classifiers trained from the
//! effect vectors they are meant to have.
//!
//! Built so far: transitions from demonstrations with a seeded train/validation split
//! ([`transitions`]), typed predicate groups with their variable bindings ([`group`]), effect
//! vectors and the supervision they imply ([`labels`]), and candle classifiers with our own
//! seeded initialisation, min-max normalisation, the numerically stable BCE plus the
//! Jensen–Shannon term, keeping the best validation weights ([`classifier`]). The effect-vector
//! tree search that proposes the vectors is the next layer.
//!
//! This is the only crate that links candle.

pub mod classifier;
pub mod group;
pub mod labels;
pub mod pairs;
pub mod pool;
pub mod pool_file;
pub mod search;
pub mod training;
pub mod transitions;
pub mod variants;
