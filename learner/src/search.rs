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
//!
//! Before the tree proposes anything, probes ([`induced_vectors`], ours) suggest the vectors
//! that classifiers trained on a few rows' labels induce on the others: the tree alone reaches
//! a vector of three or four entries only after the whole two-entry level.

use crate::classifier::{Classifier, Error};
use crate::group::Group;
use crate::labels::{Effect, EffectVector, Labels};
use crate::pairs::{Normaliser, PairKind, Pairs};
use crate::training::{Job, TrainConfig, train_parallel};
use crate::transitions::Transitions;
use ivntr_compiler::eval::Rng;
use ivntr_compiler::ir::Domain;
use rand::{RngExt, SeedableRng};
use std::collections::{BTreeSet, HashSet, VecDeque};

/// Search settings of a group.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchConfig {
    /// Candidate vectors evaluated at most (raised by [`SearchConfig::rows_budget`]).
    pub budget: usize,
    /// A group whose data allows `r` non-zero rows gets a budget of at least this × r²
    /// ([`SearchConfig::for_group`]; 0: `budget` for every group). The vectors of up to two
    /// entries alone number 2r², so a fixed budget that covers a robot among 5 controllers
    /// stops a robot among 11 before its three- and four-entry vectors.
    pub rows_budget: usize,
    /// Candidate vectors proposed, then trained together, per iteration.
    pub batch: usize,
    /// Initial level cap: frontier nodes have at most this many non-zero entries (proposals one
    /// more) until the level is exhausted and the cap deepens ([`Tree`]).
    pub max_level: usize,
    /// Acceptance: sum of per-row guidance below this.
    pub guidance_thresh: f64,
    /// Acceptance: best validation loss below this.
    pub loss_thresh: f32,
    /// Weight of the entropy term of the guidance.
    pub entropy_w: f64,
    /// Weight of the cross-entropy term of the guidance.
    pub loss_w: f64,
    /// Validation pairs of no operated grounding kept at most (a seeded sample of those whose
    /// input changes; the validation loss is an estimate, and the pairs of the steps' own
    /// arguments are always kept).
    pub val_cap: usize,
    /// Classifier training.
    pub train: TrainConfig,
    /// Pretraining of the point-cloud encoder of a group whose types carry clouds.
    pub encoder: crate::pointnet::PretrainConfig,
    /// A candidate that misses acceptance narrowly — validation loss below the threshold,
    /// summed guidance at or above `guidance_thresh` but below `refine_guidance` — is trained
    /// again for `refine_factor` times the steps before it is judged (1: never). Under-trained,
    /// not wrong: a "the hand sees the target" classifier over relative poses needs about 4×
    /// the steps of a distance threshold; 11 of Measure-Mul's 128 binary candidates were near
    /// misses on the seed measured (docs/deviations.md).
    pub refine_factor: usize,
    /// The summed guidance below which a rejected candidate is refined.
    pub refine_guidance: f64,
    /// Seed of every network's initialisation and mini-batches, and of the validation sample.
    pub seed: u64,
    /// Worker threads training the candidates of an iteration (results do not depend on it).
    pub threads: usize,
    /// How the classifiers read their inputs (ivntr's encodings unless ablated).
    pub input: crate::ablation::Input,
    /// Whether probes propose the vectors their classifiers induce before the tree's own
    /// ([`induced_vectors`]; switched off by [`crate::ablation::Ablation::Probes`]).
    pub probe: bool,
    /// Whether the probes also propose the vectors of their conjunctions ([`induced_vectors`];
    /// `--conjunctions`). Experimental and off by default: on development seeds it recovers
    /// Climb-Transport's Reachable but has not raised success (docs/deviations.md).
    pub conjunctions: bool,
    /// Whether a group whose types carry clouds also trains each classifier on its flat
    /// features alone and keeps that one where it fits as well ([`GroupData::train_all`];
    /// switched off by [`crate::ablation::Ablation::FlatFirst`]).
    pub flat_first: bool,
}

impl Default for SearchConfig {
    fn default() -> Self {
        SearchConfig {
            budget: 24,
            rows_budget: 0,
            batch: 8,
            max_level: 1,
            guidance_thresh: 0.1,
            loss_thresh: 0.2,
            entropy_w: 0.5,
            loss_w: 0.5,
            val_cap: 4096,
            train: TrainConfig::default(),
            encoder: crate::pointnet::PretrainConfig::default(),
            refine_factor: 4,
            refine_guidance: 0.5,
            seed: 0,
            threads: 1,
            input: crate::ablation::Input::default(),
            probe: true,
            conjunctions: false,
            flat_first: true,
        }
    }
}

