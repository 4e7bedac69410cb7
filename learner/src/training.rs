//! Training classifiers, several at once: the candidates of one search iteration share their
//! group's [`Pairs`] and differ only in labels, so their networks are stacked along a leading
//! dimension and trained by the same tensor operations (batched matmuls). One small MLP per
//! op call would leave candle's per-op overhead dominating; a stack of K amortises it K-fold.
//!
//! Each stacked network is still trained exactly as if alone: its initialisation and its
//! mini-batches come from its own seeded stream, the loss is a sum of per-network terms, and
//! AdamW acts elementwise — so the same job gives the same weights whatever it is stacked with
//! (a test checks this).
//!
//! - Initialisation is ours and seeded (Xavier-uniform weights, zero biases): candle's own CPU
//!   initialisation cannot be seeded.
//! - L_one is the binary cross-entropy in its stable form `relu(z) − z·y + ln(1 + e^{−|z|})`
//!   (candle's `binary_cross_entropy_with_logit` takes `ln(sigmoid)` and turns NaN once the
//!   classifier saturates). Every L_one pair gives one negative and one positive row, so the
//!   classes are balanced by construction (the reference subsamples negatives).
//! - L_zero is the Jensen–Shannon divergence between the Bernoulli predictions before and after
//!   a step for groundings that must not change. The reference keeps only the positive-class
//!   term of it (quirk 10); we use the full divergence.
//! - Mini-batches: each step draws, per network, `batch_one` L_one pairs and `batch_zero`
//!   L_zero pairs with replacement, so the cost of a step does not grow with the data.
//! - The weights of the best validation loss are kept (the reference means to, but aliases the
//!   live weights and so returns the last epoch's; quirk 9).

use crate::classifier::{Activation, Classifier, Error, mlp};
use crate::labels::Labels;
use crate::pairs::{Normaliser, Pairs};
use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::Optimizer;
use ivntr_compiler::eval::Rng;
use rand::{RngExt, SeedableRng};

/// Training settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Hidden layer width.
    pub hidden: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Validate every this many steps.
    pub val_every: usize,
    /// AdamW learning rate.
    pub lr: f64,
    /// L_one pairs per network and step.
    pub batch_one: usize,
    /// L_zero pairs per network and step.
    pub batch_zero: usize,
    /// Hidden activation.
    pub activation: Activation,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            hidden: 32,
            steps: 400,
            val_every: 20,
            lr: 3e-3,
            batch_one: 64,
            batch_zero: 256,
            activation: Activation::Relu,
        }
    }
}

/// One network to train: its labels on the training and validation pairs, and its seed.
#[derive(Clone, Debug)]
pub struct Job {
    /// Labels on the training pairs.
    pub train: Labels,
    /// Labels on the validation pairs.
    pub val: Labels,
    /// Seed of its initialisation and mini-batches.
    pub seed: u64,
}

/// Numerically stable binary cross-entropy with logits, elementwise.
pub fn bce(z: &Tensor, y: &Tensor) -> Result<Tensor, Error> {
    (z.relu()? - (z * y)?)? + (z.abs()?.neg()?.exp()? + 1.0)?.log()?
}

/// Full Bernoulli Jensen–Shannon divergence between sigmoid(za) and sigmoid(zb), elementwise.
pub fn js(za: &Tensor, zb: &Tensor) -> Result<Tensor, Error> {
    let eps = 1e-6;
    let p = candle_nn::ops::sigmoid(za)?.clamp(eps, 1.0 - eps)?;
    let q = candle_nn::ops::sigmoid(zb)?.clamp(eps, 1.0 - eps)?;
    let m = ((&p + &q)? * 0.5)?;
    let (lm, lm1) = (m.log()?, m.affine(-1.0, 1.0)?.log()?);
    let kl = |x: &Tensor| -> Result<Tensor, Error> {
        let x1 = x.affine(-1.0, 1.0)?;
        (x * (x.log()? - &lm)?)? + (&x1 * (x1.log()? - &lm1)?)?
    };
    (kl(&p)? + kl(&q)?)? * 0.5
}

/// Xavier-uniform weights `[fan_in, fan_out]`, row-major, from `rng`.
pub(crate) fn xavier(rng: &mut Rng, fan_in: usize, fan_out: usize) -> Vec<f32> {
    let a = (6.0 / (fan_in + fan_out) as f64).sqrt();
    (0..fan_in * fan_out)
        .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * a) as f32)
        .collect()
}

/// One network's `(weight, bias)` per layer.
type Layers = Vec<(Tensor, Tensor)>;

/// Per-network validation masks over all validation pairs.
struct ValMasks {
    rows: Tensor,
    y_before: Tensor,
    y_after: Tensor,
    one: Tensor,
    zero: Tensor,
    n: usize,
}

