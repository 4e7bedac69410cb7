//! Noise rollouts: a refined plan is simulated again under fresh draws of the simulator's noise
//! and kept only if each reaches the goal.
//!
//! The spec's Move lands within ±0.05 of where it aims, and the goal wants the slider strictly
//! between 0.7 and 0.9: a plan aiming near either edge refines under its own draw and misses
//! under about half of the others, as a learned Climb-Measure plan whose standing point was at
//! the edge of the arm's reach did in execution.

use crate::support::{compile, oracle_plan_first_task, timeless};
use ivntr_compiler::ir::Dist;
use ivntr_compiler::taskgen::generate_one;
use ivntr_planner::execute::execute_found;
use ivntr_planner::{Outcome, Settings};

const NOISY: &str = r#"
domain noisy
type slider { pos: real }
goal Placed(s: slider) = 0.7 < s.pos && s.pos < 0.9
controller Move(s: slider) {
  params { x in [0, 1] }
  effect { s.pos = x + uniform(-0.05, 0.05) }
  oracle {
    add Placed(s)
    sample { x = uniform(0, 1) }
  }
}
tasks {
  train { slider: 1 }
  test  { slider: 1 }
  init { for s: slider { s.pos = 0 } }
  goal { for s: slider { achieve Placed(s) } }
}
plan { timeout: 5s, samples_per_step: 50, skeletons: 1, horizon: 4 }
"#;

#[test]
fn rollouts_keep_only_plans_that_survive_other_noise() {
    let d = compile(NOISY);
    let task = generate_one(&d, Dist::Train, 0, 0).unwrap();
    let (mut missed_without, mut missed_with) = (0, 0);
    for seed in 0..16 {
        let with = Settings::from_domain(&d, seed);
        let without = Settings {
            noise_rollouts: 0,
            ..with.clone()
        };
        for (settings, missed) in [(&with, &mut missed_with), (&without, &mut missed_without)] {
            let r = oracle_plan_first_task(&d, settings);
            assert_eq!(r.outcome, Outcome::Solved, "seed {seed}: {:?}", r.detail);
            // Execution meets its own noise, which no rollout drew.
            if !execute_found(&d, &task, &r, settings, 0).unwrap() {
                *missed += 1;
            }
        }
        // What the rollouts keep aims well inside the goal's band.
        let x = oracle_plan_first_task(&d, &with).actions[0].params[0];
        assert!((0.74..=0.86).contains(&x), "seed {seed}: aims at {x}");
    }
    assert!(
        missed_without > 0,
        "without rollouts some plan misses in execution"
    );
    assert_eq!(missed_with, 0, "with them none does");
}

#[test]
fn rollouts_change_nothing_where_the_simulator_has_no_noise() {
    let d = compile(&NOISY.replace("x + uniform(-0.05, 0.05)", "x"));
    for seed in 0..8 {
        let with = Settings::from_domain(&d, seed);
        let without = Settings {
            noise_rollouts: 0,
            ..with.clone()
        };
        assert_eq!(
            timeless(&oracle_plan_first_task(&d, &with)),
            timeless(&oracle_plan_first_task(&d, &without)),
            "seed {seed}"
        );
    }
}
