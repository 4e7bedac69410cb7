//! One seed of the evaluation protocol, end to end: oracle demonstrations of the seed's train
//! tasks, invention, selection, operators and samplers, then the learned model and the oracle
//! on held-out tasks of both distributions, and how well the invented predicates recover the
//! oracle's ([`run_seed`]).
//!
//! This is `ivntr run`'s work for one seed, with the side effects left to the caller through
//! [`SeedIo`]: where finished invention groups are kept (a checkpoint), progress, and what to do
//! with the model once it is learned (write it before the long evaluation starts).
//!
//! Baselines ([`Baseline`]) asked for are evaluated on the same tasks after the learned model,
//! each with the seed's model's dummy operators and samplers, as Table I's are.

use crate::agreement::{Recovery, recovery};
use crate::approach::{Approach, Evaluation, Ivntr, Oracle, evaluate};
use crate::classifier::Error;
use crate::grammar::GrammarConfig;
use crate::group::Group;
use crate::model::{LearnConfig, Model, Source};
use crate::policy::ClonedPolicy;
use crate::policy::training::{CloneConfig, Cloned, clone_behaviour};
use crate::pool::{GroupStore, InventConfig, groups_of, invent_with};
use crate::random::Random;
use crate::search::SearchProgress;
use crate::transitions::Transitions;
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::state::{State, Task};
use ivntr_compiler::taskgen::{self, TaskGenError};
use ivntr_planner::Settings;
use ivntr_planner::demos::{self, Demo};
use ivntr_planner::protocol::eval_seed;
use ivntr_planner::sesame::PlanError;
use std::time::Instant;

/// Oracle demonstrations per seed when neither the caller nor the spec (`learn { demos: N }`)
/// says.
pub const DEFAULT_DEMOS: u64 = 500;

/// The demonstrations a seed of `domain` learns from by default: the spec's `learn { demos }`,
/// else [`DEFAULT_DEMOS`].
pub fn default_demos(domain: &Domain) -> u64 {
    domain.learn.demos.unwrap_or(DEFAULT_DEMOS)
}

/// What one seed runs with.
#[derive(Clone, Debug)]
pub struct SeedSettings {
    /// Oracle demonstrations (train tasks drawn with the seed).
    pub demos: u64,
    /// Evaluation tasks per distribution (drawn with seed + 10 000).
    pub tasks: u64,
    /// Invention settings (their seeds are the seed's).
    pub invent: InventConfig,
    /// Model-learning settings.
    pub learn: LearnConfig,
    /// Baselines to evaluate beside the learned model, in this order.
    pub baselines: Vec<Baseline>,
    /// Evaluation bounded by nodes and samples instead of the spec's timeout (`None`: the
    /// timeout, as the reference).
    pub budget: Option<ivntr_planner::budget::Budget>,
    /// Evaluation tasks planned at once ([`evaluate`]; 1: one after another, as the
    /// reference).
    pub eval_threads: usize,
}

/// A Table I baseline that a seed evaluates on the learned model's tasks, with that model's
/// dummy operators and samplers.
#[derive(Clone, Debug, PartialEq)]
pub enum Baseline {
    /// Uniformly random shooting ([`crate::random`]).
    Random,
    /// A GNN or Transformer cloned from the seed's demonstrations with these settings
    /// ([`crate::policy`]).
    Cloned(CloneConfig),
    /// Predicates enumerated from a feature grammar ([`crate::grammar`]), then selected and
    /// learned from as the learned model is, with the seed's learning settings.
    Grammar(GrammarConfig),
}

impl Baseline {
    /// As `--approach` spells it.
    pub fn name(&self) -> &'static str {
        match self {
            Baseline::Random => "random",
            Baseline::Cloned(c) => c.architecture.name(),
            Baseline::Grammar(_) => "grammar",
        }
    }
}

/// What a baseline did on a seed.
pub struct BaselineOutcome {
    /// Its name ([`Baseline::name`]).
    pub name: &'static str,
    /// On the train tasks.
    pub train: Evaluation,
    /// On the test tasks.
    pub test: Evaluation,
    /// Training wall time, seconds (0 for one that learns nothing of its own).
    pub learn_seconds: f64,
    /// Evaluation wall time (both distributions), seconds.
    pub eval_seconds: f64,
    /// The trained policy network, to keep.
    pub policy: Option<Cloned>,
    /// The learned model of a baseline that learns one (Grammar), to keep.
    pub model: Option<Model>,
}

