//! `ivntr invent`: neural predicate invention from a demonstrations file, written as a pool
//! (manifest + safetensors) with a report of what each candidate is.

use crate::fail::Failure;
use crate::load;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use ivntr_learner::group::Group;
use ivntr_learner::labels::Effect;
use ivntr_learner::pool::{GroupStore, InventConfig, Pool, groups_of, invent_with};
use ivntr_learner::pool_file::{self, RunInfo};
use ivntr_learner::search::SearchProgress;
use ivntr_learner::transitions::Transitions;
use std::io::IsTerminal;
use std::path::Path;
use std::sync::Mutex;

/// The options of `ivntr invent`.
#[derive(clap::Args, Debug)]
pub struct InventCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// A demonstrations file (from `ivntr demos`).
    #[arg(long)]
    pub demos: std::path::PathBuf,
    /// Output directory (created if missing).
    #[arg(short, long)]
    pub output: std::path::PathBuf,
    /// Search only shard I of N (0-based): the groups whose index is I mod N. OUTPUT then
    /// holds the shard's group results (shard.json), not a pool; `ivntr pool merge` combines
    /// the N shards into the pool one run would write, byte for byte.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<ivntr_learner::shard::Shard>,
    #[command(flatten)]
    pub args: crate::invent::InventArgs,
}

/// Overrides of the invention budgets (otherwise the spec's `learn` settings or the defaults).
#[derive(clap::Args, Debug, Clone, Default)]
pub struct Budgets {
    /// Candidate vectors per unary group.
    #[arg(long)]
    pub unary_budget: Option<usize>,
    /// Candidate vectors per binary group.
    #[arg(long)]
    pub binary_budget: Option<usize>,
    /// Training steps of a binary candidate.
    #[arg(long)]
    pub binary_steps: Option<usize>,
    /// Pretraining steps of a point-cloud encoder (groups over types with clouds; default 500).
    #[arg(long)]
    pub encoder_steps: Option<usize>,
}

/// Settings of `ivntr invent` beyond the spec and files.
#[derive(clap::Args, Debug, Clone)]
pub struct InventArgs {
    /// Seed of the train/validation split, the search and the training.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Use only the first N demonstrations of the file.
    #[arg(long)]
    pub max_demos: Option<usize>,
    #[command(flatten)]
    pub budgets: Budgets,
    #[command(flatten)]
    pub ablate: crate::ablate::AblateArgs,
    /// Worker threads (default: the machine's cores). The result does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Selection rehearses its set on the larger tasks and climbs again where that charges it
    /// (`learn` and `run`; experimental, off by default: docs/deviations.md).
    #[arg(long)]
    pub rehearse: bool,
    /// Invention's probes also propose the vectors of conjunctions of two or three of them
    /// (experimental, off by default: docs/deviations.md).
    #[arg(long)]
    pub conjunctions: bool,
    /// Print the report as one JSON object (the manifest) on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
    /// Replace the output directory even if it holds something other than an earlier output of
    /// this command.
    #[arg(long)]
    pub force: bool,
}

/// Reads and validates a demonstrations file, keeping the first `max` if given; also returns
/// the file's bytes (what a checkpoint is keyed on).
pub fn read_demos(
    domain: &ivntr_compiler::ir::Domain,
    demos: &Path,
    max: Option<usize>,
) -> Result<(Vec<ivntr_planner::demos::Demo>, Vec<u8>), Failure> {
    let bytes = crate::load::read_bounded(demos, crate::load::MAX_DATA_BYTES)?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| Failure::user(format!("`{}` is not UTF-8 text", demos.display())))?;
    let mut parsed = ivntr_planner::demos::parse(domain, text)
        .map_err(|e| Failure::user(format!("`{}`: {e}", demos.display())))?;
    if let Some(n) = max {
        parsed.truncate(n);
    }
    if parsed.is_empty() {
        return Err(Failure::user(format!(
            "`{}` holds no demonstrations",
            demos.display()
        )));
    }
    let mut key = bytes.clone();
    key.extend_from_slice(format!("{max:?}").as_bytes());
    Ok((parsed, key))
}

/// The invention settings of a run: the spec's `learn` settings and the budget overrides.
pub fn invent_config(
    domain: &ivntr_compiler::ir::Domain,
    args: &InventArgs,
) -> Result<InventConfig, Failure> {
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if threads == 0 {
        return Err(Failure::user("--threads must be at least 1"));
    }
    let mut cfg = InventConfig::for_domain(domain, args.seed, threads);
    // A budget given on the command line is the budget of every group.
    if let Some(b) = args.budgets.unary_budget {
        cfg.unary.budget = b;
        cfg.unary.rows_budget = 0;
    }
    if let Some(b) = args.budgets.binary_budget {
        cfg.binary.budget = b;
        cfg.binary.rows_budget = 0;
    }
    if let Some(s) = args.budgets.binary_steps {
        cfg.binary.train.steps = s;
    }
    if let Some(s) = args.budgets.encoder_steps {
        if s == 0 {
            return Err(Failure::user("--encoder-steps must be at least 1"));
        }
        cfg.unary.encoder.steps = s;
        cfg.binary.encoder.steps = s;
    }
    cfg.unary.conjunctions = args.conjunctions;
    cfg.binary.conjunctions = args.conjunctions;
    Ok(cfg.ablate(&args.ablate.ablations()))
}

