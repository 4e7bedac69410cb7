//! Learned samplers (reference §2.9): per operator whose controller has parameters, a Gaussian
//! regressor proposes parameters and an acceptance classifier ([`crate::acceptance`]) rejects
//! proposals unlike the demonstrated ones.
//!
//! The regressor is an MLP from the flat features of the step's objects to the mean and log
//! standard deviation of each parameter (normalised to its box), trained by Gaussian negative
//! log-likelihood on the demonstrations' steps. A fifth of the steps are held out and the
//! weights of the best held-out likelihood are kept: trained to the end, the network memorises
//! the training steps with tiny deviations (Satellites' MoveAway reached a training NLL of −2.0
//! where a box-wide spread scores about −0.7), and on a new state its proposals then all land
//! on one blocked spot. The reference trains a fixed 1000 iterations with no validation.
//!
//! Proposing draws up to [`MAX_TRIES`] points and returns the first inside the box that the
//! classifier accepts, else the last draw (as the reference does); the planner then projects it
//! onto the box and linear constraints, and refinement backtracks when a step does not reach
//! the operator's expected atoms.

use crate::classifier::{Classifier, Error};
use crate::ids::IdLayout;
use crate::pairs::Normaliser;
use crate::poses::PoseLayout;
use crate::training::{TrainConfig, xavier};
use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::{AdamW, Optimizer, ParamsAdamW};
use ivntr_compiler::eval::Rng;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use rand::{RngExt, SeedableRng};

/// Log standard deviations are kept in this range (normalised units).
const LOG_STD: (f64, f64) = (-6.0, 1.0);

/// Rejection-sampling tries per proposal (reference `max_rejection_sampling_tries`).
pub const MAX_TRIES: usize = 100;

/// One demonstrated step of a controller: the state before, its objects, its parameters.
pub type SamplerStep<'a> = (&'a State, &'a [ObjId], &'a [f64]);

/// A trained Gaussian regressor of one controller's parameters.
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
    /// Mean NLL per parameter of the kept weights: on the held-out steps when there were
    /// enough steps to hold some out, else on the last training batch.
    pub loss: f32,
    /// The domain's pose and id features, for the input ([`input`]); from the spec, not
    /// stored.
    pub layout: InputLayout,
    /// Per parameter, whether it is read on the circle ([`circular`]); from the box and the
    /// model's ablations, not stored.
    pub turns: Vec<bool>,
}

/// An operator's sampler: the regressor and, when the data gave negatives, the acceptance
/// classifier.
#[derive(Clone, Debug)]
pub struct OperatorSampler {
    /// Proposes parameters.
    pub gaussian: GaussianSampler,
    /// Accepts or rejects `[object features, normalised parameters]` rows.
    pub acceptor: Option<Classifier>,
}

/// The domain's pose and id features: what a sampler's or acceptor's input adds to the raw
/// features of the step's objects.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct InputLayout {
    /// Pose features ([`crate::poses`]).
    pub poses: PoseLayout,
    /// Id features ([`crate::ids`]).
    pub ids: IdLayout,
    /// Cloud features ([`crate::clouds`]): a sampler reads each cloud's centroid.
    pub clouds: crate::clouds::CloudLayout,
}

impl InputLayout {
    /// The layout of `domain`'s types.
    pub fn new(domain: &Domain) -> Self {
        InputLayout {
            poses: PoseLayout::new(domain),
            ids: IdLayout::new(domain),
            clouds: crate::clouds::CloudLayout::new(domain),
        }
    }
}

/// The sampler's input: the flat features of the step's objects (ids read as 0, clouds as
/// their centroids), concatenated,
/// then each object's pose orientations, and for every pair of them in argument order their
/// relative poses ([`crate::poses`]) and id equalities ([`crate::ids`]).
pub fn input(layout: &InputLayout, state: &State, objects: &[ObjId], out: &mut Vec<f32>) {
    let ty = |o: ObjId| state.objects.types[o as usize];
    for &o in objects {
        layout
            .clouds
            .object(&layout.ids, ty(o), state.object(o), out);
    }
    for &o in objects {
        layout.poses.unary(ty(o), state.object(o), out);
    }
    for (i, &a) in objects.iter().enumerate() {
        for &b in &objects[i + 1..] {
            let (fa, fb) = (state.object(a), state.object(b));
            layout.poses.pair(ty(a), fa, ty(b), fb, out);
            layout.ids.pair(ty(a), fa, ty(b), fb, out);
        }
    }
}

