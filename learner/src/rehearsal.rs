//! Rehearsal: the climb's set planned on the larger tasks ([`crate::larger`]) and its
//! skeletons refined in the simulator, so that selection sees classifiers on the scenes that
//! plans for more objects lead to.
//!
//! The random walks of the feasibility sample start from demonstration states and take a few
//! steps, and the larger tasks are judged only by abstract reachability
//! ([`crate::selection::Score::stuck`]). Neither reaches the scenes that only a longer plan
//! for more objects builds, and there a classifier can read a proxy that held in every
//! demonstration: on Climb-Transport (development seed 0) the selected robot predicates that
//! the move to a stair adds were read off the robot alone ("near the stair", with one stair
//! in every training scene), and with two stairs in the scene they did not turn true after the
//! move. The learned planner's refinement failed at the first step of every skeleton, and it
//! solved none of the 22 two-stair test tasks (23 of the 28 one-stair ones).
//!
//! A rehearsal takes the first skeleton the chosen set's operators find for each larger task
//! and refines it as the bilevel planner would, with the controllers' parameter regressors:
//! a depth-first search over each step's proposals, which goes on from a proposal's state only
//! where the set's operator got what it promised (its effects, and the next step's
//! preconditions), and backs up where none did. Each step tried becomes a
//! [`crate::feasibility::Trial`]: the state before it and the state after every proposal the
//! simulator ran. The simulator decides those transitions, not the set's classifiers, so a
//! trial is evidence about every candidate set: selection counts a larger task stuck for each
//! set that has an operator applicable at one of its trials which none of the proposals keeps
//! (its add effects true after it, its deletes false). If that charges the chosen set, the
//! climb runs again with the trials, and the new set is rehearsed in turn, up to
//! [`REHEARSALS`] times, since only a set's own skeletons reach the scenes where it breaks (on
//! Climb-Transport the first set failed at the first move to a stair, the second at the move
//! to the second stair). Measured there, the rounds did not converge (docs/deviations.md), so
//! it is off by default (`--rehearse`).

use crate::classifier::Error;
use crate::feasibility::{Feasibility, Trial, proposals};
use crate::operators::GroundAtom;
use crate::samplers::GaussianSampler;
use crate::selection::{Choice, SelectConfig, larger_skeleton_of, restrict};
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::{Domain, LiftedAtom};
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use ivntr_planner::LiftedOperator;
use rand::SeedableRng;
use std::collections::BTreeSet;

/// Rehearsals after the first climb at most; each that charges the chosen set reruns the climb.
pub const REHEARSALS: usize = 3;

/// Parameter proposals tried per rehearsed step, each time the search reaches it.
const PROPOSALS: usize = 50;

/// Simulator steps a rehearsal may spend per skeleton step, over all its backtracking.
const BUDGET_PER_STEP: usize = 60;

/// A skeleton's steps: each lifted operator with the objects bound to its variables.
type Skeleton = Vec<(LiftedOperator, Vec<ObjId>)>;

/// The true atoms of every choice of selection in each of a batch of states (the caller's
/// classifiers).
pub type Evaluate<'a> = dyn FnMut(&[&State]) -> Result<Vec<BTreeSet<GroundAtom>>, Error> + 'a;

/// Plans every larger task of `feasibility` with the operators `ops` of the set `chosen`,
/// refines each skeleton found (see the module docs) and adds the states it reached to
/// `feasibility`, with their atoms from `evaluate`, and its steps as trials. Returns the
/// number of steps tried. Deterministic per `seed`.
#[allow(clippy::too_many_arguments)]
pub fn rehearse(
    domain: &Domain,
    ops: &[LiftedOperator],
    choices: &[Choice],
    chosen: &[usize],
    goal_of: &dyn Fn(usize) -> Option<usize>,
    feasibility: &mut Feasibility,
    regressors: &[Option<&GaussianSampler>],
    evaluate: &mut Evaluate<'_>,
    cfg: &SelectConfig,
    seed: u64,
) -> Result<usize, Error> {
    let skeletons: Vec<(usize, usize, Skeleton)> = feasibility
        .larger
        .iter()
        .enumerate()
        .filter_map(|(i, t)| {
            larger_skeleton_of(domain, ops, choices, chosen, goal_of, feasibility, t, cfg)
                .map(|s| (i, t.state, s))
        })
        .collect();
    let mut local = vec![None; choices.len()];
    for (l, &c) in chosen.iter().enumerate() {
        local[c] = Some(l);
    }
    let mut run = Run {
        domain,
        machine: Machine::new(domain),
        regressors,
        evaluate,
        local,
        rng: Rng::seed_from_u64(seed ^ 0x4E4E_A25A_1000),
        tried: 0,
    };
    for (task, from, skeleton) in skeletons {
        run.refine(feasibility, task, from, &skeleton)?;
    }
    Ok(run.tried)
}