impl SearchConfig {
    /// These settings for a group whose data allows `allowed` non-zero rows: the budget raised
    /// to [`SearchConfig::rows_budget`] × `allowed`².
    pub fn for_group(&self, allowed: usize) -> SearchConfig {
        SearchConfig {
            budget: self.budget.max(self.rows_budget * allowed * allowed),
            ..self.clone()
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
    /// Whether a probe induced it ([`induced_vectors`]) rather than the tree.
    pub induced: bool,
}

/// A group's data, built once for all of its candidates.
#[derive(Clone, Debug)]
pub struct GroupData {
    /// The group.
    pub group: Group,
    /// Training pairs.
    pub train: Pairs,
    /// Validation pairs (every operated grounding, a sample of the rest).
    pub val: Pairs,
    /// The normaliser of the training inputs.
    pub normaliser: Normaliser,
    /// Rows the data allows to be non-zero ([`allowed_rows`]).
    pub allowed: Vec<bool>,
    /// Rows whose steps have a twin grounding ([`Group::twin`]), where move-in is proposed.
    pub twins: Vec<bool>,
    /// Per row, the features of the group's types its steps change, as `(type, float)`.
    pub changes: Vec<BTreeSet<(usize, usize)>>,
    /// The point-cloud encoder that `train` and `val` were embedded by, for a group whose
    /// types carry clouds ([`crate::pointnet`]); every classifier of the group reads raw
    /// inputs through it.
    pub clouds: Option<std::sync::Arc<crate::pointnet::PointEncoder>>,
    /// For a group with clouds (unless [`SearchConfig::flat_first`] is off): its pairs' flat
    /// inputs alone (`train`, `val`, normaliser), without the pooled point-set features
    /// ([`GroupData::train_all`]).
    pub flat: Option<(Pairs, Pairs, Normaliser)>,
}

/// How much more validation loss a classifier that reads no point-set features may have than
/// the one that reads them all, and still be the one kept ([`GroupData::train_all`]): a tenth
/// of invention's acceptance threshold on the validation loss (0.05).
pub const FLAT_SLACK: f32 = 0.005;

impl GroupData {
    /// Trains one classifier per job on this group's pairs, on `threads` workers.
    ///
    /// For a group whose types carry clouds, each job is trained twice: on every input, and on
    /// the flat features alone (poses, colours, their differences); the flat one is kept when
    /// its validation loss is within [`FLAT_SLACK`] of the other's. Why: beside the poses, the
    /// pooled cloud features let a relation of poses fit the demonstrations without being
    /// learned. On Engrave, On's own vector fitted only to a validation loss of 0.028 and
    /// 92–94 % of held-out groundings, and the best On match made the bottom of a new task's
    /// tower look stacked on the block above and its top block not clear; on the flat
    /// features, 0.0009 and 100 %. Where the clouds are needed (a relief matched, a face turned
    /// down) the flat classifier fits worse and the full one stays.
    pub fn train_all(
        &self,
        jobs: &[Job],
        cfg: &TrainConfig,
        threads: usize,
    ) -> Result<Vec<Classifier>, Error> {
        let full = train_parallel(&self.train, &self.val, &self.normaliser, jobs, cfg, threads)?;
        let Some((train, val, norm)) = &self.flat else {
            return Ok(full);
        };
        let flat = train_parallel(train, val, norm, jobs, cfg, threads)?;
        full.into_iter()
            .zip(flat)
            .map(|(full, flat)| {
                if flat.val_loss <= full.val_loss + FLAT_SLACK {
                    flat.widened(&self.normaliser)
                } else {
                    Ok(full)
                }
            })
            .collect()
    }

    /// Builds the pairs of `group` over the split transitions (and, for a group whose types
    /// carry clouds, trains its point-cloud encoder and embeds them).
    pub fn new(
        domain: &Domain,
        t: &Transitions,
        group: &Group,
        cfg: &SearchConfig,
    ) -> Result<Self, Error> {
        let train = Pairs::build_with(domain, group, t, &t.train, cfg.input);
        let full = Pairs::build_with(domain, group, t, &t.val, cfg.input);
        let mut keep: Vec<usize> = Vec::new();
        let mut rest: Vec<usize> = Vec::new();
        for (i, k) in full.kind.iter().enumerate() {
            if *k != PairKind::Other {
                keep.push(i)
            } else if full.changed[i] {
                // Unchanged pairs never carry a label (see `Labels::new`).
                rest.push(i)
            }
        }
        // Partial Fisher–Yates: a seeded sample of `val_cap` of the other pairs.
        let mut rng = Rng::seed_from_u64(cfg.seed ^ 0x0005_EED0_F7A1);
        let cap = cfg.val_cap.min(rest.len());
        for i in 0..cap {
            let j = rng.random_range(i..rest.len());
            rest.swap(i, j);
        }
        keep.extend_from_slice(&rest[..cap]);
        keep.sort_unstable();
        let val = full.subset(&keep);
        drop(full);
        let allowed = allowed_rows(domain, t, group);
        let (train, val, clouds) = if train.clouds.is_empty() {
            (train, val, None)
        } else {
            let (train, val, e) = embed_clouds(group, train, val, &allowed, cfg)?;
            (train, val, Some(std::sync::Arc::new(e)))
        };
        let normaliser = Normaliser::fit(&train).with_input(cfg.input);
        let flat = clouds.as_ref().filter(|_| cfg.flat_first).map(|e| {
            let k = e.shape.flat;
            (train.prefix(k), val.prefix(k), normaliser.prefix(k))
        });
        Ok(GroupData {
            group: group.clone(),
            normaliser,
            flat,
            allowed,
            changes: changed_features(domain, t, group),
            twins: (0..domain.controllers.len())
                .map(|c| group.twin_positions(domain, c).is_some())
                .collect(),
            train,
            val,
            clouds,
        })
    }
}

/// The point-cloud encoder of a group ([`crate::pointnet::pretrain`], one head per
/// single-entry vector of an allowed row, with a probe's labels) and the group's pairs
/// embedded by it.
fn embed_clouds(
    group: &Group,
    train: Pairs,
    val: Pairs,
    allowed: &[bool],
    cfg: &SearchConfig,
) -> Result<(Pairs, Pairs, crate::pointnet::PointEncoder), Error> {
    let heads = crate::pointnet::probe_heads(&train, allowed);
    // The group's own stream: its types and bindings folded into the run's seed.
    let seed = group
        .types
        .iter()
        .chain(&group.binding)
        .fold(cfg.seed ^ 0x00C1_0D5E_ED00, |h, &x| {
            h.rotate_left(13) ^ (x as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
        });
    let norm = Normaliser::fit(&train).with_input(cfg.input);
    let e = crate::pointnet::pretrain(&train, &norm, &heads, seed, &cfg.encoder)?;
    let (t, v) = (e.embed_pairs(&train)?, e.embed_pairs(&val)?);
    Ok((t, v, e))
}

/// Whether a step changed an observed float of an object of type `ty`: what the learner may
/// see of a step (an `unobserved` feature's change shows, if at all, in the observed ones).
fn observed_change(seen: &[Vec<bool>], ty: usize, before: &[f64], after: &[f64]) -> bool {
    before
        .iter()
        .zip(after)
        .zip(&seen[ty])
        .any(|((x, y), &s)| s && x != y)
}

/// Rows the data allows to be non-zero for a group.
pub fn allowed_rows(domain: &Domain, t: &Transitions, group: &Group) -> Vec<bool> {
    let m = domain.controllers.len();
    let seen: Vec<Vec<bool>> = domain.types.iter().map(|t| t.observed_floats()).collect();
    let mut changes_any = vec![false; m];
    let mut changes_group = vec![false; m];
    let mut bindable = vec![false; m];
    for tr in &t.all {
        let a = tr.controller;
        bindable[a] |= group.operated(domain, a, &tr.objects).is_some();
        for (&o, (_, ty)) in tr.objects.iter().zip(&domain.controllers[a].args) {
            let actual = tr.before.objects.types[o as usize];
            if observed_change(&seen, actual, tr.before.object(o), tr.after.object(o)) {
                changes_any[a] = true;
                changes_group[a] |= group.types.contains(ty);
            }
        }
    }
    (0..m)
        .map(|a| bindable[a] && (changes_group[a] || !changes_any[a]))
        .collect()
}

/// Per controller, the floats of the group's types that its steps change on their arguments,
/// as `(type, float)`.
pub fn changed_features(
    domain: &Domain,
    t: &Transitions,
    group: &Group,
) -> Vec<BTreeSet<(usize, usize)>> {
    let seen: Vec<Vec<bool>> = domain.types.iter().map(|t| t.observed_floats()).collect();
    let mut out = vec![BTreeSet::new(); domain.controllers.len()];
    for tr in &t.all {
        let a = tr.controller;
        for (&o, (_, ty)) in tr.objects.iter().zip(&domain.controllers[a].args) {
            if !group.types.contains(ty) {
                continue;
            }
            let (b, f) = (tr.before.object(o), tr.after.object(o));
            let mask = &seen[tr.before.objects.types[o as usize]];
            for (k, (x, y)) in b.iter().zip(f).enumerate() {
                if x != y && mask[k] {
                    out[a].insert((*ty, k));
                }
            }
        }
    }
    out
}

/// The classifier's truth values at the operated grounding of every validation transition.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OperatedTruth {
    /// The controller of each transition.
    pub controller: Vec<usize>,
    /// Truth before the step.
    pub before: Vec<bool>,
    /// Truth after the step.
    pub after: Vec<bool>,
}

impl OperatedTruth {
    /// Evaluates `c` on the operated validation pairs of `data`.
    pub fn new(data: &GroupData, c: &Classifier) -> Result<Self, Error> {
        let d = data.val.width;
        let mut rows = Vec::new();
        let mut out = OperatedTruth::default();
        for (i, k) in data.val.kind.iter().enumerate() {
            if *k == PairKind::Operated {
                rows.extend_from_slice(&data.val.before[i * d..(i + 1) * d]);
                rows.extend_from_slice(&data.val.after[i * d..(i + 1) * d]);
                out.controller.push(data.val.controller[i]);
            }
        }
        let truth = c.predict(&rows)?;
        for pair in truth.chunks(2) {
            out.before.push(pair[0]);
            out.after.push(pair[1]);
        }
        Ok(out)
    }

    /// Per controller, the fractions of its transitions that leave the truth unchanged, add it
    /// and delete it; `None` for a controller with no transition.
    pub fn distribution(&self, controllers: usize) -> Vec<Option<[f64; 3]>> {
        let mut counts = vec![[0f64; 3]; controllers];
        for ((&a, &b), &f) in self.controller.iter().zip(&self.before).zip(&self.after) {
            let class = match (b, f) {
                (false, true) => 1,
                (true, false) => 2,
                _ => 0,
            };
            counts[a][class] += 1.0;
        }
        counts
            .into_iter()
            .map(|c| {
                let n: f64 = c.iter().sum();
                (n > 0.0).then(|| [c[0] / n, c[1] / n, c[2] / n])
            })
            .collect()
    }
}

/// Entropy (base 3, clamped to [0, 1]) of a distribution over {none, add, delete} (or over
/// those and the two moves).
pub fn entropy(p: &[f64]) -> f64 {
    let h: f64 = p
        .iter()
        .filter(|&&x| x > 0.0)
        .map(|x| -x * x.log(3.0))
        .sum();
    // `+ 0.0` turns the −0 of a certain distribution into 0.
    h.clamp(0.0, 1.0) + 0.0
}

/// Per-row guidance (reference `compute_guidance_vector`): how far the classifier's behaviour at
/// the operated grounding, on the validation transitions of each row, is from the row's
/// proposed effect — `entropy_w · H(p_a) + loss_w · CE(p_a, Δ_a)`, each clamped to [0, 1]; 0 for
/// a row with no validation transition.
pub fn guidance(
    truth: &OperatedTruth,
    vector: &EffectVector,
    entropy_w: f64,
    loss_w: f64,
) -> Vec<f64> {
    truth
        .distribution(vector.len())
        .iter()
        .zip(vector)
        .map(|(p, e)| {
            let Some(p) = p else { return 0.0 };
            // At the operated grounding a move-in is an add, a move-out a delete; the twin's
            // change is in the labels, and so in the validation loss.
            let target = match e.at_operated() {
                Effect::Add => 1,
                Effect::Del => 2,
                _ => 0,
            };
            let ce = -(p[target].max(1e-12)).ln();
            entropy_w * entropy(p) + loss_w * ce.clamp(0.0, 1.0)
        })
        .collect()
}

/// An add-only or delete-only predicate must be usable as a precondition: true before the step
/// in ≥ 99.9% of the validation transitions of some row whose entry is zero. Vectors with both
/// adds and deletes pass (a move-in or move-out has both).
pub fn usable_as_precondition(truth: &OperatedTruth, vector: &EffectVector) -> bool {
    if vector.iter().any(|e| e.adds()) && vector.iter().any(|e| e.deletes()) {
        return true;
    }
    vector.iter().enumerate().any(|(a, e)| {
        let befores: Vec<bool> = truth
            .controller
            .iter()
            .zip(&truth.before)
            .filter(|(c, _)| **c == a)
            .map(|(_, &b)| b)
            .collect();
        *e == Effect::None
            && !befores.is_empty()
            && befores.iter().filter(|&&x| x).count() as f64 >= 0.999 * befores.len() as f64
    })
}

/// A node of the effect-vector tree.
#[derive(Clone, Debug)]
struct Node {
    vector: Vec<u8>,
    visits: f64,
    guidance: Vec<f64>,
    value: f64,
    tried: HashSet<Vec<u8>>,
    exhausted: bool,
}

impl Node {
    fn new(vector: Vec<u8>) -> Self {
        let m = vector.len();
        Node {
            vector,
            visits: 0.0,
            guidance: vec![-1.0; m],
            value: 0.0,
            tried: HashSet::new(),
            exhausted: false,
        }
    }
}

fn code(e: Effect) -> u8 {
    match e {
        Effect::None => 0,
        Effect::Add => 1,
        Effect::Del => 2,
        Effect::MoveIn => 3,
        Effect::MoveOut => 4,
    }
}

fn effect(v: u8) -> Effect {
    match v {
        1 => Effect::Add,
        2 => Effect::Del,
        3 => Effect::MoveIn,
        4 => Effect::MoveOut,
        _ => Effect::None,
    }
}

/// The effect-vector tree of one group (reference `HierachicalMCTSearcher`): proposes vectors
/// and takes their guidance back. Independent of training, so it is tested on toy guidance.
#[derive(Clone, Debug)]
pub struct Tree {
    nodes: Vec<Node>,
    frontier: Vec<usize>,
    evaluated: HashSet<Vec<u8>>,
    allowed: Vec<bool>,
    /// Rows where a move-in is proposed besides add and delete.
    moves: Vec<bool>,
    max_level: usize,
    gth: f64,
    /// The global value vector R: accumulated guidance of zero entries.
    pub r: Vec<f64>,
    /// Proposals made (the UCT visit count).
    pub visits: f64,
    /// Proposed node ids, by vector, awaiting their guidance.
    pending: Vec<(Vec<u8>, usize)>,
    /// Vectors to propose before the tree's own ([`Tree::suggest`]), in order.
    suggested: VecDeque<Vec<u8>>,
}

impl Tree {
    /// A tree over `allowed.len()` rows; rows not allowed stay zero.
    pub fn new(allowed: Vec<bool>, max_level: usize, guidance_thresh: f64) -> Self {
        let m = allowed.len();
        let root = vec![0u8; m];
        Tree {
            nodes: vec![Node::new(root.clone())],
            frontier: vec![0],
            evaluated: HashSet::from([root]),
            moves: vec![false; allowed.len()],
            allowed,
            max_level,
            gth: (guidance_thresh * m as f64 / 2.0).min(0.5),
            r: vec![0.0; m],
            visits: 0.0,
            pending: Vec::new(),
            suggested: VecDeque::new(),
        }
    }

    /// Queues `vector` to be proposed before the tree's own choices (entries on rows not
    /// allowed are cleared; a vector already queued, or all zero, is skipped; one already
    /// proposed is skipped when its turn comes). It becomes a node like any other, its
    /// guidance taken back by [`Tree::update`], and joins the frontier whatever its level:
    /// its children (one entry more) are searched as those of the vectors within the level
    /// cap are.
    pub fn suggest(&mut self, vector: &EffectVector) {
        let key: Vec<u8> = vector
            .iter()
            .zip(&self.allowed)
            .map(|(e, &ok)| if ok { code(*e) } else { 0 })
            .collect();
        if key.iter().any(|&v| v != 0) && !self.suggested.contains(&key) {
            self.suggested.push_back(key);
        }
    }

    /// Also proposes move-ins ([`Effect::MoveIn`]) on the rows marked: after add and delete,
    /// so trees without twins search exactly as before.
    pub fn allow_moves(&mut self, rows: &[bool]) {
        for (m, &r) in self.moves.iter_mut().zip(rows) {
            *m = r;
        }
    }

    fn uct(&self, n: &Node) -> f64 {
        n.value / n.visits.max(1e-5)
            + 14.1 * self.gth * ((self.visits + 1.0).ln() / n.visits.max(1e-5)).sqrt()
    }

    /// The next vector to evaluate, or `None` once the frontier is empty.
    pub fn propose(&mut self) -> Option<EffectVector> {
        let m = self.r.len();
        while let Some(cand) = self.suggested.pop_front() {
            if !self.evaluated.insert(cand.clone()) {
                continue;
            }
            let id = self.nodes.len();
            self.nodes.push(Node::new(cand.clone()));
            self.frontier.push(id);
            self.pending.push((cand.clone(), id));
            return Some(cand.iter().map(|&v| effect(v)).collect());
        }
        loop {
            let nodes = &self.nodes;
            self.frontier
                .retain(|&n| !nodes[n].exhausted && nodes[n].value > f64::NEG_INFINITY);
            if self.frontier.is_empty() && !self.deepen() {
                return None;
            }
            self.visits += 1.0;
            let &pick = self
                .frontier
                .iter()
                .max_by(|&&a, &&b| {
                    self.uct(&self.nodes[a])
                        .total_cmp(&self.uct(&self.nodes[b]))
                        .then(b.cmp(&a))
                })
                .expect("non-empty");
            self.nodes[pick].visits += 1.0;
            // Expand the zero entry of greatest R, add before delete.
            let mut order: Vec<usize> = (0..m)
                .filter(|&i| self.allowed[i] && self.nodes[pick].vector[i] == 0)
                .collect();
            order.sort_by(|&i, &j| self.r[j].total_cmp(&self.r[i]).then(i.cmp(&j)));
            let mut next = None;
            'find: for i in order {
                let options: &[u8] = if self.moves[i] { &[1, 2, 3] } else { &[1, 2] };
                for &v in options {
                    let mut cand = self.nodes[pick].vector.clone();
                    cand[i] = v;
                    if self.nodes[pick].tried.insert(cand.clone()) {
                        next = Some(cand);
                        break 'find;
                    }
                }
            }
            let Some(cand) = next else {
                self.nodes[pick].exhausted = true;
                continue;
            };
            if !self.evaluated.insert(cand.clone()) {
                continue;
            }
            let level = cand.iter().filter(|&&v| v != 0).count();
            let id = self.nodes.len();
            self.nodes.push(Node::new(cand.clone()));
            if level <= self.max_level {
                self.frontier.push(id);
            }
            self.pending.push((cand.clone(), id));
            return Some(cand.iter().map(|&v| effect(v)).collect());
        }
    }

    /// Iterative deepening (our addition): once every vector up to one entry past the level
    /// cap has been proposed, the cap rises by one and the unpruned nodes of the new level join
    /// the frontier. Returns whether any did. The reference fixes the cap per group
    /// (`search_tree_max_level`); deepening lets one default reach the four-entry vectors of
    /// Blocks' GripperOpen and Holding after the shallow ones, within the budget.
    fn deepen(&mut self) -> bool {
        let allowed = self.allowed.iter().filter(|&&a| a).count();
        while self.frontier.is_empty() && self.max_level < allowed {
            self.max_level += 1;
            let level = self.max_level;
            self.frontier = (0..self.nodes.len())
                .filter(|&n| {
                    let node = &self.nodes[n];
                    let nz: Vec<f64> = node
                        .vector
                        .iter()
                        .zip(&node.guidance)
                        .filter(|(v, _)| **v != 0)
                        .map(|(_, g)| *g)
                        .collect();
                    nz.len() == level
                        && !node.exhausted
                        && nz.iter().sum::<f64>() / (nz.len() as f64) < 0.4
                })
                .collect();
        }
        !self.frontier.is_empty()
    }

    /// Takes the per-row guidance of a proposed vector: `R ← R + L ⊙ [Δ = 0]`, then every
    /// frontier node's value is recomputed; a node whose assigned entries have mean guidance
    /// ≥ 0.4 is pruned with its subtree.
    pub fn update(&mut self, vector: &EffectVector, g: &[f64]) {
        let key: Vec<u8> = vector.iter().map(|&e| code(e)).collect();
        let Some(pos) = self.pending.iter().position(|(v, _)| *v == key) else {
            return;
        };
        let (_, id) = self.pending.swap_remove(pos);
        let m = self.r.len();
        for i in 0..m {
            if key[i] == 0 {
                self.r[i] += g[i];
            }
        }
        self.nodes[id].guidance = g.to_vec();
        for &n in &self.frontier {
            let node = &self.nodes[n];
            let nz: Vec<usize> = (0..m).filter(|&i| node.vector[i] != 0).collect();
            let mean_nz = if nz.is_empty() {
                0.0
            } else {
                nz.iter().map(|&i| node.guidance[i]).sum::<f64>() / nz.len() as f64
            };
            let value = if nz.is_empty() || mean_nz < 0.4 {
                let zl: f64 = (0..m)
                    .filter(|i| !nz.contains(i))
                    .map(|i| self.r[i] / self.visits.max(1.0))
                    .sum::<f64>()
                    / m as f64;
                let mean_all = node.guidance.iter().sum::<f64>() / m as f64;
                zl + if mean_all > self.gth {
                    mean_all - self.gth
                } else {
                    0.0
                }
            } else {
                f64::NEG_INFINITY
            };
            self.nodes[n].value = value;
        }
    }

    /// Frontier size (for tests and progress).
    pub fn frontier_len(&self) -> usize {
        self.frontier.len()
    }
}

/// The seed of one candidate's network: the search seed mixed with the group and the vector
/// (FNV-1a), so it does not depend on what the candidate is trained beside.
pub fn job_seed(seed: u64, group: &Group, vector: &EffectVector) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325 ^ seed;
    let mut mix = |x: u64| {
        h ^= x;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    };
    for (&t, &b) in group.types.iter().zip(&group.binding) {
        mix(t as u64);
        mix(b as u64 + 1000);
    }
    for e in vector {
        mix(match e {
            Effect::None => 7,
            Effect::Add => 11,
            Effect::Del => 13,
            Effect::MoveIn => 17,
            Effect::MoveOut => 19,
        });
    }
    h
}

