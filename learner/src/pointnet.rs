//! The point-cloud encoder in front of a classifier whose group's types carry clouds (Engrave's
//! blocks): a PointNet — one MLP shared by every point (`channels → 32 → 32`, ReLU), then a
//! max-pool over the points — applied to each point set of the input ([`crate::clouds`]); its
//! pooled features follow the input's flat part, and the classifier's MLP reads both.
//!
//! **One encoder per group, trained once** (a deliberate deviation; `docs/deviations.md`). The
//! reference trains a whole PointNet per candidate effect vector, on GPUs. Here a group's
//! candidates share one encoder, trained before the search as a multi-task network: one small
//! head per single-entry effect vector the group's data allows (each controller's add and
//! delete, with a probe's labels, [`crate::labels::Labels::probe`]), so it learns what changes
//! when each controller acts on the group's objects — a dent appearing, a face turning down.
//! Then every pair's input is embedded once, and the search trains only the candidates' MLPs
//! on the embedded inputs, as for any other group ([`crate::dense`]). On two cores a PointNet
//! per candidate would cost hours per group; this costs one training and one pass over the
//! data. A candidate whose predicate needs a cloud feature none of the probes asked for cannot
//! be learned this way; the data-allowed single entries span every controller, so every change
//! a controller makes to a cloud is asked for by some head.
//!
//! The encoder is stored with each classifier that uses it (`{prefix}.pn.*`,
//! [`crate::tensors`]); it is deterministic per seed like every other network.

//!
//! The point MLP's passes are written out by hand ([`crate::dense`]'s `gemm`): through candle,
//! a pretraining step's elementwise maps over `heads × rows × points × 32` activations, each
//! allocated anew, took most of the time (483 s for one Engrave group of 30 demonstrations).
//! The backward pass is sparse: a max-pool passes each feature's gradient to one point, so
//! only those points (at most 32 of a set's 256) are carried back. The heads are small and
//! stay in candle.

use crate::classifier::{Activation, Error, mlp};
use crate::clouds::CloudShape;
use crate::dense::{adamw, gemm};
use crate::labels::Labels;
use crate::pairs::{Normaliser, Pairs};
use crate::training::{bce, js, xavier};
use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::Optimizer;
use ivntr_compiler::eval::Rng;
use rand::{RngExt, SeedableRng};

/// Width of the point MLP's hidden layer.
pub const POINT_HIDDEN: usize = 32;
/// Features pooled per point set.
pub const POINT_FEATURES: usize = 32;

/// Pretraining settings.
#[derive(Clone, Debug, PartialEq)]
pub struct PretrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// L_one pairs per head and step.
    pub batch_one: usize,
    /// L_zero pairs per head and step.
    pub batch_zero: usize,
    /// Hidden width of each head.
    pub head_hidden: usize,
    /// AdamW learning rate.
    pub lr: f64,
}

impl Default for PretrainConfig {
    fn default() -> Self {
        PretrainConfig {
            steps: 500,
            batch_one: 16,
            batch_zero: 16,
            head_hidden: 32,
            lr: 3e-3,
        }
    }
}

/// A trained point-cloud encoder.
#[derive(Clone, Debug)]
pub struct PointEncoder {
    /// Where its inputs' point sets lie.
    pub shape: CloudShape,
    /// The normaliser of its raw inputs (one shift and scale per point channel, shared by
    /// every point: [`Normaliser::fit`]).
    pub normaliser: Normaliser,
    /// The point MLP, `channels → POINT_HIDDEN → POINT_FEATURES`: weights row-major
    /// `[in × out]`, then biases.
    params: Params,
    /// Embeddings already computed ([`EmbedCache`]).
    cache: EmbedCache,
}

/// The embeddings of rows an encoder has seen, keyed by a 128-bit hash of the raw row. Every
/// classifier of a group shares the group's encoder, and the pool, selection and planning
/// evaluate all of them on the same states: without it, each base would run the point MLP
/// over the same clouds again (most of invention's final pass on Engrave). A pure function's
/// memo: the answers are the same with it or without. Bounded; cleared when full. A clone
/// starts empty.
#[derive(Debug, Default)]
struct EmbedCache(std::sync::Mutex<std::collections::HashMap<(u64, u64), Vec<f32>>>);

