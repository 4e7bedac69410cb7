//! Lowering: from the syntax tree to the executable [`Domain`], reporting every problem found.
//!
//! Declarations are collected first (so items may refer to items declared later), then bodies
//! are checked and lowered. Nothing stops at the first error: a failed subexpression gets
//! [`Ty::Error`], which fits everywhere, so one mistake gives one diagnostic.

mod decls;
mod expr;
mod render;
mod stmt;

#[cfg(test)]
mod id_tests;
#[cfg(test)]
mod learn_tests;
#[cfg(test)]
mod render_tests;

use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::ir::*;
use crate::natives::Natives;
use crate::types::{Ty, TyDisplay, TypeId, TypeSet};
use crate::value::Value;
use ivntr_grammar::ast::{self, Span};
use std::collections::HashMap;

/// The result of compiling a spec: the domain when there was no error, and every diagnostic.
#[derive(Debug)]
pub struct Compiled {
    /// The lowered domain; `None` when any diagnostic is an error.
    pub domain: Option<Domain>,
    /// Errors and warnings, in source order.
    pub diagnostics: Vec<Diagnostic>,
}

/// Diagnostic codes. Stable: scripts and docs refer to them.
pub mod codes {
    /// The text does not follow the grammar.
    pub const SYNTAX: &str = "syntax::error";
    /// A name is declared twice.
    pub const DUPLICATE: &str = "compiler::duplicate_definition";
    /// A type name is not declared.
    pub const UNKNOWN_TYPE: &str = "compiler::unknown_type";
    /// A variable or constant is not declared.
    pub const UNKNOWN_NAME: &str = "compiler::unknown_name";
    /// A called function, predicate or builtin is not declared.
    pub const UNKNOWN_FUNCTION: &str = "compiler::unknown_function";
    /// An atom names an undeclared predicate.
    pub const UNKNOWN_PREDICATE: &str = "compiler::unknown_predicate";
    /// An object type has no such feature.
    pub const UNKNOWN_FEATURE: &str = "compiler::unknown_feature";
    /// The feature exists, but on another object type.
    pub const FEATURE_WRONG_TYPE: &str = "compiler::feature_on_wrong_type";
    /// An effect assigns a feature its object's type does not declare.
    pub const EFFECT_TARGET: &str = "compiler::unknown_effect_target";
    /// Wrong number of arguments.
    pub const ARITY: &str = "compiler::arity_mismatch";
    /// A value of the wrong type.
    pub const TYPE_MISMATCH: &str = "compiler::type_mismatch";
    /// A classifier that is not boolean.
    pub const NON_BOOLEAN: &str = "compiler::non_boolean_classifier";
    /// Parameter bounds that are empty, inverted or not finite.
    pub const BOUNDS: &str = "compiler::invalid_bounds";
    /// A constraint that is not linear in the parameters.
    pub const NONLINEAR: &str = "compiler::nonlinear_constraint";
    /// An operator atom uses a variable the operator does not bind.
    pub const UNBOUND: &str = "compiler::unbound_variable";
    /// A static predicate in an add or delete effect.
    pub const STATIC_EFFECT: &str = "compiler::static_effect";
    /// A goal atom whose predicate is not marked `goal`.
    pub const NOT_GOAL: &str = "compiler::not_a_goal_predicate";
    /// A random draw where evaluation must be deterministic.
    pub const RANDOM_IN_PURE: &str = "compiler::random_in_pure_context";
    /// A function calls itself, directly or not.
    pub const RECURSION: &str = "compiler::recursive_function";
    /// A statement or assignment that is not allowed where it stands.
    pub const MISPLACED: &str = "compiler::misplaced_statement";
    /// A sampler leaves a parameter unassigned.
    pub const UNASSIGNED: &str = "compiler::unassigned_parameter";
    /// A constant expression that cannot be evaluated at compile time.
    pub const NOT_CONSTANT: &str = "compiler::not_constant";
    /// A native the host did not register, or with another signature.
    pub const NATIVE: &str = "compiler::unknown_native";
    /// An unknown or ill-typed setting.
    pub const SETTING: &str = "compiler::invalid_setting";
    /// An object count that is inverted or too large.
    pub const COUNT: &str = "compiler::invalid_count";
    /// A predicate or controller argument with a union or non-object type.
    pub const SIGNATURE: &str = "compiler::invalid_signature";
    /// A name that PDDL cannot carry: a keyword, or equal to another up to case.
    pub const PDDL_NAME: &str = "compiler::pddl_name";
    /// Warning: a feature nothing reads or writes.
    pub const UNUSED_FEATURE: &str = "compiler::unused_feature";
    /// Warning: an oracle or goal predicate nothing uses.
    pub const UNUSED_PREDICATE: &str = "compiler::unused_predicate";
    /// Warning: a function nothing calls.
    pub const UNUSED_FUNCTION: &str = "compiler::unused_function";
    /// Warning: a `train` or `test` distribution is missing.
    pub const MISSING_DIST: &str = "compiler::missing_distribution";

