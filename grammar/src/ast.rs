//! The spanned syntax tree of an `.ivn` spec.
//!
//! Every node carries the byte span of the source text it came from, so the compiler can point
//! its diagnostics at the exact token. The tree is purely syntactic: names are not resolved and
//! nothing is type-checked here.

/// A half-open byte range `[start, end)` into the spec's source text.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// First byte of the node.
    pub start: usize,
    /// One past the last byte of the node.
    pub end: usize,
}

impl Span {
    /// A span from `start` to `end`.
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// Length in bytes.
    pub fn len(&self) -> usize {
        self.end - self.start
    }
    /// Whether the span covers no byte.
    pub fn is_empty(&self) -> bool {
        self.end == self.start
    }
}

/// A name as written, with where it was written.
#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    /// The name.
    pub name: String,
    /// Where it appears.
    pub span: Span,
}

/// A whole spec: `domain NAME` followed by items.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    /// The domain's name.
    pub domain: Ident,
    /// Top-level items in source order.
    pub items: Vec<Item>,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    /// `const NAME = expr`
    Const(ConstDecl),
    /// `type NAME { feature: kind, ... }`
    Type(TypeDecl),
    /// `fn NAME(params) -> ty = expr`
    Fn(FnDecl),
    /// `native fn NAME(params) -> ty`: implemented in Rust and registered by name.
    Native(NativeDecl),
    /// `goal|static|given|oracle NAME(params) = expr`
    Pred(PredDecl),
    /// `controller NAME(params) { ... }`
    Controller(Controller),
    /// `tasks { ... }`
    Tasks(Tasks),
    /// `plan { ... }` or `learn { ... }`
    Settings(Settings),
}

/// `const NAME = expr`
#[derive(Clone, Debug, PartialEq)]
pub struct ConstDecl {
    /// The constant's name.
    pub name: Ident,
    /// Its value; must be evaluable at compile time.
    pub value: Expr,
}

/// An object type with named features.
#[derive(Clone, Debug, PartialEq)]
pub struct TypeDecl {
    /// The type's name.
    pub name: Ident,
    /// Features in declaration order (this order fixes the feature layout).
    pub features: Vec<FeatureDecl>,
}

/// One feature of an object type.
#[derive(Clone, Debug, PartialEq)]
pub struct FeatureDecl {
    /// Its name.
    pub name: Ident,
    /// Its kind, written as a type.
    pub ty: TypeExpr,
    /// Where `unobserved` was written: the simulator and the spec's own predicates read the
    /// feature, no learned network does.
    pub unobserved: Option<Span>,
}

/// A pure function over the expression language.
#[derive(Clone, Debug, PartialEq)]
pub struct FnDecl {
    /// The function's name.
    pub name: Ident,
    /// Typed parameters.
    pub params: Vec<Param>,
    /// Declared result type.
    pub ret: TypeExpr,
    /// Body.
    pub body: Expr,
}

/// A function implemented in Rust by the host (see `ivntr-domains`).
#[derive(Clone, Debug, PartialEq)]
pub struct NativeDecl {
    /// The registered name.
    pub name: Ident,
    /// Typed parameters, checked against the registered signature.
    pub params: Vec<Param>,
    /// Declared result type, checked against the registered signature.
    pub ret: TypeExpr,
    /// The whole declaration.
    pub span: Span,
}

/// The role a predicate plays.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Role {
    /// Appears in task goals; given to the learner.
    Goal,
    /// Never changes; given to the learner.
    Static,
    /// Dynamic and given to the learner.
    Given,
    /// The reference abstraction: demonstrations, the Oracle baseline and reports only.
    Oracle,
}

impl Role {
    /// The keyword that introduces the role.
    pub fn keyword(self) -> &'static str {
        match self {
            Role::Goal => "goal",
            Role::Static => "static",
            Role::Given => "given",
            Role::Oracle => "oracle",
        }
    }
}

/// A predicate: typed arguments and a boolean classifier.
#[derive(Clone, Debug, PartialEq)]
pub struct PredDecl {
    /// Its role.
    pub role: Role,
    /// Span of the role keyword.
    pub role_span: Span,
    /// The predicate's name.
    pub name: Ident,
    /// Typed arguments.
    pub params: Vec<Param>,
    /// The classifier.
    pub body: Expr,
}

