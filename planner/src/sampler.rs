//! Samplers: proposals for a ground operator's continuous parameters. The oracle's come from
//! the spec's `sample` blocks; learned samplers (a later layer) implement the same trait.

use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::sampler::sample;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;

/// Proposes parameters for ground operators. Proposals need not be feasible: refinement
/// projects them onto the controller's box and linear constraints.
pub trait Sampler {
    /// A proposal for lifted operator `op` bound to `objects` (its variables, in order) in
    /// `state`. An `Err` counts as one failed try.
    fn propose(
        &mut self,
        op: usize,
        objects: &[ObjId],
        state: &State,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, String>;
}

/// The spec's oracle samplers, indexed like `domain.operators`.
pub struct OracleSampler<'d> {
    machine: Machine<'d>,
}

impl<'d> OracleSampler<'d> {
    /// Samplers of every oracle operator of the domain.
    pub fn new(domain: &'d Domain) -> Self {
        OracleSampler {
            machine: Machine::new(domain),
        }
    }
}

impl Sampler for OracleSampler<'_> {
    fn propose(
        &mut self,
        op: usize,
        objects: &[ObjId],
        state: &State,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, String> {
        let domain = self.machine.domain;
        sample(
            &mut self.machine,
            &domain.operators[op],
            objects,
            state,
            rng,
        )
        .map_err(|e| e.to_string())
    }
}