/// The width of [`input`] for objects of `types`.
pub fn input_width(domain: &Domain, types: &[TypeId]) -> usize {
    let layout = InputLayout::new(domain);
    let raw: usize = types
        .iter()
        .map(|&t| layout.clouds.flat_width(t, domain.types[t].width))
        .sum();
    let unary: usize = types.iter().map(|&t| layout.poses.unary_width(t)).sum();
    let mut pairs = 0;
    for (i, &a) in types.iter().enumerate() {
        for &b in &types[i + 1..] {
            pairs += layout.poses.pair_width(a, b) + layout.ids.pair_width(a, b);
        }
    }
    raw + unary + pairs
}

/// A parameter's value scaled to its box: `lo ↦ 0`, `hi ↦ 1`.
pub fn to_unit(v: f64, (lo, hi): (f64, f64)) -> f64 {
    (v - lo) / if hi > lo { hi - lo } else { 1.0 }
}

/// The inverse of [`to_unit`].
pub fn from_unit(u: f64, (lo, hi): (f64, f64)) -> f64 {
    lo + u * if hi > lo { hi - lo } else { 1.0 }
}

pub(crate) fn forward(layers: &[(Tensor, Tensor)], x: &Tensor) -> Result<Tensor, Error> {
    let mut h = x.clone();
    for (i, (w, b)) in layers.iter().enumerate() {
        h = h.matmul(w)?.broadcast_add(b)?;
        if i + 1 < layers.len() {
            h = h.relu()?;
        }
    }
    Ok(h)
}

/// Seeded Xavier weights and zero biases for an MLP of the given layer sizes.
pub(crate) fn init(rng: &mut Rng, sizes: &[usize]) -> Result<Vec<(Var, Var)>, Error> {
    let dev = Device::Cpu;
    sizes
        .windows(2)
        .map(|w| {
            let (fi, fo) = (w[0], w[1]);
            Ok((
                Var::from_tensor(&Tensor::from_vec(xavier(rng, fi, fo), (fi, fo), &dev)?)?,
                Var::from_tensor(&Tensor::zeros(fo, DType::F32, &dev)?)?,
            ))
        })
        .collect()
}

/// The live weights of `vars` (shared storage: they change with the variables).
pub(crate) fn live(vars: &[(Var, Var)]) -> Vec<(Tensor, Tensor)> {
    vars.iter()
        .map(|(w, b)| (w.as_tensor().clone(), b.as_tensor().clone()))
        .collect()
}

/// A deep copy of the weights of `vars`.
pub(crate) fn snapshot(vars: &[(Var, Var)]) -> Result<Vec<(Tensor, Tensor)>, Error> {
    vars.iter()
        .map(|(w, b)| Ok((w.as_tensor().copy()?, b.as_tensor().copy()?)))
        .collect()
}

/// The weights of the lowest held-out loss seen so far during a training run.
pub(crate) struct BestWeights {
    loss: f32,
    layers: Option<Vec<(Tensor, Tensor)>>,
}

impl BestWeights {
    pub(crate) fn new() -> Self {
        BestWeights {
            loss: f32::INFINITY,
            layers: None,
        }
    }

    /// Keeps a copy of `vars` when `loss` is finite and the lowest yet.
    pub(crate) fn offer(&mut self, loss: f32, vars: &[(Var, Var)]) -> Result<(), Error> {
        if loss.is_finite() && loss < self.loss {
            *self = BestWeights {
                loss,
                layers: Some(snapshot(vars)?),
            };
        }
        Ok(())
    }

    /// The kept loss and weights; without any (nothing held out), `last` and the final weights.
    pub(crate) fn finish(
        self,
        last: f32,
        vars: &[(Var, Var)],
    ) -> Result<(f32, Vec<(Tensor, Tensor)>), Error> {
        match self.layers {
            Some(layers) => Ok((self.loss, layers)),
            None => Ok((last, snapshot(vars)?)),
        }
    }
}

/// An AdamW optimiser over every weight of `vars`.
pub(crate) fn optimiser(vars: &[(Var, Var)], lr: f64) -> Result<AdamW, Error> {
    AdamW::new(
        vars.iter()
            .flat_map(|(w, b)| [w.clone(), b.clone()])
            .collect(),
        ParamsAdamW {
            lr,
            ..ParamsAdamW::default()
        },
    )
}

