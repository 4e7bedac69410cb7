//! LM-cut (Helmert & Domshlak 2009) with unit costs, hmax updated incrementally between rounds.
//!
//! Each round takes hmax under the current costs and the justification graph it implies: an
//! edge from each reached operator's precondition choice (its precondition of greatest hmax,
//! lowest fact id among ties, or the artificial init node when it has none) to each of its add
//! effects, and one from the goal fact of greatest hmax to the artificial goal node. The goal
//! zone is what reaches that goal fact over zero-cost edges; the cut is every operator whose
//! precondition choice the state reaches without entering the zone and that adds a fact in it.
//! Its cheapest cost is added to h and subtracted from every operator of the cut, until hmax of
//! the goal is 0.
//!
//! The graph is implicit: an operator's precondition choice is kept per operator, the goal zone
//! is walked backwards over the facts' achievers, and the part before it forwards over the
//! facts' consumers whose choice they are. Only the first round runs a full hmax pass. Costs
//! only fall, so hmax only falls, and later rounds update it as Fast Downward does: from the
//! cut's add effects, re-choosing an operator's precondition only when its chosen one fell
//! (a precondition that is not the greatest cannot become it by falling). The estimate is the
//! textbook one's exactly — the same hmax, the same choices, the same cuts — which
//! `planner/tests/suite/lmcut.rs` checks against a per-round recomputation with an explicit
//! petgraph graph (this module's earlier form, kept there). Measured against that form:
//! `ivntr bench --blocks 8,10` 2.4–3.8× the nodes per second with the same nodes expanded;
//! Engrave's selection (100 demonstrations, where LM-cut was 85 % of a profile) 823 s → 199 s
//! (not side by side), the model byte-identical.

use crate::ground::{AbstractState, AbstractTask, FactId, OpId};
use crate::heuristic::{INF, PassBuffers, Relaxed};

/// An operator's precondition choice: none while a precondition is unreached.
const UNREACHED: usize = usize::MAX;
/// The precondition choice of an operator without preconditions: the artificial init node.
const INIT: usize = usize::MAX - 1;

/// LM-cut for one task: its achiever index and reusable buffers.
pub struct LmCut {
    /// Operators adding each fact.
    achievers: Vec<Vec<OpId>>,
    cost: Vec<u32>,
    /// hmax of each fact under the current costs.
    hmax: Vec<u32>,
    /// Precondition choice of each operator: a fact, [`INIT`] or [`UNREACHED`].
    choice: Vec<usize>,
    pass: PassBuffers,
    goal_zone: Vec<bool>,
    before: Vec<bool>,
    in_cut: Vec<bool>,
    cut: Vec<OpId>,
    stack: Vec<FactId>,
    /// Bucket queue of the incremental hmax update, by cost.
    buckets: Vec<Vec<FactId>>,
    /// The cut's operators' costs to their effects, before the update.
    seeds: Vec<u32>,
}

impl LmCut {
    /// Prepares LM-cut for a task.
    pub fn new(task: &AbstractTask) -> Self {
        let n = task.facts.len();
        let mut achievers = vec![Vec::new(); n];
        for (o, op) in task.ops.iter().enumerate() {
            for &a in &op.add {
                achievers[a].push(o);
            }
        }
        LmCut {
            achievers,
            cost: vec![1; task.ops.len()],
            hmax: Vec::with_capacity(n),
            choice: vec![UNREACHED; task.ops.len()],
            pass: PassBuffers::default(),
            goal_zone: vec![false; n],
            before: vec![false; n],
            in_cut: vec![false; task.ops.len()],
            cut: Vec::new(),
            stack: Vec::new(),
            buckets: Vec::new(),
            seeds: Vec::new(),
        }
    }

    /// The LM-cut estimate of `state`; [`INF`] when the goal is relaxed-unreachable.
    pub fn eval(&mut self, task: &AbstractTask, relaxed: &Relaxed, state: &AbstractState) -> u32 {
        if task.goal.is_empty() {
            return 0;
        }
        let n = task.facts.len();
        self.cost.iter_mut().for_each(|c| *c = 1);
        self.pass.run(task, relaxed, state, &|_| 1, false);
        self.hmax.clear();
        self.hmax.extend_from_slice(&self.pass.fact);
        for (o, op) in task.ops.iter().enumerate() {
            self.choice[o] = choose(&op.pre, &self.hmax);
        }
        let mut h: u32 = 0;
        loop {
            let hmax = &self.hmax;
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
            self.mark_goal_zone(top_goal);
            self.find_cut(task, relaxed, state, n);
            let Some(m) = self.cut.iter().map(|&o| self.cost[o]).min() else {
                // Cannot happen for a reachable goal; a dead end rather than a loop.
                return INF;
            };
            h = h.saturating_add(m);
            for &o in &self.cut {
                self.cost[o] -= m;
            }
            self.lower_hmax(task, relaxed);
        }
    }

