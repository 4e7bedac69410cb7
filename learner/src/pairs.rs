//! The grounding pairs of a typed group over a set of transitions: for every transition and
//! every grounding of the group in its state, the classifier inputs before and after the step.
//!
//! Every candidate effect vector of a group is trained on the same pairs; only the labels
//! ([`crate::labels::Labels`]) differ. Building the inputs once per group, not once per
//! candidate, is what lets the candidates of a search iteration train stacked.

use crate::group::Group;
use crate::labels::{Encoder, groundings};
use crate::transitions::Transitions;
use ivntr_compiler::ir::Domain;

/// How a grounding relates to the step of its transition.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PairKind {
    /// The grounding the step operates on ([`Group::operated`]).
    Operated,
    /// A binary group's operated grounding's twin ([`Group::twin`]): another grounding to the
    /// labels unless the entry is a move.
    Twin,
    /// A unary group's operated grounding's twin: another argument of the step to the labels
    /// unless the entry is a move.
    TwinArgument,
    /// A unary grounding whose object is one of the step's arguments but not the operated one:
    /// an add or delete says nothing about it.
    OtherArgument,
    /// Any other grounding.
    Other,
}

/// Grounding pairs of one group over chosen transitions.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Pairs {
    /// Input width.
    pub width: usize,
    /// Inputs before the step, row-major, one row per pair.
    pub before: Vec<f32>,
    /// Inputs after the step, aligned with `before`.
    pub after: Vec<f32>,
    /// The controller of each pair's step.
    pub controller: Vec<usize>,
    /// The index (into [`Transitions::all`]) of each pair's transition.
    pub transition: Vec<usize>,
    /// How each pair's grounding relates to its step.
    pub kind: Vec<PairKind>,
    /// Whether the pair's input changes over the step. An unchanged input gives the same
    /// prediction before and after, so its L_zero term is zero for every classifier.
    pub changed: Vec<bool>,
    /// Where the inputs' point sets lie ([`crate::clouds`]); none for most groups.
    pub clouds: crate::clouds::CloudShape,
}

impl Pairs {
    /// The pairs of `group` over the transitions `chosen` (indices into `t.all`).
    pub fn build(domain: &Domain, group: &Group, t: &Transitions, chosen: &[usize]) -> Self {
        Self::build_with(domain, group, t, chosen, crate::ablation::Input::default())
    }

    /// [`Pairs::build`], encoded as `input` says.
    pub fn build_with(
        domain: &Domain,
        group: &Group,
        t: &Transitions,
        chosen: &[usize],
        input: crate::ablation::Input,
    ) -> Self {
        let encoder = Encoder::with_input(domain, group, input);
        let mut p = Pairs {
            width: encoder.width(),
            clouds: encoder.cloud_shape(),
            ..Default::default()
        };
        for &i in chosen {
            let tr = &t.all[i];
            let operated = group.operated(domain, tr.controller, &tr.objects);
            let twin = group.twin(domain, tr.controller, &tr.objects);
            for g in groundings(group, &tr.before) {
                let kind = if operated.as_ref() == Some(&g) {
                    PairKind::Operated
                } else if twin.as_ref() == Some(&g) {
                    if group.types.len() == 1 {
                        PairKind::TwinArgument
                    } else {
                        PairKind::Twin
                    }
                } else if group.types.len() == 1 && tr.objects.contains(&g[0]) {
                    PairKind::OtherArgument
                } else {
                    PairKind::Other
                };
                let start = p.before.len();
                encoder.encode(&tr.before, &g, &mut p.before);
                encoder.encode(&tr.after, &g, &mut p.after);
                p.changed.push(p.before[start..] != p.after[start..]);
                p.controller.push(tr.controller);
                p.transition.push(i);
                p.kind.push(kind);
            }
        }
        p
    }

    /// Number of pairs.
    pub fn len(&self) -> usize {
        self.kind.len()
    }

    /// Whether there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.kind.is_empty()
    }

    /// These pairs without their inputs: everything but `before` and `after`.
    pub fn clone_labels(&self) -> Pairs {
        Pairs {
            width: self.width,
            before: Vec::new(),
            after: Vec::new(),
            controller: self.controller.clone(),
            transition: self.transition.clone(),
            kind: self.kind.clone(),
            changed: self.changed.clone(),
            clouds: self.clouds,
        }
    }
}

/// Min-max statistics of classifier inputs: `x ↦ (x − shift) / scale`.
#[derive(Clone, Debug, PartialEq)]
pub struct Normaliser {
    /// Per-column minimum.
    pub shift: Vec<f32>,
    /// Per-column range (1 where the column is constant).
    pub scale: Vec<f32>,
    /// Whether [`Normaliser::apply`] clamps to `[0, 1]` (ours; switched off by
    /// [`crate::ablation::Ablation::Clamp`]). Not stored with the weights: a file records the
    /// ablation instead.
    pub clamp: bool,
}

impl Normaliser {
    /// Statistics over every row, before and after, of the training pairs; a point set's
    /// columns share one shift and scale per channel ([`Normaliser::tie`]).
    pub fn fit(pairs: &Pairs) -> Self {
        let blocks = [pairs.before.as_slice(), pairs.after.as_slice()];
        let mut n = Self::of_rows(pairs.width, blocks);
        n.tie(&pairs.clouds, pairs.width, blocks);
        n
    }

