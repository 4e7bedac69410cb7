//! Effect vectors and the supervision they imply for a predicate's classifier.
//!
//! For a transition of controller `a` and a candidate vector Δ, let δ = Δ[a] and `g` the
//! grounding the step operates on ([`Group::operated`]):
//! - δ = add: `g` is false before and true after (the L_one targets); every other grounding
//!   must keep its value (the L_zero pairs) — for unary groups only objects that are not the
//!   step's arguments, whose other arguments of the type stay unconstrained;
//! - δ = del: the mirror image;
//! - δ = none: every grounding keeps its value.

use crate::group::Group;
use crate::transitions::Transition;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;

/// One entry of an effect vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Effect {
    /// The controller leaves the predicate unchanged.
    None,
    /// It makes the operated grounding true.
    Add,
    /// It makes the operated grounding false.
    Del,
}

/// One [`Effect`] per controller, in the domain's controller order.
pub type EffectVector = Vec<Effect>;

/// Every grounding of a group's types in a state (binary: of distinct objects).
pub fn groundings(group: &Group, state: &State) -> Vec<Vec<ObjId>> {
    let objs = &state.objects;
    let of = |t: usize| objs.by_type.get(t).cloned().unwrap_or_default();
    match group.types.as_slice() {
        [t] => of(*t).into_iter().map(|o| vec![o]).collect(),
        [t1, t2] => {
            let (a, b) = (of(*t1), of(*t2));
            a.iter()
                .flat_map(|&x| b.iter().filter(move |&&y| y != x).map(move |&y| vec![x, y]))
                .collect()
        }
        _ => Vec::new(),
    }
}

/// The classifier's input for a grounding: the flat features of its objects, concatenated.
pub fn features(state: &State, grounding: &[ObjId], out: &mut Vec<f32>) {
    for &o in grounding {
        out.extend(state.object(o).iter().map(|&x| x as f32));
    }
}

/// Input width of a group's classifier.
pub fn width(domain: &Domain, group: &Group) -> usize {
    group.types.iter().map(|&t| domain.types[t].width).sum()
}

/// Supervision of one candidate: rows of `width` floats.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Supervision {
    /// Input width.
    pub width: usize,
    /// L_one inputs, row-major.
    pub one_x: Vec<f32>,
    /// L_one targets (0 or 1).
    pub one_y: Vec<f32>,
    /// L_zero inputs before the step, row-major.
    pub zero_before: Vec<f32>,
    /// L_zero inputs after the step, aligned with `zero_before`.
    pub zero_after: Vec<f32>,
}

impl Supervision {
    /// Rows of L_one.
    pub fn ones(&self) -> usize {
        self.one_y.len()
    }
    /// Pairs of L_zero.
    pub fn zeros(&self) -> usize {
        self.zero_before.len() / self.width.max(1)
    }

    /// The supervision of `vector` for `group` over the chosen transitions.
    pub fn build(
        domain: &Domain,
        group: &Group,
        vector: &EffectVector,
        transitions: &[Transition],
        chosen: &[usize],
    ) -> Self {
        let mut s = Supervision {
            width: width(domain, group),
            ..Default::default()
        };
        for &i in chosen {
            let t = &transitions[i];
            let delta = vector.get(t.controller).copied().unwrap_or(Effect::None);
            let operated = if delta == Effect::None {
                None
            } else {
                group.operated(domain, t.controller, &t.objects)
            };
            if let Some(g) = &operated {
                let (before, after) = if delta == Effect::Add {
                    (0.0, 1.0)
                } else {
                    (1.0, 0.0)
                };
                features(&t.before, g, &mut s.one_x);
                s.one_y.push(before);
                features(&t.after, g, &mut s.one_x);
                s.one_y.push(after);
            }
            for g in groundings(group, &t.before) {
                if operated.as_ref() == Some(&g) {
                    continue;
                }
                // A unary add/delete says nothing about the step's other arguments of the type.
                if operated.is_some() && group.types.len() == 1 && t.objects.contains(&g[0]) {
                    continue;
                }
                features(&t.before, &g, &mut s.zero_before);
                features(&t.after, &g, &mut s.zero_after);
            }
        }
        s
    }
}
