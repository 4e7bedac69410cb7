//! Repair: the learned model planned on the larger tasks ([`crate::larger`]) as the bilevel
//! planner plans a test task, and, where a predicate's classifier breaks the learned operators'
//! frame there, the climb run again without it.
//!
//! Selection's objective is measured on the demonstrations, and a predicate can serve it by
//! tracking a phase of the demonstrated routine. On Climb-Transport (development seed 1) the
//! climb chose `P124(r, t)`, "the robot is near the target": added by the move that places a
//! stair beside the target, deleted by viewing it, and required by the climb onto the stair.
//! With at most one stair per training task nothing comes between, so it reproduces every
//! demonstration. With two stairs the robot walks from the target to the second stair, the
//! classifier turns false, and no operator says so — the walk's controller does not even name
//! the target, so no effect vector could. Each skeleton's refinement then fails with
//! "expected P124(robot0, target0) does not hold" after that walk, and the model solved 22 of
//! 50 test tasks. No sampler can mend that: the atom held before the step, the operator leaves
//! it alone, and the step made it false anyway.
//!
//! The planner counts exactly these failures per predicate
//! ([`ivntr_planner::sesame::PlanResult::broken`]). Here the model plans each larger task
//! under a count budget (so the answer does not depend on the machine), and if some fail, the
//! invented predicate whose frame broke most often on the failed ones is blamed. Its base
//! classifier is what reads the proxy, and every variant on it (negated, quantified) reads the
//! same one — excluding `P124` by name alone let the climb take `P172`, `not` of the same
//! base, and fail the same way — so every candidate on that base is banned, and the climb goes
//! on from the set without them. The new set's model is planned on the larger tasks in turn,
//! up to [`ROUNDS`] times; the model that solves the most of them is kept, the earliest on a
//! tie, so a domain whose model already solves them all (or whose failures break no frame) is
//! learned exactly as without the check.
//!
//! The reference has nothing like it: it judges a set on the demonstrations alone. It uses no
//! test task: the larger tasks are drawn from the training distribution's generator with one
//! more of each object the spec lets vary, under a seed no evaluation uses.

use crate::advice::Advice;
use crate::approach::{Ivntr, evaluate};
use crate::classifier::Error;
use crate::model::{Model, Source};
use crate::selection::{Score, Step};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::Task;
use ivntr_planner::Settings;
use ivntr_planner::budget::Budget;
use std::collections::BTreeMap;

/// Repair rounds after the first check at most; each bans one more base classifier.
pub const ROUNDS: usize = 3;

/// What each larger task may spend: a count budget, so that the check gives the same answer on
/// any machine. A larger task of the Spot domains that the oracle's abstraction plans needs a
/// few hundred nodes and a few thousand samples; a frame that breaks shows up in the first
/// skeleton's refinement.
pub const BUDGET: Budget = Budget {
    nodes: 20_000,
    samples: 20_000,
};

/// Added to the learning seed for the check's planning: neither the demonstrations' nor an
/// evaluation's stream.
const SEED_OFFSET: u64 = 0x5E7A_1400_0000;

/// Climbs from a start set (kept) without the banned choices: the set, its objective and the
/// climb's steps.
pub type Climb<'a> = dyn FnMut(&[usize], &[usize]) -> (Vec<usize>, Score, Vec<Step>) + 'a;

/// Builds the model of a set, with its objective and climb, and the advice on it.
pub type Assemble<'a> =
    dyn FnMut(&[usize], Score, Vec<Step>) -> Result<(Model, Vec<Advice>), Error> + 'a;

/// Plans the larger tasks with a model: what it showed, and the model back.
pub type Checker<'a> = dyn FnMut(Model) -> Result<(Check, Model), Error> + 'a;

/// A set and its model.
pub struct Candidate {
    /// The set: choices' indices, in the model's predicate order.
    pub chosen: Vec<usize>,
    /// Its model.
    pub model: Model,
    /// The advice on it.
    pub advice: Vec<Advice>,
}

/// What planning the larger tasks with a model showed.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Check {
    /// Larger tasks whose plan reached the goal when executed.
    pub solved: usize,
    /// Over the tasks not solved: how often each of the model's predicates (by index) was
    /// expected after a step that does not change it and did not hold.
    pub broken: BTreeMap<usize, u64>,
}

/// One check of a model on the larger tasks, and what followed it.
#[derive(Clone, Debug, PartialEq)]
pub struct Round {
    /// Larger tasks planned.
    pub tasks: usize,
    /// Of them solved by the model checked.
    pub solved: usize,
    /// The predicate blamed and the candidates banned with it (its base's), if the check led
    /// to another climb.
    pub blamed: Option<(String, usize)>,
}

impl Round {
    /// One line: solved, and what was blamed.
    pub fn line(&self) -> String {
        let mut line = format!(
            "check on the larger tasks: the model solves {} of {}",
            self.solved, self.tasks
        );
        if let Some((name, banned)) = &self.blamed {
            line.push_str(&format!(
                "; {name} broke its operators' frame most often, climbed again without the {banned} candidates on its classifier"
            ));
        }
        line
    }
}