/// A probe's classifier must make its own entries' changes at this fraction of their rows'
/// validation steps for the vector it induces to be kept; and a zero row joins that vector
/// with the change the classifier makes at more than this fraction of the row's steps.
pub const PROBE_AGREE: f64 = 0.5;

/// Rounds of probing: the vectors one round induces are the next round's probes.
pub const PROBE_ROUNDS: usize = 3;

/// The vectors the group's data induces, to be proposed before the tree's own choices, most
/// refined first (our addition; the reference has no such step).
///
/// A probe is a vector trained on the labels of its non-zero rows alone ([`Labels::probe`]):
/// the other rows are left free instead of being told to keep every value. What the classifier
/// learns from those controllers' steps (after HandViewObject the hand is where it sees the
/// target, before it is not) carries over to the other controllers' steps, where it then
/// changes too (walking away stows the hand: the hand no longer sees the target): the vector
/// of those changes is the predicate's vector when what it learned is the predicate. Only rows
/// whose steps change a feature that the probe's rows change can join: a classifier learns to
/// depend on what separates its before states from its after states, and what it says where
/// only other features change (a target becoming measured, which no probe step showed) is
/// extrapolation. Round one probes every single entry; each later round probes the vectors
/// the previous one induced, until none is new or [`PROBE_ROUNDS`]. Last come the vectors of
/// conjunctions of round one's probes ([`conjunctions`]) where `cfg.conjunctions` asks for them.
///
/// The tree reaches a vector of k entries only after every vector of fewer entries it keeps
/// open, which for the pose predicates of a robot among 11 controllers (HandSees has three
/// entries, ViewableArm four) lies past any budget that exhausts the two-entry level first; a
/// probe costs one training, and what it induces is then trained and judged like any other
/// vector.
pub fn induced_vectors(data: &GroupData, cfg: &SearchConfig) -> Result<Induced, Error> {
    let m = data.allowed.len();
    let mut probes: Vec<EffectVector> = Vec::new();
    for i in (0..m).filter(|&i| data.allowed[i]) {
        for e in [Effect::Add, Effect::Del] {
            let mut v = vec![Effect::None; m];
            v[i] = e;
            probes.push(v);
        }
    }
    let mut probed: HashSet<EffectVector> = probes.iter().cloned().collect();
    let mut rounds: Vec<Vec<EffectVector>> = Vec::new();
    // The first round's probes that fit, with their truth: the literals of the conjunctions.
    let mut literals: Vec<(Vec<usize>, OperatedTruth)> = Vec::new();
    for round in 0..PROBE_ROUNDS {
        if probes.is_empty() {
            break;
        }
        let jobs: Vec<Job> = probes
            .iter()
            .map(|v| Job {
                train: Labels::probe(&data.train, v),
                val: Labels::probe(&data.val, v),
                seed: job_seed(cfg.seed ^ PROBE_SEED, &data.group, v),
            })
            .collect();
        let classifiers = data.train_all(&jobs, &cfg.train, cfg.threads)?;
        let mut induced: Vec<EffectVector> = Vec::new();
        for (probe, classifier) in probes.iter().zip(&classifiers) {
            let truth = OperatedTruth::new(data, classifier)?;
            let dist = truth.distribution(m);
            let set: Vec<usize> = (0..m).filter(|&a| probe[a] != Effect::None).collect();
            let class = |e: Effect| if e.at_operated() == Effect::Add { 1 } else { 2 };
            let fits = set
                .iter()
                .all(|&a| dist[a].is_some_and(|p| p[class(probe[a])] >= PROBE_AGREE));
            if !fits {
                continue;
            }
            if round == 0 && cfg.conjunctions {
                literals.push((set.clone(), truth));
            }
            let shares = |a: usize| {
                data.allowed[a]
                    && set
                        .iter()
                        .any(|&b| !data.changes[a].is_disjoint(&data.changes[b]))
            };
            let v: EffectVector = (0..m)
                .map(|a| match dist[a] {
                    _ if probe[a] != Effect::None => probe[a],
                    Some(p) if shares(a) && p[1] > PROBE_AGREE => Effect::Add,
                    Some(p) if shares(a) && p[2] > PROBE_AGREE => Effect::Del,
                    _ => Effect::None,
                })
                .collect();
            if v != *probe && !induced.contains(&v) {
                induced.push(v);
            }
        }
        probes = induced
            .iter()
            .filter(|v| probed.insert((*v).clone()))
            .cloned()
            .collect();
        rounds.push(induced);
    }
    let mut out = Induced::default();
    for v in rounds.into_iter().rev().flatten() {
        if !out.probed.contains(&v) {
            out.probed.push(v);
        }
    }
    for v in conjunctions(data, &literals) {
        if !out.contains(&v) && !probed.contains(&v) {
            out.conjoined.push(v);
        }
    }
    Ok(out)
}

