//! The tasks file: a documented, versioned JSON schema (`ivntr.tasks/1`, see
//! `docs/formats.md`). Writing is deterministic; reading validates every object, feature and
//! goal atom against the spec, so a hand-written or robot-logged file fails with a clear
//! message rather than a wrong state.

use crate::ir::{Dist, Domain};
use crate::state::{GroundAtom, Objects, State, Task};
use crate::types::FeatureKind;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value as Json};
use std::sync::Arc;

/// The schema tag written into and required from every tasks file.
pub const SCHEMA: &str = "ivntr.tasks/1";

/// A tasks file.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TasksFile {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// The domain's name.
    pub domain: String,
    /// The distribution the tasks were drawn from, when generated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dist: Option<Dist>,
    /// The seed they were drawn with, when generated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The tasks.
    pub tasks: Vec<TaskJson>,
}

/// One task.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TaskJson {
    /// The objects with their initial features.
    pub objects: Vec<ObjectJson>,
    /// Goal atoms.
    pub goal: Vec<AtomJson>,
}

/// An object and its features (`real` features are numbers, structured ones arrays).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct ObjectJson {
    /// Its name.
    pub name: String,
    /// Its type.
    #[serde(rename = "type")]
    pub ty: String,
    /// Feature name → value.
    pub features: Map<String, Json>,
}

/// A ground atom.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct AtomJson {
    /// The predicate.
    pub predicate: String,
    /// Object names.
    pub args: Vec<String>,
}

/// Converts tasks to the file form.
pub fn to_file(
    domain: &Domain,
    tasks: &[Task],
    dist: Option<Dist>,
    seed: Option<u64>,
) -> TasksFile {
    let tasks = tasks
        .iter()
        .map(|t| {
            let objs = &t.init.objects;
            let objects = (0..objs.len())
                .map(|o| {
                    let ty = &domain.types[objs.types[o]];
                    let data = t.init.object(o as u32);
                    let features = ty
                        .features
                        .iter()
                        .map(|f| {
                            let d = &data[f.offset..f.offset + f.kind.width()];
                            let v = match f.kind {
                                FeatureKind::Real | FeatureKind::Id => Json::from(d[0]),
                                _ => Json::Array(d.iter().map(|x| Json::from(*x)).collect()),
                            };
                            (f.name.clone(), v)
                        })
                        .collect();
                    ObjectJson {
                        name: objs.names[o].clone(),
                        ty: ty.name.clone(),
                        features,
                    }
                })
                .collect();
            let goal = t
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
                .collect();
            TaskJson { objects, goal }
        })
        .collect();
    TasksFile {
        schema: SCHEMA.into(),
        domain: domain.name.clone(),
        dist,
        seed,
        tasks,
    }
}

/// Why a tasks file does not fit the spec.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("task {task}: {message}")]
pub struct TasksFileError {
    /// Which task (0-based).
    pub task: usize,
    /// What is wrong.
    pub message: String,
}

/// Checks the schema tag and domain name every ivntr file starts with; `what` names the
/// file's content in the message ("the tasks are for domain ...").
pub fn check_header(
    schema: &str,
    want: &str,
    file_domain: &str,
    domain: &Domain,
    what: &str,
) -> Result<(), String> {
    if schema != want {
        return Err(format!("schema `{schema}` is not `{want}`"));
    }
    if file_domain != domain.name {
        return Err(format!(
            "the {what} are for domain `{file_domain}`, the spec is `{}`",
            domain.name
        ));
    }
    Ok(())
}

/// Parses and validates a tasks file's text.
pub fn parse(domain: &Domain, text: &str) -> Result<Vec<Task>, String> {
    let file: TasksFile =
        serde_json::from_str(text).map_err(|e| format!("not a tasks file: {e}"))?;
    check_header(&file.schema, SCHEMA, &file.domain, domain, "tasks")?;
    file.tasks
        .iter()
        .enumerate()
        .map(|(i, t)| {
            from_json(domain, t).map_err(|m| {
                TasksFileError {
                    task: i,
                    message: m,
                }
                .to_string()
            })
        })
        .collect()
}

