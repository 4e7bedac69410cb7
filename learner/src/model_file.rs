//! The model directory written by `ivntr learn`: `model.json` (schema `ivntr.model/2`: the
//! spec's hash, the feature layout, predicates, the pool they come from, operators, samplers,
//! the selection), `classifiers.safetensors` (the pool's base classifiers, names as in
//! [`crate::pool_file`]), `samplers.safetensors` (operator `k`'s Gaussian regressor as
//! `S{k}.l{l}.weight|bias`, `S{k}.shift|scale`, its acceptance classifier, when it has one, as
//! `A{k}.…`) and `domain.pddl`. Loading checks the spec's hash and every tensor's shape, and fails with a
//! message, never a panic, on a mismatch or a corrupt file.

use crate::classifier::{Activation, Classifier, Error};
use crate::group::Group;
use crate::labels::{Effect, Encoder};
use crate::model::{Model, Source};
use crate::pairs::Normaliser;
use crate::pool::{Base, Invented, Pool};
use crate::pool_file::effect_name;
use crate::samplers::{GaussianSampler, OperatorSampler};
use crate::selection::Score;
use crate::variants::{Form, Quantifier};
use candle_core::{Device, Tensor};
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::pddl;
use ivntr_planner::LiftedOperator;
use safetensors::tensor::{Dtype, TensorView};
use serde_json::{Value, json};
use std::collections::HashMap;

/// Schema tag of `model.json`.
pub const SCHEMA: &str = "ivntr.model/2";

/// FNV-1a (64 bit) of the spec's text, as recorded in and checked against `model.json`.
pub fn spec_hash(text: &str) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in text.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("fnv1a64:{h:016x}")
}

/// The files of a model, as bytes.
pub struct ModelFiles {
    /// `model.json`.
    pub manifest: String,
    /// `classifiers.safetensors`.
    pub classifiers: Vec<u8>,
    /// `samplers.safetensors`.
    pub samplers: Vec<u8>,
    /// `domain.pddl`.
    pub domain_pddl: String,
}

fn atoms(v: &[LiftedAtom]) -> Value {
    json!(
        v.iter()
            .map(|a| json!([a.pred, a.args]))
            .collect::<Vec<_>>()
    )
}

