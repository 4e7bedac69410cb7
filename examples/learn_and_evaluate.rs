//! Learn a model from demonstrations and evaluate it: `cargo run --release --example
//! learn_and_evaluate [MODEL_DIR]` (default: `target/example-model`).
//!
//! The library path of `ivntr run` for one seed, on a reduced budget (60 demonstrations):
//! oracle demonstrations of Satellites train tasks, predicate invention, selection, operators
//! and samplers; then the learned model and the oracle plan the same held-out tasks through the
//! same evaluation, and the model's files are written to MODEL_DIR (what `ivntr learn` writes;
//! `--example export_pddl` reads them back).

use ivntr_compiler::ir::Dist;
use ivntr_compiler::taskgen;
use ivntr_learner::approach::{Approach, Ivntr, Oracle, evaluate};
use ivntr_learner::model::{LearnConfig, Source};
use ivntr_learner::pool::{InventConfig, invent};
use ivntr_learner::transitions::Transitions;
use ivntr_planner::Settings;
use ivntr_planner::demos::oracle_demos;
use ivntr_planner::protocol::eval_seed;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| PathBuf::from("target/example-model"), PathBuf::from);
    let spec = ivntr_domains::find("satellites").ok_or("Satellites is bundled")?;
    let domain = ivntr_domains::compile_bundled(spec.name).ok_or("the bundled spec compiles")?;
    let seed = 0;

    // Demonstrations: oracle plans of train tasks drawn with the seed itself.
    let demos = oracle_demos(&domain, 60, seed)?.into_demos();
    // Invention with 400 training steps per binary candidate (`ivntr learn --binary-steps
    // 400`), the other settings the defaults: from 60 demonstrations a model in under a minute.
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut invent_cfg = InventConfig::for_domain(&domain, seed, threads);
    invent_cfg.binary.train.steps = 400;
    let transitions = Transitions::from_demos(&demos, seed);
    let pool = invent(&domain, &transitions, &invent_cfg, &|_, _, _| {})?;
    let candidates = pool.predicates.len();
    let (learned, report) = Ivntr::learn(
        &domain,
        &demos,
        pool,
        &LearnConfig::for_domain(&domain, seed),
    )?;
    let invented = (learned.model().predicates.iter())
        .filter(|p| matches!(p.0, Source::Invented(_)))
        .count();
    println!(
        "learned from {} demonstrations: {invented} invented predicates of {candidates} candidates, {} operators",
        demos.len(),
        learned.model().operators.len()
    );
    for a in &report.advice {
        println!("  advice: {a}");
    }

    // Held-out tasks: drawn with seed + 10 000, never a demonstration task.
    let tasks = taskgen::generate(&domain, Dist::Train, 10, eval_seed(seed).ok_or("seed")?)?;
    let settings = Settings::from_domain(&domain, seed);
    let files = learned.files(spec.source, seed)?;
    let (learned, oracle) = (learned, Oracle::new(&domain));
    // Two tasks at a time, each on its own thread (the results are those of one thread).
    for approach in [&learned as &dyn Approach, &oracle] {
        let name = approach.name();
        let e = evaluate(approach, &tasks, &settings, 2, &mut |_, _, _| {})?;
        println!(
            "{name}: {}/{} train tasks solved, median plan {:.3} s",
            e.solved,
            e.tasks,
            e.median_plan_seconds()
        );
    }

    std::fs::create_dir_all(&dir)?;
    std::fs::write(dir.join("model.json"), &files.manifest)?;
    std::fs::write(dir.join("classifiers.safetensors"), &files.classifiers)?;
    std::fs::write(dir.join("samplers.safetensors"), &files.samplers)?;
    std::fs::write(dir.join("domain.pddl"), &files.domain_pddl)?;
    println!("model written to {}", dir.display());
    Ok(())
}
