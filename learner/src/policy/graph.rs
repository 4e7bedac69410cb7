//! A state and a goal as the graph the GNN baseline reads (reference: predicators'
//! `_graphify_single_input`, §5.1 of `predicators-reference.md`).
//!
//! One node per object, in task order. A node's row is the object's type (one-hot), its raw
//! features, the given unary atoms that hold for it and the goal's unary atoms about it. An
//! edge exists for each ordered pair of objects that some given binary atom (holding now, or
//! in the goal) relates in either direction; its row is those atoms, forwards and reversed,
//! now and in the goal. The global row is the nullary atoms, now and in the goal. "Given"
//! means every spec predicate the learner is given (goal, static and given roles, never the
//! oracle's); predicates of more than two arguments are left out, as the reference does.
//!
//! Deviations: raw features have one column per (type, float) rather than one per feature
//! *name* shared across types (a satellite's `x` and an object's `x` are different columns
//! here), so no two types' features are mixed in one column; point-cloud features are left out
//! of the row (thousands of floats per object; the point-cloud encoder of Engrave is separate).

use crate::selection::given_predicates;
use ivntr_compiler::abstraction::tuples;
use ivntr_compiler::eval::{Machine, RuntimeError};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::{GroundAtom, State};
use ivntr_compiler::types::{FeatureKind, TypeId};
use std::collections::BTreeMap;

/// Where each part of a node, edge and global row lives, for one domain.
#[derive(Clone, Debug, PartialEq)]
pub struct GraphLayout {
    /// Object types (the one-hot's width).
    pub types: usize,
    /// Per type: the first raw-feature column of its objects, and which floats of an object's
    /// block go there, in order.
    raw: Vec<(usize, Vec<usize>)>,
    /// Raw-feature columns in all.
    raw_width: usize,
    /// Given spec predicates of one, two and no arguments.
    unary: Vec<usize>,
    binary: Vec<usize>,
    nullary: Vec<usize>,
    /// Width of a node row.
    pub node_dim: usize,
    /// Width of an edge row (at least 1).
    pub edge_dim: usize,
    /// Width of the global row (at least 1).
    pub global_dim: usize,
    /// Argument slots: the most object arguments of any controller.
    pub slots: usize,
    /// Controllers (the global output's width).
    pub controllers: usize,
}

/// One encoded graph: rows of floats, edges as (sender, receiver) node indices.
#[derive(Clone, Debug, PartialEq)]
pub struct Graph {
    /// Nodes (objects).
    pub nodes: usize,
    /// `nodes × node_dim` floats.
    pub node_rows: Vec<f32>,
    /// Per edge its sender and receiver.
    pub edges: Vec<(u32, u32)>,
    /// `edges × edge_dim` floats.
    pub edge_rows: Vec<f32>,
    /// `global_dim` floats.
    pub global_row: Vec<f32>,
}

impl GraphLayout {
    /// The layout of `domain`'s graphs.
    pub fn new(domain: &Domain) -> Self {
        let mut raw = Vec::new();
        let mut col = 0;
        for ty in &domain.types {
            let floats: Vec<usize> = ty
                .features
                .iter()
                .filter(|f| f.observed && !matches!(f.kind, FeatureKind::Cloud(_)))
                .flat_map(|f| f.offset..f.offset + f.kind.width())
                .collect();
            raw.push((col, floats.clone()));
            col += floats.len();
        }
        let (mut unary, mut binary, mut nullary) = (Vec::new(), Vec::new(), Vec::new());
        for p in given_predicates(domain) {
            match domain.predicates[p].params.len() {
                0 => nullary.push(p),
                1 => unary.push(p),
                2 => binary.push(p),
                _ => {}
            }
        }
        let types = domain.types.len();
        GraphLayout {
            types,
            node_dim: types + col + 2 * unary.len(),
            edge_dim: (4 * binary.len()).max(1),
            global_dim: (2 * nullary.len()).max(1),
            raw,
            raw_width: col,
            unary,
            binary,
            nullary,
            slots: domain
                .controllers
                .iter()
                .map(|c| c.args.len())
                .max()
                .unwrap_or(0),
            controllers: domain.controllers.len(),
        }
    }

    /// Width of the part of a node row that describes the state (type, raw features, the
    /// given unary atoms that hold); the goal's unary atoms follow it.
    pub fn state_width(&self) -> usize {
        self.types + self.raw_width + self.unary.len()
    }

