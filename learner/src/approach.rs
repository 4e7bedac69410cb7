//! Approaches: what plans a task, and the one evaluation every approach goes through.
//!
//! An [`Approach`] solves a task within the planner's budget ([`Settings`]): it plans, executes
//! the plan in the simulator with the task's own noise, and checks the goal
//! ([`ivntr_planner::execute::plan_and_execute`]). [`evaluate`] runs one over tasks and counts
//! the goals reached: success is executed, never predicted. Five approaches exist today,
//! [`Oracle`] (the spec's reference abstraction, operators and samplers), [`Ivntr`] (a model
//! learned from demonstrations), and the baselines Random ([`crate::random::Random`]) and GNN
//! and Transformer ([`crate::policy::ClonedPolicy`]); a baseline is one more implementation,
//! and every command that plans takes any of them.

use crate::classifier::Error;
use crate::model::{LearnConfig, LearnReport, LearnedAbstraction, LearnedSampler, Model};
use crate::model_file::{self, LoadError, ModelFiles};
use crate::pool::Pool;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::Task;
use ivntr_planner::abstraction::SpecAbstraction;
use ivntr_planner::demos::Demo;
use ivntr_planner::execute::{oracle_plan_and_execute, plan_and_execute};
use ivntr_planner::executor::{Executor, Run, closed_loop};
use ivntr_planner::sampler::OracleSampler;
use ivntr_planner::sesame::PlanError;
use ivntr_planner::{Outcome, PlanResult, Settings};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;

/// Something that plans tasks of one domain. Solving takes `&self` and an approach is `Sync`,
/// so that [`evaluate`] can plan several tasks at once: what one task's plan depends on is the
/// task, the settings and its index, never the tasks planned before it.
pub trait Approach: Sync {
    /// The approach's name, as `--approach` spells it and reports print it.
    fn name(&self) -> &'static str;

    /// Plans `task`, the `index`-th task of a run, within `settings`' budget and executes the
    /// plan found: the planning result and whether the goal holds after execution (`false`
    /// when no plan was found). Execution meets the noise of task `index`
    /// ([`ivntr_planner::execute::execution_rng`]).
    fn solve(
        &self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError>;

    /// Plans `task` from what `executor` observes and executes the plan action by action,
    /// replanning from the observed state when it diverges from the plan's, at most `replans`
    /// times ([`ivntr_planner::executor::closed_loop`]); `None` for an approach that does not
    /// plan bilevel (the shooting baselines).
    fn closed_loop(
        &mut self,
        _executor: &mut dyn Executor,
        _task: &Task,
        _settings: &Settings,
        _replans: usize,
    ) -> Option<Result<Run, PlanError>> {
        None
    }
}

/// The spec's own reference abstraction: every predicate it declares, its oracle operators and
/// samplers. It learns nothing; it is what demonstrations are collected with and the upper
/// bound the learned approaches are measured against.
pub struct Oracle<'d> {
    domain: &'d Domain,
}

impl<'d> Oracle<'d> {
    /// The oracle of `domain`.
    pub fn new(domain: &'d Domain) -> Self {
        Oracle { domain }
    }
}

impl Approach for Oracle<'_> {
    fn name(&self) -> &'static str {
        "oracle"
    }

    fn solve(
        &self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError> {
        oracle_plan_and_execute(self.domain, task, settings, index)
    }

    fn closed_loop(
        &mut self,
        executor: &mut dyn Executor,
        task: &Task,
        settings: &Settings,
        replans: usize,
    ) -> Option<Result<Run, PlanError>> {
        Some(closed_loop(
            self.domain,
            &mut SpecAbstraction::new(self.domain),
            &SpecAbstraction::oracle_operators(self.domain),
            &mut OracleSampler::new(self.domain),
            executor,
            task,
            settings,
            replans,
        ))
    }
}

/// IVNTR: invented predicates selected by the planning objective, with the operators and
/// samplers learned for them ([`crate::model`]).
pub struct Ivntr<'d> {
    domain: &'d Domain,
    model: Model,
    /// The approach's name: `ivntr`, or `grammar` for a model learned from the grammar's
    /// predicates, which plans the same way ([`Ivntr::named`]).
    name: &'static str,
}

impl<'d> Ivntr<'d> {
    /// Learns from demonstrations and a candidate pool (selection, operators, samplers), with
    /// the wall time of each stage and advice on the data.
    pub fn learn(
        domain: &'d Domain,
        demos: &[Demo],
        pool: Pool,
        cfg: &LearnConfig,
    ) -> Result<(Self, LearnReport), Error> {
        let (model, report) = crate::model::learn_reported(domain, demos, pool, cfg)?;
        Ok((Ivntr::new(domain, model), report))
    }

    /// A learned model of `domain`.
    pub fn new(domain: &'d Domain, model: Model) -> Self {
        Ivntr::named(domain, model, "ivntr")
    }

    /// A learned model of `domain` under another approach's name (the Grammar baseline's
    /// model is planned with exactly as IVNTR's).
    pub fn named(domain: &'d Domain, model: Model, name: &'static str) -> Self {
        Ivntr {
            domain,
            model,
            name,
        }
    }

    /// Loads a model from the bytes of its files (what [`Ivntr::files`] gave), checking that
    /// it was learned from `spec_text`.
    pub fn load(
        domain: &'d Domain,
        spec_text: &str,
        manifest: &str,
        classifiers: &[u8],
        samplers: &[u8],
    ) -> Result<Self, LoadError> {
        let model = model_file::decode(domain, spec_text, manifest, classifiers, samplers)?;
        Ok(Ivntr::new(domain, model))
    }

