//! A learned abstraction for planning: the spec's given predicates and the selected invented
//! ones, the learned operators over them, and the learned samplers. It implements the planner's
//! [`Abstraction`] and [`Sampler`], so SeSamE plans with it exactly as with the oracle.

use crate::ablation::{Ablation, Ablations};
use crate::acceptance::{self, AcceptanceStep, Examples};
use crate::advice::Advice;
use crate::classifier::Error;
use crate::feasibility::{FeasibilityConfig, refused_groundings};
use crate::pool::Pool;
use crate::relaxation::relax_preconditions;
use crate::samplers::{GaussianSampler, OperatorSampler, SamplerStep};
use crate::selection::{
    AtomTable, Choice, Score, SelectConfig, Step, given_predicates, operators_for, select,
    state_atoms,
};
use crate::training::TrainConfig;
use crate::variants::Table;
use ivntr_compiler::eval::{Machine, Rng, RuntimeError};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::types::TypeId;
use ivntr_compiler::value::ObjId;
use ivntr_planner::demos::Demo;
use ivntr_planner::{Abstraction, LiftedOperator, Sampler};
use std::collections::HashMap;
use std::sync::Arc;

/// Where a model predicate's truth comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Source {
    /// A spec predicate given to the learner (goal, static, given), by id.
    Spec(usize),
    /// A pool predicate, by index.
    Invented(usize),
}

/// A learned model.
#[derive(Clone, Debug)]
pub struct Model {
    /// Its predicates: where each comes from, its name and argument types.
    pub predicates: Vec<(Source, String, Vec<TypeId>)>,
    /// Learned operators over them (one per demonstrated controller).
    pub operators: Vec<LiftedOperator>,
    /// The sampler of each operator (`None`: no parameters).
    pub samplers: Vec<Option<OperatorSampler>>,
    /// The pool the invented predicates come from.
    pub pool: Pool,
    /// The selection's final objective and its climb.
    pub selection: (Score, Vec<Step>),
    /// The deviations from the reference switched off while learning it (empty: none).
    pub ablations: Ablations,
    /// Whether selection rehearsed its set on the larger tasks ([`LearnConfig::rehearse`]).
    pub rehearsed: bool,
    /// The pool candidates selection was not allowed to choose ([`LearnConfig::exclude`]).
    pub excluded: Vec<String>,
    /// The candidates whose classifiers broke the learned operators' frame on the larger tasks
    /// and whose bases the kept set was climbed without ([`crate::repair`]; empty: the climb's
    /// own set was kept).
    pub repaired: Vec<String>,
}

/// Settings of model learning after invention.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnConfig {
    /// Selection.
    pub select: SelectConfig,
    /// Sampler training.
    pub sampler: TrainConfig,
    /// Seed of the samplers' initialisation and mini-batches.
    pub seed: u64,
    /// Deviations from the reference switched off ([`LearnConfig::ablate`]).
    pub ablations: Ablations,
    /// Pool candidates to keep instead of selecting (by name, beside the given predicates),
    /// or `None`: selection's climb. A set chosen by hand is scored all the same, so that its
    /// J can be set beside the climb's (`ivntr learn --keep`).
    pub keep: Option<Vec<String>>,
    /// Pool candidates selection may not choose (by name; `ivntr learn --exclude`): a user who
    /// recognises a candidate as wrong for the domain (a flag that only tracks a phase of the
    /// demonstrated routine) rules it out and lets the climb find what else does its work.
    pub exclude: Vec<String>,
    /// Whether selection rehearses the climb's set on the larger tasks and climbs again where
    /// that charges it ([`crate::rehearsal`]; `--rehearse`); a kept set is rehearsed once and
    /// reported. Off by default until it has been measured on every bundled domain.
    pub rehearse: bool,
}

impl LearnConfig {
    /// Defaults for a domain: its planning settings' skeleton budget for selection.
    pub fn for_domain(domain: &Domain, seed: u64) -> Self {
        LearnConfig {
            select: SelectConfig {
                max_skeletons: domain.plan.skeletons.max(1),
                seed,
                threads: std::thread::available_parallelism().map_or(1, |n| n.get()),
                ..SelectConfig::default()
            },
            sampler: TrainConfig {
                hidden: 64,
                steps: 2000,
                batch_zero: 256,
                ..TrainConfig::default()
            },
            seed,
            ablations: Ablations::default(),
            keep: None,
            exclude: Vec::new(),
            rehearse: false,
        }
    }