/// The vectors probes suggest to a group's search ([`induced_vectors`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Induced {
    /// Induced by the probes, the later rounds' first. The tree proposes them before its own,
    /// within the group's budget.
    pub probed: Vec<EffectVector>,
    /// Of conjunctions of round one's probes ([`conjunctions`]; only with
    /// [`SearchConfig::conjunctions`]), none among `probed` or probed itself. Trained after
    /// the tree has spent the budget, on top of it: proposed within it, they displaced the
    /// tree's last candidates, and on Climb-Measure (development seed 3, 200 demonstrations)
    /// the pool lost its best ViewableArm (99.9% → 92.3%) and the learned model 6 of its 10
    /// solved train tasks (docs/deviations.md).
    pub conjoined: Vec<EffectVector>,
}

impl Induced {
    /// Whether `v` is among either kind.
    pub fn contains(&self, v: &EffectVector) -> bool {
        self.probed.contains(v) || self.conjoined.contains(v)
    }

    /// Both kinds, the probes' first.
    pub fn iter(&self) -> impl Iterator<Item = &EffectVector> {
        self.probed.iter().chain(&self.conjoined)
    }
}

/// A conjunction's every row must make one change (or none) at this fraction of its
/// validation steps for its vector to be proposed.
pub const CONJUNCTION_AGREE: f64 = 0.9;

