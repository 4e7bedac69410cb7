//! The JSON manifests of the learner's files as serde structs: the pool (`ivntr.pool/5`,
//! [`PoolManifest`]), the model (`ivntr.model/5`, [`ModelManifest`], which embeds the pool's
//! [`PoolBody`]) and an invention checkpoint's group file (`ivntr.group/2`,
//! [`GroupCheckpoint`]). `docs/formats.md` documents the fields.
//!
//! These are the files' shape only: parsing one checks that every field is there with the
//! right type; [`crate::pool_file`] and [`crate::model_file`] then check the values against
//! the spec (types, bindings, widths, operators' atoms) and build the learner's types. Field
//! order is the files' key order (serde_json keeps it), so a manifest written from a struct is
//! byte-identical to the one the earlier hand-built JSON gave.
//!
//! Losses are f32 in the learner and f64 here: the files have always held the f32 widened to
//! f64 (`0.0011972112115472555`), and narrowing it back on reading gives the same f32.

use crate::classifier::Activation;
use crate::labels::Effect;
use crate::variants::Quantifier;
use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// An effect vector on disk: every controller's name with its effect, in the spec's order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Effects(pub Vec<(String, Effect)>);

impl Serialize for Effects {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (c, e) in &self.0 {
            m.serialize_entry(c, e)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Effects {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        /// Reads the object's entries in file order (duplicates kept, for the checker).
        struct Entries;
        impl<'de> Visitor<'de> for Entries {
            type Value = Effects;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an object from controller names to effects")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Effects, A::Error> {
                let mut v = Vec::new();
                while let Some(entry) = a.next_entry::<String, Effect>()? {
                    v.push(entry);
                }
                Ok(Effects(v))
            }
        }
        d.deserialize_map(Entries)
    }
}

/// A score field that may be `null` (serde_json writes a non-finite f64 as `null`): read back
/// as NaN, as are missing ones.
mod nan_as_null {
    use serde::{Deserialize, Deserializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

fn nan() -> f64 {
    f64::NAN
}

/// `pool.json`: the run's facts, then the pool's body. The body's three fields are spelled out
/// rather than a `#[serde(flatten)]` [`PoolBody`]: through flatten a misshapen field is reported
/// at `.` instead of its path (`bases[0].hidden`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoolManifest {
    /// `ivntr.pool/5`.
    pub schema: String,
    /// The spec's domain name.
    pub domain: String,
    /// The spec's hash (`crate::model_file::spec_hash`).
    pub spec_hash: String,
    /// Seed of the split, the search and the training.
    pub seed: u64,
    /// Demonstrations used.
    pub demos: usize,
    /// Transitions used.
    pub transitions: usize,
    /// The kept candidates.
    pub candidates: Vec<CandidateEntry>,
    /// The base classifiers.
    pub bases: Vec<BaseEntry>,
    /// Every searched group.
    pub groups: Vec<GroupEntry>,
    /// Wall time of the run, in a report only (never in `pool.json`, whose bytes depend on
    /// the inputs and seed alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_seconds: Option<f64>,
}

/// The part of a pool a model embeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoolBody {
    /// The kept candidates.
    pub candidates: Vec<CandidateEntry>,
    /// The base classifiers.
    pub bases: Vec<BaseEntry>,
    /// Every searched group.
    pub groups: Vec<GroupEntry>,
}

/// A base classifier: its group, effect vector and network (weights `B{k}.…`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BaseEntry {
    /// `B{k}` (1-based), its tensors' prefix.
    pub name: String,
    /// The group's types.
    pub types: Vec<String>,
    /// The group's binding.
    pub binding: Vec<usize>,
    /// The effect vector it was trained from.
    pub effects: Effects,
    /// Best validation loss.
    pub val_loss: f64,
    /// Input width (the group's encoding).
    pub input_width: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Hidden activation (`relu` when absent, as files before it was recorded).
    #[serde(default)]
    pub activation: Activation,
    /// Feature pairs encoded as differences (informative).
    pub differences: Vec<(usize, usize)>,
    /// The input encodings switched off for it (`abs-differences`, `clamp`); absent when none
    /// is, as in every file written without `--ablate`.
    #[serde(default, skip_serializing_if = "crate::ablation::Ablations::is_empty")]
    pub ablations: crate::ablation::Ablations,
    /// Its tensors' names (informative).
    pub tensors: Vec<String>,
}