/// Rows the cache holds before it is cleared.
const CACHE_ROWS: usize = 200_000;

impl Clone for EmbedCache {
    fn clone(&self) -> Self {
        EmbedCache::default()
    }
}

/// Two independent 64-bit hashes of a row's bits.
fn row_key(row: &[f32]) -> (u64, u64) {
    use std::hash::{Hash, Hasher};
    let mut a = std::collections::hash_map::DefaultHasher::new();
    let mut b = std::collections::hash_map::DefaultHasher::new();
    0x5EED_u64.hash(&mut b);
    for x in row {
        x.to_bits().hash(&mut a);
        x.to_bits().hash(&mut b);
    }
    (a.finish(), b.finish())
}

/// The point MLP's parameters (or their gradients, or moments).
#[derive(Clone, Debug, PartialEq)]
struct Params {
    w1: Vec<f32>,
    b1: Vec<f32>,
    w2: Vec<f32>,
    b2: Vec<f32>,
}

impl Params {
    fn zeros(c: usize) -> Self {
        Params {
            w1: vec![0.0; c * POINT_HIDDEN],
            b1: vec![0.0; POINT_HIDDEN],
            w2: vec![0.0; POINT_HIDDEN * POINT_FEATURES],
            b2: vec![0.0; POINT_FEATURES],
        }
    }

    fn parts(&mut self) -> [&mut Vec<f32>; 4] {
        [&mut self.w1, &mut self.b1, &mut self.w2, &mut self.b2]
    }
}

/// A forward pass over `r` normalised rows, with what the backward pass needs.
struct Forward {
    /// Every point of every set, `[n × channels]`, `n = r · sets · points`.
    x: Vec<f32>,
    /// The hidden layer after its ReLU, `[n × POINT_HIDDEN]`.
    h1: Vec<f32>,
    /// Per row and set, each pooled feature, `[r · sets × POINT_FEATURES]`.
    pooled: Vec<f32>,
    /// The point (index into `x`'s rows) each pooled feature came from.
    argmax: Vec<u32>,
}

/// `z ↦ max(0, z + b)` on rows of `b.len()` floats.
fn bias_relu(z: &mut [f32], b: &[f32]) {
    for row in z.chunks_exact_mut(b.len()) {
        for (x, &bb) in row.iter_mut().zip(b) {
            *x = (*x + bb).max(0.0);
        }
    }
}

impl PointEncoder {
    /// An encoder with these layers: `(weight [in, out], bias [out])` for `channels →
    /// POINT_HIDDEN → POINT_FEATURES` (as a weights file holds them).
    pub fn from_layers(
        shape: CloudShape,
        normaliser: Normaliser,
        layers: &[(Tensor, Tensor)],
    ) -> Result<Self, Error> {
        let [(w1, b1), (w2, b2)] = layers else {
            return Err(Error::Msg(format!(
                "a point encoder has 2 layers, not {}",
                layers.len()
            )));
        };
        let v = |t: &Tensor| t.flatten_all()?.to_vec1::<f32>();
        let params = Params {
            w1: v(w1)?,
            b1: v(b1)?,
            w2: v(w2)?,
            b2: v(b2)?,
        };
        if params.w1.len() != shape.channels * POINT_HIDDEN
            || params.b1.len() != POINT_HIDDEN
            || params.w2.len() != POINT_HIDDEN * POINT_FEATURES
            || params.b2.len() != POINT_FEATURES
        {
            return Err(Error::Msg("point encoder layers of the wrong shape".into()));
        }
        Ok(PointEncoder {
            shape,
            normaliser,
            params,
            cache: EmbedCache::default(),
        })
    }

    /// Its layers as tensors, `(weight [in, out], bias [out])` (for a weights file).
    pub fn layers(&self) -> Result<Vec<(Tensor, Tensor)>, Error> {
        let dev = Device::Cpu;
        let p = &self.params;
        let c = self.shape.channels;
        Ok(vec![
            (
                Tensor::from_slice(&p.w1, (c, POINT_HIDDEN), &dev)?,
                Tensor::from_slice(&p.b1, POINT_HIDDEN, &dev)?,
            ),
            (
                Tensor::from_slice(&p.w2, (POINT_HIDDEN, POINT_FEATURES), &dev)?,
                Tensor::from_slice(&p.b2, POINT_FEATURES, &dev)?,
            ),
        ])
    }

