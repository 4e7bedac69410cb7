//! Refinement: turning a skeleton into executable steps by depth-first backtracking over
//! samples (SeSamE's low level).
//!
//! Step `t` draws up to `samples_per_step` proposals (one for a parameterless controller),
//! projects each onto the controller's feasible set and simulates it. A step fails when its
//! guard is false, when it leaves the state unchanged, or when an expected atom after it does
//! not hold (the first false one is named in the failure's reason): the atoms regressed from the goal, `N_T = goal`, `N_t = (N_{t+1} − add_t) ∪ pre_t`.
//! A failed step is resampled while it has tries left; otherwise refinement backtracks to the
//! previous step.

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
    /// Where a robot's body may stand (planning for a robot), checked after every step.
    pub stay_in: Option<crate::robot::safety::StayIn>,
}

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
        while cur < n {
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
                    // Backtrack past every step that has used up its tries.
                    loop {
                        if tries[cur] < max_tries[cur] {
                            break;
                        }
                        tries[cur] = 0;
                        if cur == 0 {
                            return Ok(Refinement::Exhausted);
                        }
                        cur -= 1;
                    }
                    actions.truncate(cur);
                    states.truncate(cur + 1);
                }
            }
        }
        Ok(Refinement::Refined(actions, states))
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