    /// Gives every point of every point set in `shape` the same statistics per channel: the
    /// range over all of them in `blocks` (rows of width `d`). A point's index carries no
    /// meaning, and the point network that reads them is the same for every point.
    pub fn tie(&mut self, shape: &crate::clouds::CloudShape, d: usize, blocks: [&[f32]; 2]) {
        let c = shape.channels;
        if shape.is_empty() || c == 0 || d == 0 {
            return;
        }
        let (mut lo, mut hi) = (vec![f32::INFINITY; c], vec![f32::NEG_INFINITY; c]);
        for rows in blocks {
            for r in rows.chunks_exact(d) {
                for p in r[shape.flat..].chunks_exact(c) {
                    for (ch, &x) in p.iter().enumerate() {
                        lo[ch] = lo[ch].min(x);
                        hi[ch] = hi[ch].max(x);
                    }
                }
            }
        }
        for i in shape.flat..d {
            let ch = (i - shape.flat) % c;
            let (l, h) = (lo[ch], hi[ch]);
            self.shift[i] = if l.is_finite() { l } else { 0.0 };
            self.scale[i] = if h - l > 1e-9 { h - l } else { 1.0 };
        }
    }

    /// Statistics over rows of width `d`, taken from each slice in `blocks`.
    pub fn of_rows<'a>(d: usize, blocks: impl IntoIterator<Item = &'a [f32]>) -> Self {
        let mut lo = vec![f32::INFINITY; d];
        let mut hi = vec![f32::NEG_INFINITY; d];
        for rows in blocks {
            for r in rows.chunks(d.max(1)) {
                for (j, &x) in r.iter().enumerate() {
                    lo[j] = lo[j].min(x);
                    hi[j] = hi[j].max(x);
                }
            }
        }
        Normaliser {
            shift: lo
                .iter()
                .map(|&l| if l.is_finite() { l } else { 0.0 })
                .collect(),
            scale: lo
                .iter()
                .zip(&hi)
                .map(|(&l, &h)| if h - l > 1e-9 { h - l } else { 1.0 })
                .collect(),
            clamp: true,
        }
    }

    /// Normalised copy of rows, each value clamped to `[0, 1]`: the range the statistics were
    /// taken over.
    ///
    /// The clamp is a no-op on the data the statistics came from; it matters on new states. A
    /// ReLU network extrapolates linearly past its training range, and test tasks have more
    /// objects than training tasks: Satellites' object ids run 0–1 in training and reach 2 in
    /// test, and with an unclamped id the learned Sees and the samplers failed on every test
    /// task naming object 2 (seed 3: 43/50 solved; clamped: 50/50). Saturating an unseen value
    /// at the nearest seen one is what a network trained on that range can answer for.
    pub fn apply(&self, rows: &[f32]) -> Vec<f32> {
        let d = self.shift.len().max(1);
        let (lo, hi) = if self.clamp {
            (0.0, 1.0)
        } else {
            (f32::NEG_INFINITY, f32::INFINITY)
        };
        rows.chunks(d)
            .flat_map(|r| {
                r.iter()
                    .zip(&self.shift)
                    .zip(&self.scale)
                    .map(move |((x, a), b)| ((x - a) / b).clamp(lo, hi))
            })
            .collect()
    }

    /// The statistics of the first `k` columns.
    pub fn prefix(&self, k: usize) -> Normaliser {
        Normaliser {
            shift: self.shift[..k.min(self.shift.len())].to_vec(),
            scale: self.scale[..k.min(self.scale.len())].to_vec(),
            clamp: self.clamp,
        }
    }

    /// This normaliser, clamping as `input` says.
    pub fn with_input(mut self, input: crate::ablation::Input) -> Self {
        self.clamp = input.clamp;
        self
    }
}

impl Pairs {
    /// These pairs with only the first `k` columns of each row (a classifier's flat input,
    /// without the pooled point-set features that follow it). `k` is at most the flat part's
    /// width, so the prefix holds no point set.
    pub fn prefix(&self, k: usize) -> Pairs {
        let d = self.width.max(1);
        let cut = |rows: &[f32]| -> Vec<f32> {
            rows.chunks_exact(d)
                .flat_map(|r| r[..k.min(r.len())].iter().copied())
                .collect()
        };
        Pairs {
            width: k.min(self.width),
            before: cut(&self.before),
            after: cut(&self.after),
            clouds: crate::clouds::CloudShape::default(),
            ..self.clone_labels()
        }
    }

    /// The pairs at `indices`, in that order.
    pub fn subset(&self, indices: &[usize]) -> Pairs {
        let d = self.width;
        let mut p = Pairs {
            width: d,
            clouds: self.clouds,
            ..Default::default()
        };
        for &i in indices {
            p.before.extend_from_slice(&self.before[i * d..(i + 1) * d]);
            p.after.extend_from_slice(&self.after[i * d..(i + 1) * d]);
            p.controller.push(self.controller[i]);
            p.transition.push(self.transition[i]);
            p.kind.push(self.kind[i]);
            p.changed.push(self.changed[i]);
        }
        p
    }
}