    /// These settings with `ablations` switched off: selection's operator rules and distance,
    /// the samplers' acceptor and input clamp. The others are invention's
    /// ([`crate::pool::InventConfig::ablate`]) and planning's; they are recorded all the same.
    pub fn ablate(mut self, ablations: &Ablations) -> Self {
        self.select.operators = crate::operators::OperatorRules::ablated(ablations);
        self.select.steps_distance = !ablations.has(Ablation::StepsDistance);
        self.ablations = ablations.clone();
        self
    }
}

/// Wall time of the stages of [`learn_timed`], seconds (reported, never decided on).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stages {
    /// Evaluating the pool and the given predicates on every demonstration state.
    pub atoms: f64,
    /// Predicate selection (the hill climb on J).
    pub selection: f64,
    /// Operator learning.
    pub operators: f64,
    /// Sampler training (regressors and acceptors).
    pub samplers: f64,
    /// Planning the larger tasks with the learned model and climbing again where a predicate
    /// broke its operators' frame ([`crate::repair`]), models and all.
    pub repair: f64,
    /// Asking the simulator where each controller cannot run ([`crate::feasibility`]).
    pub feasibility: f64,
}

/// What learning reports besides the model.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LearnReport {
    /// Wall time per stage.
    pub stages: Stages,
    /// What an author can act on ([`crate::advice`]).
    pub advice: Vec<Advice>,
    /// The rehearsals after the climb ([`crate::rehearsal`]), in order.
    pub rehearsals: Vec<Rehearsal>,
    /// The repair rounds after the model was assembled ([`crate::repair`]), in order.
    pub repairs: Vec<crate::repair::Round>,
}

impl LearnReport {
    /// What each rehearsal did, a line each: what `ivntr learn` prints and `ivntr run`
    /// reports.
    pub fn rehearsal_lines(&self) -> Vec<String> {
        self.rehearsals.iter().map(Rehearsal::line).collect()
    }

    /// What the larger-task check and each repair round did, a line each.
    pub fn repair_lines(&self) -> Vec<String> {
        self.repairs
            .iter()
            .map(crate::repair::Round::line)
            .collect()
    }
}

/// One rehearsal of the climb's set on the larger tasks ([`crate::rehearsal`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Rehearsal {
    /// Skeleton steps tried, over all larger tasks ([`crate::feasibility::Trial`]).
    pub steps: usize,
    /// The set's [`crate::selection::Score::stuck`] before them.
    pub stuck_before: f64,
    /// And with them: the larger tasks it cannot plan or whose rehearsal it does not keep.
    pub stuck_after: f64,
    /// Whether the climb ran again (the steps charged the set).
    pub reclimbed: bool,
}

impl Rehearsal {
    /// One line: steps tried, stuck before and after, and whether the climb ran again.
    pub fn line(&self) -> String {
        format!(
            "rehearsal on the larger tasks: {} steps tried, the set stuck on {} → {} of them{}",
            self.steps,
            self.stuck_before,
            self.stuck_after,
            if self.reclimbed {
                ", climbed again"
            } else {
                ""
            }
        )
    }
}

/// Selects predicates from the pool, learns operators over them and a sampler per operator.
pub fn learn(
    domain: &Domain,
    demos: &[Demo],
    pool: Pool,
    cfg: &LearnConfig,
) -> Result<Model, Error> {
    learn_reported(domain, demos, pool, cfg).map(|(m, _)| m)
}

