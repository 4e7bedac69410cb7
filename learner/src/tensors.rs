//! Named f32 tensors in safetensors files: what the pool, the model and invention checkpoints
//! store their networks as. A network under prefix `P` is `P.l{l}.weight` (`[in, out]`) and
//! `P.l{l}.bias` (`[out]`) per layer, and its input normaliser `P.shift`, `P.scale` (`[width]`).
//! Names are sorted before writing, so the bytes depend only on the tensors.

use crate::classifier::{Activation, Classifier, Error};
use crate::pairs::Normaliser;
use candle_core::{Device, Tensor};
use safetensors::tensor::{Dtype, TensorView};
use std::collections::HashMap;

/// Tensors to write: name, shape, little-endian f32 bytes.
#[derive(Default)]
pub struct Named(Vec<(String, Vec<usize>, Vec<u8>)>);

fn le(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

impl Named {
    /// A vector.
    pub fn push_vec(&mut self, name: String, v: &[f32]) {
        self.0.push((name, vec![v.len()], le(v)));
    }

    /// A tensor, as f32.
    pub fn push_tensor(&mut self, name: String, t: &Tensor) -> Result<(), Error> {
        let data = t.flatten_all()?.to_vec1::<f32>()?;
        self.0.push((name, t.dims().to_vec(), le(&data)));
        Ok(())
    }

    /// A network's layers and normaliser under `prefix`.
    pub fn push_network(
        &mut self,
        prefix: &str,
        layers: &[(Tensor, Tensor)],
        normaliser: &Normaliser,
    ) -> Result<(), Error> {
        for (l, (w, b)) in layers.iter().enumerate() {
            self.push_tensor(format!("{prefix}.l{l}.weight"), w)?;
            self.push_tensor(format!("{prefix}.l{l}.bias"), b)?;
        }
        self.push_vec(format!("{prefix}.shift"), &normaliser.shift);
        self.push_vec(format!("{prefix}.scale"), &normaliser.scale);
        Ok(())
    }

    /// A classifier: its network under `prefix` and, when it reads clouds, its point-cloud
    /// encoder under `{prefix}.pn` (the point MLP's layers, and the raw inputs' normaliser).
    pub fn push_classifier(&mut self, prefix: &str, c: &Classifier) -> Result<(), Error> {
        self.push_network(prefix, &c.layers, &c.normaliser)?;
        if let Some(e) = &c.clouds {
            self.push_network(&format!("{prefix}.pn"), &e.layers()?, &e.normaliser)?;
        }
        Ok(())
    }

    /// The safetensors bytes, names sorted.
    pub fn serialize(mut self) -> Result<Vec<u8>, Error> {
        self.0.sort_by(|a, b| a.0.cmp(&b.0));
        let views = self
            .0
            .iter()
            .map(|(n, shape, data)| {
                TensorView::new(Dtype::F32, shape.clone(), data)
                    .map(|v| (n.clone(), v))
                    .map_err(|e| Error::Msg(format!("safetensors: {e}")))
            })
            .collect::<Result<Vec<_>, Error>>()?;
        safetensors::serialize(views, None).map_err(|e| Error::Msg(format!("safetensors: {e}")))
    }
}

/// Why a weights file cannot be read: each variant names the file and the tensor.
#[derive(Debug, thiserror::Error)]
pub enum WeightsError {
    /// Not a safetensors file.
    #[error("{file} is corrupt: {message}")]
    Corrupt {
        /// The file.
        file: String,
        /// The parser's message.
        message: String,
    },
    /// A tensor of another dtype than f32.
    #[error("{file}: `{name}` is {dtype}, not F32")]
    Dtype {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
        /// Its dtype.
        dtype: String,
    },
    /// A tensor of rank 0 or above 2, or too large.
    #[error("{file}: `{name}` has shape {shape:?} (rank 1 or 2, at most {MAX_ELEMENTS} elements)")]
    Rank {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
        /// Its shape.
        shape: Vec<usize>,
    },
    /// A tensor the manifest names that the file lacks.
    #[error("{file}: no tensor `{name}`")]
    Missing {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
    },
    /// A tensor of another shape than the manifest says.
    #[error("{file}: `{name}` has shape {found:?}, the manifest says {expected:?}")]
    Shape {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
        /// Its shape in the file.
        found: Vec<usize>,
        /// The shape the manifest implies.
        expected: Vec<usize>,
    },
    /// A NaN or infinite weight.
    #[error("{file}: `{name}` holds a non-finite value")]
    NonFinite {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
    },
    /// A normaliser scale of zero (it divides).
    #[error("{file}: `{name}` has a zero entry")]
    ZeroScale {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
    },
    /// A hidden width out of range.
    #[error("{file}: `{prefix}` has hidden width {hidden} (1 to {MAX_HIDDEN})")]
    Hidden {
        /// The file.
        file: String,
        /// The network's prefix.
        prefix: String,
        /// The width the manifest declares.
        hidden: usize,
    },
    /// candle refused the tensor.
    #[error("{file}: `{name}`: {source}")]
    Candle {
        /// The file.
        file: String,
        /// The tensor.
        name: String,
        /// candle's error (boxed: it is large, and this is the rare path).
        source: Box<Error>,
    },
}

/// Tensors read from a file named `file` (for messages).
pub struct Loaded<'f> {
    tensors: HashMap<String, Tensor>,
    file: &'f str,
}

