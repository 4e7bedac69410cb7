//! `ivntr plan`, `ivntr eval`, `ivntr demos`: the oracle approach end to end.

use crate::fail::{Failure, write_atomic};
use crate::load;
use indicatif::{ProgressBar, ProgressStyle};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::{taskgen, tasks_json};
use ivntr_learner::approach::{Approach, Ivntr, Oracle, evaluate};
use ivntr_learner::policy::{Architecture, ClonedPolicy};
use ivntr_planner::demos;
use ivntr_planner::heuristic::HeuristicKind;
use ivntr_planner::search::Algorithm;
use ivntr_planner::{Outcome, Settings, TaskPlanner, fast_downward};
use std::io::IsTerminal;

/// The options of `ivntr plan`.
#[derive(clap::Args, Debug)]
pub struct PlanCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// A tasks file (from `ivntr tasks`).
    #[arg(long)]
    pub tasks: std::path::PathBuf,
    /// Only this task (0-based).
    #[arg(long)]
    pub task: Option<usize>,
    /// Seed of tie-breaking and sampling.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Print as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write a top view (SVG) of every executed state to this folder.
    #[arg(long)]
    pub render: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub args: crate::planning::PlanArgs,
}

/// The options of `ivntr eval`.
#[derive(clap::Args, Debug)]
pub struct EvalCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// Which distribution.
    #[arg(long, value_enum)]
    pub dist: crate::DistArg,
    /// How many tasks.
    #[arg(short, default_value_t = 50)]
    pub n: u64,
    /// Seed.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Tasks planned at once, each on its own thread [default: 1, one after another, as the
    /// reference]. A task's result does not depend on it, except where the wall-clock timeout
    /// decides it and fewer cores are free than threads (with `--budget`, never).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub threads: usize,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub args: crate::planning::PlanArgs,
}

/// The options of `ivntr demos`.
#[derive(clap::Args, Debug)]
pub struct DemosCmd {
    /// Spec file or bundled domain name.
    pub spec: String,
    /// How many train tasks [default: the spec's `learn { demos }`, else 500].
    #[arg(short)]
    pub n: Option<u64>,
    /// Seed of the train tasks.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output file.
    #[arg(short, long)]
    pub output: std::path::PathBuf,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    #[command(flatten)]
    pub args: crate::planning::PlanArgs,
}

pub use ivntr_planner::protocol::EVAL_SEED_OFFSET;

/// The generator seed of the evaluation tasks of seed `seed` ([`ivntr_planner::protocol`]).
pub fn eval_seed(seed: u64) -> Result<u64, Failure> {
    ivntr_planner::protocol::eval_seed(seed).ok_or_else(|| {
        Failure::user(format!(
            "--seed must be at most {}",
            u64::MAX - EVAL_SEED_OFFSET
        ))
    })
}

