//! The interpreter: evaluates lowered expressions and runs statement programs (samplers and
//! task generators) on a state.
//!
//! Frames live on one value stack; a frame is `slots` values starting at `base`. Pure
//! contexts (classifiers, guards) get no RNG; the type checker already rejected random draws
//! there, so a missing RNG is an internal error, not a user one.

use crate::builtins::Builtin;
use crate::ir::{Domain, Expr, ExprKind, FeatureSlots, QuantDomain, Stmt, StmtKind};
use crate::state::{GroundAtom, State};
use crate::types::FeatureKind;
use crate::value::{ObjId, Value, VecVal};
use ivntr_grammar::ast::{BinOp, QuantKind, Span, UnOp};
use rand::RngExt;
use std::sync::Arc;

/// The random number generator behind every draw: ChaCha8, seeded explicitly.
pub type Rng = rand_chacha::ChaCha8Rng;

/// A failure while evaluating (index out of range, a native's error, ...).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{message}")]
pub struct RuntimeError {
    /// What went wrong.
    pub message: String,
    /// The expression or statement that failed.
    pub span: Span,
}

fn fail<T>(span: Span, message: impl Into<String>) -> Result<T, RuntimeError> {
    Err(RuntimeError {
        message: message.into(),
        span,
    })
}

/// Most nested calls; specs cannot recurse (the compiler rejects it), so this only guards
/// against pathological but legal call chains.
const MAX_CALL_DEPTH: usize = 256;

/// Evaluation steps one top-level evaluation (a classifier, a step, a sampler run, a task)
/// may take. Legal specs use a tiny fraction; the budget turns a hostile spec (nested
/// quantifiers over huge ranges, `tries 100000000` inside `tries 100000000`) into an error
/// instead of a hang.
pub const DEFAULT_FUEL: u64 = 20_000_000;

/// An evaluator over one domain. Reuse it: it keeps its stack allocation.
pub struct Machine<'d> {
    /// The domain being evaluated.
    pub domain: &'d Domain,
    stack: Vec<Value>,
    depth: usize,
    fuel: u64,
    /// What [`Machine::refuel`] restores.
    pub max_fuel: u64,
}

/// Outcome of running statements: done, or rejected by a `require`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Flow {
    /// Ran to the end.
    Done,
    /// A `require` failed; the innermost retry scope redraws.
    Reject,
}

/// The state statements run on: read-only for samplers, writable for task generation.
pub enum Target<'a> {
    /// Samplers read the state; the compiler rejects feature assignments there.
    Read(&'a State),
    /// `init` blocks assign features.
    Write(&'a mut State),
}

/// What statements may touch.
pub struct Effects<'a> {
    /// The state.
    pub target: Target<'a>,
    /// Goal atoms collected by `achieve`.
    pub goal: &'a mut Vec<GroundAtom>,
}

impl Effects<'_> {
    fn state(&self) -> &State {
        match &self.target {
            Target::Read(s) => s,
            Target::Write(s) => s,
        }
    }
}

impl<'d> Machine<'d> {
    /// A fresh evaluator.
    pub fn new(domain: &'d Domain) -> Self {
        Machine {
            domain,
            stack: Vec::with_capacity(64),
            depth: 0,
            fuel: DEFAULT_FUEL,
            max_fuel: DEFAULT_FUEL,
        }
    }

    /// Restores the step budget; called at the start of every top-level evaluation.
    pub fn refuel(&mut self) {
        self.fuel = self.max_fuel;
    }

    /// Spends `n` steps of the budget.
    fn burn(&mut self, n: u64, span: Span) -> Result<(), RuntimeError> {
        match self.fuel.checked_sub(n) {
            Some(f) => {
                self.fuel = f;
                Ok(())
            }
            None => fail(
                span,
                format!("evaluation exceeded its budget of {} steps", self.max_fuel),
            ),
        }
    }

    /// Pushes a frame of `slots` values whose first values are `args`; returns its base.
    pub fn push_frame(&mut self, args: impl IntoIterator<Item = Value>, slots: u32) -> usize {
        let base = self.stack.len();
        self.stack.extend(args);
        self.stack
            .resize(base + slots as usize, Value::Num(f64::NAN));
        base
    }