/// `name: ty`
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The name.
    pub name: Ident,
    /// Its type.
    pub ty: TypeExpr,
}

/// A written type.
#[derive(Clone, Debug, PartialEq)]
pub struct TypeExpr {
    /// What was written.
    pub kind: TypeExprKind,
    /// Where.
    pub span: Span,
}

/// The shapes a written type can take.
#[derive(Clone, Debug, PartialEq)]
pub enum TypeExprKind {
    /// A name (`real`, `pose3`, an object type) or a union of object types `a | b`.
    Named(Vec<Ident>),
    /// `vec[N]`
    Vec(usize),
    /// `cloud[N]`: N points of 3 coordinates.
    Cloud(usize),
    /// `list[T]`
    List(Box<TypeExpr>),
}

/// A controller: the robot's parametrised skill with its dynamics and oracle knowledge.
#[derive(Clone, Debug, PartialEq)]
pub struct Controller {
    /// The controller's name.
    pub name: Ident,
    /// Typed object arguments.
    pub args: Vec<Param>,
    /// The continuous parameter box, in declaration order.
    pub bounds: Vec<Bound>,
    /// Linear constraints over the parameters (`constraint a*x + y <= c`).
    pub constraints: Vec<Expr>,
    /// When false the step is a no-op.
    pub guard: Option<Expr>,
    /// Simultaneous feature assignments, evaluated on the pre-state.
    pub effects: Vec<Assign>,
    /// `let` bindings of the effect block, in order, each with the number of assignments
    /// written before it (it is in scope for the assignments after it).
    pub effect_lets: Vec<EffectLet>,
    /// Oracle operators explaining this controller.
    pub oracles: Vec<OracleOp>,
}

/// `let x = e` inside an `effect` block: a value (often a random draw) shared by the
/// assignments after it, so one noise sample can move a body and the hand it carries.
#[derive(Clone, Debug, PartialEq)]
pub struct EffectLet {
    /// The bound name.
    pub name: Ident,
    /// Its value, evaluated on the pre-state.
    pub value: Expr,
    /// How many assignments precede it in the block.
    pub after: usize,
}

/// `x in [lo, hi]`
#[derive(Clone, Debug, PartialEq)]
pub struct Bound {
    /// The parameter's name.
    pub name: Ident,
    /// Lower bound (a constant expression).
    pub lo: Expr,
    /// Upper bound (a constant expression).
    pub hi: Expr,
    /// The whole bound.
    pub span: Span,
}

/// `target = value`
#[derive(Clone, Debug, PartialEq)]
pub struct Assign {
    /// What is assigned.
    pub target: LValue,
    /// The new value.
    pub value: Expr,
}

/// `name` or `obj.feature`
#[derive(Clone, Debug, PartialEq)]
pub struct LValue {
    /// The variable.
    pub base: Ident,
    /// The feature, when assigning an object's feature.
    pub field: Option<Ident>,
    /// The whole target.
    pub span: Span,
}

/// An oracle operator: lifted STRIPS over oracle, given and goal predicates, and its sampler.
#[derive(Clone, Debug, PartialEq)]
pub struct OracleOp {
    /// Its name; the controller's name when omitted.
    pub name: Option<Ident>,
    /// Extra typed variables beyond the controller's arguments.
    pub extra: Vec<Param>,
    /// Preconditions.
    pub pre: Vec<Atom>,
    /// `x != y` preconditions: the two variables name different objects.
    pub distinct: Vec<(Ident, Ident)>,
    /// Add effects.
    pub add: Vec<Atom>,
    /// Delete effects.
    pub del: Vec<Atom>,
    /// Sampler of the controller's parameters.
    pub sample: Option<Sample>,
    /// The `oracle` keyword, for diagnostics.
    pub span: Span,
}

/// A lifted atom `P(x, y)` over variables.
#[derive(Clone, Debug, PartialEq)]
pub struct Atom {
    /// The predicate.
    pub pred: Ident,
    /// Variables.
    pub args: Vec<Ident>,
    /// The whole atom.
    pub span: Span,
}

/// `sample [tries N] { ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Bound on rejection retries.
    pub tries: Option<Tries>,
    /// Statements assigning every parameter.
    pub body: Block,
}