    /// Every code, for documentation and coverage tests.
    pub const ALL: &[&str] = &[
        SYNTAX,
        DUPLICATE,
        UNKNOWN_TYPE,
        UNKNOWN_NAME,
        UNKNOWN_FUNCTION,
        UNKNOWN_PREDICATE,
        UNKNOWN_FEATURE,
        FEATURE_WRONG_TYPE,
        EFFECT_TARGET,
        ARITY,
        TYPE_MISMATCH,
        NON_BOOLEAN,
        BOUNDS,
        NONLINEAR,
        UNBOUND,
        STATIC_EFFECT,
        NOT_GOAL,
        RANDOM_IN_PURE,
        RECURSION,
        MISPLACED,
        UNASSIGNED,
        NOT_CONSTANT,
        NATIVE,
        SETTING,
        COUNT,
        SIGNATURE,
        UNUSED_FEATURE,
        UNUSED_PREDICATE,
        UNUSED_FUNCTION,
        MISSING_DIST,
    ];
}

/// Compiles a spec against the host's natives.
pub fn compile(source: &str, natives: &Natives) -> Compiled {
    let spec = match ivntr_grammar::parse(source) {
        Ok(s) => s,
        Err(e) => {
            let d = Diagnostic::error(codes::SYNTAX, e.message, e.span, e.label);
            return Compiled {
                domain: None,
                diagnostics: vec![d],
            };
        }
    };
    let mut lx = Lowerer::new(natives);
    lx.spec(&spec);
    let mut diagnostics = lx.diags;
    diagnostics.sort_by_key(|d| (d.primary_span().start, d.severity));
    let ok = !diagnostics.iter().any(|d| d.is_error());
    Compiled {
        domain: ok.then_some(lx.domain),
        diagnostics,
    }
}

/// The value type of an object of type `t`; [`Ty::Error`] for a type that failed to resolve
/// (recorded as `usize::MAX`).
pub(crate) fn object_ty(t: TypeId) -> Ty {
    if t == usize::MAX {
        Ty::Error
    } else {
        Ty::Obj(TypeSet::one(t))
    }
}

/// `1 argument`, `2 arguments`.
pub(crate) fn plural(n: usize, word: &str) -> String {
    format!("{n} {word}{}", if n == 1 { "" } else { "s" })
}

/// What kind of body is being lowered: decides what is allowed in it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum BodyKind {
    /// Constants and bounds: no objects, no state.
    Const,
    /// Functions, classifiers, guards: deterministic.
    Pure,
    /// Controller effects: may draw noise.
    Effect,
    /// Samplers: may draw; assign parameters and locals only.
    Sampler,
    /// Task initial state: may draw; assigns features.
    Init,
    /// Task goal: may draw; `achieve` goal atoms.
    Goal,
}

impl BodyKind {
    fn random_ok(self) -> bool {
        !matches!(self, BodyKind::Const | BodyKind::Pure)
    }
}

/// A variable in scope.
#[derive(Clone, Debug)]
pub(crate) struct Var {
    name: String,
    slot: Slot,
    ty: Ty,
    span: Span,
    /// Samplers may assign parameters; other variables are immutable except `let`s there.
    assignable: bool,
}

