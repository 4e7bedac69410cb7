//! `ivntr run`: the whole pipeline per seed — oracle demonstrations, invention, selection,
//! operators and samplers, then evaluation on both distributions — with the Table I row beside
//! the paper's, a markdown report and an SVG bar chart.
//!
//! Work is never lost. Each seed's model, its row in `run.json` and the report are written as
//! soon as the seed finishes; a seed that fails is reported and the others go on (the command
//! exits non-zero at the end); `--resume` keeps the finished seeds and computes the rest, an
//! interrupted seed's invention picking up from its checkpoint (`.seedS.checkpoint/`).

use crate::checkpoint::{Checkpoint, key};
use crate::fail::{Failure, write_atomic};
use crate::invent::{Budgets, GroupBars, InventArgs, checkpoint_key, invent_config};
use crate::load;
use crate::output::{Kind, check_replaceable, holds};
use crate::planning::{eval_seed, plan_failure, progress};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::taskgen;
use ivntr_learner::agreement::Match;
use ivntr_learner::approach::{Evaluation, Ivntr};
use ivntr_learner::model::Model;
use ivntr_learner::model_file;
use ivntr_learner::pipeline::{
    Baseline, BaselineOutcome, Phase, Recoveries, SeedError, SeedIo, SeedSettings, run_baselines,
    run_seed as run_seed_lib,
};
use ivntr_learner::policy::Architecture;
use ivntr_learner::policy::training::CloneConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The options of `ivntr run`.
#[derive(clap::Args, Debug)]
pub struct RunCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    #[command(flatten)]
    pub args: crate::run::RunArgs,
}

/// Schema tag of `run.json`.
pub const SCHEMA: &str = "ivntr.run/1";

/// Settings of `ivntr run`.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// Seeds, as `A..B` (B excluded) or a single number.
    #[arg(long, default_value = "0..5")]
    pub seeds: String,
    /// Demonstrations per seed [default: the spec's `learn { demos }`, else 500].
    #[arg(long)]
    pub demos: Option<u64>,
    /// Evaluation tasks per distribution and seed.
    #[arg(short, default_value_t = 50)]
    pub n: u64,
    /// Output directory for the models, run.json, report.md and success.svg (default
    /// `ivntr-run-DOMAIN`).
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    #[command(flatten)]
    pub budgets: Budgets,
    #[command(flatten)]
    pub ablate: crate::ablate::AblateArgs,
    /// Selection rehearses its set on the larger tasks and climbs again where that charges it
    /// (experimental, off by default: docs/deviations.md).
    #[arg(long)]
    pub rehearse: bool,
    /// Invention's probes also propose the vectors of conjunctions of two or three of them
    /// (experimental, off by default: docs/deviations.md).
    #[arg(long)]
    pub conjunctions: bool,
    /// Evaluate with a budget of search nodes and samples per task instead of the spec's
    /// timeout, `nodes:N,samples:M`: success that does not depend on the machine's speed
    /// (every approach, the oracle's demonstrations excepted).
    #[arg(long, value_name = "nodes:N,samples:M")]
    pub budget: Option<String>,
    /// Table I baselines to evaluate beside the learned model (IVNTR, always learned and
    /// evaluated) on the same tasks, with its samplers: `random`, `gnn`, `transformer`,
    /// `fosae` (cloned from the seed's demonstrations; their policies, with the seed's model,
    /// are kept in `gnn-seedS/`, `transformer-seedS/`, `fosae-seedS/`), `grammar` (its own
    /// model, kept in `grammar-seedS/`), comma-separated (`--approaches` and `--baselines`
    /// are other names).
    #[arg(long = "approach", aliases = ["approaches", "baselines"], value_enum, value_delimiter = ',')]
    pub baselines: Vec<BaselineArg>,
    /// Training steps of the GNN, Transformer and FOSAE policies [default: 2000].
    #[arg(long, value_name = "N")]
    pub gnn_steps: Option<usize>,
    /// Continue the run in the output directory: keep the seeds that finished, compute the
    /// others (an interrupted seed resumes its invention from its checkpoint). With more
    /// `--approach` than the run had, the new ones are added to the finished seeds, from their
    /// models, without learning them again.
    #[arg(long)]
    pub resume: bool,
    /// Start over in an output directory that holds finished seeds, or anything else.
    #[arg(long)]
    pub force: bool,
    /// Evaluation tasks planned at once, each on its own thread [default: 1, one after
    /// another, as the reference]. A task's result does not depend on it, except where the
    /// wall-clock timeout decides it and fewer cores are free than threads (with `--budget`,
    /// never).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub eval_threads: usize,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bars.
    #[arg(long)]
    pub quiet: bool,
}

/// A baseline `ivntr run --approach` evaluates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BaselineArg {
    /// Uniformly random shooting with the model's dummy operators and samplers.
    Random,
    /// A GNN cloned from the seed's demonstrations, shooting with the model's samplers.
    Gnn,
    /// A Transformer cloned from the seed's demonstrations, shooting with the model's samplers.
    Transformer,
    /// A state autoencoder's latent predicates as a cloned GNN's global feature, shooting with
    /// the model's samplers.
    Fosae,
    /// Predicates from a feature grammar, selected and learned from as IVNTR's (its model is
    /// kept in `grammar-seedS/`).
    Grammar,
}