/// [`learn`], with the wall time of each stage and advice on the data and the model.
pub fn learn_reported(
    domain: &Domain,
    demos: &[Demo],
    pool: Pool,
    cfg: &LearnConfig,
) -> Result<(Model, LearnReport), Error> {
    let mut stages = Stages::default();
    let clock = std::time::Instant::now();
    let lap = |t: &mut f64, since: &mut std::time::Instant| {
        *t = since.elapsed().as_secs_f64();
        *since = std::time::Instant::now();
    };
    let mut since = clock;
    let given = given_predicates(domain);
    let states: Vec<&State> = demos.iter().flat_map(|d| d.states.iter()).collect();
    let pool_atoms = pool.atoms(domain, &states)?;
    let table = AtomTable::new(domain, demos, &given, pool_atoms)
        .map_err(|e| Error::Msg(format!("evaluating the given predicates: {e}")))?;
    let mut choices: Vec<Choice> = given
        .iter()
        .map(|&p| Choice {
            name: domain.predicates[p].name.clone(),
            types: domain.predicates[p]
                .params
                .iter()
                .map(|(_, t)| *t)
                .collect(),
            effects: None,
        })
        .collect();
    for p in &pool.predicates {
        choices.push(Choice {
            name: p.name.clone(),
            types: p.types.clone(),
            effects: Some((p.vector.clone(), p.binding.clone())),
        });
    }
    // A set chosen by hand is looked up before anything is trained, so that a misspelt name
    // costs no more than the atoms.
    let kept: Option<Vec<usize>> = match &cfg.keep {
        None => None,
        Some(names) => Some(
            names
                .iter()
                .map(|name| pool_choice(&choices, given.len(), name))
                .collect::<Result<_, _>>()?,
        ),
    };
    let excluded: Vec<usize> = cfg
        .exclude
        .iter()
        .map(|name| pool_choice(&choices, given.len(), name))
        .collect::<Result<_, _>>()?;
    lap(&mut stages.atoms, &mut since);
    // Each controller's parameter regressor depends on the demonstrations alone, not on the
    // predicates, so it is trained first: it proposes the parameters with which the simulator
    // is asked where each controller cannot run (`feasibility`), which selection then uses.
    let mut regressors: Vec<Option<GaussianSampler>> = Vec::new();
    for c in 0..domain.controllers.len() {
        let steps: Vec<SamplerStep> = demos
            .iter()
            .flat_map(|d| {
                d.actions
                    .iter()
                    .enumerate()
                    .filter(move |(_, a)| a.controller == c)
                    .map(move |(i, a)| (&d.states[i], a.objects.as_slice(), a.params.as_slice()))
            })
            .collect();
        let mut regressor = GaussianSampler::train(
            domain,
            c,
            &steps,
            &cfg.sampler,
            sampler_seed(cfg.seed, c),
            !cfg.ablations.has(Ablation::Circular),
        )?;
        if let Some(r) = &mut regressor {
            // The clamp is a no-op on the data a normaliser was fit on, so switching it off
            // after training is the same as training without it.
            r.normaliser.clamp = cfg.ablations.input().clamp;
        }
        regressors.push(regressor);
    }
    lap(&mut stages.samplers, &mut since);
    let mut feasibility = refused_groundings(
        domain,
        demos,
        &regressors.iter().map(Option::as_ref).collect::<Vec<_>>(),
        &FeasibilityConfig {
            seed: cfg.seed,
            ..FeasibilityConfig::default()
        },
    )?;
    if !cfg.ablations.has(Ablation::Larger) {
        feasibility.add_larger(crate::larger::larger_tasks(
            domain,
            crate::larger::LARGER_TASKS,
            cfg.seed,
        ));
    }
    let walked: Vec<&State> = feasibility.states.iter().collect();
    let walked_pool = pool.atoms(domain, &walked)?;
    feasibility.atoms = state_atoms(domain, &walked, &given, walked_pool)
        .map_err(|e| Error::Msg(format!("evaluating the given predicates: {e}")))?;
    lap(&mut stages.feasibility, &mut since);
    let mut start: Vec<usize> = (0..given.len()).collect();
    let mut candidates: Vec<usize> = (given.len()..choices.len())
        .filter(|c| !excluded.contains(c))
        .collect();
    if let Some(kept) = kept {
        for c in kept {
            if !start.contains(&c) {
                start.push(c);
            }
        }
        candidates.clear();
    } else if !cfg.ablations.has(Ablation::Contradictions) {
        // Vectors that contradict themselves along the demonstrations describe no predicate.
        candidates.retain(|&c| !crate::consistency::contradicts(domain, demos, &choices[c]));
    }
    let goal_of = |pred: usize| given.iter().position(|&p| p == pred);
    let climb_once = |feasibility: &crate::feasibility::Feasibility| {
        select(
            domain,
            demos,
            &choices,
            &table,
            &start,
            &candidates,
            &goal_of,
            feasibility,
            &cfg.select,
        )
    };
    let (mut chosen, mut best, mut climb) = climb_once(&feasibility);
    let mut rehearsals = Vec::new();
    // A kept set is rehearsed once, to report how it fares; there is nothing to climb.
    if cfg.rehearse {
        let proposers: Vec<Option<&GaussianSampler>> =
            regressors.iter().map(Option::as_ref).collect();
        for _ in 0..crate::rehearsal::REHEARSALS {
            let (ops, _) = operators_for(
                domain,
                demos,
                &choices,
                &table,
                &chosen,
                cfg.select.operators,
            );
            let stuck = |f: &crate::feasibility::Feasibility| {
                crate::selection::stuck(
                    domain,
                    &ops,
                    &choices,
                    &chosen,
                    &goal_of,
                    f,
                    &cfg.select,
                    f64::INFINITY,
                )
            };
            let before = stuck(&feasibility);
            let mut evaluate = |states: &[&State]| -> Result<Vec<_>, Error> {
                let pool_atoms = pool.atoms(domain, states)?;
                state_atoms(domain, states, &given, pool_atoms)
                    .map_err(|e| Error::Msg(format!("evaluating the given predicates: {e}")))
            };
            let steps = crate::rehearsal::rehearse(
                domain,
                &ops,
                &choices,
                &chosen,
                &goal_of,
                &mut feasibility,
                &proposers,
                &mut evaluate,
                &cfg.select,
                cfg.seed,
            )?;
            if steps == 0 {
                break;
            }
            let after = stuck(&feasibility);
            let reclimbed = after > before && cfg.keep.is_none();
            rehearsals.push(Rehearsal {
                steps,
                stuck_before: before,
                stuck_after: after,
                reclimbed,
            });
            if !reclimbed {
                break;
            }
            (chosen, best, climb) = climb_once(&feasibility);
        }
    }
    lap(&mut stages.selection, &mut since);
    let assembly = Assembly {
        domain,
        demos,
        choices: &choices,
        table: &table,
        given: &given,
        feasibility: &feasibility,
        regressors: &regressors,
        cfg,
        pool: &pool,
    };
    let (mut model, mut advice) = assembly.assemble(&chosen, best, climb, &mut stages)?;
    since = std::time::Instant::now();
    let mut repairs = Vec::new();
    if cfg.keep.is_none() && !cfg.ablations.has(Ablation::Repair) {
        let tasks = crate::larger::larger_tasks(domain, crate::larger::LARGER_TASKS, cfg.seed);
        let mut climb_from = |start: &[usize], banned: &[usize]| {
            let left: Vec<usize> = candidates
                .iter()
                .copied()
                .filter(|c| !banned.contains(c))
                .collect();
            select(
                domain,
                demos,
                &choices,
                &table,
                start,
                &left,
                &goal_of,
                &feasibility,
                &cfg.select,
            )
        };
        let mut assemble = |chosen: &[usize], best: Score, climb: Vec<Step>| {
            assembly.assemble(chosen, best, climb, &mut Stages::default())
        };
        if !tasks.is_empty() {
            let mut check =
                |m: Model| crate::repair::check(domain, m, &tasks, cfg.select.threads, cfg.seed);
            let repaired = crate::repair::repair(
                tasks.len(),
                crate::repair::Candidate {
                    chosen,
                    model,
                    advice,
                },
                given.len(),
                &mut check,
                &mut climb_from,
                &mut assemble,
            )?;
            (model, advice, repairs) = (repaired.kept.model, repaired.kept.advice, repaired.rounds);
            model.repaired = repaired.banned;
        }
    }
    lap(&mut stages.repair, &mut since);
    Ok((
        model,
        LearnReport {
            stages,
            advice,
            rehearsals,
            repairs,
        },
    ))
}

