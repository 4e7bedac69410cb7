//! The FOSAE baseline's state autoencoder (reference `fosae_policy`, §4.2 of
//! `ivntr-reference.md`; Asai 2019, "Unsupervised grounding of plannable first-order logic
//! representation from images"): latent predicates from attention over objects, whose bits
//! become the global feature of a GNN policy cloned as the GNN baseline is.
//!
//! The encoder has `units` predicate units (PUs). Each PU attends to `arity` objects: per slot,
//! a softmax over the state's objects of a linear score of each object's row, and the slot's
//! value is the rows weighted by it. A predicate network shared by every PU reads its slots'
//! values and outputs `predicates` bits (σ, binarised by a straight-through estimator), so a
//! state becomes `units × predicates` bits. The decoder reconstructs every object's state row
//! (type, raw features, given unary atoms: not the goal's) from the bits alone, objects in task
//! order up to the most objects of any training state; the loss is the mean squared error over
//! the objects a state has. Only the encoder is used after training, and the attention reads
//! any number of objects, so test tasks with more objects than training ones are read as well.
//!
//! Deviations, stated: binarisation is a straight-through σ rather than the Gumbel-softmax
//! with an annealed temperature (no noise: training is deterministic per seed without a second
//! random stream); the decoder reconstructs the graph's node rows (min-max normalised), not
//! images or a flat feature vector; training runs a fixed number of gradient steps on seeded
//! mini-batches, not 20 epochs. Like the reference's variant (its docstring says so), goals
//! are symbolic (the GNN's goal marks), not encoded by the autoencoder.

use super::batch::next_batch;
use super::layers::Linear;
use super::training::adam;
use crate::classifier::Error;
use crate::tensors::{Loaded, Named, WeightsError};
use candle_core::{D, DType, Device, Tensor, Var};
use candle_nn::Optimizer;
use ivntr_compiler::eval::Rng;
use rand::SeedableRng;

/// The sizes an autoencoder is built with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaeSizes {
    /// Width of an object's (node) row, the encoder's input.
    pub input: usize,
    /// How many of its first columns the decoder reconstructs (the state part of the row).
    pub state: usize,
    /// Predicate units.
    pub units: usize,
    /// Objects each unit attends to.
    pub arity: usize,
    /// Bits per unit.
    pub predicates: usize,
    /// Hidden width of the predicate network and of the decoder.
    pub hidden: usize,
    /// Objects the decoder reconstructs (the most of any training state).
    pub max_objects: usize,
}

impl SaeSizes {
    /// Latent bits per state.
    pub fn latent(&self) -> usize {
        self.units * self.predicates
    }
}

/// How the autoencoder is trained.
#[derive(Clone, Debug, PartialEq)]
pub struct SaeConfig {
    /// Predicate units (reference, Blocks: 8).
    pub units: usize,
    /// Bits per unit (reference, Blocks: 8).
    pub predicates: usize,
    /// Objects per unit; `None`: the most arguments of any controller, at most 3 (reference,
    /// Blocks: 3).
    pub arity: Option<usize>,
    /// Hidden width.
    pub hidden: usize,
    /// Gradient steps.
    pub steps: usize,
    /// States per mini-batch.
    pub batch: usize,
    /// Learning rate.
    pub lr: f64,
}

impl Default for SaeConfig {
    fn default() -> Self {
        SaeConfig {
            units: 8,
            predicates: 8,
            arity: None,
            hidden: 64,
            steps: 1000,
            batch: 64,
            lr: 1e-3,
        }
    }
}

/// How the autoencoder's training went.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaeReport {
    /// States trained on.
    pub states: usize,
    /// Gradient steps.
    pub steps: usize,
    /// Reconstruction loss (mean squared error) of the last mini-batch.
    pub loss: f64,
    /// Fraction of latent bits that differ between two states, averaged over pairs of
    /// consecutive training states: 0 means the latents say nothing.
    pub bit_changes: f64,
}

/// A trained (or initial) state autoencoder.
#[derive(Clone)]
pub struct Sae {
    sizes: SaeSizes,
    attend: Linear,
    predicate: [Linear; 2],
    decode: [Linear; 2],
}

