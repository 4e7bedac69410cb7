//! Running an oracle operator's sampler: the spec's `sample` block draws the controller's
//! parameters, retrying the whole block when a `require` fails.

use crate::eval::{Effects, Flow, Machine, Rng, RuntimeError, Target};
use crate::ir::Operator;
use crate::state::State;
use crate::value::{ObjId, Value};

/// Why a sampler produced nothing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SampleError {
    /// Every try was rejected.
    #[error("the sampler of `{operator}` was rejected {tries} times")]
    Exhausted {
        /// The operator.
        operator: String,
        /// Tries made.
        tries: u64,
    },
    /// A parameter came out NaN or infinite.
    #[error("the sampler of `{operator}` gave `{param}` = {value}")]
    NotFinite {
        /// The operator.
        operator: String,
        /// The parameter.
        param: String,
        /// Its value.
        value: f64,
    },
    /// The spec's expressions failed.
    #[error("{0}")]
    Runtime(#[from] RuntimeError),
}

/// Draws parameters for `op` grounded with `vars` (the operator's variables, in order).
/// Parameterless controllers give an empty vector. The result is the sampler's proposal; the
/// planner projects it onto the controller's box and constraints.
pub fn sample(
    machine: &mut Machine<'_>,
    op: &Operator,
    vars: &[ObjId],
    state: &State,
    rng: &mut Rng,
) -> Result<Vec<f64>, SampleError> {
    let domain = machine.domain;
    let ctrl = &domain.controllers[op.controller];
    let Some(s) = &op.sampler else {
        return Ok(Vec::new());
    };
    machine.refuel();
    let nparams = ctrl.params.len();
    let frame = vars.iter().map(|&o| Value::Obj(o));
    let base = machine.push_frame(frame, s.slots);
    let first = vars.len();
    let mut goal = Vec::new();
    let result = (|| {
        for _ in 0..s.tries {
            let mut fx = Effects {
                target: Target::Read(state),
                goal: &mut goal,
            };
            if machine.exec(&s.body, base, &mut fx, rng)? == Flow::Done {
                let params: Vec<f64> = (0..nparams)
                    .map(|i| machine.local(base, (first + i) as u32).num())
                    .collect();
                if let Some((i, v)) = params.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                    return Err(SampleError::NotFinite {
                        operator: op.name.clone(),
                        param: ctrl.params[i].name.clone(),
                        value: *v,
                    });
                }
                return Ok(params);
            }
        }
        Err(SampleError::Exhausted {
            operator: op.name.clone(),
            tries: s.tries,
        })
    })();
    machine.pop_frame(base);
    result
}