/// Per-body state: scopes and slot allocation.
pub(crate) struct Body {
    kind: BodyKind,
    vars: Vec<Var>,
    next: Slot,
    max: Slot,
}

impl Body {
    fn new(kind: BodyKind) -> Self {
        Body {
            kind,
            vars: Vec::new(),
            next: 0,
            max: 0,
        }
    }
    fn bind(&mut self, name: &str, ty: Ty, span: Span, assignable: bool) -> Slot {
        let slot = self.next;
        self.next += 1;
        self.max = self.max.max(self.next);
        self.vars.push(Var {
            name: name.to_string(),
            slot,
            ty,
            span,
            assignable,
        });
        slot
    }
    fn lookup(&self, name: &str) -> Option<&Var> {
        self.vars.iter().rev().find(|v| v.name == name)
    }
    /// Opens a scope; pass the mark to [`Body::close`].
    fn mark(&self) -> usize {
        self.vars.len()
    }
    /// Closes a scope. Slots are not reused, so a `let` inside a loop keeps its own slot.
    fn close(&mut self, mark: usize) {
        self.vars.truncate(mark);
    }
}

/// A name as written, as PDDL writes it, and where: for [`Lowerer::check_pddl_names`].
type PddlName = (String, String, Span);

/// A node of the call graph: `(0, function)` or `(1, predicate)`.
type CallNode = (u8, usize);

/// A callable name.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Callee {
    Function(FnId),
    Predicate(PredId),
    Native(NativeId),
}

pub(crate) struct Lowerer<'n> {
    natives: &'n Natives,
    pub(crate) domain: Domain,
    pub(crate) diags: Vec<Diagnostic>,
    /// Object types by name, with where they are declared.
    types: HashMap<String, (TypeId, Span)>,
    consts: HashMap<String, (usize, Span)>,
    callables: HashMap<String, (Callee, Span)>,
    /// Declared native signatures, for checking calls.
    native_sigs: Vec<(Vec<Ty>, Ty)>,
    /// Edges of the call graph, for rejecting recursion.
    calls: HashMap<CallNode, Vec<(CallNode, Span)>>,
    current: Option<(u8, usize)>,
    /// Uses, for the unused-item warnings.
    feature_used: HashMap<(TypeId, String), bool>,
    callee_used: HashMap<String, bool>,
    controller_spans: HashMap<String, Span>,
    operator_spans: HashMap<String, Span>,
    tasks_seen: bool,
}

impl<'n> Lowerer<'n> {
    fn new(natives: &'n Natives) -> Self {
        Lowerer {
            natives,
            domain: Domain {
                name: String::new(),
                types: Vec::new(),
                constants: Vec::new(),
                functions: Vec::new(),
                natives: Vec::new(),
                predicates: Vec::new(),
                controllers: Vec::new(),
                operators: Vec::new(),
                tasks: TaskGen::default(),
                plan: PlanSettings::default(),
                learn: Default::default(),
                render: RenderHints::default(),
            },
            diags: Vec::new(),
            types: HashMap::new(),
            consts: HashMap::new(),
            callables: HashMap::new(),
            native_sigs: Vec::new(),
            calls: HashMap::new(),
            current: None,
            feature_used: HashMap::new(),
            callee_used: HashMap::new(),
            controller_spans: HashMap::new(),
            operator_spans: HashMap::new(),
            tasks_seen: false,
        }
    }

    pub(crate) fn error(
        &mut self,
        code: &'static str,
        msg: impl Into<String>,
        span: Span,
        label: impl Into<String>,
    ) -> &mut Diagnostic {
        self.diags.push(Diagnostic::error(code, msg, span, label));
        self.diags.last_mut().expect("just pushed")
    }

