//! Demonstrations: the versioned JSON schema `ivntr.demos/1` (see `docs/formats.md`).
//!
//! A demonstration is a task (objects, goal) with its state sequence and the steps between:
//! `states[0]` is the initial state, `states[i + 1]` the state after `actions[i]`. States are
//! flat feature vectors in the documented layout, objects listed in layout order, so a robot
//! log can be written in the same format without ivntr.

use crate::refine::Action;
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::{Objects, State, Task};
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

/// Parses and validates a demonstrations file against the domain.
pub fn parse(domain: &Domain, text: &str) -> Result<Vec<Demo>, String> {
    let file: DemoFile =
        serde_json::from_str(text).map_err(|e| format!("not a demonstrations file: {e}"))?;
    ivntr_compiler::tasks_json::check_header(
        &file.schema,
        SCHEMA,
        &file.domain,
        domain,
        "demonstrations",
    )?;
    file.demos
        .iter()
        .enumerate()
        .map(|(i, d)| from_json(domain, d).map_err(|m| format!("demo {i}: {m}")))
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
