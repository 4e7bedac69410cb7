//! The pool on disk: a JSON manifest (schema `ivntr.pool/5`, [`PoolManifest`]) and the base
//! classifiers' weights as safetensors. Both are encoded to bytes here; the caller writes them
//! atomically. Reading parses the manifest's shape with serde, then checks every value against
//! the spec.
//!
//! Tensor names: `B{k}.shift`, `B{k}.scale` (the normaliser, `[width]`), and per layer `l`
//! `B{k}.l{l}.weight` (`[in, out]`) and `B{k}.l{l}.bias` (`[out]`), f32 little-endian.

use crate::classifier::{Classifier, Error};
use crate::format_error::{Artifact, Entry, FormatError, parse};
use crate::group::Group;
use crate::labels::{Effect, EffectVector, Encoder};
use crate::manifest::{
    AgreementEntry, BaseEntry, CandidateEntry, CheckpointCandidate, CheckpointTried, Effects,
    GroupCheckpoint, GroupEntry, PoolBody, PoolManifest, TriedEntry,
};
use crate::pool::{Accepted, Agreement, Base, GroupReport, GroupResult, Invented, Pool};
use crate::tensors::{Loaded, Named};
use crate::variants::{Form, Quantifier};
use ivntr_compiler::ir::Domain;

/// Schema tag of the manifest.
pub const SCHEMA: &str = "ivntr.pool/5";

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

/// An effect vector as its file entry: every controller's name with its effect.
pub(crate) fn effects(domain: &Domain, v: &[Effect]) -> Effects {
    Effects(
        domain
            .controllers
            .iter()
            .zip(v)
            .map(|(c, e)| (c.name.clone(), *e))
            .collect(),
    )
}

/// Type names.
fn type_names(domain: &Domain, types: &[usize]) -> Vec<String> {
    types
        .iter()
        .map(|t| domain.types[*t].name.clone())
        .collect()
}

/// The manifest of a pool. It holds no timings, so the same inputs and seed give the same
/// bytes; [`with_timings`] adds them for a report.
pub fn manifest(domain: &Domain, pool: &Pool, info: &RunInfo) -> PoolManifest {
    let PoolBody {
        candidates,
        bases,
        groups,
    } = body(domain, pool);
    PoolManifest {
        schema: SCHEMA.into(),
        domain: domain.name.clone(),
        spec_hash: info.spec_hash.clone(),
        seed: info.seed,
        demos: info.demos,
        transitions: info.transitions,
        candidates,
        bases,
        groups,
        wall_seconds: None,
    }
}

/// The pool's `candidates`, `bases` and `groups`: the part of the manifest a model embeds.
pub fn body(domain: &Domain, pool: &Pool) -> PoolBody {
    let bases = pool
        .bases
        .iter()
        .enumerate()
        .map(|(k, b)| {
            let name = format!("B{}", k + 1);
            let n = b.classifier.layers.len();
            BaseEntry {
                types: type_names(domain, &b.group.types),
                binding: b.group.binding.clone(),
                effects: effects(domain, &b.vector),
                val_loss: b.classifier.val_loss as f64,
                input_width: b.classifier.width(),
                hidden: b.classifier.hidden(),
                activation: b.classifier.activation,
                differences: b.encoder(domain).differences,
                ablations: b.input.ablations(),
                tensors: (0..n)
                    .flat_map(|l| [format!("{name}.l{l}.weight"), format!("{name}.l{l}.bias")])
                    .chain([format!("{name}.shift"), format!("{name}.scale")])
                    .collect(),
                name,
            }
        })
        .collect();
    let candidates = pool
        .predicates
        .iter()
        .map(|p| {
            let base = &pool.bases[p.base];
            let arity = base.group.types.len();
            let base_name = format!("B{}", p.base + 1);
            CandidateEntry {
                name: p.name.clone(),
                types: type_names(domain, &p.types),
                binding: p.binding.clone(),
                formula: p.form.describe(&base_name, arity),
                base: base_name,
                negated: p.form.negated,
                quantified: p.form.quantified.iter().take(arity).copied().collect(),
                effects: effects(domain, &p.vector),
                guidance: p.guidance,
                val_loss: base.classifier.val_loss as f64,
                agreement: p.agreement.as_ref().map(|a| AgreementEntry {
                    predicate: a.predicate.clone(),
                    args: a.order.clone(),
                    fraction: a.fraction,
                }),
            }
        })
        .collect();
    let groups = pool
        .groups
        .iter()
        .map(|g| GroupEntry {
            types: type_names(domain, &g.group.types),
            binding: g.group.binding.clone(),
            evaluated: g.evaluated,
            accepted: g.accepted,
            induced: g.induced,
            tried: g
                .tried
                .iter()
                .map(|(v, guidance, loss, accepted)| TriedEntry {
                    effects: effects(domain, v),
                    guidance: *guidance,
                    val_loss: *loss as f64,
                    accepted: *accepted,
                })
                .collect(),
            seconds: None,
        })
        .collect();
    PoolBody {
        candidates,
        bases,
        groups,
    }
}

