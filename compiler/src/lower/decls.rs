//! Declarations: types, constants, functions, natives, predicates, controllers with their
//! oracle operators, tasks and settings.

use super::{Body, BodyKind, Callee, Lowerer, codes};
use crate::builtins::{Builtin, TYPE_FORMS};
use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::ir::*;
use crate::types::{FeatureKind, Ty, TypeSet};
use crate::value::Value;
use ivntr_grammar::ast::{self, Role, Span};
use std::collections::HashMap;

/// Names the language reserves for builtin types.
const BUILTIN_TYPES: &[&str] = &[
    "real", "bool", "id", "pose2", "pose3", "vec", "cloud", "list",
];

impl Lowerer<'_> {
    /// A settings block's entries, each key once: a repeated key is reported, its later entries
    /// skipped.
    pub(super) fn unique_entries<'s>(&mut self, s: &'s ast::Settings) -> Vec<&'s ast::Setting> {
        let mut seen: HashMap<&str, Span> = HashMap::new();
        let mut out = Vec::new();
        for e in &s.entries {
            match seen.get(e.key.name.as_str()) {
                Some(&first) => self.duplicate("setting", &e.key, first),
                None => {
                    seen.insert(&e.key.name, e.key.span);
                    out.push(e);
                }
            }
        }
        out
    }

    /// An unknown key of a `kind` block: the nearest known one, else the list of them.
    pub(super) fn unknown_setting(&mut self, kind: &str, key: &ast::Ident, keys: &[&str]) {
        let help = did_you_mean(&key.name, keys.iter().copied());
        let d = self.error(
            codes::SETTING,
            format!("unknown {kind} setting `{}`", key.name),
            key.span,
            "unknown",
        );
        d.help = help.or(Some(format!("{kind} settings: {}", keys.join(", "))));
    }

    pub(super) fn duplicate(&mut self, what: &str, name: &ast::Ident, first: Span) {
        self.diags.push(
            Diagnostic::error(
                codes::DUPLICATE,
                format!("{what} `{}` is defined twice", name.name),
                name.span,
                "redefined here",
            )
            .with_label(first, "first defined here"),
        );
    }

    pub(super) fn declare(&mut self, spec: &ast::Spec) {
        // Types first: everything else refers to them.
        for item in &spec.items {
            let ast::Item::Type(t) = item else { continue };
            if BUILTIN_TYPES.contains(&t.name.name.as_str()) {
                self.error(
                    codes::DUPLICATE,
                    format!("`{}` is a builtin type", t.name.name),
                    t.name.span,
                    "reserved name",
                );
                continue;
            }
            if let Some(&(_, first)) = self.types.get(&t.name.name) {
                self.duplicate("type", &t.name, first);
                continue;
            }
            if self.domain.types.len() >= TypeSet::MAX_TYPES {
                self.error(
                    codes::DUPLICATE,
                    format!("at most {} object types", TypeSet::MAX_TYPES),
                    t.name.span,
                    "one too many",
                );
                continue;
            }
            let id = self.domain.types.len();
            self.types.insert(t.name.name.clone(), (id, t.name.span));
            self.domain.types.push(ObjectType {
                name: t.name.name.clone(),
                features: Vec::new(),
                width: 0,
            });
        }
        for item in &spec.items {
            let ast::Item::Type(t) = item else { continue };
            let Some(&(id, span)) = self.types.get(&t.name.name) else {
                continue;
            };
            if span != t.name.span {
                continue; // the duplicate
            }
            let mut seen: HashMap<String, Span> = HashMap::new();
            let mut width = 0;
            let mut features = Vec::new();
            for f in &t.features {
                if let Some(&first) = seen.get(&f.name.name) {
                    self.duplicate("feature", &f.name, first);
                    continue;
                }
                seen.insert(f.name.name.clone(), f.name.span);
                // `id` is a feature kind, not a value type: it reads as a `real`.
                let is_id = matches!(&f.ty.kind, ast::TypeExprKind::Named(n)
                    if n.len() == 1 && n[0].name == "id");
                let ty = if is_id { Ty::Real } else { self.ty(&f.ty) };
                let kind = match ty {
                    Ty::Real if is_id => FeatureKind::Id,
                    Ty::Real => FeatureKind::Real,
                    Ty::Vec(n) if n > 0 => FeatureKind::Vec(n),
                    Ty::Pose2 => FeatureKind::Pose2,
                    Ty::Pose3 => FeatureKind::Pose3,
                    Ty::Cloud(n) if n > 0 => FeatureKind::Cloud(n),
                    Ty::Error => continue,
                    other => {
                        let shown = self.show(&other);
                        self.error(
                            codes::TYPE_MISMATCH,
                            format!("a feature cannot be of type `{shown}`"),
                            f.ty.span,
                            "not a feature kind",
                        )
                        .help = Some(
                            "features are `real`, `id`, `vec[N]`, `pose2`, `pose3` or `cloud[N]` (N ≥ 1)"
                                .into(),
                        );
                        continue;
                    }
                };
                if width + kind.width() > 1 << 20 {
                    self.error(
                        codes::TYPE_MISMATCH,
                        "the object's features exceed 2^20 floats",
                        f.ty.span,
                        "too large",
                    );
                    continue;
                }
                features.push(Feature {
                    name: f.name.name.clone(),
                    kind,
                    offset: width,
                    span: f.name.span,
                    observed: f.unobserved.is_none(),
                });
                width += kind.width();
            }
            self.domain.types[id].features = features;
            self.domain.types[id].width = width;
        }

        // Callables: functions, natives and predicates share one namespace with the builtins.
        for item in &spec.items {
            match item {
                ast::Item::Fn(f) => {
                    let params = f.params.iter().map(|p| self.ty(&p.ty)).collect();
                    let ret = self.ty(&f.ret);
                    if self.claim(&f.name) {
                        let id = self.domain.functions.len();
                        self.callables
                            .insert(f.name.name.clone(), (Callee::Function(id), f.name.span));
                        self.domain.functions.push(Function {
                            name: f.name.name.clone(),
                            params,
                            ret,
                            slots: 0,
                            body: None,
                        });
                    }
                }
                ast::Item::Native(n) => self.declare_native(n),
                ast::Item::Pred(p) => {
                    let params: Vec<_> = p
                        .params
                        .iter()
                        .map(|a| (a.name.name.clone(), self.single_type(a)))
                        .collect();
                    if self.claim(&p.name) {
                        let id = self.domain.predicates.len();
                        self.callables
                            .insert(p.name.name.clone(), (Callee::Predicate(id), p.name.span));
                        self.domain.predicates.push(Predicate {
                            name: p.name.name.clone(),
                            role: p.role,
                            params: params
                                .into_iter()
                                .map(|(n, t)| (n, t.unwrap_or(usize::MAX)))
                                .collect(),
                            slots: 0,
                            body: Expr {
                                kind: ExprKind::Const(Value::Bool(false)),
                                span: p.name.span,
                            },
                        });
                    }
                }
                _ => {}
            }
        }

        // Constants in order: each may use the ones before it.
        for item in &spec.items {
            let ast::Item::Const(c) = item else { continue };
            if let Some(&(_, first)) = self.consts.get(&c.name.name) {
                self.duplicate("constant", &c.name, first);
                continue;
            }
            if c.name.name == "pi" {
                self.error(
                    codes::DUPLICATE,
                    "`pi` is a builtin constant",
                    c.name.span,
                    "reserved name",
                );
                continue;
            }
            let value = self.const_value(&c.value).unwrap_or(Value::Num(f64::NAN));
            self.consts.insert(
                c.name.name.clone(),
                (self.domain.constants.len(), c.name.span),
            );
            self.domain.constants.push((c.name.name.clone(), value));
        }
    }

    /// Reserves a callable name; false (with a diagnostic) when it is taken.
    fn claim(&mut self, name: &ast::Ident) -> bool {
        if Builtin::by_name(&name.name).is_some() || TYPE_FORMS.contains(&name.name.as_str()) {
            self.error(
                codes::DUPLICATE,
                format!("`{}` is a builtin function", name.name),
                name.span,
                "reserved name",
            )
            .help = Some("choose another name".into());
            return false;
        }
        if let Some(&(_, first)) = self.callables.get(&name.name) {
            self.duplicate("name", name, first);
            return false;
        }
        true
    }

    fn declare_native(&mut self, n: &ast::NativeDecl) {
        let params: Vec<Ty> = n.params.iter().map(|p| self.ty(&p.ty)).collect();
        let ret = self.ty(&n.ret);
        if !self.claim(&n.name) {
            return;
        }
        let Some((_, spec)) = self.natives.get(&n.name.name) else {
            let help = did_you_mean(&n.name.name, self.natives.iter().map(|s| s.name));
            let registered: Vec<&str> = self.natives.iter().map(|s| s.name).collect();
            let d = self.error(
                codes::NATIVE,
                format!("no native `{}` is registered", n.name.name),
                n.name.span,
                "unknown native",
            );
            d.help = Some(help.unwrap_or_else(|| {
                if registered.is_empty() {
                    "this host registers no natives".into()
                } else {
                    format!("registered natives: {}", registered.join(", "))
                }
            }));
            return;
        };
        let (want_params, want_ret) = (spec.params.clone(), spec.ret.clone());
        let func = spec.func;
        if params != want_params || ret != want_ret {
            let sig = |ps: &[Ty], r: &Ty, me: &Self| {
                let ps: Vec<String> = ps.iter().map(|p| me.show(p)).collect();
                format!("({}) -> {}", ps.join(", "), me.show(r))
            };
            let want = sig(&want_params, &want_ret, self);
            let got = sig(&params, &ret, self);
            self.error(
                codes::NATIVE,
                format!("native `{}` is registered as `{want}`", n.name.name),
                n.span,
                format!("declared as `{got}`"),
            );
            // Still bind the declared signature, so calls do not cascade into more errors.
            self.native_sigs.push((params, ret));
            let id = self.domain.natives.len();
            self.callables
                .insert(n.name.name.clone(), (Callee::Native(id), n.name.span));
            self.domain.natives.push(NativeRef {
                name: n.name.name.clone(),
                func,
            });
            return;
        }
        let id = self.domain.natives.len();
        self.callables
            .insert(n.name.name.clone(), (Callee::Native(id), n.name.span));
        self.native_sigs.push((params, ret));
        self.domain.natives.push(NativeRef {
            name: n.name.name.clone(),
            func,
        });
    }

    /// Binds parameters, whose types `declare` resolved, as the first slots of a body.
    fn bind_params(&mut self, params: &[ast::Param], types: Vec<Ty>, body: &mut Body) {
        let mut seen: HashMap<String, Span> = HashMap::new();
        for (p, ty) in params.iter().zip(types) {
            if let Some(&first) = seen.get(&p.name.name) {
                self.duplicate("parameter", &p.name, first);
            }
            seen.insert(p.name.name.clone(), p.name.span);
            body.bind(&p.name.name, ty, p.name.span, false);
        }
    }

    pub(super) fn fn_body(&mut self, f: &ast::FnDecl) {
        let Some(&(Callee::Function(id), span)) = self.callables.get(&f.name.name) else {
            return;
        };
        if span != f.name.span {
            return;
        }
        self.current = Some((0, id));
        let mut body = Body::new(BodyKind::Pure);
        let types = self.domain.functions[id].params.clone();
        self.bind_params(&f.params, types, &mut body);
        let (e, ty) = self.expr(&f.body, &mut body);
        let ret = self.domain.functions[id].ret.clone();
        if !ty.fits(&ret) {
            let (want, got) = (self.show(&ret), self.show(&ty));
            self.diags.push(
                Diagnostic::error(
                    codes::TYPE_MISMATCH,
                    format!("`{}` returns `{want}` but its body is `{got}`", f.name.name),
                    f.body.span,
                    format!("this is `{got}`"),
                )
                .with_label(f.ret.span, "declared here"),
            );
        }
        self.domain.functions[id].body = Some(e);
        self.domain.functions[id].slots = body.max;
        self.current = None;
    }

    pub(super) fn pred_body(&mut self, p: &ast::PredDecl) {
        let Some(&(Callee::Predicate(id), span)) = self.callables.get(&p.name.name) else {
            return;
        };
        if span != p.name.span {
            return;
        }
        self.current = Some((1, id));
        let mut body = Body::new(BodyKind::Pure);
        let types = self.domain.predicates[id]
            .params
            .iter()
            .map(|(_, t)| super::object_ty(*t))
            .collect();
        self.bind_params(&p.params, types, &mut body);
        let (e, ty) = self.expr(&p.body, &mut body);
        if !ty.is_bool() {
            let got = self.show(&ty);
            self.error(
                codes::NON_BOOLEAN,
                format!(
                    "the classifier of `{}` must be boolean, not `{got}`",
                    p.name.name
                ),
                p.body.span,
                format!("this is `{got}`"),
            )
            .help = Some("compare it, e.g. `x > 0.5`".into());
        }
        self.domain.predicates[id].body = e;
        self.domain.predicates[id].slots = body.max;
        self.current = None;
    }

    pub(super) fn controller(&mut self, c: &ast::Controller) {
        if let Some(&first) = self.controller_spans.get(&c.name.name) {
            self.duplicate("controller", &c.name, first);
            return;
        }
        self.controller_spans
            .insert(c.name.name.clone(), c.name.span);
        let mut body = Body::new(BodyKind::Pure);
        let mut args = Vec::new();
        let mut seen: HashMap<String, Span> = HashMap::new();
        for a in &c.args {
            if let Some(&first) = seen.get(&a.name.name) {
                self.duplicate("argument", &a.name, first);
            }
            seen.insert(a.name.name.clone(), a.name.span);
            let t = self.single_type(a);
            let ty = t.map(|t| Ty::Obj(TypeSet::one(t))).unwrap_or(Ty::Error);
            body.bind(&a.name.name, ty, a.name.span, false);
            args.push((a.name.name.clone(), t.unwrap_or(usize::MAX)));
        }
        let mut params = Vec::new();
        for b in &c.bounds {
            if let Some(&first) = seen.get(&b.name.name) {
                self.duplicate("parameter", &b.name, first);
            }
            seen.insert(b.name.name.clone(), b.name.span);
            let lo = self.const_value(&b.lo).map(|v| v.num());
            let hi = self.const_value(&b.hi).map(|v| v.num());
            let (lo, hi) = match (lo, hi) {
                (Some(lo), Some(hi)) => (lo, hi),
                _ => (0.0, 1.0),
            };
            if !(lo.is_finite() && hi.is_finite()) {
                self.error(
                    codes::BOUNDS,
                    format!("the bounds of `{}` are not finite", b.name.name),
                    b.span,
                    format!("[{lo}, {hi}]"),
                );
            } else if lo > hi {
                self.error(
                    codes::BOUNDS,
                    format!("the bounds of `{}` are inverted", b.name.name),
                    b.span,
                    format!("{lo} > {hi}"),
                )
                .help = Some(format!("write `{} in [{hi}, {lo}]`", b.name.name));
            } else if lo == hi {
                self.error(
                    codes::BOUNDS,
                    format!("the box of `{}` is empty: [{lo}, {hi}]", b.name.name),
                    b.span,
                    "zero width",
                )
                .help = Some(
                    "a parameter that cannot vary is a constant; remove it from `params`".into(),
                );
            }
            body.bind(&b.name.name, Ty::Real, b.name.span, false);
            params.push(ParamBound {
                name: b.name.name.clone(),
                lo,
                hi,
            });
        }
        let constraints = c
            .constraints
            .iter()
            .flat_map(|k| self.linear_constraint(k, &params))
            .collect();
        let guard = c.guard.as_ref().map(|g| {
            let (e, ty) = self.expr(g, &mut body);
            if !ty.is_bool() {
                let got = self.show(&ty);
                self.error(
                    codes::TYPE_MISMATCH,
                    format!("the guard must be boolean, not `{got}`"),
                    g.span,
                    format!("this is `{got}`"),
                );
            }
            e
        });
        body.kind = BodyKind::Effect;
        let mut effects = Vec::new();
        let mut assigned: HashMap<(usize, usize), Span> = HashMap::new();
        let mut lets = Vec::new();
        let mut pending = c.effect_lets.iter().peekable();
        for (i, a) in c.effects.iter().enumerate() {
            while let Some(l) = pending.next_if(|l| l.after <= i) {
                let (v, vt) = self.expr(&l.value, &mut body);
                lets.push((body.bind(&l.name.name, vt, l.name.span, false), v));
            }
            let (value, vty) = self.expr(&a.value, &mut body);
            let Some(field) = &a.target.field else {
                self.error(
                    codes::MISPLACED,
                    "effects assign features: write `object.feature = ...`",
                    a.target.span,
                    "not a feature",
                )
                .help = Some("controller parameters are inputs; they cannot be assigned".into());
                continue;
            };
            let Some(arg) = c
                .args
                .iter()
                .position(|p| p.name.name == a.target.base.name)
            else {
                let help = did_you_mean(
                    &a.target.base.name,
                    c.args.iter().map(|p| p.name.name.as_str()),
                );
                let d = self.error(
                    codes::UNKNOWN_NAME,
                    format!(
                        "`{}` is not an argument of `{}`",
                        a.target.base.name, c.name.name
                    ),
                    a.target.base.span,
                    "not an argument",
                );
                d.help = help;
                continue;
            };
            let t = args[arg].1;
            if t == usize::MAX {
                continue; // its type already failed to resolve
            }
            let ty = &self.domain.types[t];
            let Some(feat) = ty.feature(&field.name).cloned() else {
                let help = did_you_mean(&field.name, ty.features.iter().map(|f| f.name.as_str()));
                let tname = ty.name.clone();
                let d = self.error(
                    codes::EFFECT_TARGET,
                    format!(
                        "effect on undeclared feature `{}` of type `{tname}`",
                        field.name
                    ),
                    field.span,
                    "no such feature",
                );
                d.help = help.or(Some(format!("declare it in `type {tname} {{ ... }}`")));
                continue;
            };
            self.feature_used.insert((t, feat.name.clone()), true);
            if let Some(&first) = assigned.get(&(arg, feat.offset)) {
                self.diags.push(
                    Diagnostic::error(
                        codes::DUPLICATE,
                        format!("`{}.{}` is assigned twice", a.target.base.name, field.name),
                        a.target.span,
                        "assigned again",
                    )
                    .with_label(first, "first assigned here")
                    .with_help("effects are simultaneous; assign each feature once"),
                );
            }
            assigned.insert((arg, feat.offset), a.target.span);
            if !vty.fits(&feat.kind.ty()) {
                let (want, got) = (self.show(&feat.kind.ty()), self.show(&vty));
                self.error(
                    codes::TYPE_MISMATCH,
                    format!(
                        "`{}.{}` is `{want}`, the value is `{got}`",
                        a.target.base.name, field.name
                    ),
                    a.value.span,
                    format!("this is `{got}`"),
                );
            }
            effects.push(Effect {
                arg,
                offset: feat.offset,
                kind: feat.kind,
                value,
            });
        }
        // Bindings after the last assignment are still evaluated (they may draw), in order.
        for l in pending {
            let (v, vt) = self.expr(&l.value, &mut body);
            lets.push((body.bind(&l.name.name, vt, l.name.span, false), v));
        }
        let id = self.domain.controllers.len();
        self.domain.controllers.push(Controller {
            name: c.name.name.clone(),
            args: args.clone(),
            params: params.clone(),
            constraints,
            guard,
            lets,
            effects,
            slots: body.max,
        });
        for op in &c.oracles {
            self.operator(op, c, id, &args, &params);
        }
    }

    /// Lowers `lhs <= rhs`, `lhs >= rhs` or `lhs == rhs` (two constraints) over the parameters.
    fn linear_constraint(&mut self, e: &ast::Expr, params: &[ParamBound]) -> Vec<LinearConstraint> {
        let ast::ExprKind::Binary(op, lhs, rhs) = &e.kind else {
            self.error(
                codes::NONLINEAR,
                "a constraint compares two linear expressions",
                e.span,
                "not a comparison",
            )
            .help = Some("write e.g. `constraint x + y <= 1`".into());
            return Vec::new();
        };
        let (Some(l), Some(r)) = (self.linear(lhs, params), self.linear(rhs, params)) else {
            return Vec::new();
        };
        // l - r (op) 0, i.e. coeffs · p + c (op) 0.
        let coeffs: Vec<f64> = l.0.iter().zip(&r.0).map(|(a, b)| a - b).collect();
        let c = l.1 - r.1;
        if !c.is_finite() || coeffs.iter().any(|a| !a.is_finite()) {
            self.error(
                codes::NONLINEAR,
                "this constraint has a coefficient that is not finite",
                e.span,
                "division by zero or overflow",
            )
            .help = Some("constraints need finite coefficients and bounds".into());
            return Vec::new();
        }
        let le = LinearConstraint {
            coeffs: coeffs.clone(),
            rhs: -c,
        };
        let ge = LinearConstraint {
            coeffs: coeffs.iter().map(|a| -a).collect(),
            rhs: c,
        };
        match op {
            ast::BinOp::Le | ast::BinOp::Lt => vec![le],
            ast::BinOp::Ge | ast::BinOp::Gt => vec![ge],
            ast::BinOp::Eq => vec![le, ge],
            _ => {
                self.error(
                    codes::NONLINEAR,
                    "a constraint uses `<=`, `>=` or `==`",
                    e.span,
                    format!("`{}` is not a comparison", op.symbol()),
                );
                Vec::new()
            }
        }
    }

    /// `e` as `coeffs · params + constant`, or a diagnostic.
    fn linear(&mut self, e: &ast::Expr, params: &[ParamBound]) -> Option<(Vec<f64>, f64)> {
        let n = params.len();
        let mentions = |e: &ast::Expr| mentions_any(e, params);
        if !mentions(e) {
            let v = self.const_value(e)?;
            return Some((vec![0.0; n], v.num()));
        }
        use ast::{BinOp::*, ExprKind as K};
        match &e.kind {
            K::Var(id) => {
                let i = params.iter().position(|p| p.name == id.name)?;
                let mut c = vec![0.0; n];
                c[i] = 1.0;
                Some((c, 0.0))
            }
            K::Unary(ast::UnOp::Neg, a) => {
                let (c, k) = self.linear(a, params)?;
                Some((c.iter().map(|x| -x).collect(), -k))
            }
            K::Binary(op @ (Add | Sub), a, b) => {
                let (ca, ka) = self.linear(a, params)?;
                let (cb, kb) = self.linear(b, params)?;
                let s = if *op == Add { 1.0 } else { -1.0 };
                Some((
                    ca.iter().zip(&cb).map(|(x, y)| x + s * y).collect(),
                    ka + s * kb,
                ))
            }
            K::Binary(Mul, a, b) if !mentions(a) || !mentions(b) => {
                let (k, lin) = if mentions(a) { (b, a) } else { (a, b) };
                let k = self.const_value(k)?.num();
                let (c, c0) = self.linear(lin, params)?;
                Some((c.iter().map(|x| k * x).collect(), k * c0))
            }
            K::Binary(Div, a, b) if !mentions(b) => {
                let k = self.const_value(b)?.num();
                let (c, c0) = self.linear(a, params)?;
                Some((c.iter().map(|x| x / k).collect(), c0 / k))
            }
            _ => {
                self.error(
                    codes::NONLINEAR,
                    "this constraint is not linear in the parameters",
                    e.span,
                    "not linear",
                )
                .help = Some(
                    "constraints are `a·x + b·y + ... <= c` with constant coefficients".into(),
                );
                None
            }
        }
    }

    fn operator(
        &mut self,
        op: &ast::OracleOp,
        c: &ast::Controller,
        ctrl: CtrlId,
        args: &[(String, usize)],
        params: &[ParamBound],
    ) {
        let name = op
            .name
            .as_ref()
            .map(|n| n.name.clone())
            .unwrap_or_else(|| c.name.name.clone());
        let name_span = op.name.as_ref().map(|n| n.span).unwrap_or(c.name.span);
        if let Some(&first) = self.operator_spans.get(&name) {
            let ident = ast::Ident {
                name: name.clone(),
                span: name_span,
            };
            self.duplicate("operator", &ident, first);
            return;
        }
        self.operator_spans.insert(name.clone(), name_span);
        let mut vars: Vec<(String, usize)> = args.to_vec();
        let mut var_spans: Vec<Span> = c.args.iter().map(|a| a.name.span).collect();
        for p in &op.extra {
            if let Some(i) = vars.iter().position(|v| v.0 == p.name.name) {
                let first = var_spans[i];
                self.duplicate("variable", &p.name, first);
                continue;
            }
            let t = self.single_type(p).unwrap_or(usize::MAX);
            vars.push((p.name.name.clone(), t));
            var_spans.push(p.name.span);
        }
        let lifted = |lx: &mut Self, atoms: &[ast::Atom], effect: bool| -> Vec<LiftedAtom> {
            atoms
                .iter()
                .filter_map(|a| lx.lifted_atom(a, &vars, effect))
                .collect()
        };
        let pre = lifted(self, &op.pre, false);
        let mut distinct = Vec::new();
        for (a, b) in &op.distinct {
            let mut var = |x: &ast::Ident| match vars.iter().position(|v| v.0 == x.name) {
                Some(i) => Some(i),
                None => {
                    let help = did_you_mean(&x.name, vars.iter().map(|v| v.0.as_str()));
                    let d = self.error(
                        codes::UNBOUND,
                        format!("`{}` is not a variable of this operator", x.name),
                        x.span,
                        "unbound",
                    );
                    d.help = help;
                    None
                }
            };
            match (var(a), var(b)) {
                (Some(i), Some(j)) if i == j => {
                    self.error(
                        codes::UNBOUND,
                        format!("`{} != {}` can never hold", a.name, b.name),
                        a.span,
                        "the same variable twice",
                    )
                    .help = Some("compare two different variables".into());
                }
                (Some(i), Some(j)) => distinct.push((i.min(j), i.max(j))),
                _ => {}
            }
        }
        let add = lifted(self, &op.add, true);
        let del = lifted(self, &op.del, true);
        let sampler = match &op.sample {
            Some(s) => Some(self.sampler(s, &vars, params)),
            None if !params.is_empty() => {
                self.error(
                    codes::UNASSIGNED,
                    format!("operator `{name}` needs a `sample` block"),
                    op.span,
                    "no sampler",
                )
                .help = Some(format!(
                    "`{}` has parameters; add `sample {{ ... }}` assigning {}",
                    c.name.name,
                    params
                        .iter()
                        .map(|p| format!("`{}`", p.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                ));
                None
            }
            None => None,
        };
        self.domain.operators.push(Operator {
            name,
            controller: ctrl,
            vars,
            pre,
            distinct,
            add,
            del,
            sampler,
        });
    }

    fn lifted_atom(
        &mut self,
        a: &ast::Atom,
        vars: &[(String, usize)],
        effect: bool,
    ) -> Option<LiftedAtom> {
        let (p, decl) = self.predicate_named(&a.pred, false)?;
        let pred = self.domain.predicates[p].clone();
        if effect && pred.role == Role::Static {
            self.diags.push(
                Diagnostic::error(
                    codes::STATIC_EFFECT,
                    format!("`{}` is static; no operator can change it", pred.name),
                    a.span,
                    "in an effect",
                )
                .with_label(decl, "declared static here")
                .with_help("use it as a precondition, or declare it `given`"),
            );
        }
        if a.args.len() != pred.params.len() {
            self.diags.push(
                Diagnostic::error(
                    codes::ARITY,
                    format!(
                        "`{}` takes {}, got {}",
                        pred.name,
                        super::plural(pred.params.len(), "argument"),
                        a.args.len()
                    ),
                    a.span,
                    "wrong number of arguments",
                )
                .with_label(decl, "declared here"),
            );
            return None;
        }
        let mut args = Vec::new();
        for (arg, (pname, pty)) in a.args.iter().zip(&pred.params) {
            let Some(i) = vars.iter().position(|v| v.0 == arg.name) else {
                let help = did_you_mean(&arg.name, vars.iter().map(|v| v.0.as_str()));
                let d = self.error(
                    codes::UNBOUND,
                    format!("`{}` is not a variable of this operator", arg.name),
                    arg.span,
                    "unbound",
                );
                d.help = help.or(Some("operator variables are the controller's arguments and those in `oracle Name(extra: type)`".into()));
                continue;
            };
            let t = vars[i].1;
            if t != usize::MAX && *pty != usize::MAX && t != *pty {
                let (want, got) = (
                    self.domain.types[*pty].name.clone(),
                    self.domain.types[t].name.clone(),
                );
                self.error(
                    codes::TYPE_MISMATCH,
                    format!(
                        "`{}` of `{}` is `{want}`, `{}` is `{got}`",
                        pname, pred.name, arg.name
                    ),
                    arg.span,
                    format!("this is `{got}`"),
                );
            }
            args.push(i);
        }
        (args.len() == pred.params.len()).then_some(LiftedAtom { pred: p, args })
    }

    pub(super) fn tasks(&mut self, t: &ast::Tasks) {
        if self.tasks_seen {
            self.error(
                codes::DUPLICATE,
                "a second `tasks` section",
                t.span,
                "only one is allowed",
            );
            return;
        }
        self.tasks_seen = true;
        for &span in &t.extra_blocks {
            self.error(
                codes::DUPLICATE,
                "a second generator block of the same kind",
                span,
                "defined again",
            )
            .help =
                Some("a `tasks` section has one `init` and one `goal` block; merge them".into());
        }
        for d in &t.dists {
            let mut counts = Counts::default();
            for c in &d.counts {
                let Some(set) = self.type_set(std::slice::from_ref(&c.ty)) else {
                    continue;
                };
                let ty = set.single().unwrap_or(0);
                if c.lo > c.hi {
                    self.error(
                        codes::COUNT,
                        format!(
                            "the count of `{}` is inverted: {}..={}",
                            c.ty.name, c.lo, c.hi
                        ),
                        c.span,
                        "lower bound above upper",
                    );
                } else if c.hi > 10_000 {
                    self.error(
                        codes::COUNT,
                        format!(
                            "{} objects of `{}` is more than the 10000 allowed",
                            c.hi, c.ty.name
                        ),
                        c.span,
                        "too many",
                    );
                }
                if counts.0.iter().any(|(t, _, _)| *t == ty) {
                    self.error(
                        codes::DUPLICATE,
                        format!("`{}` is counted twice", c.ty.name),
                        c.span,
                        "again",
                    );
                }
                counts.0.push((ty, c.lo, c.hi.min(10_000)));
            }
            let slot = if d.name.name == "train" {
                &mut self.domain.tasks.train
            } else {
                &mut self.domain.tasks.test
            };
            if slot.is_some() {
                self.error(
                    codes::DUPLICATE,
                    format!("distribution `{}` is defined twice", d.name.name),
                    d.name.span,
                    "again",
                );
            } else {
                *slot = Some(counts);
            }
        }
        for (present, name) in [
            (self.domain.tasks.train.is_some(), "train"),
            (self.domain.tasks.test.is_some(), "test"),
        ] {
            if !present {
                self.diags.push(
                    Diagnostic::warning(
                        codes::MISSING_DIST,
                        format!("no `{name}` distribution"),
                        t.span,
                        "in these tasks",
                    )
                    .with_help(format!("add `{name} {{ type: count, ... }}`")),
                );
            }
        }
        self.domain.tasks.init = t.init.as_ref().map(|g| self.gen_program(g, BodyKind::Init));
        self.domain.tasks.goal = t.goal.as_ref().map(|g| self.gen_program(g, BodyKind::Goal));
        if t.goal.is_none() {
            self.diags.push(
                Diagnostic::warning(
                    codes::MISSING_DIST,
                    "the tasks have no `goal` block",
                    t.span,
                    "every goal would be empty",
                )
                .with_help("add `goal { achieve Pred(...) }`"),
            );
        }
    }

    pub(super) fn settings(&mut self, s: &ast::Settings) {
        if s.kind.name == "learn" {
            self.learn_settings(s);
            return;
        }
        if s.kind.name == "render" {
            self.render_settings(s);
            return;
        }
        const KEYS: &[&str] = &["timeout", "samples_per_step", "skeletons", "horizon"];
        for e in self.unique_entries(s) {
            let plan = &mut self.domain.plan;
            let number = match e.value {
                ast::SettingValue::Number(x) | ast::SettingValue::Seconds(x) => Some(x),
                ast::SettingValue::Name(_) | ast::SettingValue::Names(_) => None,
            };
            let ok = match (e.key.name.as_str(), &e.value, number) {
                ("timeout", _, Some(x)) if x > 0.0 && x.is_finite() => {
                    plan.timeout = x;
                    true
                }
                (
                    "samples_per_step" | "skeletons" | "horizon",
                    ast::SettingValue::Number(_),
                    Some(x),
                ) if x >= 1.0 && x.fract() == 0.0 && x <= 1e9 => {
                    match e.key.name.as_str() {
                        "samples_per_step" => plan.samples_per_step = x as u64,
                        "skeletons" => plan.skeletons = x as u64,
                        _ => plan.horizon = x as u64,
                    }
                    true
                }
                (k, _, _) if !KEYS.contains(&k) => {
                    self.unknown_setting("plan", &e.key, KEYS);
                    continue;
                }
                _ => false,
            };
            if !ok {
                let want = if e.key.name == "timeout" {
                    "a positive duration such as `5s`"
                } else {
                    "a positive whole number"
                };
                self.error(
                    codes::SETTING,
                    format!("`{}` must be {want}", e.key.name),
                    e.value_span,
                    "invalid value",
                );
            }
        }
    }
}

impl Lowerer<'_> {
    /// A `learn` block: whole numbers ≥ 1 for demonstrations, budgets, steps, widths and the
    /// level cap; positive numbers for the thresholds.
    fn learn_settings(&mut self, s: &ast::Settings) {
        use crate::ir::LEARN_KEYS;
        for e in self.unique_entries(s) {
            let key = e.key.name.as_str();
            if !LEARN_KEYS.contains(&key) {
                self.unknown_setting("learn", &e.key, LEARN_KEYS);
                continue;
            }
            let threshold = matches!(key, "guidance" | "loss");
            let x = match e.value {
                ast::SettingValue::Number(x) => Some(x),
                _ => None,
            };
            let learn = &mut self.domain.learn;
            let ok = match x {
                Some(x) if threshold && x > 0.0 && x.is_finite() => {
                    if key == "guidance" {
                        learn.guidance = Some(x);
                    } else {
                        learn.loss = Some(x);
                    }
                    true
                }
                Some(x) if !threshold && x >= 1.0 && x.fract() == 0.0 && x <= 1e9 => {
                    let v = Some(x as u64);
                    match key {
                        "demos" => learn.demos = v,
                        "unary_budget" => learn.unary_budget = v,
                        "binary_budget" => learn.binary_budget = v,
                        "unary_steps" => learn.unary_steps = v,
                        "binary_steps" => learn.binary_steps = v,
                        "unary_hidden" => learn.unary_hidden = v,
                        "binary_hidden" => learn.binary_hidden = v,
                        _ => learn.max_level = v,
                    }
                    true
                }
                _ => false,
            };
            if !ok {
                let want = if threshold {
                    "a positive number"
                } else {
                    "a positive whole number"
                };
                self.error(
                    codes::SETTING,
                    format!("`{key}` must be {want}"),
                    e.value_span,
                    "invalid value",
                );
            }
        }
    }
}

/// Whether `e` mentions any of the parameters by name.
fn mentions_any(e: &ast::Expr, params: &[ParamBound]) -> bool {
    use ast::ExprKind as K;
    match &e.kind {
        K::Var(id) => params.iter().any(|p| p.name == id.name),
        K::Num(_) | K::Bool(_) | K::Error => false,
        K::Call { args, .. } | K::List(args) => args.iter().any(|a| mentions_any(a, params)),
        K::Unary(_, a) | K::Field(a, _) => mentions_any(a, params),
        K::Binary(_, a, b) | K::Index(a, b) | K::Let(_, a, b) => {
            mentions_any(a, params) || mentions_any(b, params)
        }
        K::If(a, b, c) => {
            mentions_any(a, params) || mentions_any(b, params) || mentions_any(c, params)
        }
        K::Quant { body, binder, .. } => {
            mentions_any(body, params)
                || matches!(binder, ast::Binder::List { list, .. } if mentions_any(list, params))
        }
    }
}
