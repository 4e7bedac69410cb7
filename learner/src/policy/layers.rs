//! The layers the policy networks are built of, with their weights' names on disk.

use crate::classifier::Error;
use crate::tensors::{Loaded, Named, WeightsError};
use crate::training::xavier;
use candle_core::{DType, Device, Tensor, Var};
use ivntr_compiler::eval::Rng;

fn var(file: &Loaded<'_>, name: String, shape: &[usize]) -> Result<Var, WeightsError> {
    let t = file.take(&name, shape)?;
    Var::from_tensor(&t).map_err(|e| WeightsError::Candle {
        file: file.file().to_string(),
        name,
        source: Box::new(e),
    })
}

fn copy(v: &Var) -> Result<Var, Error> {
    Var::from_tensor(&v.as_tensor().copy()?)
}

/// A linear layer: weight `[in, out]`, bias `[out]`; on disk `{name}.weight`, `{name}.bias`.
#[derive(Clone)]
pub(crate) struct Linear {
    pub(crate) w: Var,
    pub(crate) b: Var,
}

impl Linear {
    /// Seeded Xavier weights, zero bias.
    pub(crate) fn new(rng: &mut Rng, fi: usize, fo: usize) -> Result<Self, Error> {
        let dev = Device::Cpu;
        Ok(Linear {
            w: Var::from_tensor(&Tensor::from_vec(xavier(rng, fi, fo), (fi, fo), &dev)?)?,
            b: Var::from_tensor(&Tensor::zeros(fo, DType::F32, &dev)?)?,
        })
    }
    /// `x · w + b` over the last dimension (any leading dimensions).
    pub(crate) fn forward(&self, x: &Tensor) -> Result<Tensor, Error> {
        x.broadcast_matmul(self.w.as_tensor())?
            .broadcast_add(self.b.as_tensor())
    }
    pub(crate) fn vars(&self) -> [&Var; 2] {
        [&self.w, &self.b]
    }
    pub(crate) fn copy(&self) -> Result<Self, Error> {
        Ok(Linear {
            w: copy(&self.w)?,
            b: copy(&self.b)?,
        })
    }
    pub(crate) fn push(&self, name: &str, out: &mut Named) -> Result<(), Error> {
        out.push_tensor(format!("{name}.weight"), self.w.as_tensor())?;
        out.push_tensor(format!("{name}.bias"), self.b.as_tensor())
    }
    pub(crate) fn load(
        file: &Loaded<'_>,
        name: &str,
        fi: usize,
        fo: usize,
    ) -> Result<Self, WeightsError> {
        Ok(Linear {
            w: var(file, format!("{name}.weight"), &[fi, fo])?,
            b: var(file, format!("{name}.bias"), &[fo])?,
        })
    }
}

/// Layer normalisation over the last dimension, with a gain and a shift; on disk
/// `{name}.gain`, `{name}.shift`. Written out of elementwise operations so that candle
/// differentiates it.
#[derive(Clone)]
pub(crate) struct LayerNorm {
    gain: Var,
    shift: Var,
}

impl LayerNorm {
    pub(crate) fn new(width: usize) -> Result<Self, Error> {
        let dev = Device::Cpu;
        Ok(LayerNorm {
            gain: Var::from_tensor(&Tensor::ones(width, DType::F32, &dev)?)?,
            shift: Var::from_tensor(&Tensor::zeros(width, DType::F32, &dev)?)?,
        })
    }
    pub(crate) fn forward(&self, h: &Tensor) -> Result<Tensor, Error> {
        let last = h.rank() - 1;
        let mean = h.mean_keepdim(last)?;
        let c = h.broadcast_sub(&mean)?;
        let var = c.sqr()?.mean_keepdim(last)?;
        c.broadcast_div(&(var + 1e-5)?.sqrt()?)?
            .broadcast_mul(self.gain.as_tensor())?
            .broadcast_add(self.shift.as_tensor())
    }
    pub(crate) fn vars(&self) -> [&Var; 2] {
        [&self.gain, &self.shift]
    }
    pub(crate) fn copy(&self) -> Result<Self, Error> {
        Ok(LayerNorm {
            gain: copy(&self.gain)?,
            shift: copy(&self.shift)?,
        })
    }
    pub(crate) fn push(&self, name: &str, out: &mut Named) -> Result<(), Error> {
        out.push_tensor(format!("{name}.gain"), self.gain.as_tensor())?;
        out.push_tensor(format!("{name}.shift"), self.shift.as_tensor())
    }
    pub(crate) fn load(file: &Loaded<'_>, name: &str, width: usize) -> Result<Self, WeightsError> {
        Ok(LayerNorm {
            gain: var(file, format!("{name}.gain"), &[width])?,
            shift: var(file, format!("{name}.shift"), &[width])?,
        })
    }
}