/// `tries N`
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tries {
    /// The bound.
    pub n: u64,
    /// Where it was written.
    pub span: Span,
}

/// `{ stmt; ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct Block {
    /// Statements in order.
    pub stmts: Vec<Stmt>,
    /// The braces and everything in them.
    pub span: Span,
}

/// A statement of a sampler or task generator.
#[derive(Clone, Debug, PartialEq)]
pub struct Stmt {
    /// What kind.
    pub kind: StmtKind,
    /// Where.
    pub span: Span,
}

/// Statement kinds.
#[derive(Clone, Debug, PartialEq)]
pub enum StmtKind {
    /// `let x = e`
    Let(Ident, Expr),
    /// `require e`: reject and redraw the innermost retry scope when false.
    Require(Expr),
    /// `achieve P(args)`: add a goal atom.
    Achieve {
        /// The goal predicate.
        pred: Ident,
        /// Its object arguments.
        args: Vec<Expr>,
    },
    /// `for binder [tries N] { ... }`
    For {
        /// The loop variable and what it ranges over.
        binder: Binder,
        /// Bound on retries of one iteration.
        tries: Option<Tries>,
        /// The body.
        body: Block,
    },
    /// `if e { ... } else { ... }`
    If {
        /// Condition.
        cond: Expr,
        /// Taken when true.
        then: Block,
        /// Taken when false (`else if` is a nested `If` in a one-statement block).
        otherwise: Option<Block>,
    },
    /// `x = e` or `obj.feature = e`
    Set(LValue, Expr),
}

/// A bound variable and its range.
#[derive(Clone, Debug, PartialEq)]
pub enum Binder {
    /// `x: a | b`: every object of these types, in task order.
    Type {
        /// The variable.
        var: Ident,
        /// The object types.
        types: Vec<Ident>,
    },
    /// `[i,] x in list`
    List {
        /// Optional position variable.
        index: Option<Ident>,
        /// The element variable.
        var: Ident,
        /// The list.
        list: Box<Expr>,
    },
}

/// An expression node.
#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    /// What kind.
    pub kind: ExprKind,
    /// Where.
    pub span: Span,
}

/// Unary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UnOp {
    /// `-e`
    Neg,
    /// `!e`
    Not,
}

/// Binary operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    /// `=>`
    Implies,
    /// `||`
    Or,
    /// `&&`
    And,
    /// `==`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `%`
    Rem,
}

impl BinOp {
    /// The operator as written.
    pub fn symbol(self) -> &'static str {
        match self {
            BinOp::Implies => "=>",
            BinOp::Or => "||",
            BinOp::And => "&&",
            BinOp::Eq => "==",
            BinOp::Ne => "!=",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Rem => "%",
        }
    }
}

/// Quantifier kinds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QuantKind {
    /// Every element satisfies the body.
    Forall,
    /// Some element satisfies the body.
    Exists,
    /// How many elements satisfy the body.
    Count,
    /// Sum of the body over the elements.
    Sum,
    /// Least value of the body (+inf when empty).
    Min,
    /// Greatest value of the body (-inf when empty).
    Max,
    /// The element with the least value of the body.
    Argmin,
    /// The element with the greatest value of the body.
    Argmax,
}

/// Expression kinds.
#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    /// A number literal.
    Num(f64),
    /// `true` / `false`
    Bool(bool),
    /// A variable, constant or parameter.
    Var(Ident),
    /// `f(args)`: function, predicate, builtin or native.
    Call {
        /// The callee.
        name: Ident,
        /// Arguments.
        args: Vec<Expr>,
    },
    /// `-e`, `!e`
    Unary(UnOp, Box<Expr>),
    /// `a op b`
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `e.name`: a feature of an object, or a component of a pose or vector.
    Field(Box<Expr>, Ident),
    /// `e[i]`
    Index(Box<Expr>, Box<Expr>),
    /// `if c then a else b`
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `let x = v in body`
    Let(Ident, Box<Expr>, Box<Expr>),
    /// `forall x: T. body` and the other quantifiers.
    Quant {
        /// Which quantifier.
        kind: QuantKind,
        /// The bound variable.
        binder: Binder,
        /// The body.
        body: Box<Expr>,
    },
    /// `[a, b, c]`: a vector of numbers or a list of other values.
    List(Vec<Expr>),
    /// Stands in for a subtree that was rejected (too deep); the parse reported it.
    Error,
}