    /// The goal zone: facts reaching `top_goal` over zero-cost justification edges. The init
    /// node never is in it: a zero-cost edge's source has at least the hmax of its target, so
    /// every fact of the zone has at least that of `top_goal`, which is not 0, and init's is.
    fn mark_goal_zone(&mut self, top_goal: FactId) {
        self.goal_zone.iter_mut().for_each(|z| *z = false);
        self.goal_zone[top_goal] = true;
        self.stack.clear();
        self.stack.push(top_goal);
        while let Some(a) = self.stack.pop() {
            for &o in &self.achievers[a] {
                let p = self.choice[o];
                if self.cost[o] == 0 && p < INIT && !self.goal_zone[p] {
                    self.goal_zone[p] = true;
                    self.stack.push(p);
                }
            }
        }
    }

    /// The cut: the operators whose precondition choice the state (or init) reaches over
    /// justification edges into facts outside the goal zone, and that add a fact inside.
    fn find_cut(
        &mut self,
        task: &AbstractTask,
        relaxed: &Relaxed,
        state: &AbstractState,
        n: usize,
    ) {
        self.before.iter_mut().for_each(|b| *b = false);
        self.cut.clear();
        self.stack.clear();
        for f in state.ones().filter(|&f| f < n) {
            if !self.before[f] {
                self.before[f] = true;
                self.stack.push(f);
            }
        }
        for &o in &relaxed.free {
            self.reach(task, o);
        }
        while let Some(p) = self.stack.pop() {
            for &o in &relaxed.consumers[p] {
                if self.choice[o] == p {
                    self.reach(task, o);
                }
            }
        }
        for &o in &self.cut {
            self.in_cut[o] = false;
        }
    }

    /// Follows operator `o`'s justification edges from a reached precondition choice.
    fn reach(&mut self, task: &AbstractTask, o: OpId) {
        for &a in &task.ops[o].add {
            if self.goal_zone[a] {
                if !self.in_cut[o] {
                    self.in_cut[o] = true;
                    self.cut.push(o);
                }
            } else if !self.before[a] {
                self.before[a] = true;
                self.stack.push(a);
            }
        }
    }

    /// Brings hmax down to the new costs after the cut's operators became cheaper.
    fn lower_hmax(&mut self, task: &AbstractTask, relaxed: &Relaxed) {
        let Self {
            cost,
            hmax,
            choice,
            cut,
            buckets,
            seeds,
            ..
        } = self;
        let push = |c: u32, f: FactId, buckets: &mut Vec<Vec<FactId>>| {
            let c = c as usize;
            if buckets.len() <= c {
                buckets.resize_with(c + 1, Vec::new);
            }
            buckets[c].push(f);
        };
        let support = |choice: usize, hmax: &[u32]| if choice == INIT { 0 } else { hmax[choice] };
        // The cut's new costs from hmax as it was: lowering one operator's effect first could
        // lower another's precondition choice below its other preconditions.
        seeds.clear();
        seeds.extend(
            cut.iter()
                .map(|&o| support(choice[o], hmax).saturating_add(cost[o])),
        );
        let mut lowest = usize::MAX;
        for (&o, &c) in cut.iter().zip(seeds.iter()) {
            for &a in &task.ops[o].add {
                if c < hmax[a] {
                    hmax[a] = c;
                    push(c, a, buckets);
                    lowest = lowest.min(c as usize);
                }
            }
        }
        let mut level = lowest;
        while level < buckets.len() {
            let Some(f) = buckets[level].pop() else {
                level += 1;
                continue;
            };
            if hmax[f] as usize != level {
                continue; // stale: lowered again since
            }
            // Only the operators whose choice `f` is can become cheaper: any other
            // precondition was already at or below their choice's hmax.
            for &o in &relaxed.consumers[f] {
                if choice[o] != f {
                    continue;
                }
                let new_choice = choose(&task.ops[o].pre, hmax);
                choice[o] = new_choice;
                let c = support(new_choice, hmax).saturating_add(cost[o]);
                for &a in &task.ops[o].add {
                    if c < hmax[a] {
                        hmax[a] = c;
                        push(c, a, buckets);
                    }
                }
            }
        }
    }
}

/// The precondition choice of an operator with preconditions `pre` under `hmax`: the one of
/// greatest hmax, lowest fact id among ties; [`INIT`] with none, [`UNREACHED`] if one is.
fn choose(pre: &[FactId], hmax: &[u32]) -> usize {
    let mut best = INIT;
    let mut best_h = 0u32;
    for &f in pre {
        let h = hmax[f];
        if h == INF {
            return UNREACHED;
        }
        if best == INIT || h > best_h || (h == best_h && f < best) {
            best = f;
            best_h = h;
        }
    }
    best
}
