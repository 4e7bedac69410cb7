//! `ivntr invent --shard I/N` and `ivntr pool merge`: invention spread over processes or
//! machines ([`ivntr_learner::shard`]).
//!
//! A shard directory is a checkpoint-format directory ([`crate::checkpoint`]: `key` and one
//! `group-NNN.json` + `.safetensors` per finished group) with a `shard.json` manifest. An
//! interrupted shard continues where it stopped when run again. The merge recomputes the key
//! from its own arguments, so shards of other inputs (another spec, demonstrations file, seed
//! or budget) are refused rather than mixed.

use crate::checkpoint::Checkpoint;
use crate::fail::{Failure, write_atomic};
use crate::invent::{
    GroupBars, InventArgs, InventCmd, checkpoint_key, invent_config, read_demos, write_pool,
};
use crate::load;
use crate::output::{Kind, check_replaceable};
use ivntr_learner::group::Group;
use ivntr_learner::pool::{GroupResult, GroupStore, StoreError, groups_of, invent_with};
use ivntr_learner::pool_file::RunInfo;
use ivntr_learner::shard::{Shard, search_shard};
use ivntr_learner::transitions::Transitions;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Schema of `shard.json`.
pub const SHARD_SCHEMA: &str = "ivntr.shard/1";

/// The manifest of a shard directory.
#[derive(serde::Serialize, serde::Deserialize, Debug)]
struct ShardManifest {
    schema: String,
    domain: String,
    /// `I/N`.
    shard: String,
    /// The inputs' key (as the checkpoint's): spec, demonstrations, settings.
    key: String,
    /// The indices of the groups this shard searches.
    groups: Vec<usize>,
    /// Whether every one of them is finished.
    complete: bool,
}

fn write_manifest(dir: &Path, m: &ShardManifest) -> Result<(), Failure> {
    let mut text = serde_json::to_string_pretty(m)
        .map_err(|e| Failure::user(format!("cannot encode the shard manifest: {e}")))?;
    text.push('\n');
    write_atomic(&dir.join("shard.json"), text.as_bytes())
}

/// `ivntr invent --shard I/N`: searches the shard's groups into the output directory.
pub fn invent_shard(cmd: &InventCmd, shard: Shard) -> Result<(), Failure> {
    let args = &cmd.args;
    let output = cmd.output.as_path();
    if args.json {
        return Err(Failure::user(
            "a shard writes no pool to report: pass --json to `ivntr pool merge` instead",
        ));
    }
    let src = load::source(&cmd.spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    check_replaceable(output, Kind::Shard, args.force)?;
    let (parsed, bytes) = read_demos(&domain, &cmd.demos, args.max_demos)?;
    let cfg = invent_config(&domain, args)?;
    let key = checkpoint_key(&src.text, &bytes, &cfg);
    // The shard directory is its own checkpoint: of other inputs, it is started afresh.
    let mut store = Checkpoint::open(output, &domain, &key)?;
    let t = Transitions::from_demos(&parsed, cfg.unary.seed);
    let all = groups_of(&domain, &t, &cfg);
    let mut manifest = ShardManifest {
        schema: SHARD_SCHEMA.into(),
        domain: domain.name.clone(),
        shard: shard.to_string(),
        key,
        groups: (0..all.len()).filter(|&g| shard.owns(g)).collect(),
        complete: false,
    };
    write_manifest(output, &manifest)?;
    let bars = GroupBars::new(&domain, &cfg, args.quiet);
    let mine: Vec<Group> = manifest.groups.iter().map(|&g| all[g].clone()).collect();
    bars.start(&mine);
    let start = std::time::Instant::now();
    // The bars are indexed by position among the shard's groups.
    let position = |g: usize| manifest.groups.iter().position(|&x| x == g).unwrap_or(0);
    search_shard(
        &domain,
        &t,
        &cfg,
        shard,
        &|g, group, p| bars.update(position(g), group, p),
        &mut store,
    )
    .map_err(|e| Failure::user(format!("training failed: {e}")))?;
    bars.finish();
    manifest.complete = true;
    write_manifest(output, &manifest)?;
    eprintln!(
        "{}: shard {shard}: {} of {} groups in {:.1} s ({} resumed) → {}; merge the {} shards with `ivntr pool merge`",
        domain.name,
        manifest.groups.len(),
        all.len(),
        start.elapsed().as_secs_f64(),
        store.resumed,
        output.display(),
        shard.count
    );
    Ok(())
}

/// `ivntr pool …`
#[derive(clap::Args, Debug)]
pub struct PoolCmd {
    #[command(subcommand)]
    pub command: PoolCommand,
}

/// Subcommands of `ivntr pool`.
#[derive(clap::Subcommand, Debug)]
pub enum PoolCommand {
    /// Combine the shards of `ivntr invent --shard I/N` into the pool one `ivntr invent` run
    /// writes (the same bytes). Pass the spec, demonstrations and settings the shards ran with.
    Merge(MergeCmd),
}

/// The options of `ivntr pool merge`.
#[derive(clap::Args, Debug)]
pub struct MergeCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// The demonstrations file the shards were invented from.
    #[arg(long)]
    pub demos: PathBuf,
    /// Output directory of the pool (created if missing).
    #[arg(short, long)]
    pub output: PathBuf,
    /// The shard directories, all N of them, in any order.
    #[arg(required = true, num_args = 1..)]
    pub shards: Vec<PathBuf>,
    #[command(flatten)]
    pub args: InventArgs,
}