/// Planning options shared by the commands.
#[derive(clap::Args, Debug, Clone)]
pub struct PlanArgs {
    /// The approach: `oracle` (the spec's reference abstraction), `ivntr` (a learned model,
    /// with --model), `random` (shooting with the model's samplers, with --model), `gnn`,
    /// `transformer` or `fosae` (shooting with a trained policy, --policy, and the model's
    /// samplers, --model).
    #[arg(long, value_enum, default_value_t = ApproachArg::Oracle)]
    pub approach: ApproachArg,
    /// With `--approach ivntr`, `grammar`, `random`, `gnn`, `transformer` or `fosae`: the model
    /// directory written by `ivntr learn` (for `gnn`, `transformer` and `fosae`, or a policy
    /// directory written with its model, which then needs no --policy).
    #[arg(long)]
    pub model: Option<std::path::PathBuf>,
    /// With `--approach gnn`, `transformer` or `fosae`: the policy directory written by `ivntr
    /// baseline` (not needed when --model names a policy directory that carries its model).
    #[arg(long)]
    pub policy: Option<std::path::PathBuf>,
    /// Seconds per task (default: the spec's `plan { timeout }`).
    #[arg(long)]
    pub timeout: Option<f64>,
    /// Samples per skeleton step (default: the spec's).
    #[arg(long)]
    pub samples_per_step: Option<u64>,
    /// Skeletons per task (default: the spec's).
    #[arg(long)]
    pub skeletons: Option<u64>,
    /// Parameter samples per task at most (default: no limit): a budget that does not depend
    /// on the machine's speed, unlike the timeout.
    #[arg(long)]
    pub max_samples: Option<u64>,
    /// Plan with a budget of search nodes and samples per task instead of the timeout,
    /// `nodes:N,samples:M`: success that does not depend on the machine's speed (a --timeout
    /// given as well still applies).
    #[arg(long, value_name = "nodes:N,samples:M")]
    pub budget: Option<String>,
    /// Skeleton search without duplicate detection, as the reference (an ablation: every path
    /// to a state is expanded).
    #[arg(long)]
    pub no_duplicate_detection: bool,
    /// Give a task up once the skeleton search with duplicate detection is exhausted, as the
    /// reference would have (an ablation: by default the stream goes on with the paths that
    /// duplicate detection pruned, docs/planning.md).
    #[arg(long)]
    pub no_path_fallback: bool,
    /// Give a task up once its skeletons have run out, as the reference would have (an
    /// ablation: by default each skeleton whose samples ran out is refined once more with ten
    /// times the tries per step, docs/planning.md).
    #[arg(long)]
    pub no_sample_deepening: bool,
    /// Noise rollouts of each refined plan: it is simulated again this many times under fresh
    /// noise and kept only if each reaches the goal, else refinement samples on (0: none, as
    /// the reference; docs/planning.md).
    #[arg(long, value_name = "N", default_value_t = ivntr_planner::sesame::NOISE_ROLLOUTS)]
    pub noise_rollouts: u64,
    /// Heuristic of the task planner.
    #[arg(long, value_enum, default_value_t = HeuristicArg::LmCut)]
    pub heuristic: HeuristicArg,
    /// Search algorithm of the task planner.
    #[arg(long, value_enum, default_value_t = AlgorithmArg::Astar)]
    pub algorithm: AlgorithmArg,
    /// Where skeletons come from: our search, or Fast Downward (`IVNTR_FAST_DOWNWARD`).
    #[arg(long, value_enum, default_value_t = TaskPlannerArg::Internal)]
    pub task_planner: TaskPlannerArg,
    /// Fast Downward's `--search` argument.
    #[arg(long, default_value = "astar(lmcut())")]
    pub fd_search: String,
}

/// `--approach`: which [`Approach`] plans.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ApproachArg {
    /// The spec's reference abstraction, operators and samplers.
    Oracle,
    /// A learned model (`--model DIR`, from `ivntr learn`).
    Ivntr,
    /// Shooting with uniformly random applicable dummy operators (the model's static
    /// preconditions) and the model's samplers (`--model DIR`): the Table I baseline.
    Random,
    /// Shooting with a graph network cloned from demonstrations (`--policy DIR`, from `ivntr
    /// baseline --approach gnn`) over the model's dummy operators, with its samplers
    /// (`--model DIR`, or `--model` alone for a policy written with its model): the Table I
    /// GNN baseline.
    Gnn,
    /// As `gnn`, with a transformer encoder (`ivntr baseline --approach transformer`): the
    /// Table I Transformer baseline.
    Transformer,
    /// As `gnn`, with a first-order state autoencoder's latent bits as the graph's global
    /// feature (`ivntr baseline --approach fosae`): the Table I FOSAE baseline.
    Fosae,
    /// A model learned from grammar predicates (`--model DIR`, from `ivntr baseline --approach
    /// grammar`), planned with exactly as `ivntr`: the Table I Grammar baseline.
    Grammar,
}

impl ApproachArg {
    /// As `--approach` spells it.
    pub fn name(self) -> &'static str {
        match self {
            ApproachArg::Oracle => "oracle",
            ApproachArg::Ivntr => "ivntr",
            ApproachArg::Random => "random",
            ApproachArg::Gnn => "gnn",
            ApproachArg::Transformer => "transformer",
            ApproachArg::Fosae => "fosae",
            ApproachArg::Grammar => "grammar",
        }
    }
}

/// `--heuristic`
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum HeuristicArg {
    /// Goal atoms not yet true.
    GoalCount,
    /// Additive relaxed cost.
    Hadd,
    /// Max relaxed cost.
    Hmax,
    /// Relaxed plan size.
    Hff,
    /// Landmark cut.
    LmCut,
}

/// `--algorithm`
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum AlgorithmArg {
    /// A*.
    Astar,
    /// Greedy best-first.
    Gbfs,
}

/// `--task-planner`
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum TaskPlannerArg {
    /// ivntr's own search.
    Internal,
    /// An installed Fast Downward.
    FastDownward,
}