    /// Width of its raw inputs.
    pub fn width(&self) -> usize {
        self.shape.width()
    }

    /// Whether `other` computes the same embeddings (same shape, normaliser and weights): a
    /// loaded pool stores the group's encoder with every base, and the bases share one again.
    pub fn same_as(&self, other: &PointEncoder) -> bool {
        self.shape == other.shape
            && self.normaliser == other.normaliser
            && self.params == other.params
    }

    /// Width of what it hands the classifier's MLP: the flat part and the pooled features.
    pub fn out_width(&self) -> usize {
        self.shape.flat + self.shape.sets * POINT_FEATURES
    }

    /// The forward pass over `r` normalised rows `x`.
    fn forward(&self, x: &[f32], r: usize) -> Forward {
        let CloudShape {
            flat,
            sets,
            points,
            channels: c,
        } = self.shape;
        let d = self.width();
        let n = r * sets * points;
        let mut pts = Vec::with_capacity(n * c);
        for row in x.chunks_exact(d) {
            pts.extend_from_slice(&row[flat..]);
        }
        let p = &self.params;
        let (h, f) = (POINT_HIDDEN, POINT_FEATURES);
        let mut h1 = vec![0.0; n * h];
        gemm(n, c, h, &pts, (c, 1), &p.w1, (h, 1), 0.0, &mut h1, (h, 1));
        bias_relu(&mut h1, &p.b1);
        let mut h2 = vec![0.0; n * f];
        gemm(n, h, f, &h1, (h, 1), &p.w2, (f, 1), 0.0, &mut h2, (f, 1));
        bias_relu(&mut h2, &p.b2);
        let mut pooled = vec![0.0; r * sets * f];
        let mut argmax = vec![0u32; r * sets * f];
        for (k, set) in h2.chunks_exact(points * f).enumerate() {
            let (best, at) = (
                &mut pooled[k * f..(k + 1) * f],
                &mut argmax[k * f..(k + 1) * f],
            );
            best.copy_from_slice(&set[..f]);
            at.iter_mut().for_each(|a| *a = (k * points) as u32);
            for (i, pt) in set.chunks_exact(f).enumerate().skip(1) {
                for j in 0..f {
                    if pt[j] > best[j] {
                        best[j] = pt[j];
                        at[j] = (k * points + i) as u32;
                    }
                }
            }
        }
        Forward {
            x: pts,
            h1,
            pooled,
            argmax,
        }
    }

    /// The gradient of the parameters from `dpooled` (`∂loss/∂pooled`, shaped as
    /// [`Forward::pooled`]), into `g` (overwritten).
    fn backward(&self, fw: &Forward, dpooled: &[f32], g: &mut Params) {
        let c = self.shape.channels;
        let (h, f) = (POINT_HIDDEN, POINT_FEATURES);
        // The points some feature's gradient reaches, each once, with that gradient.
        let mut slot: std::collections::HashMap<u32, usize> = Default::default();
        let mut active: Vec<u32> = Vec::new();
        let mut dz2: Vec<f32> = Vec::new();
        for (k, (&at, (&gv, &val))) in fw
            .argmax
            .iter()
            .zip(dpooled.iter().zip(&fw.pooled))
            .enumerate()
        {
            // A pooled feature of 0 is every point's ReLU off: no gradient.
            if gv == 0.0 || val <= 0.0 {
                continue;
            }
            let s = *slot.entry(at).or_insert_with(|| {
                active.push(at);
                dz2.extend(std::iter::repeat_n(0.0, f));
                active.len() - 1
            });
            dz2[s * f + k % f] += gv;
        }
        let m = active.len();
        let mut xa = Vec::with_capacity(m * c);
        let mut h1a = Vec::with_capacity(m * h);
        for &a in &active {
            let a = a as usize;
            xa.extend_from_slice(&fw.x[a * c..(a + 1) * c]);
            h1a.extend_from_slice(&fw.h1[a * h..(a + 1) * h]);
        }
        // dW2 = H1aᵀ · dZ2, db2 = Σ dZ2.
        gemm(h, m, f, &h1a, (1, h), &dz2, (f, 1), 0.0, &mut g.w2, (f, 1));
        g.b2.iter_mut().for_each(|b| *b = 0.0);
        for row in dz2.chunks_exact(f) {
            for (b, &d) in g.b2.iter_mut().zip(row) {
                *b += d;
            }
        }
        // dZ1 = (dZ2 · W2ᵀ) ⊙ [H1 > 0].
        let mut dz1 = vec![0.0; m * h];
        gemm(
            m,
            f,
            h,
            &dz2,
            (f, 1),
            &self.params.w2,
            (1, f),
            0.0,
            &mut dz1,
            (h, 1),
        );
        for (d, &a) in dz1.iter_mut().zip(&h1a) {
            if a <= 0.0 {
                *d = 0.0;
            }
        }
        gemm(c, m, h, &xa, (1, c), &dz1, (h, 1), 0.0, &mut g.w1, (h, 1));
        g.b1.iter_mut().for_each(|b| *b = 0.0);
        for row in dz1.chunks_exact(h) {
            for (b, &d) in g.b1.iter_mut().zip(row) {
                *b += d;
            }
        }
    }

