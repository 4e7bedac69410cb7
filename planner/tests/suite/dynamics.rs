//! `ivntr check --dynamics`: oracle operators checked against their controllers. The bundled
//! specs agree with their dynamics; a Blocks copy with a delete effect dropped, or an add effect
//! wrong, reports exactly that.

use ivntr_compiler::ir::Domain;
use ivntr_planner::dynamics::{Kind, Options, Report, check};

fn compile(src: &str) -> Domain {
    let out = ivntr_compiler::compile(src, &ivntr_domains::natives());
    out.domain
        .unwrap_or_else(|| panic!("{:?}", out.diagnostics))
}

fn blocks() -> &'static str {
    ivntr_domains::find("blocks").expect("bundled").source
}

/// Blocks with `from` replaced by `to` (exactly once).
fn mutated(from: &str, to: &str) -> Domain {
    let src = blocks();
    assert_eq!(src.matches(from).count(), 1, "`{from}` occurs once");
    compile(&src.replace(from, to))
}

fn options(tasks: u64) -> Options {
    Options {
        tasks,
        seed: 0,
        plan_timeout: 1.0,
        ..Options::default()
    }
}

/// [`options`] for a bundled spec, whose every plan must be found: the oracle plans these
/// tasks in milliseconds, and the generous timeout only keeps a loaded machine (the test
/// suite's other binaries beside it) from failing the count of plans solved.
fn every_plan(tasks: u64) -> Options {
    Options {
        plan_timeout: 30.0,
        ..options(tasks)
    }
}

/// Every (operator, kind, atom) reported.
fn found(r: &Report) -> Vec<(String, Kind, String)> {
    r.operators
        .iter()
        .flat_map(|o| {
            o.discrepancies
                .iter()
                .map(|d| (o.operator.clone(), d.kind, d.atom.clone()))
        })
        .collect()
}

/// With seed 0. (Other seeds find rare disagreements off the plans: for most of seeds 3–9 a
/// random walk in Blocks re-marks a pair the other way round, and AchieveGoal does not delete
/// the old GoalAchieved(bottom, top); see docs/language.md.)
#[test]
fn satellites_blocks_and_measure_mul_agree_with_their_dynamics() {
    for name in ["satellites", "blocks", "measure-mul"] {
        let domain = compile(ivntr_domains::find(name).expect("bundled").source);
        let r = check(&domain, &every_plan(10));
        assert!(r.is_clean(), "{name}:\n{r}");
        assert_eq!(r.plans_solved, 20, "{name}:\n{r}");
        for o in &r.operators {
            assert!(o.steps > 0, "{name}: {} never checked\n{r}", o.operator);
        }
    }
}

/// The Climb domains' oracles follow the reference's operators, which do not describe every
/// change their controllers make: Climb-Transport's `Put` adds only GoalAchieved, while the
/// controller also opens the gripper (HandEmpty), lets go of the target (HoldingTgt) and leaves
/// it where the hand sees it (HandSees). The check reports that on every plan's last step.
/// (Its other findings, and Climb-Measure's, come from probes in states off the plans, where
/// preconditions such as PlaceStair's `Close(r, t)` do not guarantee the effects.)
#[test]
fn the_climb_domains_are_checked_and_transport_put_is_flagged() {
    for name in ["climb-measure", "climb-transport"] {
        let domain = compile(ivntr_domains::find(name).expect("bundled").source);
        let r = check(&domain, &every_plan(3));
        assert!(r.findings.is_empty(), "{name}:\n{r}");
        assert_eq!(r.plans_solved, 6, "{name}:\n{r}");
        for o in &r.operators {
            assert!(o.steps > 0, "{name}: {} never checked\n{r}", o.operator);
        }
        if name == "climb-transport" {
            for (kind, atom) in [
                (Kind::MissingAdd, "HandEmpty(r)"),
                (Kind::MissingAdd, "HandSees(r, a)"),
                (Kind::MissingDelete, "HoldingTgt(r, a)"),
            ] {
                let d = r
                    .find("Put", kind, atom)
                    .unwrap_or_else(|| panic!("Put {atom}:\n{r}"));
                assert!(d.in_plans > 0, "\n{r}");
            }
        }
    }
}

