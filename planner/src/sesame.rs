//! SeSamE: search for skeletons, sample and refine each, until one refines or a budget runs
//! out. A call returns an outcome (never an error for "no plan") with its counters.

use crate::abstraction::{Abstraction, LiftedOperator};
use crate::fast_downward;
use crate::ground::{AbstractTask, GroundError};
use crate::heuristic::HeuristicKind;
use crate::refine::{Action, Refinement, Refiner};
use crate::sampler::Sampler;
use crate::search::{Algorithm, SearchEnd, SkeletonSearch};
use ivntr_compiler::eval::{Machine, Rng, RuntimeError};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::SimError;
use ivntr_compiler::state::{State, Task};
use rand::SeedableRng;
use std::time::{Duration, Instant};

/// Where skeletons come from.
#[derive(Clone, Debug, PartialEq)]
pub enum TaskPlanner {
    /// Our own search.
    Internal {
        /// The heuristic.
        heuristic: HeuristicKind,
        /// A* or GBFS.
        algorithm: Algorithm,
    },
    /// An external Fast Downward: one skeleton per call, as in the reference.
    FastDownward {
        /// The command that runs it.
        command: Vec<String>,
        /// Its `--search` argument.
        search: String,
    },
}

/// Budgets and choices of one planning call.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Wall-clock budget for the whole call, seconds.
    pub timeout: f64,
    /// Tries per step with parameters.
    pub samples_per_step: u64,
    /// Most skeletons tried.
    pub skeletons: u64,
    /// Most steps in a plan.
    pub horizon: u64,
    /// Most samples in total.
    pub max_samples: u64,
    /// Most search nodes expanded in total (over every skeleton): with `max_samples`, a
    /// budget that does not depend on the machine's speed, unlike the timeout.
    pub max_nodes: u64,
    /// Whether skeleton search detects duplicate states (ours; the reference does not).
    /// Switching it off is an ablation.
    pub duplicate_detection: bool,
    /// Whether, once a search with duplicate detection is exhausted and no skeleton refined,
    /// the stream goes on with the paths it pruned (ours; see [`plan`]). Switching it off is
    /// an ablation.
    pub path_fallback: bool,
    /// Whether, once the skeletons ran out (limit or search exhausted) and none refined, the
    /// skeletons whose samples ran out are refined once more with [`DEEPEN_TRIES`] times the
    /// tries per step (ours; see [`plan`]). Switching it off is an ablation.
    pub sample_deepening: bool,
    /// Noise rollouts of each refined plan: it is simulated again this many times under fresh
    /// noise and kept only if every rollout reaches the goal, else refinement samples on from
    /// the step before the first that failed (ours; 0 switches it off, an ablation; where the
    /// first rollout repeats the plan exactly, the simulator met no noise and the check ends).
    pub noise_rollouts: u64,
    /// Seed of the search's tie-breaking and of the samplers.
    pub seed: u64,
    /// Where skeletons come from.
    pub task_planner: TaskPlanner,
    /// On a robot: where its body may stand; refinement refuses steps that leave it
    /// (`None` in the simulator, which does not check the map).
    pub stay_in: Option<crate::robot::safety::StayIn>,
}

impl Settings {
    /// The domain's `plan { ... }` defaults with A* and LM-cut.
    pub fn from_domain(domain: &Domain, seed: u64) -> Self {
        let p = &domain.plan;
        Settings {
            timeout: p.timeout,
            samples_per_step: p.samples_per_step,
            skeletons: p.skeletons,
            horizon: p.horizon,
            max_samples: u64::MAX,
            max_nodes: u64::MAX,
            duplicate_detection: true,
            path_fallback: true,
            sample_deepening: true,
            noise_rollouts: NOISE_ROLLOUTS,
            seed,
            task_planner: TaskPlanner::Internal {
                heuristic: HeuristicKind::LmCut,
                algorithm: Algorithm::Astar,
            },
            stay_in: None,
        }
    }
}

