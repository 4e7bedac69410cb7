//! Skeleton search over abstract states: A* or GBFS, unit costs, seeded tie-breaking.
//!
//! The search tree is a petgraph graph whose edges are the ground operators applied, so a
//! skeleton is the edge path from the root to a goal node. [`SkeletonSearch`] is resumable:
//! each call to [`SkeletonSearch::next_skeleton`] continues the same search and yields the next
//! goal node in priority order, so the k-th skeleton is the k-th best the search finds.
//!
//! Ties in priority go to the node with the lower heuristic (the deeper one under A*), then to
//! a random key drawn from the search's seeded RNG. A state is expanded again only when reached
//! by a strictly cheaper path (duplicate detection); the reference has no closed list at all,
//! which on Satellites makes its A* expand thousands of interleavings (24/50 solved in 5 s).

use crate::ground::{AbstractState, AbstractTask, OpId};
use crate::heuristic::{Heuristic, HeuristicKind, INF};
use ivntr_compiler::eval::Rng;
use petgraph::Direction;
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;
use rand::{RngExt, SeedableRng};
use std::cmp::Reverse;
use std::collections::{BinaryHeap, HashMap};
use std::time::Instant;

/// The search algorithm.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algorithm {
    /// Best-first on g + h.
    Astar,
    /// Greedy best-first on h.
    Gbfs,
}

/// An open-list entry: (priority, h, random key, insertion order, node); smallest first.
type OpenEntry = (u32, u32, u64, u64, NodeIndex);

/// A search node.
#[derive(Clone, Debug)]
struct Node {
    state: AbstractState,
    g: u32,
}

/// Counters of a search.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SearchStats {
    /// Nodes expanded.
    pub expanded: u64,
    /// Nodes created (pushed).
    pub created: u64,
    /// Heuristic evaluations (a state's value is cached).
    pub evaluated: u64,
    /// Skeletons yielded.
    pub skeletons: u64,
}

/// Why the search yields no further skeleton.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchEnd {
    /// Every reachable node was expanded.
    Exhausted,
    /// The deadline passed.
    Timeout,
    /// The skeleton limit was reached.
    Limit,
    /// The expansion limit was reached ([`SkeletonSearch::limit_expansions`]).
    NodeLimit,
}

/// A resumable skeleton generator.
pub struct SkeletonSearch<'t> {
    task: &'t AbstractTask,
    heuristic: Heuristic<'t>,
    algorithm: Algorithm,
    tree: DiGraph<Node, OpId>,
    /// Min-heap on (priority, h, random key, insertion order).
    open: BinaryHeap<Reverse<OpenEntry>>,
    best_g: HashMap<AbstractState, u32>,
    h_cache: HashMap<AbstractState, u32>,
    rng: Rng,
    max_skeletons: u64,
    max_expanded: u64,
    max_created: u64,
    horizon: u32,
    /// Whether a state is expanded again only when reached by a cheaper path.
    duplicates: bool,
    /// Counters so far.
    pub stats: SearchStats,
}

impl<'t> SkeletonSearch<'t> {
    /// Starts a search from the task's initial state.
    pub fn new(
        task: &'t AbstractTask,
        kind: HeuristicKind,
        algorithm: Algorithm,
        seed: u64,
        max_skeletons: u64,
        horizon: u64,
    ) -> Self {
        let mut s = SkeletonSearch {
            task,
            heuristic: Heuristic::new(kind, task),
            algorithm,
            tree: DiGraph::new(),
            open: BinaryHeap::new(),
            best_g: HashMap::new(),
            h_cache: HashMap::new(),
            rng: Rng::seed_from_u64(seed),
            max_skeletons,
            max_expanded: u64::MAX,
            max_created: u64::MAX,
            horizon: horizon.min(u32::MAX as u64) as u32,
            duplicates: true,
            stats: SearchStats::default(),
        };
        let root = s.tree.add_node(Node {
            state: task.init.clone(),
            g: 0,
        });
        s.push(root);
        s
    }

