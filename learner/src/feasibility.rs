//! Where the controllers cannot run: a sample of states — demonstration states, and states a
//! short random walk of executable steps reaches from them — and, in each, every grounding of
//! every demonstrated controller that the simulator refuses with each of a few proposed
//! parameters (the controller's learned regressor proposes them, as refinement would).
//!
//! Selection counts how many of these a predicate set's operators would allow
//! ([`crate::selection::Score::unsound`]). The demonstrations show only what the demonstrator
//! did: an abstraction that lets the robot land on an occupied pad, or advance an item onto an
//! occupied pusher, reproduces them as well as one that does not, if the demonstrator never
//! happened to be in such a state. The simulator can tell them apart: an abstraction whose
//! operators are applicable where the controller's guard fails offers skeletons that no
//! sampling refines, and on larger test tasks, with more contention, it offers little else.
//! The random walks reach the states the demonstrations avoid (a second item fed while the
//! first is still on the belt).
//!
//! The walks' steps are kept too ([`Walked`]): selection checks that the operators predict
//! them. A STRIPS operator changes only atoms over its own arguments, so a set whose operator
//! is applicable where its controller changes an atom over another object (walking to view a
//! second target while the first is still viewable: the first stops being viewable) promises
//! what the simulator does not keep. Measure-Mul (development seed 1) chose a "hand sees
//! nothing" flag that MoveToHandViewObject keeps over the oracle's ViewClear that it deletes:
//! both reproduce every demonstration as a multiset of steps, but the flag's skeletons walk to
//! two targets first and no skeleton refined (0% train and test).

use crate::classifier::Error;
use crate::samplers::GaussianSampler;
use crate::selection::tuples;
use ivntr_compiler::eval::{Machine, Rng};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::simulator::step;
use ivntr_compiler::state::State;
use ivntr_compiler::value::ObjId;
use ivntr_planner::demos::Demo;
use rand::{RngExt, SeedableRng};

/// Settings of the feasibility sample.
#[derive(Clone, Debug, PartialEq)]
pub struct FeasibilityConfig {
    /// Demonstration states sampled (each also starts a walk).
    pub states: usize,
    /// Steps of each random walk.
    pub walk: usize,
    /// Random groundings tried for each step of a walk before it stops.
    pub walk_tries: usize,
    /// Parameter proposals tried per grounding of a controller with parameters.
    pub proposals: usize,
    /// Seed of the sample, the walks and the proposals.
    pub seed: u64,
}

impl Default for FeasibilityConfig {
    fn default() -> Self {
        FeasibilityConfig {
            states: 100,
            walk: 4,
            walk_tries: 20,
            proposals: 5,
            seed: 0,
        }
    }
}

/// A grounding the simulator refused in one of the sampled states.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct Refused {
    /// The state's index in [`Feasibility::states`].
    pub state: usize,
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
}

/// One executed step of a random walk (indices in [`Feasibility::states`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Walked {
    /// The state before the step.
    pub before: usize,
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
    /// The state after it.
    pub after: usize,
}

/// The sampled states and the groundings refused in them.
#[derive(Clone, Debug, Default)]
pub struct Feasibility {
    /// Demonstration states, then the states the walks passed through ([`Walked`]), walk by
    /// walk, then the states after the groundings that ran ([`Feasibility::ran`]), then the
    /// initial states of the larger tasks ([`Feasibility::larger`]), then the states of the
    /// rehearsals there ([`crate::rehearsal`]). Refused groundings are tried in the
    /// demonstrations' and the random walks' states.
    pub states: Vec<State>,
    /// The true atoms of every choice of selection (given predicates, then the pool's) in each
    /// state; filled in by the caller, which evaluates the classifiers.
    pub atoms: Vec<std::collections::BTreeSet<crate::operators::GroundAtom>>,
    /// Every refused grounding, ordered.
    pub refused: Vec<Refused>,
    /// Groundings tried in all.
    pub tried: usize,
    /// Every step of every walk, in order.
    pub walked: Vec<Walked>,
    /// Every grounding that ran while refusals were tried, with the first proposal that the
    /// simulator applied and that changed the state; the states after them follow the walks'
    /// in [`Feasibility::states`]. Only precondition relaxation reads them
    /// ([`crate::relaxation`]): they are the sample's evidence of where a controller runs.
    pub ran: Vec<Walked>,
    /// Tasks with more objects than the demonstrations' ([`crate::larger`]): each one's initial
    /// state (an index in [`Feasibility::states`]) and its goal. Selection asks that a set's
    /// operators reach their goals ([`crate::selection::Score::stuck`]).
    pub larger: Vec<LargerTask>,
    /// The steps of the rehearsals on the larger tasks ([`crate::rehearsal`]), in order.
    pub trials: Vec<Trial>,
}

