//! The Transformer baseline's network (reference: the IVNTR fork's `TransformerGraphModel`,
//! §4.2 of `ivntr-reference.md`): the graph's nodes, edges and global row as tokens through a
//! transformer encoder, in candle.
//!
//! Tokens per graph, in this order: one per node (its row, projected to L), one per edge (its
//! row with its sender's and receiver's node rows, projected to L), one global (projected to
//! L). The encoder is `depth` post-norm layers as PyTorch's `TransformerEncoderLayer` builds
//! them (d_model L, [`HEADS`] heads, feed-forward 4L with ReLU, no dropout): `x ← LN(x +
//! MHA(x))`, `x ← LN(x + FF(x))`. A batch pads every graph to the longest token list, and
//! padded keys are masked out of attention. The decoders are linear: node tokens give one
//! logit per argument slot, the global token one per controller.
//!
//! Where the reference is silent (its file's details are not in our facts), we chose: an edge
//! token carries its endpoints' rows, since an edge row alone cannot say which objects it
//! relates, and no positional encoding, since tokens are a set.
//! Weights on disk: `tf.node_in|edge_in|global_in`, per layer `tf.l{i}.q|k|v|o|ff1|ff2`
//! (`.weight|bias`) and `tf.l{i}.ln1|ln2` (`.gain|shift`), `tf.node_dec|global_dec`.

use super::batch::{Batch, NetSizes};
use super::layers::{LayerNorm, Linear};
use crate::classifier::Error;
use crate::tensors::{Loaded, Named, WeightsError};
use candle_core::{D, DType, Device, Tensor, Var};
use ivntr_compiler::eval::Rng;

/// Attention heads (the reference's 4). L must be a multiple of it.
pub const HEADS: usize = 4;

#[derive(Clone)]
struct Layer {
    q: Linear,
    k: Linear,
    v: Linear,
    o: Linear,
    ff1: Linear,
    ff2: Linear,
    ln1: LayerNorm,
    ln2: LayerNorm,
}

impl Layer {
    fn new(rng: &mut Rng, l: usize) -> Result<Self, Error> {
        Ok(Layer {
            q: Linear::new(rng, l, l)?,
            k: Linear::new(rng, l, l)?,
            v: Linear::new(rng, l, l)?,
            o: Linear::new(rng, l, l)?,
            ff1: Linear::new(rng, l, 4 * l)?,
            ff2: Linear::new(rng, 4 * l, l)?,
            ln1: LayerNorm::new(l)?,
            ln2: LayerNorm::new(l)?,
        })
    }

