//! The ivntr domain compiler: from an `.ivn` spec to an executable [`ir::Domain`], and the
//! runtime that executes it: the [`eval`] interpreter, the [`simulator`], the [`taskgen`]
//! task generator, [`abstraction`] (ground atoms of a state) and the [`pddl`] emitter.
//!
//! ```text
//! source ──grammar::parse──▶ AST ──lower──▶ ir::Domain ──┬─ taskgen ──▶ Task (State + goal)
//!                                                        ├─ simulator: State × step ──▶ State
//!                                                        └─ pddl: domain.pddl, problem.pddl
//! ```

pub mod abstraction;
pub mod builtins;
pub mod diagnostic;
pub mod eval;
pub mod ir;
mod lower;
pub mod natives;
pub mod pddl;
pub mod robot;
pub mod sampler;
pub mod simulator;
pub mod state;
pub mod taskgen;
pub mod tasks_json;
pub mod types;
pub mod value;

pub use diagnostic::{Diagnostic, Severity, Style, render};
pub use ivntr_grammar::ast::Role;
pub use lower::{Compiled, codes, compile};
