//! Compile a spec and plan a task with the oracle: `cargo run --release --example oracle_plan
//! [DOMAIN_OR_FILE] [SEED]` (default: the bundled Satellites, seed 0).
//!
//! The library path of `ivntr plan`: compile the spec, draw a train task, plan it bilevel with
//! the spec's reference abstraction, execute the plan in the simulator and check the goal.

use ivntr_compiler::ir::Dist;
use ivntr_compiler::{Style, compile, render, taskgen};
use ivntr_learner::approach::{Approach, Oracle};
use ivntr_planner::Settings;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map_or("satellites", String::as_str);
    let seed: u64 = args.get(1).map_or(Ok(0), |s| s.parse())?;
    // A bundled domain by name, or a spec file by path.
    let (file, text) = match ivntr_domains::find(name) {
        Some(b) => (b.file.to_string(), b.source.to_string()),
        None => (name.to_string(), std::fs::read_to_string(name)?),
    };
    let compiled = compile(&text, &ivntr_domains::natives());
    let Some(domain) = compiled.domain else {
        eprint!(
            "{}",
            render(&compiled.diagnostics, &file, &text, Style::Plain)
        );
        return Err(format!("{file} does not compile").into());
    };

    let task = taskgen::generate_one(&domain, Dist::Train, seed, 0)?;
    let settings = Settings::from_domain(&domain, seed);
    let (result, reached) = Oracle::new(&domain).solve(&task, &settings, 0)?;

    println!(
        "{}: {:?} in {:.3} s, {} steps; goal {} after execution",
        domain.name,
        result.outcome,
        result.stats.seconds,
        result.actions.len(),
        if reached { "holds" } else { "does not hold" }
    );
    let names = &task.init.objects.names;
    for (k, a) in result.actions.iter().enumerate() {
        let objects: Vec<&str> = a
            .objects
            .iter()
            .map(|&o| names[o as usize].as_str())
            .collect();
        let params: Vec<String> = a.params.iter().map(|p| format!("{p:.3}")).collect();
        println!(
            "  {k:>2}. {}({}) [{}]",
            domain.controllers[a.controller].name,
            objects.join(", "),
            params.join(", ")
        );
    }
    if !reached {
        return Err("the oracle's plan did not reach the goal".into());
    }
    Ok(())
}
