//! The pool on disk: a JSON manifest (schema `ivntr.pool/4`) and the base classifiers' weights
//! as safetensors. Both are encoded to bytes here; the caller writes them atomically.
//!
//! Tensor names: `B{k}.shift`, `B{k}.scale` (the normaliser, `[width]`), and per layer `l`
//! `B{k}.l{l}.weight` (`[in, out]`) and `B{k}.l{l}.bias` (`[out]`), f32 little-endian.

use crate::classifier::{Activation, Error};
use crate::group::Group;
use crate::labels::{Effect, EffectVector, Encoder};
use crate::pool::{Accepted, Agreement, Base, GroupReport, GroupResult, Invented, Pool};
use crate::tensors::{Loaded, Named};
use crate::variants::{Form, Quantifier};
use ivntr_compiler::ir::Domain;
use serde_json::{Value, json};

/// Schema tag of the manifest.
pub const SCHEMA: &str = "ivntr.pool/4";

/// Facts about the run recorded in the manifest.
#[derive(Clone, Debug, PartialEq)]
pub struct RunInfo {
    /// Seed of the split, the search and the training.
    pub seed: u64,
    /// Demonstrations used.
    pub demos: usize,
    /// Transitions used.
    pub transitions: usize,
    /// The spec's hash ([`crate::model_file::spec_hash`]): a pool is read back only with the
    /// spec it was invented for.
    pub spec_hash: String,
}

/// `none`, `add` or `delete`.
pub fn effect_name(e: Effect) -> &'static str {
    match e {
        Effect::None => "none",
        Effect::Add => "add",
        Effect::Del => "delete",
        Effect::MoveIn => "move-in",
        Effect::MoveOut => "move-out",
    }
}

/// The manifest of a pool. It holds no timings, so the same inputs and seed give the same
/// bytes; [`with_timings`] adds them for a report.
pub fn manifest(domain: &Domain, pool: &Pool, info: &RunInfo) -> Value {
    let mut m = serde_json::Map::new();
    m.insert("schema".into(), json!(SCHEMA));
    m.insert("domain".into(), json!(domain.name));
    m.insert("spec_hash".into(), json!(info.spec_hash));
    m.insert("seed".into(), json!(info.seed));
    m.insert("demos".into(), json!(info.demos));
    m.insert("transitions".into(), json!(info.transitions));
    if let Value::Object(body) = body(domain, pool) {
        m.extend(body);
    }
    Value::Object(m)
}

/// The pool's `candidates`, `bases` and `groups`: the part of the manifest a model embeds.
pub fn body(domain: &Domain, pool: &Pool) -> Value {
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
        "candidates": candidates,
        "bases": bases,
        "groups": groups,
    })
}

/// The base classifiers' weights as safetensors bytes (names sorted, so the bytes depend only
/// on the weights).
pub fn weights(pool: &Pool) -> Result<Vec<u8>, Error> {
    let mut named = Named::default();
    for (k, b) in pool.bases.iter().enumerate() {
        let c = &b.classifier;
        named.push_network(&format!("B{}", k + 1), &c.layers, &c.normaliser)?;
    }
    named.serialize()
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

/// Why a pool, group or model file cannot be read: a message naming the file and field.
pub type ReadError = String;

/// Fields of a JSON object, with messages that say where.
pub(crate) struct Fields<'v> {
    value: &'v Value,
    file: &'v str,
    what: String,
}