/// What an invention checkpoint is of: the spec, the demonstrations, and every setting that
/// changes the result (not the thread count, which does not).
pub fn checkpoint_key(spec_text: &str, demos: &[u8], cfg: &InventConfig) -> String {
    let mut c = cfg.clone();
    c.unary.threads = 0;
    c.binary.threads = 0;
    crate::checkpoint::key(&[
        spec_text.as_bytes(),
        demos,
        format!("{c:?}").as_bytes(),
        ivntr_learner::pool_file::GROUP_SCHEMA.as_bytes(),
    ])
}

/// Invention's progress bars: one per group, each counting the group's candidate vectors.
pub struct GroupBars<'d> {
    domain: &'d ivntr_compiler::ir::Domain,
    budgets: (usize, usize),
    quiet: bool,
    multi: MultiProgress,
    bars: Mutex<Vec<ProgressBar>>,
}

impl<'d> GroupBars<'d> {
    /// No bars yet; hidden when `quiet` or stderr is not a terminal.
    pub fn new(domain: &'d ivntr_compiler::ir::Domain, cfg: &InventConfig, quiet: bool) -> Self {
        GroupBars {
            domain,
            budgets: (cfg.unary.budget, cfg.binary.budget),
            quiet: quiet || !std::io::stderr().is_terminal(),
            multi: MultiProgress::new(),
            bars: Mutex::new(Vec::new()),
        }
    }