impl BaselineArg {
    pub(crate) fn name(self) -> &'static str {
        match self {
            BaselineArg::Random => "random",
            BaselineArg::Gnn => "gnn",
            BaselineArg::Transformer => "transformer",
            BaselineArg::Fosae => "fosae",
            BaselineArg::Grammar => "grammar",
        }
    }
}

/// Table I's IVNTR row (train %, test %) for the domain, if the paper has one.
fn paper(domain: &str) -> Option<(f64, f64)> {
    ivntr_domains::table_i(domain).map(|r| (r.train, r.test))
}

pub(crate) fn seeds(text: &str) -> Result<Vec<u64>, Failure> {
    let bad = || {
        Failure::user(format!(
            "--seeds `{text}`: write `A..B` (B excluded) or `N`"
        ))
    };
    if let Some((a, b)) = text.split_once("..") {
        let (a, b): (u64, u64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if a >= b || b - a > 1000 {
            return Err(bad());
        }
        Ok((a..b).collect())
    } else {
        Ok(vec![text.trim().parse().map_err(|_| bad())?])
    }
}

/// What a run was asked to do; `--resume` continues only a run of the same settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct RunSettings {
    demos: u64,
    n: u64,
    unary_budget: Option<usize>,
    binary_budget: Option<usize>,
    binary_steps: Option<usize>,
    /// `--encoder-steps`, where given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    encoder_steps: Option<usize>,
    /// Baselines evaluated beside the learned model (absent in runs from before they existed).
    #[serde(default)]
    baselines: Vec<String>,
    /// `--gnn-steps`, where given.
    #[serde(default)]
    gnn_steps: Option<usize>,
    /// `--ablate`, sorted (absent: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    ablations: Vec<String>,
    /// `--budget`, where given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    budget: Option<String>,
    /// `--rehearse` (absent: off). Recorded so that a resumed run does not mix selections
    /// and the report says how its models were selected.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    rehearse: bool,
    /// `--conjunctions` (absent: off), for the same reasons.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    conjunctions: bool,
}

/// `run.json`: the run's settings and its finished seeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct RunFile {
    pub(crate) schema: String,
    pub(crate) domain: String,
    spec_hash: String,
    settings: RunSettings,
    /// Finished seeds, ascending (failed seeds are not kept: a resumed run retries them).
    pub(crate) seeds: Vec<SeedRow>,
}

/// Success on one distribution.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct DistRow {
    tasks: u64,
    solved: u64,
    /// Per outcome of the unsolved tasks (`solved-not-reached` when a plan was found but
    /// executing it missed the goal).
    failures: BTreeMap<String, u64>,
    median_plan_seconds: f64,
    max_plan_seconds: f64,
}

impl DistRow {
    fn percent(&self) -> f64 {
        100.0 * self.solved as f64 / self.tasks.max(1) as f64
    }
}

/// How well an invented predicate matches an oracle one on some states.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct MatchRow {
    /// The pool candidate.
    candidate: String,
    /// The oracle predicate.
    oracle: String,
    accuracy: f64,
    precision: f64,
    recall: f64,
    groundings: u64,
}

/// One oracle predicate's recovery: the best pool candidate and the best selected predicate,
/// on held-out demonstrations and on test-distribution states.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct RecoveryRow {
    oracle: String,
    pool_heldout: Option<MatchRow>,
    pool_test: Option<MatchRow>,
    selected_heldout: Option<MatchRow>,
    selected_test: Option<MatchRow>,
}

/// Wall time per stage, seconds.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct StageSeconds {
    demos: f64,
    invention: f64,
    atoms: f64,
    /// Where the controllers cannot run (`ivntr_learner::feasibility`).
    #[serde(default)]
    feasibility: f64,
    selection: f64,
    operators: f64,
    samplers: f64,
    /// The check on the larger tasks and its repair rounds (absent in runs from before it).
    #[serde(default)]
    repair: f64,
    /// Demonstrations through samplers.
    learning: f64,
    eval_train: f64,
    eval_test: f64,
    /// Oracle plans of the test tasks and the agreement measurements.
    agreement: f64,
}

/// One finished seed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(crate) struct SeedRow {
    pub(crate) seed: u64,
    demos: usize,
    transitions: usize,
    heldout_demos: usize,
    candidates: usize,
    selected: Vec<String>,
    train: DistRow,
    test: DistRow,
    /// The oracle's solved count on the same train tasks.
    oracle_train_solved: u64,
    /// Invention groups taken from the checkpoint of an interrupted earlier attempt (absent:
    /// none): the seed's invention and learning times then cover only what this attempt ran.
    #[serde(default, skip_serializing_if = "is_zero")]
    resumed_groups: usize,
    recovery: Vec<RecoveryRow>,
    /// The baselines, in the order asked for.
    #[serde(default)]
    baselines: Vec<BaselineRow>,
    /// What an author can act on (`ivntr_learner::advice`, and train success far below the
    /// oracle's).
    advice: Vec<String>,
    /// What selection's rehearsals did (`--rehearse`; absent without).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    rehearsals: Vec<String>,
    /// What the check of the model on the larger tasks and its repair rounds did (absent in
    /// runs from before the check).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    repairs: Vec<String>,
    seconds: StageSeconds,
}