    fn linears(&self) -> [(&'static str, &Linear); 6] {
        [
            ("q", &self.q),
            ("k", &self.k),
            ("v", &self.v),
            ("o", &self.o),
            ("ff1", &self.ff1),
            ("ff2", &self.ff2),
        ]
    }

    /// `x`: `[B, T, L]`; `mask`: `[B, 1, 1, T]`, 0 for a token and a large negative number
    /// for padding.
    fn forward(&self, x: &Tensor, mask: &Tensor) -> Result<Tensor, Error> {
        let (b, t, l) = x.dims3()?;
        let dh = l / HEADS;
        let heads = |y: Tensor| -> Result<Tensor, Error> {
            y.reshape((b, t, HEADS, dh))?.transpose(1, 2)?.contiguous()
        };
        let q = heads(self.q.forward(x)?)?;
        let k = heads(self.k.forward(x)?)?;
        let v = heads(self.v.forward(x)?)?;
        let scores = (q.matmul(&k.t()?.contiguous()?)? / (dh as f64).sqrt())?;
        let p = candle_nn::ops::softmax(&scores.broadcast_add(mask)?, D::Minus1)?;
        let a = p
            .matmul(&v)?
            .transpose(1, 2)?
            .contiguous()?
            .reshape((b, t, l))?;
        let x = self.ln1.forward(&(x + self.o.forward(&a)?)?)?;
        let f = self.ff2.forward(&self.ff1.forward(&x)?.relu()?)?;
        self.ln2.forward(&(x + f)?)
    }

    fn vars(&self) -> Vec<Var> {
        let mut v: Vec<Var> = self
            .linears()
            .iter()
            .flat_map(|(_, lin)| lin.vars().into_iter().cloned())
            .collect();
        v.extend(self.ln1.vars().into_iter().cloned());
        v.extend(self.ln2.vars().into_iter().cloned());
        v
    }

    fn copy(&self) -> Result<Self, Error> {
        Ok(Layer {
            q: self.q.copy()?,
            k: self.k.copy()?,
            v: self.v.copy()?,
            o: self.o.copy()?,
            ff1: self.ff1.copy()?,
            ff2: self.ff2.copy()?,
            ln1: self.ln1.copy()?,
            ln2: self.ln2.copy()?,
        })
    }

    fn push(&self, prefix: &str, out: &mut Named) -> Result<(), Error> {
        for (name, lin) in self.linears() {
            lin.push(&format!("{prefix}.{name}"), out)?;
        }
        self.ln1.push(&format!("{prefix}.ln1"), out)?;
        self.ln2.push(&format!("{prefix}.ln2"), out)
    }

    fn load(file: &Loaded<'_>, prefix: &str, l: usize) -> Result<Self, WeightsError> {
        let lin = |name: &str, fi: usize, fo: usize| {
            Linear::load(file, &format!("{prefix}.{name}"), fi, fo)
        };
        Ok(Layer {
            q: lin("q", l, l)?,
            k: lin("k", l, l)?,
            v: lin("v", l, l)?,
            o: lin("o", l, l)?,
            ff1: lin("ff1", l, 4 * l)?,
            ff2: lin("ff2", 4 * l, l)?,
            ln1: LayerNorm::load(file, &format!("{prefix}.ln1"), l)?,
            ln2: LayerNorm::load(file, &format!("{prefix}.ln2"), l)?,
        })
    }
}

/// The network's weights.
#[derive(Clone)]
pub struct Net {
    sizes: NetSizes,
    node_in: Linear,
    edge_in: Linear,
    global_in: Linear,
    layers: Vec<Layer>,
    node_dec: Linear,
    global_dec: Linear,
}

impl Net {
    /// Seeded Xavier weights for `sizes`; `sizes.hidden` must be a multiple of [`HEADS`].
    pub fn new(rng: &mut Rng, sizes: NetSizes) -> Result<Self, Error> {
        let l = sizes.hidden;
        if !l.is_multiple_of(HEADS) {
            return Err(Error::Msg(format!(
                "the Transformer's width {l} is not a multiple of its {HEADS} heads"
            )));
        }
        Ok(Net {
            sizes,
            node_in: Linear::new(rng, sizes.node_dim, l)?,
            edge_in: Linear::new(rng, sizes.edge_dim + 2 * sizes.node_dim, l)?,
            global_in: Linear::new(rng, sizes.global_dim, l)?,
            layers: (0..sizes.depth)
                .map(|_| Layer::new(rng, l))
                .collect::<Result<_, _>>()?,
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
        let dev = Device::Cpu;
        let l = self.sizes.hidden;
        let nodes = self.node_in.forward(&b.nodes)?;
        let globals = self.global_in.forward(&b.globals)?;
        let mut flat = vec![nodes];
        let edge_count = match &b.edges {
            Some(e) => {
                let input = Tensor::cat(
                    &[
                        &e.rows,
                        &b.nodes.index_select(&e.senders, 0)?,
                        &b.nodes.index_select(&e.receivers, 0)?,
                    ],
                    1,
                )?;
                flat.push(self.edge_in.forward(&input)?);
                e.rows.dim(0)?
            }
            None => 0,
        };
        flat.push(globals);
        // A zero row that padding gathers.
        flat.push(Tensor::zeros((1, l), DType::F32, &dev)?);
        let flat = Tensor::cat(&flat, 0)?;
        let (n_all, g_all) = (b.node_count, b.graphs);
        let pad = (n_all + edge_count + g_all) as u32;
        let t = b.counts.iter().map(|(n, e)| n + e + 1).max().unwrap_or(1);
        let mut gather = Vec::with_capacity(g_all * t);
        let mut mask = Vec::with_capacity(g_all * t);
        let mut node_at = Vec::with_capacity(n_all);
        let mut global_at = Vec::with_capacity(g_all);
        let (mut node_base, mut edge_base) = (0usize, 0usize);
        for (g, &(n, e)) in b.counts.iter().enumerate() {
            for i in 0..t {
                let (src, real) = if i < n {
                    node_at.push((g * t + i) as u32);
                    ((node_base + i) as u32, true)
                } else if i < n + e {
                    ((n_all + edge_base + i - n) as u32, true)
                } else if i == n + e {
                    global_at.push((g * t + i) as u32);
                    ((n_all + edge_count + g) as u32, true)
                } else {
                    (pad, false)
                };
                gather.push(src);
                mask.push(if real { 0.0f32 } else { -1e9 });
            }
            node_base += n;
            edge_base += e;
        }
        let gather = Tensor::from_vec(gather, g_all * t, &dev)?;
        let mut x = flat.index_select(&gather, 0)?.reshape((g_all, t, l))?;
        let mask = Tensor::from_vec(mask, (g_all, 1, 1, t), &dev)?;
        for layer in &self.layers {
            x = layer.forward(&x, &mask)?;
        }
        let x = x.reshape((g_all * t, l))?;
        let node_at = Tensor::from_vec(node_at, n_all, &dev)?;
        let global_at = Tensor::from_vec(global_at, g_all, &dev)?;
        Ok((
            self.node_dec.forward(&x.index_select(&node_at, 0)?)?,
            self.global_dec.forward(&x.index_select(&global_at, 0)?)?,
        ))
    }

    fn linears(&self) -> [(&'static str, &Linear); 5] {
        [
            ("node_in", &self.node_in),
            ("edge_in", &self.edge_in),
            ("global_in", &self.global_in),
            ("node_dec", &self.node_dec),
            ("global_dec", &self.global_dec),
        ]
    }

    /// Every trainable variable.
    pub fn vars(&self) -> Vec<Var> {
        let mut v: Vec<Var> = self
            .linears()
            .iter()
            .flat_map(|(_, lin)| lin.vars().into_iter().cloned())
            .collect();
        for layer in &self.layers {
            v.extend(layer.vars());
        }
        v
    }

    /// A deep copy (the kept best weights of a training run).
    pub fn snapshot(&self) -> Result<Self, Error> {
        Ok(Net {
            sizes: self.sizes,
            node_in: self.node_in.copy()?,
            edge_in: self.edge_in.copy()?,
            global_in: self.global_in.copy()?,
            layers: self
                .layers
                .iter()
                .map(Layer::copy)
                .collect::<Result<_, _>>()?,
            node_dec: self.node_dec.copy()?,
            global_dec: self.global_dec.copy()?,
        })
    }

    /// Its weights under `tf.*` names.
    pub fn push(&self, out: &mut Named) -> Result<(), Error> {
        for (name, lin) in self.linears() {
            lin.push(&format!("tf.{name}"), out)?;
        }
        for (i, layer) in self.layers.iter().enumerate() {
            layer.push(&format!("tf.l{i}"), out)?;
        }
        Ok(())
    }

    /// The network of `sizes` from a weights file written by [`Net::push`].
    pub fn load(file: &Loaded<'_>, sizes: NetSizes) -> Result<Self, WeightsError> {
        let l = sizes.hidden;
        let lin =
            |name: &str, fi: usize, fo: usize| Linear::load(file, &format!("tf.{name}"), fi, fo);
        Ok(Net {
            sizes,
            node_in: lin("node_in", sizes.node_dim, l)?,
            edge_in: lin("edge_in", sizes.edge_dim + 2 * sizes.node_dim, l)?,
            global_in: lin("global_in", sizes.global_dim, l)?,
            layers: (0..sizes.depth)
                .map(|i| Layer::load(file, &format!("tf.l{i}"), l))
                .collect::<Result<_, _>>()?,
            node_dec: lin("node_dec", l, sizes.slots.max(1))?,
            global_dec: lin("global_dec", l, sizes.controllers.max(1))?,
        })
    }
}
