//! Bilevel planning (SeSamE) over an abstraction: ground the lifted operators, search for
//! skeletons with A* or GBFS under a delete-relaxation heuristic (LM-cut by default), refine
//! each by sampling controller parameters and simulating, backtracking on failure.
//!
//! ```text
//! Task ──ground──▶ AbstractTask ──search──▶ skeleton ──refine (samplers, simulator)──▶ plan
//!                        └──(or) Fast Downward ──┘
//! ```

pub mod abstraction;
pub mod budget;
pub mod demos;
pub mod dynamics;
pub mod execute;
pub mod executor;
pub mod fast_downward;
pub mod ground;
pub mod heuristic;
pub mod lmcut;
pub mod projection;
pub mod protocol;
pub mod refine;
pub mod robot;
pub mod sampler;
pub mod search;
pub mod sesame;
pub mod shooting;

pub use abstraction::{Abstraction, LiftedOperator, SpecAbstraction};
pub use sampler::{OracleSampler, Sampler};
pub use sesame::{Outcome, PlanResult, Settings, TaskPlanner, plan};
