//! Effect vectors that contradict themselves along the demonstrations (`consistency`).

use crate::common;
use ivntr_learner::consistency::{conflicting_demos, contradicts};
use ivntr_learner::group::Group;
use ivntr_learner::labels::{Effect, EffectVector};
use ivntr_learner::selection::Choice;

/// A vector of Blocks' controllers from `(controller name, effect)` entries.
fn vector(d: &ivntr_compiler::ir::Domain, entries: &[(&str, Effect)]) -> EffectVector {
    let mut v = vec![Effect::None; d.controllers.len()];
    for (name, e) in entries {
        let c = d.controllers.iter().position(|c| c.name == *name).unwrap();
        v[c] = *e;
    }
    v
}

#[test]
fn the_oracles_vectors_hold_along_blocks_demonstrations_and_a_reversed_entry_does_not() {
    let d = common::domain("blocks");
    let demos = common::demos(&d, 12);
    assert!(demos.len() >= 10);
    let ty = |n: &str| d.types.iter().position(|t| t.name == n).unwrap();
    let steps = || {
        demos.iter().map(|x| {
            x.actions
                .iter()
                .map(|a| (a.controller, a.objects.as_slice()))
        })
    };
    use Effect::{Add, Del};
    let robot = Group {
        types: vec![ty("robot")],
        binding: vec![0],
    };
    let gripper_open = vector(
        &d,
        &[
            ("PickFromTable", Del),
            ("PutOnTable", Add),
            ("Stack", Add),
            ("Unstack", Del),
        ],
    );
    assert_eq!(conflicting_demos(&d, &robot, &gripper_open, steps()), 0);
    let holding = vector(
        &d,
        &[
            ("PickFromTable", Add),
            ("PutOnTable", Del),
            ("Stack", Del),
            ("Unstack", Add),
        ],
    );
    let robot_block = Group {
        types: vec![ty("robot"), ty("block")],
        binding: vec![0, 0],
    };
    assert_eq!(conflicting_demos(&d, &robot_block, &holding, steps()), 0);
    // Stacking closes the gripper too, so a pick then a stack deletes twice: every
    // demonstration that stacks a block it picked contradicts this vector.
    let reversed = vector(
        &d,
        &[
            ("PickFromTable", Del),
            ("PutOnTable", Add),
            ("Stack", Del),
            ("Unstack", Del),
        ],
    );
    let stacking = demos
        .iter()
        .filter(|x| {
            x.actions
                .iter()
                .any(|a| d.controllers[a.controller].name == "Stack")
        })
        .count();
    assert!(stacking > 0);
    assert!(conflicting_demos(&d, &robot, &reversed, steps()) >= stacking);

    let choice = |effects: Option<EffectVector>| Choice {
        name: "P0".into(),
        types: vec![ty("robot")],
        effects: effects.map(|v| (v, vec![0])),
    };
    assert!(contradicts(&d, &demos, &choice(Some(reversed))));
    assert!(!contradicts(&d, &demos, &choice(Some(gripper_open))));
    // A spec predicate has no vector to contradict.
    assert!(!contradicts(&d, &demos, &choice(None)));
}
