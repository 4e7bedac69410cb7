//! Demonstrations: the versioned JSON schema `ivntr.demos/2` (see `docs/formats.md`), and
//! `ivntr.demos/1` on reading.
//!
//! A demonstration is a task (objects, goal) with its state sequence and the steps between:
//! `states[0]` is the initial state, `states[i + 1]` the state after `actions[i]`. States are
//! flat feature vectors in the documented layout, objects listed in layout order, so a robot
//! log can be written in the same format without ivntr.
//!
//! Version 2 writes the initial state in full and, with each step, only the floats it changed
//! (runs of consecutive floats, [`Run`]); version 1 wrote every state in full. A step changes
//! the objects it names, so a state of Engrave's, a 6157-float point cloud and normals per
//! block, was mostly a copy of the one before: 500 demonstrations made 1.98 GB in version 1.
//!
//! Oracle demonstrations are collected here too ([`oracle_demos`], [`collect_oracle`]): tasks
//! planned with the spec's oracle, each plan executed, the solved ones kept.

use crate::execute::oracle_plan_and_execute;
use crate::refine::Action;
use crate::sesame::{PlanError, PlanResult, Settings};
use ivntr_compiler::ir::{Dist, Domain};
use ivntr_compiler::state::{Objects, State, Task};
use ivntr_compiler::taskgen::{self, TaskGenError};
use ivntr_compiler::tasks_json::AtomJson;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The schema tag written.
pub const SCHEMA: &str = "ivntr.demos/2";

/// The first version's tag, still read: every state in full (`states`).
pub const SCHEMA_V1: &str = "ivntr.demos/1";

/// Unchanged floats between two changed ones up to which both stay in one run: a new run costs
/// about as many bytes as two repeated floats.
const RUN_GAP: usize = 2;

/// A demonstrations file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DemoFile {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The domain's name.
    pub domain: String,
    /// The seed of the train tasks, when generated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Tasks attempted.
    pub tasks_tried: u64,
    /// Indices of tasks the oracle could not solve (skipped).
    #[serde(default)]
    pub skipped: Vec<u64>,
    /// The demonstrations.
    pub demos: Vec<DemoJson>,
}

/// An object of a demonstration.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ObjectRef {
    /// Its name.
    pub name: String,
    /// Its type.
    #[serde(rename = "type")]
    pub ty: String,
}

/// One step.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ActionJson {
    /// The controller.
    pub controller: String,
    /// Its objects, by name.
    pub objects: Vec<String>,
    /// Its parameters.
    pub params: Vec<f64>,
    /// Version 2: the floats of the state after this step that differ from the state before
    /// it, in increasing order (required there; absent in version 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub changes: Option<Vec<Run>>,
}

/// Consecutive floats of a state, from float `at` on.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Run {
    /// The first float's index in the flat state.
    pub at: usize,
    /// The floats.
    pub floats: Vec<f64>,
}

/// The runs that turn `before` into `after` (same length): every float that differs, in runs
/// that also carry the unchanged floats of gaps up to `RUN_GAP`.
pub fn changes(before: &[f64], after: &[f64]) -> Vec<Run> {
    let mut runs: Vec<Run> = Vec::new();
    let differs = |i: usize| before[i].to_bits() != after[i].to_bits();
    let mut i = 0;
    while i < after.len() {
        if !differs(i) {
            i += 1;
            continue;
        }
        let start = i;
        let mut end = i + 1; // one past the last changed float of this run
        let mut j = end;
        while j < after.len() && j - end <= RUN_GAP {
            if differs(j) {
                end = j + 1;
            }
            j += 1;
        }
        runs.push(Run {
            at: start,
            floats: after[start..end].to_vec(),
        });
        i = end;
    }
    runs
}

/// One demonstration.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct DemoJson {
    /// The task's index in its generated set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<u64>,
    /// Objects in layout order.
    pub objects: Vec<ObjectRef>,
    /// Goal atoms.
    pub goal: Vec<AtomJson>,
    /// Version 2: the initial flat state (each later one follows from the actions' `changes`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<Vec<f64>>,
    /// Version 1: flat states, one more than actions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub states: Option<Vec<Vec<f64>>>,
    /// The steps.
    pub actions: Vec<ActionJson>,
}

