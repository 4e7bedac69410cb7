//! The classifiers' training loop on plain f32 buffers: the same network, losses, mini-batches,
//! AdamW and best-validation rule as [`crate::training::train_stack`], with the forward and
//! backward passes written out by hand and the matrix products done by `matrixmultiply`.
//!
//! Why not candle here: the networks are tiny (`d → h → h → 1`, h ≤ 64) and a step is a few
//! dozen tensor operations on a few hundred rows, so candle's per-operation cost — allocating
//! every intermediate, elementwise maps through generic dispatch, autograd bookkeeping — was
//! most of a step: profiled on Satellites' binary group, its matrix kernels took 14% of the
//! time and elementwise maps, allocation and copies most of the rest. Here every buffer is
//! allocated once per network and a step is six matrix products and a handful of loops.
//! Classifiers are still returned (and run) as candle tensors.
//!
//! Gradients, per network and step (rows: `2·b1` L_one rows, then `b0` pairs of L_zero rows):
//! - L_one, binary cross-entropy with logits, mean over its rows: ∂/∂z = (σ(z) − y) / (2·b1);
//! - L_zero, the Bernoulli Jensen–Shannon divergence between p = σ(z_before) and q = σ(z_after),
//!   both clamped to [ε, 1 − ε], mean over its pairs: ∂JS/∂p = ½ (logit p − logit m) with
//!   m = (p + q)/2 (the terms from m's dependence on p cancel), times p (1 − p) through the
//!   sigmoid, zero where the clamp is active;
//! - back through `Linear → ReLU → Linear → ReLU → Linear`.

use crate::classifier::{Activation, Classifier, Error};
use crate::labels::Labels;
use crate::pairs::{Normaliser, Pairs};
use crate::training::{Job, TrainConfig, xavier};
use candle_core::{Device, Tensor};
use ivntr_compiler::eval::Rng;
use rand::{RngExt, SeedableRng};

/// `C (m×n) = A (m×k) · B (k×n) + beta · C`, each matrix a slice with its row and column
/// strides (a transpose is the same slice with the strides swapped).
#[allow(clippy::too_many_arguments)]
pub(crate) fn gemm(
    m: usize,
    k: usize,
    n: usize,
    a: &[f32],
    (rsa, csa): (usize, usize),
    b: &[f32],
    (rsb, csb): (usize, usize),
    beta: f32,
    c: &mut [f32],
    (rsc, csc): (usize, usize),
) {
    if m == 0 || n == 0 {
        return;
    }
    let last = |rows: usize, cols: usize, rs: usize, cs: usize| (rows - 1) * rs + (cols - 1) * cs;
    assert!(k == 0 || last(m, k, rsa, csa) < a.len(), "A out of bounds");
    assert!(k == 0 || last(k, n, rsb, csb) < b.len(), "B out of bounds");
    assert!(last(m, n, rsc, csc) < c.len(), "C out of bounds");
    // SAFETY: the asserts above keep every element the kernel reads or writes inside the
    // slices, and `c` does not alias `a` or `b` (it is borrowed mutably).
    unsafe {
        matrixmultiply::sgemm(
            m,
            k,
            n,
            1.0,
            a.as_ptr(),
            rsa as isize,
            csa as isize,
            b.as_ptr(),
            rsb as isize,
            csb as isize,
            beta,
            c.as_mut_ptr(),
            rsc as isize,
            csc as isize,
        );
    }
}

fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + (-z).exp())
}

/// Stable binary cross-entropy with a logit: `relu(z) − z·y + ln(1 + e^{−|z|})`.
fn bce(z: f32, y: f32) -> f32 {
    z.max(0.0) - z * y + (-z.abs()).exp().ln_1p()
}

const EPS: f32 = 1e-6;

