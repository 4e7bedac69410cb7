//! The directory `ivntr baseline --approach gnn|transformer|fosae` writes: `policy.json`
//! (schema `ivntr.policy/1`, [`PolicyManifest`]: the architecture, the spec's hash, the
//! network's sizes, FOSAE's autoencoder sizes, how training went) and `policy.safetensors`
//! (the network as `gnn.…` or `tf.…`, see [`super::gnn`] and [`super::transformer`], FOSAE's
//! autoencoder as `sae.…` ([`super::fosae`]), and the node-row normaliser as `norm.shift`,
//! `norm.scale`).
//!
//! Loading checks the spec's hash and that the graph layout the spec gives today has the sizes
//! the network was trained on, then every tensor's shape; a refusal is a [`FormatError`]
//! naming the field, never a panic.

use super::batch::NetSizes;
use super::fosae::{Sae, SaeSizes};
use super::graph::GraphLayout;
use super::training::{CloneReport, Cloned};
use super::{Architecture, Network};
use crate::classifier::Error;
use crate::format_error::{Artifact, Entry, FormatError, parse};
use crate::model_file::spec_hash;
use crate::pairs::Normaliser;
use crate::tensors::{Loaded, Named};
use ivntr_compiler::ir::Domain;

/// Schema tag of `policy.json`.
pub const SCHEMA: &str = "ivntr.policy/1";

/// Widest latent the loader accepts (the reference's largest is 512).
pub const MAX_HIDDEN: usize = 4096;

/// Most message passes or encoder layers the loader accepts.
pub const MAX_DEPTH: usize = 64;

/// `policy.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyManifest {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The architecture (`gnn`, `transformer` or `fosae`).
    pub approach: String,
    /// The spec's domain name.
    pub domain: String,
    /// [`spec_hash`] of the spec's text.
    pub spec_hash: String,
    /// The training seed.
    pub seed: u64,
    /// Node, edge and global row widths.
    pub node_dim: usize,
    /// Edge row width.
    pub edge_dim: usize,
    /// Global row width (FOSAE: the graph's, then the autoencoder's latent bits).
    pub global_dim: usize,
    /// Argument slots.
    pub slots: usize,
    /// Controllers.
    pub controllers: usize,
    /// Latent width L.
    pub hidden: usize,
    /// Message passes (GNN) or encoder layers (Transformer).
    pub depth: usize,
    /// FOSAE's state autoencoder (absent for the others).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sae: Option<SaeSizes>,
    /// How training went.
    pub training: CloneReport,
}

/// The files of a policy directory, as bytes.
pub struct PolicyFiles {
    /// `policy.json`.
    pub manifest: String,
    /// `policy.safetensors`.
    pub weights: Vec<u8>,
}

/// A trained policy as its two files.
pub fn encode(
    domain: &Domain,
    cloned: &Cloned,
    spec_text: &str,
    seed: u64,
) -> Result<PolicyFiles, Error> {
    let s = cloned.net.sizes();
    let manifest = PolicyManifest {
        schema: SCHEMA.into(),
        approach: cloned.architecture().name().into(),
        domain: domain.name.clone(),
        spec_hash: spec_hash(spec_text),
        seed,
        node_dim: s.node_dim,
        edge_dim: s.edge_dim,
        global_dim: s.global_dim,
        slots: s.slots,
        controllers: s.controllers,
        hidden: s.hidden,
        depth: s.depth,
        sae: cloned.sae.as_ref().map(|a| *a.sizes()),
        training: cloned.report.clone(),
    };
    let mut named = Named::default();
    cloned.net.push(&mut named)?;
    if let Some(sae) = &cloned.sae {
        sae.push(&mut named)?;
    }
    named.push_vec("norm.shift".into(), &cloned.normaliser.shift);
    named.push_vec("norm.scale".into(), &cloned.normaliser.scale);
    Ok(PolicyFiles {
        manifest: serde_json::to_string_pretty(&manifest)
            .map_err(|e| Error::Msg(format!("cannot encode policy.json: {e}")))?,
        weights: named.serialize()?,
    })
}

