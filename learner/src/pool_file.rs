//! The pool on disk: a JSON manifest (schema `ivntr.pool/2`) and the base classifiers' weights
//! as safetensors. Both are encoded to bytes here; the caller writes them atomically.
//!
//! Tensor names: `B{k}.shift`, `B{k}.scale` (the normaliser, `[width]`), and per layer `l`
//! `B{k}.l{l}.weight` (`[in, out]`) and `B{k}.l{l}.bias` (`[out]`), f32 little-endian.

use crate::classifier::Error;
use crate::labels::{Effect, Encoder};
use crate::pool::Pool;
use crate::variants::Quantifier;
use ivntr_compiler::ir::Domain;
use safetensors::tensor::{Dtype, TensorView};
use serde_json::{Value, json};

/// Schema tag of the manifest.
pub const SCHEMA: &str = "ivntr.pool/2";

/// Facts about the run recorded in the manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// Seed of the split, the search and the training.
    pub seed: u64,
    /// Demonstrations used.
    pub demos: usize,
    /// Transitions used.
    pub transitions: usize,
}

/// `none`, `add` or `delete`.
pub fn effect_name(e: Effect) -> &'static str {
    match e {
        Effect::None => "none",
        Effect::Add => "add",
        Effect::Del => "delete",
    }
}

/// The manifest of a pool. It holds no timings, so the same inputs and seed give the same
/// bytes; [`with_timings`] adds them for a report.
pub fn manifest(domain: &Domain, pool: &Pool, info: &RunInfo) -> Value {
    let ty = |t: &usize| domain.types[*t].name.clone();
    let effects = |v: &[Effect]| -> Value {
        let mut m = serde_json::Map::new();
        for (c, e) in domain.controllers.iter().zip(v) {
            m.insert(c.name.clone(), json!(effect_name(*e)));
        }
        Value::Object(m)
    };
    let bases: Vec<Value> = pool
        .bases
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let enc = Encoder::new(domain, &b.group);
            let n = b.classifier.layers.len();
            json!({
                "name": format!("B{}", k + 1),
                "types": b.group.types.iter().map(ty).collect::<Vec<_>>(),
                "binding": b.group.binding,
                "effects": effects(&b.vector),
                "val_loss": b.classifier.val_loss,
                "input_width": b.classifier.width(),
                "hidden": b.classifier.hidden(),
                "activation": match b.classifier.activation {
                    crate::classifier::Activation::Relu => "relu",
                    crate::classifier::Activation::Gelu => "gelu",
                },
                "differences": enc.differences,
                "tensors": (0..n).flat_map(|l| [format!("B{}.l{l}.weight", k + 1), format!("B{}.l{l}.bias", k + 1)])
                    .chain([format!("B{}.shift", k + 1), format!("B{}.scale", k + 1)])
                    .collect::<Vec<_>>(),
            })
        })
        .collect();
    let candidates: Vec<Value> = pool
        .predicates
        .iter()
        .map(|p| {
            let base = &pool.bases[p.base];
            let q = |q: Option<Quantifier>| match q {
                Some(Quantifier::Forall) => json!("forall"),
                Some(Quantifier::Exists) => json!("exists"),
                None => Value::Null,
            };
            json!({
                "name": p.name,
                "types": p.types.iter().map(ty).collect::<Vec<_>>(),
                "binding": p.binding,
                "base": format!("B{}", p.base + 1),
                "formula": p.form.describe(&format!("B{}", p.base + 1), base.group.types.len()),
                "negated": p.form.negated,
                "quantified": p.form.quantified.iter().take(base.group.types.len()).map(|x| q(*x)).collect::<Vec<_>>(),
                "effects": effects(&p.vector),
                "guidance": p.guidance,
                "val_loss": base.classifier.val_loss,
                "agreement": p.agreement.as_ref().map(|a| json!({
                    "predicate": a.predicate,
                    "args": a.order,
                    "fraction": a.fraction,
                })),
            })
        })
        .collect();
    let groups: Vec<Value> = pool
        .groups
        .iter()
        .map(|g| {
            json!({
                "types": g.group.types.iter().map(ty).collect::<Vec<_>>(),
                "binding": g.group.binding,
                "evaluated": g.evaluated,
                "accepted": g.accepted,
                "tried": g.tried.iter().map(|(v, guidance, loss, accepted)| json!({
                    "effects": effects(v),
                    "guidance": guidance,
                    "val_loss": loss,
                    "accepted": accepted,
                })).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "schema": SCHEMA,
        "domain": domain.name,
        "seed": info.seed,
        "demos": info.demos,
        "transitions": info.transitions,
        "candidates": candidates,
        "bases": bases,
        "groups": groups,
    })
}

/// The base classifiers' weights as safetensors bytes (names sorted, so the bytes depend only
/// on the weights).
pub fn weights(pool: &Pool) -> Result<Vec<u8>, Error> {
    let mut named: Vec<(String, Vec<usize>, Vec<u8>)> = Vec::new();
    let bytes = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    for (k, b) in pool.bases.iter().enumerate() {
        let c = &b.classifier;
        for (l, (w, bias)) in c.layers.iter().enumerate() {
            named.push((
                format!("B{}.l{l}.weight", k + 1),
                w.dims().to_vec(),
                bytes(&w.flatten_all()?.to_vec1::<f32>()?),
            ));
            named.push((
                format!("B{}.l{l}.bias", k + 1),
                bias.dims().to_vec(),
                bytes(&bias.to_vec1::<f32>()?),
            ));
        }
        named.push((
            format!("B{}.shift", k + 1),
            vec![c.normaliser.shift.len()],
            bytes(&c.normaliser.shift),
        ));
        named.push((
            format!("B{}.scale", k + 1),
            vec![c.normaliser.scale.len()],
            bytes(&c.normaliser.scale),
        ));
    }
    named.sort_by(|a, b| a.0.cmp(&b.0));
    let views = named
        .iter()
        .map(|(n, shape, data)| {
            TensorView::new(Dtype::F32, shape.clone(), data)
                .map(|v| (n.clone(), v))
                .map_err(|e| Error::Msg(format!("safetensors: {e}")))
        })
        .collect::<Result<Vec<_>, Error>>()?;
    safetensors::serialize(views, None).map_err(|e| Error::Msg(format!("safetensors: {e}")))
}

/// The manifest with the wall time of the run and of each group's search (seconds).
pub fn with_timings(mut manifest: Value, pool: &Pool, seconds: f64) -> Value {
    if let Some(m) = manifest.as_object_mut() {
        m.insert("wall_seconds".into(), json!(seconds));
        if let Some(Value::Array(groups)) = m.get_mut("groups") {
            for (g, r) in groups.iter_mut().zip(&pool.groups) {
                if let Some(o) = g.as_object_mut() {
                    o.insert("seconds".into(), json!(r.seconds));
                }
            }
        }
    }
    manifest
}
