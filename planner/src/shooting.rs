//! Shooting: planning by rolling a policy out in the simulator, the evaluation of the
//! baselines that have no abstraction to search (reference `_solve_with_shooting`, §4.2).
//!
//! Each shot starts from the task's initial state and takes at most `horizon` steps. At each
//! step the [`Policy`] orders the candidate groundings — the groundings of the given operators
//! whose preconditions hold in the initial state (dummy operators carry static preconditions
//! only, so this is read once) —, and the first `tries` of them are tried in that order: the
//! sampler proposes the grounding's parameters, they are projected into the controller's
//! parameter box, and the simulator takes the step. The first that makes progress (its guard
//! holds and the state changes) is the shot's step; when none does, or at the horizon, the
//! shot is abandoned and the next one starts, until the timeout or the sample budget. A shot
//! ends with a plan when the goal holds.
//!
//! The reference restarts a shot as soon as an option makes no progress: `tries` = 1 (its
//! "up to 100 candidates" scan the ranking for one whose static preconditions hold, which our
//! candidates already do). More tries make the controllers' guards part of the policy, and
//! that is most of the planning in some domains: with 100 tries, random shooting solved 10/10
//! Blocks test tasks and 3/10 Satellites test tasks (development seed 0, a 5 s timeout), with
//! 1 try 0/10 and 0/10 (Table I: Random 1.2 % and 0 %).
//!
//! Shot k draws from stream k of the planning seed (policy, sampler and simulator noise
//! alike), so which shot solves a task does not depend on the machine's speed, only whether it
//! is reached before the timeout.

use crate::abstraction::{Abstraction, LiftedOperator};
use crate::projection::project;
use crate::refine::Action;
use crate::sampler::Sampler;
use crate::sesame::{Outcome, PlanError, PlanResult, Settings, Stats};
use ivntr_compiler::abstraction::{goal_holds, tuples};
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::{State, Task};
use ivntr_compiler::value::ObjId;
use rand::{RngExt, SeedableRng};
use std::time::{Duration, Instant};

/// A grounding a shot may take: an operator (index into the operators given to [`shoot`])
/// and its objects, one per variable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Candidate {
    /// The operator.
    pub op: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
}

/// What orders the candidates of a shot's next step.
pub trait Policy {
    /// At most `max` indices into `candidates` (never empty), best first: the order in which
    /// they are tried in `state`. An empty order abandons the shot.
    fn rank(
        &mut self,
        state: &State,
        candidates: &[Candidate],
        max: usize,
        rng: &mut Rng,
    ) -> Result<Vec<usize>, PlanError>;
}

/// Uniformly random among the candidates (the reference's `random_nsrt`): a random order,
/// without repeats.
pub struct UniformPolicy;

impl Policy for UniformPolicy {
    fn rank(
        &mut self,
        _: &State,
        candidates: &[Candidate],
        max: usize,
        rng: &mut Rng,
    ) -> Result<Vec<usize>, PlanError> {
        // A partial Fisher–Yates: only the tries that can be used are drawn.
        let mut order: Vec<usize> = (0..candidates.len()).collect();
        let n = max.min(order.len());
        for i in 0..n {
            let j = rng.random_range(i..order.len());
            order.swap(i, j);
        }
        order.truncate(n);
        Ok(order)
    }
}

/// Every grounding of `operators` over the objects of `state` whose distinct-argument
/// constraints and preconditions hold there, in operator order and then the objects' order.
pub fn candidates(
    abstraction: &mut dyn Abstraction,
    operators: &[LiftedOperator],
    state: &State,
) -> Result<Vec<Candidate>, PlanError> {
    let mut out = Vec::new();
    for (op, lifted) in operators.iter().enumerate() {
        let types: Vec<_> = lifted.vars.iter().map(|(_, t)| *t).collect();
        'tuple: for objects in tuples(&types, state) {
            if lifted
                .distinct
                .iter()
                .any(|&(i, j)| objects[i] == objects[j])
            {
                continue;
            }
            for a in &lifted.pre {
                let args: Vec<ObjId> = a.args.iter().map(|&v| objects[v]).collect();
                if !abstraction.holds(a.pred, &args, state)? {
                    continue 'tuple;
                }
            }
            out.push(Candidate { op, objects });
        }
    }
    Ok(out)
}

