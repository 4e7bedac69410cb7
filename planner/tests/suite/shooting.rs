//! Shooting: random rollouts over dummy operators find a plan where one exists, restart a shot
//! at a step that makes no progress, stop at the sample budget and the timeout, and replay.

use ivntr_compiler::eval::Machine;
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_planner::execute::{execute, execution_rng};
use ivntr_planner::shooting::{UniformPolicy, candidates, shoot};
use ivntr_planner::{
    LiftedOperator, OracleSampler, Outcome, PlanResult, Settings, SpecAbstraction,
};

/// Place puts a slider at a sampled `u` in [0, 1]; Finish works only above `threshold`.
fn slider(threshold: f64) -> Domain {
    let src = format!(
        "domain slider
         type slider {{ x: real, done: real }}
         goal Done(s: slider) = s.done > 0.5
         oracle Placed(s: slider) = s.x > 0
         controller Place(s: slider) {{
           params {{ u in [0, 1] }}
           effect {{ s.x = u }}
           oracle {{ add Placed(s) sample {{ u = uniform(0, 1) }} }}
         }}
         controller Finish(s: slider) {{
           guard s.x > {threshold}
           effect {{ s.done = 1 }}
           oracle {{ pre Placed(s) add Done(s) }}
         }}
         tasks {{ train {{ slider: 2 }} test {{ slider: 2 }} init {{ }} goal {{ for s: slider {{ achieve Done(s) }} }} }}
         plan {{ timeout: 5s, samples_per_step: 50, skeletons: 1 }}"
    );
    let out = ivntr_compiler::compile(&src, &ivntr_compiler::natives::Natives::new());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}

/// The oracle operators with no preconditions and no effects: dummies.
fn dummies(d: &Domain) -> Vec<LiftedOperator> {
    SpecAbstraction::oracle_operators(d)
        .into_iter()
        .map(|op| LiftedOperator {
            pre: Vec::new(),
            add: Vec::new(),
            del: Vec::new(),
            ..op
        })
        .collect()
}

fn shoot_with(d: &Domain, settings: &Settings, tries: usize) -> PlanResult {
    let task = generate_one(d, Dist::Train, 0, 0).unwrap();
    shoot(
        d,
        &mut SpecAbstraction::new(d),
        &dummies(d),
        &mut OracleSampler::new(d),
        &mut UniformPolicy,
        tries,
        &task,
        settings,
    )
    .unwrap()
}

#[test]
fn random_shooting_finds_a_plan_that_executes_and_replays() {
    let d = slider(0.5);
    let settings = Settings::from_domain(&d, 7);
    let r = shoot_with(&d, &settings, 1);
    assert_eq!(r.outcome, Outcome::Solved, "{r:?}");
    // Two sliders, each placed above the threshold and finished.
    assert!(r.actions.len() >= 4, "{:?}", r.skeleton);
    assert_eq!(r.skeleton.len(), r.actions.len());
    assert_eq!(r.states.len(), r.actions.len() + 1);
    assert!(r.stats.skeletons >= 1 && r.stats.samples >= 2);
    let task = generate_one(&d, Dist::Train, 0, 0).unwrap();
    let mut machine = Machine::new(&d);
    let (_, reached) = execute(&mut machine, &task, &r.actions, &mut execution_rng(7, 0)).unwrap();
    assert!(reached, "the plan reaches the goal when executed");
    // Same seed, same plan; the shot that solved it does not depend on the machine's speed.
    let again = shoot_with(&d, &settings, 1);
    assert_eq!(again.actions, r.actions);
    assert_eq!(again.stats.skeletons, r.stats.skeletons);
}

#[test]
fn a_step_that_makes_no_progress_ends_the_shot() {
    // Finish can never run: every shot ends at its first Finish, and only Place samples.
    let d = slider(1.0);
    let mut settings = Settings::from_domain(&d, 0);
    settings.max_samples = 50;
    let r = shoot_with(&d, &settings, 1);
    assert_eq!(r.outcome, Outcome::SampleBudget);
    assert_eq!(r.stats.samples, 50);
    assert!(r.actions.is_empty());
    assert!(
        r.stats.skeletons > 1,
        "shots restart after a Finish that does nothing"
    );
    // With more tries per step, a shot tries the other candidates first: its steps are Places
    // until the horizon, so fewer shots use the same samples.
    let tried = shoot_with(&d, &settings, 4);
    assert_eq!(tried.outcome, Outcome::SampleBudget);
    assert!(
        tried.stats.skeletons < r.stats.skeletons,
        "{tried:?} vs {r:?}"
    );
}

#[test]
fn shooting_stops_at_the_timeout_even_with_no_steps_to_take() {
    let d = slider(0.5);
    let mut settings = Settings::from_domain(&d, 0);
    settings.horizon = 0;
    settings.timeout = 0.05;
    let start = std::time::Instant::now();
    let r = shoot_with(&d, &settings, 1);
    assert_eq!(r.outcome, Outcome::Timeout);
    assert!(start.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn candidates_respect_preconditions_and_distinct_arguments() {
    let d = slider(0.5);
    let task = generate_one(&d, Dist::Train, 0, 0).unwrap();
    let ops = SpecAbstraction::oracle_operators(&d);
    // In the initial state nothing is placed: Finish's `Placed` precondition fails.
    let c = candidates(&mut SpecAbstraction::new(&d), &ops, &task.init).unwrap();
    let names: Vec<&str> = c.iter().map(|c| ops[c.op].name.as_str()).collect();
    assert_eq!(names, ["Place", "Place"], "{c:?}");
    assert_ne!(c[0].objects, c[1].objects);
}
