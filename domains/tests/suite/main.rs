//! The bundled domains' integration tests, one binary: dynamics of each controller, task distributions, oracle samplers.
//!
//! One test binary links the crate once instead of once per file; `cargo test -p ivntr-domains --test suite NAME` runs one module's tests.

mod common;

mod blocks;
mod bundled;
mod climb;
mod climb_measure;
mod climb_transport;
mod engrave;
mod measure_mul;
mod oracle_samplers;
mod satellites;
mod tasks;
