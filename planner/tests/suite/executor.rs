//! Executors: the simulator, the fake robot's drift, and closed-loop execution that observes
//! after every action and replans when the observed atoms are not the plan's.

use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::taskgen::generate_one;
use ivntr_planner::execute::execution_rng;
use ivntr_planner::executor::{
    Drift, DriftingExecutor, ExecError, Executor, SimExecutor, closed_loop, open_loop,
};
use ivntr_planner::refine::Action;
use ivntr_planner::robot::RobotFault;
use ivntr_planner::robot::wire::REFUSED;
use ivntr_planner::sesame::PlanError;
use ivntr_planner::{OracleSampler, Settings, SpecAbstraction};

/// A robot walks onto a mark (Go) and finishes there (Finish needs it within `tol`).
fn walk(tol: f64) -> Domain {
    let src = format!(
        "domain walk
         type robot {{ at: pose2, done: real }}
         type mark {{ at: pose2 }}
         fn near(r: robot, m: mark) -> bool = dist(vec2(r.at.x, r.at.y), vec2(m.at.x, m.at.y)) < {tol}
         goal Visited(r: robot) = r.done > 0.5
         oracle Near(r: robot, m: mark) = near(r, m)
         controller Go(r: robot, m: mark) {{
           effect {{ r.at = pose2(m.at.x, m.at.y, m.at.theta) }}
           oracle {{ add Near(r, m) }}
         }}
         controller Finish(r: robot, m: mark) {{
           guard near(r, m)
           effect {{ r.done = 1 }}
           oracle {{ pre Near(r, m) add Visited(r) }}
         }}
         tasks {{
           train {{ robot: 1, mark: 1 }} test {{ robot: 1, mark: 1 }}
           init {{ for m: mark {{ m.at = pose2(2, 1, 0.5) }} for r: robot {{ r.at = pose2(0, 0, 0) }} }}
           goal {{ for r: robot {{ achieve Visited(r) }} }}
         }}
         plan {{ timeout: 5s, samples_per_step: 5, skeletons: 2 }}"
    );
    let out = ivntr_compiler::compile(&src, &ivntr_compiler::natives::Natives::new());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}

fn go(d: &Domain) -> Action {
    Action {
        controller: d.controller_id("Go").unwrap(),
        objects: vec![0, 1],
        params: vec![],
    }
}

#[test]
fn a_drifting_move_lands_shifted_and_turned_and_leaves_the_rest() {
    let d = walk(0.1);
    let task = generate_one(&d, Dist::Train, 0, 0).unwrap();
    let drift = Drift {
        metres: 0.05,
        degrees: 4.0,
    };
    let run = |seed: u64| {
        let sim = SimExecutor::new(&d, task.init.clone(), execution_rng(0, 0));
        let mut fake = DriftingExecutor::new(&d, sim, drift, execution_rng(seed, 0));
        fake.execute(&go(&d)).unwrap();
        fake.observe().unwrap()
    };
    let s = run(1);
    // robot0: at (x, y, theta), done; mark0: at.
    let (x, y, theta) = (s.data[0], s.data[1], s.data[2]);
    let shift = ((x - 2.0).powi(2) + (y - 1.0).powi(2)).sqrt();
    assert!(
        (shift - 0.05).abs() < 1e-12,
        "shifted by exactly the drift: {shift}"
    );
    assert!((theta - 0.5).abs() <= 4f64.to_radians() + 1e-12 && theta != 0.5);
    assert_eq!(&s.data[4..7], &[2.0, 1.0, 0.5], "the mark did not move");
    assert_eq!(run(1), s, "the same seed drifts the same way");
    assert_ne!(run(2), s);
}

#[test]
fn closed_loop_replans_when_the_observed_atoms_diverge() {
    let settings = |d: &Domain| Settings::from_domain(d, 0);
    // No drift: closed loop runs the one plan and reaches the goal, as open loop does.
    let d = walk(0.1);
    let task = generate_one(&d, Dist::Test, 0, 0).unwrap();
    let plan = |d: &Domain, ex: &mut dyn Executor, replans| {
        closed_loop(
            d,
            &mut SpecAbstraction::new(d),
            &SpecAbstraction::oracle_operators(d),
            &mut OracleSampler::new(d),
            ex,
            &task,
            &settings(d),
            replans,
        )
        .unwrap()
    };
    let mut sim = SimExecutor::new(&d, task.init.clone(), execution_rng(0, 0));
    let run = plan(&d, &mut sim, 3);
    assert!(
        run.reached && run.replans == 0 && run.stopped.is_none(),
        "{run:?}"
    );
    assert_eq!(run.steps, 2);
    // A drift past the tolerance: every Go lands off the mark, the observed state lacks Near,
    // and closed loop replans until its budget is spent, then runs the rest of the plan.
    let drift = Drift {
        metres: 0.3,
        degrees: 0.0,
    };
    let fake = || {
        let sim = SimExecutor::new(&d, task.init.clone(), execution_rng(0, 0));
        let mut r = execution_rng(0, 0);
        r.set_stream(7);
        DriftingExecutor::new(&d, sim, drift, r)
    };
    let mut ex = fake();
    let run = plan(&d, &mut ex, 3);
    assert!(!run.reached, "{run:?}");
    assert_eq!(run.replans, 3);
    assert!(
        run.stopped
            .as_deref()
            .unwrap()
            .contains("diverged after 3 replans")
    );
    assert_eq!(
        run.steps,
        4 + 1,
        "a Go per plan, then the last plan's Finish as it stood"
    );
    // Open loop reaches no further.
    let mut ex = fake();
    let finish = Action {
        controller: d.controller_id("Finish").unwrap(),
        objects: vec![0, 1],
        params: vec![],
    };
    let open = open_loop(&d, &mut ex, &task.goal, &[go(&d), finish]).unwrap();
    assert!(!open.reached && open.steps == 2);
}