impl ValMasks {
    fn new(val: &Pairs, norm: &Normaliser, jobs: &[Job], dev: &Device) -> Result<Self, Error> {
        let (k, n, d) = (jobs.len(), val.len(), val.width);
        let mut rows = norm.apply(&val.before);
        rows.extend(norm.apply(&val.after));
        let mut yb = vec![0f32; k * n];
        let mut ya = vec![0f32; k * n];
        let mut one = vec![0f32; k * n];
        let mut zero = vec![0f32; k * n];
        for (j, job) in jobs.iter().enumerate() {
            let w1 = 1.0 / (2.0 * job.val.one.len().max(1) as f32);
            for &(i, added) in &job.val.one {
                one[j * n + i] = w1;
                yb[j * n + i] = if added { 0.0 } else { 1.0 };
                ya[j * n + i] = if added { 1.0 } else { 0.0 };
            }
            let w0 = 1.0 / job.val.zero.len().max(1) as f32;
            for &i in &job.val.zero {
                zero[j * n + i] = w0;
            }
        }
        let t = |v: Vec<f32>| Tensor::from_vec(v, (k, n), dev);
        Ok(ValMasks {
            rows: Tensor::from_vec(rows, (1, 2 * n, d), dev)?
                .broadcast_as((k, 2 * n, d))?
                .contiguous()?,
            y_before: t(yb)?,
            y_after: t(ya)?,
            one: t(one)?,
            zero: t(zero)?,
            n,
        })
    }

    /// Validation loss of every network.
    fn losses(&self, layers: &[(Tensor, Tensor)], act: Activation) -> Result<Vec<f32>, Error> {
        if self.n == 0 {
            return Ok(vec![f32::INFINITY; self.one.dims()[0]]);
        }
        let z = mlp(layers, act, &self.rows)?;
        let zb = z.narrow(1, 0, self.n)?;
        let za = z.narrow(1, self.n, self.n)?;
        let one = ((bce(&zb, &self.y_before)? + bce(&za, &self.y_after)?)? * &self.one)?;
        let zero = (js(&zb, &za)? * &self.zero)?;
        (one + zero)?.sum(1)?.to_vec1::<f32>()
    }
}