fn tensor_bytes(named: &mut [(String, Vec<usize>, Vec<u8>)]) -> Result<Vec<u8>, Error> {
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

fn le(t: &Tensor) -> Result<Vec<u8>, Error> {
    Ok(t.flatten_all()?
        .to_vec1::<f32>()?
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect())
}

/// The learned domain as PDDL: the model's predicates and operators.
pub fn domain_pddl(domain: &Domain, model: &Model) -> String {
    let ty = |t: usize| pddl::type_name(&domain.types[t].name);
    let preds: Vec<pddl::Predicate> = model
        .predicates
        .iter()
        .map(|(src, name, types)| pddl::Predicate {
            name: name.clone(),
            args: types
                .iter()
                .enumerate()
                .map(|(i, &t)| (format!("x{i}"), ty(t)))
                .collect(),
            comment: match src {
                Source::Spec(_) => "given".into(),
                Source::Invented(_) => "invented".into(),
            },
        })
        .collect();
    let atom = |op: &LiftedOperator, a: &LiftedAtom| {
        let mut s = format!("({}", model.predicates[a.pred].1);
        for &v in &a.args {
            s.push_str(&format!(" ?{}", op.vars[v].0));
        }
        s.push(')');
        s
    };
    let actions: Vec<pddl::Action> = model
        .operators
        .iter()
        .map(|op| pddl::Action {
            name: op.name.clone(),
            params: op.vars.iter().map(|(n, t)| (n.clone(), ty(*t))).collect(),
            pre: op
                .pre
                .iter()
                .map(|a| atom(op, a))
                .chain(
                    op.distinct
                        .iter()
                        .map(|&(i, j)| format!("(not (= ?{} ?{}))", op.vars[i].0, op.vars[j].0)),
                )
                .collect(),
            add: op.add.iter().map(|a| atom(op, a)).collect(),
            del: op.del.iter().map(|a| atom(op, a)).collect(),
        })
        .collect();
    let types: Vec<String> = domain
        .types
        .iter()
        .map(|t| pddl::type_name(&t.name))
        .collect();
    pddl::write_domain(
        &format!("learned by ivntr from the spec `{}`", domain.name),
        &format!("{}-learned", domain.name),
        &types,
        &preds,
        &actions,
    )
}

/// Encodes a model. `spec_text` is hashed into the manifest; `seed` recorded.
pub fn encode(
    domain: &Domain,
    model: &Model,
    spec_text: &str,
    seed: u64,
) -> Result<ModelFiles, Error> {
    let tname = |t: &usize| domain.types[*t].name.clone();
    let effects =
        |v: &[Effect]| -> Value { json!(v.iter().map(|e| effect_name(*e)).collect::<Vec<_>>()) };
    let bases: Vec<Value> = model
        .pool
        .bases
        .iter()
        .map(|b| {
            json!({
                "types": b.group.types.iter().map(tname).collect::<Vec<_>>(),
                "binding": b.group.binding,
                "effects": effects(&b.vector),
                "input_width": b.classifier.width(),
                "hidden": b.classifier.hidden(),
                "val_loss": b.classifier.val_loss,
            })
        })
        .collect();
    let q = |q: &Option<Quantifier>| match q {
        Some(Quantifier::Forall) => json!("forall"),
        Some(Quantifier::Exists) => json!("exists"),
        None => Value::Null,
    };
    let candidates: Vec<Value> = model
        .pool
        .predicates
        .iter()
        .map(|p| {
            json!({
                "name": p.name,
                "types": p.types.iter().map(tname).collect::<Vec<_>>(),
                "binding": p.binding,
                "base": p.base,
                "negated": p.form.negated,
                "quantified": p.form.quantified.iter().map(q).collect::<Vec<_>>(),
                "effects": effects(&p.vector),
                "guidance": p.guidance,
            })
        })
        .collect();
    let predicates: Vec<Value> = model
        .predicates
        .iter()
        .map(|(src, name, types)| {
            let source = match src {
                Source::Spec(p) => json!({"spec": domain.predicates[*p].name}),
                Source::Invented(i) => json!({"pool": i}),
            };
            json!({"name": name, "types": types.iter().map(tname).collect::<Vec<_>>(), "source": source})
        })
        .collect();
    let operators: Vec<Value> = model
        .operators
        .iter()
        .map(|op| {
            json!({
                "name": op.name,
                "controller": domain.controllers[op.controller].name,
                "vars": op.vars.iter().map(|(n, t)| json!([n, domain.types[*t].name])).collect::<Vec<_>>(),
                "pre": atoms(&op.pre),
                "add": atoms(&op.add),
                "del": atoms(&op.del),
                "distinct": op.distinct,
            })
        })
        .collect();
    let mut sampler_tensors = Vec::new();
    // One network's layers and normaliser under `prefix`.
    let mut push_net =
        |prefix: String, layers: &[(Tensor, Tensor)], norm: &Normaliser| -> Result<(), Error> {
            for (l, (w, b)) in layers.iter().enumerate() {
                sampler_tensors.push((format!("{prefix}.l{l}.weight"), w.dims().to_vec(), le(w)?));
                sampler_tensors.push((format!("{prefix}.l{l}.bias"), b.dims().to_vec(), le(b)?));
            }
            let f = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
            sampler_tensors.push((
                format!("{prefix}.shift"),
                vec![norm.shift.len()],
                f(&norm.shift),
            ));
            sampler_tensors.push((
                format!("{prefix}.scale"),
                vec![norm.scale.len()],
                f(&norm.scale),
            ));
            Ok(())
        };
    let samplers: Vec<Value> = model
        .samplers
        .iter()
        .enumerate()
        .map(|(k, s)| match s {
            None => Ok(Value::Null),
            Some(s) => {
                let g = &s.gaussian;
                push_net(format!("S{k}"), &g.layers, &g.normaliser)?;
                let acceptor = match &s.acceptor {
                    None => Value::Null,
                    Some(a) => {
                        push_net(format!("A{k}"), &a.layers, &a.normaliser)?;
                        json!({
                            "input_width": a.width(),
                            "hidden": a.hidden(),
                            "val_loss": a.val_loss,
                        })
                    }
                };
                Ok(json!({
                    "controller": domain.controllers[g.controller].name,
                    "input_width": g.normaliser.shift.len(),
                    "hidden": g.layers[0].0.dims()[1],
                    "bounds": g.bounds,
                    "loss": g.loss,
                    "acceptor": acceptor,
                }))
            }
        })
        .collect::<Result<Vec<_>, Error>>()?;
    let layout: Vec<Value> = domain
        .types
        .iter()
        .map(|t| {
            json!({
                "type": t.name,
                "width": t.width,
                "features": t.features.iter().map(|f| json!([f.name, f.offset, f.kind.width()])).collect::<Vec<_>>(),
            })
        })
        .collect();
    let (score, climb) = &model.selection;
    let manifest = json!({
        "schema": SCHEMA,
        "domain": domain.name,
        "spec_hash": spec_hash(spec_text),
        "seed": seed,
        "ivntr_version": env!("CARGO_PKG_VERSION"),
        "feature_layout": layout,
        "predicates": predicates,
        "operators": operators,
        "samplers": samplers,
        "pool": {"bases": bases, "candidates": candidates},
        "selection": {
            "by_steps": score.by_steps,
            "by_length": score.by_length,
            "added": climb.iter().map(|s| s.added).collect::<Vec<_>>(),
        },
    });
    let mut text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Error::Msg(format!("model.json: {e}")))?;
    text.push('\n');
    Ok(ModelFiles {
        manifest: text,
        classifiers: crate::pool_file::weights(&model.pool)?,
        samplers: tensor_bytes(&mut sampler_tensors)?,
        domain_pddl: domain_pddl(domain, model),
    })
}

