//! From source text to the spanned syntax tree.
//!
//! `parse` never panics on any input: oversized files, nesting beyond [`MAX_DEPTH`] and every
//! syntax error come back as a [`SyntaxError`]. The depth limit exists because every later pass
//! (type checking, evaluation, even dropping the tree) recurses over expressions, and a
//! hostile spec must not overflow the stack.

use crate::ast::*;
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "ivn.pest"]
struct IvnParser;

/// Largest spec accepted, in bytes. Real specs are a few kilobytes; the limit bounds the work
/// (and the parser's stack) a hostile input can cause.
pub const MAX_SOURCE_BYTES: usize = 256 * 1024;

/// Stack for the parsing thread. pest descends recursively and keywords such as `let ... in`
/// nest without brackets, so the worst input of [`MAX_SOURCE_BYTES`] needs a deep stack; the
/// memory is only reserved, and touched only by such inputs.
const PARSER_STACK_BYTES: usize = 1 << 30;

/// Deepest nesting of brackets and of expression nodes accepted.
pub const MAX_DEPTH: usize = 200;

/// Why a spec could not be parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct SyntaxError {
    /// Where the parser stopped.
    pub span: Span,
    /// What it expected there, in words.
    pub message: String,
    /// A short label for the offending token.
    pub label: String,
}

/// Parses a whole spec.
pub fn parse(source: &str) -> Result<Spec, SyntaxError> {
    if source.len() > MAX_SOURCE_BYTES {
        return Err(SyntaxError {
            span: Span::new(0, 0),
            message: format!(
                "the spec is {} bytes; specs larger than {} bytes are rejected",
                source.len(),
                MAX_SOURCE_BYTES
            ),
            label: "file starts here".into(),
        });
    }
    check_bracket_depth(source)?;
    std::thread::scope(|scope| {
        let worker = std::thread::Builder::new()
            .name("ivn-parse".into())
            .stack_size(PARSER_STACK_BYTES)
            .spawn_scoped(scope, || parse_here(source));
        match worker {
            Ok(handle) => handle.join().unwrap_or_else(|_| Err(internal_error())),
            // No thread to be had: parse on the caller's stack; ordinary specs fit there.
            Err(_) => parse_here(source),
        }
    })
}

fn parse_here(source: &str) -> Result<Spec, SyntaxError> {
    let mut pairs = IvnParser::parse(Rule::spec, source).map_err(|e| from_pest(source, e))?;
    let spec = pairs.next().expect("the spec rule always yields one pair");
    Builder::default().spec(spec)
}

/// Parses a robot file (`robot NAME for DOMAIN` and its `observe`, `safety` and `skills`
/// blocks), with the same limits as [`parse`]. Robot files have no expressions, so they need
/// no parsing thread of their own.
pub fn parse_robot(source: &str) -> Result<RobotFile, SyntaxError> {
    if source.len() > MAX_SOURCE_BYTES {
        return Err(SyntaxError {
            span: Span::new(0, 0),
            message: format!(
                "the robot file is {} bytes; files larger than {} bytes are rejected",
                source.len(),
                MAX_SOURCE_BYTES
            ),
            label: "file starts here".into(),
        });
    }
    check_bracket_depth(source)?;
    let mut pairs = IvnParser::parse(Rule::robot_file, source).map_err(|e| from_pest(source, e))?;
    let file = pairs
        .next()
        .expect("the robot_file rule always yields one pair");
    let mut inner = file.into_inner();
    let mut header = inner.next().expect("header").into_inner();
    let name = ident(header.next().expect("name"));
    let domain = ident(header.next().expect("domain"));
    let mut out = RobotFile {
        name,
        domain,
        observe: Vec::new(),
        safety: Vec::new(),
        skills: Vec::new(),
        skills_spans: Vec::new(),
    };
    for block in inner {
        match block.as_rule() {
            Rule::observe_block => {
                for item in block.into_inner() {
                    let span = span_of(&item);
                    let mut i = item.into_inner();
                    out.observe.push(ObserveItem {
                        key: ident(i.next().expect("key")),
                        first: ident(i.next().expect("type or feature")),
                        feature: i.next().map(ident),
                        span,
                    });
                }
            }
            Rule::safety_block => out.safety.extend(block.into_inner().map(setting)),
            Rule::skills_block => {
                out.skills_spans.push(span_of(&block));
                for line in block.into_inner() {
                    let span = span_of(&line);
                    let mut i = line.into_inner();
                    let controller = ident(i.next().expect("controller"));
                    let mut params = Vec::new();
                    let mut skills = Vec::new();
                    for q in i {
                        match q.as_rule() {
                            Rule::ident => params.push(ident(q)),
                            _ => {
                                let span = span_of(&q);
                                let mut si = q.into_inner();
                                let name = ident(si.next().expect("skill"));
                                skills.push(SkillCall {
                                    name,
                                    args: si.map(ident).collect(),
                                    span,
                                });
                            }
                        }
                    }
                    out.skills.push(SkillMap {
                        controller,
                        params,
                        skills,
                        span,
                    });
                }
            }
            Rule::EOI => {}
            r => unreachable!("robot file rule {r:?}"),
        }
    }
    Ok(out)
}