/// Literals a conjunction joins at most.
pub const CONJUNCTION_SIZE: usize = 3;

/// The vectors of conjunctions of two or three first-round probes' classifiers, read off their
/// truth at the operated grounding (our addition, within [`induced_vectors`], opt-in): those
/// whose every row changes one way at ≥ [`CONJUNCTION_AGREE`] of its steps, in the order found.
///
/// A probe learns the simplest thing that separates its rows' before states from their after
/// states, so a predicate that is a conjunction of such things is induced by none of them.
/// Climb-Transport's Reachable(robot, stair) has five entries (+MoveToReachObject,
/// +MoveToPlaceStair, −PickObjectFromTop, −MoveAwayFromOffStair,
/// −MoveToOnStairsHandViewObject): probing +MoveToReachObject learns "next to the stair", which
/// stays true on the stair and so deletes at the step down from it; probing −MoveToOnStairs…
/// learns "not on the stair", and +MoveToPlaceStair "not holding it". Their conjunction has
/// exactly Reachable's vector (the first two's opposite changes at the step down cancel), which
/// no probe and no tree within the budget proposed (development seed 0: 128 candidates, the
/// best Reachable agreement 92%). Reading a conjunction costs no training, only boolean
/// operations on the probes' truth; what it proposes is then trained on its own labels and
/// judged like any other vector. A row joins as it does for a probe: only where its steps
/// change a feature one of the literals' rows change.
fn conjunctions(data: &GroupData, literals: &[(Vec<usize>, OperatedTruth)]) -> Vec<EffectVector> {
    let m = data.allowed.len();
    let n = literals.len();
    let mut combos: Vec<Vec<usize>> = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            combos.push(vec![a, b]);
        }
    }
    for size in 3..=CONJUNCTION_SIZE {
        let smaller: Vec<Vec<usize>> = combos
            .iter()
            .filter(|c| c.len() == size - 1)
            .cloned()
            .collect();
        for c in smaller {
            for k in c[c.len() - 1] + 1..n {
                let mut next = c.clone();
                next.push(k);
                combos.push(next);
            }
        }
    }
    let mut out: Vec<EffectVector> = Vec::new();
    for combo in combos {
        let mut truth = literals[combo[0]].1.clone();
        for &k in &combo[1..] {
            let other = &literals[k].1;
            for (x, y) in truth.before.iter_mut().zip(&other.before) {
                *x &= *y;
            }
            for (x, y) in truth.after.iter_mut().zip(&other.after) {
                *x &= *y;
            }
        }
        let rows: BTreeSet<usize> = combo.iter().flat_map(|&k| literals[k].0.clone()).collect();
        let shares = |a: usize| {
            rows.iter()
                .any(|&b| !data.changes[a].is_disjoint(&data.changes[b]))
        };
        let mut v = vec![Effect::None; m];
        let mut certain = true;
        for (a, dist) in truth.distribution(m).into_iter().enumerate() {
            let Some(p) = dist.filter(|_| data.allowed[a]) else {
                continue;
            };
            let (class, fraction) = (0..3)
                .map(|k| (k, p[k]))
                .fold((0, -1.0), |best, x| if x.1 > best.1 { x } else { best });
            if fraction < CONJUNCTION_AGREE {
                certain = false;
                break;
            }
            if shares(a) {
                v[a] = [Effect::None, Effect::Add, Effect::Del][class];
            }
        }
        if certain && v.iter().any(|e| *e != Effect::None) && !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// Mixed into a probe's network seed, so that a probe and the candidate of the same vector
/// (trained on other labels) do not share an initialisation by construction.
const PROBE_SEED: u64 = 0x0050_0B5E;

/// Progress of a group's search, reported after each trained batch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SearchProgress {
    /// Candidates evaluated so far.
    pub evaluated: usize,
    /// Of those, accepted.
    pub accepted: usize,
    /// The budget.
    pub budget: usize,
}