/// `tasks { train {...} test {...} init {...} goal {...} }`
#[derive(Clone, Debug, PartialEq)]
pub struct Tasks {
    /// The distributions (`train`, `test`).
    pub dists: Vec<Distribution>,
    /// How initial features are drawn.
    pub init: Option<GenBlock>,
    /// How goal atoms are built.
    pub goal: Option<GenBlock>,
    /// Spans of `init` or `goal` blocks beyond the first of each (an error).
    pub extra_blocks: Vec<Span>,
    /// The `tasks` keyword.
    pub span: Span,
}

/// A generator block with its retry bound.
#[derive(Clone, Debug, PartialEq)]
pub struct GenBlock {
    /// Bound on whole-block retries.
    pub tries: Option<Tries>,
    /// The statements.
    pub body: Block,
}

/// `train { type: n, type: lo..=hi }`
#[derive(Clone, Debug, PartialEq)]
pub struct Distribution {
    /// `train` or `test`.
    pub name: Ident,
    /// Object counts per type.
    pub counts: Vec<Count>,
}

/// `type: n` or `type: lo..=hi` (inclusive).
#[derive(Clone, Debug, PartialEq)]
pub struct Count {
    /// The object type.
    pub ty: Ident,
    /// Fewest objects.
    pub lo: u64,
    /// Most objects.
    pub hi: u64,
    /// The whole count.
    pub span: Span,
}

/// `plan { key: value, ... }`, `learn { ... }` or `render { ... }`
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// `plan`, `learn` or `render`.
    pub kind: Ident,
    /// Entries in order.
    pub entries: Vec<Setting>,
}

/// `key: value`
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The key.
    pub key: Ident,
    /// The value.
    pub value: SettingValue,
    /// Where the value is.
    pub value_span: Span,
}

/// A setting's value.
#[derive(Clone, Debug, PartialEq)]
pub enum SettingValue {
    /// A plain number.
    Number(f64),
    /// A duration, in seconds.
    Seconds(f64),
    /// A name.
    Name(String),
    /// A list of names, `[a, b]`.
    Names(Vec<String>),
}

/// A robot file: `robot NAME for DOMAIN`, then what the robot observes, its safety limits and
/// the skills each controller of the domain becomes.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotFile {
    /// The robot's name.
    pub name: Ident,
    /// The domain it is for.
    pub domain: Ident,
    /// `observe { key: type.feature, ... }` entries, in order, over every `observe` block.
    pub observe: Vec<ObserveItem>,
    /// `safety { key: value, ... }` entries, in order, over every `safety` block.
    pub safety: Vec<Setting>,
    /// `Controller(a, b) => skill(a), ...` lines, in order, over every `skills` block.
    pub skills: Vec<SkillMap>,
    /// Where the `skills` blocks are (empty when there is none).
    pub skills_spans: Vec<Span>,
}

/// `key: type.feature` (or `key: feature`): which feature of the state an observed quantity
/// overwrites.
#[derive(Clone, Debug, PartialEq)]
pub struct ObserveItem {
    /// What the robot reports (`body`, `hand`, `gripper`, `held`).
    pub key: Ident,
    /// The type, or the feature when no type is written.
    pub first: Ident,
    /// The feature, after the `.`.
    pub feature: Option<Ident>,
    /// The whole entry.
    pub span: Span,
}

/// `Controller(a, b) => skill(a), skill(a, b)`
#[derive(Clone, Debug, PartialEq)]
pub struct SkillMap {
    /// The controller.
    pub controller: Ident,
    /// Names for its arguments, in order.
    pub params: Vec<Ident>,
    /// The skills, in the order they are sent.
    pub skills: Vec<SkillCall>,
    /// The whole line.
    pub span: Span,
}

/// `skill(a, b)`
#[derive(Clone, Debug, PartialEq)]
pub struct SkillCall {
    /// The skill's name.
    pub name: Ident,
    /// Its arguments, names of the controller's arguments.
    pub args: Vec<Ident>,
    /// The whole call.
    pub span: Span,
}