/// Why a call stopped.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// A plan refined; its execution in the simulator reached the expected atoms.
    Solved,
    /// The wall-clock budget ran out.
    Timeout,
    /// The skeleton budget ran out without a refinable skeleton.
    SkeletonLimit,
    /// The search found no further skeleton.
    SearchExhausted,
    /// The total sample budget ran out.
    SampleBudget,
    /// The budget of expanded search nodes ran out.
    NodeBudget,
    /// The goal is unreachable in the abstraction.
    Unreachable,
}

/// How refining one skeleton ended, for the planning loop.
enum Tried {
    /// The call ends: solved, or a budget or the deadline ran out.
    Ended(Outcome),
    /// Every combination of samples failed.
    Exhausted,
    /// Its share of samples ran out first.
    Deferred,
}

/// Counters of a call.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stats {
    /// Search nodes expanded.
    pub expanded: u64,
    /// Search nodes created.
    pub created: u64,
    /// Heuristic evaluations.
    pub evaluated: u64,
    /// Skeletons tried.
    pub skeletons: u64,
    /// Samples drawn.
    pub samples: u64,
    /// Ground operators of the abstract task.
    pub ground_ops: u64,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// The result of a call.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanResult {
    /// Why it stopped.
    pub outcome: Outcome,
    /// More about the outcome (the unreachable atom, ...).
    pub detail: Option<String>,
    /// The plan, when solved.
    pub actions: Vec<Action>,
    /// The states it passes through (init first), when solved.
    pub states: Vec<State>,
    /// The abstract plan that refined (`Op obj ...`), when solved.
    pub skeleton: Vec<String>,
    /// The last skeleton refinement tried, solved or not (empty when none was found): what a
    /// failed task's `detail` counts refinement failures of, last.
    pub tried: Vec<String>,
    /// Expected atoms that a sampled step made false though its operator leaves them alone,
    /// counted per predicate of the abstraction ([`crate::refine::Refiner::broken`]).
    pub broken: std::collections::BTreeMap<usize, u64>,
    /// Counters.
    pub stats: Stats,
}

impl PlanResult {
    /// A result with `outcome` and nothing found yet (no plan, no skeleton, zero counters).
    pub fn unsolved(outcome: Outcome) -> Self {
        PlanResult {
            outcome,
            detail: None,
            actions: Vec::new(),
            states: Vec::new(),
            skeleton: Vec::new(),
            tried: Vec::new(),
            broken: Default::default(),
            stats: Stats::default(),
        }
    }
}