impl PlanArgs {
    /// The approach these options name, with its model loaded.
    pub fn approach<'d>(
        &self,
        src: &load::Source,
        domain: &'d Domain,
    ) -> Result<Box<dyn Approach + 'd>, Failure> {
        let cloned = matches!(
            self.approach,
            ApproachArg::Gnn | ApproachArg::Transformer | ApproachArg::Fosae
        );
        if self.policy.is_some() && !cloned {
            return Err(Failure::user(
                "--policy is only used with --approach gnn, transformer or fosae",
            ));
        }
        match (self.approach, &self.model) {
            (a @ (ApproachArg::Ivntr | ApproachArg::Grammar), Some(dir)) => {
                let model = crate::learning::load_model(src, domain, dir)?;
                Ok(Box::new(Ivntr::named(domain, model, a.name())))
            }
            (ApproachArg::Random, Some(dir)) => {
                let model = crate::learning::load_model(src, domain, dir)?;
                Ok(Box::new(ivntr_learner::random::Random::new(domain, model)))
            }
            (a @ (ApproachArg::Gnn | ApproachArg::Transformer | ApproachArg::Fosae), Some(dir)) => {
                // A policy directory written with its model (`ivntr run`, `ivntr baseline
                // --model`) is both.
                let policy = match &self.policy {
                    Some(p) => p,
                    None if crate::baseline::carries_model(dir) => dir,
                    None => {
                        return Err(Failure::user(format!(
                            "--approach {0} needs --policy DIR (from `ivntr baseline --approach {0}`), or --model DIR of a policy written with its model (`ivntr baseline --approach {0} --model MODEL`, or `ivntr run --approach {0}`'s `{0}-seedS/`)",
                            a.name()
                        )));
                    }
                };
                let arch = match a {
                    ApproachArg::Gnn => Architecture::Gnn,
                    ApproachArg::Fosae => Architecture::Fosae,
                    _ => Architecture::Transformer,
                };
                let cloned = crate::baseline::load_policy(src, domain, policy, arch)?;
                let model = crate::learning::load_model(src, domain, dir)?;
                Ok(Box::new(ClonedPolicy::new(domain, model, cloned)))
            }
            (
                a @ (ApproachArg::Ivntr
                | ApproachArg::Grammar
                | ApproachArg::Random
                | ApproachArg::Gnn
                | ApproachArg::Transformer
                | ApproachArg::Fosae),
                None,
            ) => Err(Failure::user(format!(
                "--approach {} needs --model DIR (from `ivntr learn`)",
                a.name()
            ))),
            (ApproachArg::Oracle, Some(_)) => Err(Failure::user(
                "--model is only used with --approach ivntr, grammar, random, gnn, transformer or fosae",
            )),
            (ApproachArg::Oracle, None) => Ok(Box::new(Oracle::new(domain))),
        }
    }

    pub(crate) fn settings(&self, domain: &Domain, seed: u64) -> Result<Settings, Failure> {
        let mut s = Settings::from_domain(domain, seed);
        if let Some(b) = crate::ablate::budget(self.budget.as_deref())? {
            b.apply(&mut s);
        }
        s.duplicate_detection = !self.no_duplicate_detection;
        s.path_fallback = !self.no_path_fallback;
        s.sample_deepening = !self.no_sample_deepening;
        s.noise_rollouts = self.noise_rollouts;
        if let Some(t) = self.timeout {
            if !(t > 0.0 && t.is_finite()) {
                return Err(Failure::user(
                    "--timeout must be a positive number of seconds",
                ));
            }
            s.timeout = t;
        }
        if let Some(n) = self.samples_per_step {
            s.samples_per_step = n.max(1);
        }
        if let Some(n) = self.skeletons {
            s.skeletons = n.max(1);
        }
        if let Some(n) = self.max_samples {
            s.max_samples = n;
        }
        s.task_planner = match self.task_planner {
            TaskPlannerArg::Internal => TaskPlanner::Internal {
                heuristic: match self.heuristic {
                    HeuristicArg::GoalCount => HeuristicKind::GoalCount,
                    HeuristicArg::Hadd => HeuristicKind::Hadd,
                    HeuristicArg::Hmax => HeuristicKind::Hmax,
                    HeuristicArg::Hff => HeuristicKind::Hff,
                    HeuristicArg::LmCut => HeuristicKind::LmCut,
                },
                algorithm: match self.algorithm {
                    AlgorithmArg::Astar => Algorithm::Astar,
                    AlgorithmArg::Gbfs => Algorithm::Gbfs,
                },
            },
            TaskPlannerArg::FastDownward => TaskPlanner::FastDownward {
                command: fast_downward::command().map_err(|e| Failure::user(e.to_string()))?,
                search: self.fd_search.clone(),
            },
        };
        Ok(s)
    }
}