/// Which stage a task of [`SeedIo::task_done`] belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Collecting oracle demonstrations.
    Demos,
    /// The learned model on train-distribution tasks.
    Train,
    /// The learned model on test-distribution tasks.
    Test,
    /// The oracle on the same train tasks.
    OracleTrain,
    /// The oracle on the test tasks (its states measure recovery).
    OracleTest,
    /// A baseline (by name) on the train tasks.
    BaselineTrain(&'static str),
    /// A baseline on the test tasks.
    BaselineTest(&'static str),
}

/// The caller's side of [`run_seed`]: storage and progress.
pub struct SeedIo<'a> {
    /// Keeps finished invention groups and hands them back after an interruption.
    pub store: &'a mut dyn GroupStore,
    /// Called once with the groups invention will search, before it starts.
    pub groups: &'a mut dyn FnMut(&[Group]),
    /// Called as invention searches group `index`, from worker threads.
    pub search: &'a (dyn Fn(usize, &Group, SearchProgress) + Sync),
    /// Called after each task of a phase, with the tasks of the phase done so far and in all.
    pub task_done: &'a mut dyn FnMut(Phase, u64, u64),
    /// Called with the learned model before evaluation starts (to keep it whatever happens
    /// next).
    pub learned: &'a mut dyn FnMut(&Ivntr<'_>) -> Result<(), crate::pool::StoreError>,
}

/// Wall time per stage, seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageSeconds {
    /// Collecting demonstrations.
    pub demos: f64,
    /// Invention.
    pub invention: f64,
    /// The atom table of the pool's predicates on the demonstrations' states.
    pub atoms: f64,
    /// Where the controllers cannot run ([`crate::feasibility`]).
    pub feasibility: f64,
    /// Selection.
    pub selection: f64,
    /// Operators.
    pub operators: f64,
    /// Samplers.
    pub samplers: f64,
    /// The check on the larger tasks and its repair rounds ([`crate::repair`]).
    pub repair: f64,
    /// Demonstrations through samplers.
    pub learning: f64,
    /// The learned model on the train tasks.
    pub eval_train: f64,
    /// The learned model on the test tasks.
    pub eval_test: f64,
    /// Oracle plans of the test tasks and the agreement measurements.
    pub agreement: f64,
}

/// How the invented predicates recover each oracle predicate: the best of the whole pool and
/// the best selected one, on the held-out demonstrations' states and on the states of oracle
/// plans of the test tasks (more objects than any demonstration).
#[derive(Clone, Debug)]
pub struct Recoveries {
    /// The pool, held-out demonstrations.
    pub pool_heldout: Vec<Recovery>,
    /// The pool, test-task states.
    pub pool_test: Vec<Recovery>,
    /// The selected predicates, held-out demonstrations.
    pub selected_heldout: Vec<Recovery>,
    /// The selected predicates, test-task states.
    pub selected_test: Vec<Recovery>,
}

/// What one seed produced.
pub struct SeedOutcome {
    /// Demonstrations collected.
    pub demos: usize,
    /// Their transitions.
    pub transitions: usize,
    /// Demonstrations held out from training (whole).
    pub heldout_demos: usize,
    /// Candidates in the pool.
    pub candidates: usize,
    /// The learned model.
    pub model: Model,
    /// The learned model on the train tasks.
    pub train: Evaluation,
    /// The learned model on the test tasks.
    pub test: Evaluation,
    /// The oracle on the same train tasks.
    pub oracle_train: Evaluation,
    /// Recovery of the oracle predicates.
    pub recovery: Recoveries,
    /// The baselines asked for, in order.
    pub baselines: Vec<BaselineOutcome>,
    /// Warnings an author can act on ([`crate::advice`]), as text.
    pub advice: Vec<String>,
    /// What selection's rehearsals did ([`crate::model::LearnReport::rehearsal_lines`]);
    /// empty without `--rehearse`.
    pub rehearsals: Vec<String>,
    /// What the check of the model on the larger tasks and its repair rounds did
    /// ([`crate::model::LearnReport::repair_lines`]).
    pub repairs: Vec<String>,
    /// Wall time per stage.
    pub seconds: StageSeconds,
}

impl SeedOutcome {
    /// The names of the invented predicates the model selected.
    pub fn selected(&self) -> Vec<String> {
        (self.model.predicates.iter())
            .filter(|p| matches!(p.0, Source::Invented(_)))
            .map(|p| p.1.clone())
            .collect()
    }
}

