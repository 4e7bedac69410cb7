//! The speed-independent budget (`--budget nodes:N,samples:M`) and duplicate detection.

use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_planner::budget::Budget;
use ivntr_planner::{Outcome, PlanResult, Settings};

fn satellites() -> Domain {
    let src = ivntr_domains::find("satellites").unwrap().source;
    let out = ivntr_compiler::compile(src, &ivntr_domains::natives());
    out.domain.unwrap()
}

fn run(domain: &Domain, task: u64, settings: &Settings) -> PlanResult {
    let task = generate_one(domain, Dist::Test, 10_000, task).unwrap();
    crate::support::oracle_plan(domain, &task, settings)
}

#[test]
fn budgets_parse_both_parts_and_refuse_the_rest() {
    assert_eq!(
        Budget::parse("nodes:100,samples:20"),
        Ok(Budget {
            nodes: 100,
            samples: 20
        })
    );
    assert_eq!(
        Budget::parse(" samples:20 , nodes:100 ")
            .unwrap()
            .to_string(),
        "nodes:100,samples:20"
    );
    for bad in [
        "",
        "nodes:100",
        "samples:3",
        "nodes:1,samples:x",
        "nodes:0,samples:1",
        "nodes:1,nodes:2,samples:1",
        "edges:1,samples:1",
        "nodes=1,samples=1",
    ] {
        let e = Budget::parse(bad).unwrap_err();
        assert!(e.contains("nodes:N,samples:M"), "{bad}: {e}");
    }
}

#[test]
fn a_budget_replaces_the_timeout_and_runs_out_by_count() {
    let d = satellites();
    let mut s = Settings::from_domain(&d, 0);
    Budget {
        nodes: 1,
        samples: 1_000,
    }
    .apply(&mut s);
    assert!(s.timeout.is_infinite());
    let r = run(&d, 0, &s);
    assert_eq!(r.outcome, Outcome::NodeBudget, "{:?}", r.detail);
    assert!(r.stats.expanded <= 1);

    let mut s = Settings::from_domain(&d, 0);
    Budget {
        nodes: 100_000,
        samples: 1,
    }
    .apply(&mut s);
    let r = run(&d, 0, &s);
    assert_eq!(r.outcome, Outcome::SampleBudget, "{:?}", r.detail);
    assert_eq!(r.stats.samples, 1);

    // Generous counts solve it, the same way twice: nothing depends on the clock.
    let mut s = Settings::from_domain(&d, 0);
    Budget {
        nodes: 100_000,
        samples: 10_000,
    }
    .apply(&mut s);
    let (a, b) = (run(&d, 0, &s), run(&d, 0, &s));
    assert_eq!(a.outcome, Outcome::Solved);
    assert_eq!(a.skeleton, b.skeleton);
    assert_eq!(a.stats.expanded, b.stats.expanded);
}

#[test]
fn without_duplicate_detection_the_search_expands_more() {
    let d = satellites();
    let mut with = Settings::from_domain(&d, 0);
    with.max_nodes = 200_000;
    let mut without = with.clone();
    without.duplicate_detection = false;
    let (mut more, mut tasks) = (0, 0);
    for t in 0..4 {
        let a = run(&d, t, &with);
        let b = run(&d, t, &without);
        assert_eq!(a.outcome, Outcome::Solved, "task {t}");
        if b.outcome == Outcome::Solved {
            // Both find optimal skeletons under A* with an admissible heuristic.
            assert_eq!(a.skeleton.len(), b.skeleton.len(), "task {t}");
        }
        tasks += 1;
        more += usize::from(b.stats.expanded > a.stats.expanded);
    }
    assert!(more >= tasks / 2, "{more} of {tasks} tasks expanded more");
}
