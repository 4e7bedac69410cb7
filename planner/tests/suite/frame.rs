//! Broken frames: refinement counts, per predicate, the expected atoms that a step made false
//! although its operator leaves them alone ([`ivntr_planner::PlanResult::broken`]), and only
//! those: an expected add effect that a sample misses is the sampler's, not the frame's.
//!
//! The spec's Wander moves the robot anywhere on the line, and its operator says nothing about
//! `AtHome`, which Finish requires: a learned abstraction whose classifier changes where its
//! operators say nothing does this (on Climb-Transport, "the robot is near the target" when the
//! robot walks to a second stair). Wander also promises `Far`, which holds only for some of its
//! samples.

use crate::support::compile;
use crate::support::oracle_plan_first_task;
use ivntr_planner::{Outcome, Settings};

const WANDER: &str = r#"
domain frame
type robot { x: real, done: real }
goal Done(r: robot) = r.done > 0.5
oracle AtHome(r: robot) = abs(r.x) < 0.3
oracle Far(r: robot) = abs(r.x) > 0.5
controller Wander(r: robot) {
  params { x in [-1, 1] }
  effect { r.x = x }
  oracle {
    pre AtHome(r)  add Far(r)
    sample { x = uniform(-1, 1) }
  }
}
controller Finish(r: robot) {
  effect { r.done = 1 }
  oracle { pre AtHome(r), Far(r)  add Done(r) }
}
tasks {
  train { robot: 1 }
  test  { robot: 1 }
  init { for r: robot { r.x = 0  r.done = 0 } }
  goal { for r: robot { achieve Done(r) } }
}
plan { timeout: 2s, samples_per_step: 50, skeletons: 1, horizon: 4 }
"#;

#[test]
fn refinement_counts_the_frame_atoms_a_step_broke_and_not_the_adds_it_missed() {
    let d = compile(WANDER);
    let at_home = d
        .predicates
        .iter()
        .position(|p| p.name == "AtHome")
        .unwrap();
    let far = d.predicates.iter().position(|p| p.name == "Far").unwrap();
    let r = oracle_plan_first_task(&d, &Settings::from_domain(&d, 0));
    // Far and AtHome never hold together after Wander: every sample fails one of them.
    assert_ne!(r.outcome, Outcome::Solved, "{:?}", r.detail);
    let broken = r.broken.get(&at_home).copied().unwrap_or(0);
    assert!(broken > 0, "AtHome broke: {:?} ({:?})", r.broken, r.detail);
    assert!(
        !r.broken.contains_key(&far),
        "Far is Wander's add: {:?}",
        r.broken
    );
}

#[test]
fn a_step_that_keeps_its_frame_breaks_nothing() {
    // Wander stays home: AtHome holds after every sample, and a sample short of `Far` is the
    // only failure.
    let d = compile(&WANDER.replace("effect { r.x = x }", "effect { r.x = 0.1 * x }"));
    let r = oracle_plan_first_task(&d, &Settings::from_domain(&d, 0));
    assert_ne!(r.outcome, Outcome::Solved);
    assert!(r.broken.is_empty(), "{:?} ({:?})", r.broken, r.detail);
}