/// The Bernoulli Jensen–Shannon divergence of σ(za) and σ(zb), clamped as in training.
fn js(za: f32, zb: f32) -> f32 {
    let p = sigmoid(za).clamp(EPS, 1.0 - EPS);
    let q = sigmoid(zb).clamp(EPS, 1.0 - EPS);
    let m = 0.5 * (p + q);
    let kl = |x: f32| x * (x.ln() - m.ln()) + (1.0 - x) * ((1.0 - x).ln() - (1.0 - m).ln());
    0.5 * (kl(p) + kl(q))
}

/// ∂JS/∂za and ∂JS/∂zb.
fn js_grad(za: f32, zb: f32) -> (f32, f32) {
    let (sa, sb) = (sigmoid(za), sigmoid(zb));
    let p = sa.clamp(EPS, 1.0 - EPS);
    let q = sb.clamp(EPS, 1.0 - EPS);
    let m = 0.5 * (p + q);
    let logit = |x: f32| (x / (1.0 - x)).ln();
    let through = |s: f32, x: f32| {
        if s > EPS && s < 1.0 - EPS {
            0.5 * (logit(x) - logit(m)) * s * (1.0 - s)
        } else {
            0.0
        }
    };
    (through(sa, p), through(sb, q))
}

/// A network's parameters: per layer a row-major `[in × out]` weight and a bias.
#[derive(Clone)]
struct Params {
    w: [Vec<f32>; 3],
    b: [Vec<f32>; 3],
}

impl Params {
    fn zeros(sizes: &[usize; 4]) -> Self {
        Params {
            w: std::array::from_fn(|l| vec![0.0; sizes[l] * sizes[l + 1]]),
            b: std::array::from_fn(|l| vec![0.0; sizes[l + 1]]),
        }
    }
}

/// Activations of a forward pass over `r` rows, kept for the backward pass.
struct Forward {
    z1: Vec<f32>,
    z2: Vec<f32>,
    out: Vec<f32>,
}

impl Forward {
    fn new(r: usize, h: usize) -> Self {
        Forward {
            z1: vec![0.0; r * h],
            z2: vec![0.0; r * h],
            out: vec![0.0; r],
        }
    }
}

/// One `Linear → ReLU` layer: `out = relu(input · w + b)` over `r` rows.
fn dense_relu(input: &[f32], width: usize, w: &[f32], b: &[f32], r: usize, out: &mut [f32]) {
    let h = b.len();
    let out = &mut out[..r * h];
    // Bias first, then accumulate the product onto it.
    for row in out.chunks_mut(h) {
        row.copy_from_slice(b);
    }
    gemm(r, width, h, input, (width, 1), w, (h, 1), 1.0, out, (h, 1));
    for v in out.iter_mut() {
        *v = v.max(0.0);
    }
}

/// The forward pass of `r` rows `x` (`[r × d]`): `z1`, `z2` hold the activations after ReLU,
/// `out` the logits.
fn forward(p: &Params, sizes: &[usize; 4], x: &[f32], r: usize, f: &mut Forward) {
    let [d, h, _, _] = *sizes;
    dense_relu(x, d, &p.w[0], &p.b[0], r, &mut f.z1);
    dense_relu(&f.z1, h, &p.w[1], &p.b[1], r, &mut f.z2);
    for (i, o) in f.out[..r].iter_mut().enumerate() {
        let row = &f.z2[i * h..(i + 1) * h];
        *o = p.b[2][0] + row.iter().zip(&p.w[2]).map(|(a, w)| a * w).sum::<f32>();
    }
}

/// One AdamW update of parameters `theta` with gradient `g`, moments `m` and `v`, at step `t`
/// (from 1): candle's formulas and defaults, β = (0.9, 0.999), ε = 10⁻⁸, weight decay 0.01,
/// decoupled.
pub(crate) fn adamw(theta: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], t: i32, lr: f64) {
    let (b1, b2, eps, wd) = (0.9f64, 0.999f64, 1e-8f64, 0.01f64);
    let scale_m = (1.0 / (1.0 - b1.powi(t))) as f32;
    let scale_v = (1.0 / (1.0 - b2.powi(t))) as f32;
    let decay = (1.0 - lr * wd) as f32;
    let (lr, b1, b2, eps) = (lr as f32, b1 as f32, b2 as f32, eps as f32);
    for (((t, &g), m), v) in theta.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *m = b1 * *m + (1.0 - b1) * g;
        *v = b2 * *v + (1.0 - b2) * g * g;
        let m_hat = *m * scale_m;
        let v_hat = *v * scale_v;
        *t = *t * decay - lr * (m_hat / (v_hat.sqrt() + eps));
    }
}

