//! LM-cut (Helmert & Domshlak 2009) with unit costs.
//!
//! Each round computes hmax under the current costs, picks for every operator its
//! precondition choice (the precondition of greatest hmax, or the artificial init node), and
//! builds the justification graph with petgraph: an edge from an operator's precondition choice
//! to each of its add effects. The goal zone is what reaches the artificial goal over
//! zero-cost edges (a reversed, filtered BFS); the cut is every edge from the part reachable
//! from the state without entering the goal zone into the goal zone. Its cheapest operator cost
//! is added to h and subtracted from every operator of the cut, until hmax of the goal is 0.

use crate::ground::{AbstractState, AbstractTask, OpId};
use crate::heuristic::{INF, Relaxed, forward_pass};
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::{Bfs, Dfs, EdgeFiltered, EdgeRef, Reversed};

/// Edge weight of the artificial goal edge.
const GOAL_EDGE: OpId = usize::MAX;

/// LM-cut state reused across evaluations (cost buffer).
pub struct LmCut {
    cost: Vec<u32>,
}

impl LmCut {
    /// Prepares LM-cut for a task.
    pub fn new(task: &AbstractTask) -> Self {
        LmCut {
            cost: vec![1; task.ops.len()],
        }
    }

    /// The LM-cut estimate of `state`; [`INF`] when the goal is relaxed-unreachable.
    pub fn eval(&mut self, task: &AbstractTask, relaxed: &Relaxed, state: &AbstractState) -> u32 {
        if task.goal.is_empty() {
            return 0;
        }
        self.cost.iter_mut().for_each(|c| *c = 1);
        let n = task.facts.len();
        let (init_node, goal_node) = (NodeIndex::new(n), NodeIndex::new(n + 1));
        let mut h: u32 = 0;
        loop {
            let cost = &self.cost;
            let pass = forward_pass(task, relaxed, state, &|o| cost[o], false);
            let hmax = &pass.fact;
            let Some(&top_goal) = task
                .goal
                .iter()
                .max_by_key(|&&g| (hmax[g], std::cmp::Reverse(g)))
            else {
                return h;
            };
            if hmax[top_goal] == INF {
                return INF;
            }
            if hmax[top_goal] == 0 {
                return h;
            }
            let mut graph: DiGraph<(), OpId> = DiGraph::with_capacity(n + 2, task.ops.len() * 2);
            for _ in 0..n + 2 {
                graph.add_node(());
            }
            for (o, op) in task.ops.iter().enumerate() {
                if op.pre.iter().any(|&f| hmax[f] == INF) {
                    continue;
                }
                // Precondition choice: greatest hmax, lowest fact id among ties.
                let src = op
                    .pre
                    .iter()
                    .copied()
                    .max_by_key(|&f| (hmax[f], std::cmp::Reverse(f)))
                    .map(NodeIndex::new)
                    .unwrap_or(init_node);
                for &a in &op.add {
                    graph.add_edge(src, NodeIndex::new(a), o);
                }
            }
            graph.add_edge(NodeIndex::new(top_goal), goal_node, GOAL_EDGE);

            // The goal zone: nodes reaching the goal over zero-cost edges.
            let mut goal_zone = vec![false; n + 2];
            let zero_cost = EdgeFiltered::from_fn(&graph, |e| {
                *e.weight() == GOAL_EDGE || cost[*e.weight()] == 0
            });
            let back = Reversed(&zero_cost);
            let mut bfs = Bfs::new(back, goal_node);
            while let Some(v) = bfs.next(back) {
                goal_zone[v.index()] = true;
            }
            // What the state reaches without entering the goal zone.
            let outside = EdgeFiltered::from_fn(&graph, |e| !goal_zone[e.target().index()]);
            let mut before = vec![false; n + 2];
            let mut dfs = Dfs::new(&outside, init_node);
            dfs.stack
                .extend(state.ones().filter(|&f| f < n).map(NodeIndex::new));
            while let Some(v) = dfs.next(&outside) {
                before[v.index()] = true;
            }
            // The cut.
            let mut cut: Vec<OpId> = graph
                .edge_references()
                .filter(|e| {
                    *e.weight() != GOAL_EDGE
                        && before[e.source().index()]
                        && goal_zone[e.target().index()]
                })
                .map(|e| *e.weight())
                .collect();
            cut.sort_unstable();
            cut.dedup();
            let Some(m) = cut.iter().map(|&o| self.cost[o]).min() else {
                // Cannot happen for a reachable goal; treat as a dead end rather than loop.
                return INF;
            };
            h = h.saturating_add(m);
            for o in cut {
                self.cost[o] -= m;
            }
        }
    }
}