/// A candidate predicate: a base, possibly negated or quantified.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CandidateEntry {
    /// Its name.
    pub name: String,
    /// Its argument types (the base's free ones).
    pub types: Vec<String>,
    /// Its binding.
    pub binding: Vec<usize>,
    /// Its base, `B{k}`.
    pub base: String,
    /// The formula over the base (informative).
    pub formula: String,
    /// Whether the base is negated.
    pub negated: bool,
    /// Per base argument: `forall`, `exists` or `null`.
    pub quantified: Vec<Option<Quantifier>>,
    /// Its effect vector.
    pub effects: Effects,
    /// The search's guidance for its vector.
    pub guidance: f64,
    /// The base's validation loss (informative).
    pub val_loss: f64,
    /// Agreement with the spec's best-matching oracle predicate, when it has oracle ones.
    pub agreement: Option<AgreementEntry>,
}

/// How well a candidate matches an oracle predicate.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AgreementEntry {
    /// The oracle predicate.
    pub predicate: String,
    /// Its arguments in the candidate's order.
    pub args: Vec<usize>,
    /// Fraction of held-out groundings on which they agree.
    pub fraction: f64,
}

/// A searched group and every vector tried on it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GroupEntry {
    /// Its types.
    pub types: Vec<String>,
    /// Its binding.
    pub binding: Vec<usize>,
    /// Vectors evaluated.
    pub evaluated: usize,
    /// Vectors accepted.
    pub accepted: usize,
    /// How many of the vectors tried, the first ones, probes induced.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub induced: usize,
    /// The vectors tried.
    pub tried: Vec<TriedEntry>,
    /// Seconds its search took, in a report only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seconds: Option<f64>,
}

/// One vector tried on a group.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TriedEntry {
    /// The vector.
    pub effects: Effects,
    /// Its guidance.
    pub guidance: f64,
    /// Its classifier's validation loss.
    pub val_loss: f64,
    /// Whether it was accepted.
    pub accepted: bool,
}

/// `model.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ModelManifest {
    /// `ivntr.model/5`.
    pub schema: String,
    /// The spec's domain name.
    pub domain: String,
    /// The spec's hash.
    pub spec_hash: String,
    /// The learning seed.
    pub seed: u64,
    /// The ivntr that learned it.
    pub ivntr_version: String,
    /// The deviations from the reference switched off while learning it (`ivntr run
    /// --ablate`); absent when none is.
    #[serde(default, skip_serializing_if = "crate::ablation::Ablations::is_empty")]
    pub ablations: crate::ablation::Ablations,
    /// The spec's feature layout, checked on loading.
    pub feature_layout: Vec<TypeLayout>,
    /// The model's predicates: given ones, then chosen candidates.
    pub predicates: Vec<PredicateEntry>,
    /// Its operators.
    pub operators: Vec<OperatorEntry>,
    /// One per operator: its sampler, or `null`.
    pub samplers: Vec<Option<SamplerEntry>>,
    /// The pool the predicates come from.
    pub pool: PoolBody,
    /// The selection's score.
    pub selection: SelectionEntry,
}

/// One type of the feature layout.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TypeLayout {
    /// The type.
    #[serde(rename = "type")]
    pub ty: String,
    /// Its width.
    pub width: usize,
    /// `[name, offset, width]` per feature.
    pub features: Vec<(String, usize, usize)>,
}

/// A predicate of the model.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PredicateEntry {
    /// Its name.
    pub name: String,
    /// Its argument types.
    pub types: Vec<String>,
    /// Where it comes from.
    pub source: SourceEntry,
}

/// Where a model predicate comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum SourceEntry {
    /// A given (goal or static) predicate of the spec, by name.
    #[serde(rename = "spec")]
    Spec(String),
    /// A pool candidate, by index.
    #[serde(rename = "pool")]
    Pool(usize),
}

/// A lifted atom: the predicate's index in the model, the operator variables.
pub type AtomEntry = (usize, Vec<usize>);