/// What turns a chosen set into a model: the learned operators over it (with their
/// preconditions relaxed where the feasibility sample shows them unneeded) and a sampler per
/// operator.
struct Assembly<'a> {
    domain: &'a Domain,
    demos: &'a [Demo],
    choices: &'a [Choice],
    table: &'a AtomTable,
    given: &'a [usize],
    feasibility: &'a crate::feasibility::Feasibility,
    /// Each controller's parameter regressor (trained once, cloned into each model).
    regressors: &'a [Option<GaussianSampler>],
    cfg: &'a LearnConfig,
    pool: &'a Pool,
}

impl Assembly<'_> {
    /// The model of the set `chosen` (choices' indices, its predicates in this order), with
    /// the selection's objective and climb recorded and the advice on it; the time of its
    /// operators and samplers is added to `stages`.
    fn assemble(
        &self,
        chosen: &[usize],
        best: Score,
        climb: Vec<Step>,
        stages: &mut Stages,
    ) -> Result<(Model, Vec<Advice>), Error> {
        let (domain, demos, choices, cfg) = (self.domain, self.demos, self.choices, self.cfg);
        let since = std::time::Instant::now();
        let (mut operators, atoms) = operators_for(
            domain,
            demos,
            choices,
            self.table,
            chosen,
            cfg.select.operators,
        );
        let relaxed = if cfg.ablations.has(Ablation::Relax) {
            Vec::new()
        } else {
            relax_preconditions(
                &mut operators,
                choices.len(),
                chosen,
                self.feasibility,
                !cfg.ablations.has(Ablation::RelaxRate),
            )
        };
        let names: Vec<String> = chosen.iter().map(|&c| choices[c].name.clone()).collect();
        let mut advice = crate::advice::advise(domain, demos, &names, &operators, &atoms);
        for r in relaxed {
            let Some(op) = operators.iter().find(|o| o.name == r.operator) else {
                continue;
            };
            let dropped = r
                .dropped
                .iter()
                .map(|a| {
                    let args: Vec<String> = a
                        .args
                        .iter()
                        .map(|&v| format!("?{}", op.vars[v].0))
                        .collect();
                    format!("{}({})", names[a.pred], args.join(", "))
                })
                .collect();
            advice.push(Advice::RelaxedPreconditions {
                operator: r.operator,
                dropped,
                support: r.support,
            });
        }
        stages.operators += since.elapsed().as_secs_f64();
        let since = std::time::Instant::now();
        let mut samplers = Vec::new();
        for op in &operators {
            let steps: Vec<AcceptanceStep> = demos
                .iter()
                .zip(&atoms)
                .flat_map(|(d, per)| {
                    d.actions
                        .iter()
                        .enumerate()
                        .filter(|(_, a)| a.controller == op.controller)
                        .map(move |(i, a)| AcceptanceStep {
                            state: &d.states[i],
                            objects: &a.objects,
                            params: &a.params,
                            before: &per[i],
                            after: &per[i + 1],
                        })
                })
                .collect();
            let Some(gaussian) = self.regressors[op.controller].clone() else {
                samplers.push(None);
                continue;
            };
            let seed = sampler_seed(cfg.seed, op.controller);
            let examples = Examples::build(op, &gaussian.bounds, &gaussian.layout, &steps, seed);
            let acceptor = if cfg.ablations.has(Ablation::Acceptor) {
                None
            } else {
                acceptance::train(&examples, &cfg.sampler, seed.wrapping_add(1))?.map(|mut a| {
                    a.normaliser.clamp = cfg.ablations.input().clamp;
                    a
                })
            };
            samplers.push(Some(OperatorSampler { gaussian, acceptor }));
        }
        let predicates = chosen
            .iter()
            .map(|&c| {
                let source = if c < self.given.len() {
                    Source::Spec(self.given[c])
                } else {
                    Source::Invented(c - self.given.len())
                };
                (source, choices[c].name.clone(), choices[c].types.clone())
            })
            .collect();
        stages.samplers += since.elapsed().as_secs_f64();
        Ok((
            Model {
                predicates,
                operators,
                samplers,
                pool: self.pool.clone(),
                selection: (best, climb),
                ablations: cfg.ablations.clone(),
                rehearsed: cfg.rehearse,
                excluded: cfg.exclude.clone(),
                repaired: Vec::new(),
            },
            advice,
        ))
    }
}