/// Gradient buffers and AdamW state of one network.
struct Adam {
    grad: Params,
    m: Params,
    v: Params,
    t: i32,
}

impl Adam {
    fn new(sizes: &[usize; 4]) -> Self {
        Adam {
            grad: Params::zeros(sizes),
            m: Params::zeros(sizes),
            v: Params::zeros(sizes),
            t: 0,
        }
    }

    /// One AdamW step ([`adamw`]).
    fn step(&mut self, p: &mut Params, lr: f64) {
        self.t += 1;
        let t = self.t;
        let update = |theta: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32]| {
            adamw(theta, g, m, v, t, lr)
        };
        for l in 0..3 {
            update(
                &mut p.w[l],
                &self.grad.w[l],
                &mut self.m.w[l],
                &mut self.v.w[l],
            );
            update(
                &mut p.b[l],
                &self.grad.b[l],
                &mut self.m.b[l],
                &mut self.v.b[l],
            );
        }
    }
}

/// The backward pass from `dz` (`∂loss/∂logit` per row) into `g`.
#[allow(clippy::too_many_arguments)] // the pass's buffers, kept apart so none is reallocated
fn backward(
    p: &Params,
    sizes: &[usize; 4],
    x: &[f32],
    r: usize,
    f: &Forward,
    dz: &[f32],
    g: &mut Params,
    da: &mut Vec<f32>,
    db: &mut Vec<f32>,
) {
    let [d, h, _, _] = *sizes;
    // Layer 3: dW3 = A2ᵀ dz, db3 = Σ dz, dA2 = dz W3ᵀ, masked by ReLU.
    g.b[2][0] = dz[..r].iter().sum();
    gemm(h, r, 1, &f.z2, (1, h), dz, (1, 1), 0.0, &mut g.w[2], (1, 1));
    da.resize(r * h, 0.0);
    for i in 0..r {
        for j in 0..h {
            let a = f.z2[i * h + j];
            da[i * h + j] = if a > 0.0 { dz[i] * p.w[2][j] } else { 0.0 };
        }
    }
    // Layer 2: dW2 = A1ᵀ dZ2, db2 = Σ dZ2, dA1 = dZ2 W2ᵀ, masked by ReLU.
    gemm(h, r, h, &f.z1, (1, h), da, (h, 1), 0.0, &mut g.w[1], (h, 1));
    col_sums(da, r, h, &mut g.b[1]);
    db.resize(r * h, 0.0);
    gemm(r, h, h, da, (h, 1), &p.w[1], (1, h), 0.0, db, (h, 1));
    for (v, &a) in db.iter_mut().zip(&f.z1) {
        if a <= 0.0 {
            *v = 0.0;
        }
    }
    // Layer 1: dW1 = Xᵀ dZ1, db1 = Σ dZ1.
    gemm(d, r, h, x, (1, d), db, (h, 1), 0.0, &mut g.w[0], (h, 1));
    col_sums(db, r, h, &mut g.b[0]);
}

fn col_sums(m: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    out.iter_mut().for_each(|o| *o = 0.0);
    for row in m[..rows * cols].chunks(cols) {
        for (o, v) in out.iter_mut().zip(row) {
            *o += v;
        }
    }
}

