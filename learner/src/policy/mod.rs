//! The GNN and Transformer baselines of Table I (reference `gnn_nsrt_policy` and
//! `transformer_nsrt_policy`, §4.2 of `ivntr-reference.md`): a network trained by behaviour
//! cloning to pick the next controller and its objects, evaluated by shooting over a model's
//! dummy operators with that model's samplers.
//!
//! The pieces: a state and goal as a graph ([`graph`]) and graphs as a batch ([`batch`]), the
//! two networks ([`gnn`]: encode–process–decode; [`transformer`]), training from
//! demonstrations ([`training`]), the policy directory on disk ([`policy_file`]); here, the
//! architecture choice, the network as a shooting [`Policy`] and the [`ClonedPolicy`] approach.
//!
//! Ranking follows the reference: a grounding scores σ(its controller's global logit) plus, per
//! argument, σ(the node logit of its object for that slot), and the highest-scoring candidate
//! is tried first. The ranking is deterministic, so shots differ only in the samplers' draws.

pub mod batch;
pub mod fosae;
pub mod gnn;
pub mod graph;
mod layers;
pub mod policy_file;
pub mod training;
pub mod transformer;

use crate::approach::Approach;
use crate::classifier::Error;
use crate::model::Model;
use crate::random::{dummy_operators, shoot_and_execute};
use crate::tensors::{Loaded, Named, WeightsError};
use batch::{Batch, NetSizes};
use candle_core::{Tensor, Var};
use ivntr_compiler::eval::{Machine, Rng, RuntimeError};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::{GroundAtom, State, Task};
use ivntr_planner::LiftedOperator;
use ivntr_planner::sesame::PlanError;
use ivntr_planner::shooting::{Candidate, Policy};
use ivntr_planner::{PlanResult, Settings};
use training::Cloned;

/// Which network a cloned policy is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Architecture {
    /// predicators' encode–process–decode graph network.
    Gnn,
    /// A transformer encoder over node, edge and global tokens.
    Transformer,
    /// The GNN with a first-order state autoencoder's latent bits as its global feature
    /// ([`fosae`]).
    Fosae,
}

impl Architecture {
    /// As `--approach` spells it.
    pub fn name(self) -> &'static str {
        match self {
            Architecture::Gnn => "gnn",
            Architecture::Transformer => "transformer",
            Architecture::Fosae => "fosae",
        }
    }

    /// The architecture `--approach` calls `name`.
    pub fn from_name(name: &str) -> Option<Self> {
        [
            Architecture::Gnn,
            Architecture::Transformer,
            Architecture::Fosae,
        ]
        .into_iter()
        .find(|a| a.name() == name)
    }

    /// Its default depth: message passes (the reference's 3) or encoder layers (its 2).
    pub fn default_depth(self) -> usize {
        match self {
            Architecture::Gnn | Architecture::Fosae => 3,
            Architecture::Transformer => 2,
        }
    }
}

/// A policy network of either architecture.
#[derive(Clone)]
pub enum Network {
    /// [`gnn::Net`] (boxed: it is several times the size of the Transformer's handle).
    Gnn(Box<gnn::Net>),
    /// [`transformer::Net`].
    Transformer(transformer::Net),
}

