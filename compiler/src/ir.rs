//! The lowered, executable form of a spec: every name resolved to an index, every expression
//! type-checked, every feature access resolved to an offset in the flat state layout.

use crate::builtins::Builtin;
use crate::types::{FeatureKind, Ty, TypeId, TypeSet};
use crate::value::Value;
use ivntr_grammar::ast::{BinOp, QuantKind, Role, Span, UnOp};

/// Index of a function in [`Domain::functions`].
pub type FnId = usize;
/// Index of a predicate in [`Domain::predicates`].
pub type PredId = usize;
/// Index of a controller in [`Domain::controllers`].
pub type CtrlId = usize;
/// Index of a native in [`Domain::natives`].
pub type NativeId = usize;
/// A local variable slot in the current frame.
pub type Slot = u32;

/// A compiled spec.
#[derive(Clone, Debug)]
pub struct Domain {
    /// The domain's name.
    pub name: String,
    /// Object types in declaration order.
    pub types: Vec<ObjectType>,
    /// Named constants and their values.
    pub constants: Vec<(String, Value)>,
    /// Pure functions.
    pub functions: Vec<Function>,
    /// Natives the spec declares, resolved against the host's registry.
    pub natives: Vec<NativeRef>,
    /// Predicates of every role, in declaration order.
    pub predicates: Vec<Predicate>,
    /// Controllers in declaration order.
    pub controllers: Vec<Controller>,
    /// Oracle operators, in controller order.
    pub operators: Vec<Operator>,
    /// Task distributions and generators.
    pub tasks: TaskGen,
    /// Planning defaults.
    pub plan: PlanSettings,
    /// Learner settings from the `learn` block (`None`: the learner's default).
    pub learn: LearnSettings,
    /// How states are drawn (`render { ... }`).
    pub render: RenderHints,
}

impl Domain {
    /// Object type names by id.
    pub fn type_names(&self) -> Vec<String> {
        self.types.iter().map(|t| t.name.clone()).collect()
    }
    /// Looks up an object type by name.
    pub fn type_id(&self, name: &str) -> Option<TypeId> {
        self.types.iter().position(|t| t.name == name)
    }
    /// Looks up a predicate by name.
    pub fn pred_id(&self, name: &str) -> Option<PredId> {
        self.predicates.iter().position(|p| p.name == name)
    }
    /// Looks up a controller by name.
    pub fn controller_id(&self, name: &str) -> Option<CtrlId> {
        self.controllers.iter().position(|c| c.name == name)
    }
}

/// An object type and its feature layout.
#[derive(Clone, Debug)]
pub struct ObjectType {
    /// The type's name.
    pub name: String,
    /// Features in declaration order, with their offsets.
    pub features: Vec<Feature>,
    /// Floats per object of this type.
    pub width: usize,
}

impl ObjectType {
    /// Per float of an object's block, whether it belongs to an observed feature
    /// ([`Feature::observed`]).
    pub fn observed_floats(&self) -> Vec<bool> {
        let mut out = vec![true; self.width];
        for f in self.features.iter().filter(|f| !f.observed) {
            out[f.offset..f.offset + f.kind.width()].fill(false);
        }
        out
    }
    /// Looks up a feature by name.
    pub fn feature(&self, name: &str) -> Option<&Feature> {
        self.features.iter().find(|f| f.name == name)
    }
    /// Flat column names, in layout order.
    pub fn columns(&self) -> Vec<String> {
        self.features
            .iter()
            .flat_map(|f| f.kind.column_names(&f.name))
            .collect()
    }
}

/// A feature of an object type.
#[derive(Clone, Debug)]
pub struct Feature {
    /// The feature's name.
    pub name: String,
    /// Its kind.
    pub kind: FeatureKind,
    /// First float of the feature within the object's block.
    pub offset: usize,
    /// Where it is declared.
    pub span: Span,
    /// Whether learned networks read it. An `unobserved` feature is state the simulator keeps
    /// and the spec's own predicates, controllers and samplers read, but which a robot's
    /// sensors would not give (Engrave's relief parameters, whose point cloud is what is
    /// seen): every network input reads it as 0 and encodes nothing from it.
    pub observed: bool,
}