/// The seed of controller `c`'s regressor and acceptor under the learning seed `seed`.
fn sampler_seed(seed: u64, c: usize) -> u64 {
    seed ^ (c as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

impl Model {
    /// The model's predicate id of a spec predicate, if it has it.
    pub fn spec_pred(&self, pred: usize) -> Option<usize> {
        self.predicates
            .iter()
            .position(|(s, _, _)| *s == Source::Spec(pred))
    }
}

/// The model's predicates as the planner's abstraction.
///
/// The planner asks for the atoms of one state at a time, every grounding of every predicate in
/// turn. A base classifier's table (its values over all groundings of its group, one batched
/// forward pass) is therefore kept with the state it was computed for, and every candidate on
/// that base is answered from it until another state is asked about.
pub struct LearnedAbstraction<'a> {
    model: &'a Model,
    domain: &'a Domain,
    machine: Machine<'a>,
    tables: HashMap<usize, (State, Table)>,
}

impl<'a> LearnedAbstraction<'a> {
    /// The abstraction of `model` over `domain`.
    pub fn new(domain: &'a Domain, model: &'a Model) -> Self {
        LearnedAbstraction {
            model,
            domain,
            machine: Machine::new(domain),
            tables: HashMap::new(),
        }
    }

    /// Whether pool predicate `i` holds at `args` in `state`.
    fn invented(&mut self, i: usize, args: &[ObjId], state: &State) -> Result<bool, Error> {
        let pool = &self.model.pool;
        let p = &pool.predicates[i];
        let fresh = match self.tables.get(&p.base) {
            Some((s, _)) => !Arc::ptr_eq(&s.objects, &state.objects) || s.data != state.data,
            None => true,
        };
        if fresh {
            let table = pool.table(self.domain, p.base, state)?;
            self.tables.insert(p.base, (state.clone(), table));
        }
        let table = &self.tables[&p.base].1;
        Ok(table.value(&pool.bases[p.base].group, &p.form, state, args))
    }
}

impl Abstraction for LearnedAbstraction<'_> {
    fn len(&self) -> usize {
        self.model.predicates.len()
    }
    fn name(&self, pred: usize) -> &str {
        &self.model.predicates[pred].1
    }
    fn arg_types(&self, pred: usize) -> &[TypeId] {
        &self.model.predicates[pred].2
    }
    fn holds(&mut self, pred: usize, args: &[ObjId], state: &State) -> Result<bool, RuntimeError> {
        match self.model.predicates[pred].0 {
            Source::Spec(p) => self.machine.predicate(p, args, state),
            Source::Invented(i) => self.invented(i, args, state).map_err(|e| RuntimeError {
                message: format!("classifier: {e}"),
                span: Default::default(),
            }),
        }
    }
    fn spec_id(&self, spec_pred: usize) -> Option<usize> {
        self.model.spec_pred(spec_pred)
    }
}

