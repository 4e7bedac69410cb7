//! A planning budget that does not depend on the machine's speed: search nodes expanded and
//! parameter samples drawn per task, instead of the wall-clock timeout.
//!
//! The reference gives each task a timeout, which credits whoever has the faster machine and
//! the faster code (on this machine class its A* + LM-cut expanded 6,226 nodes on average per
//! Satellites test task within its 5 s, `shared/reference/reference-speed.md`). Counting nodes
//! and samples instead lets success be compared across implementations and machines; the
//! wall-clock time is still measured and reported. Shooting (the baselines) counts each step
//! it takes as an expanded node.

use crate::sesame::Settings;

/// At most `nodes` expanded search nodes and `samples` parameter samples per task.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Budget {
    /// Search nodes expanded per task, over every skeleton.
    pub nodes: u64,
    /// Parameter samples drawn per task, over every skeleton.
    pub samples: u64,
}

impl Budget {
    /// Parses `nodes:N,samples:M` (both parts, in either order).
    pub fn parse(text: &str) -> Result<Budget, String> {
        let bad = |why: &str| format!("budget `{text}`: {why}; write `nodes:N,samples:M`");
        let (mut nodes, mut samples) = (None, None);
        for part in text.split(',') {
            let (key, value) = part
                .trim()
                .split_once(':')
                .ok_or_else(|| bad("each part is `name:number`"))?;
            let n: u64 = value
                .trim()
                .parse()
                .map_err(|_| bad(&format!("`{}` is not a whole number", value.trim())))?;
            if n == 0 {
                return Err(bad("a budget of 0 solves nothing"));
            }
            let slot = match key.trim() {
                "nodes" => &mut nodes,
                "samples" => &mut samples,
                other => return Err(bad(&format!("unknown part `{other}`"))),
            };
            if slot.replace(n).is_some() {
                return Err(bad(&format!("`{}` given twice", key.trim())));
            }
        }
        match (nodes, samples) {
            (Some(nodes), Some(samples)) => Ok(Budget { nodes, samples }),
            // Both are needed: without a sample budget, refinement of a long skeleton is
            // bounded only by its backtracking, which can take hours; without a node budget,
            // the search only by its horizon.
            (None, _) => Err(bad("the node budget is missing")),
            (_, None) => Err(bad("the sample budget is missing")),
        }
    }

    /// `settings` bounded by this budget instead of the clock (the timeout is lifted).
    pub fn apply(&self, settings: &mut Settings) {
        settings.max_nodes = self.nodes;
        settings.max_samples = self.samples;
        settings.timeout = f64::INFINITY;
    }
}

impl std::fmt::Display for Budget {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "nodes:{},samples:{}", self.nodes, self.samples)
    }
}