/// Where a feature lives for each object type a variable may have (unions need one per type).
pub type FeatureSlots = Box<[Option<(usize, FeatureKind)>]>;

/// A typed expression.
#[derive(Clone, Debug)]
pub struct Expr {
    /// What to compute.
    pub kind: ExprKind,
    /// Where it was written, for runtime errors.
    pub span: Span,
}

/// What an expression computes.
#[derive(Clone, Debug)]
pub enum ExprKind {
    /// A constant.
    Const(Value),
    /// A local variable.
    Local(Slot),
    /// An object's feature.
    Feature(Box<Expr>, FeatureSlots),
    /// A component of a vector or pose.
    Component(Box<Expr>, usize),
    /// `-e`, `!e`
    Unary(UnOp, Box<Expr>),
    /// `a op b`
    Binary(BinOp, Box<Expr>, Box<Expr>),
    /// `if c then a else b`
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `let x = v in body`
    Let(Slot, Box<Expr>, Box<Expr>),
    /// Quantifiers and aggregates.
    Quant {
        /// Which.
        kind: QuantKind,
        /// The bound variable.
        var: Slot,
        /// The position variable of list binders.
        index: Option<Slot>,
        /// What it ranges over.
        domain: QuantDomain,
        /// The body.
        body: Box<Expr>,
    },
    /// A pure function.
    Call(FnId, Vec<Expr>),
    /// A predicate's classifier.
    Pred(PredId, Vec<Expr>),
    /// A builtin.
    Builtin(Builtin, Vec<Expr>),
    /// A native.
    Native(NativeId, Vec<Expr>),
    /// `e[i]` on a vector, cloud or list.
    Index(Box<Expr>, Box<Expr>),
    /// `[a, b]` of numbers.
    VecLit(Vec<Expr>),
    /// `[a, b]` of other values.
    ListLit(Vec<Expr>),
    /// Every object of these types, in task order.
    ObjectsOf(TypeSet),
    /// How many objects of these types the task has.
    NumOf(TypeSet),
}

/// The range of a quantifier.
#[derive(Clone, Debug)]
pub enum QuantDomain {
    /// Objects of these types, in task order.
    Types(TypeSet),
    /// The elements of a list.
    List(Box<Expr>),
}

/// A pure function.
#[derive(Clone, Debug)]
pub struct Function {
    /// Its name.
    pub name: String,
    /// Parameter types (slots `0..n`).
    pub params: Vec<Ty>,
    /// Result type.
    pub ret: Ty,
    /// Frame size.
    pub slots: u32,
    /// The body; `None` only while compiling (recursion is rejected).
    pub body: Option<Expr>,
}

/// A native, resolved by name against the host registry.
#[derive(Clone, Debug)]
pub struct NativeRef {
    /// The registered name.
    pub name: String,
    /// The implementation.
    pub func: crate::natives::NativeFn,
}

/// A predicate.
#[derive(Clone, Debug)]
pub struct Predicate {
    /// Its name.
    pub name: String,
    /// Its role.
    pub role: Role,
    /// Argument names and types (slots `0..n`).
    pub params: Vec<(String, TypeId)>,
    /// Frame size.
    pub slots: u32,
    /// The classifier.
    pub body: Expr,
}

/// A continuous parameter with its box bounds.
#[derive(Clone, Debug)]
pub struct ParamBound {
    /// The parameter's name.
    pub name: String,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
}

/// `coeffs · params <= rhs`.
#[derive(Clone, Debug)]
pub struct LinearConstraint {
    /// One coefficient per parameter.
    pub coeffs: Vec<f64>,
    /// The bound.
    pub rhs: f64,
}

/// One feature assignment of a controller.
#[derive(Clone, Debug)]
pub struct Effect {
    /// The argument whose feature is assigned.
    pub arg: usize,
    /// The feature (the argument has a single type).
    pub offset: usize,
    /// Its kind.
    pub kind: FeatureKind,
    /// The new value, computed on the pre-state.
    pub value: Expr,
}