    /// The model's files: manifest, classifier and sampler weights, and the learned PDDL
    /// domain. `seed` is recorded in the manifest.
    pub fn files(&self, spec_text: &str, seed: u64) -> Result<ModelFiles, Error> {
        model_file::encode(self.domain, &self.model, spec_text, seed)
    }

    /// The learned model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The learned model, taken out.
    pub fn into_model(self) -> Model {
        self.model
    }
}

impl Approach for Ivntr<'_> {
    fn name(&self) -> &'static str {
        self.name
    }

    fn solve(
        &self,
        task: &Task,
        settings: &Settings,
        index: u64,
    ) -> Result<(PlanResult, bool), PlanError> {
        let m = &self.model;
        plan_and_execute(
            self.domain,
            &mut LearnedAbstraction::new(self.domain, m),
            &m.operators,
            &mut LearnedSampler::new(m),
            task,
            settings,
            index,
        )
    }

    fn closed_loop(
        &mut self,
        executor: &mut dyn Executor,
        task: &Task,
        settings: &Settings,
        replans: usize,
    ) -> Option<Result<Run, PlanError>> {
        let m = &self.model;
        Some(closed_loop(
            self.domain,
            &mut LearnedAbstraction::new(self.domain, m),
            &m.operators,
            &mut LearnedSampler::new(m),
            executor,
            task,
            settings,
            replans,
        ))
    }
}

/// What [`evaluate`] measured over a list of tasks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evaluation {
    /// Tasks attempted.
    pub tasks: u64,
    /// Tasks whose goal held after executing the plan.
    pub solved: u64,
    /// Planning time of each task, in task order (seconds).
    pub plan_seconds: Vec<f64>,
    /// The tasks not solved, with the planner's outcome: [`Outcome::Solved`] there means a
    /// plan was found but its execution did not reach the goal.
    pub failures: Vec<(usize, Outcome)>,
}

impl Evaluation {
    /// Solved tasks as a fraction of those attempted (0 for none).
    pub fn success_rate(&self) -> f64 {
        if self.tasks == 0 {
            0.0
        } else {
            self.solved as f64 / self.tasks as f64
        }
    }

    /// The median planning time (0 for no tasks).
    pub fn median_plan_seconds(&self) -> f64 {
        if self.plan_seconds.is_empty() {
            0.0
        } else {
            median(self.plan_seconds.clone())
        }
    }

    /// The longest planning time (0 for no tasks).
    pub fn max_plan_seconds(&self) -> f64 {
        self.plan_seconds.iter().copied().fold(0.0, f64::max)
    }
}

/// Plans and executes each task with `approach` (task `i` with index `i`), `threads` tasks at
/// a time, calling `each` with every task's index, planning result and whether its goal was
/// reached, in task order. Each task's result is the same at any thread count (its randomness
/// is its index's), except where a wall-clock timeout decides it: tasks planned side by side
/// share the machine, and on one with fewer free cores than `threads` each plans slower. The
/// first error in task order is returned, as one thread would meet it.
pub fn evaluate(
    approach: &dyn Approach,
    tasks: &[Task],
    settings: &Settings,
    threads: usize,
    each: &mut dyn FnMut(usize, &PlanResult, bool),
) -> Result<Evaluation, PlanError> {
    let mut e = Evaluation {
        tasks: tasks.len() as u64,
        ..Evaluation::default()
    };
    let mut record = |i: usize, r: &PlanResult, reached: bool| {
        e.plan_seconds.push(r.stats.seconds);
        if reached {
            e.solved += 1;
        } else {
            e.failures.push((i, r.outcome));
        }
        each(i, r, reached);
    };
    let threads = threads.clamp(1, tasks.len().max(1));
    if threads == 1 {
        for (i, t) in tasks.iter().enumerate() {
            let (r, reached) = approach.solve(t, settings, i as u64)?;
            record(i, &r, reached);
        }
        return Ok(e);
    }
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel();
    let mut first_error = None;
    let mut started = 0;
    std::thread::scope(|s| {
        for _ in 0..threads {
            let (tx, next, stop) = (tx.clone(), &next, &stop);
            let worker = move || {
                while !stop.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(t) = tasks.get(i) else { break };
                    let r = approach.solve(t, settings, i as u64);
                    if r.is_err() {
                        stop.store(true, Ordering::Relaxed);
                    }
                    if tx.send((i, r)).is_err() {
                        break;
                    }
                }
            };
            // Planning evaluates the spec's expressions recursively, as the CLI's main thread
            // does, so each worker gets the same room. A worker that cannot start leaves its
            // share to the others.
            started += std::thread::Builder::new()
                .stack_size(EVAL_STACK_BYTES)
                .spawn_scoped(s, worker)
                .is_ok() as usize;
        }
        drop(tx);
        // Results arrive in completion order; they are recorded in task order.
        let mut pending = std::collections::BTreeMap::new();
        let mut k = 0;
        for (i, r) in rx {
            pending.insert(i, r);
            while let Some(r) = pending.remove(&k) {
                match r {
                    Ok((r, reached)) if first_error.is_none() => record(k, &r, reached),
                    Ok(_) => {}
                    Err(err) => {
                        stop.store(true, Ordering::Relaxed);
                        first_error.get_or_insert(err);
                    }
                }
                k += 1;
            }
        }
    });
    if started == 0 {
        // No thread could be started: plan every task here.
        for (i, t) in tasks.iter().enumerate() {
            let (r, reached) = approach.solve(t, settings, i as u64)?;
            record(i, &r, reached);
        }
    }
    match first_error {
        Some(err) => Err(err),
        None => Ok(e),
    }
}

/// The stack of each of [`evaluate`]'s worker threads (virtual memory, committed as used).
pub const EVAL_STACK_BYTES: usize = 256 << 20;

/// The median; NaN for no values.
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}