impl SeedRow {
    /// Adds the baselines of `other` (a row of the same seed from another run) that this row
    /// does not have, after its own.
    pub(crate) fn merge_baselines(&mut self, other: &SeedRow) {
        for b in &other.baselines {
            if !self.baselines.iter().any(|x| x.approach == b.approach) {
                self.baselines.push(b.clone());
            }
        }
    }

    /// Whether this row has a figure for `approach` (IVNTR's is always there).
    pub(crate) fn has(&self, approach: &str) -> bool {
        approach == "ivntr" || self.baselines.iter().any(|b| b.approach == approach)
    }
}

/// A baseline's success on one seed.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct BaselineRow {
    approach: String,
    train: DistRow,
    test: DistRow,
    /// Training wall time (0 for Random).
    learn_seconds: f64,
    /// Both distributions' evaluation wall time.
    eval_seconds: f64,
}

/// A distribution's row of the report from its evaluation.
fn dist_row(e: &Evaluation) -> DistRow {
    let mut row = DistRow {
        tasks: e.tasks,
        solved: e.solved,
        median_plan_seconds: e.median_plan_seconds(),
        max_plan_seconds: e.max_plan_seconds(),
        ..DistRow::default()
    };
    for (_, outcome) in &e.failures {
        let why = if *outcome == ivntr_planner::Outcome::Solved {
            "solved-not-reached".to_string()
        } else {
            serde_json::to_value(outcome)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default()
        };
        *row.failures.entry(why).or_default() += 1;
    }
    row
}

fn match_row(domain: &Domain, model: &Model, m: &(usize, Match)) -> MatchRow {
    let c = &m.1.confusion;
    MatchRow {
        candidate: model.pool.predicates[m.0].name.clone(),
        oracle: domain.predicates[m.1.oracle].name.clone(),
        accuracy: c.accuracy(),
        precision: c.precision(),
        recall: c.recall(),
        groundings: c.total(),
    }
}

/// The report's rows of the recovered oracle predicates.
fn recovery_rows(domain: &Domain, model: &Model, r: &Recoveries) -> Vec<RecoveryRow> {
    let sets = [
        &r.pool_heldout,
        &r.pool_test,
        &r.selected_heldout,
        &r.selected_test,
    ];
    let row = |k: usize, i: usize| {
        sets[k][i]
            .best
            .as_ref()
            .map(|m| match_row(domain, model, m))
    };
    (0..sets[0].len())
        .map(|i| RecoveryRow {
            oracle: domain.predicates[sets[0][i].oracle].name.clone(),
            pool_heldout: row(0, i),
            pool_test: row(1, i),
            selected_heldout: row(2, i),
            selected_test: row(3, i),
        })
        .collect()
}

/// Everything one seed does; the model is written to `out/model-seedS` before evaluation.
fn run_seed(
    src: &load::Source,
    domain: &Domain,
    args: &RunArgs,
    out: &Path,
    seed: u64,
    quiet: bool,
) -> Result<SeedRow, Failure> {
    let iargs = invent_args(args, seed, quiet);
    let settings = seed_settings(domain, args, &iargs, seed, &args.baselines)?;
    eval_seed(seed)?;
    // Demonstrations are a function of the spec, the seed and their number.
    let demos_key =
        key(&[format!("oracle demos: {} of seed {seed}", args.demos_for(domain)).as_bytes()]);
    let mut checkpoint = Checkpoint::open(
        &out.join(format!(".seed{seed}.checkpoint")),
        domain,
        &checkpoint_key(&src.text, demos_key.as_bytes(), &settings.invent),
    )?;
    let bars = GroupBars::new(domain, &settings.invent, quiet);
    let mut phase_bar = PhaseBar::new(seed, quiet);
    let mut model_dir = |ivntr: &Ivntr<'_>| -> Result<(), ivntr_learner::pool::StoreError> {
        bars.finish();
        let files = ivntr
            .files(&src.text, seed)
            .map_err(|e| format!("cannot encode the model: {e}"))?;
        crate::learning::write_model(&out.join(format!("model-seed{seed}")), &files, true)
            .map_err(|f| f.message.into())
    };
    let outcome = run_seed_lib(
        domain,
        seed,
        &settings,
        SeedIo {
            store: &mut checkpoint,
            groups: &mut |g| bars.start(g),
            search: &|i, g, p| bars.update(i, g, p),
            task_done: &mut |phase, done, total| {
                phase_bar.set(phase, done, total, || bars.finish())
            },
            learned: &mut model_dir,
        },
    );
    phase_bar.finish();
    let outcome = outcome.map_err(|e| seed_failure(src, e))?;
    let resumed_groups = checkpoint.resumed;
    checkpoint.remove();
    let baselines = keep_baselines(src, domain, out, seed, &outcome.baselines)?;
    let s = outcome.seconds;
    Ok(SeedRow {
        seed,
        demos: outcome.demos,
        transitions: outcome.transitions,
        heldout_demos: outcome.heldout_demos,
        candidates: outcome.candidates,
        selected: outcome.selected(),
        train: dist_row(&outcome.train),
        test: dist_row(&outcome.test),
        oracle_train_solved: outcome.oracle_train.solved,
        resumed_groups,
        recovery: recovery_rows(domain, &outcome.model, &outcome.recovery),
        baselines,
        advice: outcome.advice.clone(),
        rehearsals: outcome.rehearsals.clone(),
        repairs: outcome.repairs.clone(),
        seconds: StageSeconds {
            demos: s.demos,
            invention: s.invention,
            atoms: s.atoms,
            feasibility: s.feasibility,
            selection: s.selection,
            operators: s.operators,
            samplers: s.samplers,
            repair: s.repair,
            learning: s.learning,
            eval_train: s.eval_train,
            eval_test: s.eval_test,
            agreement: s.agreement,
        },
    })
}

