//! Predicate classifiers: small MLPs in candle, trained on the supervision of an effect vector.
//!
//! - Inputs are min-max normalised with statistics of the training rows, stored with the model.
//! - Initialisation is ours and seeded (Xavier-uniform weights, zero biases): candle's own CPU
//!   initialisation cannot be seeded, and the same seed must give the same weights.
//! - L_one is the binary cross-entropy in its stable form `relu(z) − z·y + ln(1 + e^{−|z|})`
//!   (candle's `binary_cross_entropy_with_logit` takes `ln(sigmoid)` and turns NaN once the
//!   classifier saturates), class-balanced by weighting.
//! - L_zero is the Jensen–Shannon divergence between the Bernoulli predictions before and after
//!   a step for groundings that must not change. The reference keeps only the positive-class
//!   term of it (quirk 10); we use the full divergence.
//! - The weights of the best validation epoch are kept (the reference means to, but aliases the
//!   live weights and so returns the last epoch's; quirk 9).

use crate::labels::Supervision;
use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use ivntr_compiler::eval::Rng;
use rand::{RngExt, SeedableRng};

/// Errors from candle.
pub type Error = candle_core::Error;

/// Training settings.
#[derive(Clone, Debug, PartialEq)]
pub struct TrainConfig {
    /// Hidden layer width.
    pub hidden: usize,
    /// Optimiser steps (full batch).
    pub steps: usize,
    /// Validate every this many steps.
    pub val_every: usize,
    /// AdamW learning rate.
    pub lr: f64,
    /// Seed of the initialisation.
    pub seed: u64,
}

impl Default for TrainConfig {
    fn default() -> Self {
        TrainConfig {
            hidden: 32,
            steps: 300,
            val_every: 10,
            lr: 3e-3,
            seed: 0,
        }
    }
}

/// A trained classifier: normaliser and the weights of three linear layers.
#[derive(Clone, Debug)]
pub struct Classifier {
    /// Per-column minimum of the training inputs.
    pub shift: Vec<f32>,
    /// Per-column range of the training inputs (1 where constant).
    pub scale: Vec<f32>,
    /// `(weight [out, in], bias [out])` per layer.
    pub layers: Vec<(Tensor, Tensor)>,
    /// Best validation loss seen.
    pub val_loss: f32,
}

fn xavier(rng: &mut Rng, fan_in: usize, fan_out: usize) -> Vec<f32> {
    let a = (6.0 / (fan_in + fan_out) as f64).sqrt();
    (0..fan_in * fan_out)
        .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * a) as f32)
        .collect()
}

fn forward(layers: &[(Tensor, Tensor)], x: &Tensor) -> Result<Tensor, Error> {
    let mut h = x.clone();
    for (i, (w, b)) in layers.iter().enumerate() {
        h = h.matmul(&w.t()?)?.broadcast_add(b)?;
        if i + 1 < layers.len() {
            h = h.gelu()?;
        }
    }
    h.squeeze(1)
}

/// Stable binary cross-entropy with logits, weighted per row.
fn bce(z: &Tensor, y: &Tensor, w: &Tensor) -> Result<Tensor, Error> {
    let loss = ((z.relu()? - (z * y)?)? + (z.abs()?.neg()?.exp()? + 1.0)?.log()?)?;
    (loss * w)?.sum_all()? / (w.sum_all()?.to_scalar::<f32>()? as f64).max(1e-9)
}

/// Full Bernoulli Jensen–Shannon divergence between sigmoid(za) and sigmoid(zb), averaged.
fn js(za: &Tensor, zb: &Tensor) -> Result<Tensor, Error> {
    let eps = 1e-6;
    let p = candle_nn::ops::sigmoid(za)?.clamp(eps, 1.0 - eps)?;
    let q = candle_nn::ops::sigmoid(zb)?.clamp(eps, 1.0 - eps)?;
    let m = ((&p + &q)? * 0.5)?;
    let kl = |x: &Tensor| -> Result<Tensor, Error> {
        let pos = (x * (x.log()? - m.log()?)?)?;
        let neg = ((x.affine(-1.0, 1.0))?
            * (x.affine(-1.0, 1.0)?.log()? - m.affine(-1.0, 1.0)?.log()?)?)?;
        pos + neg
    };
    ((kl(&p)? + kl(&q)?)? * 0.5)?.mean_all()
}

struct Batch {
    one_x: Option<Tensor>,
    one_y: Option<Tensor>,
    one_w: Option<Tensor>,
    zero_a: Option<Tensor>,
    zero_b: Option<Tensor>,
}

impl Batch {
    fn new(s: &Supervision, shift: &[f32], scale: &[f32], dev: &Device) -> Result<Self, Error> {
        let d = s.width;
        let norm = |rows: &[f32]| -> Vec<f32> {
            rows.chunks(d)
                .flat_map(|r| {
                    r.iter()
                        .zip(shift)
                        .zip(scale)
                        .map(|((x, a), b)| (x - a) / b)
                })
                .collect()
        };
        let tensor = |rows: &[f32]| -> Result<Option<Tensor>, Error> {
            if rows.is_empty() {
                Ok(None)
            } else {
                Tensor::from_vec(norm(rows), (rows.len() / d, d), dev).map(Some)
            }
        };
        let pos = s.one_y.iter().filter(|&&y| y > 0.5).count().max(1) as f32;
        let neg = (s.one_y.len() as f32 - pos).max(1.0);
        let w: Vec<f32> = s
            .one_y
            .iter()
            .map(|&y| if y > 0.5 { 0.5 / pos } else { 0.5 / neg })
            .collect();
        let n = s.one_y.len();
        Ok(Batch {
            one_x: tensor(&s.one_x)?,
            one_y: if n == 0 {
                None
            } else {
                Some(Tensor::from_vec(s.one_y.clone(), n, dev)?)
            },
            one_w: if n == 0 {
                None
            } else {
                Some(Tensor::from_vec(w, n, dev)?)
            },
            zero_a: tensor(&s.zero_before)?,
            zero_b: tensor(&s.zero_after)?,
        })
    }

