//! Statement programs: oracle samplers and the task generators (`init`, `goal`).

use super::{Body, BodyKind, Lowerer, codes};
use crate::diagnostic::{Diagnostic, did_you_mean};
use crate::ir::{GenProgram, ParamBound, Sampler, Stmt, StmtKind};
use crate::types::{Ty, TypeSet};
use ivntr_grammar::ast::{self, Role};

/// Retries of a sampler or generator block when the spec names none.
pub const DEFAULT_TRIES: u64 = 1000;

impl Lowerer<'_> {
    pub(super) fn sampler(
        &mut self,
        s: &ast::Sample,
        vars: &[(String, usize)],
        params: &[ParamBound],
    ) -> Sampler {
        let mut body = Body::new(BodyKind::Sampler);
        for (name, t) in vars {
            body.bind(name, super::object_ty(*t), s.body.span, false);
        }
        let first_param = body.next;
        for p in params {
            body.bind(&p.name, Ty::Real, s.body.span, true);
        }
        let stmts = self.block(&s.body, &mut body);
        let mut assigned = vec![false; params.len()];
        mark_assigned(&stmts, first_param, &mut assigned);
        let missing: Vec<&str> = params
            .iter()
            .zip(&assigned)
            .filter(|(_, a)| !**a)
            .map(|(p, _)| p.name.as_str())
            .collect();
        if !missing.is_empty() {
            let list = missing
                .iter()
                .map(|m| format!("`{m}`"))
                .collect::<Vec<_>>()
                .join(", ");
            self.error(
                codes::UNASSIGNED,
                format!("the sampler never assigns {list}"),
                s.body.span,
                "in this sampler",
            )
            .help = Some(format!(
                "assign every parameter, e.g. `{} = uniform(lo, hi)`",
                missing[0]
            ));
        }
        Sampler {
            body: stmts,
            tries: self.tries(s.tries),
            slots: body.max,
        }
    }

    pub(super) fn gen_program(&mut self, g: &ast::GenBlock, kind: BodyKind) -> GenProgram {
        let mut body = Body::new(kind);
        let stmts = self.block(&g.body, &mut body);
        GenProgram {
            body: stmts,
            tries: self.tries(g.tries),
            slots: body.max,
        }
    }

    fn tries(&mut self, t: Option<ast::Tries>) -> u64 {
        match t {
            None => DEFAULT_TRIES,
            Some(t) if t.n == 0 || t.n > 100_000_000 => {
                self.error(
                    codes::COUNT,
                    "`tries` must be between 1 and 100000000",
                    t.span,
                    "out of range",
                );
                DEFAULT_TRIES
            }
            Some(t) => t.n,
        }
    }

    fn block(&mut self, b: &ast::Block, body: &mut Body) -> Vec<Stmt> {
        let mark = body.mark();
        let out = b.stmts.iter().filter_map(|s| self.stmt(s, body)).collect();
        body.close(mark);
        out
    }

    fn stmt(&mut self, s: &ast::Stmt, body: &mut Body) -> Option<Stmt> {
        let kind = match &s.kind {
            ast::StmtKind::Let(name, e) => {
                let (v, t) = self.expr(e, body);
                let slot = body.bind(&name.name, t, name.span, false);
                StmtKind::SetLocal(slot, v)
            }
            ast::StmtKind::Require(e) => {
                let (v, t) = self.expr(e, body);
                self.expect_bool(&t, e.span, "`require`");
                StmtKind::Require(v)
            }
            ast::StmtKind::If {
                cond,
                then,
                otherwise,
            } => {
                let (c, t) = self.expr(cond, body);
                self.expect_bool(&t, cond.span, "the condition");
                let a = self.block(then, body);
                let b = otherwise
                    .as_ref()
                    .map(|o| self.block(o, body))
                    .unwrap_or_default();
                StmtKind::If(c, a, b)
            }
            ast::StmtKind::For {
                binder,
                tries,
                body: inner,
            } => {
                let mark = body.mark();
                let (var, index, domain, _) = match self.binder(binder, body) {
                    Some(b) => b,
                    None => {
                        body.close(mark);
                        return None;
                    }
                };
                let stmts = self.block(inner, body);
                body.close(mark);
                let tries = tries.map(|t| self.tries(Some(t)));
                StmtKind::For {
                    var,
                    index,
                    domain,
                    tries,
                    body: stmts,
                }
            }
            ast::StmtKind::Achieve { pred, args } => return self.achieve(s, pred, args, body),
            ast::StmtKind::Set(lv, e) => return self.set(s, lv, e, body),
        };
        Some(Stmt { kind, span: s.span })
    }

    fn achieve(
        &mut self,
        s: &ast::Stmt,
        pred: &ast::Ident,
        args: &[ast::Expr],
        body: &mut Body,
    ) -> Option<Stmt> {
        if body.kind != BodyKind::Goal {
            self.error(
                codes::MISPLACED,
                "`achieve` belongs in the tasks' `goal` block",
                s.span,
                "not in a goal block",
            );
            return None;
        }
        let (p, decl) = self.predicate_named(pred, true)?;
        let p_ir = self.domain.predicates[p].clone();
        if p_ir.role != Role::Goal {
            self.diags.push(
                Diagnostic::error(
                    codes::NOT_GOAL,
                    format!("`{}` is not a goal predicate", pred.name),
                    pred.span,
                    "used in a goal",
                )
                .with_label(decl, format!("declared `{}` here", p_ir.role.keyword()))
                .with_help(format!("declare it with `goal {}(...) = ...`", pred.name)),
            );
        }
        if args.len() != p_ir.params.len() {
            self.diags.push(
                Diagnostic::error(
                    codes::ARITY,
                    format!(
                        "`{}` takes {}, got {}",
                        pred.name,
                        super::plural(p_ir.params.len(), "argument"),
                        args.len()
                    ),
                    s.span,
                    "wrong number of arguments",
                )
                .with_label(decl, "declared here"),
            );
            return None;
        }
        let mut lowered = Vec::new();
        for (a, (_, t)) in args.iter().zip(&p_ir.params) {
            let (e, ty) = self.expr(a, body);
            if *t != usize::MAX && !ty.fits(&Ty::Obj(TypeSet::one(*t))) {
                let want = self.domain.types[*t].name.clone();
                self.mismatch(a.span, &format!("a `{want}`"), &ty);
            }
            lowered.push(e);
        }
        Some(Stmt {
            kind: StmtKind::Achieve(p, lowered),
            span: s.span,
        })
    }

    fn set(
        &mut self,
        s: &ast::Stmt,
        lv: &ast::LValue,
        e: &ast::Expr,
        body: &mut Body,
    ) -> Option<Stmt> {
        let (value, vt) = self.expr(e, body);
        let Some(field) = &lv.field else {
            let Some(var) = body.lookup(&lv.base.name).cloned() else {
                let cands: Vec<String> = body
                    .vars
                    .iter()
                    .filter(|v| v.assignable)
                    .map(|v| v.name.clone())
                    .collect();
                let help = did_you_mean(&lv.base.name, cands.iter().map(|s| s.as_str()));
                let d = self.error(
                    codes::UNKNOWN_NAME,
                    format!("unknown name `{}`", lv.base.name),
                    lv.base.span,
                    "not in scope",
                );
                d.help = help.or(Some("introduce a local with `let`".into()));
                return None;
            };
            if !var.assignable {
                self.diags.push(
                    Diagnostic::error(
                        codes::MISPLACED,
                        format!("`{}` cannot be assigned", lv.base.name),
                        lv.span,
                        "assigned here",
                    )
                    .with_label(var.span, "bound here")
                    .with_help(
                        "only a sampler's parameters are assigned; bind a new value with `let`",
                    ),
                );
                return None;
            }
            if !vt.is_real() {
                self.mismatch(e.span, "a real parameter value", &vt);
            }
            return Some(Stmt {
                kind: StmtKind::SetLocal(var.slot, value),
                span: s.span,
            });
        };
        if body.kind != BodyKind::Init {
            let what = if body.kind == BodyKind::Sampler {
                "a sampler"
            } else {
                "a goal block"
            };
            self.error(
                codes::MISPLACED,
                format!("features cannot be assigned in {what}"),
                lv.span,
                "assigns a feature",
            )
            .help = Some("features are drawn in `init` and changed by controller effects".into());
            return None;
        }
        let Some(var) = body.lookup(&lv.base.name).cloned() else {
            let d = self.error(
                codes::UNKNOWN_NAME,
                format!("unknown name `{}`", lv.base.name),
                lv.base.span,
                "not in scope",
            );
            d.help = Some("bind the object first, e.g. `for b: block { ... }`".into());
            return None;
        };
        let Ty::Obj(set) = var.ty else {
            if var.ty != Ty::Error {
                let shown = self.show(&var.ty);
                self.error(
                    codes::TYPE_MISMATCH,
                    format!("`{}` is `{shown}`, not an object", lv.base.name),
                    lv.base.span,
                    "not an object",
                );
            }
            return None;
        };
        let (slots, kind) = self.feature_slots(set, field)?;
        if !vt.fits(&kind.ty()) {
            let (want, got) = (self.show(&kind.ty()), self.show(&vt));
            self.error(
                codes::TYPE_MISMATCH,
                format!(
                    "`{}.{}` is `{want}`, the value is `{got}`",
                    lv.base.name, field.name
                ),
                e.span,
                format!("this is `{got}`"),
            );
        }
        let obj = crate::ir::Expr {
            kind: crate::ir::ExprKind::Local(var.slot),
            span: lv.base.span,
        };
        Some(Stmt {
            kind: StmtKind::SetFeature { obj, slots, value },
            span: s.span,
        })
    }
}

/// Marks which parameter slots (from `first`) some statement assigns.
fn mark_assigned(stmts: &[Stmt], first: u32, assigned: &mut [bool]) {
    for s in stmts {
        match &s.kind {
            StmtKind::SetLocal(slot, _) => {
                if let Some(a) = slot
                    .checked_sub(first)
                    .and_then(|i| assigned.get_mut(i as usize))
                {
                    *a = true;
                }
            }
            StmtKind::If(_, a, b) => {
                mark_assigned(a, first, assigned);
                mark_assigned(b, first, assigned);
            }
            StmtKind::For { body, .. } => mark_assigned(body, first, assigned),
            _ => {}
        }
    }
}
