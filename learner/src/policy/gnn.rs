//! The GNN baseline's network: predicators' encode–process–decode graph network
//! (`setup_graph_net`, §5.1 of `predicators-reference.md`), in candle.
//!
//! Every MLP is `Linear → ReLU → Linear → LayerNorm` with hidden and output width L. Encoders
//! map node, edge and global rows to L. Each of the `passes` core steps reads the step-0
//! latents beside the current ones (width 2L): the edge model sees its receiver, its sender,
//! itself and its graph's global (8L); the node model itself, the sum of its incoming edges'
//! new latents and its graph's global (5L); the global model itself and the sums of its graph's
//! new node and edge latents (4L). The decoders are single linear layers: per node one logit
//! per argument slot ("this object fills argument i"), per graph one logit per controller.
//! Only the last step is decoded (the reference decodes every step and reads the last).
//! Weights on disk: `gnn.{mlp}.l0|l1.weight|bias`, `gnn.{mlp}.gain|shift`,
//! `gnn.node_dec|global_dec.weight|bias`.

use super::batch::{Batch, NetSizes};
use super::layers::{LayerNorm, Linear};
use crate::classifier::Error;
use crate::tensors::{Loaded, Named, WeightsError};
use candle_core::{DType, Device, Tensor, Var};
use ivntr_compiler::eval::Rng;

/// `Linear → ReLU → Linear → LayerNorm`.
#[derive(Clone)]
struct Mlp {
    l1: Linear,
    l2: Linear,
    norm: LayerNorm,
}

impl Mlp {
    fn new(rng: &mut Rng, fi: usize, l: usize) -> Result<Self, Error> {
        Ok(Mlp {
            l1: Linear::new(rng, fi, l)?,
            l2: Linear::new(rng, l, l)?,
            norm: LayerNorm::new(l)?,
        })
    }
    fn forward(&self, x: &Tensor) -> Result<Tensor, Error> {
        self.finish(&self.l1.forward(x)?)
    }

    /// The MLP on the row-wise concatenation of `parts`, each a block of rows and, where its
    /// rows are per node or per graph rather than per output row, the index that gathers them.
    /// The first layer of a concatenation is the sum of each part times its slice of the
    /// weight, so a part is multiplied once per node (or graph) and then gathered, instead of
    /// once per edge: the same function, with the edge model's first layer about 2.5× cheaper
    /// on Satellites' graphs.
    fn forward_parts(&self, parts: &[(&Tensor, Option<&Tensor>)]) -> Result<Tensor, Error> {
        let w = self.l1.w.as_tensor();
        let mut at = 0;
        let mut sum: Option<Tensor> = None;
        for (rows, gather) in parts {
            let width = rows.dim(1)?;
            let mut p = rows.matmul(&w.narrow(0, at, width)?)?;
            at += width;
            if let Some(ix) = gather {
                p = p.index_select(ix, 0)?;
            }
            sum = Some(match sum {
                Some(s) => (s + p)?,
                None => p,
            });
        }
        let Some(sum) = sum else {
            return Err(Error::Msg("an MLP on no input".into()));
        };
        self.finish(&sum.broadcast_add(self.l1.b.as_tensor())?)
    }

    /// ReLU, the second layer and the layer norm, after the first layer's output `z`.
    fn finish(&self, z: &Tensor) -> Result<Tensor, Error> {
        self.norm.forward(&self.l2.forward(&z.relu()?)?)
    }
    fn vars(&self) -> Vec<&Var> {
        let mut v = self.l1.vars().to_vec();
        v.extend(self.l2.vars());
        v.extend(self.norm.vars());
        v
    }
    fn copy(&self) -> Result<Self, Error> {
        Ok(Mlp {
            l1: self.l1.copy()?,
            l2: self.l2.copy()?,
            norm: self.norm.copy()?,
        })
    }
    fn push(&self, name: &str, out: &mut Named) -> Result<(), Error> {
        self.l1.push(&format!("{name}.l0"), out)?;
        self.l2.push(&format!("{name}.l1"), out)?;
        self.norm.push(name, out)
    }
    fn load(file: &Loaded<'_>, name: &str, fi: usize, l: usize) -> Result<Self, WeightsError> {
        Ok(Mlp {
            l1: Linear::load(file, &format!("{name}.l0"), fi, l)?,
            l2: Linear::load(file, &format!("{name}.l1"), l, l)?,
            norm: LayerNorm::load(file, name, l)?,
        })
    }
}

/// The network's weights.
#[derive(Clone)]
pub struct Net {
    sizes: NetSizes,
    node_enc: Mlp,
    edge_enc: Mlp,
    global_enc: Mlp,
    edge_core: Mlp,
    node_core: Mlp,
    global_core: Mlp,
    node_dec: Linear,
    global_dec: Linear,
}

impl Net {
    /// Seeded Xavier weights for `sizes`.
    pub fn new(rng: &mut Rng, sizes: NetSizes) -> Result<Self, Error> {
        let l = sizes.hidden;
        Ok(Net {
            sizes,
            node_enc: Mlp::new(rng, sizes.node_dim, l)?,
            edge_enc: Mlp::new(rng, sizes.edge_dim, l)?,
            global_enc: Mlp::new(rng, sizes.global_dim, l)?,
            edge_core: Mlp::new(rng, 8 * l, l)?,
            node_core: Mlp::new(rng, 5 * l, l)?,
            global_core: Mlp::new(rng, 4 * l, l)?,
            node_dec: Linear::new(rng, l, sizes.slots.max(1))?,
            global_dec: Linear::new(rng, l, sizes.controllers.max(1))?,
        })
    }

