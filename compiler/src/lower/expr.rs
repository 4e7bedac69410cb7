//! Type checking and lowering of expressions.

use super::{Body, BodyKind, Callee, Lowerer, codes};
use crate::builtins::{Builtin, TYPE_FORMS};
use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::ir::{Expr, ExprKind, FeatureSlots, QuantDomain};
use crate::types::{FeatureKind, Ty, TypeSet};
use crate::value::Value;
use ivntr_grammar::ast::{self, BinOp, QuantKind, Span, UnOp};

fn mk(kind: ExprKind, span: Span) -> Expr {
    Expr { kind, span }
}

/// The stand-in for a subexpression that failed to check.
fn error_expr(span: Span) -> (Expr, Ty) {
    (mk(ExprKind::Const(Value::Num(f64::NAN)), span), Ty::Error)
}

impl Lowerer<'_> {
    /// Checks and lowers `e` in `body`.
    pub(crate) fn expr(&mut self, e: &ast::Expr, body: &mut Body) -> (Expr, Ty) {
        use ast::ExprKind as K;
        let span = e.span;
        match &e.kind {
            K::Num(x) => (mk(ExprKind::Const(Value::Num(*x)), span), Ty::Real),
            K::Bool(b) => (mk(ExprKind::Const(Value::Bool(*b)), span), Ty::Bool),
            K::Error => error_expr(span),
            K::Var(id) => self.var(id, body),
            K::Call { name, args } => self.call(name, args, span, body),
            K::Unary(op, a) => {
                let (x, t) = self.expr(a, body);
                let ty = match op {
                    UnOp::Not => {
                        self.expect_bool(&t, a.span, "`!`");
                        Ty::Bool
                    }
                    UnOp::Neg => match t {
                        Ty::Vec(_) | Ty::Real | Ty::Error => t,
                        other => {
                            self.mismatch(a.span, "a real or vector", &other);
                            Ty::Error
                        }
                    },
                };
                (mk(ExprKind::Unary(*op, Box::new(x)), span), ty)
            }
            K::Binary(op, a, b) => self.binary(*op, a, b, span, body),
            K::Field(obj, name) => self.field(obj, name, span, body),
            K::Index(a, i) => {
                let (x, t) = self.expr(a, body);
                let (ix, it) = self.expr(i, body);
                if !it.is_real() {
                    self.mismatch(i.span, "a real index", &it);
                }
                let ty = match &t {
                    Ty::Vec(_) => Ty::Real,
                    Ty::Cloud(_) => Ty::Vec(3),
                    Ty::List(el) => (**el).clone(),
                    Ty::Error | Ty::EmptyList => Ty::Error,
                    other => {
                        self.mismatch(a.span, "a vector, cloud or list", other);
                        Ty::Error
                    }
                };
                (mk(ExprKind::Index(Box::new(x), Box::new(ix)), span), ty)
            }
            K::If(c, a, b) => {
                let (c2, ct) = self.expr(c, body);
                self.expect_bool(&ct, c.span, "the condition");
                let (a2, at) = self.expr(a, body);
                let (b2, bt) = self.expr(b, body);
                let ty = self.join(&at, &bt, b.span);
                (
                    mk(ExprKind::If(Box::new(c2), Box::new(a2), Box::new(b2)), span),
                    ty,
                )
            }
            K::Let(name, v, rest) => {
                let (v2, vt) = self.expr(v, body);
                let mark = body.mark();
                let slot = body.bind(&name.name, vt, name.span, false);
                let (r2, rt) = self.expr(rest, body);
                body.close(mark);
                (
                    mk(ExprKind::Let(slot, Box::new(v2), Box::new(r2)), span),
                    rt,
                )
            }
            K::Quant {
                kind,
                binder,
                body: qbody,
            } => self.quant(*kind, binder, qbody, span, body),
            K::List(items) => {
                let lowered: Vec<(Expr, Ty)> = items.iter().map(|i| self.expr(i, body)).collect();
                if lowered.is_empty() {
                    return (mk(ExprKind::ListLit(Vec::new()), span), Ty::EmptyList);
                }
                let first = lowered[0].1.clone();
                if first.is_real() && first != Ty::Error {
                    for ((_, t), item) in lowered.iter().zip(items) {
                        if !t.is_real() {
                            self.mismatch(item.span, "a real, like the first element", t);
                        }
                    }
                    let n = lowered.len();
                    return (
                        mk(
                            ExprKind::VecLit(lowered.into_iter().map(|l| l.0).collect()),
                            span,
                        ),
                        Ty::Vec(n),
                    );
                }
                let mut ty = first;
                for ((_, t), item) in lowered.iter().zip(items).skip(1) {
                    ty = self.join(&ty, t, item.span);
                }
                (
                    mk(
                        ExprKind::ListLit(lowered.into_iter().map(|l| l.0).collect()),
                        span,
                    ),
                    Ty::List(Box::new(ty)),
                )
            }
        }
    }

    /// The common type of two branches; object types unite.
    fn join(&mut self, a: &Ty, b: &Ty, span: Span) -> Ty {
        match (a, b) {
            (Ty::Error, t) | (t, Ty::Error) => t.clone(),
            (Ty::Obj(x), Ty::Obj(y)) => Ty::Obj(x.union(*y)),
            (Ty::EmptyList, t @ Ty::List(_)) | (t @ Ty::List(_), Ty::EmptyList) => t.clone(),
            (Ty::List(x), Ty::List(y)) => Ty::List(Box::new(self.join(x, y, span))),
            (x, y) if x == y => x.clone(),
            (x, y) => {
                let want = self.show(x);
                self.mismatch(span, &format!("`{want}` like the other branch"), y);
                Ty::Error
            }
        }
    }

    pub(crate) fn mismatch(&mut self, span: Span, want: &str, got: &Ty) {
        if *got == Ty::Error {
            return;
        }
        let got = self.show(got);
        self.error(
            codes::TYPE_MISMATCH,
            format!("expected {want}, found `{got}`"),
            span,
            format!("this is `{got}`"),
        );
    }

    pub(crate) fn expect_bool(&mut self, t: &Ty, span: Span, what: &str) {
        if !t.is_bool() {
            self.mismatch(span, &format!("a bool for {what}"), t);
        }
    }

    fn var(&mut self, id: &ast::Ident, body: &mut Body) -> (Expr, Ty) {
        if let Some(v) = body.lookup(&id.name) {
            return (mk(ExprKind::Local(v.slot), id.span), v.ty.clone());
        }
        if let Some(&(i, _)) = self.consts.get(&id.name) {
            let v = self.domain.constants[i].1.clone();
            let ty = value_ty(&v);
            return (mk(ExprKind::Const(v), id.span), ty);
        }
        match id.name.as_str() {
            "pi" => {
                return (
                    mk(ExprKind::Const(Value::Num(std::f64::consts::PI)), id.span),
                    Ty::Real,
                );
            }
            "inf" => {
                return (
                    mk(ExprKind::Const(Value::Num(f64::INFINITY)), id.span),
                    Ty::Real,
                );
            }
            _ => {}
        }
        let mut cands: Vec<String> = body.vars.iter().map(|v| v.name.clone()).collect();
        cands.extend(self.consts.keys().cloned());
        let help = did_you_mean(&id.name, cands.iter().map(|s| s.as_str()));
        let hint = if self.types.contains_key(&id.name) {
            Some(format!(
                "`{}` is a type; bind a variable with `forall x: {}. ...` or use `objects({})`",
                id.name, id.name, id.name
            ))
        } else if self.callables.contains_key(&id.name) || Builtin::by_name(&id.name).is_some() {
            Some(format!(
                "`{}` is a function; call it with `{}(...)`",
                id.name, id.name
            ))
        } else {
            help
        };
        let d = self.error(
            codes::UNKNOWN_NAME,
            format!("unknown name `{}`", id.name),
            id.span,
            "not in scope",
        );
        d.help = hint;
        error_expr(id.span)
    }

    fn binary(
        &mut self,
        op: BinOp,
        a: &ast::Expr,
        b: &ast::Expr,
        span: Span,
        body: &mut Body,
    ) -> (Expr, Ty) {
        let (x, xt) = self.expr(a, body);
        let (y, yt) = self.expr(b, body);
        let ty = match op {
            BinOp::And | BinOp::Or | BinOp::Implies => {
                self.expect_bool(&xt, a.span, &format!("`{}`", op.symbol()));
                self.expect_bool(&yt, b.span, &format!("`{}`", op.symbol()));
                Ty::Bool
            }
            BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge => {
                if !xt.is_real() {
                    self.mismatch(a.span, "a real to compare", &xt);
                }
                if !yt.is_real() {
                    self.mismatch(b.span, "a real to compare", &yt);
                }
                Ty::Bool
            }
            BinOp::Eq | BinOp::Ne => {
                let comparable = match (&xt, &yt) {
                    (Ty::Error, _) | (_, Ty::Error) => true,
                    (Ty::Obj(_), Ty::Obj(_)) => true,
                    (p, q) => p == q && matches!(p, Ty::Real | Ty::Bool | Ty::Vec(_)),
                };
                if !comparable {
                    let (l, r) = (self.show(&xt), self.show(&yt));
                    self.error(
                        codes::TYPE_MISMATCH,
                        format!("cannot compare `{l}` with `{r}`"),
                        span,
                        format!("`{l}` {} `{r}`", op.symbol()),
                    );
                }
                Ty::Bool
            }
            _ => match (&xt, &yt) {
                (Ty::Error, t) | (t, Ty::Error) => {
                    if matches!(t, Ty::Real | Ty::Vec(_) | Ty::Error) {
                        t.clone()
                    } else {
                        Ty::Error
                    }
                }
                (Ty::Real, Ty::Real) => Ty::Real,
                (Ty::Vec(n), Ty::Vec(m)) if n == m && matches!(op, BinOp::Add | BinOp::Sub) => {
                    Ty::Vec(*n)
                }
                (Ty::Real, Ty::Vec(n)) if op == BinOp::Mul => Ty::Vec(*n),
                (Ty::Vec(n), Ty::Real) if matches!(op, BinOp::Mul | BinOp::Div) => Ty::Vec(*n),
                (l, r) => {
                    let (ls, rs) = (self.show(l), self.show(r));
                    self.error(codes::TYPE_MISMATCH, format!("`{}` is not defined for `{ls}` and `{rs}`", op.symbol()), span, format!("`{ls}` {} `{rs}`", op.symbol()))
                        .help = Some("arithmetic works on reals, vectors of equal length, and vectors scaled by reals".into());
                    Ty::Error
                }
            },
        };
        (mk(ExprKind::Binary(op, Box::new(x), Box::new(y)), span), ty)
    }

    fn field(
        &mut self,
        obj: &ast::Expr,
        name: &ast::Ident,
        span: Span,
        body: &mut Body,
    ) -> (Expr, Ty) {
        let (o, ot) = self.expr(obj, body);
        let component = |names: &[&str]| names.iter().position(|n| *n == name.name);
        let comp = match &ot {
            Ty::Error => return error_expr(span),
            Ty::Obj(set) => return self.feature(o, *set, name, span),
            Ty::Pose2 => component(&["x", "y", "theta"]),
            Ty::Pose3 => component(&["x", "y", "z", "qw", "qx", "qy", "qz"]),
            Ty::Vec(n) => component(&["x", "y", "z", "w"][..(*n).min(4)]),
            _ => None,
        };
        match comp {
            Some(i) => (mk(ExprKind::Component(Box::new(o), i), span), Ty::Real),
            None => {
                let shown = self.show(&ot);
                let fields = match &ot {
                    Ty::Pose2 => "x, y, theta",
                    Ty::Pose3 => "x, y, z, qw, qx, qy, qz",
                    Ty::Vec(_) => "x, y, z, w (up to the length), or index with [i]",
                    _ => "none",
                };
                self.error(
                    codes::UNKNOWN_FEATURE,
                    format!("`{shown}` has no field `{}`", name.name),
                    name.span,
                    "no such field",
                )
                .help = Some(format!("fields of `{shown}`: {fields}"));
                error_expr(span)
            }
        }
    }

    /// Resolves `obj.name` on every type the object may have.
    pub(crate) fn feature_slots(
        &mut self,
        set: TypeSet,
        name: &ast::Ident,
    ) -> Option<(FeatureSlots, FeatureKind)> {
        let mut slots = vec![None; self.domain.types.len()];
        let mut kind: Option<FeatureKind> = None;
        for t in set.iter() {
            let ty = &self.domain.types[t];
            match ty.feature(&name.name) {
                Some(f) => {
                    if kind.is_some_and(|k| k != f.kind) {
                        let tname = ty.name.clone();
                        self.error(
                            codes::TYPE_MISMATCH,
                            format!(
                                "`{}` has different kinds across the types of this object",
                                name.name
                            ),
                            name.span,
                            format!("differs on `{tname}`"),
                        );
                        return None;
                    }
                    kind = Some(f.kind);
                    slots[t] = Some((f.offset, f.kind));
                    self.feature_used.insert((t, f.name.clone()), true);
                }
                None => {
                    let tname = ty.name.clone();
                    let help =
                        did_you_mean(&name.name, ty.features.iter().map(|f| f.name.as_str()));
                    // The feature may exist on a type this object cannot have.
                    let elsewhere = self
                        .domain
                        .types
                        .iter()
                        .find_map(|o| o.feature(&name.name).map(|f| (o.name.clone(), f.span)));
                    match elsewhere {
                        Some((other, decl)) => {
                            let d = Diagnostic::error(
                                codes::FEATURE_WRONG_TYPE,
                                format!(
                                    "`{}` is a feature of `{other}`, not of `{tname}`",
                                    name.name
                                ),
                                name.span,
                                format!("this is a `{tname}`"),
                            )
                            .with_label(decl, format!("declared on `{other}` here"));
                            self.diags.push(match help {
                                Some(h) => d.with_help(h),
                                None => d,
                            });
                        }
                        _ => {
                            let d = self.error(
                                codes::UNKNOWN_FEATURE,
                                format!("type `{tname}` has no feature `{}`", name.name),
                                name.span,
                                "no such feature",
                            );
                            d.help = help;
                        }
                    }
                    return None;
                }
            }
        }
        kind.map(|k| (slots.into_boxed_slice(), k))
    }

    fn feature(&mut self, o: Expr, set: TypeSet, name: &ast::Ident, span: Span) -> (Expr, Ty) {
        match self.feature_slots(set, name) {
            Some((slots, kind)) => (mk(ExprKind::Feature(Box::new(o), slots), span), kind.ty()),
            None => error_expr(span),
        }
    }

    fn quant(
        &mut self,
        kind: QuantKind,
        binder: &ast::Binder,
        qbody: &ast::Expr,
        span: Span,
        body: &mut Body,
    ) -> (Expr, Ty) {
        if body.kind == BodyKind::Const {
            self.error(
                codes::NOT_CONSTANT,
                "a quantifier depends on the task's objects",
                span,
                "not constant",
            );
            return error_expr(span);
        }
        let mark = body.mark();
        let (var, index, domain, elem) = match self.binder(binder, body) {
            Some(b) => b,
            None => {
                body.close(mark);
                return error_expr(span);
            }
        };
        let (b2, bt) = self.expr(qbody, body);
        body.close(mark);
        let ty = match kind {
            QuantKind::Forall | QuantKind::Exists => {
                self.expect_bool(&bt, qbody.span, "the quantifier's body");
                Ty::Bool
            }
            QuantKind::Count => {
                self.expect_bool(&bt, qbody.span, "`count`");
                Ty::Real
            }
            QuantKind::Sum | QuantKind::Min | QuantKind::Max => {
                if !bt.is_real() {
                    self.mismatch(qbody.span, "a real to aggregate", &bt);
                }
                Ty::Real
            }
            QuantKind::Argmin | QuantKind::Argmax => {
                if !bt.is_real() {
                    self.mismatch(qbody.span, "a real to minimise or maximise", &bt);
                }
                elem
            }
        };
        (
            mk(
                ExprKind::Quant {
                    kind,
                    var,
                    index,
                    domain,
                    body: Box::new(b2),
                },
                span,
            ),
            ty,
        )
    }

    /// Binds a quantifier or loop variable: its slot, position slot, range and element type.
    pub(crate) fn binder(
        &mut self,
        binder: &ast::Binder,
        body: &mut Body,
    ) -> Option<(u32, Option<u32>, QuantDomain, Ty)> {
        match binder {
            ast::Binder::Type { var, types } => {
                let set = self.type_set(types)?;
                let slot = body.bind(&var.name, Ty::Obj(set), var.span, false);
                Some((slot, None, QuantDomain::Types(set), Ty::Obj(set)))
            }
            ast::Binder::List { index, var, list } => {
                let (l, lt) = self.expr(list, body);
                let elem = match lt {
                    Ty::List(e) => *e,
                    Ty::EmptyList | Ty::Error => Ty::Error,
                    Ty::Vec(_) => {
                        self.error(
                            codes::TYPE_MISMATCH,
                            "iterate over a list, not a vector",
                            list.span,
                            "a vector",
                        )
                        .help = Some(
                            "write the components out, or build a list with `range(0, n)`".into(),
                        );
                        return None;
                    }
                    other => {
                        self.mismatch(list.span, "a list", &other);
                        return None;
                    }
                };
                let islot = index
                    .as_ref()
                    .map(|i| body.bind(&i.name, Ty::Real, i.span, false));
                let slot = body.bind(&var.name, elem.clone(), var.span, false);
                Some((slot, islot, QuantDomain::List(Box::new(l)), elem))
            }
        }
    }

    fn call(
        &mut self,
        name: &ast::Ident,
        args: &[ast::Expr],
        span: Span,
        body: &mut Body,
    ) -> (Expr, Ty) {
        // Special forms over a type name.
        if TYPE_FORMS.contains(&name.name.as_str()) {
            if body.kind == BodyKind::Const {
                self.error(
                    codes::NOT_CONSTANT,
                    format!("`{}` depends on the task's objects", name.name),
                    span,
                    "not constant",
                );
                return error_expr(span);
            }
            let [arg] = args else {
                self.error(
                    codes::ARITY,
                    format!("`{}` takes one type name", name.name),
                    span,
                    format!("{} arguments", args.len()),
                );
                return error_expr(span);
            };
            let ast::ExprKind::Var(tname) = &arg.kind else {
                self.error(
                    codes::TYPE_MISMATCH,
                    format!("`{}` takes a type name", name.name),
                    arg.span,
                    "not a type name",
                );
                return error_expr(span);
            };
            let Some(set) = self.type_set(std::slice::from_ref(tname)) else {
                return error_expr(span);
            };
            return if name.name == "objects" {
                (
                    mk(ExprKind::ObjectsOf(set), span),
                    Ty::List(Box::new(Ty::Obj(set))),
                )
            } else {
                (mk(ExprKind::NumOf(set), span), Ty::Real)
            };
        }
        let lowered: Vec<(Expr, Ty)> = args.iter().map(|a| self.expr(a, body)).collect();
        let (arg_exprs, arg_tys): (Vec<Expr>, Vec<Ty>) = lowered.into_iter().unzip();
        if let Some(b) = Builtin::by_name(&name.name) {
            if b.is_random() && !body.kind.random_ok() {
                self.error(codes::RANDOM_IN_PURE, format!("`{}` draws a random number, which is not allowed here", name.name), name.span, "random draw")
                    .help = Some("random draws belong in samplers, task generators and effect noise; classifiers, guards and functions are deterministic".into());
                return error_expr(span);
            }
            if b == Builtin::Index && body.kind == BodyKind::Const {
                self.error(
                    codes::NOT_CONSTANT,
                    "`index` depends on the task's objects",
                    span,
                    "not constant",
                );
                return error_expr(span);
            }
            return match b.check(&arg_tys) {
                Ok(ty) => (mk(ExprKind::Builtin(b, arg_exprs), span), ty),
                Err(msg) => {
                    let code = if msg.contains("takes") && msg.contains("argument") {
                        codes::ARITY
                    } else {
                        codes::TYPE_MISMATCH
                    };
                    self.error(code, msg, span, format!("in this call of `{}`", name.name));
                    error_expr(span)
                }
            };
        }
        let Some(&(callee, decl)) = self.callables.get(&name.name) else {
            let mut cands: Vec<String> = self.callables.keys().cloned().collect();
            cands.extend(Builtin::ALL.iter().map(|b| b.name().to_string()));
            cands.extend(TYPE_FORMS.iter().map(|s| s.to_string()));
            let help = did_you_mean(&name.name, cands.iter().map(|s| s.as_str()));
            let d = self.error(
                codes::UNKNOWN_FUNCTION,
                format!("unknown function `{}`", name.name),
                name.span,
                "not a function, predicate or builtin",
            );
            d.help = help;
            return error_expr(span);
        };
        if body.kind == BodyKind::Const {
            self.error(
                codes::NOT_CONSTANT,
                format!("`{}` cannot be called in a constant", name.name),
                span,
                "not constant",
            );
            return error_expr(span);
        }
        self.callee_used.insert(name.name.clone(), true);
        let (params, ret, kind): (Vec<Ty>, Ty, ExprKind) = match callee {
            Callee::Function(f) => {
                if let Some(cur) = self.current {
                    self.calls.entry(cur).or_default().push(((0, f), name.span));
                }
                let func = &self.domain.functions[f];
                (
                    func.params.clone(),
                    func.ret.clone(),
                    ExprKind::Call(f, Vec::new()),
                )
            }
            Callee::Predicate(p) => {
                if let Some(cur) = self.current {
                    self.calls.entry(cur).or_default().push(((1, p), name.span));
                }
                let pred = &self.domain.predicates[p];
                let params = pred
                    .params
                    .iter()
                    .map(|(_, t)| super::object_ty(*t))
                    .collect();
                (params, Ty::Bool, ExprKind::Pred(p, Vec::new()))
            }
            Callee::Native(n) => {
                let (params, ret) = self.native_sigs[n].clone();
                (params, ret, ExprKind::Native(n, Vec::new()))
            }
        };
        if params.len() != args.len() {
            self.diags.push(
                Diagnostic::error(
                    codes::ARITY,
                    format!(
                        "`{}` takes {}, got {}",
                        name.name,
                        super::plural(params.len(), "argument"),
                        args.len()
                    ),
                    span,
                    format!("{} here", super::plural(args.len(), "argument")),
                )
                .with_label(decl, "declared here"),
            );
            return error_expr(span);
        }
        for ((t, want), a) in arg_tys.iter().zip(&params).zip(args) {
            if !t.fits(want) {
                let (w, g) = (self.show(want), self.show(t));
                self.diags.push(
                    Diagnostic::error(
                        codes::TYPE_MISMATCH,
                        format!("`{}` expects `{w}` here, found `{g}`", name.name),
                        a.span,
                        format!("this is `{g}`"),
                    )
                    .with_label(decl, "declared here"),
                );
            }
        }
        let kind = match kind {
            ExprKind::Call(f, _) => ExprKind::Call(f, arg_exprs),
            ExprKind::Pred(p, _) => ExprKind::Pred(p, arg_exprs),
            ExprKind::Native(n, _) => ExprKind::Native(n, arg_exprs),
            k => k,
        };
        (mk(kind, span), ret)
    }
}

/// The static type of a constant's value.
pub(crate) fn value_ty(v: &Value) -> Ty {
    match v {
        Value::Num(_) => Ty::Real,
        Value::Bool(_) => Ty::Bool,
        Value::Obj(_) => Ty::Error,
        Value::Vec(x) => Ty::Vec(x.len()),
        Value::Pose2(_) => Ty::Pose2,
        Value::Pose3(_) => Ty::Pose3,
        Value::Cloud(c) => Ty::Cloud(c.len() / 3),
        Value::List(l) => match l.first() {
            Some(x) => Ty::List(Box::new(value_ty(x))),
            None => Ty::EmptyList,
        },
    }
}
