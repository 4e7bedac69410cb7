//! Graphs stacked into one disjoint graph as tensors, and the sizes a policy network is built
//! with: what both architectures read.

use super::graph::Graph;
use crate::classifier::Error;
use candle_core::{Device, Tensor};
use ivntr_compiler::eval::Rng;
use rand::RngExt;

/// Indices of the next mini-batch of `batch` (at most `n`) of `n` examples: mini-batches walk
/// seeded permutations of the examples, a new one appended whenever fewer than `batch` are left
/// (`order` carries them between steps).
pub(crate) fn next_batch(
    order: &mut Vec<usize>,
    n: usize,
    batch: usize,
    rng: &mut Rng,
) -> Vec<usize> {
    if order.len() < batch {
        let mut p: Vec<usize> = (0..n).collect();
        for i in (1..p.len()).rev() {
            p.swap(i, rng.random_range(0..=i));
        }
        order.extend(p);
    }
    order.drain(..batch).collect()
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
    /// Message passes (GNN) or encoder layers (Transformer).
    pub depth: usize,
}

/// Edges of a batch: rows, endpoints (batch node indices) and graph.
pub(crate) struct EdgeIndex {
    pub(crate) rows: Tensor,
    pub(crate) senders: Tensor,
    pub(crate) receivers: Tensor,
    pub(crate) graph: Tensor,
}

/// Graphs stacked into one disjoint graph, as tensors.
pub struct Batch {
    /// Graphs.
    pub graphs: usize,
    pub(crate) nodes: Tensor,
    pub(crate) edges: Option<EdgeIndex>,
    pub(crate) globals: Tensor,
    pub(crate) node_graph: Tensor,
    /// Nodes in all.
    pub node_count: usize,
    /// Per graph its nodes and its edges.
    pub(crate) counts: Vec<(usize, usize)>,
}

impl Batch {
    /// Stacks `graphs` (rows of the widths in `sizes`; node rows already normalised).
    pub fn new(graphs: &[&Graph], sizes: &NetSizes) -> Result<Self, Error> {
        let dev = Device::Cpu;
        let (mut nodes, mut edges, mut globals) = (Vec::new(), Vec::new(), Vec::new());
        let (mut senders, mut receivers, mut edge_graph, mut node_graph) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut counts = Vec::with_capacity(graphs.len());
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
            counts.push((graph.nodes, graph.edges.len()));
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
            counts,
        })
    }
}