fn internal_error() -> SyntaxError {
    SyntaxError {
        span: Span::new(0, 0),
        message: "internal error in the parser; please report this spec".into(),
        label: "while parsing this file".into(),
    }
}

/// Rejects bracket nesting deeper than [`MAX_DEPTH`] before pest recurses into it.
fn check_bracket_depth(source: &str) -> Result<(), SyntaxError> {
    let mut depth = 0usize;
    let bytes = source.as_bytes();
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if bytes.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < bytes.len() && !(bytes[i] == b'*' && bytes[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_DEPTH {
                    return Err(too_deep(Span::new(i, i + 1)));
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

fn too_deep(span: Span) -> SyntaxError {
    SyntaxError {
        span,
        message: format!("nesting deeper than {MAX_DEPTH} levels"),
        label: "too deep here".into(),
    }
}

fn from_pest(source: &str, e: pest::error::Error<Rule>) -> SyntaxError {
    use pest::error::{ErrorVariant, InputLocation};
    let (start, end) = match e.location {
        InputLocation::Pos(p) => (p, p),
        InputLocation::Span((s, e)) => (s, e),
    };
    // Point at the whole offending token rather than at one byte.
    let start = start.min(source.len());
    let token_end = source[start..]
        .char_indices()
        .find(|&(_, c)| c.is_whitespace())
        .map(|(i, _)| start + i)
        .unwrap_or(source.len());
    let mut end = end.max(token_end.min(start + 40)).min(source.len());
    while !source.is_char_boundary(end) {
        end -= 1;
    }
    let found = if start >= source.len() {
        "end of file".to_string()
    } else {
        format!("`{}`", &source[start..end])
    };
    let message = match &e.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            let mut names: Vec<&str> = positives.iter().filter_map(|r| describe(*r)).collect();
            names.sort();
            names.dedup();
            match names.len() {
                0 => format!("unexpected {found}"),
                1 => format!("expected {}, found {found}", names[0]),
                _ => {
                    let last = names.pop().unwrap_or_default();
                    format!("expected {} or {last}, found {found}", names.join(", "))
                }
            }
        }
        ErrorVariant::CustomError { message } => message.clone(),
    };
    SyntaxError {
        span: Span::new(start, end),
        message,
        label: "unexpected here".into(),
    }
}

/// Words for the rules a user can meet in "expected ..." messages.
fn describe(rule: Rule) -> Option<&'static str> {
    Some(match rule {
        Rule::EOI => "end of file",
        Rule::domain_decl => "`domain NAME`",
        Rule::const_decl => "`const`",
        Rule::type_decl => "`type`",
        Rule::fn_decl => "`fn`",
        Rule::native_decl => "`native fn`",
        Rule::pred_decl | Rule::role => "a predicate (`goal`, `static`, `given`, `oracle`)",
        Rule::controller => "`controller`",
        Rule::tasks => "`tasks`",
        Rule::settings | Rule::settings_kind => "`plan`, `learn` or `render`",
        Rule::robot_header => "`robot NAME for DOMAIN`",
        Rule::observe_block => "`observe`",
        Rule::safety_block => "`safety`",
        Rule::skills_block => "`skills`",
        Rule::observe_item => "an entry `key: type.feature`",
        Rule::skill_map => "a line `Controller(a, b) => skill(a), ...`",
        Rule::skill => "a skill `name(a, ...)`",
        Rule::ident => "a name",
        Rule::integer => "an integer",
        Rule::number => "a number",
        Rule::expr | Rule::postfixed | Rule::neg | Rule::not => "an expression",
        Rule::ty | Rule::ty_union | Rule::ty_sized | Rule::ty_list => "a type",
        Rule::feature => "a feature `name: kind`",
        Rule::param | Rule::params => "a parameter `name: type`",
        Rule::param_box => "`params`",
        Rule::constraint => "`constraint`",
        Rule::guard => "`guard`",
        Rule::effect => "`effect`",
        Rule::oracle_op => "`oracle`",
        Rule::bound => "a bound `name in [lo, hi]`",
        Rule::assign | Rule::lvalue => "an assignment",
        Rule::atom | Rule::atoms => "an atom `P(x, ...)`",
        Rule::distinct => "`x != y`",
        Rule::pre => "`pre`",
        Rule::add => "`add`",
        Rule::del => "`del`",
        Rule::sample => "`sample`",
        Rule::tries => "`tries N`",
        Rule::distribution | Rule::dist_name => "`train` or `test`",
        Rule::count => "an object count `type: n`",
        Rule::init_block => "`init`",
        Rule::goal_block => "`goal`",
        Rule::setting => "a setting `key: value`",
        Rule::setting_value | Rule::duration => "a value",
        Rule::name_list => "a list of names `[a, b]`",
        Rule::block => "`{`",
        Rule::let_stmt
        | Rule::require_stmt
        | Rule::achieve_stmt
        | Rule::for_stmt
        | Rule::if_stmt
        | Rule::set_stmt => "a statement",
        Rule::binder | Rule::type_binder | Rule::list_binder | Rule::quant_list_binder => {
            "a binder `x: type` or `x in list`"
        }
        Rule::implies
        | Rule::or
        | Rule::and
        | Rule::eq
        | Rule::ne
        | Rule::le
        | Rule::ge
        | Rule::lt
        | Rule::gt
        | Rule::add_op
        | Rule::sub
        | Rule::mul
        | Rule::div
        | Rule::rem => "an operator",
        Rule::field => "`.`",
        Rule::index => "`[`",
        Rule::args => "arguments",
        _ => return None,
    })
}

/// A pair's span without the trailing whitespace and comments pest may have consumed while
/// trying to extend a repetition, so labels end on the last token.
fn span_of(p: &Pair<Rule>) -> Span {
    let start = p.as_span().start();
    let mut text = p.as_str();
    loop {
        let trimmed = text.trim_end();
        let line = trimmed.rfind('\n').map_or(0, |i| i + 1);
        // The language has no strings, so `//` always starts a comment.
        match trimmed[line..].find("//") {
            Some(c) => text = &trimmed[..line + c],
            None => {
                text = trimmed;
                break;
            }
        }
    }
    Span::new(start, start + text.len())
}

fn ident(p: Pair<Rule>) -> Ident {
    Ident {
        name: p.as_str().to_string(),
        span: span_of(&p),
    }
}

/// Integers too large for `u64` saturate; the compiler then reports them as out of range.
fn integer(p: &Pair<Rule>) -> u64 {
    p.as_str().parse().unwrap_or(u64::MAX)
}

#[derive(Default)]
struct Builder {
    depth: usize,
}

type R<T> = Result<T, SyntaxError>;

impl Builder {
    fn spec(&mut self, p: Pair<Rule>) -> R<Spec> {
        let mut inner = p.into_inner();
        let domain = ident(
            inner
                .next()
                .expect("domain")
                .into_inner()
                .next()
                .expect("name"),
        );
        let mut items = Vec::new();
        for p in inner {
            if p.as_rule() == Rule::EOI {
                break;
            }
            items.push(self.item(p)?);
        }
        Ok(Spec { domain, items })
    }

    fn item(&mut self, p: Pair<Rule>) -> R<Item> {
        Ok(match p.as_rule() {
            Rule::const_decl => {
                let mut i = p.into_inner();
                let name = ident(i.next().expect("name"));
                Item::Const(ConstDecl {
                    name,
                    value: self.expr(i.next().expect("value"))?,
                })
            }
            Rule::type_decl => {
                let mut i = p.into_inner();
                let name = ident(i.next().expect("name"));
                let features = i.map(|f| self.feature(f)).collect::<R<_>>()?;
                Item::Type(TypeDecl { name, features })
            }
            Rule::fn_decl => {
                let (name, params, rest) = self.signature(p)?;
                let mut rest = rest.into_iter();
                let ret = self.ty(rest.next().expect("ret"))?;
                let body = self.expr(rest.next().expect("body"))?;
                Item::Fn(FnDecl {
                    name,
                    params,
                    ret,
                    body,
                })
            }
            Rule::native_decl => {
                let span = span_of(&p);
                let (name, params, rest) = self.signature(p)?;
                let ret = self.ty(rest.into_iter().next().expect("ret"))?;
                Item::Native(NativeDecl {
                    name,
                    params,
                    ret,
                    span,
                })
            }
            Rule::pred_decl => {
                let mut i = p.into_inner();
                let role_pair = i.next().expect("role");
                let role = match role_pair.as_str() {
                    "goal" => Role::Goal,
                    "static" => Role::Static,
                    "given" => Role::Given,
                    _ => Role::Oracle,
                };
                let role_span = span_of(&role_pair);
                let name = ident(i.next().expect("name"));
                let mut params = Vec::new();
                let mut body = None;
                for q in i {
                    match q.as_rule() {
                        Rule::params => params = self.params(q)?,
                        _ => body = Some(self.expr(q)?),
                    }
                }
                Item::Pred(PredDecl {
                    role,
                    role_span,
                    name,
                    params,
                    body: body.expect("body"),
                })
            }
            Rule::controller => Item::Controller(self.controller(p)?),
            Rule::tasks => Item::Tasks(self.tasks(p)?),
            Rule::settings => {
                let mut i = p.into_inner();
                let kind = ident(i.next().expect("kind"));
                let entries = i.map(setting).collect();
                Item::Settings(Settings { kind, entries })
            }
            r => unreachable!("item rule {r:?}"),
        })
    }

    /// Name, parameters, and the remaining pairs of a `fn`-like declaration.
    fn signature<'a>(&mut self, p: Pair<'a, Rule>) -> R<(Ident, Vec<Param>, Vec<Pair<'a, Rule>>)> {
        let mut i = p.into_inner();
        let name = ident(i.next().expect("name"));
        let mut params = Vec::new();
        let mut rest = Vec::new();
        for q in i {
            if q.as_rule() == Rule::params && rest.is_empty() {
                params = self.params(q)?;
            } else {
                rest.push(q);
            }
        }
        Ok((name, params, rest))
    }

    fn params(&mut self, p: Pair<Rule>) -> R<Vec<Param>> {
        p.into_inner().map(|q| self.param(q)).collect()
    }

    fn param(&mut self, p: Pair<Rule>) -> R<Param> {
        let mut i = p.into_inner();
        let name = ident(i.next().expect("name"));
        Ok(Param {
            name,
            ty: self.ty(i.next().expect("ty"))?,
        })
    }

    fn feature(&mut self, p: Pair<Rule>) -> R<FeatureDecl> {
        let mut i = p.into_inner().peekable();
        let unobserved = i
            .next_if(|q| q.as_rule() == Rule::kw_unobserved)
            .map(|q| span_of(&q));
        let name = ident(i.next().expect("name"));
        Ok(FeatureDecl {
            name,
            ty: self.ty(i.next().expect("ty"))?,
            unobserved,
        })
    }

    fn ty(&mut self, p: Pair<Rule>) -> R<TypeExpr> {
        let span = span_of(&p);
        let inner = if p.as_rule() == Rule::ty {
            p.into_inner().next().expect("ty")
        } else {
            p
        };
        let kind = match inner.as_rule() {
            Rule::ty_sized => {
                let mut i = inner.into_inner();
                let kw = i.next().expect("kw");
                let n = integer(&i.next().expect("n")).min(usize::MAX as u64) as usize;
                if kw.as_rule() == Rule::kw_vec {
                    TypeExprKind::Vec(n)
                } else {
                    TypeExprKind::Cloud(n)
                }
            }
            Rule::ty_list => {
                let mut i = inner.into_inner();
                let _kw = i.next();
                self.enter(span)?;
                let elem = self.ty(i.next().expect("elem"))?;
                self.depth -= 1;
                TypeExprKind::List(Box::new(elem))
            }
            _ => TypeExprKind::Named(inner.into_inner().map(ident).collect()),
        };
        Ok(TypeExpr { kind, span })
    }

    fn controller(&mut self, p: Pair<Rule>) -> R<Controller> {
        let mut i = p.into_inner();
        let name = ident(i.next().expect("name"));
        let mut c = Controller {
            name,
            args: Vec::new(),
            bounds: Vec::new(),
            constraints: Vec::new(),
            guard: None,
            effects: Vec::new(),
            effect_lets: Vec::new(),
            oracles: Vec::new(),
        };
        for q in i {
            match q.as_rule() {
                Rule::params => c.args = self.params(q)?,
                Rule::param_box => {
                    for b in q.into_inner() {
                        let span = span_of(&b);
                        let mut bi = b.into_inner();
                        let name = ident(bi.next().expect("name"));
                        let lo = self.expr(bi.next().expect("lo"))?;
                        let hi = self.expr(bi.next().expect("hi"))?;
                        c.bounds.push(Bound { name, lo, hi, span });
                    }
                }
                Rule::constraint => c
                    .constraints
                    .push(self.expr(q.into_inner().next().expect("e"))?),
                Rule::guard => {
                    // A second guard is kept as a conjunction so nothing the author wrote is lost.
                    let g = self.expr(q.into_inner().next().expect("e"))?;
                    c.guard = Some(match c.guard.take() {
                        None => g,
                        Some(prev) => {
                            let span = Span::new(prev.span.start, g.span.end);
                            Expr {
                                kind: ExprKind::Binary(BinOp::And, Box::new(prev), Box::new(g)),
                                span,
                            }
                        }
                    });
                }
                Rule::effect => {
                    for a in q.into_inner() {
                        let rule = a.as_rule();
                        let mut ai = a.into_inner();
                        if rule == Rule::let_stmt {
                            let name = ident(ai.next().expect("name"));
                            let value = self.expr(ai.next().expect("v"))?;
                            c.effect_lets.push(EffectLet {
                                name,
                                value,
                                after: c.effects.len(),
                            });
                            continue;
                        }
                        let target = self.lvalue(ai.next().expect("lv"));
                        let value = self.expr(ai.next().expect("v"))?;
                        c.effects.push(Assign { target, value });
                    }
                }
                Rule::oracle_op => c.oracles.push(self.oracle_op(q)?),
                r => unreachable!("controller part {r:?}"),
            }
        }
        Ok(c)
    }

    fn lvalue(&mut self, p: Pair<Rule>) -> LValue {
        let span = span_of(&p);
        let mut i = p.into_inner();
        let base = ident(i.next().expect("base"));
        LValue {
            base,
            field: i.next().map(ident),
            span,
        }
    }

    fn oracle_op(&mut self, p: Pair<Rule>) -> R<OracleOp> {
        let span = span_of(&p);
        let span = Span::new(span.start, span.start + "oracle".len());
        let mut op = OracleOp {
            name: None,
            extra: Vec::new(),
            pre: Vec::new(),
            distinct: Vec::new(),
            add: Vec::new(),
            del: Vec::new(),
            sample: None,
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::ident => op.name = Some(ident(q)),
                Rule::params => op.extra = self.params(q)?,
                Rule::pre => {
                    for item in q.into_inner() {
                        if item.as_rule() == Rule::distinct {
                            let mut i = item.into_inner();
                            let a = ident(i.next().expect("lhs"));
                            op.distinct.push((a, ident(i.next().expect("rhs"))));
                        } else {
                            op.pre.push(atom(item));
                        }
                    }
                }
                Rule::add => op.add.extend(atoms(q)),
                Rule::del => op.del.extend(atoms(q)),
                Rule::sample => {
                    let mut tries = None;
                    let mut body = None;
                    for s in q.into_inner() {
                        match s.as_rule() {
                            Rule::tries => tries = Some(self.tries(s)),
                            _ => body = Some(self.block(s)?),
                        }
                    }
                    op.sample = Some(Sample {
                        tries,
                        body: body.expect("block"),
                    });
                }
                r => unreachable!("oracle part {r:?}"),
            }
        }
        Ok(op)
    }

    fn tries(&mut self, p: Pair<Rule>) -> Tries {
        let span = span_of(&p);
        Tries {
            n: integer(&p.into_inner().next().expect("n")),
            span,
        }
    }

    fn tasks(&mut self, p: Pair<Rule>) -> R<Tasks> {
        let span = span_of(&p);
        let span = Span::new(span.start, span.start + "tasks".len());
        let mut t = Tasks {
            dists: Vec::new(),
            init: None,
            goal: None,
            extra_blocks: Vec::new(),
            span,
        };
        for q in p.into_inner() {
            match q.as_rule() {
                Rule::distribution => {
                    let mut i = q.into_inner();
                    let name = ident(i.next().expect("name"));
                    let counts = i
                        .map(|c| {
                            let span = span_of(&c);
                            let mut ci = c.into_inner();
                            let ty = ident(ci.next().expect("ty"));
                            let lo = integer(&ci.next().expect("lo"));
                            let hi = ci.next().map(|h| integer(&h)).unwrap_or(lo);
                            Count { ty, lo, hi, span }
                        })
                        .collect();
                    t.dists.push(Distribution { name, counts });
                }
                Rule::init_block | Rule::goal_block => {
                    let is_init = q.as_rule() == Rule::init_block;
                    let bspan = span_of(&q);
                    let mut tries = None;
                    let mut body = None;
                    for s in q.into_inner() {
                        match s.as_rule() {
                            Rule::tries => tries = Some(self.tries(s)),
                            _ => body = Some(self.block(s)?),
                        }
                    }
                    let g = GenBlock {
                        tries,
                        body: body.expect("block"),
                    };
                    let slot = if is_init { &mut t.init } else { &mut t.goal };
                    if slot.is_some() {
                        t.extra_blocks.push(Span::new(bspan.start, bspan.start + 4));
                    } else {
                        *slot = Some(g);
                    }
                }
                r => unreachable!("tasks part {r:?}"),
            }
        }
        Ok(t)
    }

    fn enter(&mut self, span: Span) -> R<()> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            Err(too_deep(span))
        } else {
            Ok(())
        }
    }

    fn block(&mut self, p: Pair<Rule>) -> R<Block> {
        let span = span_of(&p);
        self.enter(span)?;
        let stmts = p.into_inner().map(|s| self.stmt(s)).collect::<R<_>>()?;
        self.depth -= 1;
        Ok(Block { stmts, span })
    }

    fn stmt(&mut self, p: Pair<Rule>) -> R<Stmt> {
        let span = span_of(&p);
        let rule = p.as_rule();
        let mut i = p.into_inner();
        let kind = match rule {
            Rule::let_stmt => {
                let name = ident(i.next().expect("name"));
                StmtKind::Let(name, self.expr(i.next().expect("v"))?)
            }
            Rule::require_stmt => StmtKind::Require(self.expr(i.next().expect("e"))?),
            Rule::achieve_stmt => {
                let mut ai = i.next().expect("atom").into_inner();
                let pred = ident(ai.next().expect("pred"));
                let args = match ai.next() {
                    Some(a) => self.args(a)?,
                    None => Vec::new(),
                };
                StmtKind::Achieve { pred, args }
            }
            Rule::for_stmt => {
                let binder = self.binder(i.next().expect("binder"))?;
                let mut tries = None;
                let mut body = None;
                for s in i {
                    match s.as_rule() {
                        Rule::tries => tries = Some(self.tries(s)),
                        _ => body = Some(self.block(s)?),
                    }
                }
                StmtKind::For {
                    binder,
                    tries,
                    body: body.expect("body"),
                }
            }
            Rule::if_stmt => {
                let cond = self.expr(i.next().expect("cond"))?;
                let then = self.block(i.next().expect("then"))?;
                let otherwise = match i.next() {
                    None => None,
                    Some(e) if e.as_rule() == Rule::if_stmt => {
                        let espan = span_of(&e);
                        self.enter(espan)?;
                        let nested = self.stmt(e)?;
                        self.depth -= 1;
                        Some(Block {
                            stmts: vec![nested],
                            span: espan,
                        })
                    }
                    Some(b) => Some(self.block(b)?),
                };
                StmtKind::If {
                    cond,
                    then,
                    otherwise,
                }
            }
            Rule::set_stmt => {
                let lv = self.lvalue(i.next().expect("lv"));
                StmtKind::Set(lv, self.expr(i.next().expect("v"))?)
            }
            r => unreachable!("stmt {r:?}"),
        };
        Ok(Stmt { kind, span })
    }

    fn binder(&mut self, p: Pair<Rule>) -> R<Binder> {
        let inner = if p.as_rule() == Rule::binder {
            p.into_inner().next().expect("b")
        } else {
            p
        };
        match inner.as_rule() {
            Rule::type_binder => {
                let mut i = inner.into_inner();
                let var = ident(i.next().expect("var"));
                let types = i.next().expect("types").into_inner().map(ident).collect();
                Ok(Binder::Type { var, types })
            }
            _ => {
                let parts: Vec<_> = inner.into_inner().collect();
                let (index, var, list) = match parts.len() {
                    3 => (
                        Some(ident(parts[0].clone())),
                        ident(parts[1].clone()),
                        parts[2].clone(),
                    ),
                    _ => (None, ident(parts[0].clone()), parts[1].clone()),
                };
                let list = match list.as_rule() {
                    Rule::list_source => self.postfixed(list)?,
                    _ => self.expr(list)?,
                };
                Ok(Binder::List {
                    index,
                    var,
                    list: Box::new(list),
                })
            }
        }
    }

    fn args(&mut self, p: Pair<Rule>) -> R<Vec<Expr>> {
        p.into_inner().map(|a| self.expr(a)).collect()
    }

    /// Precedence climbing over the flat `prefix* operand (infix prefix* operand)*` sequence.
    fn expr(&mut self, p: Pair<Rule>) -> R<Expr> {
        let span = span_of(&p);
        self.enter(span)?;
        let tokens: Vec<Pair<Rule>> = p.into_inner().collect();
        let mut pos = 0;
        let e = self.climb(&tokens, &mut pos, 0)?;
        self.depth -= 1;
        Ok(e)
    }

    fn climb(&mut self, t: &[Pair<Rule>], pos: &mut usize, min_prec: u8) -> R<Expr> {
        let mut lhs = self.unary(t, pos)?;
        // Chains deepen the tree even without brackets: `a + b + c` is left-nested.
        let mut chain = 0;
        while let Some(op_pair) = t.get(*pos) {
            let Some((op, prec, right_assoc)) = binop(op_pair.as_rule()) else {
                break;
            };
            if prec < min_prec {
                break;
            }
            *pos += 1;
            let next = if right_assoc { prec } else { prec + 1 };
            self.enter(span_of(op_pair))?;
            let rhs = self.climb(t, pos, next)?;
            self.depth -= 1;
            chain += 1;
            self.enter(span_of(op_pair))?;
            let span = Span::new(lhs.span.start, rhs.span.end);
            lhs = Expr {
                kind: ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)),
                span,
            };
        }
        self.depth -= chain;
        Ok(lhs)
    }

    fn unary(&mut self, t: &[Pair<Rule>], pos: &mut usize) -> R<Expr> {
        let p = t[*pos].clone();
        *pos += 1;
        let op = match p.as_rule() {
            Rule::neg => UnOp::Neg,
            Rule::not => UnOp::Not,
            _ => return self.postfixed(p),
        };
        let start = span_of(&p).start;
        self.enter(span_of(&p))?;
        let operand = self.unary(t, pos)?;
        self.depth -= 1;
        let span = Span::new(start, operand.span.end);
        Ok(Expr {
            kind: ExprKind::Unary(op, Box::new(operand)),
            span,
        })
    }

    fn postfixed(&mut self, p: Pair<Rule>) -> R<Expr> {
        let mut i = p.into_inner();
        let mut e = self.primary(i.next().expect("primary"))?;
        let mut levels = 0;
        for post in i {
            self.enter(span_of(&post))?;
            levels += 1;
            let end = span_of(&post).end;
            let span = Span::new(e.span.start, end);
            e = match post.as_rule() {
                Rule::field => {
                    let name = ident(post.into_inner().next().expect("name"));
                    Expr {
                        kind: ExprKind::Field(Box::new(e), name),
                        span,
                    }
                }
                _ => {
                    let idx = self.expr(post.into_inner().next().expect("index"))?;
                    Expr {
                        kind: ExprKind::Index(Box::new(e), Box::new(idx)),
                        span,
                    }
                }
            };
        }
        self.depth -= levels;
        Ok(e)
    }

    fn primary(&mut self, p: Pair<Rule>) -> R<Expr> {
        let span = span_of(&p);
        let kind = match p.as_rule() {
            Rule::number => ExprKind::Num(p.as_str().parse().unwrap_or(f64::NAN)),
            Rule::boolean => ExprKind::Bool(p.as_str() == "true"),
            Rule::ident => ExprKind::Var(ident(p)),
            Rule::paren => return self.expr(p.into_inner().next().expect("inner")),
            Rule::if_expr => {
                let mut i = p.into_inner();
                let c = self.expr(i.next().expect("c"))?;
                let a = self.expr(i.next().expect("a"))?;
                let b = self.expr(i.next().expect("b"))?;
                ExprKind::If(Box::new(c), Box::new(a), Box::new(b))
            }
            Rule::let_expr => {
                let mut i = p.into_inner();
                let name = ident(i.next().expect("name"));
                let v = self.expr(i.next().expect("v"))?;
                let body = self.expr(i.next().expect("body"))?;
                ExprKind::Let(name, Box::new(v), Box::new(body))
            }
            Rule::quant => {
                let mut i = p.into_inner();
                let kind = match i.next().expect("kind").as_str() {
                    "forall" => QuantKind::Forall,
                    "exists" => QuantKind::Exists,
                    "count" => QuantKind::Count,
                    "sum" => QuantKind::Sum,
                    "min" => QuantKind::Min,
                    "max" => QuantKind::Max,
                    "argmin" => QuantKind::Argmin,
                    _ => QuantKind::Argmax,
                };
                let binder = self.binder(i.next().expect("binder"))?;
                let body = self.expr(i.next().expect("body"))?;
                ExprKind::Quant {
                    kind,
                    binder,
                    body: Box::new(body),
                }
            }
            Rule::call => {
                let mut i = p.into_inner();
                let name = ident(i.next().expect("name"));
                let args = match i.next() {
                    Some(a) => self.args(a)?,
                    None => Vec::new(),
                };
                ExprKind::Call { name, args }
            }
            Rule::list_lit => {
                let items = match p.into_inner().next() {
                    Some(a) => self.args(a)?,
                    None => Vec::new(),
                };
                ExprKind::List(items)
            }
            Rule::list_source => return self.postfixed(p),
            r => unreachable!("primary {r:?}"),
        };
        Ok(Expr { kind, span })
    }
}