/// Group results already read, handed to invention in place of a search.
struct Loaded(BTreeMap<usize, GroupResult>);

impl GroupStore for Loaded {
    fn load(&mut self, index: usize, group: &Group) -> Option<GroupResult> {
        self.0.remove(&index).filter(|r| r.report.group == *group)
    }
    fn save(&mut self, _: usize, _: &GroupResult) -> Result<(), StoreError> {
        // Only reached if a group were missing, which the merge checks before.
        Err("a merge searches no group".into())
    }
}

/// `ivntr pool merge`
pub fn merge_cmd(cmd: &MergeCmd) -> Result<(), Failure> {
    let args = &cmd.args;
    let src = load::source(&cmd.spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    check_replaceable(&cmd.output, Kind::Pool, args.force)?;
    let (parsed, bytes) = read_demos(&domain, &cmd.demos, args.max_demos)?;
    let cfg = invent_config(&domain, args)?;
    let key = checkpoint_key(&src.text, &bytes, &cfg);
    let mut by_index: BTreeMap<usize, &Path> = BTreeMap::new();
    let mut count = None;
    for dir in &cmd.shards {
        let path = dir.join("shard.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Failure::user(format!(
                "`{}` is not a shard directory (cannot read shard.json: {e})",
                dir.display()
            ))
        })?;
        let m: ShardManifest = serde_json::from_str(&text)
            .map_err(|e| Failure::user(format!("`{}`: {e}", path.display())))?;
        if m.schema != SHARD_SCHEMA {
            return Err(Failure::user(format!(
                "`{}` has schema `{}`; this ivntr reads `{SHARD_SCHEMA}`",
                path.display(),
                m.schema
            )));
        }
        let shard: Shard = m
            .shard
            .parse()
            .map_err(|e| Failure::user(format!("`{}`: {e}", path.display())))?;
        if m.key != key {
            return Err(Failure::user(format!(
                "shard {shard} in `{}` was invented from other inputs than this merge's: pass the spec, --demos, --seed, --max-demos and budgets the shards ran with",
                dir.display()
            )));
        }
        if !m.complete {
            return Err(Failure::user(format!(
                "shard {shard} in `{}` is unfinished: run its `ivntr invent --shard {shard}` again (it continues where it stopped)",
                dir.display()
            )));
        }
        if *count.get_or_insert(shard.count) != shard.count {
            return Err(Failure::user(format!(
                "shard {shard} in `{}` is one of {} shards, the others of {}",
                dir.display(),
                shard.count,
                count.unwrap_or(0)
            )));
        }
        if let Some(other) = by_index.insert(shard.index, dir) {
            return Err(Failure::user(format!(
                "shard {shard} is given twice: `{}` and `{}`",
                other.display(),
                dir.display()
            )));
        }
    }
    let count = count.unwrap_or(0);
    let missing: Vec<String> = (0..count)
        .filter(|i| !by_index.contains_key(i))
        .map(|i| format!("{i}/{count}"))
        .collect();
    if !missing.is_empty() {
        return Err(Failure::user(format!(
            "missing shard{} {}: a merge needs all {count}",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", ")
        )));
    }
    let t = Transitions::from_demos(&parsed, cfg.unary.seed);
    let mut loaded = BTreeMap::new();
    for (g, group) in groups_of(&domain, &t, &cfg).iter().enumerate() {
        let dir = by_index[&(g % count)];
        let mut store = Checkpoint::existing(dir, &domain);
        let Some(r) = store.load(g, group) else {
            return Err(Failure::user(format!(
                "shard {}/{count} in `{}` lacks the results of group {g}, or they are damaged: run that shard again",
                g % count,
                dir.display()
            )));
        };
        loaded.insert(g, r);
    }
    let start = std::time::Instant::now();
    let pool = invent_with(&domain, &t, &cfg, &|_, _, _| {}, &mut Loaded(loaded))
        .map_err(|e| Failure::user(format!("merging the shards failed: {e}")))?;
    // The searches' time, as one run would report it (the merge itself only assembles).
    let searched: f64 = pool.groups.iter().map(|g| g.seconds).sum();
    let info = RunInfo {
        seed: args.seed,
        demos: parsed.len(),
        transitions: t.all.len(),
        spec_hash: ivntr_learner::model_file::spec_hash(&src.text),
    };
    write_pool(
        &domain,
        &pool,
        &info,
        &cmd.output,
        args,
        searched + start.elapsed().as_secs_f64(),
    )
}