/// States padded to one object count, as tensors: rows `[B, N, input]`, an additive mask for
/// the attention `[B, N, 1]` (0 where an object is, −10⁹ where padding is) and a multiplicative
/// one `[B, N, 1]`.
struct Padded {
    rows: Tensor,
    additive: Tensor,
    present: Tensor,
}

impl Padded {
    fn new(states: &[(&[f32], usize)], width: usize, n: usize) -> Result<Self, Error> {
        let dev = Device::Cpu;
        let b = states.len();
        let mut rows = vec![0.0f32; b * n * width];
        let mut present = vec![0.0f32; b * n];
        for (i, (r, objects)) in states.iter().enumerate() {
            let k = (*objects).min(n);
            rows[i * n * width..i * n * width + k * width].copy_from_slice(&r[..k * width]);
            present[i * n..i * n + k].iter_mut().for_each(|p| *p = 1.0);
        }
        let additive: Vec<f32> = present
            .iter()
            .map(|&p| if p > 0.0 { 0.0 } else { -1e9 })
            .collect();
        Ok(Padded {
            rows: Tensor::from_vec(rows, (b, n, width), &dev)?,
            additive: Tensor::from_vec(additive, (b, n, 1), &dev)?,
            present: Tensor::from_vec(present, (b, n, 1), &dev)?,
        })
    }
}

impl Sae {
    /// Seeded initial weights.
    pub fn new(rng: &mut Rng, sizes: SaeSizes) -> Result<Self, Error> {
        let s = sizes;
        Ok(Sae {
            sizes,
            attend: Linear::new(rng, s.input, s.units * s.arity)?,
            predicate: [
                Linear::new(rng, s.arity * s.input, s.hidden)?,
                Linear::new(rng, s.hidden, s.predicates)?,
            ],
            decode: [
                Linear::new(rng, s.latent(), s.hidden)?,
                Linear::new(rng, s.hidden, s.max_objects * s.state)?,
            ],
        })
    }

    /// Its sizes.
    pub fn sizes(&self) -> &SaeSizes {
        &self.sizes
    }

    /// The latents `[B, units × predicates]`, σ and straight-through binarised: the forward
    /// value is the bit, the gradient that of σ.
    fn encode(&self, p: &Padded) -> Result<Tensor, Error> {
        let s = &self.sizes;
        let b = p.rows.dim(0)?;
        // [B, N, U·A] scores, softmax over the objects.
        let scores = self.attend.forward(&p.rows)?.broadcast_add(&p.additive)?;
        let weights = candle_nn::ops::softmax(&scores, 1)?;
        // [B, U·A, input]: each slot's weighted rows.
        let slots = weights.transpose(1, 2)?.contiguous()?.matmul(&p.rows)?;
        let units = slots.reshape((b, s.units, s.arity * s.input))?;
        let h = self.predicate[0].forward(&units)?.relu()?;
        let soft = candle_nn::ops::sigmoid(&self.predicate[1].forward(&h)?)?;
        let hard = soft.ge(0.5)?.to_dtype(DType::F32)?;
        let bits = (&soft + (hard - &soft)?.detach())?;
        bits.reshape((b, s.latent()))
    }

    /// The latent bits of one state, from its graph's normalised node rows (`objects` rows of
    /// `input` floats), any number of objects.
    pub fn latents(&self, node_rows: &[f32], objects: usize) -> Result<Vec<f32>, Error> {
        let p = Padded::new(&[(node_rows, objects)], self.sizes.input, objects.max(1))?;
        self.encode(&p)?.flatten_all()?.to_vec1::<f32>()
    }

    /// Reconstruction loss of a mini-batch of states.
    fn loss(&self, states: &[(&[f32], usize)]) -> Result<Tensor, Error> {
        let s = &self.sizes;
        let p = Padded::new(states, s.input, s.max_objects)?;
        let z = self.encode(&p)?;
        let h = self.decode[0].forward(&z)?.relu()?;
        let out = self.decode[1]
            .forward(&h)?
            .reshape((states.len(), s.max_objects, s.state))?;
        let target = p.rows.narrow(D::Minus1, 0, s.state)?;
        let err = (out - target)?.sqr()?.broadcast_mul(&p.present)?;
        let n = (p.present.sum_all()?.to_scalar::<f32>()? as f64 * s.state as f64).max(1.0);
        err.sum_all()? / n
    }