    /// Resolves a predicate named in an atom or `achieve`, marking it used; reports an unknown
    /// name with the nearest candidate (among goal predicates only, when `goal_only`).
    pub(crate) fn predicate_named(
        &mut self,
        name: &ast::Ident,
        goal_only: bool,
    ) -> Option<(PredId, Span)> {
        if let Some(&(Callee::Predicate(p), decl)) = self.callables.get(&name.name) {
            self.callee_used.insert(name.name.clone(), true);
            return Some((p, decl));
        }
        let preds: Vec<String> = self
            .domain
            .predicates
            .iter()
            .filter(|p| !goal_only || p.role == ast::Role::Goal)
            .map(|p| p.name.clone())
            .collect();
        let help = did_you_mean(&name.name, preds.iter().map(|s| s.as_str()));
        let d = self.error(
            codes::UNKNOWN_PREDICATE,
            format!("unknown predicate `{}`", name.name),
            name.span,
            "not a declared predicate",
        );
        d.help = help;
        None
    }

    pub(crate) fn show(&self, ty: &Ty) -> String {
        let names = self.domain.type_names();
        TyDisplay { ty, names: &names }.to_string()
    }

    fn spec(&mut self, spec: &ast::Spec) {
        self.domain.name = spec.domain.name.clone();
        self.declare(spec);
        for item in &spec.items {
            match item {
                ast::Item::Fn(f) => self.fn_body(f),
                ast::Item::Pred(p) => self.pred_body(p),
                _ => {}
            }
        }
        for item in &spec.items {
            match item {
                ast::Item::Controller(c) => self.controller(c),
                ast::Item::Tasks(t) => self.tasks(t),
                ast::Item::Settings(s) => self.settings(s),
                _ => {}
            }
        }
        if !spec.items.iter().any(|i| matches!(i, ast::Item::Tasks(_))) {
            let span = spec.domain.span;
            self.diags.push(
                Diagnostic::warning(codes::MISSING_DIST, "the spec has no `tasks` section", span, "this domain")
                    .with_help("add `tasks { train { ... } test { ... } init { ... } goal { ... } }` to generate tasks"),
            );
        }
        self.check_recursion();
        self.check_pddl_names(spec);
        self.unused(spec);
    }

    /// Resolves a written type.
    pub(crate) fn ty(&mut self, t: &ast::TypeExpr) -> Ty {
        match &t.kind {
            ast::TypeExprKind::Vec(n) => Ty::Vec(*n),
            ast::TypeExprKind::Cloud(n) => Ty::Cloud(*n),
            ast::TypeExprKind::List(e) => Ty::List(Box::new(self.ty(e))),
            ast::TypeExprKind::Named(names) => {
                if names.len() == 1 {
                    match names[0].name.as_str() {
                        "real" => return Ty::Real,
                        "bool" => return Ty::Bool,
                        "pose2" => return Ty::Pose2,
                        "pose3" => return Ty::Pose3,
                        _ => {}
                    }
                }
                match self.type_set(names) {
                    Some(s) => Ty::Obj(s),
                    None => Ty::Error,
                }
            }
        }
    }

    /// Resolves a union of object type names.
    pub(crate) fn type_set(&mut self, names: &[ast::Ident]) -> Option<TypeSet> {
        let mut set = TypeSet::default();
        let mut ok = true;
        for n in names {
            match self.types.get(&n.name) {
                Some(&(t, _)) => set = set.union(TypeSet::one(t)),
                None => {
                    ok = false;
                    let mut cands: Vec<&str> = self.types.keys().map(|s| s.as_str()).collect();
                    if names.len() == 1 {
                        cands.extend(["real", "bool", "pose2", "pose3"]);
                    }
                    let help = did_you_mean(&n.name, cands);
                    let d = self.error(
                        codes::UNKNOWN_TYPE,
                        format!("unknown type `{}`", n.name),
                        n.span,
                        "not a declared type",
                    );
                    if let Some(h) = help {
                        d.help = Some(h);
                    }
                }
            }
        }
        ok.then_some(set)
    }

    /// Resolves a predicate or controller argument type: exactly one object type.
    pub(crate) fn single_type(&mut self, p: &ast::Param) -> Option<TypeId> {
        match self.ty(&p.ty) {
            Ty::Obj(s) => match s.single() {
                Some(t) => Some(t),
                None => {
                    self.error(
                        codes::SIGNATURE,
                        "arguments of predicates and controllers take one object type",
                        p.ty.span,
                        "a union of types",
                    )
                    .help = Some("split the predicate or controller per type".into());
                    None
                }
            },
            Ty::Error => None,
            other => {
                let shown = self.show(&other);
                self.error(codes::SIGNATURE, format!("`{}` must be an object, not `{shown}`", p.name.name), p.ty.span, "not an object type")
                    .help = Some("predicate and controller arguments are objects; continuous values are controller `params`".into());
                None
            }
        }
    }