pub(crate) fn plan_failure(src: &load::Source, e: ivntr_planner::sesame::PlanError) -> Failure {
    use ivntr_compiler::simulator::SimError;
    use ivntr_planner::sesame::PlanError;
    match e {
        PlanError::Runtime(r) | PlanError::Sim(SimError::Runtime(r)) => {
            crate::cmd::runtime_failure(src, &r)
        }
        other => Failure::user(other.to_string()),
    }
}

pub(crate) fn progress(n: u64, quiet: bool, what: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(n);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {msg} ({elapsed})")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar.set_prefix(what.to_string());
    bar
}

/// `ivntr plan`
pub fn plan_cmd(cmd: &PlanCmd) -> Result<(), Failure> {
    let (spec, tasks, index, args, seed, json, render) = (
        cmd.spec.as_str(),
        cmd.tasks.as_path(),
        cmd.task,
        &cmd.args,
        cmd.seed,
        cmd.json,
        cmd.render.as_deref(),
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let text = load::read_text(tasks)?;
    let all = tasks_json::parse(&domain, &text)
        .map_err(|e| Failure::user(format!("{}: {e}", tasks.display())))?;
    let chosen: Vec<usize> = match index {
        Some(i) if i < all.len() => vec![i],
        Some(i) => {
            return Err(Failure::user(format!(
                "--task {i}: the file has {} tasks (0..{})",
                all.len(),
                all.len()
            )));
        }
        None => (0..all.len()).collect(),
    };
    let settings = args.settings(&domain, seed)?;
    let approach = args.approach(&src, &domain)?;
    let mut out = Vec::new();
    for i in chosen {
        let (r, reached) = approach
            .solve(&all[i], &settings, i as u64)
            .map_err(|e| plan_failure(&src, e))?;
        if let Some(dir) = render {
            crate::render::render_plan(&domain, dir, i, &all[i], &r.actions, seed)?;
        }
        let names = &all[i].init.objects.names;
        if json {
            out.push(serde_json::json!({
                "task": i,
                "outcome": r.outcome,
                "detail": r.detail,
                "goal_reached": reached,
                "skeleton": r.skeleton,
                "tried": r.tried,
                "actions": r.actions.iter().map(|a| serde_json::json!({
                    "controller": domain.controllers[a.controller].name,
                    "objects": a.objects.iter().map(|&o| names[o as usize].clone()).collect::<Vec<_>>(),
                    "params": a.params,
                })).collect::<Vec<_>>(),
                "stats": r.stats,
            }));
            continue;
        }
        println!(
            "task {i}: {:?}{} in {:.3} s",
            r.outcome,
            r.detail
                .as_ref()
                .map(|d| format!(" ({d})"))
                .unwrap_or_default(),
            r.stats.seconds
        );
        for (k, a) in r.actions.iter().enumerate() {
            let c = &domain.controllers[a.controller];
            let objs: Vec<&str> = a
                .objects
                .iter()
                .map(|&o| names[o as usize].as_str())
                .collect();
            let params: Vec<String> = c
                .params
                .iter()
                .zip(&a.params)
                .map(|(p, v)| format!("{}={v:.4}", p.name))
                .collect();
            let params = if params.is_empty() {
                String::new()
            } else {
                format!(" [{}]", params.join(", "))
            };
            println!("  {k:>3}. {}({}){params}", c.name, objs.join(", "));
        }
        if r.outcome == Outcome::Solved {
            println!(
                "  goal {} after executing the plan",
                if reached { "holds" } else { "does NOT hold" }
            );
        } else if !r.tried.is_empty() {
            println!("  last skeleton tried: {}", r.tried.join(", "));
        }
        let s = &r.stats;
        println!(
            "  {} skeletons, {} samples, {} nodes expanded, {} created, {} ground operators",
            s.skeletons, s.samples, s.expanded, s.created, s.ground_ops
        );
    }
    if json {
        println!("{}", serde_json::Value::Array(out));
    }
    Ok(())
}

/// `ivntr eval`
pub fn eval_cmd(cmd: &EvalCmd) -> Result<(), Failure> {
    let (spec, dist, n, seed, args, json) = (
        cmd.spec.as_str(),
        Dist::from(cmd.dist),
        cmd.n,
        cmd.seed,
        &cmd.args,
        cmd.json,
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let tasks = taskgen::generate(&domain, dist, n, eval_seed(seed)?)
        .map_err(|e| Failure::user(e.to_string()))?;
    let settings = args.settings(&domain, seed)?;
    if cmd.threads == 0 {
        return Err(Failure::user("--threads must be at least 1"));
    }
    let approach = args.approach(&src, &domain)?;
    let bar = progress(n, json, &format!("{} {}", domain.name, dist.name()));
    let mut solved = 0u64;
    // What the planner said of each task it did not solve (the refinement failures, the
    // unreachable atom), so that a failure can be read without replaying it.
    let mut details: std::collections::BTreeMap<usize, String> = Default::default();
    let e = evaluate(
        approach.as_ref(),
        &tasks,
        &settings,
        cmd.threads,
        &mut |i, r, reached| {
            if let (false, Some(d)) = (reached, &r.detail) {
                details.insert(i, d.clone());
            }
            solved += reached as u64;
            bar.inc(1);
            bar.set_message(format!("{solved} solved"));
        },
    )
    .map_err(|e| plan_failure(&src, e))?;
    bar.finish_and_clear();
    let (solved, failures) = (e.solved, &e.failures);
    let (med, max, rate) = (
        e.median_plan_seconds(),
        e.max_plan_seconds(),
        e.success_rate(),
    );
    if json {
        println!(
            "{}",
            serde_json::json!({
                "domain": domain.name, "approach": approach.name(), "dist": dist.name(), "seed": seed,
                "tasks": n, "solved": solved, "success_rate": rate,
                "median_plan_seconds": med, "max_plan_seconds": max,
                "failures": failures.iter().map(|(i, o)| {
                    let mut f = serde_json::json!({"task": i, "outcome": o});
                    if let Some(d) = details.get(i) {
                        f["detail"] = d.as_str().into();
                    }
                    f
                }).collect::<Vec<_>>(),
            })
        );
    } else {
        println!(
            "{} {} {} seed {seed}: {solved}/{n} solved ({:.1}%), planning time median {:.3} s, max {:.3} s",
            domain.name,
            approach.name(),
            dist.name(),
            100.0 * rate,
            med,
            max
        );
        // The replay names everything the failure depends on: the approach's files and the
        // budget it planned under.
        let mut approach = match &args.model {
            Some(m) if args.approach != ApproachArg::Oracle => {
                format!(
                    " --approach {} --model {}",
                    args.approach.name(),
                    m.display()
                )
            }
            _ => String::new(),
        };
        if let Some(p) = &args.policy {
            approach.push_str(&format!(" --policy {}", p.display()));
        }
        if let Some(b) = &args.budget {
            approach.push_str(&format!(" --budget {b}"));
        }
        for (i, o) in failures {
            let detail = details
                .get(i)
                .map(|d| format!(" ({d})"))
                .unwrap_or_default();
            println!(
                "  task {i}: {o:?}{detail}  (replay: ivntr tasks {spec} --dist {} --seed {seed} -n {n} -o t.json && ivntr plan {spec} --tasks t.json --task {i} --seed {seed}{approach})",
                dist.name()
            );
        }
    }
    Ok(())
}

/// `ivntr demos`
pub fn demos_cmd(cmd: &DemosCmd) -> Result<(), Failure> {
    let (spec, n, seed, output, args, quiet) = (
        cmd.spec.as_str(),
        cmd.n,
        cmd.seed,
        cmd.output.as_path(),
        &cmd.args,
        cmd.quiet,
    );
    let src = load::source(spec)?;
    let domain = load::domain_quiet_warnings(&src)?;
    let n = n.unwrap_or_else(|| ivntr_learner::pipeline::default_demos(&domain));
    let tasks = taskgen::generate(&domain, Dist::Train, n, seed)
        .map_err(|e| Failure::user(e.to_string()))?;
    let settings = args.settings(&domain, seed)?;
    let approach = args.approach(&src, &domain)?;
    let bar = progress(n, quiet, &format!("{} demos", domain.name));
    let start = std::time::Instant::now();
    let collected = demos::collect(
        tasks,
        &mut |i, t| {
            approach
                .solve(t, &settings, i)
                .map_err(|e| plan_failure(&src, e))
        },
        &mut |_| bar.inc(1),
    )?;
    let transitions = collected.transitions();
    let file = collected.to_file(&domain, Some(seed), n);
    bar.finish_and_clear();
    let mut text = serde_json::to_string(&file)
        .map_err(|e| Failure::user(format!("cannot encode demonstrations: {e}")))?;
    text.push('\n');
    write_atomic(output, text.as_bytes())?;
    eprintln!(
        "{}: {} demonstrations ({transitions} transitions), {} skipped, in {:.1} s → {}",
        domain.name,
        file.demos.len(),
        file.skipped.len(),
        start.elapsed().as_secs_f64(),
        output.display()
    );
    Ok(())
}
