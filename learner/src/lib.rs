//! Neural predicate invention (IVNTR, paper §IV-A/B): predicate classifiers trained from the
//! effect vectors they are meant to have.
//!
//! Built so far: transitions from demonstrations with a seeded train/validation split
//! ([`transitions`]), typed predicate groups with their variable bindings ([`group`]), a group's
//! grounding pairs built once for all its candidates ([`pairs`]), effect vectors and the labels
//! they give ([`labels`]), classifier training in candle ([`training`], [`classifier`]), the
//! effect-vector tree search ([`search`]), negated and quantified variants ([`variants`]), and
//! the whole run with its pool, equivalence pruning and oracle agreement ([`pool`]), written as
//! a manifest and safetensors ([`pool_file`]). From the pool to a planner: selection by the
//! planning objective ([`selection`]), operators ([`operators`]), samplers ([`samplers`] with
//! their acceptance classifiers, [`acceptance`]), the model as the planner's abstraction and
//! sampler ([`model`]) and its directory on disk ([`model_file`]). Baselines: Random
//! ([`random`]) and behaviour-cloned GNN and Transformer policies ([`policy`]).
//!
//! This is the only crate that links candle.

pub mod ablation;
pub mod acceptance;
pub mod advice;
pub mod agreement;
pub mod approach;
pub mod classifier;
pub mod clouds;
pub mod consistency;
pub mod dense;
pub mod feasibility;
pub mod format_error;
pub mod grammar;
pub mod group;
pub mod ids;
pub mod labels;
pub mod larger;
pub mod manifest;
pub mod model;
pub mod model_file;
pub mod operators;
pub mod pairs;
pub mod pipeline;
pub mod pointnet;
pub mod policy;
pub mod pool;
pub mod pool_file;
pub mod poses;
pub mod random;
pub mod rehearsal;
pub mod relaxation;
pub mod repair;
pub mod samplers;
pub mod search;
pub mod selection;
pub mod shard;
pub mod tensors;
pub mod training;
pub mod transitions;
pub mod variants;
