//! The Grammar baseline (Silver et al., AAAI'23; Table I's "Grammar"): predicates enumerated
//! from a feature grammar instead of invented by effect-vector search, then selected, turned
//! into operators and given samplers exactly as IVNTR's pool is (`crate::model::learn`).
//!
//! The grammar: for each object type and each input column of its objects (the flat features,
//! ids excepted, and the pose orientations of [`crate::poses`]; constant columns skipped), the
//! single-feature inequalities `x > c`; their negations `x ≤ c`; and the universal
//! quantifications of both over the type (nullary: "every block is low"). Constants come from
//! halving the column's range in the training data, `lo + (hi − lo)·k/2^(d+1)` for odd k at
//! depth d, as the reference's constant generator does, and each production has a cost (the
//! prior): an inequality at depth d costs 1 + d, negation and quantification add one each.
//! Candidates are offered to selection cheapest first, at most [`GrammarConfig::max_candidates`]
//! of them, after the same filters and equivalence pruning as IVNTR's variants: an effect
//! vector distilled from the candidate's values on the transitions, with entropy below the
//! threshold, that changes something and allows a precondition. The reference's grammar
//! search was never run to the end (`shared/reference/ivntr-reference.md` §4.2); the bound makes
//! ours finish.
//!
//! A grammar predicate is a pool base like any other: a network over its group's normalised
//! input whose logit is `K·(x_j − t)` — exact, not trained (hidden width 2:
//! `relu(x_j − t)` and `relu(t − x_j)`) — so the pool and model files, selection, operators,
//! samplers and planning are IVNTR's, unchanged.

use crate::classifier::{Activation, Classifier, Error};
use crate::group::Group;
use crate::labels::Effect;
use crate::pairs::{Normaliser, Pairs};
use crate::pool::{Base, GroupReport, Pool, add_forms, agreements, dedup};
use crate::transitions::Transitions;
use crate::variants::{Form, Quantifier};
use candle_core::{Device, Tensor};
use ivntr_compiler::ir::Domain;

/// Settings of the grammar's enumeration.
#[derive(Clone, Debug, PartialEq)]
pub struct GrammarConfig {
    /// Halving depths of the constants per column: depth d adds 2^d constants.
    pub depths: u32,
    /// Candidates offered to selection at most (cheapest first).
    pub max_candidates: usize,
    /// A candidate's distilled effect vector must have summed entropy below this (IVNTR's
    /// variant threshold).
    pub guidance_thresh: f64,
}

impl Default for GrammarConfig {
    fn default() -> Self {
        GrammarConfig {
            depths: 3,
            max_candidates: 200,
            guidance_thresh: 0.1,
        }
    }
}

/// The logit's slope: a normalised column a thousandth past the constant gives a logit of 1.
const SLOPE: f32 = 1000.0;

/// The network of `x_j > t` over rows of `width` floats normalised by `normaliser`.
fn inequality(normaliser: Normaliser, j: usize, t: f32) -> Result<Classifier, Error> {
    let d = normaliser.shift.len();
    let dev = Device::Cpu;
    let mut w0 = vec![0f32; d * 2];
    w0[j * 2] = 1.0;
    w0[j * 2 + 1] = -1.0;
    let layers = vec![
        (
            Tensor::from_vec(w0, (d, 2), &dev)?,
            Tensor::from_vec(vec![-t, t], 2, &dev)?,
        ),
        (
            Tensor::from_vec(vec![1f32, 0.0, 0.0, 1.0], (2, 2), &dev)?,
            Tensor::from_vec(vec![0f32, 0.0], 2, &dev)?,
        ),
        (
            Tensor::from_vec(vec![SLOPE, -SLOPE], (2, 1), &dev)?,
            Tensor::from_vec(vec![0f32], 1, &dev)?,
        ),
    ];
    Ok(Classifier {
        activation: Activation::Relu,
        normaliser,
        layers,
        val_loss: 0.0,
        clouds: None,
    })
}

/// The constants of one column, as fractions of its normalised range, with their cost.
fn constants(depths: u32) -> Vec<(f32, f64)> {
    let mut out = Vec::new();
    for d in 0..depths {
        let n = 1u32 << (d + 1);
        for k in (1..n).step_by(2) {
            out.push((k as f32 / n as f32, 1.0 + d as f64));
        }
    }
    out
}