/// The base classifiers' weights as safetensors bytes (names sorted, so the bytes depend only
/// on the weights).
pub fn weights(pool: &Pool) -> Result<Vec<u8>, Error> {
    let mut named = Named::default();
    for (k, b) in pool.bases.iter().enumerate() {
        let c = &b.classifier;
        named.push_classifier(&format!("B{}", k + 1), c)?;
    }
    named.serialize()
}

/// The manifest with the wall time of the run and of each group's search (seconds).
pub fn with_timings(mut manifest: PoolManifest, pool: &Pool, seconds: f64) -> PoolManifest {
    manifest.wall_seconds = Some(seconds);
    for (g, r) in manifest.groups.iter_mut().zip(&pool.groups) {
        g.seconds = Some(r.seconds);
    }
    manifest
}

/// Type names as type ids of `domain`.
pub(crate) fn type_ids(
    domain: &Domain,
    names: &[String],
    entry: &Entry,
    key: &str,
) -> Result<Vec<usize>, FormatError> {
    names
        .iter()
        .map(|n| {
            domain
                .type_id(n)
                .ok_or_else(|| entry.err(format!("`{key}`: the spec has no type \"{n}\"")))
        })
        .collect()
}

/// An effect vector: one entry per controller of the spec, each named once.
fn effect_vector(
    domain: &Domain,
    e: &Effects,
    entry: &Entry,
    key: &str,
) -> Result<EffectVector, FormatError> {
    if e.0.len() != domain.controllers.len() {
        return Err(entry.err(format!(
            "`{key}` has {} entries for the spec's {} controllers",
            e.0.len(),
            domain.controllers.len()
        )));
    }
    domain
        .controllers
        .iter()
        .map(|c| {
            e.0.iter()
                .find(|(n, _)| *n == c.name)
                .map(|(_, v)| *v)
                .ok_or_else(|| entry.err(format!("`{key}` has no entry for `{}`", c.name)))
        })
        .collect()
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

/// A group (`types`, `binding`), checked against the domain.
fn group_of(
    domain: &Domain,
    types: &[String],
    binding: &[usize],
    entry: &Entry,
) -> Result<Group, FormatError> {
    let types = type_ids(domain, types, entry, "types")?;
    if types.is_empty() || types.len() > 2 || binding.len() != types.len() {
        return Err(entry.err("a group has one or two types, each with a binding"));
    }
    for (&t, &b) in types.iter().zip(binding) {
        if b >= binding_limit(domain, t) {
            return Err(entry.err(format!(
                "binding {b} of type `{}`: no controller has that many arguments of it",
                domain.types[t].name
            )));
        }
    }
    if types.len() == 2 && types[0] == types[1] && binding[0] == binding[1] {
        return Err(entry.err("a binary group binds both arguments to the same object"));
    }
    Ok(Group {
        types,
        binding: binding.to_vec(),
    })
}

/// A base's `B{k}` name as its index.
fn base_index(name: &str, bases: usize, entry: &Entry) -> Result<usize, FormatError> {
    name.strip_prefix('B')
        .and_then(|k| k.parse::<usize>().ok())
        .filter(|&k| k >= 1 && k <= bases)
        .map(|k| k - 1)
        .ok_or_else(|| entry.err(format!("no base `{name}`")))
}

/// Builds the pool of a manifest's body (`pool.json`'s, or the `pool` of a model) with its
/// weights. Every field is checked against the spec: types, bindings, effect vectors, the
/// formula of each candidate against its base, input widths against the feature layout,
/// tensor shapes.
pub fn decode(
    domain: &Domain,
    body: &PoolBody,
    weights: &Loaded,
    file: &str,
) -> Result<Pool, FormatError> {
    let mut pool = Pool::default();
    for (k, b) in body.bases.iter().enumerate() {
        let entry = Entry::new(file, format!("base B{}", k + 1));
        let group = group_of(domain, &b.types, &b.binding, &entry)?;
        let vector = effect_vector(domain, &b.effects, &entry, "effects")?;
        let input = b.ablations.input();
        if b.ablations.list().iter().any(|a| {
            !matches!(
                a,
                crate::ablation::Ablation::AbsDifferences | crate::ablation::Ablation::Clamp
            )
        }) {
            return Err(entry.err(format!(
                "ablations `{}`: a base records only abs-differences and clamp",
                b.ablations.names()
            )));
        }
        let shape = Encoder::with_input(domain, &group, input).cloud_shape();
        let width = shape.width();
        if b.input_width != width {
            return Err(entry.err(format!(
                "input_width {} does not match the spec's feature layout ({width})",
                b.input_width
            )));
        }
        let mut classifier =
            weights.classifier_of(&format!("B{}", k + 1), shape, b.hidden, b.val_loss as f32)?;
        share_encoder(&mut classifier, pool.bases.iter().map(|b| &b.classifier));
        classifier.activation = b.activation;
        classifier.normaliser.clamp = input.clamp;
        pool.bases.push(Base {
            group,
            vector,
            classifier,
            input,
        });
    }
    for (i, c) in body.candidates.iter().enumerate() {
        let entry = Entry::new(file, format!("candidate {}", i + 1));
        let base = base_index(&c.base, pool.bases.len(), &entry)?;
        let bg = &pool.bases[base].group;
        let arity = bg.types.len();
        if c.quantified.len() != arity {
            return Err(entry.err(format!(
                "`quantified` has {} entries for a base of {arity} arguments",
                c.quantified.len()
            )));
        }
        let mut quantified = [None, None];
        quantified[..arity].copy_from_slice(&c.quantified);
        // A quantified unary base is nullary (the Grammar baseline's `forall x. B(x)`).
        let qs: Vec<Quantifier> = quantified.iter().flatten().copied().collect();
        if qs.len() == 2 && qs[0] != qs[1] {
            return Err(entry.err("both arguments quantified must use the same quantifier"));
        }
        let form = Form {
            negated: c.negated,
            quantified,
        };
        let types = type_ids(domain, &c.types, &entry, "types")?;
        let expect: Vec<usize> = form.free(arity).iter().map(|&k| bg.types[k]).collect();
        if types != expect {
            return Err(entry.err("its types are not the free arguments of its base"));
        }
        if c.binding.len() != types.len()
            || types
                .iter()
                .zip(&c.binding)
                .any(|(&t, &b)| b >= binding_limit(domain, t))
        {
            return Err(entry.err("a bad binding"));
        }
        pool.predicates.push(Invented {
            name: c.name.clone(),
            base,
            form,
            types,
            binding: c.binding.clone(),
            vector: effect_vector(domain, &c.effects, &entry, "effects")?,
            guidance: c.guidance,
            agreement: c.agreement.as_ref().map(|a| Agreement {
                predicate: a.predicate.clone(),
                order: a.args.clone(),
                fraction: a.fraction,
            }),
        });
    }
    for (i, g) in body.groups.iter().enumerate() {
        let entry = Entry::new(file, format!("group {}", i + 1));
        let group = group_of(domain, &g.types, &g.binding, &entry)?;
        let tried = g
            .tried
            .iter()
            .enumerate()
            .map(|(j, t)| {
                let te = Entry::new(file, format!("group {} vector {}", i + 1, j + 1));
                Ok((
                    effect_vector(domain, &t.effects, &te, "effects")?,
                    t.guidance,
                    t.val_loss as f32,
                    t.accepted,
                ))
            })
            .collect::<Result<Vec<_>, FormatError>>()?;
        pool.groups.push(GroupReport {
            group,
            evaluated: g.evaluated,
            accepted: g.accepted,
            induced: g.induced,
            seconds: g.seconds.unwrap_or(0.0),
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
) -> Result<Pool, FormatError> {
    let file = "pool.json";
    let hash = crate::model_file::spec_hash(spec_text);
    let m: PoolManifest = parse(manifest, file, Artifact::Pool, SCHEMA, Some(&hash))?;
    if m.domain != domain.name {
        return Err(Entry::new(file, "the pool").err(format!(
            "a pool of another domain (`{}`), not `{}`",
            m.domain, domain.name
        )));
    }
    let w = Loaded::parse(weights, "pool.safetensors")?;
    let body = PoolBody {
        candidates: m.candidates,
        bases: m.bases,
        groups: m.groups,
    };
    decode(domain, &body, &w, file)
}

/// Schema tag of an invention checkpoint's group file.
pub const GROUP_SCHEMA: &str = "ivntr.group/2";

/// One group's search result as a checkpoint: JSON and safetensors bytes (the accepted
/// candidates' classifiers as `C{k}`). Losses are stored as their bits as well, so a resumed
/// run rebuilds the pool byte for byte.
pub fn encode_group(domain: &Domain, r: &GroupResult) -> Result<(String, Vec<u8>), Error> {
    let mut named = Named::default();
    let mut candidates = Vec::new();
    for (k, a) in r.accepted.iter().enumerate() {
        let c = &a.classifier;
        named.push_classifier(&format!("C{}", k + 1), c)?;
        candidates.push(CheckpointCandidate {
            effects: effects(domain, &a.vector),
            guidance: a.guidance,
            val_loss_bits: c.val_loss.to_bits(),
            hidden: c.hidden(),
            input_width: c.width(),
        });
    }
    let g = &r.report;
    let file = GroupCheckpoint {
        schema: GROUP_SCHEMA.into(),
        types: type_names(domain, &g.group.types),
        binding: g.group.binding.clone(),
        evaluated: g.evaluated,
        accepted: g.accepted,
        seconds: g.seconds,
        induced: g.induced,
        tried: g
            .tried
            .iter()
            .map(|(v, guidance, loss, accepted)| CheckpointTried {
                effects: effects(domain, v),
                guidance: *guidance,
                val_loss_bits: loss.to_bits(),
                accepted: *accepted,
            })
            .collect(),
        candidates,
    };
    let mut text =
        serde_json::to_string(&file).map_err(|e| Error::Msg(format!("checkpoint: {e}")))?;
    text.push('\n');
    Ok((text, named.serialize()?))
}

/// Gives `c` the point encoder of an earlier base that computes the same embeddings, so that
/// the bases of a group share one (and its cache, [`crate::pointnet`]) as they did when
/// invented.
fn share_encoder<'a>(c: &mut Classifier, earlier: impl IntoIterator<Item = &'a Classifier>) {
    let Some(mine) = &c.clouds else {
        return;
    };
    if let Some(theirs) = earlier
        .into_iter()
        .filter_map(|b| b.clouds.as_ref())
        .find(|e| e.same_as(mine))
    {
        c.clouds = Some(theirs.clone());
    }
}

/// Reads a group checkpoint written by [`encode_group`].
pub fn decode_group(domain: &Domain, text: &str, bytes: &[u8]) -> Result<GroupResult, FormatError> {
    let file = "group checkpoint";
    let g: GroupCheckpoint = parse(text, file, Artifact::Checkpoint, GROUP_SCHEMA, None)?;
    let entry = Entry::new(file, "the group");
    let group = group_of(domain, &g.types, &g.binding, &entry)?;
    let tried = g
        .tried
        .iter()
        .map(|t| {
            let te = Entry::new(file, "a tried vector");
            Ok((
                effect_vector(domain, &t.effects, &te, "effects")?,
                t.guidance,
                f32::from_bits(t.val_loss_bits),
                t.accepted,
            ))
        })
        .collect::<Result<Vec<_>, FormatError>>()?;
    let w = Loaded::parse(bytes, "group checkpoint weights")?;
    // The checkpoint's key binds it to the invention settings, the input encoding among them;
    // here the width need only be one an encoding of the group has.
    let shapes: Vec<crate::clouds::CloudShape> = [true, false]
        .into_iter()
        .map(|abs_differences| {
            let input = crate::ablation::Input {
                abs_differences,
                clamp: true,
            };
            Encoder::with_input(domain, &group, input).cloud_shape()
        })
        .collect();
    let accepted = g
        .candidates
        .iter()
        .enumerate()
        .map(|(k, c)| {
            let ce = Entry::new(file, format!("candidate {}", k + 1));
            let Some(&shape) = shapes.iter().find(|s| s.width() == c.input_width) else {
                return Err(ce.err("input_width does not match the spec's feature layout"));
            };
            Ok(Accepted {
                vector: effect_vector(domain, &c.effects, &ce, "effects")?,
                guidance: c.guidance,
                classifier: w.classifier_of(
                    &format!("C{}", k + 1),
                    shape,
                    c.hidden,
                    f32::from_bits(c.val_loss_bits),
                )?,
            })
        })
        .collect::<Result<Vec<Accepted>, FormatError>>()?;
    let mut accepted = accepted;
    for k in 1..accepted.len() {
        let (done, rest) = accepted.split_at_mut(k);
        share_encoder(&mut rest[0].classifier, done.iter().map(|a| &a.classifier));
    }
    Ok(GroupResult {
        report: GroupReport {
            group,
            evaluated: g.evaluated,
            accepted: g.accepted,
            induced: g.induced,
            seconds: g.seconds,
            tried,
        },
        accepted,
    })
}