    /// Embedded rows from `r` normalised rows `x`: each row's flat part, then its pooled
    /// features.
    fn embed_normalised(&self, x: &[f32], r: usize) -> Vec<f32> {
        self.joined(x, &self.forward(x, r))
    }

    /// Each normalised row of `x`'s flat part followed by its pooled features from `fw`.
    fn joined(&self, x: &[f32], fw: &Forward) -> Vec<f32> {
        let (flat, d) = (self.shape.flat, self.width());
        let per = self.shape.sets * POINT_FEATURES;
        let mut out = Vec::with_capacity(x.len() / d.max(1) * self.out_width());
        for (row, pooled) in x.chunks_exact(d).zip(fw.pooled.chunks_exact(per)) {
            out.extend_from_slice(&row[..flat]);
            out.extend_from_slice(pooled);
        }
        out
    }

    /// The embedded rows of raw rows `rows` (each [`PointEncoder::width`] floats).
    pub fn embed(&self, rows: &[f32]) -> Result<Vec<f32>, Error> {
        let (d, w) = (self.width(), self.out_width());
        if rows.is_empty() || d == 0 {
            return Ok(Vec::new());
        }
        let n = rows.len() / d;
        let keys: Vec<(u64, u64)> = rows.chunks_exact(d).map(row_key).collect();
        let mut out = vec![0.0; n * w];
        let mut missing = Vec::new();
        {
            let cache = self
                .cache
                .0
                .lock()
                .map_err(|_| Error::Msg("embedding cache".into()))?;
            for (i, k) in keys.iter().enumerate() {
                match cache.get(k) {
                    Some(e) => out[i * w..(i + 1) * w].copy_from_slice(e),
                    None => missing.push(i),
                }
            }
        }
        // The rows not seen before, in chunks that bound the per-point activations' memory.
        for chunk in missing.chunks(256) {
            let mut raw = Vec::with_capacity(chunk.len() * d);
            for &i in chunk {
                raw.extend_from_slice(&rows[i * d..(i + 1) * d]);
            }
            let e = self.embed_normalised(&self.normaliser.apply(&raw), chunk.len());
            let mut cache = self
                .cache
                .0
                .lock()
                .map_err(|_| Error::Msg("embedding cache".into()))?;
            if cache.len() + chunk.len() > CACHE_ROWS {
                cache.clear();
            }
            for (&i, row) in chunk.iter().zip(e.chunks_exact(w)) {
                out[i * w..(i + 1) * w].copy_from_slice(row);
                cache.insert(keys[i], row.to_vec());
            }
        }
        Ok(out)
    }

    /// `pairs` with every input embedded: the pairs the search trains its candidates on.
    pub fn embed_pairs(&self, pairs: &Pairs) -> Result<Pairs, Error> {
        Ok(Pairs {
            width: self.out_width(),
            before: self.embed(&pairs.before)?,
            after: self.embed(&pairs.after)?,
            clouds: CloudShape::default(),
            ..pairs.clone_labels()
        })
    }
}