/// The model's samplers as the planner's sampler (operators indexed like `model.operators`).
pub struct LearnedSampler<'a> {
    model: &'a Model,
}

impl<'a> LearnedSampler<'a> {
    /// The samplers of `model`.
    pub fn new(model: &'a Model) -> Self {
        LearnedSampler { model }
    }
}

impl Sampler for LearnedSampler<'_> {
    fn propose(
        &mut self,
        op: usize,
        objects: &[ObjId],
        state: &State,
        rng: &mut Rng,
    ) -> Result<Vec<f64>, String> {
        match self.model.samplers.get(op).and_then(Option::as_ref) {
            Some(s) => {
                let k = self.model.operators[op].vars.len().min(objects.len());
                s.propose(state, &objects[..k], rng)
                    .map_err(|e| e.to_string())
            }
            None => Ok(Vec::new()),
        }
    }
}

/// The index among `choices` of the pool candidate named `name` (the pool's follow the
/// `given` spec predicates), or the error that names what the pool's candidates are called.
fn pool_choice(choices: &[Choice], given: usize, name: &str) -> Result<usize, Error> {
    (given..choices.len())
        .find(|&c| choices[c].name == name)
        .ok_or_else(|| {
            Error::Msg(format!(
                "`{name}` is not a candidate of the pool (its candidates are named P0, P1, …)"
            ))
        })
}