/// Why a model cannot be loaded.
pub type LoadError = String;

fn field<'a>(v: &'a Value, key: &str, what: &str) -> Result<&'a Value, LoadError> {
    v.get(key)
        .ok_or_else(|| format!("model.json: {what} has no `{key}`"))
}

fn usize_list(v: &Value, what: &str) -> Result<Vec<usize>, LoadError> {
    v.as_array()
        .ok_or_else(|| format!("model.json: {what} is not a list"))?
        .iter()
        .map(|x| {
            x.as_u64()
                .map(|n| n as usize)
                .ok_or_else(|| format!("model.json: {what} holds a non-index"))
        })
        .collect()
}

fn type_list(domain: &Domain, v: &Value, what: &str) -> Result<Vec<usize>, LoadError> {
    v.as_array()
        .ok_or_else(|| format!("model.json: {what} is not a list"))?
        .iter()
        .map(|x| {
            x.as_str()
                .and_then(|n| domain.type_id(n))
                .ok_or_else(|| format!("model.json: {what}: unknown type {x}"))
        })
        .collect()
}

fn effect_list(domain: &Domain, v: &Value, what: &str) -> Result<Vec<Effect>, LoadError> {
    let list = v
        .as_array()
        .ok_or_else(|| format!("model.json: {what} is not a list"))?;
    if list.len() != domain.controllers.len() {
        return Err(format!(
            "model.json: {what} has {} entries for {} controllers",
            list.len(),
            domain.controllers.len()
        ));
    }
    list.iter()
        .map(|e| match e.as_str() {
            Some("none") => Ok(Effect::None),
            Some("add") => Ok(Effect::Add),
            Some("delete") => Ok(Effect::Del),
            _ => Err(format!("model.json: {what}: bad effect {e}")),
        })
        .collect()
}

/// A tensor of the given shape from a loaded file.
fn take(
    tensors: &HashMap<String, Tensor>,
    name: &str,
    shape: &[usize],
    file: &str,
) -> Result<Tensor, LoadError> {
    let t = tensors
        .get(name)
        .ok_or_else(|| format!("{file}: no tensor `{name}`"))?;
    if t.dims() != shape {
        return Err(format!(
            "{file}: `{name}` has shape {:?}, the model says {shape:?}",
            t.dims()
        ));
    }
    t.to_dtype(candle_core::DType::F32)
        .map_err(|e| format!("{file}: `{name}`: {e}"))
}

fn vec_of(t: &Tensor, file: &str) -> Result<Vec<f32>, LoadError> {
    t.flatten_all()
        .and_then(|t| t.to_vec1::<f32>())
        .map_err(|e| format!("{file}: {e}"))
}

fn layers(
    tensors: &HashMap<String, Tensor>,
    prefix: &str,
    sizes: &[usize],
    file: &str,
) -> Result<Vec<(Tensor, Tensor)>, LoadError> {
    (0..sizes.len() - 1)
        .map(|l| {
            Ok((
                take(
                    tensors,
                    &format!("{prefix}.l{l}.weight"),
                    &[sizes[l], sizes[l + 1]],
                    file,
                )?,
                take(
                    tensors,
                    &format!("{prefix}.l{l}.bias"),
                    &[sizes[l + 1]],
                    file,
                )?,
            ))
        })
        .collect()
}