/// A demonstration in memory.
#[derive(Clone, Debug, PartialEq)]
pub struct Demo {
    /// The task (initial state = `states[0]`).
    pub task: Task,
    /// States visited, init first.
    pub states: Vec<State>,
    /// Steps between them.
    pub actions: Vec<Action>,
}

/// Converts a demonstration to its file form.
pub fn to_json(domain: &Domain, index: Option<u64>, demo: &Demo) -> DemoJson {
    let objs = &demo.task.init.objects;
    DemoJson {
        task: index,
        objects: (0..objs.len())
            .map(|o| ObjectRef {
                name: objs.names[o].clone(),
                ty: domain.types[objs.types[o]].name.clone(),
            })
            .collect(),
        goal: demo
            .task
            .goal
            .iter()
            .map(|g| AtomJson {
                predicate: domain.predicates[g.pred].name.clone(),
                args: g
                    .args
                    .iter()
                    .map(|&o| objs.names[o as usize].clone())
                    .collect(),
            })
            .collect(),
        init: demo.states.first().map(|s| s.data.clone()),
        states: None,
        actions: demo
            .actions
            .iter()
            .zip(demo.states.windows(2))
            .map(|(a, pair)| ActionJson {
                controller: domain.controllers[a.controller].name.clone(),
                objects: a
                    .objects
                    .iter()
                    .map(|&o| objs.names[o as usize].clone())
                    .collect(),
                params: a.params.clone(),
                changes: Some(changes(&pair[0].data, &pair[1].data)),
            })
            .collect(),
    }
}

/// The flat states of a file's demonstration: version 1's `states`, or version 2's `init` with
/// each action's `changes` applied in turn. Checks shapes, not values.
fn flat_states(d: &mut DemoJson, v2: bool, width: usize) -> Result<Vec<Vec<f64>>, String> {
    if !v2 {
        if d.init.is_some() || d.actions.iter().any(|a| a.changes.is_some()) {
            return Err(format!(
                "`init` and `changes` are {SCHEMA}'s; this file says {SCHEMA_V1} (every state in `states`)"
            ));
        }
        let states = d
            .states
            .take()
            .ok_or_else(|| format!("missing field `states` ({SCHEMA_V1})"))?;
        if states.len() != d.actions.len() + 1 {
            return Err(format!(
                "{} states for {} actions; there must be one more state",
                states.len(),
                d.actions.len()
            ));
        }
        return Ok(states);
    }
    if d.states.is_some() {
        return Err(format!(
            "`states` is {SCHEMA_V1}'s; this file says {SCHEMA} (`init` and each action's `changes`)"
        ));
    }
    let init = d
        .init
        .take()
        .ok_or_else(|| format!("missing field `init` ({SCHEMA})"))?;
    if init.len() != width {
        return Err(format!(
            "state 0 has {} floats; the layout has {width}",
            init.len()
        ));
    }
    let mut states = vec![init];
    for (i, a) in d.actions.iter().enumerate() {
        let runs = a
            .changes
            .as_ref()
            .ok_or_else(|| format!("action {i} has no `changes` ({SCHEMA})"))?;
        let mut next = states[i].clone();
        let mut from = 0;
        for r in runs {
            if r.at < from {
                return Err(format!(
                    "action {i}: changes must be in increasing order, without overlap (a run at {} after one ending at {from})",
                    r.at
                ));
            }
            let end = r.at.checked_add(r.floats.len()).filter(|&e| e <= width);
            let Some(end) = end else {
                return Err(format!(
                    "action {i}: a change of {} floats at {} runs past the layout's {width}",
                    r.floats.len(),
                    r.at
                ));
            };
            next[r.at..end].copy_from_slice(&r.floats);
            from = end;
        }
        states.push(next);
    }
    Ok(states)
}

/// Why a demonstrations file was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DemoFileError {
    /// Not JSON of the file's shape.
    #[error("not a demonstrations file: {0}")]
    Shape(String),
    /// The schema or the domain does not match.
    #[error("{0}")]
    Header(String),
    /// One demonstration does not fit the domain.
    #[error("demo {index}: {reason}")]
    Demo {
        /// Its position in the file.
        index: usize,
        /// What is wrong with it.
        reason: String,
    },
}