/// What one rehearsal's refinements share.
struct Run<'a, 'e> {
    domain: &'a Domain,
    machine: Machine<'a>,
    regressors: &'a [Option<&'a GaussianSampler>],
    evaluate: &'a mut Evaluate<'e>,
    /// The chosen set's local index of each choice.
    local: Vec<Option<usize>>,
    rng: Rng,
    tried: usize,
}

impl Run<'_, '_> {
    /// Refines `skeleton` from state `from` of `feasibility` (larger task `task`): a depth-first
    /// search over each step's proposals, backing up to an earlier step where a later one is
    /// not kept (a move that ends out of reach of the next pick runs, and only the pick tells),
    /// within `BUDGET_PER_STEP` simulator steps per skeleton step.
    fn refine(
        &mut self,
        feasibility: &mut Feasibility,
        task: usize,
        from: usize,
        skeleton: &[(LiftedOperator, Vec<ObjId>)],
    ) -> Result<(), Error> {
        if skeleton.is_empty() {
            return Ok(());
        }
        let mut budget = BUDGET_PER_STEP * skeleton.len();
        // One iterator of kept states per level: level k offers the states after step k.
        let mut stack = vec![
            self.trial(feasibility, task, from, skeleton, 0, &mut budget)?
                .into_iter(),
        ];
        while let Some(depth) = stack.len().checked_sub(1) {
            match stack[depth].next() {
                Some(_) if depth + 1 == skeleton.len() => return Ok(()),
                Some(next) => {
                    if budget == 0 {
                        return Ok(());
                    }
                    let kept =
                        self.trial(feasibility, task, next, skeleton, depth + 1, &mut budget)?;
                    stack.push(kept.into_iter());
                }
                None => {
                    stack.pop();
                }
            }
        }
        Ok(())
    }

    /// Tries skeleton step `depth` in state `before`: records the trial and returns the states
    /// after the proposals that the chosen set's operator kept.
    fn trial(
        &mut self,
        feasibility: &mut Feasibility,
        task: usize,
        before: usize,
        skeleton: &[(LiftedOperator, Vec<ObjId>)],
        depth: usize,
        budget: &mut usize,
    ) -> Result<Vec<usize>, Error> {
        let (op, objects) = &skeleton[depth];
        let c = op.controller;
        let objects = &objects[..self.domain.controllers[c].args.len().min(objects.len())];
        let state = feasibility.states[before].clone();
        let mut ran = Vec::new();
        let proposed = proposals(
            self.domain,
            self.regressors,
            c,
            objects,
            &state,
            PROPOSALS,
            &mut self.rng,
        )?;
        for params in proposed {
            if *budget == 0 {
                break;
            }
            *budget -= 1;
            if let Ok(s) = step(
                &mut self.machine,
                &state,
                c,
                objects,
                &params,
                &mut self.rng,
            ) && s.applied
                && s.state.data != state.data
            {
                ran.push(s.state);
            }
        }
        self.tried += 1;
        let refs: Vec<&State> = ran.iter().collect();
        let atoms = (self.evaluate)(&refs)?;
        let mut afters = Vec::with_capacity(ran.len());
        let mut kept = Vec::new();
        let next = skeleton.get(depth + 1);
        for (s, all) in ran.into_iter().zip(atoms) {
            let truth = restrict(&all, &self.local);
            let promised = grounded(&op.add, &skeleton[depth].1).all(|g| truth.contains(&g))
                && grounded(&op.del, &skeleton[depth].1).all(|g| !truth.contains(&g))
                && next.is_none_or(|(n, o)| grounded(&n.pre, o).all(|g| truth.contains(&g)));
            let i = feasibility.push(s, all);
            afters.push(i);
            if promised {
                kept.push(i);
            }
        }
        feasibility.trials.push(Trial {
            task,
            before,
            controller: c,
            objects: objects.to_vec(),
            afters,
        });
        Ok(kept)
    }
}

/// `atoms` with the operator's variables bound to `objects`.
fn grounded<'a>(
    atoms: &'a [LiftedAtom],
    objects: &'a [ObjId],
) -> impl Iterator<Item = GroundAtom> + 'a {
    atoms
        .iter()
        .map(|l| (l.pred, l.args.iter().map(|&v| objects[v]).collect()))
}