    /// PDDL is case-insensitive and reserves some words: names that collide there are errors.
    fn check_pddl_names(&mut self, spec: &ast::Spec) {
        // Words of the PDDL syntax itself (types `object` and `number` are renamed, not rejected).
        const KEYWORDS: &[&str] = &[
            "define", "domain", "problem", "and", "or", "not", "imply", "forall", "exists", "when",
            "either",
        ];
        let mut kinds: [(&str, Vec<PddlName>); 3] = [
            ("type", Vec::new()),
            ("predicate", Vec::new()),
            ("operator", Vec::new()),
        ];
        for item in &spec.items {
            match item {
                ast::Item::Type(t) => kinds[0].1.push((
                    t.name.name.clone(),
                    crate::pddl::type_name(&t.name.name),
                    t.name.span,
                )),
                ast::Item::Pred(p) => {
                    kinds[1]
                        .1
                        .push((p.name.name.clone(), p.name.name.clone(), p.name.span))
                }
                ast::Item::Controller(c) => {
                    for op in &c.oracles {
                        let n = op.name.as_ref().unwrap_or(&c.name);
                        kinds[2].1.push((n.name.clone(), n.name.clone(), n.span));
                    }
                }
                _ => {}
            }
        }
        // Objects are named `{type}{index}`: a type name that starts and ends with a letter makes
        // those names unique (types `a` and `a1` would both give `a10`) and valid in PDDL.
        for (name, _, span) in &kinds[0].1 {
            let letter = |c: Option<char>| c.is_some_and(|c| c.is_ascii_alphabetic());
            if !letter(name.chars().next()) || !letter(name.chars().last()) {
                self.error(
                    codes::PDDL_NAME,
                    format!("type name `{name}` must start and end with a letter"),
                    *span,
                    "objects are named `{type}{index}`",
                )
                .help = Some(format!(
                    "with a trailing digit or `_`, `{name}` objects could share names with another type's; rename it"
                ));
            }
        }
        for (kind, names) in kinds {
            let mut seen: HashMap<String, (String, Span)> = HashMap::new();
            for (name, pddl, span) in names {
                let lower = pddl.to_lowercase();
                let article = if kind == "operator" { "an" } else { "a" };
                if KEYWORDS.contains(&lower.as_str()) {
                    self.error(
                        codes::PDDL_NAME,
                        format!("`{name}` is a PDDL keyword and cannot name {article} {kind}"),
                        span,
                        "reserved in PDDL",
                    )
                    .help = Some("rename it".into());
                } else if let Some((other, first)) = seen.get(&lower) {
                    // The same name twice is a `duplicate_definition`, reported already.
                    if *other != name {
                        let d = Diagnostic::error(
                            codes::PDDL_NAME,
                            format!("{kind} `{name}` and `{other}` are the same name in PDDL (`{pddl}`)"),
                            span,
                            "collides in PDDL",
                        )
                        .with_label(*first, "with this one")
                        .with_help("PDDL ignores case (and writes a type `object` as `object_type`); rename one of them");
                        self.diags.push(d);
                    }
                } else {
                    seen.insert(lower, (name, span));
                }
            }
        }
    }