/// Parses and validates a demonstrations file against the domain.
pub fn parse(domain: &Domain, text: &str) -> Result<Vec<Demo>, DemoFileError> {
    let file: DemoFile =
        serde_json::from_str(text).map_err(|e| DemoFileError::Shape(e.to_string()))?;
    let v2 = file.schema != SCHEMA_V1;
    ivntr_compiler::tasks_json::check_header(
        &file.schema,
        if v2 { SCHEMA } else { SCHEMA_V1 },
        &file.domain,
        domain,
        "demonstrations",
    )
    .map_err(DemoFileError::Header)?;
    file.demos
        .into_iter()
        .enumerate()
        .map(|(index, d)| {
            from_json(domain, d, v2).map_err(|reason| DemoFileError::Demo { index, reason })
        })
        .collect()
}

fn from_json(domain: &Domain, mut d: DemoJson, v2: bool) -> Result<Demo, String> {
    let mut named = Vec::new();
    for o in &d.objects {
        let t = domain
            .type_id(&o.ty)
            .ok_or_else(|| format!("object `{}` has unknown type `{}`", o.name, o.ty))?;
        if named.iter().any(|(n, _): &(String, usize)| n == &o.name) {
            return Err(format!("object `{}` appears twice", o.name));
        }
        named.push((o.name.clone(), t));
    }
    let objects = Arc::new(Objects::named(domain, named));
    if (0..objects.len()).any(|i| objects.names[i] != d.objects[i].name) {
        return Err(
            "objects must be listed in layout order (by type, in declaration order)".into(),
        );
    }
    let states = flat_states(&mut d, v2, objects.width)?
        .into_iter()
        .enumerate()
        .map(|(i, s)| {
            if s.len() != objects.width {
                return Err(format!(
                    "state {i} has {} floats; the layout has {}",
                    s.len(),
                    objects.width
                ));
            }
            if s.iter().any(|x| !x.is_finite()) {
                return Err(format!("state {i} is not finite"));
            }
            Ok(State {
                objects: objects.clone(),
                data: s,
            })
        })
        .collect::<Result<Vec<_>, _>>()?;
    let obj = |n: &str| {
        objects
            .by_name(n)
            .ok_or_else(|| format!("unknown object `{n}`"))
    };
    let mut actions = Vec::new();
    for a in &d.actions {
        let c = domain
            .controller_id(&a.controller)
            .ok_or_else(|| format!("unknown controller `{}`", a.controller))?;
        let objs = a
            .objects
            .iter()
            .map(|n| obj(n))
            .collect::<Result<Vec<_>, _>>()?;
        // Arity, object types and the parameter box, as the simulator checks them.
        ivntr_compiler::simulator::check_step(domain, c, &objs, &a.params, &states[actions.len()])
            .map_err(|e| format!("action {}: {e}", actions.len()))?;
        actions.push(Action {
            controller: c,
            objects: objs,
            params: a.params.clone(),
        });
    }
    let goal = ivntr_compiler::tasks_json::goal_atoms(domain, &objects, &d.goal)?;
    Ok(Demo {
        task: Task {
            init: states[0].clone(),
            goal,
        },
        states,
        actions,
    })
}

/// Demonstrations collected from planned tasks: the tasks whose plan reached the goal when
/// executed, and the indices of the others.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Collected {
    /// The kept demonstrations, each with its task's index, in task order.
    pub demos: Vec<(u64, Demo)>,
    /// Indices of the tasks that were not solved (no plan, or the goal missed on execution).
    pub skipped: Vec<u64>,
}

impl Collected {
    /// Steps over every kept demonstration.
    pub fn transitions(&self) -> usize {
        self.demos.iter().map(|(_, d)| d.actions.len()).sum()
    }

    /// The demonstrations alone, in task order.
    pub fn into_demos(self) -> Vec<Demo> {
        self.demos.into_iter().map(|(_, d)| d).collect()
    }

    /// The file form (`ivntr.demos/2`) of demonstrations of `tried` tasks drawn with `seed`.
    pub fn to_file(&self, domain: &Domain, seed: Option<u64>, tried: u64) -> DemoFile {
        DemoFile {
            schema: SCHEMA.into(),
            domain: domain.name.clone(),
            seed,
            tasks_tried: tried,
            skipped: self.skipped.clone(),
            demos: self
                .demos
                .iter()
                .map(|(i, d)| to_json(domain, Some(*i), d))
                .collect(),
        }
    }
}