impl<'f> Loaded<'f> {
    /// Parses safetensors bytes; a corrupt file is an error naming `file`. Every tensor must be
    /// f32 of rank 1 or 2 with at most [`MAX_ELEMENTS`] elements, as ivntr writes them: the
    /// header is checked here, before candle sees it (candle computes strides unchecked and
    /// panicked on a zero-sized tensor with huge dimensions, found by fuzzing).
    pub fn parse(bytes: &[u8], file: &'f str) -> Result<Self, WeightsError> {
        let st =
            safetensors::SafeTensors::deserialize(bytes).map_err(|e| WeightsError::Corrupt {
                file: file.to_string(),
                message: e.to_string(),
            })?;
        let mut tensors = HashMap::new();
        for (name, view) in st.tensors() {
            let shape = view.shape().to_vec();
            if view.dtype() != Dtype::F32 {
                return Err(WeightsError::Dtype {
                    file: file.to_string(),
                    name,
                    dtype: format!("{:?}", view.dtype()),
                });
            }
            let elements = shape
                .iter()
                .try_fold(1usize, |a, &d| a.checked_mul(d))
                .filter(|&n| n <= MAX_ELEMENTS);
            if shape.is_empty() || shape.len() > 2 || elements.is_none() {
                return Err(WeightsError::Rank {
                    file: file.to_string(),
                    name,
                    shape,
                });
            }
            let data: Vec<f32> = view
                .data()
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect();
            let t = Tensor::from_vec(data, shape.as_slice(), &Device::Cpu).map_err(|source| {
                WeightsError::Candle {
                    file: file.to_string(),
                    name: name.clone(),
                    source: Box::new(source),
                }
            })?;
            tensors.insert(name, t);
        }
        Ok(Loaded { tensors, file })
    }

    /// The file's name, as errors print it.
    pub fn file(&self) -> &str {
        self.file
    }

    fn candle(&self, name: &str) -> impl Fn(Error) -> WeightsError {
        let (file, name) = (self.file.to_string(), name.to_string());
        move |source| WeightsError::Candle {
            file: file.clone(),
            name: name.clone(),
            source: Box::new(source),
        }
    }

    /// The tensor `name`, which must have `shape`, as f32.
    pub fn take(&self, name: &str, shape: &[usize]) -> Result<Tensor, WeightsError> {
        let file = self.file.to_string();
        let t = self
            .tensors
            .get(name)
            .ok_or_else(|| WeightsError::Missing {
                file: file.clone(),
                name: name.to_string(),
            })?;
        if t.dims() != shape {
            return Err(WeightsError::Shape {
                file,
                name: name.to_string(),
                found: t.dims().to_vec(),
                expected: shape.to_vec(),
            });
        }
        let t = t
            .to_dtype(candle_core::DType::F32)
            .map_err(self.candle(name))?;
        let finite = t
            .flatten_all()
            .and_then(|f| f.to_vec1::<f32>())
            .map_err(self.candle(name))?
            .iter()
            .all(|x| x.is_finite());
        if !finite {
            return Err(WeightsError::NonFinite {
                file,
                name: name.to_string(),
            });
        }
        Ok(t)
    }

    /// The vector `name` of length `n`.
    pub fn vector(&self, name: &str, n: usize) -> Result<Vec<f32>, WeightsError> {
        self.take(name, &[n])?
            .to_vec1::<f32>()
            .map_err(self.candle(name))
    }

