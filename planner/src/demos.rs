//! Demonstrations: the versioned JSON schema `ivntr.demos/1` (see `docs/formats.md`).
//!
//! A demonstration is a task (objects, goal) with its state sequence and the steps between:
//! `states[0]` is the initial state, `states[i + 1]` the state after `actions[i]`. States are
//! flat feature vectors in the documented layout, objects listed in layout order, so a robot
//! log can be written in the same format without ivntr.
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

/// The schema tag.
pub const SCHEMA: &str = "ivntr.demos/1";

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
    /// Flat states, one more than actions.
    pub states: Vec<Vec<f64>>,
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
        states: demo.states.iter().map(|s| s.data.clone()).collect(),
        actions: demo
            .actions
            .iter()
            .map(|a| ActionJson {
                controller: domain.controllers[a.controller].name.clone(),
                objects: a
                    .objects
                    .iter()
                    .map(|&o| objs.names[o as usize].clone())
                    .collect(),
                params: a.params.clone(),
            })
            .collect(),
    }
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
    ivntr_compiler::tasks_json::check_header(
        &file.schema,
        SCHEMA,
        &file.domain,
        domain,
        "demonstrations",
    )
    .map_err(DemoFileError::Header)?;
    file.demos
        .iter()
        .enumerate()
        .map(|(index, d)| {
            from_json(domain, d).map_err(|reason| DemoFileError::Demo { index, reason })
        })
        .collect()
}

fn from_json(domain: &Domain, d: &DemoJson) -> Result<Demo, String> {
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
    if d.states.len() != d.actions.len() + 1 {
        return Err(format!(
            "{} states for {} actions; there must be one more state",
            d.states.len(),
            d.actions.len()
        ));
    }
    let states = d
        .states
        .iter()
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
                data: s.clone(),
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

    /// The file form (`ivntr.demos/1`) of demonstrations of `tried` tasks drawn with `seed`.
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
    collect(
        tasks,
        &mut |i, t| oracle_plan_and_execute(domain, t, settings, i),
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