    fn layers(&self) -> [(&'static str, &Linear); 5] {
        [
            ("sae.attend", &self.attend),
            ("sae.predicate0", &self.predicate[0]),
            ("sae.predicate1", &self.predicate[1]),
            ("sae.decode0", &self.decode[0]),
            ("sae.decode1", &self.decode[1]),
        ]
    }

    /// Every trainable variable.
    pub fn vars(&self) -> Vec<Var> {
        self.layers()
            .iter()
            .flat_map(|(_, l)| l.vars().map(Var::clone))
            .collect()
    }

    /// Its weights, as `sae.attend`, `sae.predicate0/1`, `sae.decode0/1` (`.weight`, `.bias`).
    pub fn push(&self, out: &mut Named) -> Result<(), Error> {
        for (name, l) in self.layers() {
            l.push(name, out)?;
        }
        Ok(())
    }

    /// An autoencoder of `sizes` from a weights file.
    pub fn load(file: &Loaded<'_>, sizes: SaeSizes) -> Result<Self, WeightsError> {
        let s = sizes;
        Ok(Sae {
            sizes,
            attend: Linear::load(file, "sae.attend", s.input, s.units * s.arity)?,
            predicate: [
                Linear::load(file, "sae.predicate0", s.arity * s.input, s.hidden)?,
                Linear::load(file, "sae.predicate1", s.hidden, s.predicates)?,
            ],
            decode: [
                Linear::load(file, "sae.decode0", s.latent(), s.hidden)?,
                Linear::load(file, "sae.decode1", s.hidden, s.max_objects * s.state)?,
            ],
        })
    }
}

/// Trains an autoencoder on `states` (each a graph's normalised node rows and its object
/// count), reconstructing the first `state` columns of each row; `slots` is the most
/// arguments of any controller. Deterministic per seed.
pub fn train(
    states: &[(&[f32], usize)],
    input: usize,
    state: usize,
    slots: usize,
    cfg: &SaeConfig,
    seed: u64,
) -> Result<(Sae, SaeReport), Error> {
    if states.is_empty() {
        return Err(Error::Msg("no states to train the autoencoder on".into()));
    }
    let sizes = SaeSizes {
        input,
        state: state.min(input),
        units: cfg.units.max(1),
        arity: cfg.arity.unwrap_or(slots.clamp(1, 3)).max(1),
        predicates: cfg.predicates.max(1),
        hidden: cfg.hidden.max(1),
        max_objects: states.iter().map(|s| s.1).max().unwrap_or(1).max(1),
    };
    let mut rng = Rng::seed_from_u64(seed ^ 0xF05A_E000);
    let sae = Sae::new(&mut rng, sizes)?;
    let mut opt = adam(sae.vars(), cfg.lr)?;
    let batch = cfg.batch.max(1).min(states.len());
    let mut order: Vec<usize> = Vec::new();
    let mut last = f64::NAN;
    for _ in 0..cfg.steps {
        let picked: Vec<(&[f32], usize)> = next_batch(&mut order, states.len(), batch, &mut rng)
            .into_iter()
            .map(|i| states[i])
            .collect();
        let l = sae.loss(&picked)?;
        last = l.to_scalar::<f32>()? as f64;
        opt.backward_step(&l)?;
    }
    // How much the latents move from one state to the next, a check that they say something.
    let mut changed = 0.0;
    let mut pairs = 0usize;
    let mut previous: Option<Vec<f32>> = None;
    for (rows, objects) in states.iter().take(200) {
        let z = sae.latents(rows, *objects)?;
        if let Some(p) = &previous {
            changed += p.iter().zip(&z).filter(|(a, b)| a != b).count() as f64 / z.len() as f64;
            pairs += 1;
        }
        previous = Some(z);
    }
    let report = SaeReport {
        states: states.len(),
        steps: cfg.steps,
        loss: last,
        bit_changes: if pairs == 0 {
            0.0
        } else {
            changed / pairs as f64
        },
    };
    Ok((sae, report))
}
