//! A spec's oracle checked against its own dynamics (`ivntr check SPEC --dynamics`).
//!
//! An oracle operator promises what its controller does to the predicates: its preconditions
//! say when the controller applies, its add and delete effects say which atoms become true and
//! false. An operator that disagrees with its controller shows up only as planning failures, so
//! this module executes oracle steps and compares. For `tasks` train and `tasks` test tasks it
//! takes
//!
//! - the steps of the oracle's own plan (planned like `ivntr eval` does, with the spec's
//!   abstraction and samplers, the refined states as simulated), and
//! - *probes*: random ground operators whose preconditions hold, in every state of the plan and
//!   along a random walk from the initial state, each with parameters from the oracle sampler
//!   (up to the spec's `samples_per_step` tries), so that operators the plans rarely use are
//!   exercised too.
//!
//! For each step of operator O bound to objects, the truth of every ground atom of every
//! predicate before and after is compared with O:
//!
//! | kind | meaning |
//! |---|---|
//! | `add-not-true` | an atom O adds does not hold after the step |
//! | `delete-still-true` | an atom O deletes (and does not add) still holds after the step |
//! | `missing-add` | an atom over O's objects became true, and O does not add it |
//! | `missing-delete` | an atom over O's objects became false, and O does not delete it |
//! | `guard-rejects` | O's preconditions hold, but the controller's guard rejected every try |
//! | `sampler-fails` | O's preconditions hold, but its sampler produced nothing in every try |
//!
//! A probe counts as one step: its first try that applies and agrees with O is taken; if none
//! agrees, the discrepancies of its first applied try are counted. So a sampler that only
//! sometimes proposes parameters the operator does not explain is not reported (refinement
//! retries such samples too), while an effect the operator gets wrong, which every try shows,
//! is. Runtime errors of the spec are reported as findings, never panics. Everything is
//! deterministic per seed, except which plans finish within the planning timeout.

use crate::abstraction::SpecAbstraction;
use crate::projection::project;
use crate::sampler::OracleSampler;
use crate::sesame::{Outcome, Settings, plan};
use ivntr_compiler::abstraction::atoms;
use ivntr_compiler::eval::{Machine, Rng, RuntimeError};
use ivntr_compiler::ir::{Dist, Domain, LiftedAtom};
use ivntr_compiler::sampler::{SampleError, sample};
use ivntr_compiler::simulator::{SimError, step};
use ivntr_compiler::state::{GroundAtom, State, Task};
use ivntr_compiler::taskgen;
use ivntr_compiler::value::ObjId;
use rand::{RngExt, SeedableRng};
use serde::Serialize;
use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

/// What to check and how much.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Tasks per distribution (train and test).
    pub tasks: u64,
    /// Seed of the tasks (task `i` of a distribution is drawn as `ivntr demos --seed` would),
    /// the planner and the probes.
    pub seed: u64,
    /// Most simulator steps in all (plan steps and probe tries); the check stops when they are
    /// spent and says so.
    pub max_steps: u64,
    /// Length of the random walk from each task's initial state.
    pub walk: usize,
    /// Probes in each state of the oracle plan.
    pub probes_per_state: usize,
    /// Cap on the spec's planning timeout, seconds.
    pub plan_timeout: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            tasks: 10,
            seed: 0,
            max_steps: 50_000,
            walk: 12,
            probes_per_state: 1,
            plan_timeout: 10.0,
        }
    }
}

/// A controller with parameters whose guard rejects every try (or whose sampler gives nothing)
/// in at least this share of the probes of its operator is reported; below it, the share is
/// shown with the operator but is no discrepancy. (A crowded table can leave no free spot for a
/// block that Blocks' `PutOnTable` may put down, for instance.)
pub const PROBE_FAILURE_SHARE: f64 = 0.2;

/// The kinds of disagreement between an operator and its controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// An add effect does not hold after the step.
    AddNotTrue,
    /// A delete effect (not also added) still holds after the step.
    DeleteStillTrue,
    /// An atom over the operator's objects became true without being added.
    MissingAdd,
    /// An atom over the operator's objects became false without being deleted.
    MissingDelete,
    /// The preconditions hold, yet the guard rejected every try.
    GuardRejects,
    /// The preconditions hold, yet the sampler produced nothing in every try.
    SamplerFails,
}