/// A divergence at the plan's last action is a divergence too: the goal (being at the mark)
/// does not hold in what was observed, so closed loop plans again rather than stop.
#[test]
fn a_divergence_at_the_last_action_is_replanned() {
    let src = "domain reach
         type robot { at: pose2 }
         type mark { at: pose2 }
         goal At(r: robot, m: mark) = dist(vec2(r.at.x, r.at.y), vec2(m.at.x, m.at.y)) < 0.1
         controller Go(r: robot, m: mark) {
           effect { r.at = pose2(m.at.x, m.at.y, m.at.theta) }
           oracle { add At(r, m) }
         }
         tasks {
           train { robot: 1, mark: 1 } test { robot: 1, mark: 1 }
           init { for m: mark { m.at = pose2(2, 1, 0.5) } for r: robot { r.at = pose2(0, 0, 0) } }
           goal { for r: robot { achieve At(r, objects(mark)[0]) } }
         }
         plan { timeout: 5s, samples_per_step: 5, skeletons: 2 }";
    let out = ivntr_compiler::compile(src, &ivntr_compiler::natives::Natives::new());
    let d = out
        .domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics));
    let task = generate_one(&d, Dist::Test, 0, 0).unwrap();
    let sim = SimExecutor::new(&d, task.init.clone(), execution_rng(0, 0));
    let mut r = execution_rng(0, 0);
    r.set_stream(7);
    let drift = Drift {
        metres: 0.3,
        degrees: 0.0,
    };
    let mut ex = DriftingExecutor::new(&d, sim, drift, r);
    let run = closed_loop(
        &d,
        &mut SpecAbstraction::new(&d),
        &SpecAbstraction::oracle_operators(&d),
        &mut OracleSampler::new(&d),
        &mut ex,
        &task,
        &Settings::from_domain(&d, 0),
        2,
    )
    .unwrap();
    assert!(!run.reached);
    assert_eq!((run.replans, run.steps), (2, 3), "{run:?}");
    assert_eq!(run.diverged, ["-At(robot0, mark0)"]);
}

/// A robot whose safety check refuses the first `n` actions before anything moves.
struct Refusing<'d> {
    sim: SimExecutor<'d>,
    n: usize,
    refused: usize,
}

impl Executor for Refusing<'_> {
    fn observe(&mut self) -> Result<ivntr_compiler::state::State, ExecError> {
        self.sim.observe()
    }
    fn execute(&mut self, a: &Action) -> Result<ivntr_planner::executor::Executed, ExecError> {
        if self.refused < self.n {
            self.refused += 1;
            return Err(ExecError::Robot(RobotFault::new(
                REFUSED,
                "the body target is outside the map",
            )));
        }
        self.sim.execute(a)
    }
}

#[test]
fn a_refused_action_is_planned_again_and_a_fault_is_not() {
    let d = walk(0.1);
    let task = generate_one(&d, Dist::Test, 0, 0).unwrap();
    let run = |ex: &mut dyn Executor, replans| {
        closed_loop(
            &d,
            &mut SpecAbstraction::new(&d),
            &SpecAbstraction::oracle_operators(&d),
            &mut OracleSampler::new(&d),
            ex,
            &task,
            &Settings::from_domain(&d, 0),
            replans,
        )
    };
    let sim = || SimExecutor::new(&d, task.init.clone(), execution_rng(0, 0));
    // Refused twice: nothing moved, so the loop plans again and then reaches the goal.
    let mut ex = Refusing {
        sim: sim(),
        n: 2,
        refused: 0,
    };
    let done = run(&mut ex, 3).unwrap();
    assert!(done.reached && done.replans == 2, "{done:?}");
    // Refused more often than the budget allows: the refusal is the error.
    let mut ex = Refusing {
        sim: sim(),
        n: 10,
        refused: 0,
    };
    match run(&mut ex, 3) {
        Err(PlanError::Robot(f)) => assert_eq!(f.code, REFUSED),
        other => panic!("{other:?}"),
    }
}