/// A learned operator.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OperatorEntry {
    /// Its name.
    pub name: String,
    /// Its controller.
    pub controller: String,
    /// `[name, type]` per variable (the controller's arguments).
    pub vars: Vec<(String, String)>,
    /// Preconditions.
    pub pre: Vec<AtomEntry>,
    /// Add effects.
    pub add: Vec<AtomEntry>,
    /// Delete effects.
    pub del: Vec<AtomEntry>,
    /// Variable pairs that must be distinct objects.
    pub distinct: Vec<(usize, usize)>,
}

/// An operator's sampler: a Gaussian regressor (`S{k}.…`) and perhaps an acceptance
/// classifier (`A{k}.…`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SamplerEntry {
    /// Its operator's controller.
    pub controller: String,
    /// Input width (the operator's objects' features).
    pub input_width: usize,
    /// Hidden width.
    pub hidden: usize,
    /// The controller's parameter box.
    pub bounds: Vec<(f64, f64)>,
    /// Final training loss.
    pub loss: f64,
    /// The acceptance classifier, or `null`.
    pub acceptor: Option<AcceptorEntry>,
}

/// A sampler's acceptance classifier.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AcceptorEntry {
    /// Input width (features and parameters).
    pub input_width: usize,
    /// Hidden width.
    pub hidden: usize,
    /// Best validation loss.
    pub val_loss: f64,
}

/// The selection's score and climb (informative; missing or `null` scores read as NaN).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SelectionEntry {
    /// Larger tasks without a skeleton (absent in models before they were scored: 0).
    #[serde(default)]
    pub stuck: f64,
    /// Demonstrations without a skeleton.
    #[serde(default = "nan", deserialize_with = "nan_as_null::deserialize")]
    pub missed: f64,
    /// J by steps.
    #[serde(default = "nan", deserialize_with = "nan_as_null::deserialize")]
    pub by_steps: f64,
    /// Refused groundings allowed.
    #[serde(default = "nan", deserialize_with = "nan_as_null::deserialize")]
    pub unsound: f64,
    /// Nearness of the closest skeletons.
    #[serde(default = "nan", deserialize_with = "nan_as_null::deserialize")]
    pub by_near: f64,
    /// J by length.
    #[serde(default = "nan", deserialize_with = "nan_as_null::deserialize")]
    pub by_length: f64,
    /// The choice added at each step of the climb.
    #[serde(default)]
    pub added: Vec<usize>,
    /// Whether selection rehearsed its set on the larger tasks (`--rehearse`; absent: it did
    /// not, as in every model learned without it).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub rehearsed: bool,
    /// The pool candidates selection was not allowed to choose (`--exclude`; absent: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub excluded: Vec<String>,
    /// The candidates whose classifiers broke the learned operators' frame on the larger
    /// tasks, in order; the kept set was climbed without every candidate on their bases
    /// (absent: the climb's own set was kept).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub repaired: Vec<String>,
}

/// An invention checkpoint's group file: one group's search result. Losses are stored as
/// their bits, so a resumed run rebuilds the pool byte for byte.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GroupCheckpoint {
    /// `ivntr.group/2`.
    pub schema: String,
    /// The group's types.
    pub types: Vec<String>,
    /// Its binding.
    pub binding: Vec<usize>,
    /// Vectors evaluated.
    pub evaluated: usize,
    /// Vectors accepted.
    pub accepted: usize,
    /// Seconds the search took.
    pub seconds: f64,
    /// How many of the vectors tried, the first ones, probes induced.
    pub induced: usize,
    /// The vectors tried.
    pub tried: Vec<CheckpointTried>,
    /// The accepted candidates (weights `C{k}.…`).
    pub candidates: Vec<CheckpointCandidate>,
}

/// A vector tried, in a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointTried {
    /// The vector.
    pub effects: Effects,
    /// Its guidance.
    pub guidance: f64,
    /// Its validation loss's bits.
    pub val_loss_bits: u32,
    /// Whether it was accepted.
    pub accepted: bool,
}

/// An accepted candidate, in a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CheckpointCandidate {
    /// Its vector.
    pub effects: Effects,
    /// Its guidance.
    pub guidance: f64,
    /// Its validation loss's bits.
    pub val_loss_bits: u32,
    /// Hidden width.
    pub hidden: usize,
    /// Input width.
    pub input_width: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}