impl Kind {
    /// The kebab-case name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::AddNotTrue => "add-not-true",
            Kind::DeleteStillTrue => "delete-still-true",
            Kind::MissingAdd => "missing-add",
            Kind::MissingDelete => "missing-delete",
            Kind::GuardRejects => "guard-rejects",
            Kind::SamplerFails => "sampler-fails",
        }
    }

    fn describe(self) -> &'static str {
        match self {
            Kind::AddNotTrue => "adds, but false after the step:",
            Kind::DeleteStillTrue => "deletes, but still true after the step:",
            Kind::MissingAdd => "missing add effect (became true):",
            Kind::MissingDelete => "missing delete effect (became false):",
            Kind::GuardRejects => "preconditions hold, but the guard rejected every try",
            Kind::SamplerFails => "preconditions hold, but the sampler gave nothing in every try",
        }
    }
}

/// Where a step came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Origin {
    /// A step of the oracle's plan.
    Plan,
    /// A random applicable operator in a state of the plan.
    Probe,
    /// A step of the random walk from the initial state.
    Walk,
}

/// One step that shows a discrepancy.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Example {
    /// The distribution of the task.
    pub dist: Dist,
    /// The task's index.
    pub task: u64,
    /// Where the step came from.
    pub origin: Origin,
    /// Its position: the plan step, or the state of the plan (walk: the walk step) it was
    /// probed in.
    pub step: usize,
    /// The operator's variables and the objects bound to them.
    pub objects: Vec<(String, String)>,
    /// The parameters executed (empty for a rejected or parameterless step).
    pub params: Vec<f64>,
    /// The atoms true before the step.
    pub before: Vec<String>,
}

/// One kind of discrepancy of one operator, over one lifted atom.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Discrepancy {
    /// What disagrees.
    pub kind: Kind,
    /// The atom over the operator's variables (empty for guard and sampler findings).
    pub atom: String,
    /// Steps (probes, for guard and sampler findings) that show it.
    pub count: u64,
    /// Of those, steps of oracle plans (the rest are probes and random-walk steps).
    pub in_plans: u64,
    /// The first of them.
    pub example: Example,
}

/// What was checked of one operator.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OperatorReport {
    /// The operator.
    pub operator: String,
    /// Its controller.
    pub controller: String,
    /// Steps compared (plan steps and applied probes).
    pub steps: u64,
    /// Of those, steps of oracle plans.
    pub plan_steps: u64,
    /// Probes: ground instances with their preconditions true that were tried.
    pub probes: u64,
    /// Tries of those probes (a sample each, for a controller with parameters).
    pub tries: u64,
    /// Tries the guard rejected.
    pub guard_rejected_tries: u64,
    /// Tries in which the sampler (or the projection onto the parameter box) produced nothing.
    pub sampler_failed_tries: u64,
    /// Probes in which the guard rejected every try.
    pub probes_rejected: u64,
    /// Probes in which no try got a sample.
    pub probes_without_sample: u64,
    /// Everything that disagrees.
    pub discrepancies: Vec<Discrepancy>,
}

impl OperatorReport {
    /// Fraction of probe tries the guard rejected (0 when there were none).
    pub fn guard_failure_rate(&self) -> f64 {
        if self.tries == 0 {
            0.0
        } else {
            self.guard_rejected_tries as f64 / self.tries as f64
        }
    }
}

/// A runtime error of the spec, or a task that could not be generated or planned.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    /// The distribution of the task.
    pub dist: Dist,
    /// The task's index.
    pub task: u64,
    /// While doing what.
    pub context: String,
    /// The message.
    pub message: String,
    /// Byte range in the spec of the expression that failed, when known.
    pub span: Option<(usize, usize)>,
}

/// The result of a check.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Report {
    /// The domain's name.
    pub domain: String,
    /// The seed.
    pub seed: u64,
    /// Tasks per distribution.
    pub tasks: u64,
    /// Oracle plans tried.
    pub plans: u64,
    /// Of those, solved.
    pub plans_solved: u64,
    /// Steps compared, plan steps and probes.
    pub steps: u64,
    /// Simulator steps run in all.
    pub simulated: u64,
    /// Whether the step budget ran out before every task was checked.
    pub budget_exhausted: bool,
    /// Per operator, in the spec's order.
    pub operators: Vec<OperatorReport>,
    /// Runtime errors and tasks that could not be used.
    pub findings: Vec<Finding>,
}

impl Report {
    /// How many discrepancies (operator, kind, atom) were found.
    pub fn discrepancies(&self) -> usize {
        self.operators.iter().map(|o| o.discrepancies.len()).sum()
    }