impl Network {
    /// Seeded initial weights (FOSAE's policy is a GNN).
    pub fn new(arch: Architecture, rng: &mut Rng, sizes: NetSizes) -> Result<Self, Error> {
        Ok(match arch {
            Architecture::Gnn | Architecture::Fosae => {
                Network::Gnn(Box::new(gnn::Net::new(rng, sizes)?))
            }
            Architecture::Transformer => Network::Transformer(transformer::Net::new(rng, sizes)?),
        })
    }
    /// Its architecture (a FOSAE policy's network is a GNN: see [`Cloned::architecture`]).
    pub fn architecture(&self) -> Architecture {
        match self {
            Network::Gnn(_) => Architecture::Gnn,
            Network::Transformer(_) => Architecture::Transformer,
        }
    }
    /// The sizes it was built with.
    pub fn sizes(&self) -> &NetSizes {
        match self {
            Network::Gnn(n) => n.sizes(),
            Network::Transformer(n) => n.sizes(),
        }
    }
    /// Slot logits per node, controller logits per graph.
    pub fn forward(&self, b: &Batch) -> Result<(Tensor, Tensor), Error> {
        match self {
            Network::Gnn(n) => n.forward(b),
            Network::Transformer(n) => n.forward(b),
        }
    }
    /// Every trainable variable.
    pub fn vars(&self) -> Vec<Var> {
        match self {
            Network::Gnn(n) => n.vars(),
            Network::Transformer(n) => n.vars(),
        }
    }
    /// A deep copy.
    pub fn snapshot(&self) -> Result<Self, Error> {
        Ok(match self {
            Network::Gnn(n) => Network::Gnn(Box::new(n.snapshot()?)),
            Network::Transformer(n) => Network::Transformer(n.snapshot()?),
        })
    }
    /// Its weights, named.
    pub fn push(&self, out: &mut Named) -> Result<(), Error> {
        match self {
            Network::Gnn(n) => n.push(out),
            Network::Transformer(n) => n.push(out),
        }
    }
    /// A network of `arch` and `sizes` from a weights file.
    pub fn load(
        arch: Architecture,
        file: &Loaded<'_>,
        sizes: NetSizes,
    ) -> Result<Self, WeightsError> {
        Ok(match arch {
            Architecture::Gnn | Architecture::Fosae => {
                Network::Gnn(Box::new(gnn::Net::load(file, sizes)?))
            }
            Architecture::Transformer => Network::Transformer(transformer::Net::load(file, sizes)?),
        })
    }
}

/// A trained policy network as a shooting policy for one task (its goal).
pub struct NetworkPolicy<'a> {
    cloned: &'a Cloned,
    machine: Machine<'a>,
    goal: &'a [GroundAtom],
    /// Per operator: its controller and how many of its variables are the controller's
    /// arguments (the ones the network scores).
    operators: Vec<(usize, usize)>,
}

impl<'a> NetworkPolicy<'a> {
    /// The policy of `cloned` over `operators`, towards `goal` (in the spec's predicate ids).
    pub fn new(
        domain: &'a Domain,
        cloned: &'a Cloned,
        operators: &[LiftedOperator],
        goal: &'a [GroundAtom],
    ) -> Self {
        NetworkPolicy {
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
                message: format!("the policy network: {e}"),
                span: Default::default(),
            })
        };
        let graph = self
            .cloned
            .layout
            .encode(&mut self.machine, state, self.goal)?;
        self.machine.refuel();
        let graph = self.cloned.input(&graph).map_err(net_err)?;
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

impl Policy for NetworkPolicy<'_> {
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

/// The GNN or Transformer baseline: a trained policy, and a model whose dummy operators and
/// samplers it shoots with.
pub struct ClonedPolicy<'d> {
    domain: &'d Domain,
    model: Model,
    dummies: Vec<LiftedOperator>,
    cloned: Cloned,
}

impl<'d> ClonedPolicy<'d> {
    /// The policy `cloned` with the dummy operators and samplers of `model` (both of `domain`).
    pub fn new(domain: &'d Domain, model: Model, cloned: Cloned) -> Self {
        let dummies = dummy_operators(domain, &model);
        ClonedPolicy {
            domain,
            model,
            dummies,
            cloned,
        }
    }
}

impl Approach for ClonedPolicy<'_> {
    fn name(&self) -> &'static str {
        self.cloned.architecture().name()
    }

    fn solve(
        &self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError> {
        let mut policy = NetworkPolicy::new(self.domain, &self.cloned, &self.dummies, &task.goal);
        shoot_and_execute(
            self.domain,
            &self.model,
            &self.dummies,
            &mut policy,
            task,
            settings,
            index,
        )
    }
}