/// Loads a model for `domain` (whose spec text is `spec_text`) from its files' contents.
pub fn decode(
    domain: &Domain,
    spec_text: &str,
    manifest: &str,
    classifiers: &[u8],
    samplers: &[u8],
) -> Result<Model, LoadError> {
    let m: Value =
        serde_json::from_str(manifest).map_err(|e| format!("model.json is not valid JSON: {e}"))?;
    if m.get("schema").and_then(Value::as_str) != Some(SCHEMA) {
        return Err(format!("model.json: not an `{SCHEMA}` model"));
    }
    let hash = spec_hash(spec_text);
    if m.get("spec_hash").and_then(Value::as_str) != Some(hash.as_str()) {
        return Err(format!(
            "this model was learned from a different spec (model.json records {}, the spec given hashes to {hash}); learn it again with `ivntr learn`",
            m.get("spec_hash")
                .and_then(Value::as_str)
                .unwrap_or("no hash")
        ));
    }
    let dev = Device::Cpu;
    let ct = candle_core::safetensors::load_buffer(classifiers, &dev)
        .map_err(|e| format!("classifiers.safetensors is corrupt: {e}"))?;
    let st = candle_core::safetensors::load_buffer(samplers, &dev)
        .map_err(|e| format!("samplers.safetensors is corrupt: {e}"))?;
    let pool_v = field(&m, "pool", "the model")?;
    let mut pool = Pool::default();
    let bases = field(pool_v, "bases", "the pool")?
        .as_array()
        .ok_or("model.json: pool.bases is not a list")?;
    for (k, b) in bases.iter().enumerate() {
        let what = format!("base {}", k + 1);
        let types = type_list(domain, field(b, "types", &what)?, &what)?;
        let binding = usize_list(field(b, "binding", &what)?, &what)?;
        if types.is_empty() || types.len() > 2 || binding.len() != types.len() {
            return Err(format!("model.json: {what} has a bad signature"));
        }
        let group = Group { types, binding };
        let vector = effect_list(domain, field(b, "effects", &what)?, &what)?;
        let width = Encoder::new(domain, &group).width();
        let hidden = field(b, "hidden", &what)?
            .as_u64()
            .ok_or(format!("model.json: {what}: hidden is not a number"))?
            as usize;
        let file = "classifiers.safetensors";
        let pre = format!("B{}", k + 1);
        let layers = layers(&ct, &pre, &[width, hidden, hidden, 1], file)?;
        let shift = vec_of(&take(&ct, &format!("{pre}.shift"), &[width], file)?, file)?;
        let scale = vec_of(&take(&ct, &format!("{pre}.scale"), &[width], file)?, file)?;
        if scale.iter().any(|x| !x.is_finite() || *x == 0.0) {
            return Err(format!(
                "{file}: `{pre}.scale` has a zero or non-finite entry"
            ));
        }
        pool.bases.push(Base {
            group,
            vector,
            classifier: Classifier {
                activation: Activation::Relu,
                normaliser: Normaliser { shift, scale },
                layers,
                val_loss: field(b, "val_loss", &what)?.as_f64().unwrap_or(f64::NAN) as f32,
            },
        });
    }
    let cands = field(pool_v, "candidates", "the pool")?
        .as_array()
        .ok_or("model.json: pool.candidates is not a list")?;
    for (i, c) in cands.iter().enumerate() {
        let what = format!("pool candidate {}", i + 1);
        let base = field(c, "base", &what)?
            .as_u64()
            .ok_or(format!("model.json: {what}: base is not an index"))?
            as usize;
        let arity = pool
            .bases
            .get(base)
            .ok_or(format!("model.json: {what}: no base {base}"))?
            .group
            .types
            .len();
        let quants = field(c, "quantified", &what)?
            .as_array()
            .ok_or(format!("model.json: {what}: quantified is not a list"))?;
        let mut quantified = [None, None];
        for (k, q) in quants.iter().enumerate().take(2) {
            quantified[k] = match q.as_str() {
                Some("forall") => Some(Quantifier::Forall),
                Some("exists") => Some(Quantifier::Exists),
                None => None,
                Some(other) => return Err(format!("model.json: {what}: quantifier `{other}`")),
            };
        }
        let form = Form {
            negated: field(c, "negated", &what)?.as_bool().unwrap_or(false),
            quantified,
        };
        let types = type_list(domain, field(c, "types", &what)?, &what)?;
        if types.len() != form.free(arity).len() {
            return Err(format!(
                "model.json: {what}: arity does not match its formula"
            ));
        }
        pool.predicates.push(Invented {
            name: field(c, "name", &what)?
                .as_str()
                .unwrap_or_default()
                .to_string(),
            base,
            form,
            types,
            binding: usize_list(field(c, "binding", &what)?, &what)?,
            vector: effect_list(domain, field(c, "effects", &what)?, &what)?,
            guidance: field(c, "guidance", &what)?.as_f64().unwrap_or(0.0),
            agreement: None,
        });
    }
    let mut predicates = Vec::new();
    for (i, p) in field(&m, "predicates", "the model")?
        .as_array()
        .ok_or("model.json: predicates is not a list")?
        .iter()
        .enumerate()
    {
        let what = format!("predicate {}", i + 1);
        let name = field(p, "name", &what)?
            .as_str()
            .unwrap_or_default()
            .to_string();
        let types = type_list(domain, field(p, "types", &what)?, &what)?;
        let src = field(p, "source", &what)?;
        let source = if let Some(n) = src.get("spec").and_then(Value::as_str) {
            let id = domain.pred_id(n).ok_or(format!(
                "model.json: {what}: the spec has no predicate `{n}`"
            ))?;
            Source::Spec(id)
        } else if let Some(k) = src.get("pool").and_then(Value::as_u64) {
            if k as usize >= pool.predicates.len() {
                return Err(format!("model.json: {what}: no pool candidate {k}"));
            }
            Source::Invented(k as usize)
        } else {
            return Err(format!("model.json: {what}: bad source"));
        };
        predicates.push((source, name, types));
    }
    let mut operators = Vec::new();
    for (i, o) in field(&m, "operators", "the model")?
        .as_array()
        .ok_or("model.json: operators is not a list")?
        .iter()
        .enumerate()
    {
        let what = format!("operator {}", i + 1);
        let cname = field(o, "controller", &what)?.as_str().unwrap_or_default();
        let controller = domain
            .controllers
            .iter()
            .position(|c| c.name == cname)
            .ok_or(format!("model.json: {what}: no controller `{cname}`"))?;
        let vars: Vec<(String, usize)> = field(o, "vars", &what)?
            .as_array()
            .ok_or(format!("model.json: {what}: vars is not a list"))?
            .iter()
            .map(|v| {
                let n = v.get(0).and_then(Value::as_str);
                let t = v
                    .get(1)
                    .and_then(Value::as_str)
                    .and_then(|t| domain.type_id(t));
                match (n, t) {
                    (Some(n), Some(t)) => Ok((n.to_string(), t)),
                    _ => Err(format!("model.json: {what}: bad variable {v}")),
                }
            })
            .collect::<Result<_, _>>()?;
        let lifted = |key: &str| -> Result<Vec<LiftedAtom>, LoadError> {
            field(o, key, &what)?
                .as_array()
                .ok_or(format!("model.json: {what}: {key} is not a list"))?
                .iter()
                .map(|a| {
                    let pred = a.get(0).and_then(Value::as_u64).map(|p| p as usize);
                    let args = a.get(1).map(|v| usize_list(v, &what)).transpose()?;
                    match (pred, args) {
                        (Some(p), Some(args))
                            if p < predicates.len()
                                && args.len() == predicates[p].2.len()
                                && args.iter().all(|&v| v < vars.len()) =>
                        {
                            Ok(LiftedAtom { pred: p, args })
                        }
                        _ => Err(format!("model.json: {what}: bad atom {a} in {key}")),
                    }
                })
                .collect()
        };
        let distinct = field(o, "distinct", &what)?
            .as_array()
            .ok_or(format!("model.json: {what}: distinct is not a list"))?
            .iter()
            .map(|p| {
                let v = usize_list(p, &what)?;
                match v.as_slice() {
                    [i, j] if *i < vars.len() && *j < vars.len() => Ok((*i, *j)),
                    _ => Err(format!("model.json: {what}: bad distinct pair {p}")),
                }
            })
            .collect::<Result<_, _>>()?;
        operators.push(LiftedOperator {
            name: field(o, "name", &what)?
                .as_str()
                .unwrap_or_default()
                .to_string(),
            controller,
            pre: lifted("pre")?,
            add: lifted("add")?,
            del: lifted("del")?,
            vars,
            distinct,
        });
    }
    let sampler_list = field(&m, "samplers", "the model")?
        .as_array()
        .ok_or("model.json: samplers is not a list")?;
    if sampler_list.len() != operators.len() {
        return Err("model.json: one sampler entry per operator expected".into());
    }
    let mut samplers = Vec::new();
    for (k, (s, op)) in sampler_list.iter().zip(&operators).enumerate() {
        if s.is_null() {
            samplers.push(None);
            continue;
        }
        let what = format!("sampler {k}");
        let file = "samplers.safetensors";
        let params = domain.controllers[op.controller].params.len();
        let width: usize = op.vars.iter().map(|(_, t)| domain.types[*t].width).sum();
        let hidden = field(s, "hidden", &what)?
            .as_u64()
            .ok_or(format!("model.json: {what}: hidden is not a number"))?
            as usize;
        let net = |prefix: &str, sizes: &[usize]| -> Result<_, LoadError> {
            let w = sizes[0];
            Ok((
                layers(&st, prefix, sizes, file)?,
                Normaliser {
                    shift: vec_of(&take(&st, &format!("{prefix}.shift"), &[w], file)?, file)?,
                    scale: vec_of(&take(&st, &format!("{prefix}.scale"), &[w], file)?, file)?,
                },
            ))
        };
        let (regressor, normaliser) = net(&format!("S{k}"), &[width, hidden, hidden, 2 * params])?;
        let acceptor = match s.get("acceptor") {
            None | Some(Value::Null) => None,
            Some(a) => {
                let what = format!("{what}'s acceptor");
                let hidden = field(a, "hidden", &what)?
                    .as_u64()
                    .ok_or(format!("model.json: {what}: hidden is not a number"))?
                    as usize;
                let (layers, normaliser) =
                    net(&format!("A{k}"), &[width + params, hidden, hidden, 1])?;
                Some(Classifier {
                    activation: Activation::Relu,
                    normaliser,
                    layers,
                    val_loss: field(a, "val_loss", &what)?.as_f64().unwrap_or(f64::NAN) as f32,
                })
            }
        };
        samplers.push(Some(OperatorSampler {
            gaussian: GaussianSampler {
                controller: op.controller,
                normaliser,
                bounds: domain.controllers[op.controller]
                    .params
                    .iter()
                    .map(|b| (b.lo, b.hi))
                    .collect(),
                layers: regressor,
                loss: field(s, "loss", &what)?.as_f64().unwrap_or(f64::NAN) as f32,
            },
            acceptor,
        }));
    }
    let sel = field(&m, "selection", "the model")?;
    Ok(Model {
        predicates,
        operators,
        samplers,
        pool,
        selection: (
            Score {
                by_steps: sel
                    .get("by_steps")
                    .and_then(Value::as_f64)
                    .unwrap_or(f64::NAN),
                by_length: sel
                    .get("by_length")
                    .and_then(Value::as_f64)
                    .unwrap_or(f64::NAN),
            },
            Vec::new(),
        ),
    })
}

