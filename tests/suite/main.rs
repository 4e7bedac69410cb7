//! The `ivntr` package's integration tests, one binary: the CLI end to end, the diagnostic
//! fixtures and their snapshots, the fuzz suites, no lost work, resource limits, Fast Downward
//! and VAL on exported PDDL, and learning runs with success floors (`heavy_*`, ignored by
//! default). One binary links the crates once instead of once per file; `cargo test --release
//! --test suite NAME` runs one module's tests.

mod support;

mod advice_cli;
mod baseline_cli;
mod cli;
mod diagnostics;
mod dynamics_cli;
mod examples;
mod external_planners;
mod fuzz_formats;
mod fuzz_specs;
mod invent_cli;
mod learn_cli;
mod learned_e2e;
mod limits;
mod no_lost_work;
mod planning_cli;
mod robot_cli;
mod robot_diagnostics;
mod shard_cli;
