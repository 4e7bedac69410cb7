//! Acceptance classifiers of the learned samplers (reference §2.9, the classifier half): per
//! operator, an MLP over `[features of the operator's objects, parameters scaled to the box]`
//! that says whether those parameters look like a demonstrated use of the operator on those
//! objects. [`crate::samplers::OperatorSampler::propose`] rejects Gaussian draws it refuses.
//!
//! - Positives: the demonstrated steps of the operator's controller, with their parameters.
//! - Negatives (at most [`MAX_NEGATIVES`], a seeded subsample when there are more): for each
//!   such step, every other grounding of the operator's variables in the step's state (types
//!   and distinctness respected) whose grounded add or delete effects are not among the atoms
//!   the step really added or deleted — the same parameters on objects they were not meant
//!   for. An operator without such groundings gets no classifier and accepts every draw.
//! - Training: binary cross-entropy on class-balanced mini-batches (half positives, half
//!   negatives per step), a fifth of each class held out, the weights of the best held-out
//!   loss kept. The reference trains up to 10,000 iterations with early stopping on the
//!   training loss; ours validates.

use crate::classifier::{Activation, Classifier, Error, mlp};
use crate::operators::GroundAtom;
use crate::pairs::Normaliser;
use crate::samplers::{BestWeights, init, input, live, optimiser, split, to_unit};
use crate::selection::tuples;
use crate::training::{TrainConfig, bce};
use candle_core::{Device, Tensor};
use candle_nn::Optimizer;
use ivntr_compiler::eval::Rng;
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use ivntr_planner::LiftedOperator;
use rand::{RngExt, SeedableRng};
use std::collections::BTreeSet;

/// The most negatives kept per operator (the reference's cap).
pub const MAX_NEGATIVES: usize = 100_000;

/// Appends the classifier's row for `features` (of the operator's objects) and `params`.
pub fn row(features: &[f32], params: &[f64], bounds: &[(f64, f64)], out: &mut Vec<f32>) {
    out.extend_from_slice(features);
    out.extend(
        params
            .iter()
            .zip(bounds)
            .map(|(v, b)| to_unit(*v, *b) as f32),
    );
}

/// One demonstrated step with the atoms (over the model's predicates) true before and after.
#[derive(Clone, Copy, Debug)]
pub struct AcceptanceStep<'a> {
    /// The state before the step.
    pub state: &'a State,
    /// The step's objects.
    pub objects: &'a [ObjId],
    /// Its parameters.
    pub params: &'a [f64],
    /// Atoms true before.
    pub before: &'a BTreeSet<GroundAtom>,
    /// Atoms true after.
    pub after: &'a BTreeSet<GroundAtom>,
}

/// Labelled rows for an operator's acceptance classifier.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Examples {
    /// Row width: the objects' features, then one column per parameter.
    pub width: usize,
    /// Positive rows, row-major.
    pub positive: Vec<f32>,
    /// Negative rows, row-major.
    pub negative: Vec<f32>,
}

fn ground(atoms: &[ivntr_compiler::ir::LiftedAtom], g: &[ObjId]) -> Vec<GroundAtom> {
    atoms
        .iter()
        .map(|a| (a.pred, a.args.iter().map(|&v| g[v]).collect()))
        .collect()
}

impl Examples {
    /// The examples of `op` over its controller's demonstrated `steps`.
    pub fn build(
        op: &LiftedOperator,
        bounds: &[(f64, f64)],
        layout: &crate::samplers::InputLayout,
        steps: &[AcceptanceStep],
        seed: u64,
    ) -> Self {
        let types: Vec<TypeId> = op.vars.iter().map(|(_, t)| *t).collect();
        let k = types.len();
        let mut ex = Examples::default();
        let mut negatives: Vec<Vec<f32>> = Vec::new();
        let mut features = Vec::new();
        for s in steps {
            let objects = &s.objects[..k.min(s.objects.len())];
            features.clear();
            input(layout, s.state, objects, &mut features);
            row(&features, s.params, bounds, &mut ex.positive);
            let added: BTreeSet<&GroundAtom> = s.after.difference(s.before).collect();
            let deleted: BTreeSet<&GroundAtom> = s.before.difference(s.after).collect();
            for g in tuples(&types, s.state) {
                if g.as_slice() == objects || op.distinct.iter().any(|&(i, j)| g[i] == g[j]) {
                    continue;
                }
                let explained = ground(&op.add, &g).iter().all(|a| added.contains(a))
                    && ground(&op.del, &g).iter().all(|a| deleted.contains(a));
                if !explained {
                    features.clear();
                    input(layout, s.state, &g, &mut features);
                    let mut r = Vec::new();
                    row(&features, s.params, bounds, &mut r);
                    negatives.push(r);
                }
            }
        }
        ex.width = if steps.is_empty() {
            0
        } else {
            ex.positive.len() / steps.len()
        };
        if negatives.len() > MAX_NEGATIVES {
            // A seeded partial shuffle picks which to keep, in their original order.
            let mut rng = Rng::seed_from_u64(seed);
            let mut idx: Vec<usize> = (0..negatives.len()).collect();
            for i in 0..MAX_NEGATIVES {
                let j = rng.random_range(i..idx.len());
                idx.swap(i, j);
            }
            idx.truncate(MAX_NEGATIVES);
            idx.sort_unstable();
            negatives = idx
                .into_iter()
                .map(|i| std::mem::take(&mut negatives[i]))
                .collect();
        }
        ex.negative = negatives.concat();
        ex
    }

