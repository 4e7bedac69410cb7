//! Invention checkpoints: each finished group's search is kept in a directory as it completes,
//! so an interrupted `invent`, `learn` or `run` continues where it stopped and produces the
//! same bytes as an uninterrupted run (the pool is a function of the groups' results).
//!
//! The directory holds `key` (what the checkpoint is of: the spec, the demonstrations, the seed
//! and the invention settings, hashed) and per finished group `group-NNN.json` with
//! `group-NNN.safetensors`. A checkpoint of other inputs is discarded, not resumed.

use crate::fail::{Failure, write_atomic};
use ivntr_compiler::ir::Domain;
use ivntr_learner::group::Group;
use ivntr_learner::pool::{GroupResult, GroupStore};
use ivntr_learner::pool_file;
use std::path::{Path, PathBuf};

/// A checkpoint directory for one invention run.
pub struct Checkpoint<'d> {
    dir: PathBuf,
    domain: &'d Domain,
    /// Groups loaded from an earlier run, for the report.
    pub resumed: usize,
}

/// FNV-1a 64 over several byte strings, each length-prefixed.
pub fn key(parts: &[&[u8]]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut mix = |b: u8| {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for p in parts {
        for b in (p.len() as u64).to_le_bytes() {
            mix(b);
        }
        for &b in *p {
            mix(b);
        }
    }
    format!("{h:016x}")
}

impl<'d> Checkpoint<'d> {
    /// Opens (or starts) the checkpoint at `dir` for the inputs hashed to `key`; a checkpoint of
    /// other inputs there is removed.
    pub fn open(dir: &Path, domain: &'d Domain, key: &str) -> Result<Self, Failure> {
        let key_file = dir.join("key");
        let same = std::fs::read_to_string(&key_file).is_ok_and(|k| k.trim() == key);
        if !same && dir.exists() {
            std::fs::remove_dir_all(dir).map_err(|e| {
                Failure::user(format!(
                    "cannot remove the stale checkpoint `{}`: {e}",
                    dir.display()
                ))
            })?;
        }
        std::fs::create_dir_all(dir)
            .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", dir.display())))?;
        if !same {
            write_atomic(&key_file, format!("{key}\n").as_bytes())?;
        }
        Ok(Checkpoint {
            dir: dir.to_path_buf(),
            domain,
            resumed: 0,
        })
    }

    /// The checkpoint-format directory `dir` as it is, to read (an invention shard whose key
    /// the caller has checked): nothing is removed or written.
    pub fn existing(dir: &Path, domain: &'d Domain) -> Self {
        Checkpoint {
            dir: dir.to_path_buf(),
            domain,
            resumed: 0,
        }
    }

    fn paths(&self, index: usize) -> (PathBuf, PathBuf) {
        (
            self.dir.join(format!("group-{index:03}.json")),
            self.dir.join(format!("group-{index:03}.safetensors")),
        )
    }

    /// Removes the checkpoint (after its run's output is written).
    pub fn remove(self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

impl GroupStore for Checkpoint<'_> {
    fn load(&mut self, index: usize, group: &Group) -> Option<GroupResult> {
        let (json, weights) = self.paths(index);
        let text = std::fs::read_to_string(json).ok()?;
        let bytes = std::fs::read(weights).ok()?;
        let r = pool_file::decode_group(self.domain, &text, &bytes).ok()?;
        if r.report.group != *group {
            return None;
        }
        self.resumed += 1;
        Some(r)
    }

    fn save(
        &mut self,
        index: usize,
        result: &GroupResult,
    ) -> Result<(), ivntr_learner::pool::StoreError> {
        let (json, weights) = self.paths(index);
        let (text, bytes) =
            pool_file::encode_group(self.domain, result).map_err(|e| e.to_string())?;
        // Weights first: a group file on disk always names weights that are there.
        write_atomic(&weights, &bytes).map_err(|f| f.message)?;
        write_atomic(&json, text.as_bytes()).map_err(|f| f.message.into())
    }
}

/// The checkpoint directory of an output directory: its hidden sibling `.NAME.checkpoint`.
pub fn beside(output: &Path) -> PathBuf {
    let name = output
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    output
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .join(format!(".{name}.checkpoint"))
}
