//! Load a learned model and export PDDL: `cargo run --release --example export_pddl
//! [MODEL_DIR]` (default: `target/example-model`, written by `--example learn_and_evaluate`).
//!
//! The library path of `ivntr export`: the model's files are checked against the spec they
//! were learned from, then its learned domain and the problem of one held-out task (its initial
//! atoms given by the learned classifiers) are printed for any PDDL planner.

use ivntr_compiler::ir::Dist;
use ivntr_compiler::taskgen;
use ivntr_learner::approach::Ivntr;
use ivntr_learner::model_file::{domain_pddl, problem_pddl};
use ivntr_planner::protocol::eval_seed;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("target/example-model"), PathBuf::from);
    let spec = ivntr_domains::find("satellites").ok_or("Satellites is bundled")?;
    let domain = ivntr_domains::compile_bundled(spec.name).ok_or("the bundled spec compiles")?;
    let read =
        |f: &str| std::fs::read(dir.join(f)).map_err(|e| format!("{}: {e}", dir.join(f).display()));
    let manifest = String::from_utf8(read("model.json")?)?;
    let learned = Ivntr::load(
        &domain,
        spec.source,
        &manifest,
        &read("classifiers.safetensors")?,
        &read("samplers.safetensors")?,
    )?;
    // The first test task of seed 0's evaluation (drawn with seed 0 + 10 000).
    let task = taskgen::generate_one(&domain, Dist::Test, eval_seed(0).ok_or("seed")?, 0)?;
    print!("{}", domain_pddl(&domain, learned.model()));
    print!(
        "{}",
        problem_pddl(&domain, learned.model(), &task, "satellites-learned-000")?
    );
    Ok(())
}