/// Trains one network per job on the group's training pairs, keeping for each the weights of
/// its best validation loss. Every job's labels must index `train` and `val`.
pub fn train_stack(
    train: &Pairs,
    val: &Pairs,
    norm: &Normaliser,
    jobs: &[Job],
    cfg: &TrainConfig,
) -> Result<Vec<Classifier>, Error> {
    let k = jobs.len();
    if k == 0 {
        return Ok(Vec::new());
    }
    let dev = Device::Cpu;
    let (d, h, n) = (train.width, cfg.hidden, train.len());
    let mut all = norm.apply(&train.before);
    all.extend(norm.apply(&train.after));
    let rows = Tensor::from_vec(all, (2 * n, d), &dev)?;

    // Each network's stream draws its initialisation, then its mini-batches.
    let mut rngs: Vec<Rng> = jobs.iter().map(|j| Rng::seed_from_u64(j.seed)).collect();
    let sizes = [d, h, h, 1];
    let mut init: Vec<Vec<f32>> = vec![Vec::new(); 3];
    for rng in &mut rngs {
        for l in 0..3 {
            init[l].extend(xavier(rng, sizes[l], sizes[l + 1]));
        }
    }
    let mut vars = Vec::new();
    for (l, w) in init.into_iter().enumerate() {
        let (fi, fo) = (sizes[l], sizes[l + 1]);
        let w = Var::from_tensor(&Tensor::from_vec(w, (k, fi, fo), &dev)?)?;
        let b = Var::from_tensor(&Tensor::zeros((k, 1, fo), DType::F32, &dev)?)?;
        vars.push((w, b));
    }
    let mut opt = crate::samplers::optimiser(&vars, cfg.lr)?;
    let live = |vars: &[(Var, Var)]| -> Vec<(Tensor, Tensor)> {
        vars.iter()
            .map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone()))
            .collect()
    };
    let vm = ValMasks::new(val, norm, jobs, &dev)?;

    // Constant parts of a step: targets and which networks have terms at all.
    let (b1, b0) = (cfg.batch_one.max(1), cfg.batch_zero.max(1));
    let mut y = Vec::with_capacity(k * 2 * b1);
    let (mut w1, mut w0) = (Vec::with_capacity(k), Vec::with_capacity(k));
    for job in jobs {
        w1.push(if job.train.one.is_empty() { 0f32 } else { 1.0 });
        w0.push(if job.train.zero.is_empty() { 0f32 } else { 1.0 });
        y.extend(std::iter::repeat_n(0f32, 2 * b1));
    }
    let w1 = Tensor::from_vec(w1, k, &dev)?;
    let w0 = Tensor::from_vec(w0, k, &dev)?;
    let r = 2 * b1 + 2 * b0;

    let mut best: Vec<(f32, Option<Layers>)> = vec![(f32::INFINITY, None); k];
    let mut idx = vec![0u32; k * r];
    for step in 0..=cfg.steps {
        if step % cfg.val_every.max(1) == 0 || step == cfg.steps {
            let losses = vm.losses(&live(&vars), cfg.activation)?;
            for (j, &v) in losses.iter().enumerate() {
                if v.is_finite() && v < best[j].0 {
                    // A deep copy of network j: the live variables keep changing.
                    let snap = vars
                        .iter()
                        .map(|(w, b)| {
                            let fo = b.as_tensor().dims()[2];
                            Ok((
                                w.as_tensor().get(j)?.copy()?,
                                b.as_tensor().get(j)?.reshape(fo)?.copy()?,
                            ))
                        })
                        .collect::<Result<Vec<_>, Error>>()?;
                    best[j] = (v, Some(snap));
                }
            }
        }
        if step == cfg.steps {
            break;
        }
        for (j, (job, rng)) in jobs.iter().zip(&mut rngs).enumerate() {
            let out = &mut idx[j * r..(j + 1) * r];
            let one = &job.train.one;
            for s in 0..b1 {
                let (pair, added) = if one.is_empty() {
                    (0, false)
                } else {
                    one[rng.random_range(0..one.len())]
                };
                out[s] = pair as u32;
                out[b1 + s] = (n + pair) as u32;
                y[j * 2 * b1 + s] = if added { 0.0 } else { 1.0 };
                y[j * 2 * b1 + b1 + s] = if added { 1.0 } else { 0.0 };
            }
            let zero = &job.train.zero;
            for s in 0..b0 {
                let pair = if zero.is_empty() {
                    0
                } else {
                    zero[rng.random_range(0..zero.len())]
                };
                out[2 * b1 + s] = pair as u32;
                out[2 * b1 + b0 + s] = (n + pair) as u32;
            }
        }
        if n == 0 {
            break;
        }
        let x = rows
            .index_select(&Tensor::from_slice(&idx, k * r, &dev)?, 0)?
            .reshape((k, r, d))?;
        let z = mlp(&live(&vars), cfg.activation, &x)?;
        let yt = Tensor::from_slice(&y, (k, 2 * b1), &dev)?;
        let l_one = bce(&z.narrow(1, 0, 2 * b1)?, &yt)?.mean(D::Minus1)?;
        let l_zero =
            js(&z.narrow(1, 2 * b1, b0)?, &z.narrow(1, 2 * b1 + b0, b0)?)?.mean(D::Minus1)?;
        let loss = ((l_one * &w1)? + (l_zero * &w0)?)?.sum_all()?;
        opt.backward_step(&loss)?;
    }
    let fallback = live(&vars);
    best.into_iter()
        .enumerate()
        .map(|(j, (val_loss, snap))| {
            let layers = match snap {
                Some(s) => s,
                None => fallback
                    .iter()
                    .map(|(w, b)| {
                        let fo = b.dims()[2];
                        Ok((w.get(j)?.copy()?, b.get(j)?.reshape(fo)?.copy()?))
                    })
                    .collect::<Result<Vec<_>, Error>>()?,
            };
            Ok(Classifier {
                activation: cfg.activation,
                normaliser: norm.clone(),
                layers,
                val_loss,
                clouds: None,
            })
        })
        .collect()
}

/// Trains one network per job, each alone, on up to `threads` worker threads; results in job
/// order. Each network's training is independent of the others (its own seeded stream), so
/// the result does not depend on the thread count.
///
/// Why alone rather than stacked: on candle's CPU backend the batched matmul of a stack of K
/// small networks (and its backward) costs more than K separate ones (`ivntr bench training`),
/// and per-op overhead is small once the activation is cheap. Stacking stays available through
/// [`train_stack`], and the bench keeps measuring both.
pub fn train_parallel(
    train: &Pairs,
    val: &Pairs,
    norm: &Normaliser,
    jobs: &[Job],
    cfg: &TrainConfig,
    threads: usize,
) -> Result<Vec<Classifier>, Error> {
    let threads = threads.clamp(1, jobs.len().max(1));
    // ReLU networks train on the hand-written loop ([`crate::dense`]); GELU ones (kept for the
    // benchmark) through candle.
    let one = |j: &Job| -> Result<Classifier, Error> {
        match cfg.activation {
            Activation::Relu => crate::dense::train_one(train, val, norm, j, cfg),
            Activation::Gelu => {
                Ok(train_stack(train, val, norm, std::slice::from_ref(j), cfg)?.remove(0))
            }
        }
    };
    if threads == 1 {
        return jobs.iter().map(one).collect();
    }
    let next = std::sync::atomic::AtomicUsize::new(0);
    let mut slots: Vec<Option<Result<Classifier, Error>>> = (0..jobs.len()).map(|_| None).collect();
    let results = std::sync::Mutex::new(&mut slots);
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if i >= jobs.len() {
                        break;
                    }
                    let r = one(&jobs[i]);
                    results.lock().expect("no worker panics holding the lock")[i] = Some(r);
                }
            });
        }
    });
    slots
        .into_iter()
        .map(|r| r.expect("every job was taken by a worker"))
        .collect()
}