/// Plans `task` by shooting with `policy` over the groundings of `operators`, trying at most
/// `tries` candidates per step (see the module docs). `sampler` is indexed like `operators`.
/// The result's `skeleton` names the steps of the plan found; `stats.skeletons` counts the
/// shots, `stats.expanded` the steps tried, `stats.samples` the parameter proposals and
/// `stats.ground_ops` the candidates.
#[allow(clippy::too_many_arguments)]
pub fn shoot(
    domain: &Domain,
    abstraction: &mut dyn Abstraction,
    operators: &[LiftedOperator],
    sampler: &mut dyn Sampler,
    policy: &mut dyn Policy,
    tries: usize,
    task: &Task,
    settings: &Settings,
) -> Result<PlanResult, PlanError> {
    let start = Instant::now();
    let deadline = start + Duration::from_secs_f64(settings.timeout.clamp(0.0, 1e9));
    let mut result = PlanResult::unsolved(Outcome::Timeout);
    let mut machine = Machine::new(domain);
    let names = &task.init.objects.names;
    let name = |c: &Candidate| {
        let mut s = operators[c.op].name.clone();
        for o in &c.objects {
            s.push(' ');
            s.push_str(&names[*o as usize]);
        }
        s
    };
    let cands = candidates(abstraction, operators, &task.init)?;
    result.stats.ground_ops = cands.len() as u64;
    if goal_holds(&mut machine, &task.init, &task.goal)? {
        result.outcome = Outcome::Solved;
        result.states = vec![task.init.clone()];
    } else if cands.is_empty() {
        result.outcome = Outcome::Unreachable;
        result.detail = Some("no operator is applicable in the initial state".into());
    } else {
        let (outcome, plan) = shots(
            &mut machine,
            operators,
            sampler,
            policy,
            tries.max(1),
            task,
            settings,
            deadline,
            &cands,
            &mut result.stats,
        )?;
        result.outcome = outcome;
        if let Some(plan) = plan {
            result.skeleton = plan.steps.iter().map(name).collect();
            result.tried = result.skeleton.clone();
            result.actions = plan.actions;
            result.states = plan.states;
        }
    }
    result.stats.seconds = start.elapsed().as_secs_f64();
    Ok(result)
}

/// A shot that reached the goal.
struct Shot {
    steps: Vec<Candidate>,
    actions: Vec<Action>,
    states: Vec<State>,
}

/// Shoots until a shot reaches the goal, the deadline passes or the node or sample budget
/// runs out.
#[allow(clippy::too_many_arguments)]
fn shots(
    machine: &mut Machine<'_>,
    operators: &[LiftedOperator],
    sampler: &mut dyn Sampler,
    policy: &mut dyn Policy,
    tries: usize,
    task: &Task,
    settings: &Settings,
    deadline: Instant,
    cands: &[Candidate],
    stats: &mut Stats,
) -> Result<(Outcome, Option<Shot>), PlanError> {
    let domain = machine.domain;
    let mut k = 0;
    loop {
        // Checked per shot as well as per step: a zero horizon takes no step.
        if Instant::now() >= deadline {
            return Ok((Outcome::Timeout, None));
        }
        stats.skeletons = k + 1;
        let mut rng = Rng::seed_from_u64(settings.seed);
        rng.set_stream(k);
        let mut shot = Shot {
            steps: Vec::new(),
            actions: Vec::new(),
            states: vec![task.init.clone()],
        };
        for _ in 0..settings.horizon {
            if Instant::now() >= deadline {
                return Ok((Outcome::Timeout, None));
            }
            let state = shot.states.last().expect("the initial state");
            let order = policy.rank(state, cands, tries, &mut rng)?;
            let mut taken = None;
            for &pick in order.iter().take(tries) {
                // Each step tried counts as an expanded node (`budget`).
                if stats.expanded >= settings.max_nodes {
                    return Ok((Outcome::NodeBudget, None));
                }
                let c = &cands[pick];
                let lifted = &operators[c.op];
                let ctrl = &domain.controllers[lifted.controller];
                let params = if ctrl.params.is_empty() {
                    Vec::new()
                } else {
                    if stats.samples >= settings.max_samples {
                        return Ok((Outcome::SampleBudget, None));
                    }
                    stats.samples += 1;
                    match sampler
                        .propose(c.op, &c.objects, state, &mut rng)
                        .map(|p| project(&p, &ctrl.params, &ctrl.constraints))
                    {
                        Ok(Ok(p)) => p,
                        _ => continue,
                    }
                };
                stats.expanded += 1;
                let r = step(
                    machine,
                    state,
                    lifted.controller,
                    &c.objects,
                    &params,
                    &mut rng,
                )?;
                if r.applied && r.state.data != state.data {
                    taken = Some((c, params, r.state));
                    break;
                }
                if Instant::now() >= deadline {
                    return Ok((Outcome::Timeout, None));
                }
            }
            // No candidate made progress: the next shot.
            let Some((c, params, next)) = taken else {
                break;
            };
            let lifted = &operators[c.op];
            shot.steps.push(c.clone());
            shot.actions.push(Action {
                controller: lifted.controller,
                objects: c.objects.clone(),
                params,
            });
            shot.states.push(next);
            machine.refuel();
            if goal_holds(machine, shot.states.last().expect("a state"), &task.goal)? {
                return Ok((Outcome::Solved, Some(shot)));
            }
        }
        k += 1;
    }
}