/// Searches a group's effect vectors; returns every evaluated candidate, accepted or not.
///
/// The probes' vectors ([`Induced::probed`]) come first and the tree's fill the budget; the
/// vectors of the probes' conjunctions ([`Induced::conjoined`]) the tree did not propose are
/// trained last, beyond the budget, so that they add to what the tree reaches and never take
/// its place.
pub fn search_group(
    data: &GroupData,
    cfg: &SearchConfig,
    progress: &(dyn Fn(SearchProgress) + Sync),
) -> Result<Vec<Candidate>, Error> {
    let mut tree = Tree::new(data.allowed.clone(), cfg.max_level, cfg.guidance_thresh);
    tree.allow_moves(&data.twins);
    let induced = if cfg.probe && cfg.budget > 0 {
        induced_vectors(data, cfg)?
    } else {
        Induced::default()
    };
    for v in &induced.probed {
        tree.suggest(v);
    }
    let mut out: Vec<Candidate> = Vec::new();
    let report = |out: &[Candidate], budget: usize| {
        progress(SearchProgress {
            evaluated: out.len(),
            accepted: out.iter().filter(|c| c.accepted).count(),
            budget,
        })
    };
    while out.len() < cfg.budget {
        // Propose a batch; no value updates happen within it (as in the reference).
        let mut vectors = Vec::new();
        while vectors.len() < cfg.batch.max(1) && out.len() + vectors.len() < cfg.budget {
            match tree.propose() {
                Some(v) => vectors.push(v),
                None => break,
            }
        }
        if vectors.is_empty() {
            break;
        }
        for c in evaluate_batch(data, cfg, vectors, &induced)? {
            tree.update(&c.vector, &c.guidance);
            out.push(c);
        }
        report(&out, cfg.budget);
    }
    let extra: Vec<EffectVector> = induced
        .conjoined
        .iter()
        .filter(|v| !out.iter().any(|c| &c.vector == *v))
        .cloned()
        .collect();
    let budget = out.len() + extra.len();
    for batch in extra.chunks(cfg.batch.max(1)) {
        out.extend(evaluate_batch(data, cfg, batch.to_vec(), &induced)?);
        report(&out, budget);
    }
    Ok(out)
}