    fn loss(&self, layers: &[(Tensor, Tensor)]) -> Result<Tensor, Error> {
        let mut total = Tensor::new(0f32, &Device::Cpu)?;
        if let (Some(x), Some(y), Some(w)) = (&self.one_x, &self.one_y, &self.one_w) {
            total = (total + bce(&forward(layers, x)?, y, w)?)?;
        }
        if let (Some(a), Some(b)) = (&self.zero_a, &self.zero_b) {
            total = (total + js(&forward(layers, a)?, &forward(layers, b)?)?)?;
        }
        Ok(total)
    }
}

impl Classifier {
    /// Trains a classifier on `train`, keeping the weights of the best loss on `val`.
    pub fn train(
        train: &Supervision,
        val: &Supervision,
        cfg: &TrainConfig,
    ) -> Result<Classifier, Error> {
        let dev = Device::Cpu;
        let d = train.width;
        // Min-max statistics over every training row.
        let mut lo = vec![f32::INFINITY; d];
        let mut hi = vec![f32::NEG_INFINITY; d];
        for rows in [&train.one_x, &train.zero_before, &train.zero_after] {
            for r in rows.chunks(d) {
                for (j, &x) in r.iter().enumerate() {
                    lo[j] = lo[j].min(x);
                    hi[j] = hi[j].max(x);
                }
            }
        }
        let shift: Vec<f32> = lo
            .iter()
            .map(|&l| if l.is_finite() { l } else { 0.0 })
            .collect();
        let scale: Vec<f32> = lo
            .iter()
            .zip(&hi)
            .map(|(&l, &h)| if h - l > 1e-9 { h - l } else { 1.0 })
            .collect();

        let mut rng = Rng::seed_from_u64(cfg.seed);
        let sizes = [d, cfg.hidden, cfg.hidden, 1];
        let mut vars = Vec::new();
        for k in 0..3 {
            let (fi, fo) = (sizes[k], sizes[k + 1]);
            let w = Var::from_tensor(&Tensor::from_vec(xavier(&mut rng, fi, fo), (fo, fi), &dev)?)?;
            let b = Var::from_tensor(&Tensor::zeros(fo, DType::F32, &dev)?)?;
            vars.push((w, b));
        }
        let params = ParamsAdamW {
            lr: cfg.lr,
            ..ParamsAdamW::default()
        };
        let mut opt = AdamW::new(
            vars.iter()
                .flat_map(|(w, b)| [w.clone(), b.clone()])
                .collect(),
            params,
        )?;
        let tb = Batch::new(train, &shift, &scale, &dev)?;
        let vb = Batch::new(val, &shift, &scale, &dev)?;
        let live = |vars: &[(Var, Var)]| -> Vec<(Tensor, Tensor)> {
            vars.iter()
                .map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone()))
                .collect()
        };
        let mut best: Option<(f32, Vec<(Tensor, Tensor)>)> = None;
        for step in 0..=cfg.steps {
            if step % cfg.val_every.max(1) == 0 || step == cfg.steps {
                let v = vb.loss(&live(&vars))?.to_scalar::<f32>()?;
                if v.is_finite() && best.as_ref().is_none_or(|(b, _)| v < *b) {
                    // A deep copy: the live variables keep changing.
                    let snapshot = vars
                        .iter()
                        .map(|(w, b)| Ok((w.as_tensor().copy()?, b.as_tensor().copy()?)))
                        .collect::<Result<Vec<_>, Error>>()?;
                    best = Some((v, snapshot));
                }
            }
            if step == cfg.steps {
                break;
            }
            let loss = tb.loss(&live(&vars))?;
            opt.backward_step(&loss)?;
        }
        let (val_loss, layers) = best.unwrap_or_else(|| (f32::INFINITY, live(&vars)));
        Ok(Classifier {
            shift,
            scale,
            layers,
            val_loss,
        })
    }

    /// Truth values of rows of `width` floats (logit > 0, i.e. probability > 0.5).
    pub fn predict(&self, rows: &[f32]) -> Result<Vec<bool>, Error> {
        let d = self.shift.len();
        if rows.is_empty() {
            return Ok(Vec::new());
        }
        let norm: Vec<f32> = rows
            .chunks(d)
            .flat_map(|r| {
                r.iter()
                    .zip(&self.shift)
                    .zip(&self.scale)
                    .map(|((x, a), b)| (x - a) / b)
            })
            .collect();
        let x = Tensor::from_vec(norm, (rows.len() / d, d), &Device::Cpu)?;
        Ok(forward(&self.layers, &x)?
            .to_vec1::<f32>()?
            .into_iter()
            .map(|z| z > 0.0)
            .collect())
    }
}