    /// One bar per group invention is about to search.
    pub fn start(&self, groups: &[Group]) {
        let bars = groups
            .iter()
            .map(|g| {
                if self.quiet {
                    return ProgressBar::hidden();
                }
                let budget = if g.types.len() == 2 {
                    self.budgets.1
                } else {
                    self.budgets.0
                };
                let bar = self.multi.add(ProgressBar::new(budget as u64));
                bar.set_style(
                    ProgressStyle::with_template(
                        "{prefix:<28} [{bar:24}] {pos}/{len} {msg} ({elapsed})",
                    )
                    .unwrap_or_else(|_| ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                let names: Vec<String> = g
                    .types
                    .iter()
                    .zip(&g.binding)
                    .map(|(t, b)| format!("{}#{b}", self.domain.types[*t].name))
                    .collect();
                bar.set_prefix(format!("({})", names.join(", ")));
                bar
            })
            .collect();
        if let Ok(mut b) = self.bars.lock() {
            *b = bars;
        }
    }

    /// Group `index` has evaluated `p.evaluated` candidate vectors.
    pub fn update(&self, index: usize, _: &Group, p: SearchProgress) {
        if let Some(bar) = self.bars.lock().ok().and_then(|b| b.get(index).cloned()) {
            // A group's budget grows with its rows (`SearchConfig::for_group`).
            bar.set_length(p.budget as u64);
            bar.set_position(p.evaluated as u64);
            bar.set_message(format!("{} accepted", p.accepted));
            if p.evaluated >= p.budget {
                bar.finish();
            }
        }
    }

    /// Clears every bar.
    pub fn finish(&self) {
        if let Ok(mut b) = self.bars.lock() {
            for bar in b.drain(..) {
                bar.finish_and_clear();
            }
        }
    }
}

/// Runs invention with a progress bar per group: the pool, the transitions and the seconds.
/// Finished groups are taken from and handed to `store` (a checkpoint).
pub fn run_invention(
    domain: &ivntr_compiler::ir::Domain,
    parsed: &[ivntr_planner::demos::Demo],
    cfg: &InventConfig,
    quiet: bool,
    store: &mut dyn GroupStore,
) -> Result<(Pool, Transitions, f64), Failure> {
    let seed = cfg.unary.seed;
    let t = Transitions::from_demos(parsed, seed);
    let bars = GroupBars::new(domain, cfg, quiet);
    bars.start(&groups_of(domain, &t, cfg));
    let start = std::time::Instant::now();
    let pool = invent_with(domain, &t, cfg, &|gi, g, p| bars.update(gi, g, p), store)
        .map_err(|e| Failure::user(format!("training failed: {e}")))?;
    bars.finish();
    Ok((pool, t, start.elapsed().as_secs_f64()))
}

/// `ivntr invent`
pub fn invent_cmd(cmd: &InventCmd) -> Result<(), Failure> {
    let (spec, demos, output, args) = (
        cmd.spec.as_str(),
        cmd.demos.as_path(),
        cmd.output.as_path(),
        &cmd.args,
    );
    if let Some(shard) = cmd.shard {
        return crate::shard::invent_shard(cmd, shard);
    }
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    crate::output::check_replaceable(output, crate::output::Kind::Pool, args.force)?;
    let (parsed, bytes) = read_demos(&domain, demos, args.max_demos)?;
    let cfg = invent_config(&domain, args)?;
    let mut checkpoint = crate::checkpoint::Checkpoint::open(
        &crate::checkpoint::beside(output),
        &domain,
        &checkpoint_key(&src.text, &bytes, &cfg),
    )?;
    let (pool, t, seconds) = run_invention(&domain, &parsed, &cfg, args.quiet, &mut checkpoint)?;
    if checkpoint.resumed > 0 {
        eprintln!(
            "resumed {} finished groups from the checkpoint",
            checkpoint.resumed
        );
    }
    let info = RunInfo {
        seed: args.seed,
        demos: parsed.len(),
        transitions: t.all.len(),
        spec_hash: ivntr_learner::model_file::spec_hash(&src.text),
    };
    write_pool(&domain, &pool, &info, output, args, seconds)?;
    checkpoint.remove();
    Ok(())
}

/// Writes `pool` to `output` (pool.json + pool.safetensors) and prints its report (the
/// manifest with timings under `--json`): `ivntr invent`'s output, and `ivntr pool merge`'s.
pub fn write_pool(
    domain: &ivntr_compiler::ir::Domain,
    pool: &Pool,
    info: &RunInfo,
    output: &Path,
    args: &InventArgs,
    seconds: f64,
) -> Result<(), Failure> {
    let manifest = pool_file::manifest(domain, pool, info);
    let weights = pool_file::weights(pool)
        .map_err(|e| Failure::user(format!("cannot encode the weights: {e}")))?;
    let mut text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| Failure::user(format!("cannot encode the manifest: {e}")))?;
    text.push('\n');
    crate::output::replace_dir(
        output,
        &[
            ("pool.safetensors", weights.as_slice()),
            ("pool.json", text.as_bytes()),
        ],
        crate::output::Kind::Pool,
        args.force,
    )?;
    if args.json {
        let timed = pool_file::with_timings(manifest, pool, seconds);
        println!(
            "{}",
            serde_json::to_string_pretty(&timed)
                .map_err(|e| Failure::user(format!("cannot encode the report: {e}")))?
        );
    } else {
        print!("{}", report(domain, pool, info));
    }
    eprintln!(
        "{}: {} candidates from {} groups in {:.1} s → {}",
        domain.name,
        pool.predicates.len(),
        pool.groups.len(),
        seconds,
        output.display()
    );
    Ok(())
}

/// The human-readable report: one line per candidate.
fn report(domain: &ivntr_compiler::ir::Domain, pool: &Pool, info: &RunInfo) -> String {
    let mut out = format!(
        "{} candidate predicates from {} demonstrations ({} transitions), seed {}:\n",
        pool.predicates.len(),
        info.demos,
        info.transitions,
        info.seed
    );
    let letters = ["?a", "?b"];
    for p in &pool.predicates {
        let args: Vec<String> = p
            .types
            .iter()
            .enumerate()
            .map(|(k, t)| format!("{} - {}", letters[k], domain.types[*t].name))
            .collect();
        let sig = format!("{}({})", p.name, args.join(" "));
        let matched = match &p.agreement {
            Some(a) => {
                let oargs: Vec<&str> = a.order.iter().map(|&k| letters[k]).collect();
                format!(
                    "≈ {}({}) {:.1}%",
                    a.predicate,
                    oargs.join(" "),
                    100.0 * a.fraction
                )
            }
            None => "no oracle predicate of its types".to_string(),
        };
        let effects: Vec<String> = domain
            .controllers
            .iter()
            .zip(&p.vector)
            .filter(|(_, e)| **e != Effect::None)
            .map(|(c, e)| {
                let mark = match e {
                    Effect::Add => "+",
                    Effect::Del => "−",
                    Effect::MoveIn => "+(twin−)",
                    Effect::MoveOut => "−(twin+)",
                    Effect::None => "",
                };
                format!("{}{mark}", c.name)
            })
            .collect();
        let base = &pool.bases[p.base];
        out.push_str(&format!(
            "  {sig:<34} {matched:<30} loss {:.4}  {}  [{}]\n",
            base.classifier.val_loss,
            p.form
                .describe(&format!("B{}", p.base + 1), base.group.types.len()),
            effects.join(" ")
        ));
    }
    out.push_str("groups searched:\n");
    for g in &pool.groups {
        let names: Vec<String> = g
            .group
            .types
            .iter()
            .zip(&g.group.binding)
            .map(|(t, b)| format!("{}#{b}", domain.types[*t].name))
            .collect();
        out.push_str(&format!(
            "  ({}): {} vectors trained, {} accepted, {:.1} s\n",
            names.join(", "),
            g.evaluated,
            g.accepted,
            g.seconds
        ));
    }
    out
}