    /// The sizes it was built with.
    pub fn sizes(&self) -> &NetSizes {
        &self.sizes
    }

    /// Per node its slot logits (`[nodes, slots]`), per graph its controller logits
    /// (`[graphs, controllers]`).
    pub fn forward(&self, b: &Batch) -> Result<(Tensor, Tensor), Error> {
        let l = self.sizes.hidden;
        let dev = Device::Cpu;
        let n0 = self.node_enc.forward(&b.nodes)?;
        let g0 = self.global_enc.forward(&b.globals)?;
        let e0 = match &b.edges {
            Some(e) => Some(self.edge_enc.forward(&e.rows)?),
            None => None,
        };
        let (mut n, mut e, mut g) = (n0.clone(), e0.clone(), g0.clone());
        for _ in 0..self.sizes.depth {
            let nc = Tensor::cat(&[&n0, &n], 1)?;
            let gc = Tensor::cat(&[&g0, &g], 1)?;
            let (into_nodes, per_graph) = match (&b.edges, &e0, &e) {
                (Some(ix), Some(e0), Some(e)) => {
                    let ec = Tensor::cat(&[e0, e], 1)?;
                    let new = self.edge_core.forward_parts(&[
                        (&nc, Some(&ix.receivers)),
                        (&nc, Some(&ix.senders)),
                        (&ec, None),
                        (&gc, Some(&ix.graph)),
                    ])?;
                    let into = Tensor::zeros((b.node_count, l), DType::F32, &dev)?.index_add(
                        &ix.receivers,
                        &new,
                        0,
                    )?;
                    let per = Tensor::zeros((b.graphs, l), DType::F32, &dev)?
                        .index_add(&ix.graph, &new, 0)?;
                    (into, Some((per, new)))
                }
                _ => (Tensor::zeros((b.node_count, l), DType::F32, &dev)?, None),
            };
            n = self.node_core.forward_parts(&[
                (&nc, None),
                (&into_nodes, None),
                (&gc, Some(&b.node_graph)),
            ])?;
            let node_sum =
                Tensor::zeros((b.graphs, l), DType::F32, &dev)?.index_add(&b.node_graph, &n, 0)?;
            let edge_sum = match per_graph {
                Some((per, new)) => {
                    e = Some(new);
                    per
                }
                None => Tensor::zeros((b.graphs, l), DType::F32, &dev)?,
            };
            g = self
                .global_core
                .forward(&Tensor::cat(&[&gc, &node_sum, &edge_sum], 1)?)?;
        }
        Ok((self.node_dec.forward(&n)?, self.global_dec.forward(&g)?))
    }

    fn mlps(&self) -> [(&'static str, &Mlp); 6] {
        [
            ("node_enc", &self.node_enc),
            ("edge_enc", &self.edge_enc),
            ("global_enc", &self.global_enc),
            ("edge_core", &self.edge_core),
            ("node_core", &self.node_core),
            ("global_core", &self.global_core),
        ]
    }

    /// Every trainable variable.
    pub fn vars(&self) -> Vec<Var> {
        let mut out: Vec<Var> = self
            .mlps()
            .iter()
            .flat_map(|(_, m)| m.vars().into_iter().cloned())
            .collect();
        for d in [&self.node_dec, &self.global_dec] {
            out.extend(d.vars().into_iter().cloned());
        }
        out
    }

    /// A deep copy (the kept best weights of a training run).
    pub fn snapshot(&self) -> Result<Self, Error> {
        Ok(Net {
            sizes: self.sizes,
            node_enc: self.node_enc.copy()?,
            edge_enc: self.edge_enc.copy()?,
            global_enc: self.global_enc.copy()?,
            edge_core: self.edge_core.copy()?,
            node_core: self.node_core.copy()?,
            global_core: self.global_core.copy()?,
            node_dec: self.node_dec.copy()?,
            global_dec: self.global_dec.copy()?,
        })
    }

    /// Its weights under `gnn.*` names.
    pub fn push(&self, out: &mut Named) -> Result<(), Error> {
        for (name, m) in self.mlps() {
            m.push(&format!("gnn.{name}"), out)?;
        }
        self.node_dec.push("gnn.node_dec", out)?;
        self.global_dec.push("gnn.global_dec", out)
    }

    /// The network of `sizes` from a weights file written by [`Net::push`].
    pub fn load(file: &Loaded<'_>, sizes: NetSizes) -> Result<Self, WeightsError> {
        let l = sizes.hidden;
        let mlp = |name: &str, fi: usize| Mlp::load(file, &format!("gnn.{name}"), fi, l);
        Ok(Net {
            sizes,
            node_enc: mlp("node_enc", sizes.node_dim)?,
            edge_enc: mlp("edge_enc", sizes.edge_dim)?,
            global_enc: mlp("global_enc", sizes.global_dim)?,
            edge_core: mlp("edge_core", 8 * l)?,
            node_core: mlp("node_core", 5 * l)?,
            global_core: mlp("global_core", 4 * l)?,
            node_dec: Linear::load(file, "gnn.node_dec", l, sizes.slots.max(1))?,
            global_dec: Linear::load(file, "gnn.global_dec", l, sizes.controllers.max(1))?,
        })
    }
}