/// One step of a rehearsal ([`crate::rehearsal`]) on a larger task: a skeleton step in one
/// state, with every proposal of it that the simulator ran.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Trial {
    /// The larger task, an index in [`Feasibility::larger`].
    pub task: usize,
    /// The state before the step, an index in [`Feasibility::states`].
    pub before: usize,
    /// The controller.
    pub controller: usize,
    /// Its objects.
    pub objects: Vec<ObjId>,
    /// The states after each proposal that the simulator applied and that changed the state.
    pub afters: Vec<usize>,
}

/// A task of [`Feasibility::larger`].
#[derive(Clone, Debug, PartialEq)]
pub struct LargerTask {
    /// Its initial state's index in [`Feasibility::states`].
    pub state: usize,
    /// Its goal atoms (spec predicates).
    pub goal: Vec<ivntr_compiler::state::GroundAtom>,
}

impl Feasibility {
    /// Adds `state`, with the true atoms of every choice there, after the others; returns its
    /// index.
    pub fn push(
        &mut self,
        state: State,
        atoms: std::collections::BTreeSet<crate::operators::GroundAtom>,
    ) -> usize {
        debug_assert_eq!(self.states.len(), self.atoms.len());
        self.states.push(state);
        self.atoms.push(atoms);
        self.states.len() - 1
    }

    /// Adds `tasks` as larger tasks: their initial states follow the others in
    /// [`Feasibility::states`], so that the caller's classifiers evaluate them with the rest.
    pub fn add_larger(&mut self, tasks: Vec<ivntr_compiler::state::Task>) {
        for t in tasks {
            self.larger.push(LargerTask {
                state: self.states.len(),
                goal: t.goal,
            });
            self.states.push(t.init);
        }
    }
}

/// Which controllers were demonstrated, and per controller the pairs of argument positions
/// (of the same type) that no demonstrated step filled with the same object: learned
/// operators require them distinct, so they are never tried.
struct Controllers {
    demonstrated: Vec<bool>,
    distinct: Vec<Vec<(usize, usize)>>,
}

impl Controllers {
    fn new(domain: &Domain, demos: &[Demo]) -> Self {
        let n = domain.controllers.len();
        let mut demonstrated = vec![false; n];
        let mut distinct = Vec::new();
        for (c, ctrl) in domain.controllers.iter().enumerate() {
            let steps: Vec<&[ObjId]> = demos
                .iter()
                .flat_map(|d| d.actions.iter())
                .filter(|a| a.controller == c)
                .map(|a| a.objects.as_slice())
                .collect();
            demonstrated[c] = !steps.is_empty();
            let args = &ctrl.args;
            let mut pairs = Vec::new();
            for i in 0..args.len() {
                for j in i + 1..args.len() {
                    if args[i].1 == args[j].1 && steps.iter().all(|o| o[i] != o[j]) {
                        pairs.push((i, j));
                    }
                }
            }
            distinct.push(pairs);
        }
        Controllers {
            demonstrated,
            distinct,
        }
    }

    /// Every grounding of every demonstrated controller in `state`.
    fn groundings(&self, domain: &Domain, state: &State) -> Vec<(usize, Vec<ObjId>)> {
        let mut out = Vec::new();
        for (c, ctrl) in domain.controllers.iter().enumerate() {
            if !self.demonstrated[c] {
                continue;
            }
            let types: Vec<usize> = ctrl.args.iter().map(|(_, t)| *t).collect();
            for objects in tuples(&types, state) {
                if self.distinct[c]
                    .iter()
                    .all(|&(a, b)| objects[a] != objects[b])
                {
                    out.push((c, objects));
                }
            }
        }
        out
    }
}

/// Proposed parameters of controller `c` at `objects` in `state`, clamped to its box: from
/// its regressor, or the box's centre once when it has none (or no parameters).
pub(crate) fn proposals(
    domain: &Domain,
    regressors: &[Option<&GaussianSampler>],
    c: usize,
    objects: &[ObjId],
    state: &State,
    k: usize,
    rng: &mut Rng,
) -> Result<Vec<Vec<f64>>, Error> {
    let ctrl = &domain.controllers[c];
    Ok(match regressors.get(c).copied().flatten() {
        Some(g) if !ctrl.params.is_empty() => g
            .draw(state, objects, k.max(1), rng)?
            .into_iter()
            .map(|p| {
                p.iter()
                    .zip(&ctrl.params)
                    .map(|(v, b)| v.clamp(b.lo, b.hi))
                    .collect()
            })
            .collect(),
        _ => vec![ctrl.params.iter().map(|b| 0.5 * (b.lo + b.hi)).collect()],
    })
}

