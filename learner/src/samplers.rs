//! Learned samplers (reference §2.9, the Gaussian regressor part): per controller with
//! parameters, an MLP maps the flat features of the step's objects to the mean and log standard
//! deviation of each parameter (normalised to its box), trained by Gaussian negative
//! log-likelihood on the demonstrations' steps. Proposals are drawn from that Gaussian; the
//! planner projects them onto the box and the linear constraints, and refinement backtracks
//! when a step does not reach the operator's expected atoms. The reference's second network,
//! a classifier that rejects proposals, is not built yet.

use crate::classifier::Error;
use crate::pairs::Normaliser;
use crate::training::TrainConfig;
use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use ivntr_compiler::eval::Rng;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use rand::{RngExt, SeedableRng};

/// Log standard deviations are kept in this range (normalised units).
const LOG_STD: (f64, f64) = (-6.0, 1.0);

/// A trained Gaussian sampler of one controller.
#[derive(Clone, Debug)]
pub struct GaussianSampler {
    /// The controller.
    pub controller: usize,
    /// Input normaliser.
    pub normaliser: Normaliser,
    /// Parameter boxes `(lo, hi)`, the output's normalisation.
    pub bounds: Vec<(f64, f64)>,
    /// `(weight [in, out], bias [out])` per layer; the last has `2 · params` outputs.
    pub layers: Vec<(Tensor, Tensor)>,
    /// Final training loss (mean NLL per parameter).
    pub loss: f32,
}

/// The sampler's input: the flat features of the step's objects, concatenated.
pub fn input(state: &State, objects: &[ObjId], out: &mut Vec<f32>) {
    for &o in objects {
        out.extend(state.object(o).iter().map(|&x| x as f32));
    }
}

fn forward(layers: &[(Tensor, Tensor)], x: &Tensor) -> Result<Tensor, Error> {
    let mut h = x.clone();
    for (i, (w, b)) in layers.iter().enumerate() {
        h = h.matmul(w)?.broadcast_add(b)?;
        if i + 1 < layers.len() {
            h = h.relu()?;
        }
    }
    Ok(h)
}

/// One standard normal draw (Box–Muller), from `rng`.
fn normal(rng: &mut Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-12);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl GaussianSampler {
    /// Trains the sampler of `controller` on `(state before, objects, parameters)` steps;
    /// `None` when the controller has no parameters or no steps.
    pub fn train(
        domain: &Domain,
        controller: usize,
        steps: &[(&State, &[ObjId], &[f64])],
        cfg: &TrainConfig,
        seed: u64,
    ) -> Result<Option<Self>, Error> {
        let ctrl = &domain.controllers[controller];
        let p = ctrl.params.len();
        if p == 0 || steps.is_empty() {
            return Ok(None);
        }
        let bounds: Vec<(f64, f64)> = ctrl.params.iter().map(|b| (b.lo, b.hi)).collect();
        let mut x = Vec::new();
        let mut y = Vec::new();
        for (s, objs, params) in steps {
            input(s, objs, &mut x);
            for (v, (lo, hi)) in params.iter().zip(&bounds) {
                let range = if hi > lo { hi - lo } else { 1.0 };
                y.push(((v - lo) / range) as f32);
            }
        }
        let n = steps.len();
        let d = x.len() / n;
        let pseudo = crate::pairs::Pairs {
            width: d,
            before: x.clone(),
            after: x.clone(),
            ..Default::default()
        };
        let normaliser = Normaliser::fit(&pseudo);
        let dev = Device::Cpu;
        let xt = Tensor::from_vec(normaliser.apply(&x), (n, d), &dev)?;
        let yt = Tensor::from_vec(y, (n, p), &dev)?;
        let mut rng = Rng::seed_from_u64(seed);
        let sizes = [d, cfg.hidden, cfg.hidden, 2 * p];
        let mut vars = Vec::new();
        for l in 0..3 {
            let (fi, fo) = (sizes[l], sizes[l + 1]);
            let a = (6.0 / (fi + fo) as f64).sqrt();
            let w: Vec<f32> = (0..fi * fo)
                .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * a) as f32)
                .collect();
            vars.push((
                Var::from_tensor(&Tensor::from_vec(w, (fi, fo), &dev)?)?,
                Var::from_tensor(&Tensor::zeros(fo, DType::F32, &dev)?)?,
            ));
        }
        let mut opt = AdamW::new(
            vars.iter()
                .flat_map(|(w, b)| [w.clone(), b.clone()])
                .collect(),
            ParamsAdamW {
                lr: cfg.lr,
                ..ParamsAdamW::default()
            },
        )?;
        let batch = cfg.batch_zero.max(1).min(n);
        let mut idx = vec![0u32; batch];
        let mut loss = f32::INFINITY;
        for _ in 0..cfg.steps {
            for i in idx.iter_mut() {
                *i = rng.random_range(0..n) as u32;
            }
            let it = Tensor::from_slice(&idx, batch, &dev)?;
            let (xb, yb) = (xt.index_select(&it, 0)?, yt.index_select(&it, 0)?);
            let layers: Vec<(Tensor, Tensor)> = vars
                .iter()
                .map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone()))
                .collect();
            let out = forward(&layers, &xb)?;
            let mu = out.narrow(1, 0, p)?;
            let log_std = out.narrow(1, p, p)?.clamp(LOG_STD.0, LOG_STD.1)?;
            // Gaussian NLL up to a constant: log σ + (y − μ)² / (2σ²).
            let z = ((yb - mu)? / log_std.exp()?)?;
            let nll = (log_std + (z.sqr()? * 0.5)?)?.mean(D::Minus1)?.mean_all()?;
            loss = nll.to_scalar::<f32>()?;
            opt.backward_step(&nll)?;
        }
        let layers = vars
            .iter()
            .map(|(w, b)| Ok((w.as_tensor().copy()?, b.as_tensor().copy()?)))
            .collect::<Result<Vec<_>, Error>>()?;
        Ok(Some(GaussianSampler {
            controller,
            normaliser,
            bounds,
            layers,
            loss,
        }))
    }

    /// A proposal for the step's objects in `state`, in parameter units.
    pub fn propose(
        &self,
        state: &State,
        objects: &[ObjId],
        rng: &mut Rng,
    ) -> Result<Vec<f64>, Error> {
        let mut x = Vec::new();
        input(state, objects, &mut x);
        let d = x.len();
        let xt = Tensor::from_vec(self.normaliser.apply(&x), (1, d), &Device::Cpu)?;
        let out = forward(&self.layers, &xt)?.squeeze(0)?.to_vec1::<f32>()?;
        let p = self.bounds.len();
        Ok((0..p)
            .map(|k| {
                let mu = out[k] as f64;
                let sd = (out[p + k] as f64).clamp(LOG_STD.0, LOG_STD.1).exp();
                let (lo, hi) = self.bounds[k];
                let range = if hi > lo { hi - lo } else { 1.0 };
                lo + range * (mu + sd * normal(rng))
            })
            .collect())
    }
}
