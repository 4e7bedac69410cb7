//! Refinement backtracks over samples, and the search yields distinct skeletons in order.

use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_planner::ground::AbstractTask;
use ivntr_planner::heuristic::HeuristicKind;
use ivntr_planner::search::{Algorithm, SkeletonSearch};
use ivntr_planner::{Outcome, Settings, SpecAbstraction};
use std::time::{Duration, Instant};

/// Step 1 places a slider anywhere in [0, 1]; step 2 only works when it sits above `THRESHOLD`.
/// Nothing in the abstraction tells the two apart, so only backtracking into step 1 succeeds.
fn slider(threshold: f64) -> Domain {
    slider_spec(threshold, "")
}

/// [`slider`], with `finish_params` (say `params { v in [0, 1] }` with its `sample`) on
/// Finish: every Place sample is then followed by up to `samples_per_step` Finish tries.
fn slider_spec(threshold: f64, finish_params: &str) -> Domain {
    let (params, sample) = if finish_params.is_empty() {
        ("", "")
    } else {
        (finish_params, "sample { v = uniform(0, 1) }")
    };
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
           {params}
           guard s.x > {threshold}
           effect {{ s.done = 1 }}
           oracle {{ pre Placed(s) add Done(s) {sample} }}
         }}
         tasks {{ train {{ slider: 1 }} test {{ slider: 1 }} init {{ }} goal {{ for s: slider {{ achieve Done(s) }} }} }}
         plan {{ timeout: 5s, samples_per_step: 50, skeletons: 1 }}"
    );
    let out = ivntr_compiler::compile(&src, &ivntr_compiler::natives::Natives::new());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}

fn run(domain: &Domain, samples: u64) -> ivntr_planner::PlanResult {
    let task = generate_one(domain, Dist::Train, 0, 0).unwrap();
    let mut settings = Settings::from_domain(domain, 3);
    settings.samples_per_step = samples;
    crate::support::oracle_plan(domain, &task, &settings)
}

#[test]
fn refinement_backtracks_into_earlier_steps() {
    let d = slider(0.9);
    let r = run(&d, 50);
    assert_eq!(r.outcome, Outcome::Solved);
    assert_eq!(
        r.tried, r.skeleton,
        "the last skeleton tried is the one that refined"
    );
    assert!(
        r.actions[0].params[0] > 0.9,
        "the kept sample of step 1 is one that lets step 2 succeed"
    );
    // Finish is parameterless (one try), so every failure of it sends refinement back to Place.
    assert!(
        r.stats.samples > 2,
        "{} samples: it backtracked",
        r.stats.samples
    );
    assert_eq!(
        r.stats.samples % 2,
        0,
        "each attempt is one Place sample plus one Finish try"
    );
}

#[test]
fn impossible_refinement_exhausts_its_budget() {
    let d = slider(2.0);
    let task = generate_one(&d, Dist::Train, 0, 0).unwrap();
    let mut settings = Settings::from_domain(&d, 3);
    settings.samples_per_step = 7;
    settings.sample_deepening = false;
    let r = crate::support::oracle_plan(&d, &task, &settings);
    assert_eq!(r.outcome, Outcome::SkeletonLimit);
    assert_eq!(
        r.stats.samples, 14,
        "7 samples of Place, each followed by one failed Finish"
    );
    // The sample deepening tries the skeleton once more, with ten times the tries, and ends
    // as the call would have.
    let deep = run(&d, 7);
    assert_eq!(deep.outcome, Outcome::SkeletonLimit);
    assert_eq!(deep.stats.samples, 14 + 10 * 14);
    assert!(r.detail.unwrap().contains("guard false"));
    assert!(r.skeleton.is_empty(), "nothing refined");
    assert_eq!(
        r.tried,
        ["Place slider0", "Finish slider0"],
        "the skeleton that failed"
    );
}

