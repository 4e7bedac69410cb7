//! Task-planning heuristics over the delete relaxation, with unit operator costs:
//! goal count, hadd, hmax, hFF and LM-cut (the reference default).

use crate::ground::{AbstractState, AbstractTask, FactId, OpId};
use crate::lmcut::LmCut;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Cost standing for "unreachable".
pub const INF: u32 = u32::MAX;

/// Which heuristic guides the search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeuristicKind {
    /// Goal atoms not yet true.
    GoalCount,
    /// Additive relaxed cost.
    Hadd,
    /// Max relaxed cost (admissible).
    Hmax,
    /// Size of a relaxed plan extracted from hadd's supporters.
    Hff,
    /// Landmark cut (admissible; the reference's default).
    LmCut,
}

impl HeuristicKind {
    /// Every kind, for tests and help.
    pub const ALL: [HeuristicKind; 5] = [
        HeuristicKind::GoalCount,
        HeuristicKind::Hadd,
        HeuristicKind::Hmax,
        HeuristicKind::Hff,
        HeuristicKind::LmCut,
    ];
}

/// The relaxed task: for each fact, the operators that need it.
#[derive(Clone, Debug)]
pub struct Relaxed {
    /// Operators whose preconditions include each fact.
    pub consumers: Vec<Vec<OpId>>,
    /// Number of distinct preconditions per operator.
    pub num_pre: Vec<u32>,
    /// Operators without preconditions.
    pub free: Vec<OpId>,
}

impl Relaxed {
    /// Indexes a task.
    pub fn new(task: &AbstractTask) -> Self {
        let mut consumers = vec![Vec::new(); task.facts.len()];
        let mut num_pre = Vec::with_capacity(task.ops.len());
        let mut free = Vec::new();
        for (o, op) in task.ops.iter().enumerate() {
            for &f in &op.pre {
                consumers[f].push(o);
            }
            num_pre.push(op.pre.len() as u32);
            if op.pre.is_empty() {
                free.push(o);
            }
        }
        Relaxed {
            consumers,
            num_pre,
            free,
        }
    }
}

/// Fact costs and best supporters of one forward pass.
pub struct Pass {
    /// Cost of each fact.
    pub fact: Vec<u32>,
    /// The operator that first reached each fact at its cost.
    pub supporter: Vec<Option<OpId>>,
}

/// A generalised Dijkstra pass: fact cost = min over achievers of (combine(pre costs) + cost).
/// `combine` is `max` for hmax and saturating `+` for hadd.
pub fn forward_pass(
    task: &AbstractTask,
    relaxed: &Relaxed,
    state: &AbstractState,
    cost: &dyn Fn(OpId) -> u32,
    additive: bool,
) -> Pass {
    let mut buffers = PassBuffers::default();
    buffers.run(task, relaxed, state, cost, additive);
    Pass {
        fact: buffers.fact,
        supporter: buffers.supporter,
    }
}

/// Reusable buffers of [`forward_pass`]: the heuristics call it once per state (LM-cut once
/// per round), and allocation showed up in profiles.
#[derive(Default)]
pub struct PassBuffers {
    /// Cost of each fact after [`PassBuffers::run`].
    pub fact: Vec<u32>,
    /// The operator that first reached each fact at its cost.
    pub supporter: Vec<Option<OpId>>,
    remaining: Vec<u32>,
    acc: Vec<u32>,
    done: Vec<bool>,
    heap: BinaryHeap<Reverse<(u32, FactId)>>,
    /// Bucket queue for the max case, whose costs are small integers.
    buckets: Vec<Vec<FactId>>,
}