fn atoms(p: Pair<Rule>) -> Vec<Atom> {
    p.into_inner()
        .flat_map(|a| a.into_inner())
        .map(atom)
        .collect()
}

/// `key: value` in a settings or `safety` block.
fn setting(s: Pair<Rule>) -> Setting {
    let mut si = s.into_inner();
    let key = ident(si.next().expect("key"));
    let v = si
        .next()
        .expect("value")
        .into_inner()
        .next()
        .expect("value");
    let value_span = span_of(&v);
    let text = v.as_str();
    let value = match v.as_rule() {
        Rule::duration => {
            let (num, scale) = match text.strip_suffix("ms") {
                Some(n) => (n, 1e-3),
                None => (text.trim_end_matches('s'), 1.0),
            };
            SettingValue::Seconds(num.parse::<f64>().unwrap_or(f64::NAN) * scale)
        }
        Rule::number => SettingValue::Number(text.parse().unwrap_or(f64::NAN)),
        Rule::name_list => {
            SettingValue::Names(v.into_inner().map(|n| n.as_str().to_string()).collect())
        }
        _ => SettingValue::Name(text.to_string()),
    };
    Setting {
        key,
        value,
        value_span,
    }
}

fn atom(a: Pair<Rule>) -> Atom {
    let span = span_of(&a);
    let mut i = a.into_inner();
    let pred = ident(i.next().expect("pred"));
    Atom {
        pred,
        args: i.map(ident).collect(),
        span,
    }
}

/// Operator, precedence (higher binds tighter) and right-associativity.
fn binop(rule: Rule) -> Option<(BinOp, u8, bool)> {
    Some(match rule {
        Rule::implies => (BinOp::Implies, 1, true),
        Rule::or => (BinOp::Or, 2, false),
        Rule::and => (BinOp::And, 3, false),
        Rule::eq => (BinOp::Eq, 4, false),
        Rule::ne => (BinOp::Ne, 4, false),
        Rule::lt => (BinOp::Lt, 4, false),
        Rule::le => (BinOp::Le, 4, false),
        Rule::gt => (BinOp::Gt, 4, false),
        Rule::ge => (BinOp::Ge, 4, false),
        Rule::add_op => (BinOp::Add, 5, false),
        Rule::sub => (BinOp::Sub, 5, false),
        Rule::mul => (BinOp::Mul, 6, false),
        Rule::div => (BinOp::Div, 6, false),
        Rule::rem => (BinOp::Rem, 6, false),
        _ => return None,
    })
}
