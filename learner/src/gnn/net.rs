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

use super::graph::Graph;
use crate::classifier::Error;
use crate::tensors::{Loaded, Named, WeightsError};
use crate::training::xavier;
use candle_core::{DType, Device, Tensor, Var};
use ivntr_compiler::eval::Rng;

/// A linear layer's weight (`[in, out]`) and bias (`[out]`).
#[derive(Clone)]
struct Linear {
    w: Var,
    b: Var,
}

impl Linear {
    fn new(rng: &mut Rng, fi: usize, fo: usize) -> Result<Self, Error> {
        let dev = Device::Cpu;
        Ok(Linear {
            w: Var::from_tensor(&Tensor::from_vec(xavier(rng, fi, fo), (fi, fo), &dev)?)?,
            b: Var::from_tensor(&Tensor::zeros(fo, DType::F32, &dev)?)?,
        })
    }
    fn forward(&self, x: &Tensor) -> Result<Tensor, Error> {
        x.matmul(self.w.as_tensor())?
            .broadcast_add(self.b.as_tensor())
    }
}

/// `Linear → ReLU → Linear → LayerNorm`.
#[derive(Clone)]
struct Mlp {
    l1: Linear,
    l2: Linear,
    gain: Var,
    shift: Var,
}

impl Mlp {
    fn new(rng: &mut Rng, fi: usize, l: usize) -> Result<Self, Error> {
        let dev = Device::Cpu;
        Ok(Mlp {
            l1: Linear::new(rng, fi, l)?,
            l2: Linear::new(rng, l, l)?,
            gain: Var::from_tensor(&Tensor::ones(l, DType::F32, &dev)?)?,
            shift: Var::from_tensor(&Tensor::zeros(l, DType::F32, &dev)?)?,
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
        let h = self.l2.forward(&z.relu()?)?;
        // Layer normalisation over the features, written out so that candle differentiates it.
        let mean = h.mean_keepdim(1)?;
        let c = h.broadcast_sub(&mean)?;
        let var = c.sqr()?.mean_keepdim(1)?;
        c.broadcast_div(&(var + 1e-5)?.sqrt()?)?
            .broadcast_mul(self.gain.as_tensor())?
            .broadcast_add(self.shift.as_tensor())
    }
    fn vars(&self) -> [&Var; 6] {
        [
            &self.l1.w,
            &self.l1.b,
            &self.l2.w,
            &self.l2.b,
            &self.gain,
            &self.shift,
        ]
    }
}

/// The sizes a network is built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct NetSizes {
    /// Node row width.
    pub node_dim: usize,
    /// Edge row width.
    pub edge_dim: usize,
    /// Global row width.
    pub global_dim: usize,
    /// Argument slots (node outputs).
    pub slots: usize,
    /// Controllers (global outputs).
    pub controllers: usize,
    /// Latent width L.
    pub hidden: usize,
    /// Message passes.
    pub passes: usize,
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

/// Graphs stacked into one disjoint graph, as tensors.
pub struct Batch {
    /// Graphs.
    pub graphs: usize,
    nodes: Tensor,
    edges: Option<EdgeIndex>,
    globals: Tensor,
    node_graph: Tensor,
    /// Nodes in all.
    pub node_count: usize,
}

struct EdgeIndex {
    rows: Tensor,
    senders: Tensor,
    receivers: Tensor,
    graph: Tensor,
}

impl Batch {
    /// Stacks `graphs` (rows of the widths in `sizes`; node rows already normalised).
    pub fn new(graphs: &[&Graph], sizes: &NetSizes) -> Result<Self, Error> {
        let dev = Device::Cpu;
        let (mut nodes, mut edges, mut globals) = (Vec::new(), Vec::new(), Vec::new());
        let (mut senders, mut receivers, mut edge_graph, mut node_graph) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut base = 0u32;
        for (g, graph) in graphs.iter().enumerate() {
            nodes.extend_from_slice(&graph.node_rows);
            edges.extend_from_slice(&graph.edge_rows);
            globals.extend_from_slice(&graph.global_row);
            for &(s, r) in &graph.edges {
                senders.push(base + s);
                receivers.push(base + r);
                edge_graph.push(g as u32);
            }
            node_graph.extend(std::iter::repeat_n(g as u32, graph.nodes));
            base += graph.nodes as u32;
        }
        let n = base as usize;
        let e = senders.len();
        let edges = if e == 0 {
            None
        } else {
            Some(EdgeIndex {
                rows: Tensor::from_vec(edges, (e, sizes.edge_dim), &dev)?,
                senders: Tensor::from_vec(senders, e, &dev)?,
                receivers: Tensor::from_vec(receivers, e, &dev)?,
                graph: Tensor::from_vec(edge_graph, e, &dev)?,
            })
        };
        Ok(Batch {
            graphs: graphs.len(),
            nodes: Tensor::from_vec(nodes, (n, sizes.node_dim), &dev)?,
            edges,
            globals: Tensor::from_vec(globals, (graphs.len(), sizes.global_dim), &dev)?,
            node_graph: Tensor::from_vec(node_graph, n, &dev)?,
            node_count: n,
        })
    }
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
        for _ in 0..self.sizes.passes {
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
            .flat_map(|(_, m)| m.vars().map(Var::clone))
            .collect();
        for d in [&self.node_dec, &self.global_dec] {
            out.push(d.w.clone());
            out.push(d.b.clone());
        }
        out
    }

    /// A deep copy (the kept best weights of a training run).
    pub fn snapshot(&self) -> Result<Self, Error> {
        let copy = |v: &Var| Var::from_tensor(&v.as_tensor().copy()?);
        let lin = |d: &Linear| -> Result<Linear, Error> {
            Ok(Linear {
                w: copy(&d.w)?,
                b: copy(&d.b)?,
            })
        };
        let mlp = |m: &Mlp| -> Result<Mlp, Error> {
            Ok(Mlp {
                l1: lin(&m.l1)?,
                l2: lin(&m.l2)?,
                gain: copy(&m.gain)?,
                shift: copy(&m.shift)?,
            })
        };
        Ok(Net {
            sizes: self.sizes,
            node_enc: mlp(&self.node_enc)?,
            edge_enc: mlp(&self.edge_enc)?,
            global_enc: mlp(&self.global_enc)?,
            edge_core: mlp(&self.edge_core)?,
            node_core: mlp(&self.node_core)?,
            global_core: mlp(&self.global_core)?,
            node_dec: lin(&self.node_dec)?,
            global_dec: lin(&self.global_dec)?,
        })
    }

    /// Its weights under `gnn.*` names.
    pub fn push(&self, out: &mut Named) -> Result<(), Error> {
        for (name, m) in self.mlps() {
            for (part, v) in [
                "l0.weight",
                "l0.bias",
                "l1.weight",
                "l1.bias",
                "gain",
                "shift",
            ]
            .iter()
            .zip(m.vars())
            {
                out.push_tensor(format!("gnn.{name}.{part}"), v.as_tensor())?;
            }
        }
        for (name, d) in [
            ("node_dec", &self.node_dec),
            ("global_dec", &self.global_dec),
        ] {
            out.push_tensor(format!("gnn.{name}.weight"), d.w.as_tensor())?;
            out.push_tensor(format!("gnn.{name}.bias"), d.b.as_tensor())?;
        }
        Ok(())
    }

    /// The network of `sizes` from a weights file written by [`Net::push`].
    pub fn load(file: &Loaded<'_>, sizes: NetSizes) -> Result<Self, WeightsError> {
        let l = sizes.hidden;
        let var = |name: String, shape: &[usize]| -> Result<Var, WeightsError> {
            let t = file.take(&name, shape)?;
            Var::from_tensor(&t).map_err(|e| WeightsError::Candle {
                file: file.file().to_string(),
                name,
                source: Box::new(e),
            })
        };
        let lin = |name: &str, fi: usize, fo: usize| -> Result<Linear, WeightsError> {
            Ok(Linear {
                w: var(format!("gnn.{name}.weight"), &[fi, fo])?,
                b: var(format!("gnn.{name}.bias"), &[fo])?,
            })
        };
        let mlp = |name: &str, fi: usize| -> Result<Mlp, WeightsError> {
            Ok(Mlp {
                l1: Linear {
                    w: var(format!("gnn.{name}.l0.weight"), &[fi, l])?,
                    b: var(format!("gnn.{name}.l0.bias"), &[l])?,
                },
                l2: Linear {
                    w: var(format!("gnn.{name}.l1.weight"), &[l, l])?,
                    b: var(format!("gnn.{name}.l1.bias"), &[l])?,
                },
                gain: var(format!("gnn.{name}.gain"), &[l])?,
                shift: var(format!("gnn.{name}.shift"), &[l])?,
            })
        };
        Ok(Net {
            sizes,
            node_enc: mlp("node_enc", sizes.node_dim)?,
            edge_enc: mlp("edge_enc", sizes.edge_dim)?,
            global_enc: mlp("global_enc", sizes.global_dim)?,
            edge_core: mlp("edge_core", 8 * l)?,
            node_core: mlp("node_core", 5 * l)?,
            global_core: mlp("global_core", 4 * l)?,
            node_dec: lin("node_dec", l, sizes.slots.max(1))?,
            global_dec: lin("global_dec", l, sizes.controllers.max(1))?,
        })
    }
}
