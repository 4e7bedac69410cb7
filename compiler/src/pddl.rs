//! PDDL emission: STRIPS with typing. [`domain_pddl`] and [`problem_pddl`] write the spec's
//! oracle abstraction; [`write_domain`] and [`write_problem`] are the generic writers other
//! abstractions (the planner's, learned ones) use. Output is deterministic (declaration order,
//! atoms sorted) and accepted by Fast Downward's translator and VAL.

use crate::abstraction::atoms;
use crate::eval::{Machine, RuntimeError};
use crate::ir::{Domain, LiftedAtom};
use crate::state::{GroundAtom, Objects, Task};
use std::fmt::Write;

/// PDDL reserves these type names; a spec type named so is emitted with a `_type` suffix.
const RESERVED_TYPES: &[&str] = &["object", "either", "number"];

/// The PDDL name of an object type.
pub fn type_name(name: &str) -> String {
    if RESERVED_TYPES.iter().any(|r| r.eq_ignore_ascii_case(name)) {
        format!("{name}_type")
    } else {
        name.to_string()
    }
}

/// A predicate declaration: name, `(variable, type)` arguments, and a comment.
pub struct Predicate {
    /// Its name.
    pub name: String,
    /// Typed arguments.
    pub args: Vec<(String, String)>,
    /// Written after it (`; oracle`).
    pub comment: String,
}

/// An action: typed parameters and atoms written as `(P ?x ?y)`.
pub struct Action {
    /// Its name.
    pub name: String,
    /// Typed parameters.
    pub params: Vec<(String, String)>,
    /// Preconditions.
    pub pre: Vec<String>,
    /// Add effects.
    pub add: Vec<String>,
    /// Delete effects.
    pub del: Vec<String>,
}