#[test]
fn skeletons_are_distinct_and_in_order() {
    let d = ivntr_domains::compile_bundled("blocks").unwrap();
    let task = generate_one(&d, Dist::Test, 5, 1).unwrap();
    let ops = SpecAbstraction::oracle_operators(&d);
    let abs =
        AbstractTask::new(&mut SpecAbstraction::new(&d), &ops, &task.init, &task.goal).unwrap();
    let mut search = SkeletonSearch::new(&abs, HeuristicKind::LmCut, Algorithm::Astar, 0, 10, 100);
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut seen = Vec::new();
    while let Ok(s) = search.next_skeleton(Some(deadline)) {
        // Each skeleton reaches the goal in the abstraction.
        let mut state = abs.init.clone();
        for &o in &s {
            assert!(abs.applicable(o, &state));
            state = abs.apply(o, &state);
        }
        assert!(abs.is_goal(&state));
        assert!(!seen.contains(&s), "distinct");
        if let Some(prev) = seen.last() {
            let prev: &Vec<usize> = prev;
            assert!(
                prev.len() <= s.len(),
                "A* yields skeletons in non-decreasing length"
            );
        }
        seen.push(s);
    }
    assert_eq!(seen.len(), 10);
}

#[test]
fn same_seed_same_plan() {
    let d = slider(0.5);
    let (a, b) = (run(&d, 50), run(&d, 50));
    assert_eq!(a.actions, b.actions);
}

/// Two ways to the goal: three steps over `a`, whose last can never run, and four over `b`.
/// A* offers the shorter first.
fn detour() -> Domain {
    let step = |name: &str, f: &str, from: i32, pre: &str, add: &str| {
        format!(
            "controller {name}(x: box) {{
               params {{ u in [0, 1] }}
               guard x.{f} > {from} - 0.5
               effect {{ x.{f} = {from} + 1 }}
               oracle {{ {pre} add {add} sample {{ u = uniform(0, 1) }} }}
             }}\n"
        )
    };
    let mut src = String::from(
        "domain detour
         type box { a: real, b: real, done: real }
         goal Done(x: box) = x.done > 0.5
         oracle A1(x: box) = x.a > 0.5
         oracle A2(x: box) = x.a > 1.5
         oracle B1(x: box) = x.b > 0.5
         oracle B2(x: box) = x.b > 1.5
         oracle B3(x: box) = x.b > 2.5
         controller EndA(x: box) {
           params { u in [0, 1] }
           guard x.a > 5
           effect { x.done = 1 }
           oracle { pre A2(x) add Done(x) sample { u = uniform(0, 1) } }
         }
         controller EndB(x: box) {
           params { u in [0, 1] }
           guard x.b > 2.5
           effect { x.done = 1 }
           oracle { pre B3(x) add Done(x) sample { u = uniform(0, 1) } }
         }\n",
    );
    src += &step("StartA", "a", 0, "", "A1(x)");
    src += &step("MidA", "a", 1, "pre A1(x)", "A2(x)");
    src += &step("StartB", "b", 0, "", "B1(x)");
    src += &step("MidB", "b", 1, "pre B1(x)", "B2(x)");
    src += &step("LateB", "b", 2, "pre B2(x)", "B3(x)");
    src += "tasks { train { box: 1 } test { box: 1 } init { } goal { for x: box { achieve Done(x) } } }
            plan { timeout: 30s, samples_per_step: 50, skeletons: 8 }";
    let out = ivntr_compiler::compile(&src, &ivntr_compiler::natives::Natives::new());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}

#[test]
fn a_skeleton_that_uses_up_its_share_yields_to_the_next() {
    // Refined to exhaustion, the first skeleton would take 50³ samples (every StartA sample ×
    // every MidA sample × 50 failing EndA tries) before the second got a turn; its share is 50
    // per step, so the second refines after a few hundred.
    let d = detour();
    let r = run(&d, 50);
    assert_eq!(r.outcome, Outcome::Solved, "{:?}", r.detail);
    assert_eq!(
        r.skeleton,
        ["StartB box0", "MidB box0", "LateB box0", "EndB box0"]
    );
    assert!(
        r.stats.samples < 1000,
        "{} samples over {} skeletons: each failing one's share at most (50 per step)",
        r.stats.samples,
        r.stats.skeletons
    );
}

#[test]
fn a_deferred_skeleton_is_refined_again_with_a_larger_share() {
    // Each Place sample below 0.8 costs 51 samples (it and 50 failing Finish tries), so the
    // first share (2 steps × 50) covers two Place samples; the only skeleton is refined again,
    // once the stream has ended, with 4× and 16× the share, until a Place sample clears 0.8.
    let d = slider_spec(0.8, "params { v in [0, 1] }");
    let r = run(&d, 50);
    assert_eq!(r.outcome, Outcome::Solved, "{:?}", r.detail);
    assert!(r.actions[0].params[0] > 0.8);
    assert!(
        r.stats.samples > 100,
        "{} samples: more than the first share",
        r.stats.samples
    );
}
