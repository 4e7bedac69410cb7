//! The effect-vector tree search of one typed predicate group (paper Eq. 7; reference §2.3).
//!
//! The root is the all-zero vector; a child sets one more entry to add or delete. Selection is
//! UCT with the reference's exploration constant `14.1 · min(thresh · M / 2, 0.5)`; expansion
//! takes the zero entry of greatest accumulated guidance `R`. After a candidate's classifier is
//! trained, its per-row guidance `L` updates `R ← R + L ⊙ [Δ = 0]` and every frontier node's
//! value; a node whose assigned entries have mean guidance ≥ 0.4 is pruned with its subtree.
//! Rows the data rules out (the controller never changes a feature of the group's argument
//! types, or it has no object to bind) are never set. Structural constraints (at least one
//! non-zero entry, one effect per row) hold by construction, so no SAT solver is needed.

use crate::classifier::{Classifier, Error, TrainConfig};
use crate::group::Group;
use crate::labels::{Effect, EffectVector, Supervision, features};
use crate::transitions::Transitions;
use ivntr_compiler::ir::Domain;
use std::collections::HashSet;

/// Search settings of a group.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchConfig {
    /// Candidate vectors evaluated at most.
    pub budget: usize,
    /// Frontier nodes have at most this many non-zero entries (proposals one more).
    pub max_level: usize,
    /// Acceptance: sum of per-row guidance below this.
    pub guidance_thresh: f64,
    /// Acceptance: best validation loss below this.
    pub loss_thresh: f32,
    /// Weight of the entropy term of the guidance.
    pub entropy_w: f64,
    /// Weight of the cross-entropy term of the guidance.
    pub loss_w: f64,
    /// Classifier training.
    pub train: TrainConfig,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            budget: 24,
            max_level: 1,
            guidance_thresh: 0.1,
            loss_thresh: 0.2,
            entropy_w: 0.5,
            loss_w: 0.5,
            train: TrainConfig::default(),
        }
    }
}

/// An evaluated candidate.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Its group.
    pub group: Group,
    /// Its effect vector.
    pub vector: EffectVector,
    /// Its classifier.
    pub classifier: Classifier,
    /// Per-row guidance on the validation transitions.
    pub guidance: Vec<f64>,
    /// Whether it passed acceptance.
    pub accepted: bool,
}

/// Rows the data allows to be non-zero for a group.
pub fn allowed_rows(domain: &Domain, t: &Transitions, group: &Group) -> Vec<bool> {
    let m = domain.controllers.len();
    let mut changes_any = vec![false; m];
    let mut changes_group = vec![false; m];
    let mut bindable = vec![false; m];
    for tr in &t.all {
        let a = tr.controller;
        bindable[a] |= group.operated(domain, a, &tr.objects).is_some();
        for (&o, (_, ty)) in tr.objects.iter().zip(&domain.controllers[a].args) {
            if tr.before.object(o) != tr.after.object(o) {
                changes_any[a] = true;
                changes_group[a] |= group.types.contains(ty);
            }
        }
    }
    (0..m)
        .map(|a| bindable[a] && (changes_group[a] || !changes_any[a]))
        .collect()
}

/// Per-row guidance: how far the classifier's behaviour at the operated grounding, on the
/// validation transitions of each row, is from the row's proposed effect.
pub fn guidance(
    domain: &Domain,
    t: &Transitions,
    group: &Group,
    vector: &EffectVector,
    c: &Classifier,
    entropy_w: f64,
    loss_w: f64,
) -> Result<Vec<f64>, Error> {
    let m = domain.controllers.len();
    let mut counts = vec![[0f64; 3]; m];
    let mut rows = Vec::new();
    let mut index = Vec::new();
    for &i in &t.val {
        let tr = &t.all[i];
        let Some(g) = group.operated(domain, tr.controller, &tr.objects) else {
            continue;
        };
        features(&tr.before, &g, &mut rows);
        features(&tr.after, &g, &mut rows);
        index.push(tr.controller);
    }
    let truth = c.predict(&rows)?;
    for (k, &a) in index.iter().enumerate() {
        let (before, after) = (truth[2 * k], truth[2 * k + 1]);
        let class = match (before, after) {
            (false, true) => 1,
            (true, false) => 2,
            _ => 0,
        };
        counts[a][class] += 1.0;
    }
    Ok((0..m)
        .map(|a| {
            let n: f64 = counts[a].iter().sum();
            if n == 0.0 {
                return 0.0;
            }
            let p: Vec<f64> = counts[a].iter().map(|c| c / n).collect();
            let entropy: f64 = -p
                .iter()
                .filter(|&&x| x > 0.0)
                .map(|x| x * x.log(3.0))
                .sum::<f64>();
            let target = match vector[a] {
                Effect::None => 0,
                Effect::Add => 1,
                Effect::Del => 2,
            };
            let ce = -(p[target].max(1e-12)).ln();
            entropy_w * entropy.clamp(0.0, 1.0) + loss_w * ce.clamp(0.0, 1.0)
        })
        .collect())
}

/// An add-only or delete-only predicate must be usable as a precondition: true before the step
/// in ≥ 99.9% of the validation transitions of some row whose entry is zero.
fn usable_as_precondition(
    domain: &Domain,
    t: &Transitions,
    group: &Group,
    vector: &EffectVector,
    c: &Classifier,
) -> Result<bool, Error> {
    let adds = vector.contains(&Effect::Add);
    let dels = vector.contains(&Effect::Del);
    if adds && dels {
        return Ok(true);
    }
    for (a, e) in vector.iter().enumerate() {
        if *e != Effect::None {
            continue;
        }
        let mut rows = Vec::new();
        for &i in &t.val {
            let tr = &t.all[i];
            if tr.controller == a
                && let Some(g) = group.operated(domain, a, &tr.objects)
            {
                features(&tr.before, &g, &mut rows);
            }
        }
        let truth = c.predict(&rows)?;
        if !truth.is_empty()
            && truth.iter().filter(|&&x| x).count() as f64 >= 0.999 * truth.len() as f64
        {
            return Ok(true);
        }
    }
    Ok(false)
}