    /// No discrepancy and no runtime error.
    pub fn is_clean(&self) -> bool {
        self.discrepancies() == 0 && self.findings.is_empty()
    }

    /// The discrepancy of `operator` of `kind` over `atom`, if reported.
    pub fn find(&self, operator: &str, kind: Kind, atom: &str) -> Option<&Discrepancy> {
        self.operators
            .iter()
            .find(|o| o.operator == operator)?
            .discrepancies
            .iter()
            .find(|d| d.kind == kind && d.atom == atom)
    }
}

/// Checks `domain`'s oracle operators against its controllers.
pub fn check(domain: &Domain, options: &Options) -> Report {
    let mut c = Checker {
        domain,
        options,
        machine: Machine::new(domain),
        sampler_machine: Machine::new(domain),
        acc: domain.operators.iter().map(|_| Acc::default()).collect(),
        report: Report {
            domain: domain.name.clone(),
            seed: options.seed,
            tasks: options.tasks,
            plans: 0,
            plans_solved: 0,
            steps: 0,
            simulated: 0,
            budget_exhausted: false,
            operators: Vec::new(),
            findings: Vec::new(),
        },
    };
    'tasks: for i in 0..options.tasks {
        for dist in [Dist::Train, Dist::Test] {
            if c.report.simulated >= options.max_steps {
                c.report.budget_exhausted = true;
                break 'tasks;
            }
            let task = match taskgen::generate_one(domain, dist, options.seed, i) {
                Ok(t) => t,
                Err(e) => {
                    let span = match &e {
                        taskgen::TaskGenError::Runtime { error, .. } => Some(error.span),
                        _ => None,
                    };
                    c.report.findings.push(Finding {
                        dist,
                        task: i,
                        context: "generating the task".into(),
                        message: e.to_string(),
                        span: span.map(|s| (s.start, s.end)),
                    });
                    // Without a distribution there is nothing more to draw from it.
                    if matches!(
                        e,
                        taskgen::TaskGenError::NoDistribution(_) | taskgen::TaskGenError::NoGoal
                    ) {
                        break 'tasks;
                    }
                    continue;
                }
            };
            if let Err(f) = c.task(dist, i, &task) {
                c.report.findings.push(f);
            }
        }
    }
    let mut report = c.report;
    report.operators = domain
        .operators
        .iter()
        .zip(c.acc)
        .map(|(op, mut acc)| {
            // Probes the guard (or the sampler) refused outright: a precondition the
            // controller does not honour, or a sampler that misses what the guard wants. A
            // parameterless controller's guard is a function of the state, so one such probe
            // is a finding; with parameters, a share of PROBE_FAILURE_SHARE of the probes is.
            let parameterless = domain.controllers[op.controller].params.is_empty();
            for (kind, n) in [
                (Kind::GuardRejects, acc.probes_rejected),
                (Kind::SamplerFails, acc.probes_without_sample),
            ] {
                let share = n as f64 / acc.probes.max(1) as f64;
                if n > 0
                    && (parameterless || share >= PROBE_FAILURE_SHARE)
                    && let Some(example) = acc.failed_examples.remove(&kind)
                {
                    acc.found.insert(
                        (kind, String::new()),
                        Discrepancy {
                            kind,
                            atom: String::new(),
                            count: n,
                            in_plans: 0,
                            example,
                        },
                    );
                }
            }
            let mut discrepancies: Vec<Discrepancy> = acc.found.into_values().collect();
            discrepancies.sort_by(|a, b| a.kind.cmp(&b.kind).then(a.atom.cmp(&b.atom)));
            OperatorReport {
                operator: op.name.clone(),
                controller: domain.controllers[op.controller].name.clone(),
                steps: acc.steps,
                plan_steps: acc.plan_steps,
                probes: acc.probes,
                tries: acc.tries,
                guard_rejected_tries: acc.guard_rejected,
                sampler_failed_tries: acc.sampler_failed,
                probes_rejected: acc.probes_rejected,
                probes_without_sample: acc.probes_without_sample,
                discrepancies,
            }
        })
        .collect();
    report
}

#[derive(Default)]
struct Acc {
    steps: u64,
    plan_steps: u64,
    probes: u64,
    tries: u64,
    guard_rejected: u64,
    sampler_failed: u64,
    /// Probes in which every try was rejected by the guard, or got no sample.
    probes_rejected: u64,
    probes_without_sample: u64,
    /// The first such probe of each kind.
    failed_examples: BTreeMap<Kind, Example>,
    /// Rejections and sampler failures of the last exercised step.
    last_rejected: u64,
    last_no_sample: u64,
    found: BTreeMap<(Kind, String), Discrepancy>,
}