fn typed(args: &[(String, String)]) -> String {
    args.iter()
        .map(|(v, t)| format!("?{v} - {t}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn conj(items: &[String]) -> String {
    if items.is_empty() {
        "(and)".into()
    } else {
        format!("(and {})", items.join(" "))
    }
}

/// Writes a domain file.
pub fn write_domain(
    header: &str,
    name: &str,
    types: &[String],
    predicates: &[Predicate],
    actions: &[Action],
) -> String {
    let mut s = String::new();
    for line in header.lines() {
        let _ = writeln!(s, "; {line}");
    }
    let _ = writeln!(s, "(define (domain {name})");
    // Inequality preconditions need `=` and negation; plain STRIPS domains stay plain.
    let uses_equality = actions
        .iter()
        .any(|a| a.pre.iter().any(|p| p.starts_with("(not (= ")));
    let extra = if uses_equality {
        " :equality :negative-preconditions"
    } else {
        ""
    };
    let _ = writeln!(s, "  (:requirements :strips :typing{extra})");
    if !types.is_empty() {
        let _ = writeln!(s, "  (:types {} - object)", types.join(" "));
    }
    let _ = writeln!(s, "  (:predicates");
    for p in predicates {
        let sep = if p.args.is_empty() { "" } else { " " };
        let _ = writeln!(
            s,
            "    ({}{sep}{})  ; {}",
            p.name,
            typed(&p.args),
            p.comment
        );
    }
    let _ = writeln!(s, "  )");
    for a in actions {
        let mut eff = a.add.clone();
        eff.extend(a.del.iter().map(|d| format!("(not {d})")));
        let _ = writeln!(s, "  (:action {}", a.name);
        let _ = writeln!(s, "    :parameters ({})", typed(&a.params));
        let _ = writeln!(s, "    :precondition {}", conj(&a.pre));
        let _ = writeln!(s, "    :effect {})", conj(&eff));
    }
    s.push_str(")\n");
    s
}

/// Writes a problem file. `objects` are `(name, type)` pairs, grouped by type in their order.
pub fn write_problem(
    problem: &str,
    domain: &str,
    objects: &[(String, String)],
    init: &[String],
    goal: &[String],
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "(define (problem {problem})");
    let _ = writeln!(s, "  (:domain {domain})");
    let _ = writeln!(s, "  (:objects");
    let mut i = 0;
    while i < objects.len() {
        let t = &objects[i].1;
        let group: Vec<&str> = objects[i..]
            .iter()
            .take_while(|(_, u)| u == t)
            .map(|(n, _)| n.as_str())
            .collect();
        let _ = writeln!(s, "    {} - {t}", group.join(" "));
        i += group.len();
    }
    let _ = writeln!(s, "  )");
    let _ = writeln!(s, "  (:init");
    for a in init {
        let _ = writeln!(s, "    {a}");
    }
    let _ = writeln!(s, "  )");
    let _ = writeln!(s, "  (:goal {}))", conj(goal));
    s
}

/// `(not (= ?x ?y))`: the variables name different objects.
pub fn distinct(a: usize, b: usize, vars: &[(String, usize)]) -> String {
    format!("(not (= ?{} ?{}))", vars[a].0, vars[b].0)
}

/// `(P ?x ?y)` for a lifted atom over named variables.
pub fn lifted_atom(pred: &str, a: &LiftedAtom, vars: &[(String, usize)]) -> String {
    let mut s = format!("({pred}");
    for &i in &a.args {
        let _ = write!(s, " ?{}", vars[i].0);
    }
    s.push(')');
    s
}

/// `(P a b)` for a ground atom.
pub fn ground_atom(pred: &str, a: &GroundAtom, names: &[String]) -> String {
    let mut s = format!("({pred}");
    for &o in &a.args {
        let _ = write!(s, " {}", names[o as usize]);
    }
    s.push(')');
    s
}

/// The task's objects as `(name, PDDL type)` in layout order.
pub fn objects(domain: &Domain, objs: &Objects) -> Vec<(String, String)> {
    (0..objs.len())
        .map(|o| {
            (
                objs.names[o].clone(),
                type_name(&domain.types[objs.types[o]].name),
            )
        })
        .collect()
}

/// The domain file of the spec's oracle abstraction.
pub fn domain_pddl(domain: &Domain) -> String {
    let types: Vec<String> = domain.types.iter().map(|t| type_name(&t.name)).collect();
    let preds: Vec<Predicate> = domain
        .predicates
        .iter()
        .map(|p| Predicate {
            name: p.name.clone(),
            args: p
                .params
                .iter()
                .map(|(n, t)| (n.clone(), type_name(&domain.types[*t].name)))
                .collect(),
            comment: p.role.keyword().into(),
        })
        .collect();
    let actions: Vec<Action> = domain
        .operators
        .iter()
        .map(|op| {
            let atom = |a: &LiftedAtom| lifted_atom(&domain.predicates[a.pred].name, a, &op.vars);
            Action {
                name: op.name.clone(),
                params: op
                    .vars
                    .iter()
                    .map(|(n, t)| (n.clone(), type_name(&domain.types[*t].name)))
                    .collect(),
                pre: op
                    .pre
                    .iter()
                    .map(atom)
                    .chain(op.distinct.iter().map(|&(a, b)| distinct(a, b, &op.vars)))
                    .collect(),
                add: op.add.iter().map(atom).collect(),
                del: op.del.iter().map(atom).collect(),
            }
        })
        .collect();
    let header = format!(
        "Generated by ivntr from the `{}` spec. Do not edit.",
        domain.name
    );
    write_domain(&header, &domain.name, &types, &preds, &actions)
}

/// A problem file: objects, the init atoms that hold in the task's initial state, the goal.
pub fn problem_pddl(
    domain: &Domain,
    task: &Task,
    problem_name: &str,
) -> Result<String, RuntimeError> {
    let mut machine = Machine::new(domain);
    let init = atoms(&mut machine, &task.init, |_| true)?;
    let names = &task.init.objects.names;
    let show = |a: &GroundAtom| ground_atom(&domain.predicates[a.pred].name, a, names);
    let init: Vec<String> = init.iter().map(show).collect();
    let goal: Vec<String> = task.goal.iter().map(show).collect();
    Ok(write_problem(
        problem_name,
        &domain.name,
        &objects(domain, &task.init.objects),
        &init,
        &goal,
    ))
}