/// Indices `0..n` split by a seeded shuffle into (training, held out): a fifth held out, none
/// when `n < 5` (too few to spare).
pub(crate) fn split(n: usize, rng: &mut Rng) -> (Vec<usize>, Vec<usize>) {
    let mut idx: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        idx.swap(i, rng.random_range(0..=i));
    }
    let held = if n < 5 { 0 } else { n / 5 };
    let val = idx.split_off(n - held);
    (idx, val)
}

/// One standard normal draw (Box–Muller), from `rng`.
fn normal(rng: &mut Rng) -> f64 {
    let u1: f64 = rng.random::<f64>().max(1e-12);
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Whether a parameter's box is a full turn (`[-π, π]`, `[0, 2π]`): an angle, whose ends
/// are the same value.
///
/// Its regressor works on the circle: the residual of the mean is wrapped into half a turn
/// and a draw is wrapped back into the box. Read on the line, a direction just past −π is a
/// full box away from one just short of π, so the Gaussian's mean falls between the two
/// clusters and its spread covers the box. On Climb-Transport (development seed 0) 15% of the
/// demonstrated HandViewObject azimuths lie within 0.64 rad of ±π (the targets face the map's
/// centre, so many face west), and the rehearsal's proposals missed the view there: it counted
/// the set of the pool's best oracle matches (46 of 50 test tasks solved) stuck on 5 of the 10
/// larger tasks on the line and on 1 on the circle (docs/deviations.md).
pub fn circular((lo, hi): (f64, f64)) -> bool {
    ((hi - lo) - std::f64::consts::TAU).abs() < 1e-9
}

/// Per parameter of `bounds`, whether a regressor reads it on the circle: full-turn ones, when
/// `angles`.
pub fn turns(bounds: &[(f64, f64)], angles: bool) -> Vec<bool> {
    bounds.iter().map(|&b| angles && circular(b)).collect()
}

/// Mean Gaussian NLL per parameter, up to a constant: `log σ + (y − μ)² / (2σ²)`, with the
/// residual `y − μ` of a circular parameter ([`circular`]; `turns` is 1 there, 0 elsewhere, in
/// box units where a turn is 1) wrapped into half a turn.
fn nll(out: &Tensor, y: &Tensor, p: usize, turns: &Tensor) -> Result<Tensor, Error> {
    let mu = out.narrow(1, 0, p)?;
    let log_std = out.narrow(1, p, p)?.clamp(LOG_STD.0, LOG_STD.1)?;
    let r = (y - mu)?;
    // The whole turns to take off: constant for the gradient (rounding has none).
    let whole = r.round()?.broadcast_mul(turns)?.detach();
    let z = ((r - whole)? / log_std.exp()?)?;
    (log_std + (z.sqr()? * 0.5)?)?.mean(D::Minus1)?.mean_all()
}

impl GaussianSampler {
    /// Trains the regressor of `controller` on its demonstrated steps; `None` when the
    /// controller has no parameters or no steps. Full-turn parameters are read on the circle
    /// when `angles` (ablated: [`crate::ablation::Ablation::Circular`]).
    pub fn train(
        domain: &Domain,
        controller: usize,
        steps: &[SamplerStep],
        cfg: &TrainConfig,
        seed: u64,
        angles: bool,
    ) -> Result<Option<Self>, Error> {
        let ctrl = &domain.controllers[controller];
        let p = ctrl.params.len();
        if p == 0 || steps.is_empty() {
            return Ok(None);
        }
        let bounds: Vec<(f64, f64)> = ctrl.params.iter().map(|b| (b.lo, b.hi)).collect();
        let layout = InputLayout::new(domain);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for (s, objs, params) in steps {
            input(&layout, s, objs, &mut x);
            y.extend(
                params
                    .iter()
                    .zip(&bounds)
                    .map(|(v, b)| to_unit(*v, *b) as f32),
            );
        }
        let n = steps.len();
        let d = x.len() / n;
        let normaliser = Normaliser::of_rows(d, [x.as_slice()]);
        let dev = Device::Cpu;
        let xt = Tensor::from_vec(normaliser.apply(&x), (n, d), &dev)?;
        let yt = Tensor::from_vec(y, (n, p), &dev)?;
        let mut rng = Rng::seed_from_u64(seed);
        let (train, val) = split(n, &mut rng);
        let rows = |idx: &[usize]| -> Result<(Tensor, Tensor), Error> {
            let it: Vec<u32> = idx.iter().map(|&i| i as u32).collect();
            let it = Tensor::from_vec(it, idx.len(), &dev)?;
            Ok((xt.index_select(&it, 0)?, yt.index_select(&it, 0)?))
        };
        let held = if val.is_empty() {
            None
        } else {
            Some(rows(&val)?)
        };
        let turns = turns(&bounds, angles);
        let mask: Vec<f32> = turns.iter().map(|&t| t as u8 as f32).collect();
        let mask = Tensor::from_vec(mask, (1, p), &dev)?;
        let vars = init(&mut rng, &[d, cfg.hidden, cfg.hidden, 2 * p])?;
        let mut opt = optimiser(&vars, cfg.lr)?;
        let batch = cfg.batch_zero.max(1).min(train.len());
        let mut idx = vec![0usize; batch];
        let mut best = BestWeights::new();
        let mut last = f32::INFINITY;
        for step in 0..=cfg.steps {
            if let Some((hx, hy)) = &held
                && (step % cfg.val_every.max(1) == 0 || step == cfg.steps)
            {
                let v = nll(&forward(&live(&vars), hx)?, hy, p, &mask)?.to_scalar::<f32>()?;
                best.offer(v, &vars)?;
            }
            if step == cfg.steps {
                break;
            }
            for i in idx.iter_mut() {
                *i = train[rng.random_range(0..train.len())];
            }
            let (xb, yb) = rows(&idx)?;
            let loss = nll(&forward(&live(&vars), &xb)?, &yb, p, &mask)?;
            last = loss.to_scalar::<f32>()?;
            opt.backward_step(&loss)?;
        }
        let (loss, layers) = best.finish(last, &vars)?;
        Ok(Some(GaussianSampler {
            controller,
            normaliser,
            bounds,
            layers,
            loss,
            layout,
            turns,
        }))
    }

    /// `k` independent proposals for the step's objects in `state`, in parameter units.
    pub fn draw(
        &self,
        state: &State,
        objects: &[ObjId],
        k: usize,
        rng: &mut Rng,
    ) -> Result<Vec<Vec<f64>>, Error> {
        let mut x = Vec::new();
        input(&self.layout, state, objects, &mut x);
        let d = x.len();
        let xt = Tensor::from_vec(self.normaliser.apply(&x), (1, d), &Device::Cpu)?;
        let out = forward(&self.layers, &xt)?.squeeze(0)?.to_vec1::<f32>()?;
        let p = self.bounds.len();
        Ok((0..k)
            .map(|_| {
                (0..p)
                    .map(|j| {
                        let mu = out[j] as f64;
                        let sd = (out[p + j] as f64).clamp(LOG_STD.0, LOG_STD.1).exp();
                        let u = mu + sd * normal(rng);
                        let u = if self.turns.get(j) == Some(&true) {
                            u.rem_euclid(1.0)
                        } else {
                            u
                        };
                        from_unit(u, self.bounds[j])
                    })
                    .collect()
            })
            .collect())
    }
}

impl OperatorSampler {
    /// A proposal for the step's objects in `state`: the first of up to [`MAX_TRIES`] draws
    /// that lies in the box and that the acceptor, if there is one, accepts; else the last draw.
    pub fn propose(
        &self,
        state: &State,
        objects: &[ObjId],
        rng: &mut Rng,
    ) -> Result<Vec<f64>, Error> {
        let mut draws = self.gaussian.draw(state, objects, MAX_TRIES, rng)?;
        let bounds = &self.gaussian.bounds;
        let accepted = match &self.acceptor {
            None => vec![true; draws.len()],
            Some(acceptor) => {
                let mut features = Vec::new();
                input(&self.gaussian.layout, state, objects, &mut features);
                let mut rows = Vec::with_capacity(draws.len() * (features.len() + bounds.len()));
                for d in &draws {
                    crate::acceptance::row(&features, d, bounds, &mut rows);
                }
                acceptor.predict(&rows)?
            }
        };
        let inside = |d: &[f64]| {
            d.iter()
                .zip(bounds)
                .all(|(v, (lo, hi))| *v >= *lo && *v <= *hi)
        };
        let pick = (0..draws.len())
            .find(|&i| accepted[i] && inside(&draws[i]))
            .unwrap_or(draws.len() - 1);
        Ok(draws.swap_remove(pick))
    }
}