/// The heads an encoder is pretrained with: per controller whose row `allowed` allows, the
/// probe labels ([`Labels::probe`]) of its add and of its delete alone.
pub fn probe_heads(train: &Pairs, allowed: &[bool]) -> Vec<Labels> {
    use crate::labels::Effect;
    let m = allowed.len();
    let mut heads = Vec::new();
    for c in (0..m).filter(|&c| allowed[c]) {
        for e in [Effect::Add, Effect::Del] {
            let mut v = vec![Effect::None; m];
            v[c] = e;
            heads.push(Labels::probe(train, &v));
        }
    }
    heads
}

/// Trains a group's encoder on its training pairs (`norm` fitted on them), with one head per
/// labelling in `heads` (each a probe's labels); `seed` draws every initial weight and
/// mini-batch. With no head that has a label, the encoder keeps its seeded initial weights.
pub fn pretrain(
    train: &Pairs,
    norm: &Normaliser,
    heads: &[Labels],
    seed: u64,
    cfg: &PretrainConfig,
) -> Result<PointEncoder, Error> {
    let dev = Device::Cpu;
    let shape = train.clouds;
    let c = shape.channels;
    let mut rng = Rng::seed_from_u64(seed);
    let mut enc = PointEncoder {
        shape,
        normaliser: norm.clone(),
        params: Params {
            w1: xavier(&mut rng, c, POINT_HIDDEN),
            b1: vec![0.0; POINT_HIDDEN],
            w2: xavier(&mut rng, POINT_HIDDEN, POINT_FEATURES),
            b2: vec![0.0; POINT_FEATURES],
        },
        cache: EmbedCache::default(),
    };
    let heads: Vec<&Labels> = heads.iter().filter(|h| !h.one.is_empty()).collect();
    let (k, n, d) = (heads.len(), train.len(), train.width);
    if k == 0 || n == 0 || cfg.steps == 0 {
        return Ok(enc);
    }
    // The heads, stacked: `[k, in, out]` per layer.
    let per = shape.sets * POINT_FEATURES;
    let de = shape.flat + per;
    let hh = cfg.head_hidden;
    let head_sizes = [de, hh, hh, 1];
    let mut head_vars: Vec<(Var, Var)> = Vec::new();
    for l in 0..3 {
        let (fi, fo) = (head_sizes[l], head_sizes[l + 1]);
        let mut w = Vec::with_capacity(k * fi * fo);
        for _ in 0..k {
            w.extend(xavier(&mut rng, fi, fo));
        }
        head_vars.push((
            Var::from_tensor(&Tensor::from_vec(w, (k, fi, fo), &dev)?)?,
            Var::from_tensor(&Tensor::zeros((k, 1, fo), DType::F32, &dev)?)?,
        ));
    }
    let mut opt = crate::samplers::optimiser(&head_vars, cfg.lr)?;
    let (mut grad, mut m1, mut m2) = (Params::zeros(c), Params::zeros(c), Params::zeros(c));
    let (b1, b0) = (cfg.batch_one.max(1), cfg.batch_zero.max(1));
    let r = 2 * b1 + 2 * b0;
    let w0: Vec<f32> = heads
        .iter()
        .map(|h| if h.zero.is_empty() { 0.0 } else { 1.0 })
        .collect();
    let w0 = Tensor::from_vec(w0, k, &dev)?;
    let row = |pair: usize, after: bool| {
        let rows = if after { &train.after } else { &train.before };
        &rows[pair * d..(pair + 1) * d]
    };
    let mut x = Vec::with_capacity(k * r * d);
    let mut y = vec![0f32; k * 2 * b1];
    for step in 1..=cfg.steps {
        x.clear();
        for (j, h) in heads.iter().enumerate() {
            let mut ones = Vec::with_capacity(b1);
            for s in 0..b1 {
                let (pair, added) = h.one[rng.random_range(0..h.one.len())];
                ones.push(pair);
                y[j * 2 * b1 + s] = if added { 0.0 } else { 1.0 };
                y[j * 2 * b1 + b1 + s] = if added { 1.0 } else { 0.0 };
            }
            let zeros: Vec<usize> = (0..b0)
                .map(|_| {
                    if h.zero.is_empty() {
                        0
                    } else {
                        h.zero[rng.random_range(0..h.zero.len())]
                    }
                })
                .collect();
            for (pairs, after) in [
                (&ones, false),
                (&ones, true),
                (&zeros, false),
                (&zeros, true),
            ] {
                for &p in pairs.iter() {
                    x.extend(norm.apply(row(p, after)));
                }
            }
        }
        let fw = enc.forward(&x, k * r);
        let e = Var::from_tensor(&Tensor::from_vec(enc.joined(&x, &fw), (k, r, de), &dev)?)?;
        let hl: Vec<(Tensor, Tensor)> = head_vars
            .iter()
            .map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone()))
            .collect();
        let z = mlp(&hl, Activation::Relu, e.as_tensor())?;
        let yt = Tensor::from_slice(&y, (k, 2 * b1), &dev)?;
        let l_one = bce(&z.narrow(1, 0, 2 * b1)?, &yt)?.mean(D::Minus1)?;
        let l_zero =
            js(&z.narrow(1, 2 * b1, b0)?, &z.narrow(1, 2 * b1 + b0, b0)?)?.mean(D::Minus1)?;
        let loss = (l_one + (l_zero * &w0)?)?.sum_all()?;
        let grads = loss.backward()?;
        opt.step(&grads)?;
        let Some(de_grad) = grads.get(e.as_tensor()) else {
            continue;
        };
        let de_grad = de_grad.flatten_all()?.to_vec1::<f32>()?;
        let dpooled: Vec<f32> = de_grad
            .chunks_exact(de)
            .flat_map(|g| g[shape.flat..].iter().copied())
            .collect();
        enc.backward(&fw, &dpooled, &mut grad);
        let mut params = std::mem::replace(&mut enc.params, Params::zeros(0));
        for (((theta, g), mm), vv) in params
            .parts()
            .into_iter()
            .zip(grad.parts())
            .zip(m1.parts())
            .zip(m2.parts())
        {
            adamw(theta, g, mm, vv, step as i32, cfg.lr);
        }
        enc.params = params;
    }
    Ok(enc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-written gradient against a finite difference of a scalar function of the
    /// pooled features.
    #[test]
    fn the_point_gradient_matches_a_finite_difference() {
        let shape = CloudShape {
            flat: 1,
            sets: 2,
            points: 5,
            channels: 3,
        };
        let mut rng = Rng::seed_from_u64(3);
        let enc = PointEncoder {
            shape,
            normaliser: Normaliser {
                shift: vec![0.0; shape.width()],
                scale: vec![1.0; shape.width()],
                clamp: false,
            },
            params: Params {
                w1: xavier(&mut rng, 3, POINT_HIDDEN),
                b1: (0..POINT_HIDDEN).map(|i| 0.01 * i as f32).collect(),
                w2: xavier(&mut rng, POINT_HIDDEN, POINT_FEATURES),
                b2: vec![0.05; POINT_FEATURES],
            },
            cache: EmbedCache::default(),
        };
        let r = 2;
        let x: Vec<f32> = (0..r * shape.width())
            .map(|_| rng.random::<f32>() * 2.0 - 1.0)
            .collect();
        let weights: Vec<f32> = (0..r * 2 * POINT_FEATURES)
            .map(|_| rng.random::<f32>() - 0.5)
            .collect();
        let loss = |e: &PointEncoder| -> f64 {
            let fw = e.forward(&x, r);
            fw.pooled
                .iter()
                .zip(&weights)
                .map(|(a, b)| (*a as f64) * (*b as f64))
                .sum()
        };
        let fw = enc.forward(&x, r);
        let mut g = Params::zeros(3);
        enc.backward(&fw, &weights, &mut g);
        let h = 1e-3f32;
        let mut checked = 0;
        for (part, i) in [(0usize, 4usize), (0, 40), (1, 3), (2, 100), (2, 7), (3, 9)] {
            let mut plus = enc.clone();
            let mut minus = enc.clone();
            plus.params.parts()[part][i] += h;
            minus.params.parts()[part][i] -= h;
            let numeric = (loss(&plus) - loss(&minus)) / (2.0 * h as f64);
            let analytic = g.clone().parts()[part][i] as f64;
            assert!(
                (numeric - analytic).abs() < 1e-2 * (1.0 + numeric.abs()),
                "part {part}[{i}]: numeric {numeric}, analytic {analytic}"
            );
            checked += 1;
        }
        assert_eq!(checked, 6);
    }
}