impl<'v> Fields<'v> {
    /// The object `value` of `file`, described as `what` in messages.
    pub(crate) fn new(value: &'v Value, file: &'v str, what: impl Into<String>) -> Self {
        Fields {
            value,
            file,
            what: what.into(),
        }
    }
    pub(crate) fn err(&self, msg: impl std::fmt::Display) -> ReadError {
        format!("{}: {}: {msg}", self.file, self.what)
    }
    pub(crate) fn get(&self, key: &str) -> Result<&'v Value, ReadError> {
        self.value
            .get(key)
            .ok_or_else(|| self.err(format!("no `{key}`")))
    }
    pub(crate) fn list(&self, key: &str) -> Result<&'v Vec<Value>, ReadError> {
        self.get(key)?
            .as_array()
            .ok_or_else(|| self.err(format!("`{key}` is not a list")))
    }
    pub(crate) fn str(&self, key: &str) -> Result<&'v str, ReadError> {
        self.get(key)?
            .as_str()
            .ok_or_else(|| self.err(format!("`{key}` is not a string")))
    }
    pub(crate) fn num(&self, key: &str) -> Result<f64, ReadError> {
        self.get(key)?
            .as_f64()
            .ok_or_else(|| self.err(format!("`{key}` is not a number")))
    }
    /// `key` as a string, if it is one.
    pub(crate) fn value_str(&self, key: &str) -> Option<&'v str> {
        self.value.get(key).and_then(Value::as_str)
    }
    pub(crate) fn index(&self, key: &str) -> Result<usize, ReadError> {
        self.get(key)?
            .as_u64()
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| self.err(format!("`{key}` is not an index")))
    }
    pub(crate) fn bool(&self, key: &str) -> Result<bool, ReadError> {
        self.get(key)?
            .as_bool()
            .ok_or_else(|| self.err(format!("`{key}` is not true or false")))
    }
    pub(crate) fn indices(&self, key: &str) -> Result<Vec<usize>, ReadError> {
        self.list(key)?
            .iter()
            .map(|x| {
                x.as_u64()
                    .and_then(|n| usize::try_from(n).ok())
                    .ok_or_else(|| self.err(format!("`{key}` holds a non-index")))
            })
            .collect()
    }
    /// A list of type names, as type ids of `domain`.
    pub(crate) fn types(&self, domain: &Domain, key: &str) -> Result<Vec<usize>, ReadError> {
        self.list(key)?
            .iter()
            .map(|x| {
                x.as_str()
                    .and_then(|n| domain.type_id(n))
                    .ok_or_else(|| self.err(format!("`{key}`: the spec has no type {x}")))
            })
            .collect()
    }
    /// An effect vector: an object from every controller's name to `none`/`add`/`delete`.
    pub(crate) fn effects(&self, domain: &Domain, key: &str) -> Result<EffectVector, ReadError> {
        let m = self
            .get(key)?
            .as_object()
            .ok_or_else(|| self.err(format!("`{key}` is not an object")))?;
        if m.len() != domain.controllers.len() {
            return Err(self.err(format!(
                "`{key}` has {} entries for the spec's {} controllers",
                m.len(),
                domain.controllers.len()
            )));
        }
        domain
            .controllers
            .iter()
            .map(|c| match m.get(&c.name).and_then(Value::as_str) {
                Some("none") => Ok(Effect::None),
                Some("add") => Ok(Effect::Add),
                Some("delete") => Ok(Effect::Del),
                Some("move-in") => Ok(Effect::MoveIn),
                Some("move-out") => Ok(Effect::MoveOut),
                Some(other) => Err(self.err(format!("`{key}`: bad effect `{other}`"))),
                None => Err(self.err(format!("`{key}` has no entry for `{}`", c.name))),
            })
            .collect()
    }
}

/// Most arguments of type `ty` any controller has (at least 1): a binding must be below it.
fn binding_limit(domain: &Domain, ty: usize) -> usize {
    domain
        .controllers
        .iter()
        .map(|c| c.args.iter().filter(|(_, u)| *u == ty).count())
        .max()
        .unwrap_or(0)
        .max(1)
}