struct Checker<'d, 'o> {
    domain: &'d Domain,
    options: &'o Options,
    machine: Machine<'d>,
    sampler_machine: Machine<'d>,
    acc: Vec<Acc>,
    report: Report,
}

/// Where a step is being checked, for examples and findings.
#[derive(Clone, Copy)]
struct At {
    dist: Dist,
    task: u64,
    origin: Origin,
    step: usize,
}

type Atoms = BTreeSet<GroundAtom>;

/// What disagrees in one step: kinds and lifted atoms.
type Found = Vec<(Kind, String)>;

/// The outcome of one try of a step.
enum Try {
    /// The guard was false.
    Rejected,
    /// The sampler or the projection produced nothing.
    NoSample,
    /// The step applied: its parameters, the state after, its atoms, and what disagrees.
    Applied(Vec<f64>, State, Atoms, Found),
}

impl<'d> Checker<'d, '_> {
    fn finding(&self, at: At, context: &str, e: &RuntimeError) -> Finding {
        Finding {
            dist: at.dist,
            task: at.task,
            context: context.into(),
            message: e.message.clone(),
            span: Some((e.span.start, e.span.end)),
        }
    }

    fn sim_finding(&self, at: At, context: &str, e: SimError) -> Finding {
        match e {
            SimError::Runtime(r) => self.finding(at, context, &r),
            other => Finding {
                dist: at.dist,
                task: at.task,
                context: context.into(),
                message: other.to_string(),
                span: None,
            },
        }
    }

    fn atoms(&mut self, state: &State, at: At) -> Result<Atoms, Finding> {
        atoms(&mut self.machine, state, |_| true)
            .map(|v| v.into_iter().collect())
            .map_err(|e| self.finding(at, "evaluating the predicates", &e))
    }

    fn task(&mut self, dist: Dist, index: u64, task: &Task) -> Result<(), Finding> {
        let domain = self.domain;
        let at0 = At {
            dist,
            task: index,
            origin: Origin::Plan,
            step: 0,
        };
        let init_atoms = self.atoms(&task.init, at0)?;
        // The probes' random stream: one per task and distribution.
        let mut rng = Rng::seed_from_u64(self.options.seed);
        rng.set_stream(index.wrapping_mul(2) + u64::from(dist == Dist::Test));

        // 1. The oracle's plan, step by step, as refinement simulated it.
        let mut settings = Settings::from_domain(domain, self.options.seed);
        settings.timeout = settings.timeout.min(self.options.plan_timeout);
        self.report.plans += 1;
        let result = plan(
            domain,
            &mut SpecAbstraction::new(domain),
            &SpecAbstraction::oracle_operators(domain),
            &mut OracleSampler::new(domain),
            task,
            &settings,
        );
        let mut plan_states: Vec<(State, Atoms)> = vec![(task.init.clone(), init_atoms.clone())];
        match result {
            Err(e) => self.report.findings.push(Finding {
                dist,
                task: index,
                context: "planning".into(),
                message: e.to_string(),
                span: match &e {
                    crate::sesame::PlanError::Runtime(r)
                    | crate::sesame::PlanError::Sim(SimError::Runtime(r)) => {
                        Some((r.span.start, r.span.end))
                    }
                    _ => None,
                },
            }),
            Ok(r) if r.outcome == Outcome::Solved => {
                self.report.plans_solved += 1;
                let names = &task.init.objects;
                for (t, (action, label)) in r.actions.iter().zip(&r.skeleton).enumerate() {
                    let (Some(before), Some(after)) = (r.states.get(t), r.states.get(t + 1)) else {
                        break;
                    };
                    let at = At {
                        dist,
                        task: index,
                        origin: Origin::Plan,
                        step: t,
                    };
                    let before_atoms = plan_states
                        .last()
                        .map(|(_, a)| a.clone())
                        .unwrap_or_default();
                    let after_atoms = self.atoms(after, at)?;
                    self.report.simulated += 1;
                    let Some((op, objects)) = parse_step(domain, label, names) else {
                        plan_states.push((after.clone(), after_atoms));
                        continue;
                    };
                    self.acc[op].plan_steps += 1;
                    let recorded = (action.params.clone(), after.clone(), after_atoms.clone());
                    self.exercise(
                        op,
                        &objects,
                        before,
                        &before_atoms,
                        at,
                        &mut rng,
                        Some(recorded),
                    )?;
                    plan_states.push((after.clone(), after_atoms));
                }
            }
            Ok(_) => {}
        }

        // 2. Probes in every state of the plan.
        for (t, (state, state_atoms)) in plan_states.iter().enumerate() {
            for _ in 0..self.options.probes_per_state {
                if self.report.simulated >= self.options.max_steps {
                    self.report.budget_exhausted = true;
                    return Ok(());
                }
                let at = At {
                    dist,
                    task: index,
                    origin: Origin::Probe,
                    step: t,
                };
                self.probe(state, state_atoms, at, &mut rng)?;
            }
        }

        // 3. A random walk from the initial state.
        let (mut state, mut state_atoms) = (task.init.clone(), init_atoms);
        for t in 0..self.options.walk {
            if self.report.simulated >= self.options.max_steps {
                self.report.budget_exhausted = true;
                return Ok(());
            }
            let at = At {
                dist,
                task: index,
                origin: Origin::Walk,
                step: t,
            };
            match self.probe(&state, &state_atoms, at, &mut rng)? {
                Some((next, next_atoms)) => {
                    state = next;
                    state_atoms = next_atoms;
                }
                None => break,
            }
        }
        Ok(())
    }

    /// Tries a random ground operator whose preconditions hold in `state`; returns the state
    /// it led to, if it applied.
    fn probe(
        &mut self,
        state: &State,
        state_atoms: &Atoms,
        at: At,
        rng: &mut Rng,
    ) -> Result<Option<(State, Atoms)>, Finding> {
        let domain = self.domain;
        // Pick an operator uniformly among those with an applicable grounding, then one of its
        // groundings: rarely applicable operators get probed as often as common ones.
        let applicable: Vec<(usize, Vec<Vec<ObjId>>)> = (0..domain.operators.len())
            .map(|op| (op, applicable(domain, op, state, state_atoms)))
            .filter(|(_, g)| !g.is_empty())
            .collect();
        if applicable.is_empty() {
            return Ok(None);
        }
        let (op, groundings) = &applicable[rng.random_range(0..applicable.len())];
        let op = *op;
        let objects = groundings[rng.random_range(0..groundings.len())].clone();
        self.acc[op].probes += 1;
        let r = self.exercise(op, &objects, state, state_atoms, at, rng, None)?;
        if r.is_none() {
            // Every try failed before the step applied.
            let acc = &mut self.acc[op];
            let kind = if acc.last_rejected >= acc.last_no_sample {
                acc.probes_rejected += 1;
                Kind::GuardRejects
            } else {
                acc.probes_without_sample += 1;
                Kind::SamplerFails
            };
            let example = self.example(op, at, &objects, &[], state, state_atoms);
            self.acc[op].failed_examples.entry(kind).or_insert(example);
        }
        Ok(r)
    }

    /// Runs operator `op` bound to `objects` from `state`: `first` (a transition already
    /// simulated, such as a plan step) counts as the first try. The step agrees with the
    /// operator when some try applies and agrees; otherwise the discrepancies of the first
    /// applied try are recorded. Returns that try's state, or `None` when no try applied.
    #[allow(clippy::too_many_arguments)]
    fn exercise(
        &mut self,
        op: usize,
        objects: &[ObjId],
        state: &State,
        state_atoms: &Atoms,
        at: At,
        rng: &mut Rng,
        first: Option<(Vec<f64>, State, Atoms)>,
    ) -> Result<Option<(State, Atoms)>, Finding> {
        let domain = self.domain;
        let operator = &domain.operators[op];
        let ctrl = &domain.controllers[operator.controller];
        let tries = domain.plan.samples_per_step.max(1);
        let probing = first.is_none();
        let (mut rejected, mut no_sample) = (0u64, 0u64);
        let mut kept: Option<(Vec<f64>, State, Atoms, Found)> = None;
        let mut pending = first;
        for _ in 0..tries {
            let outcome = match pending.take() {
                Some((params, next, next_atoms)) => {
                    let found = compare(domain, op, objects, state_atoms, &next_atoms);
                    Try::Applied(params, next, next_atoms, found)
                }
                None => {
                    self.report.simulated += 1;
                    if probing {
                        self.acc[op].tries += 1;
                    }
                    self.try_step(op, objects, state, state_atoms, at, rng)?
                }
            };
            match outcome {
                Try::Rejected => {
                    rejected += 1;
                    if probing {
                        self.acc[op].guard_rejected += 1;
                    }
                    // Guards are deterministic: without parameters, every try is the same.
                    if ctrl.params.is_empty() {
                        break;
                    }
                }
                Try::NoSample => {
                    no_sample += 1;
                    if probing {
                        self.acc[op].sampler_failed += 1;
                    }
                }
                Try::Applied(params, next, next_atoms, found) => {
                    if found.is_empty() {
                        self.acc[op].steps += 1;
                        self.report.steps += 1;
                        return Ok(Some((next, next_atoms)));
                    }
                    match &kept {
                        // A parameterless controller that gave the same state again is
                        // deterministic here: further tries cannot differ.
                        Some((_, s, _, _)) if ctrl.params.is_empty() && s.data == next.data => {
                            break;
                        }
                        Some(_) => {}
                        None => kept = Some((params, next, next_atoms, found)),
                    }
                }
            }
        }
        self.acc[op].last_rejected = rejected;
        self.acc[op].last_no_sample = no_sample;
        let Some((params, next, next_atoms, found)) = kept else {
            return Ok(None);
        };
        self.acc[op].steps += 1;
        self.report.steps += 1;
        for (kind, atom) in found {
            self.record(op, kind, atom, (at, objects, &params, state), state_atoms);
        }
        Ok(Some((next, next_atoms)))
    }

    fn try_step(
        &mut self,
        op: usize,
        objects: &[ObjId],
        state: &State,
        state_atoms: &Atoms,
        at: At,
        rng: &mut Rng,
    ) -> Result<Try, Finding> {
        let domain = self.domain;
        let operator = &domain.operators[op];
        let ctrl = &domain.controllers[operator.controller];
        let params = if ctrl.params.is_empty() {
            Vec::new()
        } else {
            match sample(&mut self.sampler_machine, operator, objects, state, rng) {
                Ok(p) => match project(&p, &ctrl.params, &ctrl.constraints) {
                    Ok(p) => p,
                    Err(_) => return Ok(Try::NoSample),
                },
                Err(SampleError::Runtime(e)) => {
                    return Err(self.finding(at, &format!("sampling `{}`", operator.name), &e));
                }
                Err(_) => return Ok(Try::NoSample),
            }
        };
        let args = &objects[..ctrl.args.len().min(objects.len())];
        let r = step(
            &mut self.machine,
            state,
            operator.controller,
            args,
            &params,
            rng,
        )
        .map_err(|e| self.sim_finding(at, &format!("stepping `{}`", ctrl.name), e))?;
        if !r.applied {
            return Ok(Try::Rejected);
        }
        let next_atoms = self.atoms(&r.state, at)?;
        let found = compare(domain, op, objects, state_atoms, &next_atoms);
        Ok(Try::Applied(params, r.state, next_atoms, found))
    }

    /// Where a step was, the operator's objects and parameters, and the atoms before it.
    fn example(
        &self,
        op: usize,
        at: At,
        objects: &[ObjId],
        params: &[f64],
        state: &State,
        before: &Atoms,
    ) -> Example {
        let domain = self.domain;
        let names = &state.objects.names;
        let name = |o: ObjId| {
            names
                .get(o as usize)
                .cloned()
                .unwrap_or_else(|| o.to_string())
        };
        Example {
            dist: at.dist,
            task: at.task,
            origin: at.origin,
            step: at.step,
            objects: domain.operators[op]
                .vars
                .iter()
                .zip(objects)
                .map(|((v, _), &o)| (v.clone(), name(o)))
                .collect(),
            params: params.to_vec(),
            before: before
                .iter()
                .map(|a| a.display(domain, &state.objects))
                .collect(),
        }
    }

    /// Counts a discrepancy; the first one of its kind and atom becomes the example.
    fn record(
        &mut self,
        op: usize,
        kind: Kind,
        atom: String,
        (at, objects, params, state): (At, &[ObjId], &[f64], &State),
        before: &Atoms,
    ) {
        if !self.acc[op].found.contains_key(&(kind, atom.clone())) {
            let example = self.example(op, at, objects, params, state, before);
            self.acc[op].found.insert(
                (kind, atom.clone()),
                Discrepancy {
                    kind,
                    atom: atom.clone(),
                    count: 0,
                    in_plans: 0,
                    example,
                },
            );
        }
        if let Some(d) = self.acc[op].found.get_mut(&(kind, atom)) {
            d.count += 1;
            d.in_plans += u64::from(at.origin == Origin::Plan);
        }
    }
}

