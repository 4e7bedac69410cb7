//! Predicate invention and operator/sampler learning. The invention issue fills this crate.