/// The validation loss of a network on every validation pair: the L_one terms of the pairs the
/// labels name (weight 1/(2·|one|) each, before and after) and the L_zero terms (1/|zero|).
fn val_loss(val_logits: &[f32], n: usize, labels: &Labels) -> f32 {
    if n == 0 {
        return f32::INFINITY;
    }
    let (zb, za) = val_logits.split_at(n);
    let w1 = 1.0 / (2.0 * labels.one.len().max(1) as f32);
    let w0 = 1.0 / labels.zero.len().max(1) as f32;
    let mut loss = 0.0f32;
    for &(i, added) in &labels.one {
        let (yb, ya) = if added { (0.0, 1.0) } else { (1.0, 0.0) };
        loss += w1 * (bce(zb[i], yb) + bce(za[i], ya));
    }
    for &i in &labels.zero {
        loss += w0 * js(zb[i], za[i]);
    }
    loss
}

fn to_layers(p: &Params, sizes: &[usize; 4]) -> Result<Vec<(Tensor, Tensor)>, Error> {
    (0..3)
        .map(|l| {
            Ok((
                Tensor::from_vec(p.w[l].clone(), (sizes[l], sizes[l + 1]), &Device::Cpu)?,
                Tensor::from_vec(p.b[l].clone(), sizes[l + 1], &Device::Cpu)?,
            ))
        })
        .collect()
}

