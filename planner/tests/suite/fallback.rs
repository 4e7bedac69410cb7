//! The path fallback: once skeleton search with duplicate detection is exhausted without a
//! refinement, the stream goes on with the orderings it pruned.
//!
//! The spec's Light operator is wrong in the way a learned one can be: it omits `Armed(l)`,
//! which Light's guard needs. Lighting first and arming second reaches the same abstract state
//! as arming first, so duplicate detection keeps only whichever path the search's tie-breaking
//! reaches first; where that is the one that cannot refine, the call was given up.

use crate::support::timeless;
use ivntr_compiler::ir::Domain;
use ivntr_planner::{Outcome, PlanResult, Settings};

const LAMPS: &str = r#"
domain lamps
type lamp { on: real, armed: real }
goal Lit(l: lamp)   = l.on > 0.5
goal Armed(l: lamp) = l.armed > 0.5
controller Arm(l: lamp) {
  guard l.armed < 0.5
  effect { l.armed = 1 }
  oracle { add Armed(l) }
}
// Physically Light needs the lamp armed; its operator does not say so.
controller Light(l: lamp) {
  guard l.armed > 0.5
  effect { l.on = 1 }
  oracle { add Lit(l) }
}
tasks {
  train { lamp: 1 }
  test  { lamp: 1 }
  init { for l: lamp { l.on = 0; l.armed = 0 } }
  goal { for l: lamp { achieve Lit(l); achieve Armed(l) } }
}
plan { timeout: 5s, samples_per_step: 1, skeletons: 8, horizon: 10 }
"#;

fn lamps() -> Domain {
    crate::support::compile(LAMPS)
}

fn run(domain: &Domain, settings: &Settings) -> PlanResult {
    crate::support::oracle_plan_first_task(domain, settings)
}

#[test]
fn the_fallback_offers_the_ordering_that_duplicate_detection_pruned() {
    let d = lamps();
    let mut pruned = 0;
    for seed in 0..16 {
        let with = Settings::from_domain(&d, seed);
        let without = Settings {
            path_fallback: false,
            ..with.clone()
        };
        let (a, b) = (run(&d, &with), run(&d, &without));
        assert_eq!(a.outcome, Outcome::Solved, "seed {seed}: {:?}", a.detail);
        assert_eq!(a.skeleton, ["Arm lamp0", "Light lamp0"], "seed {seed}");
        match b.outcome {
            Outcome::Solved => {
                assert_eq!(
                    timeless(&a),
                    timeless(&b),
                    "seed {seed}: the fallback changed a solved call"
                );
            }
            Outcome::SearchExhausted => {
                pruned += 1;
                // The ordering that failed first, then the one the fallback found.
                assert_eq!(a.stats.skeletons, 2, "seed {seed}");
                assert_eq!(b.stats.skeletons, 1, "seed {seed}");
            }
            o => panic!("seed {seed}: {o:?}"),
        }
    }
    // Tie-breaking is seeded: some seeds reach the unrefinable ordering first.
    assert!(
        (1..16).contains(&pruned),
        "{pruned} of 16 seeds pruned the refinable ordering"
    );
}

#[test]
fn without_duplicate_detection_there_is_no_fallback_and_an_unreachable_goal_is_not_searched_again()
{
    let d = lamps();
    // The reference's search offers both orderings by itself.
    for seed in 0..4 {
        let mut s = Settings::from_domain(&d, seed);
        s.duplicate_detection = false;
        assert_eq!(run(&d, &s).outcome, Outcome::Solved, "seed {seed}");
    }
    // With Arm's add effect gone no skeleton exists: the first search ends with none, and the
    // fallback, which only re-offers pruned orderings, does not run.
    let broken =
        crate::support::compile(&LAMPS.replace("oracle { add Armed(l) }", "oracle { add Lit(l) }"));
    let r = run(&broken, &Settings::from_domain(&broken, 0));
    assert_ne!(r.outcome, Outcome::Solved);
    assert_eq!(r.stats.skeletons, 0);
}