/// A group (`types`, `binding`) from fields, checked against the domain.
fn group_of(domain: &Domain, f: &Fields) -> Result<Group, ReadError> {
    let types = f.types(domain, "types")?;
    let binding = f.indices("binding")?;
    if types.is_empty() || types.len() > 2 || binding.len() != types.len() {
        return Err(f.err("a group has one or two types, each with a binding"));
    }
    for (&t, &b) in types.iter().zip(&binding) {
        if b >= binding_limit(domain, t) {
            return Err(f.err(format!(
                "binding {b} of type `{}`: no controller has that many arguments of it",
                domain.types[t].name
            )));
        }
    }
    if types.len() == 2 && types[0] == types[1] && binding[0] == binding[1] {
        return Err(f.err("a binary group binds both arguments to the same object"));
    }
    Ok(Group { types, binding })
}

fn quantifier(v: &Value, f: &Fields) -> Result<Option<Quantifier>, ReadError> {
    match v {
        Value::Null => Ok(None),
        Value::String(s) if s == "forall" => Ok(Some(Quantifier::Forall)),
        Value::String(s) if s == "exists" => Ok(Some(Quantifier::Exists)),
        other => Err(f.err(format!("bad quantifier {other}"))),
    }
}

/// A base's `B{k}` name as its index.
fn base_index(name: &str, bases: usize, f: &Fields) -> Result<usize, ReadError> {
    name.strip_prefix('B')
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|&k| k >= 1 && k <= bases)
        .map(|k| k - 1)
        .ok_or_else(|| f.err(format!("no base `{name}`")))
}

/// Reads a pool manifest (`pool.json` text, or the `pool` object of a model) with its weights.
/// Every field is checked against the spec: types, bindings, effect vectors, the formula of
/// each candidate against its base, input widths against the feature layout, tensor shapes.
pub fn decode(
    domain: &Domain,
    manifest: &Value,
    weights: &Loaded,
    file: &str,
) -> Result<Pool, ReadError> {
    let top = Fields::new(manifest, file, "the pool");
    let mut pool = Pool::default();
    let bases = top.list("bases")?;
    for (k, b) in bases.iter().enumerate() {
        let f = Fields::new(b, file, format!("base B{}", k + 1));
        let group = group_of(domain, &f)?;
        let vector = f.effects(domain, "effects")?;
        let width = Encoder::new(domain, &group).width();
        if f.index("input_width")? != width {
            return Err(f.err(format!(
                "input_width {} does not match the spec's feature layout ({width})",
                f.index("input_width")?
            )));
        }
        let activation = match b.get("activation").and_then(Value::as_str) {
            None | Some("relu") => Activation::Relu,
            Some("gelu") => Activation::Gelu,
            Some(other) => return Err(f.err(format!("unknown activation `{other}`"))),
        };
        let mut classifier = weights.classifier(
            &format!("B{}", k + 1),
            width,
            f.index("hidden")?,
            f.num("val_loss")? as f32,
        )?;
        classifier.activation = activation;
        pool.bases.push(Base {
            group,
            vector,
            classifier,
        });
    }
    for (i, c) in top.list("candidates")?.iter().enumerate() {
        let f = Fields::new(c, file, format!("candidate {}", i + 1));
        let base = base_index(f.str("base")?, pool.bases.len(), &f)?;
        let bg = &pool.bases[base].group;
        let arity = bg.types.len();
        let quants = f.list("quantified")?;
        if quants.len() != arity {
            return Err(f.err(format!(
                "`quantified` has {} entries for a base of {arity} arguments",
                quants.len()
            )));
        }
        let mut quantified = [None, None];
        for (k, q) in quants.iter().enumerate() {
            quantified[k] = quantifier(q, &f)?;
        }
        if arity == 1 && quantified[0].is_some() {
            return Err(f.err("a unary base cannot be quantified"));
        }
        let qs: Vec<Quantifier> = quantified.iter().flatten().copied().collect();
        if qs.len() == 2 && qs[0] != qs[1] {
            return Err(f.err("both arguments quantified must use the same quantifier"));
        }
        let form = Form {
            negated: f.bool("negated")?,
            quantified,
        };
        let free = form.free(arity);
        let types = f.types(domain, "types")?;
        let expect: Vec<usize> = free.iter().map(|&k| bg.types[k]).collect();
        if types != expect {
            return Err(f.err("its types are not the free arguments of its base"));
        }
        let binding = f.indices("binding")?;
        if binding.len() != types.len()
            || types
                .iter()
                .zip(&binding)
                .any(|(&t, &b)| b >= binding_limit(domain, t))
        {
            return Err(f.err("a bad binding"));
        }
        let agreement = match c.get("agreement") {
            None | Some(Value::Null) => None,
            Some(a) => {
                let af = Fields::new(a, file, format!("candidate {}'s agreement", i + 1));
                Some(Agreement {
                    predicate: af.str("predicate")?.to_string(),
                    order: af.indices("args")?,
                    fraction: af.num("fraction")?,
                })
            }
        };
        pool.predicates.push(Invented {
            name: f.str("name")?.to_string(),
            base,
            form,
            types,
            binding,
            vector: f.effects(domain, "effects")?,
            guidance: f.num("guidance")?,
            agreement,
        });
    }
    for (i, g) in top.list("groups")?.iter().enumerate() {
        let f = Fields::new(g, file, format!("group {}", i + 1));
        let group = group_of(domain, &f)?;
        let tried = f
            .list("tried")?
            .iter()
            .enumerate()
            .map(|(j, t)| {
                let tf = Fields::new(t, file, format!("group {} vector {}", i + 1, j + 1));
                Ok((
                    tf.effects(domain, "effects")?,
                    tf.num("guidance")?,
                    tf.num("val_loss")? as f32,
                    tf.bool("accepted")?,
                ))
            })
            .collect::<Result<Vec<_>, ReadError>>()?;
        pool.groups.push(GroupReport {
            group,
            evaluated: f.index("evaluated")?,
            accepted: f.index("accepted")?,
            seconds: g.get("seconds").and_then(Value::as_f64).unwrap_or(0.0),
            tried,
        });
    }
    Ok(pool)
}

