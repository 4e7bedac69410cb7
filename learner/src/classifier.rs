//! A trained predicate classifier: the group's input normaliser and an MLP's weights.
//!
//! The network is `Linear(d, h) → ReLU → Linear(h, h) → ReLU → Linear(h, 1)`; its logit is
//! positive exactly when the predicate holds (probability > 0.5). The reference uses GELU (and
//! batch norm); candle's CPU GELU evaluates a scalar `tanh` per element and made a training
//! step 4–5× slower than ReLU (`ivntr bench training`), for no accuracy we could measure. Weights are stored `[in, out]`
//! so that a layer is `x · W + b`.

use crate::pairs::Normaliser;
use candle_core::{Device, Tensor};

/// Errors from candle.
pub type Error = candle_core::Error;

/// The hidden layers' activation; on disk `relu` or `gelu`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Activation {
    /// `max(0, x)`: the default.
    #[default]
    Relu,
    /// The reference's GELU (tanh approximation); kept for the training benchmark.
    Gelu,
}

/// A trained classifier.
#[derive(Clone, Debug)]
pub struct Classifier {
    /// The hidden layers' activation.
    pub activation: Activation,
    /// The normaliser of its group's training inputs.
    pub normaliser: Normaliser,
    /// `(weight [in, out], bias [out])` per layer.
    pub layers: Vec<(Tensor, Tensor)>,
    /// Best validation loss seen during training (the weights are that epoch's).
    pub val_loss: f32,
    /// The point-cloud encoder its inputs go through first, for a group whose types carry
    /// clouds ([`crate::pointnet`]); `normaliser` and `layers` then read its output. Shared by
    /// the group's classifiers.
    pub clouds: Option<std::sync::Arc<crate::pointnet::PointEncoder>>,
}

/// The MLP on rows `x` of shape `[.., n, d]` with layers whose leading dimensions match.
pub(crate) fn mlp(
    layers: &[(Tensor, Tensor)],
    activation: Activation,
    x: &Tensor,
) -> Result<Tensor, Error> {
    let mut h = x.clone();
    for (i, (w, b)) in layers.iter().enumerate() {
        h = h.matmul(w)?.broadcast_add(b)?;
        if i + 1 < layers.len() {
            h = match activation {
                Activation::Relu => h.relu()?,
                Activation::Gelu => h.gelu()?,
            };
        }
    }
    h.squeeze(h.rank() - 1)
}

impl Classifier {
    /// Input width (of the raw inputs, when a point-cloud encoder comes first).
    pub fn width(&self) -> usize {
        match &self.clouds {
            Some(e) => e.width(),
            None => self.normaliser.shift.len(),
        }
    }

    /// This classifier, trained on the first columns of its inputs, made to read rows of
    /// `normaliser`'s width: the first layer's weights on the columns it never saw are zero,
    /// so its outputs on the wider rows are exactly its outputs on their prefixes.
    pub fn widened(self, normaliser: &Normaliser) -> Result<Classifier, Error> {
        let mut layers = self.layers;
        if let Some((w, _)) = layers.first_mut() {
            let (k, h) = w.dims2()?;
            let d = normaliser.shift.len();
            if d > k {
                let zeros = Tensor::zeros((d - k, h), w.dtype(), w.device())?;
                *w = Tensor::cat(&[&*w, &zeros], 0)?;
            }
        }
        Ok(Classifier {
            layers,
            normaliser: normaliser.clone(),
            ..self
        })
    }

    /// Hidden width.
    pub fn hidden(&self) -> usize {
        self.layers.first().map_or(0, |(w, _)| w.dims()[1])
    }

    /// Logits of rows of [`Classifier::width`] floats.
    pub fn logits(&self, rows: &[f32]) -> Result<Vec<f32>, Error> {
        let embedded;
        let rows = match &self.clouds {
            Some(e) => {
                embedded = e.embed(rows)?;
                embedded.as_slice()
            }
            None => rows,
        };
        let d = self.normaliser.shift.len();
        if rows.is_empty() || d == 0 {
            return Ok(Vec::new());
        }
        // Large inputs go through in chunks to bound the activations' memory.
        let mut out = Vec::with_capacity(rows.len() / d);
        for chunk in rows.chunks(d * 16_384) {
            let x = Tensor::from_vec(
                self.normaliser.apply(chunk),
                (chunk.len() / d, d),
                &Device::Cpu,
            )?;
            out.extend(mlp(&self.layers, self.activation, &x)?.to_vec1::<f32>()?);
        }
        Ok(out)
    }

    /// Truth values of rows (logit > 0).
    pub fn predict(&self, rows: &[f32]) -> Result<Vec<bool>, Error> {
        Ok(self.logits(rows)?.into_iter().map(|z| z > 0.0).collect())
    }
}
