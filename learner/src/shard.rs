//! Invention spread over machines: a shard searches a deterministic subset of the groups and
//! keeps their results in a [`GroupStore`]; a merge assembles the pool from every shard's
//! results. The pool is a function of the groups' results in group order
//! ([`crate::pool::assemble`]), so the merged pool is the same bytes as one run's.
//!
//! Group `g` (its index in [`groups_of`]) belongs to shard `g mod N`. Round robin rather than
//! contiguous ranges: the groups are enumerated unary before binary, and the binary ones cost
//! several times more, so ranges would give the last shards all the work.

use crate::classifier::Error;
use crate::group::Group;
use crate::pool::{GroupStore, InventConfig, groups_of, search_one};
use crate::search::SearchProgress;
use crate::transitions::Transitions;
use ivntr_compiler::ir::Domain;

/// Shard `index` of `count` (0-based, as Kubernetes' `JOB_COMPLETION_INDEX`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl Shard {
    /// Whether group `g` (an index into [`groups_of`]) is this shard's.
    pub fn owns(&self, g: usize) -> bool {
        g % self.count == self.index
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl std::str::FromStr for Shard {
    type Err = String;

    /// `I/N` with `0 ≤ I < N`.
    fn from_str(s: &str) -> Result<Self, String> {
        let bad = || format!("`{s}` is not a shard: expected I/N with 0 ≤ I < N, as `0/4`");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// Searches the groups of `shard` (those not already in `store`) and hands each result to
/// `store`. Returns the indices (into [`groups_of`]) of the shard's groups.
pub fn search_shard(
    domain: &Domain,
    t: &Transitions,
    cfg: &InventConfig,
    shard: Shard,
    progress: &(dyn Fn(usize, &Group, SearchProgress) + Sync),
    store: &mut dyn GroupStore,
) -> Result<Vec<usize>, Error> {
    let mut mine = Vec::new();
    for (gi, group) in groups_of(domain, t, cfg).into_iter().enumerate() {
        if !shard.owns(gi) {
            continue;
        }
        mine.push(gi);
        if store
            .load(gi, &group)
            .is_some_and(|r| r.report.group == group)
        {
            continue;
        }
        let r = search_one(domain, t, cfg, gi, &group, progress)?;
        store
            .save(gi, &r)
            .map_err(|e| Error::Msg(format!("keeping a finished group: {e}")))?;
    }
    Ok(mine)
}