/// Reads `pool.json` and `pool.safetensors` (their contents) for `domain`, whose spec text is
/// `spec_text`.
pub fn read(
    domain: &Domain,
    spec_text: &str,
    manifest: &str,
    weights: &[u8],
) -> Result<Pool, ReadError> {
    let m: Value =
        serde_json::from_str(manifest).map_err(|e| format!("pool.json is not valid JSON: {e}"))?;
    if m.get("schema").and_then(Value::as_str) != Some(SCHEMA) {
        return Err(format!("pool.json: not an `{SCHEMA}` pool"));
    }
    let hash = crate::model_file::spec_hash(spec_text);
    if m.get("spec_hash").and_then(Value::as_str) != Some(hash.as_str()) {
        return Err(format!(
            "this pool was invented for a different spec (pool.json records {}, the spec given hashes to {hash})",
            m.get("spec_hash")
                .and_then(Value::as_str)
                .unwrap_or("no hash")
        ));
    }
    if m.get("domain").and_then(Value::as_str) != Some(domain.name.as_str()) {
        return Err(format!(
            "pool.json: a pool of another domain ({}), not `{}`",
            m.get("domain").unwrap_or(&Value::Null),
            domain.name
        ));
    }
    let w = Loaded::parse(weights, "pool.safetensors")?;
    decode(domain, &m, &w, "pool.json")
}

/// Schema tag of an invention checkpoint's group file.
pub const GROUP_SCHEMA: &str = "ivntr.group/1";