/// A controller. Frame layout: object arguments, then parameters, then locals.
#[derive(Clone, Debug)]
pub struct Controller {
    /// Its name.
    pub name: String,
    /// Object arguments.
    pub args: Vec<(String, TypeId)>,
    /// Continuous parameters.
    pub params: Vec<ParamBound>,
    /// Linear constraints over the parameters.
    pub constraints: Vec<LinearConstraint>,
    /// When false the step is a no-op.
    pub guard: Option<Expr>,
    /// The effect block's `let` bindings, evaluated in order on the pre-state before the
    /// assignments (which may read them).
    pub lets: Vec<(Slot, Expr)>,
    /// Simultaneous assignments.
    pub effects: Vec<Effect>,
    /// Frame size for the guard and effects.
    pub slots: u32,
}

/// A lifted atom over an operator's variables.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct LiftedAtom {
    /// The predicate.
    pub pred: PredId,
    /// Indices into the operator's variables.
    pub args: Vec<usize>,
}

/// An oracle operator. Its variables are the controller's arguments, then the extras.
#[derive(Clone, Debug)]
pub struct Operator {
    /// Its name.
    pub name: String,
    /// The controller it explains.
    pub controller: CtrlId,
    /// Variable names and types.
    pub vars: Vec<(String, TypeId)>,
    /// Preconditions.
    pub pre: Vec<LiftedAtom>,
    /// Pairs of variables that must name different objects.
    pub distinct: Vec<(usize, usize)>,
    /// Add effects.
    pub add: Vec<LiftedAtom>,
    /// Delete effects.
    pub del: Vec<LiftedAtom>,
    /// The sampler; `None` for parameterless controllers.
    pub sampler: Option<Sampler>,
}

/// A sampler program. Frame layout: operator variables, then parameters, then locals.
#[derive(Clone, Debug)]
pub struct Sampler {
    /// Statements.
    pub body: Vec<Stmt>,
    /// Whole-block retries.
    pub tries: u64,
    /// Frame size.
    pub slots: u32,
}

/// A statement of a sampler or task generator.
#[derive(Clone, Debug)]
pub struct Stmt {
    /// What to do.
    pub kind: StmtKind,
    /// Where it was written.
    pub span: Span,
}

/// Statement kinds.
#[derive(Clone, Debug)]
pub enum StmtKind {
    /// Assigns a local (also `let`, and parameters in samplers).
    SetLocal(Slot, Expr),
    /// Assigns an object's feature.
    SetFeature {
        /// The object.
        obj: Expr,
        /// Where the feature lives per type.
        slots: FeatureSlots,
        /// The value.
        value: Expr,
    },
    /// Rejects the innermost retry scope when false.
    Require(Expr),
    /// Adds a goal atom.
    Achieve(PredId, Vec<Expr>),
    /// A loop.
    For {
        /// The variable.
        var: Slot,
        /// The position variable (list loops).
        index: Option<Slot>,
        /// What it ranges over.
        domain: QuantDomain,
        /// Retries per iteration; `None` makes the loop no retry scope.
        tries: Option<u64>,
        /// The body.
        body: Vec<Stmt>,
    },
    /// A branch.
    If(Expr, Vec<Stmt>, Vec<Stmt>),
}

/// `train` or `test`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Dist {
    /// The training distribution (demonstrations).
    Train,
    /// The held-out, larger distribution.
    Test,
}

impl Dist {
    /// The keyword.
    pub fn name(self) -> &'static str {
        match self {
            Dist::Train => "train",
            Dist::Test => "test",
        }
    }
}

/// Object counts per type: inclusive ranges.
#[derive(Clone, Debug, Default)]
pub struct Counts(pub Vec<(TypeId, u64, u64)>);

/// How tasks are generated.
#[derive(Clone, Debug, Default)]
pub struct TaskGen {
    /// Counts of the training distribution.
    pub train: Option<Counts>,
    /// Counts of the test distribution.
    pub test: Option<Counts>,
    /// Initial features: statements, retries, frame size.
    pub init: Option<GenProgram>,
    /// Goal atoms.
    pub goal: Option<GenProgram>,
}