/// Prepares the output directory; returns the rows kept from an earlier run (`--resume`).
fn prepare(out: &Path, file: &RunFile, args: &RunArgs) -> Result<Vec<SeedRow>, Failure> {
    let manifest = out.join("run.json");
    if args.resume {
        if !holds(out, Kind::Run) {
            return Err(Failure::user(format!(
                "--resume: `{}` holds no `ivntr run` (no run.json); run without --resume to start one",
                out.display()
            )));
        }
        let text = load::read_text(&manifest)?;
        let old: RunFile = serde_json::from_str(&text)
            .map_err(|e| Failure::user(format!("`{}`: {e}", manifest.display())))?;
        if old.schema != SCHEMA || old.domain != file.domain || old.spec_hash != file.spec_hash {
            return Err(Failure::user(format!(
                "--resume: `{}` is a run of another spec or an older ivntr; start over with --force",
                out.display()
            )));
        }
        // The approaches may grow: a resumed run adds the new ones to its finished seeds.
        let same = RunSettings {
            baselines: file.settings.baselines.clone(),
            ..old.settings.clone()
        };
        if same != file.settings {
            return Err(Failure::user(format!(
                "--resume: `{}` was run with other settings ({:?}); resume with the same --demos, -n, budgets, --ablate, --budget, --rehearse and --conjunctions, or start over with --force",
                out.display(),
                old.settings
            )));
        }
        let dropped: Vec<&str> = (old.settings.baselines.iter())
            .filter(|b| !file.settings.baselines.contains(b))
            .map(String::as_str)
            .collect();
        if !dropped.is_empty() {
            return Err(Failure::user(format!(
                "--resume: `{}` was run with --approach {}; resume with at least those (more are added to its finished seeds), or start over with --force",
                out.display(),
                old.settings.baselines.join(",")
            )));
        }
        // A finished seed is kept only with its model on disk.
        return Ok(old
            .seeds
            .into_iter()
            .filter(|r| holds(&out.join(format!("model-seed{}", r.seed)), Kind::Model))
            .collect());
    }
    check_replaceable(out, Kind::Run, args.force)?;
    if holds(out, Kind::Run) && !args.force {
        let finished = load::read_text(&manifest)
            .ok()
            .and_then(|t| serde_json::from_str::<RunFile>(&t).ok())
            .map_or(0, |f| f.seeds.len());
        if finished > 0 {
            return Err(Failure::user(format!(
                "`{}` holds a run with {finished} finished seeds; continue it with --resume, or start over with --force",
                out.display()
            )));
        }
    }
    if out.exists() {
        std::fs::remove_dir_all(out)
            .map_err(|e| Failure::user(format!("cannot clear `{}`: {e}", out.display())))?;
    }
    Ok(Vec::new())
}

impl RunArgs {
    /// Demonstrations per seed: `--demos`, else the spec's default.
    pub fn demos_for(&self, domain: &Domain) -> u64 {
        self.demos
            .unwrap_or_else(|| ivntr_learner::pipeline::default_demos(domain))
    }
}

/// The progress bar of a seed's current phase of tasks, replaced when the phase changes.
struct PhaseBar {
    seed: u64,
    quiet: bool,
    bar: Option<(Phase, indicatif::ProgressBar)>,
}

impl PhaseBar {
    fn new(seed: u64, quiet: bool) -> Self {
        PhaseBar {
            seed,
            quiet,
            bar: None,
        }
    }

    /// `done` of `total` tasks of `phase`; `starting` runs before a new phase's bar is shown.
    fn set(&mut self, phase: Phase, done: u64, total: u64, starting: impl FnOnce()) {
        let bar = match &mut self.bar {
            Some((p, bar)) if *p == phase => bar,
            slot => {
                if let Some((_, old)) = slot.take() {
                    old.finish_and_clear();
                }
                starting();
                let label = match phase {
                    Phase::Demos => "demos".to_string(),
                    Phase::Train => "train".into(),
                    Phase::Test => "test".into(),
                    Phase::OracleTrain => "oracle train".into(),
                    Phase::OracleTest => "oracle test plans".into(),
                    Phase::BaselineTrain(b) => format!("{b} train"),
                    Phase::BaselineTest(b) => format!("{b} test"),
                };
                let what = format!("seed {}: {label}", self.seed);
                &mut slot.insert((phase, progress(total, self.quiet, &what))).1
            }
        };
        bar.set_position(done);
    }

    fn finish(self) {
        if let Some((_, bar)) = self.bar {
            bar.finish_and_clear();
        }
    }
}

/// A seed's error as the user sees it (a planning error with the spec's diagnostics).
fn seed_failure(src: &load::Source, e: SeedError) -> Failure {
    match e {
        SeedError::Plan(e) => plan_failure(src, e),
        other => Failure::user(other.to_string()),
    }
}