/// Trains and judges one batch of `vectors`: each classifier on its vector's labels, the near
/// misses again for longer, then acceptance.
fn evaluate_batch(
    data: &GroupData,
    cfg: &SearchConfig,
    vectors: Vec<EffectVector>,
    induced: &Induced,
) -> Result<Vec<Candidate>, Error> {
    let jobs: Vec<Job> = vectors
        .iter()
        .map(|v| Job {
            train: Labels::new(&data.train, v),
            val: Labels::new(&data.val, v),
            seed: job_seed(cfg.seed, &data.group, v),
        })
        .collect();
    let classifiers = data.train_all(&jobs, &cfg.train, cfg.threads)?;
    let judge = |classifier: &Classifier, vector: &EffectVector| -> Result<_, Error> {
        let truth = OperatedTruth::new(data, classifier)?;
        let g = guidance(&truth, vector, cfg.entropy_w, cfg.loss_w);
        let accepted = g.iter().sum::<f64>() < cfg.guidance_thresh
            && classifier.val_loss < cfg.loss_thresh
            && usable_as_precondition(&truth, vector);
        Ok((g, accepted))
    };
    let mut judged = Vec::with_capacity(vectors.len());
    for (vector, classifier) in vectors.iter().zip(&classifiers) {
        judged.push(judge(classifier, vector)?);
    }
    let mut classifiers = classifiers;
    // Near misses are trained again, longer, from the same seed (so the first steps are
    // the same), all of the batch's together; then judged anew. Only those the guidance
    // rejected: one rejected by `usable_as_precondition` alone is a classifier that
    // already fits its vector, and a vector no precondition can use stays that way.
    let near: Vec<usize> = (0..vectors.len())
        .filter(|&k| {
            let (g, accepted) = &judged[k];
            let sum = g.iter().sum::<f64>();
            cfg.refine_factor > 1
                && !accepted
                && classifiers[k].val_loss < cfg.loss_thresh
                && sum >= cfg.guidance_thresh
                && sum < cfg.refine_guidance
        })
        .collect();
    if !near.is_empty() {
        let long = TrainConfig {
            steps: cfg.train.steps * cfg.refine_factor,
            ..cfg.train.clone()
        };
        let again: Vec<Job> = near.iter().map(|&k| jobs[k].clone()).collect();
        let refined = data.train_all(&again, &long, cfg.threads)?;
        for (&k, c) in near.iter().zip(refined) {
            judged[k] = judge(&c, &vectors[k])?;
            classifiers[k] = c;
        }
    }
    Ok(vectors
        .into_iter()
        .zip(classifiers)
        .zip(judged)
        .map(|((vector, classifier), (guidance, accepted))| Candidate {
            group: data.group.clone(),
            induced: induced.contains(&vector),
            vector,
            classifier,
            guidance,
            accepted,
        })
        .collect())
}