    fn check_recursion(&mut self) {
        // Depth-first search for a cycle through each node.
        // In declaration order (functions, then predicates), not the map's: which cycle is
        // reported, and where, must not change from run to run.
        let mut nodes: Vec<(u8, usize)> = self.calls.keys().copied().collect();
        nodes.sort_unstable();
        let mut state: HashMap<(u8, usize), u8> = HashMap::new();
        let mut reported = false;
        for n in nodes {
            if reported {
                break;
            }
            let mut stack = vec![(n, 0usize)];
            while let Some(&mut (node, ref mut i)) = stack.last_mut() {
                state.entry(node).or_insert(1);
                let edges = self.calls.get(&node).cloned().unwrap_or_default();
                if *i < edges.len() {
                    let (next, span) = edges[*i];
                    *i += 1;
                    match state.get(&next) {
                        Some(1) => {
                            let name = self.node_name(next);
                            self.error(
                                codes::RECURSION,
                                format!("`{name}` calls itself"),
                                span,
                                "this call closes a cycle",
                            )
                            .help = Some(
                                "functions and predicates cannot recurse; use a quantifier instead"
                                    .into(),
                            );
                            reported = true;
                            break;
                        }
                        Some(_) => {}
                        None => stack.push((next, 0)),
                    }
                } else {
                    state.insert(node, 2);
                    stack.pop();
                }
            }
        }
    }

    fn node_name(&self, n: (u8, usize)) -> String {
        match n.0 {
            0 => self.domain.functions[n.1].name.clone(),
            _ => self.domain.predicates[n.1].name.clone(),
        }
    }

    fn unused(&mut self, spec: &ast::Spec) {
        for item in &spec.items {
            match item {
                ast::Item::Type(t) => {
                    let Some(&(tid, _)) = self.types.get(&t.name.name) else {
                        continue;
                    };
                    for f in &t.features {
                        if !self
                            .feature_used
                            .get(&(tid, f.name.name.clone()))
                            .copied()
                            .unwrap_or(false)
                        {
                            self.diags.push(
                                Diagnostic::warning(
                                    codes::UNUSED_FEATURE,
                                    format!(
                                        "feature `{}.{}` is never read or written",
                                        t.name.name, f.name.name
                                    ),
                                    f.name.span,
                                    "always 0",
                                )
                                .with_help("draw it in `init`, use it, or remove it"),
                            );
                        }
                    }
                }
                ast::Item::Fn(f) => self.warn_unused(&f.name, "function"),
                ast::Item::Pred(p) if p.role == ast::Role::Oracle || p.role == ast::Role::Goal => {
                    self.warn_unused(
                        &p.name,
                        if p.role == ast::Role::Goal {
                            "goal predicate"
                        } else {
                            "oracle predicate"
                        },
                    )
                }
                _ => {}
            }
        }
    }

    fn warn_unused(&mut self, name: &ast::Ident, what: &str) {
        // A duplicate was reported already; only the declaration that counts can be unused.
        let registered = self
            .callables
            .get(&name.name)
            .is_some_and(|&(_, s)| s == name.span);
        if registered && !self.callee_used.get(&name.name).copied().unwrap_or(false) {
            let code = if what == "function" {
                codes::UNUSED_FUNCTION
            } else {
                codes::UNUSED_PREDICATE
            };
            let help = match what {
                "oracle predicate" => "name it in an oracle operator, or drop it",
                "goal predicate" => "`achieve` it in the tasks' goal block, or drop it",
                _ => "call it, or remove it",
            };
            self.diags.push(
                Diagnostic::warning(
                    code,
                    format!("{what} `{}` is never used", name.name),
                    name.span,
                    "unused",
                )
                .with_help(help),
            );
        }
    }

    /// Evaluates a constant expression (constants, bounds, numbers).
    pub(crate) fn const_value(&mut self, e: &ast::Expr) -> Option<Value> {
        let mut body = Body::new(BodyKind::Const);
        let errors_before = self.diags.iter().filter(|d| d.is_error()).count();
        let (lowered, _) = self.expr(e, &mut body);
        if self.diags.iter().filter(|d| d.is_error()).count() > errors_before {
            return None;
        }
        let dummy = crate::state::State::zeroed(std::sync::Arc::new(crate::state::Objects::new(
            &self.domain,
            &[],
        )));
        let mut m = crate::eval::Machine::new(&self.domain);
        let base = m.push_frame([], body.max);
        match m.expr(&lowered, base, &dummy, &mut None) {
            Ok(v) => Some(v),
            Err(err) => {
                self.error(
                    codes::NOT_CONSTANT,
                    format!("cannot evaluate this constant: {}", err.message),
                    e.span,
                    "here",
                );
                None
            }
        }
    }
}