    /// Drops the frame at `base`.
    pub fn pop_frame(&mut self, base: usize) {
        self.stack.truncate(base);
    }

    /// Writes a slot of the frame at `base`.
    pub fn set_local(&mut self, base: usize, slot: u32, v: Value) {
        self.stack[base + slot as usize] = v;
    }

    /// Reads a slot of the frame at `base`.
    pub fn local(&self, base: usize, slot: u32) -> &Value {
        &self.stack[base + slot as usize]
    }

    /// Evaluates a predicate's classifier on ground arguments, with a fresh step budget.
    pub fn predicate(
        &mut self,
        pred: usize,
        args: &[ObjId],
        state: &State,
    ) -> Result<bool, RuntimeError> {
        self.refuel();
        self.holds(pred, args, state)
    }

    /// Evaluates a predicate's classifier within the current step budget.
    pub fn holds(
        &mut self,
        pred: usize,
        args: &[ObjId],
        state: &State,
    ) -> Result<bool, RuntimeError> {
        let p = &self.domain.predicates[pred];
        let base = self.push_frame(args.iter().map(|&o| Value::Obj(o)), p.slots);
        let r = self.expr(&p.body, base, state, &mut None);
        self.pop_frame(base);
        Ok(r?.bool())
    }

    /// Evaluates an expression in the frame at `base`.
    pub fn expr(
        &mut self,
        e: &Expr,
        base: usize,
        state: &State,
        rng: &mut Option<&mut Rng>,
    ) -> Result<Value, RuntimeError> {
        Ok(match &e.kind {
            ExprKind::Const(v) => v.clone(),
            ExprKind::Local(s) => self.stack[base + *s as usize].clone(),
            ExprKind::Feature(obj, slots) => {
                let o = self.expr(obj, base, state, rng)?.obj();
                // Large features (clouds) cost what they copy.
                let width = slots
                    .iter()
                    .flatten()
                    .map(|(_, k)| k.width())
                    .max()
                    .unwrap_or(1);
                if width > 16 {
                    self.burn(width as u64 / 16, e.span)?;
                }
                read_feature(state, o, slots).ok_or_else(|| RuntimeError {
                    message: "feature read on an object of the wrong type".into(),
                    span: e.span,
                })?
            }
            ExprKind::Component(v, i) => {
                let v = self.expr(v, base, state, rng)?;
                Value::Num(v.floats().get(*i).copied().unwrap_or(f64::NAN))
            }
            ExprKind::Unary(op, a) => {
                let a = self.expr(a, base, state, rng)?;
                match (op, a) {
                    (UnOp::Not, a) => Value::Bool(!a.bool()),
                    (UnOp::Neg, Value::Vec(v)) => Value::Vec(v.iter().map(|x| -x).collect()),
                    (UnOp::Neg, a) => Value::Num(-a.num()),
                }
            }
            ExprKind::Binary(op, a, b) => self.binary(*op, a, b, base, state, rng, e.span)?,
            ExprKind::If(c, a, b) => {
                if self.expr(c, base, state, rng)?.bool() {
                    self.expr(a, base, state, rng)?
                } else {
                    self.expr(b, base, state, rng)?
                }
            }
            ExprKind::Let(slot, v, body) => {
                let v = self.expr(v, base, state, rng)?;
                self.stack[base + *slot as usize] = v;
                self.expr(body, base, state, rng)?
            }
            ExprKind::Quant {
                kind,
                var,
                index,
                domain,
                body,
            } => self.quant(*kind, *var, *index, domain, body, base, state, rng, e.span)?,
            ExprKind::Call(f, args) => {
                let func = &self.domain.functions[*f];
                let body = func.body.as_ref().ok_or_else(|| RuntimeError {
                    message: format!("function `{}` has no body", func.name),
                    span: e.span,
                })?;
                self.call(body, func.slots, args, base, state, rng, e.span)?
            }
            ExprKind::Pred(p, args) => {
                let pred = &self.domain.predicates[*p];
                Value::Bool(
                    self.call(&pred.body, pred.slots, args, base, state, rng, e.span)?
                        .bool(),
                )
            }
            ExprKind::Builtin(b, args) => self.builtin(*b, args, base, state, rng, e.span)?,
            ExprKind::Native(n, args) => {
                let vals = args
                    .iter()
                    .map(|a| self.expr(a, base, state, rng))
                    .collect::<Result<Vec<_>, _>>()?;
                let native = &self.domain.natives[*n];
                (native.func)(&vals).map_err(|m| RuntimeError {
                    message: format!("{}: {m}", native.name),
                    span: e.span,
                })?
            }
            ExprKind::Index(a, i) => {
                let a = self.expr(a, base, state, rng)?;
                let i = self.expr(i, base, state, rng)?.num();
                let len = match &a {
                    Value::List(l) => l.len(),
                    Value::Cloud(c) => c.len() / 3,
                    v => v.floats().len(),
                };
                if !(i >= 0.0 && (i as usize) < len && i.fract() == 0.0) {
                    return fail(
                        e.span,
                        format!("index {i} is out of range for length {len}"),
                    );
                }
                let i = i as usize;
                match a {
                    Value::List(l) => l[i].clone(),
                    Value::Cloud(c) => Value::Vec(VecVal::from_slice(&c[3 * i..3 * i + 3])),
                    v => Value::Num(v.floats()[i]),
                }
            }
            ExprKind::VecLit(items) => {
                let mut v = VecVal::new();
                for it in items {
                    v.push(self.expr(it, base, state, rng)?.num());
                }
                Value::Vec(v)
            }
            ExprKind::ListLit(items) => {
                let vals = items
                    .iter()
                    .map(|a| self.expr(a, base, state, rng))
                    .collect::<Result<Vec<_>, _>>()?;
                Value::List(Arc::from(vals))
            }
            ExprKind::ObjectsOf(set) => {
                self.burn(state.objects.len() as u64, e.span)?;
                Value::List(objects_of(state, *set).map(Value::Obj).collect())
            }
            ExprKind::NumOf(set) => {
                self.burn(state.objects.len() as u64, e.span)?;
                Value::Num(objects_of(state, *set).count() as f64)
            }
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn call(
        &mut self,
        body: &Expr,
        slots: u32,
        args: &[Expr],
        base: usize,
        state: &State,
        rng: &mut Option<&mut Rng>,
        span: Span,
    ) -> Result<Value, RuntimeError> {
        if self.depth >= MAX_CALL_DEPTH {
            return fail(span, "calls nest too deeply");
        }
        self.burn(1, span)?;
        let mut vals = Vec::with_capacity(args.len());
        for a in args {
            vals.push(self.expr(a, base, state, rng)?);
        }
        let fbase = self.push_frame(vals, slots);
        self.depth += 1;
        let r = self.expr(body, fbase, state, rng);
        self.depth -= 1;
        self.pop_frame(fbase);
        r
    }

    #[allow(clippy::too_many_arguments)]
    fn binary(
        &mut self,
        op: BinOp,
        a: &Expr,
        b: &Expr,
        base: usize,
        state: &State,
        rng: &mut Option<&mut Rng>,
        span: Span,
    ) -> Result<Value, RuntimeError> {
        // Logic short-circuits.
        match op {
            BinOp::And => {
                return Ok(Value::Bool(
                    self.expr(a, base, state, rng)?.bool()
                        && self.expr(b, base, state, rng)?.bool(),
                ));
            }
            BinOp::Or => {
                return Ok(Value::Bool(
                    self.expr(a, base, state, rng)?.bool()
                        || self.expr(b, base, state, rng)?.bool(),
                ));
            }
            BinOp::Implies => {
                return Ok(Value::Bool(
                    !self.expr(a, base, state, rng)?.bool()
                        || self.expr(b, base, state, rng)?.bool(),
                ));
            }
            _ => {}
        }
        let x = self.expr(a, base, state, rng)?;
        let y = self.expr(b, base, state, rng)?;
        Ok(match op {
            BinOp::Eq => Value::Bool(x == y),
            BinOp::Ne => Value::Bool(x != y),
            BinOp::Lt => Value::Bool(x.num() < y.num()),
            BinOp::Le => Value::Bool(x.num() <= y.num()),
            BinOp::Gt => Value::Bool(x.num() > y.num()),
            BinOp::Ge => Value::Bool(x.num() >= y.num()),
            _ => arith(op, x, y).ok_or_else(|| RuntimeError {
                message: format!("`{}` on incompatible values", op.symbol()),
                span,
            })?,
        })
    }

    #[allow(clippy::too_many_arguments)]
    fn quant(
        &mut self,
        kind: QuantKind,
        var: u32,
        index: Option<u32>,
        domain: &QuantDomain,
        body: &Expr,
        base: usize,
        state: &State,
        rng: &mut Option<&mut Rng>,
        span: Span,
    ) -> Result<Value, RuntimeError> {
        let items: Vec<Value> = match domain {
            QuantDomain::Types(set) => objects_of(state, *set).map(Value::Obj).collect(),
            QuantDomain::List(l) => self.expr(l, base, state, rng)?.list().to_vec(),
        };
        self.burn(items.len() as u64 + 1, span)?;
        let mut count = 0.0;
        let mut best: Option<(f64, Value)> = None;
        let mut sum = 0.0;
        let mut extreme = match kind {
            QuantKind::Min => f64::INFINITY,
            _ => f64::NEG_INFINITY,
        };
        for (i, item) in items.into_iter().enumerate() {
            if let Some(ix) = index {
                self.stack[base + ix as usize] = Value::Num(i as f64);
            }
            self.stack[base + var as usize] = item.clone();
            let v = self.expr(body, base, state, rng)?;
            match kind {
                QuantKind::Forall if !v.bool() => return Ok(Value::Bool(false)),
                QuantKind::Exists if v.bool() => return Ok(Value::Bool(true)),
                QuantKind::Count if v.bool() => count += 1.0,
                QuantKind::Sum => sum += v.num(),
                QuantKind::Min => extreme = extreme.min(v.num()),
                QuantKind::Max => extreme = extreme.max(v.num()),
                QuantKind::Argmin | QuantKind::Argmax => {
                    let x = v.num();
                    let better = match &best {
                        None => true,
                        Some((b, _)) if kind == QuantKind::Argmin => x < *b,
                        Some((b, _)) => x > *b,
                    };
                    if better {
                        best = Some((x, item));
                    }
                }
                _ => {}
            }
        }
        Ok(match kind {
            QuantKind::Forall => Value::Bool(true),
            QuantKind::Exists => Value::Bool(false),
            QuantKind::Count => Value::Num(count),
            QuantKind::Sum => Value::Num(sum),
            QuantKind::Min | QuantKind::Max => Value::Num(extreme),
            QuantKind::Argmin | QuantKind::Argmax => match best {
                Some((_, v)) => v,
                None => return fail(span, "argmin/argmax over nothing"),
            },
        })
    }

    fn builtin(
        &mut self,
        b: Builtin,
        args: &[Expr],
        base: usize,
        state: &State,
        rng: &mut Option<&mut Rng>,
        span: Span,
    ) -> Result<Value, RuntimeError> {
        let mut vals: VecValues = VecValues::new();
        for a in args {
            vals.push(self.expr(a, base, state, rng)?);
        }
        // List builtins cost what they build.
        let size = vals.iter().map(|v| v.list().len() as u64).sum::<u64>()
            + if b == Builtin::Range {
                (vals[1].num() - vals[0].num()).clamp(0.0, 1e12) as u64
            } else {
                0
            };
        self.burn(1 + size, span)?;
        if b == Builtin::Index {
            let o = vals[0].obj() as usize;
            return Ok(Value::Num(
                state.objects.index_in_type.get(o).copied().unwrap_or(0) as f64,
            ));
        }
        if b.is_random() {
            let Some(r) = rng.as_deref_mut() else {
                return fail(
                    span,
                    format!(
                        "internal error: `{}` evaluated without a random generator",
                        b.name()
                    ),
                );
            };
            return random(b, &vals, r).map_err(|m| RuntimeError { message: m, span });
        }
        b.eval(&vals).map_err(|m| RuntimeError { message: m, span })
    }

    /// Runs statements in the frame at `base`.
    pub fn exec(
        &mut self,
        stmts: &[Stmt],
        base: usize,
        fx: &mut Effects<'_>,
        rng: &mut Rng,
    ) -> Result<Flow, RuntimeError> {
        for s in stmts {
            self.burn(1, s.span)?;
            match &s.kind {
                StmtKind::SetLocal(slot, e) => {
                    let v = self.expr(e, base, fx.state(), &mut Some(&mut *rng))?;
                    self.stack[base + *slot as usize] = v;
                }
                StmtKind::SetFeature { obj, slots, value } => {
                    let o = self
                        .expr(obj, base, fx.state(), &mut Some(&mut *rng))?
                        .obj();
                    let v = self.expr(value, base, fx.state(), &mut Some(&mut *rng))?;
                    let Target::Write(state) = &mut fx.target else {
                        return fail(
                            s.span,
                            "internal error: feature assignment on a read-only state",
                        );
                    };
                    if !write_feature(state, o, slots, &v) {
                        return fail(s.span, "feature written on an object of the wrong type");
                    }
                }
                StmtKind::Require(c) => {
                    if !self.expr(c, base, fx.state(), &mut Some(&mut *rng))?.bool() {
                        return Ok(Flow::Reject);
                    }
                }
                StmtKind::Achieve(p, args) => {
                    let mut objs = Vec::with_capacity(args.len());
                    for a in args {
                        objs.push(self.expr(a, base, fx.state(), &mut Some(&mut *rng))?.obj());
                    }
                    let atom = GroundAtom {
                        pred: *p,
                        args: objs,
                    };
                    if !fx.goal.contains(&atom) {
                        fx.goal.push(atom);
                    }
                }
                StmtKind::If(c, then, otherwise) => {
                    let branch = if self.expr(c, base, fx.state(), &mut Some(&mut *rng))?.bool() {
                        then
                    } else {
                        otherwise
                    };
                    if self.exec(branch, base, fx, rng)? == Flow::Reject {
                        return Ok(Flow::Reject);
                    }
                }
                StmtKind::For {
                    var,
                    index,
                    domain,
                    tries,
                    body,
                } => {
                    let items: Vec<Value> = match domain {
                        QuantDomain::Types(set) => {
                            objects_of(fx.state(), *set).map(Value::Obj).collect()
                        }
                        QuantDomain::List(l) => self
                            .expr(l, base, fx.state(), &mut Some(&mut *rng))?
                            .list()
                            .to_vec(),
                    };
                    // Every iteration costs a step, even with an empty body.
                    self.burn(items.len() as u64, s.span)?;
                    for (i, item) in items.into_iter().enumerate() {
                        let mut attempts = 0;
                        loop {
                            if let Some(ix) = index {
                                self.stack[base + *ix as usize] = Value::Num(i as f64);
                            }
                            self.stack[base + *var as usize] = item.clone();
                            // A rejected attempt takes back the goal atoms it added.
                            let goals = fx.goal.len();
                            match self.exec(body, base, fx, rng)? {
                                Flow::Done => break,
                                Flow::Reject => {
                                    fx.goal.truncate(goals);
                                    attempts += 1;
                                    match tries {
                                        Some(t) if attempts < *t => continue,
                                        _ => return Ok(Flow::Reject),
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
        Ok(Flow::Done)
    }
}

type VecValues = smallvec::SmallVec<[Value; 4]>;

/// Objects of a type set, in task order.
pub fn objects_of(state: &State, set: crate::types::TypeSet) -> impl Iterator<Item = ObjId> + '_ {
    let objs = &state.objects;
    (0..objs.len() as ObjId).filter(move |&o| set.contains(objs.types[o as usize]))
}

/// Reads a feature of `o` as a value.
pub fn read_feature(state: &State, o: ObjId, slots: &FeatureSlots) -> Option<Value> {
    let objs = &state.objects;
    let t = *objs.types.get(o as usize)?;
    let (offset, kind) = (*slots.get(t)?)?;
    let start = objs.offsets[o as usize] + offset;
    let d = &state.data[start..start + kind.width()];
    Some(match kind {
        FeatureKind::Real | FeatureKind::Id => Value::Num(d[0]),
        FeatureKind::Vec(_) => Value::Vec(VecVal::from_slice(d)),
        FeatureKind::Pose2 => Value::Pose2([d[0], d[1], d[2]]),
        FeatureKind::Pose3 => Value::Pose3([d[0], d[1], d[2], d[3], d[4], d[5], d[6]]),
        FeatureKind::Cloud(_) => Value::Cloud(Arc::from(d)),
    })
}

/// Writes a feature of `o`; false when `o`'s type lacks it.
pub fn write_feature(state: &mut State, o: ObjId, slots: &FeatureSlots, v: &Value) -> bool {
    let objs = &state.objects;
    let Some(&t) = objs.types.get(o as usize) else {
        return false;
    };
    let Some(Some((offset, kind))) = slots.get(t).copied() else {
        return false;
    };
    let start = objs.offsets[o as usize] + offset;
    let src = v.floats();
    let w = kind.width().min(src.len());
    state.data[start..start + w].copy_from_slice(&src[..w]);
    true
}

fn arith(op: BinOp, x: Value, y: Value) -> Option<Value> {
    let f = |a: f64, b: f64| match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        _ => a.rem_euclid(b),
    };
    Some(match (x, y) {
        (Value::Num(a), Value::Num(b)) => Value::Num(f(a, b)),
        (Value::Vec(a), Value::Vec(b)) if a.len() == b.len() => {
            Value::Vec(a.iter().zip(b.iter()).map(|(p, q)| f(*p, *q)).collect())
        }
        (Value::Num(a), Value::Vec(b)) => Value::Vec(b.iter().map(|q| f(a, *q)).collect()),
        (Value::Vec(a), Value::Num(b)) => Value::Vec(a.iter().map(|p| f(*p, b)).collect()),
        _ => return None,
    })
}

/// A uniform draw in [0, 1).
pub fn unit(rng: &mut Rng) -> f64 {
    rng.random::<f64>()
}

/// A standard normal draw (Box–Muller on two uniforms; ours, so it is stable across crate
/// versions).
pub fn standard_normal(rng: &mut Rng) -> f64 {
    let u1 = 1.0 - unit(rng); // (0, 1]
    let u2 = unit(rng);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn random(b: Builtin, a: &[Value], rng: &mut Rng) -> Result<Value, String> {
    Ok(match b {
        Builtin::Uniform => {
            let (lo, hi) = (a[0].num(), a[1].num());
            if lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()) {
                return Err(format!("uniform({lo}, {hi}) has an empty range"));
            }
            Value::Num(lo + (hi - lo) * unit(rng))
        }
        Builtin::Normal => {
            let (mu, sigma) = (a[0].num(), a[1].num());
            if sigma.is_nan() || sigma < 0.0 {
                return Err(format!(
                    "normal({mu}, {sigma}) needs a non-negative deviation"
                ));
            }
            Value::Num(mu + sigma * standard_normal(rng))
        }
        Builtin::Randint => {
            let (lo, hi) = (a[0].num().ceil(), a[1].num().ceil());
            if lo.is_nan() || hi.is_nan() || lo >= hi || hi - lo > 1e15 {
                return Err(format!("randint({lo}, {hi}) has an empty range"));
            }
            Value::Num(lo + ((hi - lo) * unit(rng)).floor().min(hi - lo - 1.0))
        }
        Builtin::Choice => {
            let n = match &a[0] {
                Value::List(l) => l.len(),
                v => v.floats().len(),
            };
            if n == 0 {
                return Err("choice from an empty list".into());
            }
            let i = ((n as f64 * unit(rng)) as usize).min(n - 1);
            match &a[0] {
                Value::List(l) => l[i].clone(),
                v => Value::Num(v.floats()[i]),
            }
        }
        Builtin::Shuffle => {
            let mut l = a[0].list().to_vec();
            for i in (1..l.len()).rev() {
                let j = (((i + 1) as f64 * unit(rng)) as usize).min(i);
                l.swap(i, j);
            }
            Value::List(Arc::from(l))
        }
        _ => return Err(format!("`{}` is not random", b.name())),
    })
}
