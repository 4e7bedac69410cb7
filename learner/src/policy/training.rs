//! Behaviour cloning of the GNN and Transformer baselines from demonstrations (reference:
//! predicators' `gnn_utils.train_model` as the IVNTR fork configures it, §4.2 of
//! `ivntr-reference.md`).
//!
//! Every demonstrated step is one example: the graph of the state before it with the task's
//! goal, the controller taken (cross-entropy on the global logits) and the object in each
//! argument slot (binary cross-entropy on the node logits, over every node and slot). Adam
//! (AdamW with no weight decay) at 10⁻³; the first tenth of the examples is held out and the
//! weights of the lowest held-out loss are kept, as the reference does.
//!
//! Deviations, both about budget: the reference trains 800 epochs (full passes over the data)
//! on a GPU; here training runs a fixed number of gradient steps on seeded random mini-batches
//! ([`CloneConfig::steps`]), since 800 epochs of 4 700 Satellites examples is about 7 400 steps
//! of 512 graphs and took longer than a whole IVNTR run on two cores. The latent width L is
//! read off the data rather than named per domain ([`hidden_for`]).

use super::batch::{Batch, NetSizes, next_batch};
use super::fosae::{Sae, SaeConfig, SaeReport};
use super::graph::{Graph, GraphLayout};
use super::{Architecture, Network};
use crate::classifier::Error;
use crate::pairs::Normaliser;
use candle_core::{Device, Tensor};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::value::ObjId;
use ivntr_planner::demos::Demo;
use rand::SeedableRng;

/// How the GNN is trained.
#[derive(Clone, Debug, PartialEq)]
pub struct CloneConfig {
    /// The network.
    pub architecture: Architecture,
    /// Latent width L; `None` reads it off the data ([`hidden_for`]).
    pub hidden: Option<usize>,
    /// Message passes (GNN; reference 3) or encoder layers (Transformer; reference 2).
    pub depth: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Graphs per mini-batch (reference: 512; 128 here, for the step budget below).
    pub batch: usize,
    /// Learning rate (reference: 10⁻³).
    pub lr: f64,
    /// Steps between held-out evaluations (reference: every 100 epochs).
    pub val_every: usize,
    /// Seed of the initial weights and the mini-batches.
    pub seed: u64,
    /// The state autoencoder, trained first (FOSAE only).
    pub sae: SaeConfig,
}

impl CloneConfig {
    /// The defaults of `architecture`, with `seed`.
    pub fn new(architecture: Architecture, seed: u64) -> Self {
        CloneConfig {
            architecture,
            hidden: None,
            depth: architecture.default_depth(),
            steps: 2000,
            batch: 128,
            lr: 1e-3,
            val_every: 50,
            seed,
            sae: SaeConfig::default(),
        }
    }
}

/// The latent width for graphs of `layout`: the reference's sizes (128 for Satellites and
/// Blocks, 256 for Measure-Mul, 512 for the Climb domains) track how wide a node's row is,
/// so L is 4 × the node row's width rounded up to a power of two, within [128, 512].
pub fn hidden_for(layout: &GraphLayout) -> usize {
    (4 * layout.node_dim).next_power_of_two().clamp(128, 512)
}

/// A demonstrated step as a training example.
#[derive(Clone, Debug)]
pub struct Example {
    /// The state before the step, with the goal.
    pub graph: Graph,
    /// The controller taken.
    pub controller: u32,
    /// Its objects, one per argument slot.
    pub objects: Vec<ObjId>,
}

/// Every step of `demos` as an example.
pub fn examples(
    domain: &Domain,
    layout: &GraphLayout,
    demos: &[Demo],
) -> Result<Vec<Example>, Error> {
    let mut machine = Machine::new(domain);
    let mut out = Vec::new();
    for d in demos {
        for (s, a) in d.states.iter().zip(&d.actions) {
            let graph = layout
                .encode(&mut machine, s, &d.task.goal)
                .map_err(|e| Error::Msg(format!("cannot read a demonstration state: {e}")))?;
            machine.refuel();
            out.push(Example {
                graph,
                controller: a.controller as u32,
                objects: a.objects.clone(),
            });
        }
    }
    Ok(out)
}

