//! Object-centric states: each object has a type and a block of floats in the flat layout.
//!
//! Layout (stable; the learner consumes it): objects in task order (object types in
//! declaration order, objects of a type by index), and within an object its features in
//! declaration order, each taking [`crate::types::FeatureKind::width`] floats.

use crate::ir::{Domain, PredId};
use crate::types::TypeId;
use crate::value::ObjId;
use std::sync::Arc;

/// The objects of a task: names, types, and where each object's floats start.
#[derive(Clone, Debug, PartialEq)]
pub struct Objects {
    /// Names (`satellite0`, ...), by object id.
    pub names: Vec<String>,
    /// Types, by object id.
    pub types: Vec<TypeId>,
    /// Offset of each object's first float.
    pub offsets: Vec<usize>,
    /// Objects of each type, in task order.
    pub by_type: Vec<Vec<ObjId>>,
    /// Position of each object among the objects of its type.
    pub index_in_type: Vec<u32>,
    /// Floats in a state.
    pub width: usize,
}

impl Objects {
    /// Lays out `counts[t]` objects of each type `t`, named `{type}{index}`.
    pub fn new(domain: &Domain, counts: &[usize]) -> Self {
        let named = domain
            .types
            .iter()
            .enumerate()
            .flat_map(|(t, ty)| {
                (0..counts.get(t).copied().unwrap_or(0))
                    .map(move |i| (format!("{}{i}", ty.name), t))
            })
            .collect();
        Self::named(domain, named)
    }

    /// Lays out named objects. They are put in layout order (by type, stably), so the order
    /// of `objects` within a type is kept.
    pub fn named(domain: &Domain, mut objects: Vec<(String, TypeId)>) -> Self {
        objects.sort_by_key(|(_, t)| *t);
        let mut o = Objects {
            names: Vec::new(),
            types: Vec::new(),
            offsets: Vec::new(),
            by_type: vec![Vec::new(); domain.types.len()],
            index_in_type: Vec::new(),
            width: 0,
        };
        for (name, t) in objects {
            let id = o.names.len() as ObjId;
            o.index_in_type.push(o.by_type[t].len() as u32);
            o.names.push(name);
            o.types.push(t);
            o.offsets.push(o.width);
            o.by_type[t].push(id);
            o.width += domain.types[t].width;
        }
        o
    }
    /// Number of objects.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// Whether there are no objects.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Looks an object up by name.
    pub fn by_name(&self, name: &str) -> Option<ObjId> {
        self.names
            .iter()
            .position(|n| n == name)
            .map(|i| i as ObjId)
    }
}

/// A state: the task's objects and the flat feature vector.
#[derive(Clone, Debug, PartialEq)]
pub struct State {
    /// The objects (shared by every state of a task).
    pub objects: Arc<Objects>,
    /// Features of all objects, in layout order.
    pub data: Vec<f64>,
}

impl State {
    /// All features zero.
    pub fn zeroed(objects: Arc<Objects>) -> Self {
        let data = vec![0.0; objects.width];
        State { objects, data }
    }
    /// The floats of one object.
    pub fn object(&self, o: ObjId) -> &[f64] {
        let start = self.objects.offsets[o as usize];
        let end = self
            .objects
            .offsets
            .get(o as usize + 1)
            .copied()
            .unwrap_or(self.data.len());
        &self.data[start..end]
    }
}

/// A ground atom `P(o1, o2)`.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GroundAtom {
    /// The predicate.
    pub pred: PredId,
    /// Its objects.
    pub args: Vec<ObjId>,
}

impl GroundAtom {
    /// `P(a, b)` with names.
    pub fn display(&self, domain: &Domain, objects: &Objects) -> String {
        let args: Vec<&str> = self
            .args
            .iter()
            .map(|&o| objects.names[o as usize].as_str())
            .collect();
        format!("{}({})", domain.predicates[self.pred].name, args.join(", "))
    }
}

/// A task: the initial state and the goal atoms.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    /// The initial state.
    pub init: State,
    /// Goal atoms, all of which must hold at the end.
    pub goal: Vec<GroundAtom>,
}
