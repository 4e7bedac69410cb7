//! The sample deepening: once the skeletons have run out without a refinement, each skeleton
//! whose samples ran out is refined once more with more tries per step.
//!
//! The spec's sampler is poor in the way a learned one can be: it proposes the dial's setting
//! uniformly, and only one proposal in ten reaches the goal's region, so the reference's ten
//! tries per step miss it about a third of the time.

use crate::support::timeless;
use ivntr_compiler::ir::Domain;
use ivntr_planner::{Outcome, PlanResult, Settings};

const DIAL: &str = r#"
domain dial
type dial { x: real }
goal High(d: dial) = d.x > 0.9
controller Set(d: dial) {
  params { v in [0, 1] }
  effect { d.x = v }
  oracle {
    add High(d)
    sample { v = uniform(0, 1) }
  }
}
tasks {
  train { dial: 1 }
  test  { dial: 1 }
  init { for d: dial { d.x = 0 } }
  goal { for d: dial { achieve High(d) } }
}
plan { timeout: 5s, samples_per_step: 10, skeletons: 1, horizon: 4 }
"#;

fn dial() -> Domain {
    crate::support::compile(DIAL)
}

fn run(domain: &Domain, settings: &Settings) -> PlanResult {
    crate::support::oracle_plan_first_task(domain, settings)
}

#[test]
fn the_deepening_refines_a_skeleton_whose_first_tries_missed_and_leaves_solved_calls_alone() {
    let d = dial();
    let mut missed = 0;
    for seed in 0..16 {
        let with = Settings::from_domain(&d, seed);
        let without = Settings {
            sample_deepening: false,
            ..with.clone()
        };
        let (a, b) = (run(&d, &with), run(&d, &without));
        assert_eq!(a.outcome, Outcome::Solved, "seed {seed}: {:?}", a.detail);
        assert!(a.states.last().unwrap().data[0] > 0.9, "seed {seed}");
        match b.outcome {
            Outcome::Solved => {
                assert_eq!(
                    timeless(&a),
                    timeless(&b),
                    "seed {seed}: a solved call changed"
                );
                assert!(b.stats.samples <= 10, "seed {seed}");
            }
            Outcome::SkeletonLimit => {
                missed += 1;
                // The ten first tries, then the deepening's.
                assert_eq!(b.stats.samples, 10, "seed {seed}");
                assert!(a.stats.samples > 10, "seed {seed}");
                assert_eq!(a.stats.skeletons, 1, "seed {seed}");
            }
            o => panic!("seed {seed}: {o:?}"),
        }
    }
    // One try in ten succeeds: about a third of the seeds miss with ten tries.
    assert!(
        (1..16).contains(&missed),
        "{missed} of 16 seeds missed with ten tries"
    );
}

#[test]
fn the_deepening_does_not_outlast_the_deadline_or_rescue_an_impossible_step() {
    // The goal's region is out of the parameter box: no number of tries reaches it, and the
    // deepening's hundred tries end as the ten did.
    let d = crate::support::compile(&DIAL.replace("d.x > 0.9", "d.x > 1.5"));
    let s = Settings::from_domain(&d, 0);
    let r = run(&d, &s);
    assert_eq!(r.outcome, Outcome::SkeletonLimit);
    assert_eq!(
        r.stats.samples,
        10 + 10 * ivntr_planner::sesame::DEEPEN_TRIES
    );
    // With no time left, it ends on the deadline, as any call does.
    let r = run(&d, &Settings { timeout: 0.0, ..s });
    assert_eq!(r.outcome, Outcome::Timeout);
}
