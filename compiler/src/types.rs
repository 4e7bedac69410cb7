//! Value types of the expression language and the feature layout of object types.

use std::fmt;

/// Index of an object type in declaration order.
pub type TypeId = usize;

/// A set of object types (a union such as `satellite | object`), as a bit mask.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct TypeSet(pub u64);

impl TypeSet {
    /// Most object types a spec may declare.
    pub const MAX_TYPES: usize = 64;
    /// The set of one type.
    pub fn one(t: TypeId) -> Self {
        TypeSet(1 << t)
    }
    /// Whether `t` is in the set.
    pub fn contains(self, t: TypeId) -> bool {
        t < 64 && self.0 & (1 << t) != 0
    }
    /// Whether every type of `other` is in `self`.
    pub fn includes(self, other: TypeSet) -> bool {
        other.0 & !self.0 == 0
    }
    /// The union.
    pub fn union(self, other: TypeSet) -> Self {
        TypeSet(self.0 | other.0)
    }
    /// Members in increasing order.
    pub fn iter(self) -> impl Iterator<Item = TypeId> {
        (0..64).filter(move |&t| self.contains(t))
    }
    /// The single member, if there is exactly one.
    pub fn single(self) -> Option<TypeId> {
        (self.0.count_ones() == 1).then(|| self.0.trailing_zeros() as usize)
    }
}

/// The kind of a feature, which fixes how many floats it occupies in the flat layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureKind {
    /// One float.
    Real,
    /// `id`: one float naming an object (an index, compared only for equality). Reads as a
    /// `real`; the learner gives networks whether two ids are equal, never the id's value,
    /// whose magnitude means nothing and whose range grows with the object count.
    Id,
    /// `vec[N]`: N floats.
    Vec(usize),
    /// `pose2`: x, y, theta.
    Pose2,
    /// `pose3`: x, y, z, qw, qx, qy, qz (unit quaternion, scalar first).
    Pose3,
    /// `cloud[N]`: N points, x y z each, point-major.
    Cloud(usize),
}

impl FeatureKind {
    /// Floats this feature occupies.
    pub fn width(self) -> usize {
        match self {
            FeatureKind::Real | FeatureKind::Id => 1,
            FeatureKind::Vec(n) => n,
            FeatureKind::Pose2 => 3,
            FeatureKind::Pose3 => 7,
            FeatureKind::Cloud(n) => 3 * n,
        }
    }
    /// The value type of reading the feature.
    pub fn ty(self) -> Ty {
        match self {
            FeatureKind::Real | FeatureKind::Id => Ty::Real,
            FeatureKind::Vec(n) => Ty::Vec(n),
            FeatureKind::Pose2 => Ty::Pose2,
            FeatureKind::Pose3 => Ty::Pose3,
            FeatureKind::Cloud(n) => Ty::Cloud(n),
        }
    }
    /// Names of the flat columns, `name` for scalars and `name.part` otherwise.
    pub fn column_names(self, name: &str) -> Vec<String> {
        let parts: Vec<String> = match self {
            FeatureKind::Real | FeatureKind::Id => return vec![name.to_string()],
            FeatureKind::Vec(n) => (0..n).map(|i| i.to_string()).collect(),
            FeatureKind::Pose2 => ["x", "y", "theta"].map(String::from).to_vec(),
            FeatureKind::Pose3 => ["x", "y", "z", "qw", "qx", "qy", "qz"]
                .map(String::from)
                .to_vec(),
            FeatureKind::Cloud(n) => (0..n)
                .flat_map(|i| ["x", "y", "z"].map(|c| format!("{i}.{c}")))
                .collect(),
        };
        parts.into_iter().map(|p| format!("{name}.{p}")).collect()
    }
}

/// A static type of the expression language.
#[derive(Clone, Debug, PartialEq)]
pub enum Ty {
    /// A real number.
    Real,
    /// A truth value.
    Bool,
    /// A vector of N reals.
    Vec(usize),
    /// An SE(2) pose.
    Pose2,
    /// An SE(3) pose.
    Pose3,
    /// A point cloud of N points.
    Cloud(usize),
    /// An object of one of these types.
    Obj(TypeSet),
    /// A list.
    List(Box<Ty>),
    /// A list of unknown element type (the empty list literal).
    EmptyList,
    /// Stands for a subexpression that already failed to check; compatible with everything so
    /// one mistake gives one diagnostic.
    Error,
}

impl Ty {
    /// Whether a value of type `self` may be used where `expected` is wanted.
    pub fn fits(&self, expected: &Ty) -> bool {
        match (self, expected) {
            (Ty::Error, _) | (_, Ty::Error) => true,
            (Ty::Obj(a), Ty::Obj(b)) => b.includes(*a),
            (Ty::EmptyList, Ty::List(_)) => true,
            (Ty::List(a), Ty::List(b)) => a.fits(b),
            (a, b) => a == b,
        }
    }
    /// Whether this is a number (or unknown).
    pub fn is_real(&self) -> bool {
        matches!(self, Ty::Real | Ty::Error)
    }
    /// Whether this is a truth value (or unknown).
    pub fn is_bool(&self) -> bool {
        matches!(self, Ty::Bool | Ty::Error)
    }
}

/// Displays a type with the spec's object type names.
pub struct TyDisplay<'a> {
    /// The type.
    pub ty: &'a Ty,
    /// Object type names, by id.
    pub names: &'a [String],
}

impl fmt::Display for TyDisplay<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.ty {
            Ty::Real => write!(f, "real"),
            Ty::Bool => write!(f, "bool"),
            Ty::Vec(n) => write!(f, "vec[{n}]"),
            Ty::Pose2 => write!(f, "pose2"),
            Ty::Pose3 => write!(f, "pose3"),
            Ty::Cloud(n) => write!(f, "cloud[{n}]"),
            Ty::Obj(s) => {
                let names: Vec<&str> = s
                    .iter()
                    .map(|t| self.names.get(t).map(|n| n.as_str()).unwrap_or("?"))
                    .collect();
                write!(f, "{}", names.join(" | "))
            }
            Ty::List(e) => write!(
                f,
                "list[{}]",
                TyDisplay {
                    ty: e,
                    names: self.names
                }
            ),
            Ty::EmptyList => write!(f, "list"),
            Ty::Error => write!(f, "?"),
        }
    }
}
