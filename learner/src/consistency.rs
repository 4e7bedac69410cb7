//! Whether an effect vector can describe one predicate along the demonstrations at all.
//!
//! A vector says, step by step, what a predicate's operated grounding (and its twin) becomes:
//! an add makes it true from false, a delete false from true, every other grounding and every
//! `none` step keeps its value ([`crate::labels`]). Followed along one demonstration, two
//! steps can contradict each other with nothing in between to change the grounding: a delete
//! of a grounding an earlier step of the same demonstration already deleted. No classifier can
//! then give each state the value the vector implies; what is trained is some other function
//! that meets the labels where the states differ, and its learned operators disagree with
//! their own atoms (Climb-Transport, development seed 0: a "reachable" candidate deleted by
//! climbing onto the stair and again by climbing down, at 93% agreement with the oracle's
//! `Reachable`, made the climb-down require what the climb deleted, so no plan could climb
//! down). Counting such demonstrations needs no training (ours; the reference has no such
//! check).

use crate::group::Group;
use crate::labels::{Effect, EffectVector};
use crate::selection::Choice;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::value::ObjId;
use ivntr_planner::demos::Demo;
use std::collections::HashMap;

/// Demonstrations, as a fraction of them, along which a candidate may contradict itself and
/// still be offered to selection: a few odd demonstrations (a step the simulator's noise made
/// a no-op) should not take a predicate out, while a vector that misdescribes a routine
/// contradicts itself in every demonstration of it (119 of 491 on Climb-Transport).
pub const CONTRADICTION_TOLERANCE: f64 = 0.01;

/// Whether an invented candidate contradicts itself in more than [`CONTRADICTION_TOLERANCE`]
/// of `demos` ([`conflicting_demos`]). Spec predicates and nullary candidates (every argument
/// quantified away: no step operates on a grounding of theirs) are never set aside.
pub fn contradicts(domain: &Domain, demos: &[Demo], choice: &Choice) -> bool {
    let Some((vector, binding)) = &choice.effects else {
        return false;
    };
    if choice.types.is_empty() || choice.types.len() != binding.len() {
        return false;
    }
    let group = Group {
        types: choice.types.clone(),
        binding: binding.clone(),
    };
    let steps = demos.iter().map(|d| {
        d.actions
            .iter()
            .map(|a| (a.controller, a.objects.as_slice()))
    });
    let n = conflicting_demos(domain, &group, vector, steps);
    n as f64 > CONTRADICTION_TOLERANCE * demos.len() as f64
}

/// The demonstrations (each a sequence of steps: controller and objects) along which
/// `vector` contradicts itself: some step adds a grounding that an earlier step of the same
/// demonstration left true, or deletes one it left false.
pub fn conflicting_demos<'a, D, S>(
    domain: &Domain,
    group: &Group,
    vector: &EffectVector,
    demos: D,
) -> usize
where
    D: IntoIterator<Item = S>,
    S: IntoIterator<Item = (usize, &'a [ObjId])>,
{
    let mut conflicting = 0;
    for steps in demos {
        let mut known: HashMap<Vec<ObjId>, bool> = HashMap::new();
        let mut conflict = false;
        for (controller, objects) in steps {
            let e = vector[controller];
            if e == Effect::None {
                continue;
            }
            let mut set = |g: Option<Vec<ObjId>>, part: Effect| {
                let Some(g) = g else { return };
                let to = match part {
                    Effect::Add => true,
                    Effect::Del => false,
                    _ => return,
                };
                // The value before the step must be the opposite of what it makes it.
                if known.insert(g, to) == Some(to) {
                    conflict = true;
                }
            };
            set(group.operated(domain, controller, objects), e.at_operated());
            set(group.twin(domain, controller, objects), e.at_twin());
        }
        conflicting += usize::from(conflict);
    }
    conflicting
}