/// A task generator block.
#[derive(Clone, Debug)]
pub struct GenProgram {
    /// Statements.
    pub body: Vec<Stmt>,
    /// Whole-block retries.
    pub tries: u64,
    /// Frame size.
    pub slots: u32,
}

/// Planning defaults of the domain (`plan { ... }`).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct PlanSettings {
    /// Wall-clock budget per task, seconds.
    pub timeout: f64,
    /// Samples per skeleton step.
    pub samples_per_step: u64,
    /// Skeletons tried per task.
    pub skeletons: u64,
    /// Most controller steps in a plan.
    pub horizon: u64,
}

/// How `ivntr plan --render` draws the domain's states, from the spec's `render` block.
/// Without one, every object with a pose feature is drawn plainly at its first pose.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderHints {
    /// `legged: TYPE`: objects of this type are legged robots, drawn with the robot's
    /// footprint at the type's first pose feature (the body) and, when it has a second, that
    /// as the hand, joined to the body.
    pub legged: Option<TypeId>,
    /// `platform: TYPE`: objects of this type are square platforms.
    pub platform: Option<TypeId>,
    /// `platform_size: NUMBER | CONST`: the platforms' side, metres (default 0.5).
    pub platform_size: f64,
    /// `done: [FEATURE, ...]`: an object with one of these features above 0.5 is drawn
    /// filled (measured, achieved).
    pub done: Vec<String>,
    /// `held: [FEATURE, ...]`: an object with one of these features above 0.5 is drawn dashed.
    pub held: Vec<String>,
    /// `regions: [CONST, ...]`: allowed regions, each a `vec[8]` constant of four corners.
    pub regions: Vec<[[f64; 2]; 4]>,
    /// `side: TYPE`: the state is drawn from the side (x to the right, z up) by the points of
    /// this type's first cloud feature, instead of from above.
    pub side: Option<TypeId>,
}

impl Default for RenderHints {
    fn default() -> Self {
        RenderHints {
            legged: None,
            platform: None,
            platform_size: 0.5,
            done: Vec::new(),
            held: Vec::new(),
            regions: Vec::new(),
            side: None,
        }
    }
}

/// The keys of a `render` block.
pub const RENDER_KEYS: &[&str] = &[
    "legged",
    "platform",
    "platform_size",
    "done",
    "held",
    "regions",
    "side",
];

/// Settings of predicate invention given by a spec's `learn` block; each overrides the
/// learner's default for every group of its arity.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LearnSettings {
    /// Oracle demonstrations to learn from when a command is not told (`ivntr run --demos`):
    /// a data budget, not a prior.
    pub demos: Option<u64>,
    /// Effect vectors trained per unary group.
    pub unary_budget: Option<u64>,
    /// Effect vectors trained per binary group.
    pub binary_budget: Option<u64>,
    /// Training steps of a unary candidate.
    pub unary_steps: Option<u64>,
    /// Training steps of a binary candidate.
    pub binary_steps: Option<u64>,
    /// Hidden width of unary classifiers.
    pub unary_hidden: Option<u64>,
    /// Hidden width of binary classifiers.
    pub binary_hidden: Option<u64>,
    /// Initial level cap of the effect-vector tree.
    pub max_level: Option<u64>,
    /// Acceptance: summed guidance below this.
    pub guidance: Option<f64>,
    /// Acceptance: validation loss below this.
    pub loss: Option<f64>,
}

/// The keys of a `learn` block.
pub const LEARN_KEYS: &[&str] = &[
    "demos",
    "unary_budget",
    "binary_budget",
    "unary_steps",
    "binary_steps",
    "unary_hidden",
    "binary_hidden",
    "max_level",
    "guidance",
    "loss",
];

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            timeout: 10.0,
            samples_per_step: 10,
            skeletons: 8,
            horizon: 100,
        }
    }
}