    /// Number of positive rows.
    pub fn positives(&self) -> usize {
        self.positive.len() / self.width.max(1)
    }

    /// Number of negative rows.
    pub fn negatives(&self) -> usize {
        self.negative.len() / self.width.max(1)
    }
}

/// Trains the acceptance classifier on `ex`; `None` without positives or negatives.
pub fn train(ex: &Examples, cfg: &TrainConfig, seed: u64) -> Result<Option<Classifier>, Error> {
    let (np, nn, d) = (ex.positives(), ex.negatives(), ex.width);
    if np == 0 || nn == 0 || d == 0 {
        return Ok(None);
    }
    let normaliser = Normaliser::of_rows(d, [ex.positive.as_slice(), ex.negative.as_slice()]);
    let dev = Device::Cpu;
    let pos = Tensor::from_vec(normaliser.apply(&ex.positive), (np, d), &dev)?;
    let neg = Tensor::from_vec(normaliser.apply(&ex.negative), (nn, d), &dev)?;
    let mut rng = Rng::seed_from_u64(seed);
    let (pos_train, pos_val) = split(np, &mut rng);
    let (neg_train, neg_val) = split(nn, &mut rng);
    let pick = |t: &Tensor, idx: &[usize]| -> Result<Tensor, Error> {
        let it: Vec<u32> = idx.iter().map(|&i| i as u32).collect();
        t.index_select(&Tensor::from_vec(it, idx.len(), &dev)?, 0)
    };
    // Held-out loss: the mean of the two classes' mean BCE, so neither class dominates.
    let held = if pos_val.is_empty() || neg_val.is_empty() {
        None
    } else {
        Some((pick(&pos, &pos_val)?, pick(&neg, &neg_val)?))
    };
    let class_loss = |layers: &[(Tensor, Tensor)], x: &Tensor, y: f32| -> Result<Tensor, Error> {
        // The network `Classifier::predict` evaluates, so training and use cannot drift apart.
        let z = mlp(layers, Activation::Relu, x)?;
        let t = Tensor::full(y, z.dims(), &dev)?;
        bce(&z, &t)?.mean_all()
    };
    let vars = init(&mut rng, &[d, cfg.hidden, cfg.hidden, 1])?;
    let mut opt = optimiser(&vars, cfg.lr)?;
    let half = (cfg.batch_zero / 2).max(1);
    let mut best = BestWeights::new();
    let mut last = f32::INFINITY;
    let (mut ip, mut ineg) = (vec![0usize; half], vec![0usize; half]);
    for step in 0..=cfg.steps {
        if let Some((hp, hn)) = &held
            && (step % cfg.val_every.max(1) == 0 || step == cfg.steps)
        {
            let layers = live(&vars);
            let v = ((class_loss(&layers, hp, 1.0)? + class_loss(&layers, hn, 0.0)?)? * 0.5)?
                .to_scalar::<f32>()?;
            best.offer(v, &vars)?;
        }
        if step == cfg.steps {
            break;
        }
        for i in ip.iter_mut() {
            *i = pos_train[rng.random_range(0..pos_train.len())];
        }
        for i in ineg.iter_mut() {
            *i = neg_train[rng.random_range(0..neg_train.len())];
        }
        let layers = live(&vars);
        let loss = ((class_loss(&layers, &pick(&pos, &ip)?, 1.0)?
            + class_loss(&layers, &pick(&neg, &ineg)?, 0.0)?)?
            * 0.5)?;
        last = loss.to_scalar::<f32>()?;
        opt.backward_step(&loss)?;
    }
    let (val_loss, layers) = best.finish(last, &vars)?;
    Ok(Some(Classifier {
        activation: Activation::Relu,
        normaliser,
        layers,
        val_loss,
        clouds: None,
    }))
}