/// The lifted operator index and the objects of a skeleton step `Op obj ...`.
fn parse_step(
    domain: &Domain,
    label: &str,
    objects: &ivntr_compiler::state::Objects,
) -> Option<(usize, Vec<ObjId>)> {
    let mut parts = label.split(' ');
    let name = parts.next()?;
    let op = domain.operators.iter().position(|o| o.name == name)?;
    let objs: Option<Vec<ObjId>> = parts.map(|n| objects.by_name(n)).collect();
    let objs = objs?;
    (objs.len() == domain.operators[op].vars.len()).then_some((op, objs))
}

/// Every grounding of operator `op` whose preconditions hold among `atoms`.
fn applicable(domain: &Domain, op: usize, state: &State, atoms: &Atoms) -> Vec<Vec<ObjId>> {
    /// Groundings enumerated per operator and state at most.
    const MAX_BINDINGS: usize = 100_000;
    let operator = &domain.operators[op];
    let by_type = &state.objects.by_type;
    let domains: Vec<&[ObjId]> = operator
        .vars
        .iter()
        .map(|(_, t)| by_type.get(*t).map(Vec::as_slice).unwrap_or(&[]))
        .collect();
    let mut out = Vec::new();
    let mut binding: Vec<ObjId> = Vec::with_capacity(domains.len());
    let mut seen = 0usize;
    enumerate(&domains, &mut binding, &mut |b: &[ObjId]| {
        seen += 1;
        let distinct = operator.distinct.iter().all(|&(x, y)| b[x] != b[y]);
        if distinct && operator.pre.iter().all(|a| atoms.contains(&ground(a, b))) {
            out.push(b.to_vec());
        }
        seen < MAX_BINDINGS
    });
    out
}