/// Samples states of the demonstrations, walks a few random executable steps from each, and
/// tries every grounding of every demonstrated controller in every state reached.
/// `regressors[c]` proposes controller `c`'s parameters. Deterministic per seed.
pub fn refused_groundings(
    domain: &Domain,
    demos: &[Demo],
    regressors: &[Option<&GaussianSampler>],
    cfg: &FeasibilityConfig,
) -> Result<Feasibility, Error> {
    let mut rng = Rng::seed_from_u64(cfg.seed ^ 0xFEA5_1B1E);
    let all: Vec<(usize, usize)> = demos
        .iter()
        .enumerate()
        .flat_map(|(d, demo)| (0..demo.states.len()).map(move |i| (d, i)))
        .collect();
    // A seeded sample without replacement (partial Fisher–Yates), then in order.
    let mut order = all;
    let k = cfg.states.min(order.len());
    for i in 0..k {
        let j = rng.random_range(i..order.len());
        order.swap(i, j);
    }
    let mut chosen = order[..k].to_vec();
    chosen.sort_unstable();
    let controllers = Controllers::new(domain, demos);
    let mut machine = Machine::new(domain);
    let mut out = Feasibility::default();
    // Per walk: its steps, as (controller, objects, state after).
    let mut steps: Vec<Vec<(usize, Vec<ObjId>, State)>> = Vec::new();
    for &(d, i) in &chosen {
        let start = demos[d].states[i].clone();
        let mut state = start.clone();
        let mut path = Vec::new();
        for _ in 0..cfg.walk {
            let options = controllers.groundings(domain, &state);
            if options.is_empty() {
                break;
            }
            let mut moved = None;
            for _ in 0..cfg.walk_tries {
                let (c, objects) = &options[rng.random_range(0..options.len())];
                let params =
                    proposals(domain, regressors, *c, objects, &state, 1, &mut rng)?.remove(0);
                if let Ok(s) = step(&mut machine, &state, *c, objects, &params, &mut rng)
                    && s.applied
                    && s.state.data != state.data
                {
                    moved = Some((*c, objects.clone(), s.state));
                    break;
                }
            }
            match moved {
                Some((c, objects, s)) => {
                    path.push((c, objects, s.clone()));
                    state = s;
                }
                None => break,
            }
        }
        steps.push(path);
        out.states.push(start);
    }
    for (start, path) in steps.into_iter().enumerate() {
        let mut before = start;
        for (controller, objects, state) in path {
            let after = out.states.len();
            out.states.push(state);
            out.walked.push(Walked {
                before,
                controller,
                objects,
                after,
            });
            before = after;
        }
    }
    // Refusals are tried in every state a walk passed through, not only where it ended: the
    // state a demonstrator avoids is often a step or two into a walk (an item fed and scanned
    // while another waits at the pusher), and the walk's later random steps leave it again
    // (Conveyor: with the walks' ends alone, seed 15's sample held no state where advancing
    // onto the occupied pusher is refused, and selection left out "pusher free").
    let mut ran = Vec::new();
    for (si, state) in out.states.iter().enumerate() {
        for (c, objects) in controllers.groundings(domain, state) {
            out.tried += 1;
            let mut runs = false;
            let mut moved = None;
            for params in proposals(
                domain,
                regressors,
                c,
                &objects,
                state,
                cfg.proposals,
                &mut rng,
            )? {
                if let Ok(s) = step(&mut machine, state, c, &objects, &params, &mut rng)
                    && s.applied
                {
                    // The first proposal that runs ends the tries, as before the runs were
                    // kept, so that the draws (and the refusals after it) stay the same.
                    runs = true;
                    if s.state.data != state.data {
                        moved = Some(s.state);
                    }
                    break;
                }
            }
            if !runs {
                out.refused.push(Refused {
                    state: si,
                    controller: c,
                    objects,
                });
            } else if let Some(after) = moved {
                ran.push((si, c, objects, after));
            }
        }
    }
    for (before, controller, objects, state) in ran {
        out.ran.push(Walked {
            before,
            controller,
            objects,
            after: out.states.len(),
        });
        out.states.push(state);
    }
    Ok(out)
}
