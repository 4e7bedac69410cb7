//! The planner's integration tests, one binary.
//!
//! One test binary links the crate once instead of once per file; `cargo test -p ivntr-planner --test suite NAME` runs one module's tests.

mod budget;
mod deepening;
mod dynamics;
mod executor;
mod fallback;
mod frame;
mod heuristics;
mod lmcut;
mod refinement;
mod rollouts;
mod shooting;
mod support;