/// What [`repair`] kept.
pub struct Repaired {
    /// The model kept: the one that solved the most larger tasks, the earliest on a tie.
    pub kept: Candidate,
    /// The blamed predicates whose bases the kept set was climbed without, in order.
    pub banned: Vec<String>,
    /// Each check, in order.
    pub rounds: Vec<Round>,
}

/// Plans every task of `tasks` with `model` under [`BUDGET`] (deterministic per `seed`,
/// `threads` tasks at a time).
pub fn check(
    domain: &Domain,
    model: Model,
    tasks: &[Task],
    threads: usize,
    seed: u64,
) -> Result<(Check, Model), Error> {
    let mut settings = Settings::from_domain(domain, seed.wrapping_add(SEED_OFFSET));
    BUDGET.apply(&mut settings);
    let approach = Ivntr::new(domain, model);
    let mut out = Check::default();
    evaluate(
        &approach,
        tasks,
        &settings,
        threads,
        &mut |_, r, reached| {
            if reached {
                out.solved += 1;
            } else {
                for (&p, &n) in &r.broken {
                    *out.broken.entry(p).or_insert(0) += n;
                }
            }
        },
    )
    .map_err(|e| Error::Msg(format!("planning the larger tasks: {e}")))?;
    Ok((out, approach.into_model()))
}

/// The invented predicate of `model` (by index) that `check` found broken most often, the
/// first on a tie; `None` when no invented predicate broke.
fn blamed(model: &Model, check: &Check) -> Option<usize> {
    let mut best: Option<(usize, u64)> = None;
    for (&p, &n) in &check.broken {
        let invented = matches!(model.predicates.get(p), Some((Source::Invented(_), _, _)));
        if invented && best.is_none_or(|(_, m)| n > m) {
            best = Some((p, n));
        }
    }
    best.map(|(p, _)| p)
}

/// Checks `first` with `check` (the larger tasks, `tasks` of them) and repairs it (see the
/// module docs). The choices are the `given` spec predicates, then the pool's candidates in
/// order; `climb` climbs from a start set without the banned choices, `assemble` builds the
/// model of a set.
pub fn repair(
    tasks: usize,
    first: Candidate,
    given: usize,
    check: &mut Checker<'_>,
    climb: &mut Climb<'_>,
    assemble: &mut Assemble<'_>,
) -> Result<Repaired, Error> {
    let mut rounds = Vec::new();
    let (mut latest, model) = check(first.model)?;
    let mut kept = Candidate { model, ..first };
    let mut kept_solved = latest.solved;
    let mut kept_banned = Vec::new();
    // The set the next round starts from, its model (for the names), and what is banned.
    let mut chosen = kept.chosen.clone();
    let mut current: Option<Model> = None;
    let mut banned: Vec<usize> = Vec::new();
    let mut blamed_names: Vec<String> = Vec::new();
    for round in 0..=ROUNDS {
        let model = current.as_ref().unwrap_or(&kept.model);
        let blame = (latest.solved < tasks && round < ROUNDS)
            .then(|| blamed(model, &latest))
            .flatten()
            .and_then(|p| match model.predicates[p].0 {
                Source::Invented(i) => Some((p, model.pool.predicates[i].base)),
                Source::Spec(_) => None,
            });
        let Some((p, base)) = blame else {
            rounds.push(Round {
                tasks,
                solved: latest.solved,
                blamed: None,
            });
            break;
        };
        let name = model.predicates[p].1.clone();
        let on_base: Vec<usize> = (0..model.pool.predicates.len())
            .filter(|&i| model.pool.predicates[i].base == base)
            .map(|i| given + i)
            .collect();
        rounds.push(Round {
            tasks,
            solved: latest.solved,
            blamed: Some((name.clone(), on_base.len())),
        });
        blamed_names.push(name);
        banned.extend(&on_base);
        let start: Vec<usize> = chosen
            .iter()
            .copied()
            .filter(|c| !banned.contains(c))
            .collect();
        let (next, score, steps) = climb(&start, &banned);
        // The climb's record: the earlier steps whose choice stayed, then the new ones.
        let mut record: Vec<Step> = model
            .selection
            .1
            .iter()
            .filter(|s| start.contains(&s.added))
            .cloned()
            .collect();
        record.extend(steps);
        let (model, advice) = assemble(&next, score, record)?;
        let (result, model) = check(model)?;
        latest = result;
        chosen = next.clone();
        if latest.solved > kept_solved {
            kept_solved = latest.solved;
            kept_banned = blamed_names.clone();
            kept = Candidate {
                chosen: next,
                model,
                advice,
            };
            current = None;
        } else {
            current = Some(model);
        }
    }
    Ok(Repaired {
        kept,
        banned: kept_banned,
        rounds,
    })
}