/// What can go wrong besides not finding a plan: the spec failing at runtime, or an external
/// planner failing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A classifier failed.
    #[error("{0}")]
    Runtime(#[from] RuntimeError),
    /// A step failed to simulate.
    #[error("{0}")]
    Sim(#[from] SimError),
    /// Fast Downward failed.
    #[error("{0}")]
    External(#[from] crate::fast_downward::FdError),
    /// The abstraction cannot state the task's goal (a learned model without one of the
    /// goal's predicates).
    #[error("{0}")]
    Goal(String),
    /// The robot side faulted while executing (closed loop on a robot).
    #[error("{0}")]
    Robot(crate::robot::RobotFault),
}

/// The fallback stream's expansions, as a multiple of those of the search it follows.
const FALLBACK_EXPANSIONS: u64 = 10;

/// The fallback stream's expansions at least (a first search exhausted after a few nodes).
const FALLBACK_MIN_EXPANSIONS: u64 = 10_000;

/// The fallback stream's nodes at most: its tree keeps every node it creates, and with
/// hundreds of ground operators ten times a first search's expansions could fill the memory
/// (a million nodes of a few hundred facts is a few hundred MB).
const FALLBACK_MAX_CREATED: u64 = 1_000_000;

/// Noise rollouts of a refined plan by default ([`Settings::noise_rollouts`]).
pub const NOISE_ROLLOUTS: u64 = 20;

/// The sample deepening's tries per step, as a multiple of [`Settings::samples_per_step`].
pub const DEEPEN_TRIES: u64 = 10;

/// The sample deepening's RNG streams start here (a skeleton's first refinement draws from
/// stream `k`, its deepening from `DEEPEN_STREAM + k`: new proposals, not the first ones again).
const DEEPEN_STREAM: u64 = 1 << 40;

/// Whether a stream ended without offering more skeletons to refine — the skeleton limit, an
/// exhausted search or the node budget — rather than on the deadline, the sample budget or a
/// refinement: the cases that the deferred rounds and the sample deepening go on from.
fn ran_out_of_skeletons(outcome: Outcome) -> bool {
    matches!(
        outcome,
        Outcome::SkeletonLimit | Outcome::SearchExhausted | Outcome::NodeBudget
    )
}

/// Plans for `task` with an abstraction, its operators and a sampler.
///
/// Skeletons come from A* or GBFS with duplicate detection (unless switched off); when that
/// search is exhausted before one refines, the path fallback ([`Settings::path_fallback`])
/// continues with the paths it pruned; when the skeletons run out before one refines, the
/// sample deepening ([`Settings::sample_deepening`]) refines them again with more tries.
pub fn plan(
    domain: &Domain,
    abstraction: &mut dyn Abstraction,
    operators: &[LiftedOperator],
    sampler: &mut dyn Sampler,
    task: &Task,
    settings: &Settings,
) -> Result<PlanResult, PlanError> {
    let start = Instant::now();
    let deadline = start + Duration::from_secs_f64(settings.timeout.clamp(0.0, 1e9));
    let mut result = PlanResult::unsolved(Outcome::Timeout);
    let finish = |mut r: PlanResult| {
        r.stats.seconds = start.elapsed().as_secs_f64();
        Ok(r)
    };
    // The goal in the abstraction's predicate ids, not the spec's (they differ for learned
    // models whenever an oracle predicate is declared before a given one).
    let goal =
        crate::abstraction::goal_atoms(domain, abstraction, &task.goal).map_err(PlanError::Goal)?;
    let abs_task = match AbstractTask::new(abstraction, operators, &task.init, &goal) {
        Ok(t) => t,
        Err(GroundError::Unreachable { missing }) => {
            result.outcome = Outcome::Unreachable;
            result.detail = Some(format!("{missing} is unreachable"));
            return finish(result);
        }
        Err(GroundError::Runtime(e)) => return Err(e.into()),
    };
    result.stats.ground_ops = abs_task.ops.len() as u64;
    let mut machine = Machine::new(domain);
    let mut refiner = Refiner {
        machine: &mut machine,
        abstraction,
        sampler,
        samples_per_step: settings.samples_per_step,
        samples: 0,
        max_samples: settings.max_samples,
        failures: Default::default(),
        names: task.init.objects.names.clone(),
        broken: Default::default(),
        stay_in: settings.stay_in.clone(),
        rollouts: settings.noise_rollouts,
    };
    let objects = &task.init.objects;
    // A skeleton's share of samples in round r: `samples_per_step` per step, times 4^r.
    let share = |len: usize, round: u32| -> u64 {
        settings
            .samples_per_step
            .max(1)
            .saturating_mul(len.max(1) as u64)
            .saturating_mul(4u64.saturating_pow(round))
    };
    // `stream` picks the RNG stream, `share` the samples this refinement may draw.
    let try_skeleton = |refiner: &mut Refiner,
                        skeleton: &[usize],
                        k: u64,
                        stream: u64,
                        share: u64,
                        result: &mut PlanResult|
     -> Result<Tried, PlanError> {
        result.stats.skeletons = result.stats.skeletons.max(k + 1);
        result.tried = skeleton
            .iter()
            .map(|&o| abs_task.op_name(o, &objects.names))
            .collect();
        let mut rng = Rng::seed_from_u64(settings.seed);
        rng.set_stream(stream);
        let r = refiner.refine(&abs_task, skeleton, &task.init, deadline, share, &mut rng)?;
        result.stats.samples = refiner.samples;
        Ok(match r {
            Refinement::Refined(actions, states) => {
                result.actions = actions;
                result.states = states;
                result.skeleton = result.tried.clone();
                Tried::Ended(Outcome::Solved)
            }
            Refinement::Exhausted => Tried::Exhausted,
            Refinement::Share => Tried::Deferred,
            Refinement::Timeout => Tried::Ended(Outcome::Timeout),
            Refinement::SampleBudget => Tried::Ended(Outcome::SampleBudget),
        })
    };
    match &settings.task_planner {
        TaskPlanner::Internal {
            heuristic,
            algorithm,
        } => {
            let new_search = |duplicates: bool, skeletons: u64, nodes: u64| {
                let mut search = SkeletonSearch::new(
                    &abs_task,
                    *heuristic,
                    *algorithm,
                    settings.seed,
                    skeletons,
                    settings.horizon,
                );
                search.limit_expansions(nodes);
                if !duplicates {
                    search.without_duplicate_detection();
                }
                search
            };
            // The skeletons tried, which the fallback does not offer again; the counters of
            // the searches that ended; the skeletons' index, which picks each one's RNG stream.
            let mut tried: std::collections::HashSet<Vec<usize>> = Default::default();
            let mut before = crate::search::SearchStats::default();
            let mut k = 0;
            let mut search = new_search(
                settings.duplicate_detection,
                settings.skeletons,
                settings.max_nodes,
            );
            let mut fallback = false;
            // The skeletons whose every combination of samples failed, in the order found:
            // what the sample deepening refines again.
            let mut exhausted: Vec<(u64, Vec<usize>)> = Vec::new();
            loop {
                // Round 0 refines each skeleton of the stream with its first share of samples;
                // those that used it up without running out of tries wait for the next rounds.
                let mut deferred: Vec<(u64, Vec<usize>)> = Vec::new();
                let mut outcome = loop {
                    let next = search.next_skeleton(Some(deadline));
                    result.stats.expanded = before.expanded + search.stats.expanded;
                    result.stats.created = before.created + search.stats.created;
                    result.stats.evaluated = before.evaluated + search.stats.evaluated;
                    match next {
                        Ok(skeleton) => {
                            if fallback && tried.contains(&skeleton) {
                                continue;
                            }
                            if k >= settings.skeletons {
                                break Outcome::SkeletonLimit;
                            }
                            if settings.path_fallback {
                                tried.insert(skeleton.clone());
                            }
                            let first = share(skeleton.len(), 0);
                            match try_skeleton(&mut refiner, &skeleton, k, k, first, &mut result)? {
                                Tried::Ended(o) => break o,
                                Tried::Exhausted => exhausted.push((k, skeleton)),
                                Tried::Deferred => deferred.push((k, skeleton)),
                            }
                            k += 1;
                        }
                        Err(SearchEnd::Limit) => break Outcome::SkeletonLimit,
                        Err(SearchEnd::Timeout) => break Outcome::Timeout,
                        Err(SearchEnd::Exhausted) => break Outcome::SearchExhausted,
                        // The fallback's own allowance ran out, not the call's budget.
                        Err(SearchEnd::NodeLimit)
                            if fallback
                                && before.expanded + search.stats.expanded < settings.max_nodes =>
                        {
                            break Outcome::SearchExhausted;
                        }
                        Err(SearchEnd::NodeLimit) => break Outcome::NodeBudget,
                    }
                };
                // Once the stream has ended, the deferred skeletons again, in their order,
                // each round with four times the share, until one refines, every one has run
                // out of tries, or the deadline.
                let mut round = 1;
                'rounds: while ran_out_of_skeletons(outcome) && !deferred.is_empty() {
                    let mut still = Vec::new();
                    for (k, skeleton) in std::mem::take(&mut deferred) {
                        let more = share(skeleton.len(), round);
                        match try_skeleton(&mut refiner, &skeleton, k, k, more, &mut result)? {
                            Tried::Ended(o) => {
                                outcome = o;
                                break 'rounds;
                            }
                            Tried::Exhausted => exhausted.push((k, skeleton)),
                            Tried::Deferred => still.push((k, skeleton)),
                        }
                    }
                    deferred = still;
                    round += 1;
                }
                // The path fallback, a last resort. Duplicate detection keeps one path per
                // abstract state, so when every skeleton it found has failed to refine, an
                // ordering that would refine may have been pruned as a duplicate of one that
                // does not (with learned operators that are slightly wrong). The stream then
                // goes on once more as the reference's search does, with no closed list,
                // offering only paths not tried yet, within the skeletons left and at most
                // `FALLBACK_EXPANSIONS` times the nodes the first search expanded and
                // `FALLBACK_MAX_CREATED` nodes (a tree search grows exponentially). A call that ended otherwise, or found no
                // skeleton at all, ends as before.
                let again = outcome == Outcome::SearchExhausted
                    && !fallback
                    && k > 0
                    && k < settings.skeletons
                    && settings.path_fallback
                    && settings.duplicate_detection;
                if !again {
                    // The sample deepening, after the fallback. A skeleton whose samples ran out
                    // may be right and its sampler merely poor in this state (a learned
                    // regressor's proposals rarely meeting a classifier near its boundary):
                    // `samples_per_step` tries per step is the reference's budget, and every
                    // skeleton of a task often starts with the same step, so the skeleton limit
                    // can be reached with the same step failing in each. Each exhausted
                    // skeleton is refined once more, in its order, with `DEEPEN_TRIES` times the
                    // tries per step and a share to match, from fresh random streams. A call
                    // that refined, or ended on the sample budget or the deadline, ends as
                    // before.
                    if settings.sample_deepening && ran_out_of_skeletons(outcome) {
                        refiner.samples_per_step =
                            settings.samples_per_step.saturating_mul(DEEPEN_TRIES);
                        for (k, skeleton) in std::mem::take(&mut exhausted) {
                            let deep = share(skeleton.len(), 0).saturating_mul(DEEPEN_TRIES);
                            let stream = DEEPEN_STREAM + k;
                            match try_skeleton(
                                &mut refiner,
                                &skeleton,
                                k,
                                stream,
                                deep,
                                &mut result,
                            )? {
                                Tried::Ended(o) => {
                                    outcome = o;
                                    break;
                                }
                                Tried::Exhausted | Tried::Deferred => {}
                            }
                        }
                        refiner.samples_per_step = settings.samples_per_step;
                    }
                    result.outcome = outcome;
                    break;
                }
                before = search.stats;
                let allowance = (FALLBACK_EXPANSIONS * before.expanded)
                    .max(FALLBACK_MIN_EXPANSIONS)
                    .min(settings.max_nodes.saturating_sub(before.expanded));
                search = new_search(
                    false,
                    settings.skeletons.saturating_add(tried.len() as u64),
                    allowance,
                );
                search.limit_created(FALLBACK_MAX_CREATED);
                fallback = true;
            }
        }
        TaskPlanner::FastDownward { command, search } => {
            match fast_downward::solve(
                command,
                search,
                domain,
                &*refiner.abstraction,
                &abs_task,
                objects,
                deadline,
            )
            .map_err(PlanError::External)?
            {
                None => {
                    result.outcome = if Instant::now() >= deadline {
                        Outcome::Timeout
                    } else {
                        Outcome::SearchExhausted
                    }
                }
                Some(skeleton) => {
                    // One skeleton only: its share is unbounded.
                    result.outcome =
                        match try_skeleton(&mut refiner, &skeleton, 0, 0, u64::MAX, &mut result)? {
                            Tried::Ended(o) => o,
                            Tried::Exhausted | Tried::Deferred => Outcome::SkeletonLimit,
                        };
                }
            }
        }
    }
    result.broken = std::mem::take(&mut refiner.broken);
    if result.outcome != Outcome::Solved && !refiner.failures.is_empty() {
        let mut worst: Vec<_> = refiner.failures.iter().collect();
        worst.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        let top: Vec<String> = worst
            .iter()
            .take(3)
            .map(|((s, r), n)| format!("step {s}: {r} ×{n}"))
            .collect();
        result.detail = Some(format!("refinement failures: {}", top.join("; ")));
    }
    finish(result)
}
