//! The incremental LM-cut against the textbook per-round recomputation (`planner/src/lmcut.rs`
//! before hmax became incremental, kept here as the oracle): the same estimate on random tasks
//! and on states reached from their initial states.

use crate::heuristics::{Lcg, task};
use ivntr_planner::heuristic::{INF, Relaxed};
use ivntr_planner::lmcut::LmCut;

/// The per-round recomputation the incremental form must agree with exactly.
mod textbook {
    use ivntr_planner::ground::{AbstractState, AbstractTask, OpId};
    use ivntr_planner::heuristic::{INF, PassBuffers, Relaxed};
    use petgraph::graph::{DiGraph, NodeIndex};
    use petgraph::visit::{Bfs, Dfs, EdgeFiltered, EdgeRef, Reversed};

    /// Edge weight of the artificial goal edges.
    const GOAL_EDGE: OpId = usize::MAX;

    /// LM-cut as `planner/src/lmcut.rs` computed it before hmax became incremental: a full
    /// hmax pass and an explicit petgraph justification graph every round.
    pub struct Textbook {
        graph: DiGraph<(), OpId>,
        cost: Vec<u32>,
        /// Precondition choice of each operator this round, as a node.
        pcf: Vec<NodeIndex>,
        pass: PassBuffers,
        goal_zone: Vec<bool>,
        before: Vec<bool>,
        cut: Vec<OpId>,
    }

    impl Textbook {
        /// Prepares LM-cut for a task.
        pub fn new(task: &AbstractTask) -> Self {
            let n = task.facts.len();
            let init = NodeIndex::new(n);
            let graph = DiGraph::with_capacity(n + 2, task.ops.len() * 2 + 1);
            Textbook {
                graph,
                cost: vec![1; task.ops.len()],
                pcf: vec![init; task.ops.len()],
                pass: PassBuffers::default(),
                goal_zone: vec![false; n + 2],
                before: vec![false; n + 2],
                cut: Vec::new(),
            }
        }

        /// The LM-cut estimate of `state`; [`INF`] when the goal is relaxed-unreachable.
        pub fn eval(
            &mut self,
            task: &AbstractTask,
            relaxed: &Relaxed,
            state: &AbstractState,
        ) -> u32 {
            if task.goal.is_empty() {
                return 0;
            }
            self.cost.iter_mut().for_each(|c| *c = 1);
            let n = task.facts.len();
            let (init_node, goal_node) = (NodeIndex::new(n), NodeIndex::new(n + 1));
            let mut h: u32 = 0;
            loop {
                let cost = &self.cost;
                self.pass.run(task, relaxed, state, &|o| cost[o], false);
                let hmax = &self.pass.fact;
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
                // Precondition choices: greatest hmax, lowest fact id among ties. Operators with an
                // unreached precondition keep no edge (their choice is the goal node, never a source).
                for (o, op) in task.ops.iter().enumerate() {
                    self.pcf[o] = if op.pre.iter().any(|&f| hmax[f] == INF) {
                        goal_node
                    } else {
                        op.pre
                            .iter()
                            .copied()
                            .max_by_key(|&f| (hmax[f], std::cmp::Reverse(f)))
                            .map(NodeIndex::new)
                            .unwrap_or(init_node)
                    };
                }
                self.graph.clear();
                for _ in 0..n + 2 {
                    self.graph.add_node(());
                }
                for (o, op) in task.ops.iter().enumerate() {
                    if self.pcf[o] != goal_node {
                        for &a in &op.add {
                            self.graph.add_edge(self.pcf[o], NodeIndex::new(a), o);
                        }
                    }
                }
                self.graph
                    .add_edge(NodeIndex::new(top_goal), goal_node, GOAL_EDGE);
                let cost = &self.cost;
                // The goal zone: nodes reaching the goal over zero-cost justification edges.
                self.goal_zone.iter_mut().for_each(|z| *z = false);
                let zero_cost = EdgeFiltered::from_fn(&self.graph, |e| {
                    *e.weight() == GOAL_EDGE || cost[*e.weight()] == 0
                });
                let back = Reversed(&zero_cost);
                let mut bfs = Bfs::new(back, goal_node);
                while let Some(v) = bfs.next(back) {
                    self.goal_zone[v.index()] = true;
                }
                // What the state reaches over justification edges without entering the goal zone.
                let goal_zone = &self.goal_zone;
                self.before.iter_mut().for_each(|b| *b = false);
                let outside =
                    EdgeFiltered::from_fn(&self.graph, |e| !goal_zone[e.target().index()]);
                let mut dfs = Dfs::new(&outside, init_node);
                dfs.stack
                    .extend(state.ones().filter(|&f| f < n).map(NodeIndex::new));
                while let Some(v) = dfs.next(&outside) {
                    self.before[v.index()] = true;
                }
                // The cut: justification edges from before the goal zone into it, i.e. operators whose
                // precondition choice comes before the zone and that add a fact inside it. (Walking
                // the operators is cheaper than scanning every edge of the graph.)
                let before = &self.before;
                self.cut.clear();
                for (o, op) in task.ops.iter().enumerate() {
                    let src = self.pcf[o].index();
                    if src < before.len() && before[src] && op.add.iter().any(|&a| goal_zone[a]) {
                        self.cut.push(o);
                    }
                }
                self.cut.sort_unstable();
                self.cut.dedup();
                let Some(m) = self.cut.iter().map(|&o| self.cost[o]).min() else {
                    // Cannot happen for a reachable goal; a dead end rather than a loop.
                    return INF;
                };
                h = h.saturating_add(m);
                for &o in &self.cut {
                    self.cost[o] -= m;
                }
            }
        }
    }
}