/// Trains one classifier for `job` on the group's pairs, keeping the weights of its best
/// validation loss (ReLU networks; [`crate::training::train_stack`] trains the others).
pub fn train_one(
    train: &Pairs,
    val: &Pairs,
    norm: &Normaliser,
    job: &Job,
    cfg: &TrainConfig,
) -> Result<Classifier, Error> {
    let (d, h, n) = (train.width, cfg.hidden, train.len());
    let sizes = [d, h, h, 1];
    let mut rows = norm.apply(&train.before);
    rows.extend(norm.apply(&train.after));
    let mut val_rows = norm.apply(&val.before);
    val_rows.extend(norm.apply(&val.after));
    let nv = val.len();

    // The same stream as a stack of one: initialisation, then mini-batches.
    let mut rng = Rng::seed_from_u64(job.seed);
    let mut p = Params::zeros(&sizes);
    for l in 0..3 {
        p.w[l] = xavier(&mut rng, sizes[l], sizes[l + 1]);
    }
    let (b1, b0) = (cfg.batch_one.max(1), cfg.batch_zero.max(1));
    let r = 2 * b1 + 2 * b0;
    let w1 = if job.train.one.is_empty() { 0.0 } else { 1.0 };
    let w0 = if job.train.zero.is_empty() { 0.0 } else { 1.0 };
    let mut x = vec![0f32; r * d];
    let mut y = vec![0f32; 2 * b1];
    let mut fw = Forward::new(r, h);
    let mut fv = Forward::new(2 * nv, h);
    let mut adam = Adam::new(&sizes);
    let mut dz = vec![0f32; r];
    let (mut da, mut db) = (Vec::new(), Vec::new());
    let mut best: (f32, Option<Params>) = (f32::INFINITY, None);
    let mut idx = vec![0usize; r];
    for step in 0..=cfg.steps {
        if step % cfg.val_every.max(1) == 0 || step == cfg.steps {
            forward(&p, &sizes, &val_rows, 2 * nv, &mut fv);
            let v = val_loss(&fv.out, nv, &job.val);
            if v.is_finite() && v < best.0 {
                best = (v, Some(p.clone()));
            }
        }
        if step == cfg.steps || n == 0 {
            break;
        }
        let one = &job.train.one;
        for s in 0..b1 {
            let (pair, added) = if one.is_empty() {
                (0, false)
            } else {
                one[rng.random_range(0..one.len())]
            };
            idx[s] = pair;
            idx[b1 + s] = n + pair;
            y[s] = if added { 0.0 } else { 1.0 };
            y[b1 + s] = if added { 1.0 } else { 0.0 };
        }
        let zero = &job.train.zero;
        for s in 0..b0 {
            let pair = if zero.is_empty() {
                0
            } else {
                zero[rng.random_range(0..zero.len())]
            };
            idx[2 * b1 + s] = pair;
            idx[2 * b1 + b0 + s] = n + pair;
        }
        for (k, &i) in idx.iter().enumerate() {
            x[k * d..(k + 1) * d].copy_from_slice(&rows[i * d..(i + 1) * d]);
        }
        forward(&p, &sizes, &x, r, &mut fw);
        let z = &fw.out;
        for s in 0..2 * b1 {
            dz[s] = w1 * (sigmoid(z[s]) - y[s]) / (2 * b1) as f32;
        }
        for s in 0..b0 {
            let (ga, gb) = js_grad(z[2 * b1 + s], z[2 * b1 + b0 + s]);
            dz[2 * b1 + s] = w0 * ga / b0 as f32;
            dz[2 * b1 + b0 + s] = w0 * gb / b0 as f32;
        }
        backward(
            &p,
            &sizes,
            &x,
            r,
            &fw,
            &dz,
            &mut adam.grad,
            &mut da,
            &mut db,
        );
        adam.step(&mut p, cfg.lr);
    }
    let (val_loss, snap) = best;
    let kept = snap.unwrap_or(p);
    Ok(Classifier {
        activation: Activation::Relu,
        normaliser: norm.clone(),
        layers: to_layers(&kept, &sizes)?,
        val_loss,
        clouds: None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hand-written gradients against central differences of the loss they claim to
    /// differentiate.
    #[test]
    fn gradients_match_finite_differences() {
        let sizes = [3usize, 4, 4, 1];
        let mut rng = Rng::seed_from_u64(3);
        let mut p = Params::zeros(&sizes);
        for l in 0..3 {
            p.w[l] = xavier(&mut rng, sizes[l], sizes[l + 1]);
            p.b[l] = (0..sizes[l + 1])
                .map(|_| rng.random::<f32>() - 0.5)
                .collect();
        }
        // Two L_one rows (targets 1, 0) and one L_zero pair.
        let x: Vec<f32> = (0..4 * 3).map(|_| rng.random::<f32>()).collect();
        let (b1, b0) = (1usize, 1usize);
        let y = [1.0f32, 0.0];
        let loss = |p: &Params| -> f64 {
            let mut f = Forward::new(4, 4);
            forward(p, &sizes, &x, 4, &mut f);
            let z = &f.out;
            let one = (bce(z[0], y[0]) + bce(z[1], y[1])) as f64 / (2 * b1) as f64;
            one + js(z[2], z[3]) as f64 / b0 as f64
        };
        let mut f = Forward::new(4, 4);
        forward(&p, &sizes, &x, 4, &mut f);
        let z = f.out.clone();
        let (ga, gb) = js_grad(z[2], z[3]);
        let dz = [
            (sigmoid(z[0]) - y[0]) / 2.0,
            (sigmoid(z[1]) - y[1]) / 2.0,
            ga,
            gb,
        ];
        let mut g = Params::zeros(&sizes);
        let (mut da, mut db) = (Vec::new(), Vec::new());
        backward(&p, &sizes, &x, 4, &f, &dz, &mut g, &mut da, &mut db);
        let h = 1e-3f32;
        for l in 0..3 {
            for k in 0..p.w[l].len() {
                let mut plus = p.clone();
                plus.w[l][k] += h;
                let mut minus = p.clone();
                minus.w[l][k] -= h;
                let numeric = (loss(&plus) - loss(&minus)) / (2.0 * h as f64);
                let analytic = g.w[l][k] as f64;
                assert!(
                    (numeric - analytic).abs() < 2e-3 + 2e-2 * numeric.abs(),
                    "w{l}[{k}]: numeric {numeric}, analytic {analytic}"
                );
            }
            for k in 0..p.b[l].len() {
                let mut plus = p.clone();
                plus.b[l][k] += h;
                let mut minus = p.clone();
                minus.b[l][k] -= h;
                let numeric = (loss(&plus) - loss(&minus)) / (2.0 * h as f64);
                let analytic = g.b[l][k] as f64;
                assert!(
                    (numeric - analytic).abs() < 2e-3 + 2e-2 * numeric.abs(),
                    "b{l}[{k}]: numeric {numeric}, analytic {analytic}"
                );
            }
        }
    }
}
