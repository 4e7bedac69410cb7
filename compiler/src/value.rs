//! Runtime values of the expression language.

use smallvec::SmallVec;
use std::sync::Arc;

/// Index of an object within a task, in task order.
pub type ObjId = u32;

/// Inline storage for vectors: the common 2- and 3-vectors never allocate.
pub type VecVal = SmallVec<[f64; 4]>;

/// A value.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// A real number.
    Num(f64),
    /// A truth value.
    Bool(bool),
    /// An object of the task.
    Obj(ObjId),
    /// A vector.
    Vec(VecVal),
    /// x, y, theta.
    Pose2([f64; 3]),
    /// x, y, z, qw, qx, qy, qz.
    Pose3([f64; 7]),
    /// Points, x y z each, point-major.
    Cloud(Arc<[f64]>),
    /// A list.
    List(Arc<[Value]>),
}

impl Value {
    /// The number inside (the type checker guarantees the variant).
    pub fn num(&self) -> f64 {
        match self {
            Value::Num(x) => *x,
            Value::Bool(b) => *b as u8 as f64,
            _ => f64::NAN,
        }
    }
    /// The truth value inside.
    pub fn bool(&self) -> bool {
        match self {
            Value::Bool(b) => *b,
            Value::Num(x) => *x != 0.0,
            _ => false,
        }
    }
    /// The object inside.
    pub fn obj(&self) -> ObjId {
        match self {
            Value::Obj(o) => *o,
            _ => u32::MAX,
        }
    }
    /// The components of a vector-like value.
    pub fn floats(&self) -> &[f64] {
        match self {
            Value::Vec(v) => v,
            Value::Pose2(p) => p,
            Value::Pose3(p) => p,
            Value::Cloud(c) => c,
            Value::Num(x) => std::slice::from_ref(x),
            _ => &[],
        }
    }
    /// The elements of a list.
    pub fn list(&self) -> &[Value] {
        match self {
            Value::List(l) => l,
            _ => &[],
        }
    }
}
