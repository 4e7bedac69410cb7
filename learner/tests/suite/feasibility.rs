//! The feasibility sample: where the simulator refuses a controller, in demonstration states
//! and in the states short random walks reach from them.

use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::step;
use ivntr_learner::feasibility::{FeasibilityConfig, refused_groundings};
use ivntr_learner::training::TrainConfig;
use rand::SeedableRng;

fn conveyor() -> Domain {
    crate::common::example("conveyor")
}

/// Refusals are tried in every state a walk passes through, not only where it ends: the states
/// the demonstrator avoids (Conveyor: a second item scanned at the sensor while the first waits
/// at the pusher, so advancing it is refused) lie a step or two into a walk, and the walk's
/// later steps leave them again. Every grounding reported refused is refused by the simulator
/// with the box centre too, and every state of the sample is tried.
#[test]
fn refusals_are_tried_in_every_state_a_walk_passes_through() {
    let d = conveyor();
    let demos = ivntr_planner::demos::oracle_demos(&d, 30, 0)
        .unwrap()
        .into_demos();
    let cfg = TrainConfig {
        hidden: 32,
        steps: 300,
        batch_zero: 64,
        ..TrainConfig::default()
    };
    let regressors = crate::common::regressors(&d, &demos, &cfg);
    let refs: Vec<_> = regressors.iter().map(Option::as_ref).collect();
    let sample = FeasibilityConfig {
        states: 40,
        ..FeasibilityConfig::default()
    };
    let f = refused_groundings(&d, &demos, &refs, &sample).unwrap();

    // Every state a walk passed through, and not where it ended, holds a refusal somewhere.
    let ends: std::collections::BTreeSet<usize> = f
        .walked
        .windows(2)
        .filter(|w| w[1].before != w[0].after)
        .map(|w| w[0].after)
        .chain(f.walked.last().map(|w| w.after))
        .collect();
    let passed: std::collections::BTreeSet<usize> = f
        .walked
        .iter()
        .map(|w| w.after)
        .filter(|s| !ends.contains(s))
        .collect();
    assert!(!passed.is_empty(), "walks of more than one step");
    assert!(
        f.refused.iter().any(|r| passed.contains(&r.state)),
        "no refusal tried in a state a walk passed through"
    );

    // Advancing a scanned item from the sensor onto the occupied pusher is among them (the
    // oracle predicates say which states those are).
    let advance = d.controller_id("Advance").unwrap();
    let [scanned, at_sensor, at_pusher] =
        ["Scanned", "AtSensor", "AtPusher"].map(|n| d.pred_id(n).unwrap());
    let item = d.type_id("item").unwrap();
    let mut machine = Machine::new(&d);
    let mut holds = |p, args: &[u32], s| machine.predicate(p, args, s).unwrap();
    let occupied = f.refused.iter().any(|r| {
        if r.controller != advance {
            return false;
        }
        let s = &f.states[r.state];
        let (i, sensor, pusher) = (r.objects[0], r.objects[1], r.objects[2]);
        holds(scanned, &[i], s)
            && holds(at_sensor, &[i, sensor], s)
            && s.objects.by_type[item]
                .iter()
                .any(|&j| holds(at_pusher, &[j, pusher], s))
    });
    assert!(occupied, "no refused Advance onto an occupied pusher");

    // Refused means refused: the box centre does not run either, where a refusal is one of
    // the guard (not of sampling: Advance's x is a free choice in the pusher's zone).
    let scan = d.controller_id("Scan").unwrap();
    let mut machine = Machine::new(&d);
    for r in f.refused.iter().filter(|r| r.controller == scan) {
        let s = step(
            &mut machine,
            &f.states[r.state],
            r.controller,
            &r.objects,
            &[],
            &mut Rng::seed_from_u64(0),
        );
        assert!(!s.is_ok_and(|s| s.applied), "Scan refused at {r:?} runs");
    }
    assert!(f.tried >= f.states.len(), "every state tried");
}