struct Node {
    vector: Vec<u8>,
    visits: f64,
    guidance: Vec<f64>,
    value: f64,
    tried: HashSet<Vec<u8>>,
    exhausted: bool,
}

fn effect(v: u8) -> Effect {
    match v {
        1 => Effect::Add,
        2 => Effect::Del,
        _ => Effect::None,
    }
}

/// Searches a group's effect vectors; returns every evaluated candidate, accepted or not.
pub fn search_group(
    domain: &Domain,
    t: &Transitions,
    group: &Group,
    cfg: &SearchConfig,
) -> Result<Vec<Candidate>, Error> {
    let m = domain.controllers.len();
    let allowed = allowed_rows(domain, t, group);
    let gth = (cfg.guidance_thresh * m as f64 / 2.0).min(0.5);
    let c_uct = 14.1 * gth;
    let mut nodes = vec![Node {
        vector: vec![0; m],
        visits: 0.0,
        guidance: vec![-1.0; m],
        value: 0.0,
        tried: HashSet::new(),
        exhausted: false,
    }];
    let mut frontier: Vec<usize> = vec![0];
    let mut evaluated: HashSet<Vec<u8>> = HashSet::from([vec![0; m]]);
    let mut r = vec![0f64; m];
    let mut visits = 0f64;
    let mut out = Vec::new();
    while out.len() < cfg.budget {
        // Propose.
        let child = loop {
            frontier.retain(|&n| !nodes[n].exhausted && nodes[n].value > f64::NEG_INFINITY);
            if frontier.is_empty() {
                break None;
            }
            visits += 1.0;
            let uct = |n: &Node| {
                n.value / n.visits.max(1e-5)
                    + c_uct * ((visits + 1.0).ln() / n.visits.max(1e-5)).sqrt()
            };
            let &pick = frontier
                .iter()
                .max_by(|&&a, &&b| uct(&nodes[a]).total_cmp(&uct(&nodes[b])).then(b.cmp(&a)))
                .expect("non-empty");
            nodes[pick].visits += 1.0;
            let mut order: Vec<usize> = (0..m)
                .filter(|&i| allowed[i] && nodes[pick].vector[i] == 0)
                .collect();
            order.sort_by(|&i, &j| r[j].total_cmp(&r[i]).then(i.cmp(&j)));
            let mut next = None;
            for i in order {
                for v in [1u8, 2] {
                    let mut cand = nodes[pick].vector.clone();
                    cand[i] = v;
                    if nodes[pick].tried.insert(cand.clone()) {
                        next = Some(cand);
                        break;
                    }
                }
                if next.is_some() {
                    break;
                }
            }
            let Some(cand) = next else {
                nodes[pick].exhausted = true;
                continue;
            };
            if !evaluated.insert(cand.clone()) {
                continue;
            }
            let level = cand.iter().filter(|&&v| v != 0).count();
            let id = nodes.len();
            nodes.push(Node {
                vector: cand,
                visits: 0.0,
                guidance: vec![-1.0; m],
                value: 0.0,
                tried: HashSet::new(),
                exhausted: false,
            });
            if level <= cfg.max_level {
                frontier.push(id);
            }
            break Some(id);
        };
        let Some(id) = child else { break };
        // Evaluate.
        let vector: EffectVector = nodes[id].vector.iter().map(|&v| effect(v)).collect();
        let train = Supervision::build(domain, group, &vector, &t.all, &t.train);
        let val = Supervision::build(domain, group, &vector, &t.all, &t.val);
        let classifier = Classifier::train(&train, &val, &cfg.train)?;
        let g = guidance(
            domain,
            t,
            group,
            &vector,
            &classifier,
            cfg.entropy_w,
            cfg.loss_w,
        )?;
        let accepted = g.iter().sum::<f64>() < cfg.guidance_thresh
            && classifier.val_loss < cfg.loss_thresh
            && usable_as_precondition(domain, t, group, &vector, &classifier)?;
        // Update R and the frontier's values.
        for i in 0..m {
            if nodes[id].vector[i] == 0 {
                r[i] += g[i];
            }
        }
        nodes[id].guidance = g.clone();
        for &n in &frontier {
            let node = &nodes[n];
            let nz: Vec<usize> = (0..m).filter(|&i| node.vector[i] != 0).collect();
            let mean_nz = if nz.is_empty() {
                0.0
            } else {
                nz.iter().map(|&i| node.guidance[i]).sum::<f64>() / nz.len() as f64
            };
            let value = if nz.is_empty() || mean_nz < 0.4 {
                let zl: f64 = (0..m)
                    .filter(|i| !nz.contains(i))
                    .map(|i| r[i] / visits.max(1.0))
                    .sum::<f64>()
                    / m as f64;
                let mean_all = node.guidance.iter().sum::<f64>() / m as f64;
                zl + if mean_all > gth { mean_all - gth } else { 0.0 }
            } else {
                f64::NEG_INFINITY
            };
            nodes[n].value = value;
        }
        out.push(Candidate {
            group: group.clone(),
            vector,
            classifier,
            guidance: g,
            accepted,
        });
    }
    Ok(out)
}