/// Calls `f` on every binding of `domains` in order, while it returns true.
fn enumerate(
    domains: &[&[ObjId]],
    binding: &mut Vec<ObjId>,
    f: &mut dyn FnMut(&[ObjId]) -> bool,
) -> bool {
    if binding.len() == domains.len() {
        return f(binding);
    }
    for &o in domains[binding.len()] {
        binding.push(o);
        let go_on = enumerate(domains, binding, f);
        binding.pop();
        if !go_on {
            return false;
        }
    }
    true
}

fn ground(a: &LiftedAtom, binding: &[ObjId]) -> GroundAtom {
    GroundAtom {
        pred: a.pred,
        args: a.args.iter().map(|&v| binding[v]).collect(),
    }
}

/// `P(x, y)` over the operator's variable names.
fn lifted_name(domain: &Domain, op: usize, pred: usize, vars: &[usize]) -> String {
    let names = &domain.operators[op].vars;
    let args: Vec<&str> = vars
        .iter()
        .map(|&v| names.get(v).map_or("?", |(n, _)| n.as_str()))
        .collect();
    format!("{}({})", domain.predicates[pred].name, args.join(", "))
}

/// What disagrees between operator `op` bound to `objects` and a step from `before` to
/// `after`.
fn compare(
    domain: &Domain,
    op: usize,
    objects: &[ObjId],
    before: &Atoms,
    after: &Atoms,
) -> Vec<(Kind, String)> {
    let operator = &domain.operators[op];
    let mut out: Vec<(Kind, String)> = Vec::new();
    let mut push = |k: Kind, s: String| {
        if !out.contains(&(k, s.clone())) {
            out.push((k, s));
        }
    };
    let adds: BTreeSet<GroundAtom> = operator.add.iter().map(|a| ground(a, objects)).collect();
    let dels: BTreeSet<GroundAtom> = operator.del.iter().map(|a| ground(a, objects)).collect();
    for a in &operator.add {
        if !after.contains(&ground(a, objects)) {
            push(Kind::AddNotTrue, lifted_name(domain, op, a.pred, &a.args));
        }
    }
    for a in &operator.del {
        let g = ground(a, objects);
        if !adds.contains(&g) && after.contains(&g) {
            push(
                Kind::DeleteStillTrue,
                lifted_name(domain, op, a.pred, &a.args),
            );
        }
    }
    // Atoms over the operator's objects that changed.
    let over_objects = |g: &GroundAtom| g.args.iter().all(|o| objects.contains(o));
    let lift = |g: &GroundAtom| -> Vec<usize> {
        g.args
            .iter()
            .map(|o| objects.iter().position(|x| x == o).unwrap_or(usize::MAX))
            .collect()
    };
    for g in after.difference(before).filter(|g| over_objects(g)) {
        if !adds.contains(g) {
            push(Kind::MissingAdd, lifted_name(domain, op, g.pred, &lift(g)));
        }
    }
    for g in before.difference(after).filter(|g| over_objects(g)) {
        if !dels.contains(g) && !adds.contains(g) {
            push(
                Kind::MissingDelete,
                lifted_name(domain, op, g.pred, &lift(g)),
            );
        }
    }
    out
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let from_plans: u64 = self.operators.iter().map(|o| o.plan_steps).sum();
        writeln!(
            f,
            "dynamics of {} (seed {}): {} train + {} test tasks, {}/{} oracle plans solved; {} steps compared ({} from plans, {} probes)",
            self.domain,
            self.seed,
            self.tasks,
            self.tasks,
            self.plans_solved,
            self.plans,
            self.steps,
            from_plans,
            self.steps.saturating_sub(from_plans),
        )?;
        let width = self
            .operators
            .iter()
            .map(|o| o.operator.len())
            .max()
            .unwrap_or(0);
        for o in &self.operators {
            let status = match o.discrepancies.len() {
                0 if o.steps == 0 && o.probes == 0 => "not exercised".to_string(),
                0 => "ok".to_string(),
                1 => "1 discrepancy".to_string(),
                n => format!("{n} discrepancies"),
            };
            let mut line = format!(
                "  {:<width$}  {:>5} steps  {status}",
                o.operator,
                o.steps,
                width = width
            );
            if o.guard_rejected_tries > 0 {
                line.push_str(&format!(
                    "  (guard rejected {} of {} probe tries, {:.0}%",
                    o.guard_rejected_tries,
                    o.tries,
                    100.0 * o.guard_failure_rate()
                ));
                if o.probes_rejected > 0 {
                    line.push_str(&format!(
                        "; every try of {} of {} probes",
                        o.probes_rejected, o.probes
                    ));
                }
                line.push(')');
            }
            if o.probes_without_sample > 0 {
                line.push_str(&format!(
                    "  (no sample in any try of {} of {} probes)",
                    o.probes_without_sample, o.probes
                ));
            }
            writeln!(f, "{line}")?;
            for d in &o.discrepancies {
                let of = match d.kind {
                    Kind::GuardRejects | Kind::SamplerFails => format!("{} probes", o.probes),
                    _ => format!("{} steps ({} in plans)", o.steps, d.in_plans),
                };
                if d.atom.is_empty() {
                    writeln!(f, "    {} ×{} of {of}", d.kind.describe(), d.count)?;
                } else {
                    writeln!(
                        f,
                        "    {} {}  ×{} of {of}",
                        d.kind.describe(),
                        d.atom,
                        d.count
                    )?;
                }
                let e = &d.example;
                let objects: Vec<String> =
                    e.objects.iter().map(|(v, o)| format!("{v}={o}")).collect();
                let params = if e.params.is_empty() {
                    String::new()
                } else {
                    let p: Vec<String> = e.params.iter().map(|x| format!("{x:.4}")).collect();
                    format!(" [{}]", p.join(", "))
                };
                let origin = match e.origin {
                    Origin::Plan => format!("plan step {}", e.step),
                    Origin::Probe => format!("probe in the state before plan step {}", e.step),
                    Origin::Walk => format!("random walk step {}", e.step),
                };
                writeln!(
                    f,
                    "      e.g. {} task {}, {origin}: {}({}){params}",
                    e.dist.name(),
                    e.task,
                    o.operator,
                    objects.join(", ")
                )?;
                writeln!(f, "      before: {}", e.before.join(", "))?;
            }
        }
        for x in &self.findings {
            writeln!(
                f,
                "  error: {} task {}, {}: {}",
                x.dist.name(),
                x.task,
                x.context,
                x.message
            )?;
        }
        if self.budget_exhausted {
            writeln!(
                f,
                "  (the step budget ran out before every task was checked)"
            )?;
        }
        let n = self.discrepancies();
        if n == 0 && self.findings.is_empty() {
            write!(f, "no discrepancy")
        } else {
            let ops = self
                .operators
                .iter()
                .filter(|o| !o.discrepancies.is_empty())
                .count();
            write!(
                f,
                "{n} discrepanc{} in {ops} operator{}",
                if n == 1 { "y" } else { "ies" },
                if ops == 1 { "" } else { "s" }
            )?;
            if !self.findings.is_empty() {
                write!(
                    f,
                    ", {} runtime error{}",
                    self.findings.len(),
                    if self.findings.len() == 1 { "" } else { "s" }
                )?;
            }
            Ok(())
        }
    }
}