    /// A network under `prefix` with layer widths `sizes` (input first) and its normaliser.
    pub fn network(
        &self,
        prefix: &str,
        sizes: &[usize],
    ) -> Result<(Vec<(Tensor, Tensor)>, Normaliser), WeightsError> {
        let layers = (0..sizes.len().saturating_sub(1))
            .map(|l| {
                Ok((
                    self.take(&format!("{prefix}.l{l}.weight"), &[sizes[l], sizes[l + 1]])?,
                    self.take(&format!("{prefix}.l{l}.bias"), &[sizes[l + 1]])?,
                ))
            })
            .collect::<Result<Vec<_>, WeightsError>>()?;
        let w = sizes.first().copied().unwrap_or(0);
        let shift = self.vector(&format!("{prefix}.shift"), w)?;
        let scale = self.vector(&format!("{prefix}.scale"), w)?;
        if scale.contains(&0.0) {
            return Err(WeightsError::ZeroScale {
                file: self.file.to_string(),
                name: format!("{prefix}.scale"),
            });
        }
        Ok((
            layers,
            Normaliser {
                shift,
                scale,
                clamp: true,
            },
        ))
    }

    /// A classifier `Linear(width, hidden) → ReLU → Linear(hidden, hidden) → ReLU →
    /// Linear(hidden, 1)` under `prefix`.
    pub fn classifier(
        &self,
        prefix: &str,
        width: usize,
        hidden: usize,
        val_loss: f32,
    ) -> Result<Classifier, WeightsError> {
        if hidden == 0 || hidden > MAX_HIDDEN {
            return Err(WeightsError::Hidden {
                file: self.file.to_string(),
                prefix: prefix.to_string(),
                hidden,
            });
        }
        let (layers, normaliser) = self.network(prefix, &[width, hidden, hidden, 1])?;
        Ok(Classifier {
            activation: Activation::Relu,
            normaliser,
            layers,
            val_loss,
            clouds: None,
        })
    }
}

impl Loaded<'_> {
    /// A classifier under `prefix` whose raw inputs have the point sets of `shape`: with none,
    /// [`Loaded::classifier`] of `shape.width()`; with some, its point-cloud encoder from
    /// `{prefix}.pn` in front of a classifier of the encoder's output width.
    pub fn classifier_of(
        &self,
        prefix: &str,
        shape: crate::clouds::CloudShape,
        hidden: usize,
        val_loss: f32,
    ) -> Result<Classifier, WeightsError> {
        use crate::pointnet::{POINT_FEATURES, POINT_HIDDEN, PointEncoder};
        if shape.is_empty() {
            return self.classifier(prefix, shape.width(), hidden, val_loss);
        }
        let pn = format!("{prefix}.pn");
        let sizes = [shape.channels, POINT_HIDDEN, POINT_FEATURES];
        let layers = (0..2)
            .map(|l| {
                Ok((
                    self.take(&format!("{pn}.l{l}.weight"), &[sizes[l], sizes[l + 1]])?,
                    self.take(&format!("{pn}.l{l}.bias"), &[sizes[l + 1]])?,
                ))
            })
            .collect::<Result<Vec<_>, WeightsError>>()?;
        let shift = self.vector(&format!("{pn}.shift"), shape.width())?;
        let scale = self.vector(&format!("{pn}.scale"), shape.width())?;
        if scale.contains(&0.0) {
            return Err(WeightsError::ZeroScale {
                file: self.file.to_string(),
                name: format!("{pn}.scale"),
            });
        }
        let normaliser = Normaliser {
            shift,
            scale,
            clamp: true,
        };
        let encoder =
            PointEncoder::from_layers(shape, normaliser, &layers).map_err(self.candle(&pn))?;
        let mut c = self.classifier(prefix, encoder.out_width(), hidden, val_loss)?;
        c.clouds = Some(std::sync::Arc::new(encoder));
        Ok(c)
    }
}

/// The most elements a tensor of a file may have (64 Mi floats, far above any network here).
pub const MAX_ELEMENTS: usize = 1 << 26;

/// The widest hidden layer a file may declare: far above any we train, and small enough that a
/// hostile manifest cannot make the loader allocate gigabytes for one layer.
pub const MAX_HIDDEN: usize = 4096;
