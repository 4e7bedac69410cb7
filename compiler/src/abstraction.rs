//! The abstraction of a state: which ground atoms hold.

use crate::eval::{Machine, RuntimeError};
use crate::ir::PredId;
use crate::state::{GroundAtom, State};
use crate::types::TypeId;
use crate::value::ObjId;

/// Every grounding of a predicate's typed arguments over the state's objects, in task order.
pub fn groundings(machine: &Machine<'_>, pred: PredId, state: &State) -> Vec<Vec<ObjId>> {
    let types: Vec<TypeId> = machine.domain.predicates[pred]
        .params
        .iter()
        .map(|(_, t)| *t)
        .collect();
    tuples(&types, state)
}

/// Every tuple of the state's objects of the given types (repeats allowed), in task order: the
/// groundings of any typed argument list.
pub fn tuples(types: &[TypeId], state: &State) -> Vec<Vec<ObjId>> {
    let mut out: Vec<Vec<ObjId>> = vec![Vec::new()];
    for t in types {
        let objs = state.objects.by_type.get(*t).cloned().unwrap_or_default();
        out = out
            .into_iter()
            .flat_map(|prefix| {
                objs.iter().map(move |&o| {
                    let mut v = prefix.clone();
                    v.push(o);
                    v
                })
            })
            .collect();
    }
    out
}

/// The ground atoms of the chosen predicates that hold in `state`, sorted.
pub fn atoms(
    machine: &mut Machine<'_>,
    state: &State,
    mut include: impl FnMut(PredId) -> bool,
) -> Result<Vec<GroundAtom>, RuntimeError> {
    let mut out = Vec::new();
    for pred in 0..machine.domain.predicates.len() {
        if !include(pred) {
            continue;
        }
        for args in groundings(machine, pred, state) {
            if machine.predicate(pred, &args, state)? {
                out.push(GroundAtom { pred, args });
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Whether every goal atom holds in `state` (within the machine's current step budget).
pub fn goal_holds(
    machine: &mut Machine<'_>,
    state: &State,
    goal: &[GroundAtom],
) -> Result<bool, RuntimeError> {
    for g in goal {
        if !machine.holds(g.pred, &g.args, state)? {
            return Ok(false);
        }
    }
    Ok(true)
}