    /// The graph of `state` with `goal` (atoms in the spec's predicate ids).
    pub fn encode(
        &self,
        machine: &mut Machine<'_>,
        state: &State,
        goal: &[GroundAtom],
    ) -> Result<Graph, RuntimeError> {
        let domain = machine.domain;
        let objects = &state.objects;
        let n = objects.len();
        let d = self.node_dim;
        let mut node_rows = vec![0.0f32; n * d];
        for o in 0..n {
            let t: TypeId = objects.types[o];
            let row = &mut node_rows[o * d..(o + 1) * d];
            row[t] = 1.0;
            let (start, floats) = &self.raw[t];
            let block = state.object(o as u32);
            for (k, &f) in floats.iter().enumerate() {
                row[self.types + start + k] = block[f] as f32;
            }
        }
        let unary_at = |i: usize| self.types + self.raw_width + i;
        let nu = self.unary.len();
        let nb = self.binary.len();
        let mut global_row = vec![0.0f32; self.global_dim];
        let mut edges: BTreeMap<(u32, u32), Vec<f32>> = BTreeMap::new();
        let mut edge = |a: u32, b: u32, k: usize| {
            edges
                .entry((a, b))
                .or_insert_with(|| vec![0.0; self.edge_dim])[k] = 1.0;
        };
        // Atoms that hold now.
        for (i, &p) in self.unary.iter().enumerate() {
            for args in tuples(&arg_types(domain, p), state) {
                if machine.predicate(p, &args, state)? {
                    node_rows[args[0] as usize * d + unary_at(i)] = 1.0;
                }
            }
        }
        for (i, &p) in self.binary.iter().enumerate() {
            for args in tuples(&arg_types(domain, p), state) {
                if machine.predicate(p, &args, state)? {
                    edge(args[0], args[1], i);
                    edge(args[1], args[0], nb + i);
                }
            }
        }
        for (i, &p) in self.nullary.iter().enumerate() {
            if machine.predicate(p, &[], state)? {
                global_row[i] = 1.0;
            }
        }
        // The goal's atoms.
        for g in goal {
            if let Some(i) = self.unary.iter().position(|&p| p == g.pred) {
                if let Some(&o) = g.args.first() {
                    node_rows[o as usize * d + unary_at(nu + i)] = 1.0;
                }
            } else if let Some(i) = self.binary.iter().position(|&p| p == g.pred) {
                edge(g.args[0], g.args[1], 2 * nb + i);
                edge(g.args[1], g.args[0], 3 * nb + i);
            } else if let Some(i) = self.nullary.iter().position(|&p| p == g.pred) {
                global_row[self.nullary.len() + i] = 1.0;
            }
        }
        let mut edge_rows = Vec::with_capacity(edges.len() * self.edge_dim);
        let mut pairs = Vec::with_capacity(edges.len());
        for ((a, b), row) in edges {
            pairs.push((a, b));
            edge_rows.extend(row);
        }
        Ok(Graph {
            nodes: n,
            node_rows,
            edges: pairs,
            edge_rows,
            global_row,
        })
    }
}

fn arg_types(domain: &Domain, p: usize) -> Vec<TypeId> {
    domain.predicates[p]
        .params
        .iter()
        .map(|(_, t)| *t)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ivntr_compiler::state::Objects;
    use std::sync::Arc;

    const SPEC: &str = r#"
domain tiny
type robot { x: real }
type box { x: real, held: real }
goal Holding(r: robot, b: box) = b.held > 0.5
goal Done() = false
static Left(b: box) = b.x < 0.5
oracle Near(r: robot, b: box) = abs(r.x - b.x) < 0.1
controller Grab(r: robot, b: box) {
  guard abs(r.x - b.x) < 0.1
  effect { b.held = 1 }
}
"#;

    #[test]
    fn a_state_becomes_nodes_edges_and_goal_marks() {
        let domain = ivntr_compiler::compile(SPEC, &ivntr_compiler::natives::Natives::new())
            .domain
            .expect("the spec compiles");
        let layout = GraphLayout::new(&domain);
        // Types 2; raw columns: robot.x, box.x, box.held; unary Left (now, goal).
        assert_eq!(layout.node_dim, 2 + 3 + 2);
        // Binary Holding: forwards, reversed, goal, goal reversed. Nullary Done twice.
        assert_eq!((layout.edge_dim, layout.global_dim), (4, 2));
        assert_eq!((layout.slots, layout.controllers), (2, 1));
        let objects = Arc::new(Objects::new(&domain, &[1, 2]));
        let mut state = State::zeroed(objects);
        // robot0.x = 0.2; box0 (x 0.3, held); box1 (x 0.9).
        state.data = vec![0.2, 0.3, 1.0, 0.9, 0.0];
        let holding = domain.pred_id("Holding").expect("Holding");
        let goal = [GroundAtom {
            pred: holding,
            args: vec![0, 2],
        }];
        let mut m = Machine::new(&domain);
        let g = layout.encode(&mut m, &state, &goal).expect("encodes");
        assert_eq!(g.nodes, 3);
        let row = |o: usize| &g.node_rows[o * 7..(o + 1) * 7];
        assert_eq!(row(0), &[1.0, 0.0, 0.2, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(row(1), &[0.0, 1.0, 0.0, 0.3, 1.0, 1.0, 0.0]);
        assert_eq!(row(2), &[0.0, 1.0, 0.0, 0.9, 0.0, 0.0, 0.0]);
        // Holding(robot0, box0) now; Holding(robot0, box1) in the goal.
        assert_eq!(g.edges, vec![(0, 1), (0, 2), (1, 0), (2, 0)]);
        assert_eq!(
            g.edge_rows,
            vec![
                1.0, 0.0, 0.0, 0.0, // robot0 → box0: holds
                0.0, 0.0, 1.0, 0.0, // robot0 → box2: goal
                0.0, 1.0, 0.0, 0.0, // box0 → robot0: reversed
                0.0, 0.0, 0.0, 1.0, // box2 → robot0: goal reversed
            ]
        );
        assert_eq!(g.global_row, vec![0.0, 0.0]);
    }
}