/// A problem file for the learned domain: the task's objects, the model predicates' atoms that
/// hold in its initial state (classifiers for the invented ones), and its goal.
pub fn problem_pddl(
    domain: &Domain,
    model: &Model,
    task: &ivntr_compiler::state::Task,
    problem_name: &str,
) -> Result<String, String> {
    use ivntr_planner::Abstraction;
    let mut abs = crate::model::LearnedAbstraction::new(domain, model);
    let s = &task.init;
    let names = &s.objects.names;
    let mut init = Vec::new();
    for (p, (_, name, types)) in model.predicates.iter().enumerate() {
        for args in crate::selection::tuples(types, s) {
            if abs.holds(p, &args, s).map_err(|e| e.message)? {
                let mut a = format!("({name}");
                for o in &args {
                    a.push(' ');
                    a.push_str(&names[*o as usize]);
                }
                a.push(')');
                init.push(a);
            }
        }
    }
    let goal = task
        .goal
        .iter()
        .map(|g| {
            let p = model.spec_pred(g.pred).ok_or_else(|| {
                format!(
                    "the model has no predicate for the goal `{}`",
                    domain.predicates[g.pred].name
                )
            })?;
            Ok(pddl::ground_atom(&model.predicates[p].1, g, names))
        })
        .collect::<Result<Vec<_>, String>>()?;
    Ok(pddl::write_problem(
        problem_name,
        &format!("{}-learned", domain.name),
        &pddl::objects(domain, &s.objects),
        &init,
        &goal,
    ))
}