/// A trained policy network with what it needs to read new states.
#[derive(Clone)]
pub struct Cloned {
    /// The graphs' layout.
    pub layout: GraphLayout,
    /// Min-max statistics of node rows (over the training examples).
    pub normaliser: Normaliser,
    /// The network.
    pub net: Network,
    /// FOSAE's state autoencoder, whose latent bits extend each graph's global row.
    pub sae: Option<Sae>,
    /// How training went.
    pub report: CloneReport,
}

/// How a training run went (deterministic; wall time is reported by the caller).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CloneReport {
    /// Examples trained on.
    pub examples: usize,
    /// Examples held out.
    pub validation: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Graphs per mini-batch.
    pub batch: usize,
    /// The step whose weights were kept.
    pub best_step: usize,
    /// Their held-out loss (the last training loss when nothing was held out).
    pub loss: f64,
    /// Held-out accuracy of the controller (argmax of the global logits), in [0, 1].
    pub controller_accuracy: f64,
    /// How the state autoencoder's training went (FOSAE only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sae: Option<SaeReport>,
}

impl Cloned {
    /// Which baseline it is.
    pub fn architecture(&self) -> Architecture {
        match self.sae {
            Some(_) => Architecture::Fosae,
            None => self.net.architecture(),
        }
    }

    /// `graph` as the network reads it: node rows normalised, and with an autoencoder, its
    /// latent bits appended to the global row.
    pub fn input(&self, graph: &Graph) -> Result<Graph, Error> {
        let mut g = Graph {
            node_rows: self.normaliser.apply(&graph.node_rows),
            ..graph.clone()
        };
        if let Some(sae) = &self.sae {
            g.global_row.extend(sae.latents(&g.node_rows, g.nodes)?);
        }
        Ok(g)
    }
}

/// Targets of a batch: controller per graph, slot mask per node.
fn targets(examples: &[&Example], sizes: &NetSizes) -> Result<(Tensor, Tensor), Error> {
    let dev = Device::Cpu;
    let slots = sizes.slots.max(1);
    let ctrl: Vec<u32> = examples.iter().map(|e| e.controller).collect();
    let mut mask = Vec::new();
    for e in examples {
        let start = mask.len();
        mask.resize(start + e.graph.nodes * slots, 0.0f32);
        for (slot, &o) in e.objects.iter().enumerate() {
            mask[start + o as usize * slots + slot] = 1.0;
        }
    }
    let nodes = mask.len() / slots;
    Ok((
        Tensor::from_vec(ctrl, examples.len(), &dev)?,
        Tensor::from_vec(mask, (nodes, slots), &dev)?,
    ))
}

/// The loss of the network on `examples` (already normalised), and how many controllers it
/// gets right.
fn loss(net: &Network, examples: &[&Example]) -> Result<(Tensor, usize), Error> {
    let sizes = *net.sizes();
    let graphs: Vec<&Graph> = examples.iter().map(|e| &e.graph).collect();
    let batch = Batch::new(&graphs, &sizes)?;
    let (nodes, global) = net.forward(&batch)?;
    let (ctrl, mask) = targets(examples, &sizes)?;
    let right = global
        .argmax(1)?
        .eq(&ctrl)?
        .to_dtype(candle_core::DType::F32)?
        .sum_all()?
        .to_scalar::<f32>()? as usize;
    let l = (candle_nn::loss::cross_entropy(&global, &ctrl)?
        + candle_nn::loss::binary_cross_entropy_with_logit(&nodes, &mask)?)?;
    Ok((l, right))
}

/// Adam at `lr` with no weight decay (AdamW with it switched off), as the reference trains its
/// policies and FOSAE's autoencoder.
pub(super) fn adam(vars: Vec<candle_core::Var>, lr: f64) -> Result<AdamW, Error> {
    AdamW::new(
        vars,
        ParamsAdamW {
            lr,
            weight_decay: 0.0,
            ..ParamsAdamW::default()
        },
    )
}

