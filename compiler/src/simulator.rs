//! The simulator: one controller step on a state.
//!
//! Semantics follow the reference: the guard is evaluated on the pre-state with the step's
//! objects and parameters; when it is false the step is a no-op (the state is unchanged and
//! [`Step::applied`] is false). Otherwise every effect is computed on the pre-state and then
//! all are written at once, so `a.x = b.x; b.x = a.x` swaps.

use crate::eval::{Machine, Rng, RuntimeError};
use crate::ir::{CtrlId, Domain};
use crate::state::State;
use crate::value::{ObjId, Value};

/// The result of a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The next state.
    pub state: State,
    /// Whether the guard held (false: a no-op).
    pub applied: bool,
}

/// Why a step could not be simulated at all (as opposed to a guard that failed).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// Wrong number of objects for the controller.
    #[error("`{controller}` takes {want} object(s), got {got}")]
    Arity {
        /// The controller.
        controller: String,
        /// Its arity.
        want: usize,
        /// Objects given.
        got: usize,
    },
    /// An object of the wrong type, or not in the task.
    #[error("argument {index} of `{controller}` must be a `{want}`")]
    ObjectType {
        /// The controller.
        controller: String,
        /// Which argument (0-based).
        index: usize,
        /// The required type.
        want: String,
    },
    /// Wrong number of parameters.
    #[error("`{controller}` takes {want} parameter(s), got {got}")]
    ParamCount {
        /// The controller.
        controller: String,
        /// Parameters declared.
        want: usize,
        /// Parameters given.
        got: usize,
    },
    /// A parameter outside its box (or not finite).
    #[error("parameter `{name}` of `{controller}` is {value}, outside [{lo}, {hi}]")]
    ParamOutOfBox {
        /// The controller.
        controller: String,
        /// The parameter.
        name: String,
        /// Its value.
        value: f64,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// The spec's expressions failed at runtime.
    #[error("{0}")]
    Runtime(#[from] RuntimeError),
}

/// Tolerance on parameter boxes: projections by an interior-point solver land a hair outside.
pub const BOX_TOLERANCE: f64 = 1e-9;

/// Checks a step's objects and parameters against the controller's signature.
pub fn check_step(
    domain: &Domain,
    ctrl: CtrlId,
    args: &[ObjId],
    params: &[f64],
    state: &State,
) -> Result<(), SimError> {
    let c = &domain.controllers[ctrl];
    if args.len() != c.args.len() {
        return Err(SimError::Arity {
            controller: c.name.clone(),
            want: c.args.len(),
            got: args.len(),
        });
    }
    for (i, (&o, (_, t))) in args.iter().zip(&c.args).enumerate() {
        if state.objects.types.get(o as usize) != Some(t) {
            return Err(SimError::ObjectType {
                controller: c.name.clone(),
                index: i,
                want: domain.types[*t].name.clone(),
            });
        }
    }
    if params.len() != c.params.len() {
        return Err(SimError::ParamCount {
            controller: c.name.clone(),
            want: c.params.len(),
            got: params.len(),
        });
    }
    for (&v, p) in params.iter().zip(&c.params) {
        if !(v >= p.lo - BOX_TOLERANCE && v <= p.hi + BOX_TOLERANCE) {
            return Err(SimError::ParamOutOfBox {
                controller: c.name.clone(),
                name: p.name.clone(),
                value: v,
                lo: p.lo,
                hi: p.hi,
            });
        }
    }
    Ok(())
}

/// Simulates one step. `rng` drives effect noise only; noiseless domains never touch it.
pub fn step(
    machine: &mut Machine<'_>,
    state: &State,
    ctrl: CtrlId,
    args: &[ObjId],
    params: &[f64],
    rng: &mut Rng,
) -> Result<Step, SimError> {
    let domain = machine.domain;
    check_step(domain, ctrl, args, params, state)?;
    machine.refuel();
    let c = &domain.controllers[ctrl];
    let frame = args
        .iter()
        .map(|&o| Value::Obj(o))
        .chain(params.iter().map(|&p| Value::Num(p)));
    let base = machine.push_frame(frame, c.slots);
    let result = (|| {
        if let Some(g) = &c.guard
            && !machine.expr(g, base, state, &mut None)?.bool()
        {
            return Ok(Step {
                state: state.clone(),
                applied: false,
            });
        }
        for (slot, v) in &c.lets {
            let v = machine.expr(v, base, state, &mut Some(&mut *rng))?;
            machine.set_local(base, *slot, v);
        }
        let mut values = Vec::with_capacity(c.effects.len());
        for e in &c.effects {
            values.push(machine.expr(&e.value, base, state, &mut Some(&mut *rng))?);
        }
        let mut next = state.clone();
        for (e, v) in c.effects.iter().zip(values) {
            let o = args[e.arg] as usize;
            let start = next.objects.offsets[o] + e.offset;
            let src = v.floats();
            let w = e.kind.width().min(src.len());
            next.data[start..start + w].copy_from_slice(&src[..w]);
        }
        Ok(Step {
            state: next,
            applied: true,
        })
    })();
    machine.pop_frame(base);
    result.map_err(SimError::Runtime)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Dist;
    use crate::natives::Natives;
    use rand::SeedableRng;

    const SPEC: &str = "domain d
type ball { x: real, y: real, z: real }
goal Far(b: ball) = b.x > 2
controller Kick(b: ball) {
  effect {
    let n = uniform(0, 1)
    b.x = b.x + n
    let m = n * 2
    b.y = b.y + n
    b.z = m
  }
}
tasks {
  train { ball: 1 }
  test { ball: 1 }
  init { for b: ball { b.x = 0; b.y = 0; b.z = 0 } }
  goal { for b: ball { achieve Far(b) } }
}";

    #[test]
    fn an_effect_let_is_one_draw_shared_by_its_assignments() {
        let domain = crate::compile(SPEC, &Natives::new())
            .domain
            .expect("compiles");
        let task = crate::taskgen::generate(&domain, Dist::Train, 1, 0)
            .unwrap()
            .remove(0);
        let mut m = Machine::new(&domain);
        let draw = |seed| {
            let r = step(
                &mut Machine::new(&domain),
                &task.init,
                0,
                &[0],
                &[],
                &mut Rng::seed_from_u64(seed),
            )
            .unwrap();
            r.state.data.clone()
        };
        let s = step(&mut m, &task.init, 0, &[0], &[], &mut Rng::seed_from_u64(1)).unwrap();
        let (x, y, z) = (s.state.data[0], s.state.data[1], s.state.data[2]);
        assert!(x > 0.0 && x < 1.0);
        assert_eq!(x, y, "both assignments read the same draw");
        assert_eq!(z, 2.0 * x, "a later let sees an earlier one");
        assert_eq!(draw(1), s.state.data);
        assert_ne!(draw(2), s.state.data);
    }
}
