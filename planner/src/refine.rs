//! Refinement: turning a skeleton into executable steps by depth-first backtracking over
//! samples (SeSamE's low level).
//!
//! Step `t` draws up to `samples_per_step` proposals (one for a parameterless controller),
//! projects each onto the controller's feasible set and simulates it. A step fails when its
//! guard is false, when it leaves the state unchanged, or when an expected atom after it does
//! not hold (the first false one is named in the failure's reason): the atoms regressed from
//! the goal, `N_T = goal`, `N_t = (N_{t+1} − add_t) ∪ pre_t`. A failed step is resampled while
//! it has tries left; otherwise refinement backtracks to the previous step. A plan whose every
//! step refined is kept only if its noise rollouts reach the goal ([`Refiner::rollouts`]).

use crate::abstraction::Abstraction;
use crate::ground::{AbstractTask, FactId, OpId};
use crate::projection::project;
use crate::sampler::Sampler;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::simulator::{SimError, step};
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use std::time::Instant;

/// One executable step: a controller, its objects, its parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Action {
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
    /// Its parameters, feasible.
    pub params: Vec<f64>,
}

/// How a refinement ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Refinement {
    /// Every step refined: the actions and the states they lead through (init first).
    Refined(Vec<Action>, Vec<State>),
    /// Every combination of samples within the budget failed.
    Exhausted,
    /// The deadline passed.
    Timeout,
    /// The total sample budget ran out.
    SampleBudget,
    /// This call's share of samples ran out before its tries did: the skeleton may yet refine
    /// with a larger share ([`crate::sesame::plan`] comes back to it).
    Share,
}

/// What refinement needs besides the skeleton.
pub struct Refiner<'a, 'd> {
    /// The simulator.
    pub machine: &'a mut Machine<'d>,
    /// Evaluates expected atoms.
    pub abstraction: &'a mut dyn Abstraction,
    /// Proposes parameters.
    pub sampler: &'a mut dyn Sampler,
    /// Tries per step with parameters.
    pub samples_per_step: u64,
    /// Samples drawn so far (across skeletons).
    pub samples: u64,
    /// Most samples in total.
    pub max_samples: u64,
    /// Why steps failed: `(skeleton step name, reason)` → count, for the user's diagnosis.
    pub failures: std::collections::BTreeMap<(String, String), u64>,
    /// Object names, to name steps in `failures`.
    pub names: Vec<String>,
    /// Expected atoms that a step made false although its operator does not delete them (they
    /// held before it, and it does not add them either): predicate → count. An abstraction
    /// whose classifier changes where its operators say nothing changes breaks its own frame,
    /// and no sampler can mend that; a learner reads these to tell such a predicate from a
    /// sampler that misses its region (an expected add effect that does not hold).
    pub broken: std::collections::BTreeMap<usize, u64>,
    /// Where a robot's body may stand (planning for a robot), checked after every step.
    pub stay_in: Option<crate::robot::safety::StayIn>,
    /// Noise rollouts of a refined plan: how many times the whole plan is simulated again from
    /// the initial state under fresh noise, each of which must reach the goal (0: none).
    pub rollouts: u64,
}

/// The RNG streams of the noise rollouts start here: far from every skeleton's stream, the
/// sample deepening's and execution's.
const ROLLOUT_STREAM: u64 = 1 << 48;

/// The expected atoms after each step: `N_1 … N_T`, regressed from the goal.
pub fn necessary_atoms(task: &AbstractTask, skeleton: &[OpId]) -> Vec<Vec<FactId>> {
    let mut out = vec![Vec::new(); skeleton.len()];
    let mut need: Vec<FactId> = task.goal.clone();
    for t in (0..skeleton.len()).rev() {
        out[t] = need.clone();
        let op = &task.ops[skeleton[t]];
        need.retain(|f| !op.add.contains(f));
        for &p in &op.pre {
            if !need.contains(&p) {
                need.push(p);
            }
        }
        need.sort_unstable();
    }
    out
}