/// The forms of a unary grammar base: itself, its negation, and the universal quantification
/// of both.
fn forms() -> [Form; 4] {
    let forall = [Some(Quantifier::Forall), None];
    [
        Form::BASIC,
        Form {
            negated: true,
            quantified: [None, None],
        },
        Form {
            negated: false,
            quantified: forall,
        },
        Form {
            negated: true,
            quantified: forall,
        },
    ]
}

/// What a form adds to its inequality's cost: one per negation and per quantifier.
fn form_cost(form: &Form) -> f64 {
    f64::from(u8::from(form.negated)) + form.quantified.iter().flatten().count() as f64
}

/// Enumerates the grammar's predicates over `t` into a pool (names `P1`, … cheapest first),
/// with their agreement with the oracle predicates measured as for an invented pool.
pub fn enumerate(domain: &Domain, t: &Transitions, cfg: &GrammarConfig) -> Result<Pool, Error> {
    let mut pool = Pool::default();
    let none = vec![Effect::None; domain.controllers.len()];
    // The inequality's cost of each base.
    let mut base_cost: Vec<f64> = Vec::new();
    for ty in 0..domain.types.len() {
        let group = Group {
            types: vec![ty],
            binding: vec![0],
        };
        let start = std::time::Instant::now();
        let pairs = Pairs::build(domain, &group, t, &t.train);
        if pairs.is_empty() {
            continue;
        }
        let normaliser = Normaliser::fit(&pairs);
        let before = pool.predicates.len();
        let mut bases = 0;
        // The grammar states single features: a cloud's points are no feature of their own
        // (its centroid, in the flat part, is).
        let features = if pairs.clouds.is_empty() {
            pairs.width
        } else {
            pairs.clouds.flat
        };
        for j in 0..features {
            if column_constant(&pairs, j) {
                continue;
            }
            for (c, cost) in constants(cfg.depths) {
                let base = pool.bases.len();
                pool.bases.push(Base {
                    group: group.clone(),
                    vector: none.clone(),
                    classifier: inequality(normaliser.clone(), j, c)?,
                    input: Default::default(),
                });
                base_cost.push(cost);
                bases += 1;
                let had = pool.predicates.len();
                add_forms(domain, t, &mut pool, base, cfg.guidance_thresh, &forms())?;
                // A base's own effect vector is its basic form's, where it has one (the file
                // records one per base).
                if let Some(p) = pool.predicates[had..]
                    .iter()
                    .find(|p| p.form == Form::BASIC)
                {
                    pool.bases[base].vector = p.vector.clone();
                }
            }
        }
        pool.groups.push(GroupReport {
            group,
            evaluated: bases,
            accepted: pool.predicates.len() - before,
            induced: 0,
            seconds: start.elapsed().as_secs_f64(),
            tried: Vec::new(),
        });
    }
    // Cheapest first (stable: enumeration order within a cost), so that equivalence pruning
    // keeps the simpler of two equivalent candidates; then the bound.
    let cost = |p: &crate::pool::Invented| base_cost[p.base] + form_cost(&p.form);
    pool.predicates.sort_by(|a, b| cost(a).total_cmp(&cost(b)));
    dedup(domain, t, &mut pool)?;
    pool.predicates.truncate(cfg.max_candidates);
    drop_unused_bases(&mut pool);
    for (i, p) in pool.predicates.iter_mut().enumerate() {
        p.name = format!("P{}", i + 1);
    }
    agreements(domain, t, &mut pool)?;
    Ok(pool)
}

/// Whether column `j` of the pairs never changes value (the normaliser's scale is then 1).
fn column_constant(pairs: &Pairs, j: usize) -> bool {
    let d = pairs.width;
    let first = pairs.before.get(j).copied();
    [&pairs.before, &pairs.after]
        .iter()
        .all(|rows| rows.chunks(d).all(|r| Some(r[j]) == first))
}

/// Removes the bases no candidate uses, renumbering the candidates' `base`.
fn drop_unused_bases(pool: &mut Pool) {
    let mut used = vec![false; pool.bases.len()];
    for p in &pool.predicates {
        used[p.base] = true;
    }
    let mut new_index = vec![usize::MAX; pool.bases.len()];
    let mut kept = Vec::new();
    for (i, b) in std::mem::take(&mut pool.bases).into_iter().enumerate() {
        if used[i] {
            new_index[i] = kept.len();
            kept.push(b);
        }
    }
    pool.bases = kept;
    for p in &mut pool.predicates {
        p.base = new_index[p.base];
    }
}