    fn h(&mut self, state: &AbstractState) -> u32 {
        if let Some(&h) = self.h_cache.get(state) {
            return h;
        }
        self.stats.evaluated += 1;
        let h = self.heuristic.eval(state);
        self.h_cache.insert(state.clone(), h);
        h
    }

    fn push(&mut self, n: NodeIndex) {
        let (state, g) = {
            let node = &self.tree[n];
            (node.state.clone(), node.g)
        };
        let h = self.h(&state);
        if h == INF {
            return; // a dead end: nothing below it reaches the goal
        }
        self.best_g.insert(state, g);
        let prio = match self.algorithm {
            Algorithm::Astar => g.saturating_add(h),
            Algorithm::Gbfs => h,
        };
        self.stats.created += 1;
        let key = self.rng.random::<u64>();
        self.open
            .push(Reverse((prio, h, key, self.stats.created, n)));
    }

    /// The ground operators from the root to `n`.
    fn path(&self, mut n: NodeIndex) -> Vec<OpId> {
        let mut ops = Vec::new();
        while let Some(e) = self.tree.edges_directed(n, Direction::Incoming).next() {
            ops.push(*e.weight());
            n = e.source();
        }
        ops.reverse();
        ops
    }

    /// Stops the search once it has expanded `n` nodes in all (over every skeleton): a budget
    /// that, unlike a deadline, gives the same answer on a busy machine as on an idle one.
    pub fn limit_expansions(&mut self, n: u64) {
        self.max_expanded = n;
    }

    /// Stops the search, as [`SkeletonSearch::limit_expansions`] does, once it has created `n`
    /// nodes: the tree holds every node it created, so this bounds its memory.
    pub fn limit_created(&mut self, n: u64) {
        self.max_created = n;
    }

    /// Switches duplicate detection off, as in the reference (an ablation: every path to a
    /// state is expanded, bounded by the horizon). Call before the first skeleton.
    pub fn without_duplicate_detection(&mut self) {
        self.duplicates = false;
    }

    /// The next skeleton, or why there is none. `deadline: None` searches without a clock
    /// (bounded by the expansion limit, the horizon and the skeleton limit only).
    pub fn next_skeleton(&mut self, deadline: Option<Instant>) -> Result<Vec<OpId>, SearchEnd> {
        if self.stats.skeletons >= self.max_skeletons {
            return Err(SearchEnd::Limit);
        }
        while let Some(Reverse((_, _, _, _, n))) = self.open.pop() {
            let late = || deadline.is_some_and(|d| Instant::now() >= d);
            if self.stats.expanded.is_multiple_of(16) && late() {
                self.open.push(Reverse((0, 0, 0, 0, n)));
                return Err(SearchEnd::Timeout);
            }
            if self.stats.expanded >= self.max_expanded || self.stats.created >= self.max_created {
                self.open.push(Reverse((0, 0, 0, 0, n)));
                return Err(SearchEnd::NodeLimit);
            }
            let (state, g) = {
                let node = &self.tree[n];
                (node.state.clone(), node.g)
            };
            // A cheaper path to this state was found after this node was queued.
            if self.duplicates && self.best_g.get(&state).is_some_and(|&b| b < g) {
                continue;
            }
            if self.task.is_goal(&state) {
                self.stats.skeletons += 1;
                return Ok(self.path(n));
            }
            if g >= self.horizon {
                continue;
            }
            self.stats.expanded += 1;
            for op in 0..self.task.ops.len() {
                if !self.task.applicable(op, &state) {
                    continue;
                }
                let next = self.task.apply(op, &state);
                if self.duplicates && self.best_g.get(&next).is_some_and(|&b| b <= g + 1) {
                    continue;
                }
                let child = self.tree.add_node(Node {
                    state: next,
                    g: g + 1,
                });
                self.tree.add_edge(n, child, op);
                self.push(child);
            }
        }
        Err(SearchEnd::Exhausted)
    }
}