/// Trains the policy (for FOSAE, the autoencoder first) on the steps of `demos`.
pub fn clone_behaviour(
    domain: &Domain,
    demos: &[Demo],
    cfg: &CloneConfig,
) -> Result<Cloned, Error> {
    let layout = GraphLayout::new(domain);
    let mut all = examples(domain, &layout, demos)?;
    if all.is_empty() {
        return Err(Error::Msg(
            "the demonstrations have no steps to learn a policy from".into(),
        ));
    }
    let held = if all.len() >= 2 {
        (all.len() / 10).max(1)
    } else {
        0
    };
    let normaliser = Normaliser::of_rows(
        layout.node_dim,
        all[held..].iter().map(|e| e.graph.node_rows.as_slice()),
    );
    for e in &mut all {
        e.graph.node_rows = normaliser.apply(&e.graph.node_rows);
    }
    // FOSAE: the autoencoder learns from the training states, then every graph carries its
    // latent bits in the global row.
    let sae = match cfg.architecture {
        Architecture::Fosae => {
            let states: Vec<(&[f32], usize)> = all[held..]
                .iter()
                .map(|e| (e.graph.node_rows.as_slice(), e.graph.nodes))
                .collect();
            let (sae, report) = super::fosae::train(
                &states,
                layout.node_dim,
                layout.state_width(),
                layout.slots,
                &cfg.sae,
                cfg.seed,
            )?;
            for e in &mut all {
                let z = sae.latents(&e.graph.node_rows, e.graph.nodes)?;
                e.graph.global_row.extend(z);
            }
            Some((sae, report))
        }
        _ => None,
    };
    let latent = sae.as_ref().map_or(0, |(s, _)| s.sizes().latent());
    let (val, train) = all.split_at(held);
    let sizes = NetSizes {
        node_dim: layout.node_dim,
        edge_dim: layout.edge_dim,
        global_dim: layout.global_dim + latent,
        slots: layout.slots,
        controllers: layout.controllers,
        hidden: cfg.hidden.unwrap_or_else(|| hidden_for(&layout)).max(1),
        depth: cfg.depth,
    };
    let mut rng = Rng::seed_from_u64(cfg.seed);
    let net = Network::new(cfg.architecture, &mut rng, sizes)?;
    let mut opt = adam(net.vars(), cfg.lr)?;
    let batch = cfg.batch.max(1).min(train.len());
    let val_refs: Vec<&Example> = val.iter().collect();
    let mut best: Option<(f64, usize, usize, Network)> = None;
    let mut last = f64::INFINITY;
    let mut order: Vec<usize> = Vec::new();
    for step in 0..=cfg.steps {
        if !val_refs.is_empty() && (step % cfg.val_every.max(1) == 0 || step == cfg.steps) {
            let (l, right) = loss(&net, &val_refs)?;
            let l = l.to_scalar::<f32>()? as f64;
            if l.is_finite() && best.as_ref().is_none_or(|b| l < b.0) {
                best = Some((l, step, right, net.snapshot()?));
            }
        }
        if step == cfg.steps {
            break;
        }
        let picked: Vec<&Example> = next_batch(&mut order, train.len(), batch, &mut rng)
            .into_iter()
            .map(|i| &train[i])
            .collect();
        let (l, _) = loss(&net, &picked)?;
        last = l.to_scalar::<f32>()? as f64;
        opt.backward_step(&l)?;
    }
    let (loss, best_step, right, net) = match best {
        Some(b) => b,
        None => (last, cfg.steps, 0, net.snapshot()?),
    };
    let (sae, sae_report) = sae.unzip();
    Ok(Cloned {
        layout,
        normaliser,
        net,
        sae,
        report: CloneReport {
            examples: train.len(),
            validation: val.len(),
            steps: cfg.steps,
            batch,
            best_step,
            loss,
            controller_accuracy: if val.is_empty() {
                0.0
            } else {
                right as f64 / val.len() as f64
            },
            sae: sae_report,
        },
    })
}
