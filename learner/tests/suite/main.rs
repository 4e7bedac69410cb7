//! The learner's integration tests, one binary: each module is one concern.
//!
//! One test binary links the crate once instead of once per file; `cargo test -p ivntr-learner --test suite NAME` runs one module's tests.

mod common;

mod ablations;
mod advice;
mod classifiers;
mod clouds;
mod consistency;
mod feasibility;
mod formats;
mod grammar;
mod larger;
mod learned_planner;
mod moves;
mod operators;
mod policy;
mod reference_bugs;
mod rehearsal;
mod relaxation;
mod repair;
mod samplers;
mod search;
mod selection;
mod units;