impl Refiner<'_, '_> {
    /// Refines `skeleton` from `init`, drawing at most `share` samples.
    pub fn refine(
        &mut self,
        task: &AbstractTask,
        skeleton: &[OpId],
        init: &State,
        deadline: Instant,
        share: u64,
        rng: &mut Rng,
    ) -> Result<Refinement, SimError> {
        let first = self.samples;
        let n = skeleton.len();
        let expected = necessary_atoms(task, skeleton);
        let domain = self.machine.domain;
        let max_tries: Vec<u64> = skeleton
            .iter()
            .map(|&o| {
                let ctrl = task.lifted[task.ops[o].lifted].controller;
                if domain.controllers[ctrl].params.is_empty() {
                    1
                } else {
                    self.samples_per_step.max(1)
                }
            })
            .collect();
        let mut tries = vec![0u64; n];
        let mut states: Vec<State> = Vec::with_capacity(n + 1);
        states.push(init.clone());
        let mut actions: Vec<Action> = Vec::with_capacity(n);
        let mut cur = 0usize;
        loop {
            if cur == n {
                // Every step refined. Where the simulator is noisy, a plan whose margins are thin
                // refines under one draw of the noise and fails under execution's; the rollouts
                // catch it, and refinement samples on. Without noise the first rollout is the
                // plan itself and ends the check.
                let failed = if self.rollouts == 0 {
                    None
                } else {
                    self.fragile(task, &actions, init, &states[n], rng)?
                };
                let Some(failed) = failed else {
                    return Ok(Refinement::Refined(actions, states));
                };
                if n == 0 {
                    return Ok(Refinement::Exhausted);
                }
                // The step before the first that failed in a rollout made the state it failed
                // in: it samples on first, the later steps start their tries again.
                cur = failed.saturating_sub(1).min(n - 1);
                for t in &mut tries[cur + 1..] {
                    *t = 0;
                }
                *self
                    .failures
                    .entry((
                        format!("{cur}: {}", task.op_name(skeleton[cur], &self.names)),
                        "the plan misses the goal under other noise".into(),
                    ))
                    .or_insert(0) += 1;
                if !backtrack(&mut cur, &mut tries, &max_tries) {
                    return Ok(Refinement::Exhausted);
                }
                actions.truncate(cur);
                states.truncate(cur + 1);
                continue;
            }
            if Instant::now() >= deadline {
                return Ok(Refinement::Timeout);
            }
            if self.samples >= self.max_samples {
                return Ok(Refinement::SampleBudget);
            }
            if self.samples - first >= share {
                return Ok(Refinement::Share);
            }
            tries[cur] += 1;
            self.samples += 1;
            let g = &task.ops[skeleton[cur]];
            let lifted = &task.lifted[g.lifted];
            let ctrl = &domain.controllers[lifted.controller];
            let objects = &g.objects[..ctrl.args.len().min(g.objects.len())];
            let state = &states[cur];
            let proposal = if ctrl.params.is_empty() {
                Ok(Vec::new())
            } else {
                self.sampler.propose(g.lifted, &g.objects, state, rng)
            };
            let mut ok = None;
            let reason: std::borrow::Cow<'static, str> =
                match proposal.map(|p| project(&p, &ctrl.params, &ctrl.constraints)) {
                    // The sampler's own words: a rejection count, or a runtime error of the spec.
                    Err(e) => e.into(),
                    Ok(Err(_)) => "infeasible parameters".into(),
                    Ok(Ok(params)) => {
                        let r = step(
                            self.machine,
                            state,
                            lifted.controller,
                            objects,
                            &params,
                            rng,
                        )?;
                        if !r.applied {
                            "guard false".into()
                        } else if r.state.data == state.data {
                            "state unchanged".into()
                        } else if self
                            .stay_in
                            .as_ref()
                            .is_some_and(|k| !k.allows(state, &r.state))
                        {
                            "the body would stand outside the robot's map".into()
                        } else if let Some(f) = self.first_false(task, &expected[cur], &r.state)? {
                            // An expected atom the step does not add held before it: the
                            // atoms expected before a step are those expected after it less
                            // its adds, plus its preconditions, and they were checked when the
                            // step before ran (or hold in the initial state).
                            if !g.add.contains(&f) {
                                *self.broken.entry(task.facts[f].pred).or_insert(0) += 1;
                            }
                            // Naming the atom tells a wrong effect (or a weak classifier)
                            // from a sampler that misses its region.
                            format!("expected {} does not hold", self.atom_name(task, f)).into()
                        } else {
                            ok = Some((
                                Action {
                                    controller: lifted.controller,
                                    objects: objects.to_vec(),
                                    params,
                                },
                                r.state,
                            ));
                            "".into()
                        }
                    }
                };
            if ok.is_none() {
                *self
                    .failures
                    .entry((
                        format!("{cur}: {}", task.op_name(skeleton[cur], &self.names)),
                        reason.into_owned(),
                    ))
                    .or_insert(0) += 1;
            }
            match ok {
                Some((action, next)) => {
                    actions.truncate(cur);
                    states.truncate(cur + 1);
                    actions.push(action);
                    states.push(next);
                    cur += 1;
                }
                None => {
                    if !backtrack(&mut cur, &mut tries, &max_tries) {
                        return Ok(Refinement::Exhausted);
                    }
                    actions.truncate(cur);
                    states.truncate(cur + 1);
                }
            }
        }
    }