/// Plans and executes task `i`: the planning result and whether the goal held after execution.
pub type Solve<'a, E> = dyn FnMut(u64, &Task) -> Result<(PlanResult, bool), E> + 'a;

/// Demonstrations from `tasks`: `solve` plans and executes task `i` (the planning result and
/// whether the goal held after execution), and the solved tasks are kept with the states
/// refinement passed through. `done` hears after each task.
pub fn collect<E>(
    tasks: Vec<Task>,
    solve: &mut Solve<'_, E>,
    done: &mut dyn FnMut(u64),
) -> Result<Collected, E> {
    let mut out = Collected::default();
    for (i, task) in tasks.into_iter().enumerate() {
        let i = i as u64;
        let (r, reached) = solve(i, &task)?;
        if reached {
            out.demos.push((
                i,
                Demo {
                    task,
                    states: r.states,
                    actions: r.actions,
                },
            ));
        } else {
            out.skipped.push(i);
        }
        done(i + 1);
    }
    Ok(out)
}

/// Oracle demonstrations from `tasks`: each planned with the spec's oracle under `settings`,
/// executed with its own noise ([`crate::execute::execution_rng`]), kept if the goal holds.
pub fn collect_oracle(
    domain: &Domain,
    tasks: Vec<Task>,
    settings: &Settings,
    done: &mut dyn FnMut(u64),
) -> Result<Collected, PlanError> {
    // The path fallback, the sample deepening and the noise rollouts came after the
    // demonstrations; the oracle's demonstrations are planned without them, so that they stay
    // what they were before these existed (every model learned since is a function of them).
    let settings = Settings {
        path_fallback: false,
        sample_deepening: false,
        noise_rollouts: 0,
        ..settings.clone()
    };
    collect(
        tasks,
        &mut |i, t| oracle_plan_and_execute(domain, t, &settings, i),
        done,
    )
}

/// Why oracle demonstrations could not be collected.
#[derive(Debug, thiserror::Error)]
pub enum DemosError {
    /// The task generator failed.
    #[error("{0}")]
    Tasks(#[from] TaskGenError),
    /// Planning or execution failed.
    #[error("{0}")]
    Plan(#[from] PlanError),
}

/// The oracle demonstrations of seed `seed`: train tasks `0..n` drawn with `seed` itself (see
/// [`crate::protocol`]), planned with the spec's `plan { ... }` settings and planning seed
/// `seed`, the solved ones kept.
pub fn oracle_demos(domain: &Domain, n: u64, seed: u64) -> Result<Collected, DemosError> {
    let tasks = taskgen::generate(domain, Dist::Train, n, seed)?;
    Ok(collect_oracle(
        domain,
        tasks,
        &Settings::from_domain(domain, seed),
        &mut |_| {},
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn apply(before: &[f64], runs: &[Run]) -> Vec<f64> {
        let mut out = before.to_vec();
        for r in runs {
            out[r.at..r.at + r.floats.len()].copy_from_slice(&r.floats);
        }
        out
    }

    #[test]
    fn changes_carry_exactly_the_floats_that_differ() {
        let before = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0];
        let mut after = before;
        assert!(
            changes(&before, &after).is_empty(),
            "an unchanged state has no runs"
        );
        after[1] = -1.0;
        after[3] = -3.0; // a gap of one: the same run
        after[8] = -8.0; // a gap of four: a run of its own
        let runs = changes(&before, &after);
        assert_eq!(runs.len(), 2);
        assert_eq!(
            (runs[0].at, runs[0].floats.as_slice()),
            (1, &[-1.0, 2.0, -3.0][..])
        );
        assert_eq!((runs[1].at, runs[1].floats.as_slice()), (8, &[-8.0][..]));
        assert_eq!(apply(&before, &runs), after);
        // -0.0 and 0.0 compare equal but are different floats: the state is kept bit for bit.
        let zero = [0.0];
        assert_eq!(changes(&zero, &[-0.0]).len(), 1);
        // The first and the last float.
        let mut ends = before;
        ends[0] = 10.0;
        ends[9] = 19.0;
        assert_eq!(apply(&before, &changes(&before, &ends)), ends);
    }
}