/// Why a seed failed.
#[derive(Debug)]
pub enum SeedError {
    /// The oracle solved none of the train tasks.
    NoDemonstrations {
        /// Tasks tried.
        tasks: u64,
        /// The seed.
        seed: u64,
    },
    /// The seed has no evaluation seed (it is within 10 000 of `u64::MAX`).
    SeedTooLarge(u64),
    /// The task generator failed.
    Tasks(TaskGenError),
    /// Planning failed (the spec at runtime, or an external planner).
    Plan(PlanError),
    /// Training a network failed.
    Training(Error),
    /// Evaluating the classifiers to measure recovery failed.
    Agreement(Error),
    /// The caller's [`SeedIo::learned`] failed.
    Keep(crate::pool::StoreError),
}

impl std::fmt::Display for SeedError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SeedError::NoDemonstrations { tasks, seed } => write!(
                f,
                "the oracle solved none of the {tasks} train tasks of seed {seed}"
            ),
            SeedError::SeedTooLarge(s) => write!(f, "seed {s} has no evaluation seed"),
            SeedError::Tasks(e) => write!(f, "{e}"),
            SeedError::Plan(e) => write!(f, "{e}"),
            SeedError::Training(e) => write!(f, "training failed: {e}"),
            SeedError::Agreement(e) => write!(f, "measuring agreement failed: {e}"),
            SeedError::Keep(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SeedError {}

/// Runs seed `seed` of the evaluation protocol on `domain` (see the module docs).
pub fn run_seed(
    domain: &Domain,
    seed: u64,
    settings: &SeedSettings,
    io: SeedIo<'_>,
) -> Result<SeedOutcome, SeedError> {
    let mut sec = StageSeconds::default();
    let start = Instant::now();
    let demos = oracle_demos(domain, seed, settings, io.task_done)?;
    sec.demos = start.elapsed().as_secs_f64();

    let t = Instant::now();
    let transitions = Transitions::from_demos(&demos, settings.invent.unary.seed);
    (io.groups)(&groups_of(domain, &transitions, &settings.invent));
    let pool = invent_with(domain, &transitions, &settings.invent, io.search, io.store)
        .map_err(SeedError::Training)?;
    sec.invention = t.elapsed().as_secs_f64();
    let candidates = pool.predicates.len();
    let (ivntr, report) =
        Ivntr::learn(domain, &demos, pool, &settings.learn).map_err(SeedError::Training)?;
    let stages = report.stages;
    let mut advice: Vec<String> = report.advice.iter().map(|a| a.to_string()).collect();
    let rehearsals = report.rehearsal_lines();
    let repairs = report.repair_lines();
    sec.atoms = stages.atoms;
    sec.feasibility = stages.feasibility;
    sec.selection = stages.selection;
    sec.operators = stages.operators;
    sec.samplers = stages.samplers;
    sec.repair = stages.repair;
    sec.learning = start.elapsed().as_secs_f64();
    (io.learned)(&ivntr).map_err(SeedError::Keep)?;

    let ev = EvalTasks::new(domain, seed, settings)?;
    let t = Instant::now();
    let train = ev.run(&ivntr, Dist::Train, Phase::Train, None, io.task_done)?;
    sec.eval_train = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let test = ev.run(&ivntr, Dist::Test, Phase::Test, None, io.task_done)?;
    sec.eval_test = t.elapsed().as_secs_f64();
    let baselines = evaluate_baselines(
        domain,
        &demos,
        &transitions,
        ivntr.model(),
        settings,
        &ev,
        io.task_done,
        &mut |_| Ok(()),
    )?;
    // The oracle on the same train tasks: far below it, the learned abstraction is what fails
    // (train tasks are the demonstrations' distribution), not the generalisation to test.
    let oracle_train = ev.run(
        &Oracle::new(domain),
        Dist::Train,
        Phase::OracleTrain,
        None,
        io.task_done,
    )?;
    let percent = |e: &Evaluation| 100.0 * e.solved as f64 / e.tasks.max(1) as f64;
    if percent(&train) + FAR_BELOW < percent(&oracle_train) {
        advice.push(format!(
            "the learned model solves {:.0}% of train tasks where the oracle solves {:.0}%: the learned abstraction, not the larger test tasks, is what fails; see the recovered predicates and the operators in model-seed{seed}/domain.pddl",
            percent(&train),
            percent(&oracle_train)
        ));
    }

    // Agreement on states the learner never trained on: the held-out demonstrations', and
    // those of oracle plans of the test tasks (more objects than any demonstration).
    let t = Instant::now();
    let heldout: Vec<&State> = (transitions.val_demos.iter())
        .flat_map(|&k| demos[k].states.iter())
        .collect();
    let mut oracle_paths = Vec::new();
    ev.run(
        &Oracle::new(domain),
        Dist::Test,
        Phase::OracleTest,
        Some(&mut oracle_paths),
        io.task_done,
    )?;
    let test_states: Vec<&State> = oracle_paths.iter().flatten().collect();
    let model = ivntr.into_model();
    let recovery =
        recoveries(domain, &model, &heldout, &test_states).map_err(SeedError::Agreement)?;
    sec.agreement = t.elapsed().as_secs_f64();

    Ok(SeedOutcome {
        demos: demos.len(),
        transitions: transitions.all.len(),
        heldout_demos: transitions.val_demos.len(),
        candidates,
        model,
        train,
        test,
        oracle_train,
        recovery,
        baselines,
        advice,
        rehearsals,
        repairs,
        seconds: sec,
    })
}

/// Evaluates the baselines of `settings` on seed `seed` of `domain`, whose learned model is
/// `model`, exactly as [`run_seed`] does after evaluating that model: the same oracle
/// demonstrations (collected again: they are a function of the spec, the seed and their
/// number), the same tasks and the same planner settings, so the same figures. This adds
/// baselines to a seed learned earlier without learning it again. `finished` is called with
/// each baseline as it is done, to keep it whatever happens to the ones after it.
pub fn run_baselines(
    domain: &Domain,
    seed: u64,
    settings: &SeedSettings,
    model: &Model,
    task_done: &mut dyn FnMut(Phase, u64, u64),
    finished: &mut dyn FnMut(&BaselineOutcome) -> Result<(), crate::pool::StoreError>,
) -> Result<Vec<BaselineOutcome>, SeedError> {
    let demos = oracle_demos(domain, seed, settings, task_done)?;
    let transitions = Transitions::from_demos(&demos, settings.invent.unary.seed);
    let ev = EvalTasks::new(domain, seed, settings)?;
    evaluate_baselines(
        domain,
        &demos,
        &transitions,
        model,
        settings,
        &ev,
        task_done,
        finished,
    )
}

/// The oracle's demonstrations of the seed's train tasks.
fn oracle_demos(
    domain: &Domain,
    seed: u64,
    settings: &SeedSettings,
    task_done: &mut dyn FnMut(Phase, u64, u64),
) -> Result<Vec<Demo>, SeedError> {
    let n = settings.demos;
    let tasks = taskgen::generate(domain, Dist::Train, n, seed).map_err(SeedError::Tasks)?;
    let mut done = 0;
    let demos = demos::collect_oracle(
        domain,
        tasks,
        &Settings::from_domain(domain, seed),
        &mut |_| {
            done += 1;
            task_done(Phase::Demos, done, n)
        },
    )
    .map_err(SeedError::Plan)?
    .into_demos();
    if demos.is_empty() {
        return Err(SeedError::NoDemonstrations { tasks: n, seed });
    }
    Ok(demos)
}

/// A seed's evaluation tasks (drawn with [`eval_seed`]) and the planner settings every
/// approach is evaluated with.
struct EvalTasks {
    train: Vec<Task>,
    test: Vec<Task>,
    plan: Settings,
    threads: usize,
}

impl EvalTasks {
    fn new(domain: &Domain, seed: u64, settings: &SeedSettings) -> Result<Self, SeedError> {
        let eseed = eval_seed(seed).ok_or(SeedError::SeedTooLarge(seed))?;
        let tasks_of = |dist| taskgen::generate(domain, dist, settings.tasks, eseed);
        let mut plan = Settings::from_domain(domain, seed);
        if let Some(b) = &settings.budget {
            b.apply(&mut plan);
        }
        // Evaluation's two ablations; the learning ones are in `settings.learn`, with them.
        let ablations = &settings.learn.ablations;
        plan.duplicate_detection = !ablations.has(crate::ablation::Ablation::Duplicates);
        plan.path_fallback = !ablations.has(crate::ablation::Ablation::PathFallback);
        plan.sample_deepening = !ablations.has(crate::ablation::Ablation::SampleDeepening);
        if ablations.has(crate::ablation::Ablation::NoiseRollouts) {
            plan.noise_rollouts = 0;
        }
        Ok(EvalTasks {
            train: tasks_of(Dist::Train).map_err(SeedError::Tasks)?,
            test: tasks_of(Dist::Test).map_err(SeedError::Tasks)?,
            plan,
            threads: settings.eval_threads,
        })
    }

    /// Evaluates `approach` on the tasks of `dist`, reporting each as `phase`; the states of
    /// the plans that reached their goal go to `paths` where given.
    fn run(
        &self,
        approach: &dyn Approach,
        dist: Dist,
        phase: Phase,
        mut paths: Option<&mut Vec<Vec<State>>>,
        task_done: &mut dyn FnMut(Phase, u64, u64),
    ) -> Result<Evaluation, SeedError> {
        let tasks = match dist {
            Dist::Train => &self.train,
            Dist::Test => &self.test,
        };
        let total = tasks.len() as u64;
        evaluate(
            approach,
            tasks,
            &self.plan,
            self.threads,
            &mut |i, r, reached| {
                if let (true, Some(p)) = (reached, paths.as_deref_mut()) {
                    p.push(r.states.clone());
                }
                task_done(phase, i as u64 + 1, total)
            },
        )
        .map_err(SeedError::Plan)
    }
}

/// Learns (where they learn) and evaluates each baseline of `settings` on the seed's tasks,
/// handing each to `finished` as it is done.
#[allow(clippy::too_many_arguments)]
fn evaluate_baselines(
    domain: &Domain,
    demos: &[Demo],
    transitions: &Transitions,
    model: &Model,
    settings: &SeedSettings,
    ev: &EvalTasks,
    task_done: &mut dyn FnMut(Phase, u64, u64),
    finished: &mut dyn FnMut(&BaselineOutcome) -> Result<(), crate::pool::StoreError>,
) -> Result<Vec<BaselineOutcome>, SeedError> {
    let mut baselines = Vec::new();
    for b in &settings.baselines {
        let t = Instant::now();
        // Random and the cloned policies shoot with the learned model's dummy operators and
        // samplers; the Grammar baseline learns its own model.
        let (approach, policy, own): (Box<dyn Approach + '_>, _, _) = match b {
            Baseline::Random => (Box::new(Random::new(domain, model.clone())), None, None),
            Baseline::Cloned(cfg) => {
                let c = clone_behaviour(domain, demos, cfg).map_err(SeedError::Training)?;
                (
                    Box::new(ClonedPolicy::new(domain, model.clone(), c.clone())),
                    Some(c),
                    None,
                )
            }
            Baseline::Grammar(cfg) => {
                let pool = crate::grammar::enumerate(domain, transitions, cfg)
                    .map_err(SeedError::Training)?;
                let (g, _) = Ivntr::learn(domain, demos, pool, &settings.learn)
                    .map_err(SeedError::Training)?;
                let own = g.model().clone();
                (
                    Box::new(Ivntr::named(domain, g.into_model(), "grammar")),
                    None,
                    Some(own),
                )
            }
        };
        let learn_seconds = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let name = b.name();
        let train = ev.run(
            approach.as_ref(),
            Dist::Train,
            Phase::BaselineTrain(name),
            None,
            task_done,
        )?;
        let test = ev.run(
            approach.as_ref(),
            Dist::Test,
            Phase::BaselineTest(name),
            None,
            task_done,
        )?;
        let done = BaselineOutcome {
            name,
            train,
            test,
            learn_seconds,
            eval_seconds: t.elapsed().as_secs_f64(),
            policy,
            model: own,
        };
        finished(&done).map_err(SeedError::Keep)?;
        baselines.push(done);
    }
    Ok(baselines)
}

/// Train success this many percentage points below the oracle's on the same tasks is worth a
/// warning.
pub const FAR_BELOW: f64 = 10.0;

/// Per oracle predicate, the best pool candidate and the best selected predicate on the two
/// state sets.
fn recoveries(
    domain: &Domain,
    model: &Model,
    heldout: &[&State],
    test: &[&State],
) -> Result<Recoveries, Error> {
    let all: Vec<usize> = (0..model.pool.predicates.len()).collect();
    let selected: Vec<usize> = (model.predicates.iter())
        .filter_map(|p| match p.0 {
            Source::Invented(i) => Some(i),
            Source::Spec(_) => None,
        })
        .collect();
    Ok(Recoveries {
        pool_heldout: recovery(domain, &model.pool, &all, heldout)?,
        pool_test: recovery(domain, &model.pool, &all, test)?,
        selected_heldout: recovery(domain, &model.pool, &selected, heldout)?,
        selected_test: recovery(domain, &model.pool, &selected, test)?,
    })
}