/// Reads a policy directory's files for `domain` (whose spec text is `spec_text`).
pub fn decode(
    domain: &Domain,
    spec_text: &str,
    manifest: &str,
    weights: &[u8],
) -> Result<Cloned, FormatError> {
    const FILE: &str = "policy.json";
    let m: PolicyManifest = parse(
        manifest,
        FILE,
        Artifact::Policy,
        SCHEMA,
        Some(&spec_hash(spec_text)),
    )?;
    let Some(arch) = Architecture::from_name(&m.approach) else {
        return Err(Entry::new(FILE, "approach").err(format!(
            "`{}` is not a policy this ivntr trains (gnn, transformer, fosae)",
            m.approach
        )));
    };
    let layout = GraphLayout::new(domain);
    let sae = match (arch, m.sae) {
        (Architecture::Fosae, Some(sizes)) => Some(check_sae(&layout, sizes)?),
        (Architecture::Fosae, None) => {
            return Err(Entry::new(FILE, "sae").err("missing: a fosae policy has an autoencoder"));
        }
        (_, Some(_)) => {
            return Err(Entry::new(FILE, "sae").err(format!(
                "only a fosae policy has an autoencoder, not a {} one",
                m.approach
            )));
        }
        (_, None) => None,
    };
    let latent = sae.map_or(0, |s| s.latent());
    let expected = [
        ("node_dim", m.node_dim, layout.node_dim),
        ("edge_dim", m.edge_dim, layout.edge_dim),
        ("global_dim", m.global_dim, layout.global_dim + latent),
        ("slots", m.slots, layout.slots),
        ("controllers", m.controllers, layout.controllers),
    ];
    for (field, found, want) in expected {
        if found != want {
            return Err(Entry::new(FILE, field).err(format!(
                "{found}, but the spec's graphs have {want}: the policy was trained on another version of the domain"
            )));
        }
    }
    if !(1..=MAX_HIDDEN).contains(&m.hidden) {
        return Err(Entry::new(FILE, "hidden").err(format!("{} (1 to {MAX_HIDDEN})", m.hidden)));
    }
    if m.depth > MAX_DEPTH {
        return Err(Entry::new(FILE, "depth").err(format!("{} (at most {MAX_DEPTH})", m.depth)));
    }
    if arch == Architecture::Transformer && !m.hidden.is_multiple_of(super::transformer::HEADS) {
        return Err(Entry::new(FILE, "hidden").err(format!(
            "{} is not a multiple of the Transformer's {} heads",
            m.hidden,
            super::transformer::HEADS
        )));
    }
    let file = Loaded::parse(weights, "policy.safetensors")?;
    let sizes = NetSizes {
        node_dim: m.node_dim,
        edge_dim: m.edge_dim,
        global_dim: m.global_dim,
        slots: m.slots,
        controllers: m.controllers,
        hidden: m.hidden,
        depth: m.depth,
    };
    let net = Network::load(arch, &file, sizes)?;
    let sae = match sae {
        Some(sizes) => Some(Sae::load(&file, sizes)?),
        None => None,
    };
    let shift = file.vector("norm.shift", m.node_dim)?;
    let scale = file.vector("norm.scale", m.node_dim)?;
    if scale.contains(&0.0) {
        return Err(crate::tensors::WeightsError::ZeroScale {
            file: "policy.safetensors".into(),
            name: "norm.scale".into(),
        }
        .into());
    }
    Ok(Cloned {
        layout,
        normaliser: Normaliser {
            shift,
            scale,
            clamp: true,
        },
        net,
        sae,
        report: m.training,
    })
}

/// Most predicate units, objects per unit, bits per unit or objects the loader accepts in an
/// autoencoder (the reference's largest: 8, 3, 8, 8).
pub const MAX_SAE: usize = 4096;

/// FOSAE's autoencoder sizes, checked against the spec's graphs and the loader's bounds.
fn check_sae(layout: &GraphLayout, s: SaeSizes) -> Result<SaeSizes, FormatError> {
    const FILE: &str = "policy.json";
    let fixed = [
        ("sae.input", s.input, layout.node_dim),
        ("sae.state", s.state, layout.state_width()),
    ];
    for (field, found, want) in fixed {
        if found != want {
            return Err(Entry::new(FILE, field).err(format!(
                "{found}, but the spec's graphs have {want}: the policy was trained on another version of the domain"
            )));
        }
    }
    let bounded = [
        ("sae.units", s.units, MAX_SAE),
        ("sae.arity", s.arity, MAX_SAE),
        ("sae.predicates", s.predicates, MAX_SAE),
        ("sae.max_objects", s.max_objects, MAX_SAE),
        ("sae.hidden", s.hidden, MAX_HIDDEN),
    ];
    for (field, found, max) in bounded {
        if !(1..=max).contains(&found) {
            return Err(Entry::new(FILE, field).err(format!("{found} (1 to {max})")));
        }
    }
    Ok(s)
}