impl PassBuffers {
    /// Runs the pass, leaving costs in `fact` and supporters in `supporter`.
    pub fn run(
        &mut self,
        task: &AbstractTask,
        relaxed: &Relaxed,
        state: &AbstractState,
        cost: &dyn Fn(OpId) -> u32,
        additive: bool,
    ) {
        let n = task.facts.len();
        self.fact.clear();
        self.fact.resize(n, INF);
        self.supporter.clear();
        self.supporter.resize(n, None);
        self.remaining.clear();
        self.remaining.extend_from_slice(&relaxed.num_pre);
        self.acc.clear();
        self.acc.resize(task.ops.len(), 0);
        self.done.clear();
        self.done.resize(n, false);
        self.heap.clear();
        for b in &mut self.buckets {
            b.clear();
        }
        let Self {
            fact,
            supporter,
            remaining,
            acc,
            done,
            heap,
            buckets,
        } = self;
        let push = |c: u32,
                    f: FactId,
                    heap: &mut BinaryHeap<Reverse<(u32, FactId)>>,
                    buckets: &mut Vec<Vec<FactId>>| {
            if additive {
                heap.push(Reverse((c, f)));
            } else {
                let c = c as usize;
                if buckets.len() <= c {
                    buckets.resize_with(c + 1, Vec::new);
                }
                buckets[c].push(f);
            }
        };
        for f in state.ones().filter(|&f| f < n) {
            fact[f] = 0;
            push(0, f, heap, buckets);
        }
        let mut reach = |o: OpId,
                         base: u32,
                         fact: &mut Vec<u32>,
                         heap: &mut BinaryHeap<Reverse<(u32, FactId)>>,
                         buckets: &mut Vec<Vec<FactId>>| {
            let c = base.saturating_add(cost(o));
            for &a in &task.ops[o].add {
                if c < fact[a] {
                    fact[a] = c;
                    supporter[a] = Some(o);
                    push(c, a, heap, buckets);
                }
            }
        };
        for &o in &relaxed.free {
            reach(o, 0, fact, heap, buckets);
        }
        let mut level = 0usize;
        loop {
            // Next fact in cost order: from the heap (additive) or the lowest non-empty bucket.
            let next = if additive {
                heap.pop().map(|Reverse((c, f))| (c, f))
            } else {
                while level < buckets.len() && buckets[level].is_empty() {
                    level += 1;
                }
                if level == buckets.len() {
                    None
                } else {
                    buckets[level].pop().map(|f| (level as u32, f))
                }
            };
            let Some((c, f)) = next else { break };
            if done[f] || c > fact[f] {
                continue;
            }
            done[f] = true;
            for &o in &relaxed.consumers[f] {
                acc[o] = if additive {
                    acc[o].saturating_add(c)
                } else {
                    acc[o].max(c)
                };
                remaining[o] -= 1;
                if remaining[o] == 0 {
                    reach(o, acc[o], fact, heap, buckets);
                }
            }
        }
    }
}

/// A heuristic evaluator for one abstract task.
pub struct Heuristic<'t> {
    kind: HeuristicKind,
    task: &'t AbstractTask,
    relaxed: Relaxed,
    lmcut: Option<LmCut>,
}

impl<'t> Heuristic<'t> {
    /// Prepares `kind` for `task`.
    pub fn new(kind: HeuristicKind, task: &'t AbstractTask) -> Self {
        let relaxed = Relaxed::new(task);
        let lmcut = (kind == HeuristicKind::LmCut).then(|| LmCut::new(task));
        Heuristic {
            kind,
            task,
            relaxed,
            lmcut,
        }
    }

    /// The estimate for `state`; [`INF`] for a dead end.
    pub fn eval(&mut self, state: &AbstractState) -> u32 {
        let task = self.task;
        let unit = |_: OpId| 1u32;
        match self.kind {
            HeuristicKind::GoalCount => {
                task.goal.iter().filter(|&&f| !state.contains(f)).count() as u32
            }
            HeuristicKind::Hmax | HeuristicKind::Hadd => {
                let additive = self.kind == HeuristicKind::Hadd;
                let pass = forward_pass(task, &self.relaxed, state, &unit, additive);
                let mut h = 0u32;
                for &g in &task.goal {
                    h = if additive {
                        h.saturating_add(pass.fact[g])
                    } else {
                        h.max(pass.fact[g])
                    };
                }
                h
            }
            HeuristicKind::Hff => {
                let pass = forward_pass(task, &self.relaxed, state, &unit, true);
                if task.goal.iter().any(|&g| pass.fact[g] == INF) {
                    return INF;
                }
                // Backward extraction: the distinct supporters needed for the goal.
                let mut in_plan = vec![false; task.ops.len()];
                let mut seen = vec![false; task.facts.len()];
                let mut todo: Vec<FactId> = task.goal.clone();
                let mut size = 0;
                while let Some(f) = todo.pop() {
                    if seen[f] || state.contains(f) {
                        continue;
                    }
                    seen[f] = true;
                    if let Some(o) = pass.supporter[f]
                        && !in_plan[o]
                    {
                        in_plan[o] = true;
                        size += 1;
                        todo.extend(task.ops[o].pre.iter().copied());
                    }
                }
                size
            }
            HeuristicKind::LmCut => {
                let lm = self.lmcut.as_mut().expect("built for LM-cut");
                lm.eval(task, &self.relaxed, state)
            }
        }
    }
}