fn from_json(domain: &Domain, t: &TaskJson) -> Result<Task, String> {
    let mut named = Vec::with_capacity(t.objects.len());
    for o in &t.objects {
        let ty = domain
            .type_id(&o.ty)
            .ok_or_else(|| format!("object `{}` has unknown type `{}`", o.name, o.ty))?;
        let pddl_safe = o
            .name
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic())
            && o.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
        if !pddl_safe {
            return Err(format!(
                "object name `{}` must start with a letter and use only letters, digits, `_` and `-`",
                o.name
            ));
        }
        if named
            .iter()
            .any(|(n, _): &(String, usize)| n.eq_ignore_ascii_case(&o.name))
        {
            return Err(format!("object `{}` appears twice", o.name));
        }
        named.push((o.name.clone(), ty));
    }
    let objects = Arc::new(Objects::named(domain, named));
    let mut state = State::zeroed(objects.clone());
    for o in &t.objects {
        let id = objects.by_name(&o.name).expect("just laid out");
        let ty = &domain.types[objects.types[id as usize]];
        for key in o.features.keys() {
            if ty.feature(key).is_none() {
                return Err(format!(
                    "object `{}`: type `{}` has no feature `{key}`",
                    o.name, ty.name
                ));
            }
        }
        let start = objects.offsets[id as usize];
        for f in &ty.features {
            let v = o
                .features
                .get(&f.name)
                .ok_or_else(|| format!("object `{}` lacks feature `{}`", o.name, f.name))?;
            let vals: Vec<f64> = match v {
                Json::Number(n) => vec![n.as_f64().unwrap_or(f64::NAN)],
                Json::Array(a) => a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect(),
                _ => {
                    return Err(format!(
                        "object `{}`: feature `{}` is not a number or array",
                        o.name, f.name
                    ));
                }
            };
            let want = match f.kind {
                FeatureKind::Real | FeatureKind::Id => "a number".to_string(),
                k => format!("an array of {} numbers", k.width()),
            };
            if vals.len() != f.kind.width()
                || matches!(f.kind, FeatureKind::Real | FeatureKind::Id)
                    != matches!(v, Json::Number(_))
            {
                return Err(format!(
                    "object `{}`: feature `{}` must be {want}",
                    o.name, f.name
                ));
            }
            if vals.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "object `{}`: feature `{}` is not finite",
                    o.name, f.name
                ));
            }
            state.data[start + f.offset..start + f.offset + vals.len()].copy_from_slice(&vals);
        }
    }
    let goal = goal_atoms(domain, &objects, &t.goal)?;
    Ok(Task { init: state, goal })
}

/// Validates goal atoms against the spec and the task's objects: goal predicates only, the right
/// number of arguments, objects that exist and have the predicate's types.
pub fn goal_atoms(
    domain: &Domain,
    objects: &Objects,
    atoms: &[AtomJson],
) -> Result<Vec<GroundAtom>, String> {
    let mut goal = Vec::new();
    for a in atoms {
        let pred = domain
            .pred_id(&a.predicate)
            .ok_or_else(|| format!("unknown goal predicate `{}`", a.predicate))?;
        let p = &domain.predicates[pred];
        if p.role != ivntr_grammar::ast::Role::Goal {
            return Err(format!(
                "`{}` is declared `{}`, not `goal`; goal atoms use goal predicates",
                p.name,
                p.role.keyword()
            ));
        }
        if a.args.len() != p.params.len() {
            let s = if p.params.len() == 1 { "" } else { "s" };
            return Err(format!(
                "`{}` takes {} argument{s}, got {}",
                p.name,
                p.params.len(),
                a.args.len()
            ));
        }
        let mut args = Vec::new();
        for (name, (_, t)) in a.args.iter().zip(&p.params) {
            let o = objects
                .by_name(name)
                .ok_or_else(|| format!("goal `{}` names unknown object `{name}`", p.name))?;
            if objects.types[o as usize] != *t {
                return Err(format!(
                    "goal `{}`: `{name}` is not a `{}`",
                    p.name, domain.types[*t].name
                ));
            }
            args.push(o);
        }
        goal.push(GroundAtom { pred, args });
    }
    Ok(goal)
}