    /// Whether `actions`, simulated again from `init` under `rollouts` fresh draws of the
    /// simulator's noise (streams seeded from `rng`), miss the goal in some draw: the earliest
    /// step whose guard failed in a rollout, or the last step when only the goal failed. A
    /// first rollout that ends in `planned`, the plan's own final state, ends the check.
    /// Execution meets noise the plan did not see (`crate::execute::execution_rng`), and in
    /// Climb-Measure a body pose at the edge of the arm's reach refines and then fails its
    /// HandViewObject in execution; these draws are the planner's own, never execution's.
    fn fragile(
        &mut self,
        task: &AbstractTask,
        actions: &[Action],
        init: &State,
        planned: &State,
        rng: &mut Rng,
    ) -> Result<Option<usize>, SimError> {
        use rand::{Rng as _, SeedableRng};
        let seed = rng.next_u64();
        let mut earliest: Option<usize> = None;
        for j in 0..self.rollouts {
            let mut noise = Rng::seed_from_u64(seed);
            noise.set_stream(ROLLOUT_STREAM + j);
            let mut state = init.clone();
            let mut failed = None;
            for (t, a) in actions.iter().enumerate() {
                let r = step(
                    self.machine,
                    &state,
                    a.controller,
                    &a.objects,
                    &a.params,
                    &mut noise,
                )?;
                if !r.applied {
                    failed = Some(t);
                    break;
                }
                state = r.state;
            }
            if failed.is_none() {
                // A first rollout that ends exactly where the plan did met no noise: the
                // simulator is deterministic here, and every other rollout would repeat it.
                if j == 0 && state.data == planned.data {
                    return Ok(None);
                }
                if self.first_false(task, &task.goal, &state)?.is_some() {
                    failed = Some(actions.len().saturating_sub(1));
                }
            }
            if let Some(t) = failed {
                earliest = Some(earliest.map_or(t, |e| e.min(t)));
            }
        }
        Ok(earliest)
    }

    /// The first of `facts` false in `state`, if any.
    fn first_false(
        &mut self,
        task: &AbstractTask,
        facts: &[FactId],
        state: &State,
    ) -> Result<Option<FactId>, SimError> {
        for &f in facts {
            let a = &task.facts[f];
            if !self.abstraction.holds(a.pred, &a.args, state)? {
                return Ok(Some(f));
            }
        }
        Ok(None)
    }

    /// `Pred(obj, ...)` of a fact, with the task's object names.
    fn atom_name(&self, task: &AbstractTask, f: FactId) -> String {
        let a = &task.facts[f];
        let args: Vec<&str> = a
            .args
            .iter()
            .map(|&o| self.names[o as usize].as_str())
            .collect();
        format!("{}({})", self.abstraction.name(a.pred), args.join(", "))
    }
}

/// Backtracks past every step from `cur` down that has used up its tries (resetting their
/// counts); `false` when the first step has too: every combination failed.
fn backtrack(cur: &mut usize, tries: &mut [u64], max_tries: &[u64]) -> bool {
    loop {
        if tries[*cur] < max_tries[*cur] {
            return true;
        }
        tries[*cur] = 0;
        if *cur == 0 {
            return false;
        }
        *cur -= 1;
    }
}