/// One group's search result as a checkpoint: JSON and safetensors bytes (the accepted
/// candidates' classifiers as `C{k}`). Losses are stored as their bits as well, so a resumed
/// run rebuilds the pool byte for byte.
pub fn encode_group(domain: &Domain, r: &GroupResult) -> Result<(String, Vec<u8>), Error> {
    let ty = |t: &usize| domain.types[*t].name.clone();
    let effects = |v: &[Effect]| -> Value {
        let mut m = serde_json::Map::new();
        for (c, e) in domain.controllers.iter().zip(v) {
            m.insert(c.name.clone(), json!(effect_name(*e)));
        }
        Value::Object(m)
    };
    let mut named = Named::default();
    let mut accepted = Vec::new();
    for (k, a) in r.accepted.iter().enumerate() {
        let c = &a.classifier;
        named.push_network(&format!("C{}", k + 1), &c.layers, &c.normaliser)?;
        accepted.push(json!({
            "effects": effects(&a.vector),
            "guidance": a.guidance,
            "val_loss_bits": c.val_loss.to_bits(),
            "hidden": c.hidden(),
            "input_width": c.width(),
        }));
    }
    let g = &r.report;
    let v = json!({
        "schema": GROUP_SCHEMA,
        "types": g.group.types.iter().map(ty).collect::<Vec<_>>(),
        "binding": g.group.binding,
        "evaluated": g.evaluated,
        "accepted": g.accepted,
        "seconds": g.seconds,
        "tried": g.tried.iter().map(|(v, guidance, loss, acc)| json!({
            "effects": effects(v),
            "guidance": guidance,
            "val_loss_bits": loss.to_bits(),
            "accepted": acc,
        })).collect::<Vec<_>>(),
        "candidates": accepted,
    });
    let mut text = serde_json::to_string(&v).map_err(|e| Error::Msg(format!("checkpoint: {e}")))?;
    text.push('\n');
    Ok((text, named.serialize()?))
}

/// Reads a group checkpoint written by [`encode_group`].
pub fn decode_group(domain: &Domain, text: &str, bytes: &[u8]) -> Result<GroupResult, ReadError> {
    let file = "group checkpoint";
    let v: Value =
        serde_json::from_str(text).map_err(|e| format!("{file} is not valid JSON: {e}"))?;
    let f = Fields::new(&v, file, "the group");
    if f.str("schema")? != GROUP_SCHEMA {
        return Err(f.err(format!("not an `{GROUP_SCHEMA}` file")));
    }
    let group = group_of(domain, &f)?;
    let bits = |x: &Fields| -> Result<f32, ReadError> {
        x.get("val_loss_bits")?
            .as_u64()
            .and_then(|b| u32::try_from(b).ok())
            .map(f32::from_bits)
            .ok_or_else(|| x.err("`val_loss_bits` is not a u32"))
    };
    let tried = f
        .list("tried")?
        .iter()
        .map(|t| {
            let tf = Fields::new(t, file, "a tried vector");
            Ok((
                tf.effects(domain, "effects")?,
                tf.num("guidance")?,
                bits(&tf)?,
                tf.bool("accepted")?,
            ))
        })
        .collect::<Result<Vec<_>, ReadError>>()?;
    let w = Loaded::parse(bytes, "group checkpoint weights")?;
    let width = Encoder::new(domain, &group).width();
    let accepted = f
        .list("candidates")?
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let cf = Fields::new(c, file, format!("candidate {}", k + 1));
            if cf.index("input_width")? != width {
                return Err(cf.err("input_width does not match the spec's feature layout"));
            }
            Ok(Accepted {
                vector: cf.effects(domain, "effects")?,
                guidance: cf.num("guidance")?,
                classifier: w.classifier(
                    &format!("C{}", k + 1),
                    width,
                    cf.index("hidden")?,
                    bits(&cf)?,
                )?,
            })
        })
        .collect::<Result<Vec<_>, ReadError>>()?;
    Ok(GroupResult {
        report: GroupReport {
            group,
            evaluated: f.index("evaluated")?,
            accepted: f.index("accepted")?,
            seconds: f.num("seconds")?,
            tried,
        },
        accepted,
    })
}
