//! The GNN baseline of Table I (reference `gnn_nsrt_policy`, §4.2 of `ivntr-reference.md`): a
//! graph network trained by behaviour cloning to pick the next controller and its objects,
//! evaluated by shooting over a model's dummy operators with that model's samplers.
//!
//! The pieces: a state and goal as a graph ([`graph`]), the encode–process–decode network
//! ([`net`]), training from demonstrations ([`cloning`]), its directory on disk
//! ([`policy_file`]); here, the network as a shooting [`Policy`] and the [`Gnn`] approach.
//!
//! Ranking follows the reference: a grounding scores σ(its controller's global logit) plus, per
//! argument, σ(the node logit of its object for that slot), and the highest-scoring candidate
//! is tried first. The ranking is deterministic, so shots differ only in the samplers' draws.

pub mod cloning;
pub mod graph;
pub mod net;
pub mod policy_file;

use crate::approach::Approach;
use crate::model::{LearnedAbstraction, LearnedSampler, Model};
use crate::random::dummy_operators;
use cloning::Cloned;
use ivntr_compiler::eval::{Machine, Rng, RuntimeError};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::{GroundAtom, State, Task};
use ivntr_planner::LiftedOperator;
use ivntr_planner::execute::execute_found;
use ivntr_planner::sesame::PlanError;
use ivntr_planner::shooting::{Candidate, Policy, shoot};
use ivntr_planner::{PlanResult, Settings};
use net::Batch;

/// A trained GNN as a shooting policy for one task (its goal).
pub struct GnnPolicy<'a> {
    cloned: &'a Cloned,
    machine: Machine<'a>,
    goal: &'a [GroundAtom],
    /// Per operator: its controller and how many of its variables are the controller's
    /// arguments (the ones the network scores).
    operators: Vec<(usize, usize)>,
}

impl<'a> GnnPolicy<'a> {
    /// The policy of `cloned` over `operators`, towards `goal` (in the spec's predicate ids).
    pub fn new(
        domain: &'a Domain,
        cloned: &'a Cloned,
        operators: &[LiftedOperator],
        goal: &'a [GroundAtom],
    ) -> Self {
        GnnPolicy {
            cloned,
            machine: Machine::new(domain),
            goal,
            operators: operators
                .iter()
                .map(|op| (op.controller, domain.controllers[op.controller].args.len()))
                .collect(),
        }
    }

    /// Each candidate's score in `state` (see the module docs).
    pub fn scores(
        &mut self,
        state: &State,
        candidates: &[Candidate],
    ) -> Result<Vec<f32>, PlanError> {
        let net_err = |e: candle_core::Error| {
            PlanError::Runtime(RuntimeError {
                message: format!("the GNN policy: {e}"),
                span: Default::default(),
            })
        };
        let graph = self
            .cloned
            .layout
            .encode(&mut self.machine, state, self.goal)?;
        self.machine.refuel();
        let graph = self.cloned.normalised(&graph);
        let batch = Batch::new(&[&graph], self.cloned.net.sizes()).map_err(net_err)?;
        let (nodes, global) = self.cloned.net.forward(&batch).map_err(net_err)?;
        let nodes = candle_nn::ops::sigmoid(&nodes)
            .and_then(|t| t.to_vec2::<f32>())
            .map_err(net_err)?;
        let global = candle_nn::ops::sigmoid(&global)
            .and_then(|t| t.to_vec2::<f32>())
            .map_err(net_err)?;
        Ok(candidates
            .iter()
            .map(|c| {
                let (ctrl, arity) = self.operators[c.op];
                let objects = c.objects.iter().take(arity).enumerate();
                global[0][ctrl]
                    + objects
                        .map(|(slot, &o)| nodes[o as usize][slot])
                        .sum::<f32>()
            })
            .collect())
    }
}

impl Policy for GnnPolicy<'_> {
    fn rank(
        &mut self,
        state: &State,
        candidates: &[Candidate],
        max: usize,
        _: &mut Rng,
    ) -> Result<Vec<usize>, PlanError> {
        let scores = self.scores(state, candidates)?;
        let mut order: Vec<usize> = (0..candidates.len()).collect();
        // Best first; equal scores keep the candidates' order, so ranking is deterministic.
        order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
        order.truncate(max);
        Ok(order)
    }
}

/// The GNN baseline: a trained policy, and a model whose dummy operators and samplers it
/// shoots with.
pub struct Gnn<'d> {
    domain: &'d Domain,
    model: Model,
    dummies: Vec<LiftedOperator>,
    cloned: Cloned,
}

impl<'d> Gnn<'d> {
    /// The policy `cloned` with the dummy operators and samplers of `model` (both of `domain`).
    pub fn new(domain: &'d Domain, model: Model, cloned: Cloned) -> Self {
        let dummies = dummy_operators(domain, &model);
        Gnn {
            domain,
            model,
            dummies,
            cloned,
        }
    }
}

impl Approach for Gnn<'_> {
    fn name(&self) -> &'static str {
        "gnn"
    }

    fn solve(
        &mut self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError> {
        let m = &self.model;
        let mut policy = GnnPolicy::new(self.domain, &self.cloned, &self.dummies, &task.goal);
        let result = shoot(
            self.domain,
            &mut LearnedAbstraction::new(self.domain, m),
            &self.dummies,
            &mut LearnedSampler::new(m),
            &mut policy,
            // As the reference: the best-ranked candidate, and a new shot when it makes no
            // progress.
            1,
            task,
            settings,
        )?;
        let reached = execute_found(self.domain, task, &result, settings, index)?;
        Ok((result, reached))
    }
}