/// The invention arguments of a run's seed.
fn invent_args(args: &RunArgs, seed: u64, quiet: bool) -> InventArgs {
    InventArgs {
        seed,
        max_demos: None,
        budgets: args.budgets.clone(),
        ablate: args.ablate.clone(),
        threads: None,
        rehearse: args.rehearse,
        conjunctions: args.conjunctions,
        json: false,
        quiet,
        force: false,
    }
}

/// What seed `seed` runs with, evaluating `baselines` beside the learned model.
fn seed_settings(
    domain: &Domain,
    args: &RunArgs,
    iargs: &InventArgs,
    seed: u64,
    baselines: &[BaselineArg],
) -> Result<SeedSettings, Failure> {
    Ok(SeedSettings {
        demos: args.demos_for(domain),
        tasks: args.n,
        invent: invent_config(domain, iargs)?,
        learn: crate::learning::learn_config(domain, iargs),
        baselines: baselines
            .iter()
            .map(|b| match b {
                BaselineArg::Random => Baseline::Random,
                BaselineArg::Grammar => Baseline::Grammar(Default::default()),
                BaselineArg::Gnn | BaselineArg::Transformer | BaselineArg::Fosae => {
                    let arch = match b {
                        BaselineArg::Gnn => Architecture::Gnn,
                        BaselineArg::Fosae => Architecture::Fosae,
                        _ => Architecture::Transformer,
                    };
                    let base = CloneConfig::new(arch, seed);
                    Baseline::Cloned(CloneConfig {
                        steps: args.gnn_steps.unwrap_or(base.steps),
                        ..base
                    })
                }
            })
            .collect(),
        budget: crate::ablate::budget(args.budget.as_deref())?,
        eval_threads: args.eval_threads,
    })
}

/// Writes what each baseline learned beside the seed's model (`gnn-seedS/` with the model's
/// files, `grammar-seedS/`) and returns their rows.
fn keep_baselines(
    src: &load::Source,
    domain: &Domain,
    out: &Path,
    seed: u64,
    outcomes: &[BaselineOutcome],
) -> Result<Vec<BaselineRow>, Failure> {
    for b in outcomes {
        if let Some(policy) = &b.policy {
            let files = ivntr_learner::policy::policy_file::encode(domain, policy, &src.text, seed)
                .map_err(|e| Failure::user(format!("cannot encode the policy: {e}")))?;
            // The seed's model goes with its policy: `ivntr eval --approach gnn --model
            // gnn-seedS` replays the baseline's row with nothing else named.
            let model =
                crate::learning::model_files(src, domain, &out.join(format!("model-seed{seed}")))?;
            crate::baseline::write_policy(
                &out.join(format!("{}-seed{seed}", b.name)),
                &files,
                &model,
                true,
            )?;
        }
        if let Some(model) = &b.model {
            let files = ivntr_learner::model_file::encode(domain, model, &src.text, seed)
                .map_err(|e| Failure::user(format!("cannot encode the {} model: {e}", b.name)))?;
            crate::learning::write_model(
                &out.join(format!("{}-seed{seed}", b.name)),
                &files,
                true,
            )?;
        }
    }
    Ok(outcomes
        .iter()
        .map(|b| BaselineRow {
            approach: b.name.into(),
            train: dist_row(&b.train),
            test: dist_row(&b.test),
            learn_seconds: b.learn_seconds,
            eval_seconds: b.eval_seconds,
        })
        .collect())
}

/// Adds `missing` baselines to seed row `k` of `file`, finished earlier (`--resume` with more
/// `--approach`), from the model in `model-seedS/`: [`run_baselines`] gives the figures a run
/// that asked for them from the start gives. Each is kept (its files, its row, `run.json` and
/// the report rewritten) as soon as it is done, so an interruption loses only the one running.
#[allow(clippy::too_many_arguments)]
fn add_baselines(
    src: &load::Source,
    domain: &Domain,
    args: &RunArgs,
    out: &Path,
    file: &mut RunFile,
    k: usize,
    failed: &[(u64, String)],
    missing: &[BaselineArg],
    quiet: bool,
) -> Result<(), Failure> {
    let seed = file.seeds[k].seed;
    let iargs = invent_args(args, seed, quiet);
    let settings = seed_settings(domain, args, &iargs, seed, missing)?;
    let model = crate::learning::load_model(src, domain, &out.join(format!("model-seed{seed}")))?;
    let mut bar = PhaseBar::new(seed, quiet);
    let outcomes = run_baselines(
        domain,
        seed,
        &settings,
        &model,
        &mut |phase, done, total| bar.set(phase, done, total, || {}),
        &mut |b| {
            let rows = keep_baselines(src, domain, out, seed, std::slice::from_ref(b))
                .map_err(|f| f.message)?;
            file.seeds[k].baselines.extend(rows);
            write_outputs(out, &domain.name, file, failed).map_err(|f| f.message.into())
        },
    );
    bar.finish();
    outcomes.map(|_| ()).map_err(|e| seed_failure(src, e))
}

/// `ivntr run`
pub fn run_cmd(cmd: &RunCmd) -> Result<(), Failure> {
    run_with(cmd, true)
}