#[test]
fn a_dropped_delete_effect_is_reported_as_missing() {
    // Stack without `del Clear(o)`: the block stacked onto is no longer clear.
    let domain = mutated("del Holding(r, b), Clear(o)", "del Holding(r, b)");
    let r = check(&domain, &options(5));
    assert_eq!(
        found(&r),
        vec![(
            "Stack".to_string(),
            Kind::MissingDelete,
            "Clear(o)".to_string()
        )],
        "\n{r}"
    );
    let d = r.find("Stack", Kind::MissingDelete, "Clear(o)").unwrap();
    assert!(d.count > 0);
    assert_eq!(
        d.count,
        r.operators
            .iter()
            .find(|o| o.operator == "Stack")
            .unwrap()
            .steps
    );
    assert!(d.example.before.iter().any(|a| a.starts_with("Clear(")));
    assert!(!r.is_clean());
    let text = r.to_string();
    assert!(
        text.contains("missing delete effect (became false): Clear(o)"),
        "{text}"
    );
}

#[test]
fn a_wrong_add_effect_is_reported() {
    // Stack adding On(o, b) instead of On(b, o).
    let domain = mutated(
        "add On(b, o), GripperOpen(r)",
        "add On(o, b), GripperOpen(r)",
    );
    let r = check(&domain, &options(5));
    assert_eq!(
        found(&r),
        vec![
            (
                "Stack".to_string(),
                Kind::AddNotTrue,
                "On(o, b)".to_string()
            ),
            (
                "Stack".to_string(),
                Kind::MissingAdd,
                "On(b, o)".to_string()
            ),
        ],
        "\n{r}"
    );
    assert!(r.find("Stack", Kind::AddNotTrue, "On(o, b)").unwrap().count > 0);
}

#[test]
fn a_precondition_the_guard_does_not_honour_is_reported() {
    // PickFromTable without `Clear(b)`: probes pick up blocks with another block on them,
    // which the controller's guard refuses.
    let domain = mutated(
        "pre OnTable(b), Clear(b), GripperOpen(r)",
        "pre OnTable(b), GripperOpen(r)",
    );
    let r = check(&domain, &options(5));
    let d = r
        .find("PickFromTable", Kind::GuardRejects, "")
        .unwrap_or_else(|| panic!("\n{r}"));
    assert!(d.count > 0);
}

#[test]
fn the_check_is_deterministic_per_seed() {
    let domain = compile(blocks());
    let a = check(&domain, &options(3));
    let b = check(&domain, &options(3));
    assert_eq!(a, b);
    let c = check(
        &domain,
        &Options {
            seed: 1,
            ..options(3)
        },
    );
    assert_ne!(a.operators, c.operators);
}

#[test]
fn runtime_errors_are_findings_not_panics() {
    // The classifier of `Bad` indexes out of range once the ball has moved.
    let domain = compile(
        "domain broken
         type ball { x: real }
         goal Far(b: ball) = b.x > 1
         oracle Bad(b: ball) = if b.x > 0.5 then [1, 2][3] > 0 else true
         controller Push(b: ball) {
           params { dx in [0, 2] }
           effect { b.x = b.x + dx }
           oracle { pre Bad(b) add Far(b) sample { dx = uniform(1, 2) } }
         }
         tasks { train { ball: 1 } test { ball: 2 }
           init { for b: ball { b.x = 0 } } goal { for b: ball { achieve Far(b) } } }",
    );
    let r = check(&domain, &options(2));
    assert!(!r.findings.is_empty(), "\n{r}");
    assert!(!r.is_clean());
    assert!(r.findings.iter().all(|f| f.span.is_some()));
}

#[test]
fn a_spec_without_tasks_is_a_finding() {
    let domain = compile(
        "domain bare
         type ball { x: real }
         goal Far(b: ball) = b.x > 1
         controller Push(b: ball) { effect { b.x = 2 } oracle { add Far(b) } }",
    );
    let r = check(&domain, &options(3));
    assert_eq!(r.findings.len(), 1, "\n{r}");
    assert_eq!(r.steps, 0);
}