#[test]
fn the_incremental_estimate_is_the_textbook_one() {
    let mut r = Lcg(11);
    let (mut finite, mut deep) = (0, 0);
    for _ in 0..2000 {
        let n = 6 + r.below(30) as usize;
        let some = |r: &mut Lcg, k: u64| -> Vec<usize> {
            let mut v: Vec<usize> = (0..k).map(|_| r.below(n as u64) as usize).collect();
            v.sort_unstable();
            v.dedup();
            v
        };
        let ops: Vec<(Vec<usize>, Vec<usize>, Vec<usize>)> = (0..(4 + r.below(60)))
            .map(|_| {
                let (pk, ak, dk) = (r.below(4), 1 + r.below(3), r.below(2));
                (some(&mut r, pk), some(&mut r, ak), some(&mut r, dk))
            })
            .collect();
        let ops_ref: Vec<(&[usize], &[usize], &[usize])> = ops
            .iter()
            .map(|(p, a, d)| (&p[..], &a[..], &d[..]))
            .collect();
        let init: Vec<usize> = (0..n).filter(|_| r.below(4) == 0).collect();
        let k = 1 + r.below(6);
        let goal = some(&mut r, k);
        let t = task(n, &ops_ref, &init, &goal);
        let relaxed = Relaxed::new(&t);
        let mut fast = LmCut::new(&t);
        let mut slow = textbook::Textbook::new(&t);
        // The initial state and a few states reached from it, each evaluator reused, so that
        // buffers left by one evaluation cannot leak into the next.
        let mut state = t.init.clone();
        for step in 0..4 {
            let (a, b) = (
                fast.eval(&t, &relaxed, &state),
                slow.eval(&t, &relaxed, &state),
            );
            assert_eq!(a, b, "step {step}: {ops:?} {init:?} {goal:?}");
            if a != INF {
                finite += 1;
                deep += usize::from(a >= 3);
            }
            let applicable: Vec<usize> = (0..t.ops.len())
                .filter(|&o| t.applicable(o, &state))
                .collect();
            if applicable.is_empty() {
                break;
            }
            state = t.apply(
                applicable[r.below(applicable.len() as u64) as usize],
                &state,
            );
        }
    }
    assert!(
        finite > 500 && deep > 100,
        "enough non-trivial estimates: {finite}, {deep}"
    );
}