/// `ivntr run`, printing its Table I row (or JSON) on stdout only when `print` (`ivntr table`
/// runs its cells without).
pub(crate) fn run_with(cmd: &RunCmd, print: bool) -> Result<(), Failure> {
    let (spec, args) = (cmd.spec.as_str(), &cmd.args);
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let seeds = seeds(&args.seeds)?;
    if args.eval_threads == 0 {
        return Err(Failure::user("--eval-threads must be at least 1"));
    }
    for (flag, n) in [("--demos", args.demos_for(&domain)), ("-n", args.n)] {
        if n > taskgen::MAX_TASKS {
            return Err(Failure::user(format!(
                "{flag} {n}: at most {} tasks per seed",
                taskgen::MAX_TASKS
            )));
        }
    }
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("ivntr-run-{}", domain.name)));
    let mut file = RunFile {
        schema: SCHEMA.into(),
        domain: domain.name.clone(),
        spec_hash: model_file::spec_hash(&src.text),
        settings: RunSettings {
            demos: args.demos_for(&domain),
            n: args.n,
            unary_budget: args.budgets.unary_budget,
            binary_budget: args.budgets.binary_budget,
            binary_steps: args.budgets.binary_steps,
            encoder_steps: args.budgets.encoder_steps,
            baselines: args.baselines.iter().map(|b| b.name().into()).collect(),
            gnn_steps: args.gnn_steps,
            ablations: args
                .ablate
                .ablations()
                .list()
                .iter()
                .map(|a| a.name().into())
                .collect(),
            budget: crate::ablate::budget(args.budget.as_deref())?.map(|b| b.to_string()),
            rehearse: args.rehearse,
            conjunctions: args.conjunctions,
        },
        seeds: Vec::new(),
    };
    file.seeds = prepare(&out, &file, args)?;
    std::fs::create_dir_all(&out)
        .map_err(|e| Failure::user(format!("cannot create `{}`: {e}", out.display())))?;
    let quiet = args.quiet || args.json;
    let mut failed: Vec<(u64, String)> = Vec::new();
    for &seed in &seeds {
        if let Some(k) = file.seeds.iter().position(|r| r.seed == seed) {
            let missing: Vec<BaselineArg> = (args.baselines.iter().copied())
                .filter(|b| !file.seeds[k].has(b.name()))
                .collect();
            if missing.is_empty() {
                if !args.json {
                    eprintln!("seed {seed}: finished earlier, kept");
                }
                continue;
            }
            let added = add_baselines(
                &src, &domain, args, &out, &mut file, k, &failed, &missing, quiet,
            );
            match added {
                Ok(()) => {
                    if !args.json {
                        let names: Vec<&str> = missing.iter().map(|b| b.name()).collect();
                        eprintln!(
                            "seed {seed}: finished earlier, kept; added {}",
                            names.join(", ")
                        );
                    }
                }
                Err(f) => {
                    eprintln!("seed {seed} failed: {}", f.message);
                    failed.push((seed, f.message));
                }
            }
            write_outputs(&out, &domain.name, &file, &failed)?;
            continue;
        }
        match run_seed(&src, &domain, args, &out, seed, quiet) {
            Ok(row) => {
                if !args.json {
                    eprintln!(
                        "seed {seed}: train {:.1}%, test {:.1}%, learned in {:.0} s, median plan {:.3} s / {:.3} s",
                        row.train.percent(),
                        row.test.percent(),
                        row.seconds.learning,
                        row.train.median_plan_seconds,
                        row.test.median_plan_seconds
                    );
                }
                if !args.json {
                    for line in row.rehearsals.iter().chain(&row.repairs) {
                        eprintln!("  {line}");
                    }
                    for a in &row.advice {
                        eprintln!("  warning: {a}");
                    }
                }
                file.seeds.push(row);
                file.seeds.sort_by_key(|r| r.seed);
            }
            Err(f) => {
                eprintln!("seed {seed} failed: {}", f.message);
                failed.push((seed, f.message));
            }
        }
        write_outputs(&out, &domain.name, &file, &failed)?;
    }
    write_outputs(&out, &domain.name, &file, &failed)?;
    let rows: Vec<&SeedRow> = seeds
        .iter()
        .filter_map(|s| file.seeds.iter().find(|r| r.seed == *s))
        .collect();
    let (mean_train, mean_test) = means(&rows);
    if print && args.json {
        println!(
            "{}",
            serde_json::json!({
                "domain": domain.name,
                "seeds": rows,
                "failed": failed.iter().map(|(s, m)| serde_json::json!({"seed": s, "error": m})).collect::<Vec<_>>(),
                "mean_train_success": mean_train / 100.0,
                "mean_test_success": mean_test / 100.0,
                "paper": paper(&domain.name).map(|(a, b)| serde_json::json!({"train": a / 100.0, "test": b / 100.0})),
                "baselines": baseline_means(&rows).iter().map(|(m, a, b)| serde_json::json!({
                    "approach": m,
                    "mean_train_success": a / 100.0,
                    "mean_test_success": b / 100.0,
                    "paper": ivntr_domains::table_i_baseline(&domain.name, m)
                        .map(|p| serde_json::json!({"train": p.train / 100.0, "test": p.test / 100.0})),
                })).collect::<Vec<_>>(),
            })
        );
    } else if print {
        print!(
            "{}",
            table_row(&domain.name, mean_train, mean_test, &baseline_means(&rows))
        );
        eprintln!("report: {}", out.join("report.md").display());
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(Failure::user(format!(
            "{} of {} seeds failed ({}); the others are in the report. Fix the cause and continue with --resume",
            failed.len(),
            seeds.len(),
            failed
                .iter()
                .map(|(s, _)| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )))
    }
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// Mean train and test success over the rows (NaN without rows).
pub(crate) fn means(rows: &[&SeedRow]) -> (f64, f64) {
    let k = rows.len() as f64;
    let mean = |f: &dyn Fn(&SeedRow) -> f64| rows.iter().map(|r| f(r)).fold(0.0, |a, b| a + b) / k;
    (mean(&|r| r.train.percent()), mean(&|r| r.test.percent()))
}

fn write_outputs(
    out: &Path,
    name: &str,
    file: &RunFile,
    failed: &[(u64, String)],
) -> Result<(), Failure> {
    let mut json = serde_json::to_string_pretty(file)
        .map_err(|e| Failure::user(format!("cannot encode run.json: {e}")))?;
    json.push('\n');
    write_atomic(&out.join("run.json"), json.as_bytes())?;
    write_atomic(
        &out.join("report.md"),
        report_md(name, file, failed).as_bytes(),
    )?;
    let rows: Vec<&SeedRow> = file.seeds.iter().collect();
    write_atomic(&out.join("success.svg"), chart(name, &rows)?.as_bytes())
}

/// Mean train and test success (percent) of each baseline over `rows`, in the order of the
/// first row that has them.
pub(crate) fn baseline_means(rows: &[&SeedRow]) -> Vec<(String, f64, f64)> {
    let mut names: Vec<String> = Vec::new();
    for r in rows {
        for b in &r.baselines {
            if !names.contains(&b.approach) {
                names.push(b.approach.clone());
            }
        }
    }
    names
        .into_iter()
        .map(|n| {
            let of: Vec<&BaselineRow> = rows
                .iter()
                .filter_map(|r| r.baselines.iter().find(|b| b.approach == n))
                .collect();
            let mean = |f: &dyn Fn(&BaselineRow) -> f64| {
                of.iter().map(|b| f(b)).sum::<f64>() / of.len().max(1) as f64
            };
            let (tr, te) = (mean(&|b| b.train.percent()), mean(&|b| b.test.percent()));
            (n, tr, te)
        })
        .collect()
}

/// The Table I rows: ours (IVNTR and each baseline run), each beside the paper's.
fn table_row(name: &str, train: f64, test: f64, baselines: &[(String, f64, f64)]) -> String {
    let drop = |a: f64, b: f64| if a > 0.0 { 1.0 - b / a } else { 0.0 };
    let mut s = String::new();
    let _ = writeln!(s, "| {name} | train % | test % | drop |");
    let _ = writeln!(s, "|---|---|---|---|");
    if train.is_nan() {
        let _ = writeln!(s, "| ivntr (ours) | — | — | — |");
    } else {
        let _ = writeln!(
            s,
            "| ivntr (ours) | {train:.1} | {test:.1} | {:.2} |",
            drop(train, test)
        );
    }
    if let Some((a, b)) = paper(name) {
        let _ = writeln!(
            s,
            "| IVNTR (paper, Table I) | {a:.1} | {b:.1} | {:.2} |",
            drop(a, b)
        );
    }
    for (method, tr, te) in baselines {
        let _ = writeln!(
            s,
            "| {method} (ours) | {tr:.1} | {te:.1} | {:.2} |",
            drop(*tr, *te)
        );
        if let Some(p) = ivntr_domains::table_i_baseline(name, method) {
            let paper_name = ivntr_domains::paper_method_name(method).unwrap_or(method);
            let _ = writeln!(
                s,
                "| {paper_name} (paper, Table I) | {:.1} | {:.1} | {:.2} |",
                p.train,
                p.test,
                drop(p.train, p.test)
            );
        }
    }
    s
}

fn fmt_match(m: &Option<MatchRow>, with_name: bool) -> String {
    match m {
        None => "—".into(),
        Some(m) => format!(
            "{}{:.1} (P {:.2}, R {:.2})",
            if with_name {
                format!("{} ", m.candidate)
            } else {
                String::new()
            },
            100.0 * m.accuracy,
            m.precision,
            m.recall
        ),
    }
}

fn report_md(name: &str, file: &RunFile, failed: &[(u64, String)]) -> String {
    let rows: Vec<&SeedRow> = file.seeds.iter().collect();
    let (train, test) = means(&rows);
    let st = &file.settings;
    let mut s = format!("# ivntr run: {name}\n\n");
    let _ = writeln!(
        s,
        "{} demonstrations per seed; {} train and {} test tasks per seed, drawn with seed S + 10000 (never a demonstration task), planned with the learned model, executed in the simulator and goal-checked.\n",
        st.demos, st.n, st.n
    );
    if !st.ablations.is_empty() {
        let _ = writeln!(
            s,
            "Ablated (deviations from the reference switched off, docs/deviations.md): {}.\n",
            st.ablations.join(", ")
        );
    }
    if let Some(b) = &st.budget {
        let _ = writeln!(
            s,
            "Planning budget per task: {b} (search nodes expanded, parameter samples) instead of the spec's timeout.\n"
        );
    }
    let experimental: Vec<&str> = [
        (
            st.rehearse,
            "--rehearse (selection rehearses its set on the larger tasks)",
        ),
        (
            st.conjunctions,
            "--conjunctions (probes propose conjunctions)",
        ),
    ]
    .into_iter()
    .filter_map(|(on, what)| on.then_some(what))
    .collect();
    if !experimental.is_empty() {
        let _ = writeln!(
            s,
            "Experimental settings, off by default (docs/deviations.md): {}.\n",
            experimental.join(", ")
        );
    }
    s.push_str(&table_row(name, train, test, &baseline_means(&rows)));
    s.push_str("\n| seed | train % | test % | median plan s (train / test) | learn s | candidates | invented predicates selected |\n|---|---|---|---|---|---|---|\n");
    for r in &rows {
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.3} / {:.3} | {:.0}{} | {} | {} |",
            r.seed,
            r.train.percent(),
            r.test.percent(),
            r.train.median_plan_seconds,
            r.test.median_plan_seconds,
            r.seconds.learning,
            if r.resumed_groups > 0 {
                format!(
                    " (resumed: {} invention groups from a checkpoint)",
                    r.resumed_groups
                )
            } else {
                String::new()
            },
            r.candidates,
            r.selected.join(", ")
        );
    }
    for (seed, msg) in failed {
        let _ = writeln!(
            s,
            "| {seed} | failed: {} | | | | | |",
            msg.replace('|', "/")
        );
    }
    if rows.iter().any(|r| !r.baselines.is_empty()) {
        s.push_str("\n## Baselines\n\nOn the same tasks as the learned model, shooting with its dummy operators (static preconditions only, no effects) and samplers.\n\n| seed | baseline | train % | test % | learn s | eval s |\n|---|---|---|---|---|---|\n");
        for r in &rows {
            for b in &r.baselines {
                let _ = writeln!(
                    s,
                    "| {} | {} | {:.1} | {:.1} | {:.0} | {:.0} |",
                    r.seed,
                    b.approach,
                    b.train.percent(),
                    b.test.percent(),
                    b.learn_seconds,
                    b.eval_seconds
                );
            }
        }
    }
    let unsolved: Vec<String> = rows
        .iter()
        .filter(|r| !r.train.failures.is_empty() || !r.test.failures.is_empty())
        .map(|r| {
            let f = |m: &BTreeMap<String, u64>| {
                m.iter()
                    .map(|(k, v)| format!("{k} ×{v}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            format!(
                "seed {}: train {}; test {}",
                r.seed,
                f(&r.train.failures),
                f(&r.test.failures)
            )
        })
        .collect();
    if !unsolved.is_empty() {
        let _ = writeln!(s, "\nUnsolved tasks by outcome: {}.", unsolved.join("; "));
    }
    // Per-seed lines under a heading, each prefixed with its seed; no heading without lines.
    for (heading, lines) in [
        (
            "Warnings",
            (|r: &SeedRow| &r.advice) as fn(&SeedRow) -> &Vec<String>,
        ),
        ("Rehearsals", |r: &SeedRow| &r.rehearsals),
        ("Check on the larger tasks", |r: &SeedRow| &r.repairs),
    ] {
        let lines: Vec<String> = rows
            .iter()
            .flat_map(|r| {
                lines(r)
                    .iter()
                    .map(move |l| format!("- seed {}: {l}", r.seed))
            })
            .collect();
        if !lines.is_empty() {
            let _ = writeln!(s, "\n## {heading}\n\n{}", lines.join("\n"));
        }
    }
    s.push_str("\n![success per distribution](success.svg)\n\n## Recovered predicates\n\nAgreement (accuracy over every grounding, with precision and recall on the oracle's positives) of the best pool candidate and of the best *selected* predicate with each oracle predicate, on the states of the held-out demonstrations (split by demonstration) and of oracle plans of the test tasks.\n\n| seed | oracle predicate | best candidate, held-out | best candidate, test | selected, held-out | selected, test |\n|---|---|---|---|---|---|\n");
    for r in &rows {
        for c in &r.recovery {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                r.seed,
                c.oracle,
                fmt_match(&c.pool_heldout, true),
                fmt_match(&c.pool_test, false),
                fmt_match(&c.selected_heldout, true),
                fmt_match(&c.selected_test, false)
            );
        }
    }
    s.push_str("\n## Stages (seconds)\n\n| seed | demos | invention | atoms | feasibility | selection | operators | samplers | repair | eval train | eval test | agreement |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n");
    for r in &rows {
        let t = &r.seconds;
        let _ = writeln!(
            s,
            "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
            r.seed,
            t.demos,
            t.invention,
            t.atoms,
            t.feasibility,
            t.selection,
            t.operators,
            t.samplers,
            t.repair,
            t.eval_train,
            t.eval_test,
            t.agreement
        );
    }
    s
}

/// A bar chart of train and test success per seed, as SVG.
fn chart(name: &str, rows: &[&SeedRow]) -> Result<String, Failure> {
    let bars: Vec<(String, f64, f64)> = rows
        .iter()
        .map(|r| {
            (
                format!("seed {}", r.seed),
                r.train.percent(),
                r.test.percent(),
            )
        })
        .collect();
    crate::chart::success_chart(&format!("{name}: success per seed (%)"), &bars)
        .map_err(Failure::user)
}
