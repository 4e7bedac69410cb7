//! Effect vectors and the labels they imply for a predicate's classifier.
//!
//! For a transition of controller `a` and a candidate vector Δ, let δ = Δ[a] and `g` the
//! grounding the step operates on ([`Group::operated`]):
//! - δ = add: `g` is false before and true after (the L_one targets); every other grounding
//!   must keep its value (the L_zero pairs) — for unary groups only objects that are not the
//!   step's arguments, whose other arguments of the type stay unconstrained;
//! - δ = del: the mirror image;
//! - δ = move-in: `g` is added and its *twin* deleted (the twin is `g` with the argument whose
//!   type the controller has twice replaced by the other one: a predicate that moves, as a
//!   robot's room with Move(r, from, to)); every other grounding keeps its value;
//! - δ = move-out: `g` is deleted and its twin added;
//! - δ = none: every grounding keeps its value.

use crate::group::Group;
use crate::pairs::{PairKind, Pairs};
use ivntr_compiler::ir::Domain;
use ivntr_compiler::state::State;
use ivntr_compiler::types::FeatureKind;
use ivntr_compiler::value::ObjId;

/// One entry of an effect vector; on disk `none`, `add`, `delete`, `move-in`, `move-out`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Effect {
    /// The controller leaves the predicate unchanged.
    None,
    /// It makes the operated grounding true.
    Add,
    /// It makes the operated grounding false.
    #[serde(rename = "delete")]
    Del,
    /// It makes the operated grounding true and its twin ([`Group::twin`]) false: the
    /// predicate moves in. A single binding cannot say this with add or delete: an add at
    /// `At(r, to)` leaves `At(r, from)` to keep its value, which Move does not.
    MoveIn,
    /// It makes the operated grounding false and its twin true: the predicate moves out.
    MoveOut,
}

impl Effect {
    /// What it does to the operated grounding.
    pub fn at_operated(self) -> Effect {
        match self {
            Effect::Add | Effect::MoveIn => Effect::Add,
            Effect::Del | Effect::MoveOut => Effect::Del,
            Effect::None => Effect::None,
        }
    }

    /// What it does to the operated grounding's twin.
    pub fn at_twin(self) -> Effect {
        match self {
            Effect::MoveIn => Effect::Del,
            Effect::MoveOut => Effect::Add,
            _ => Effect::None,
        }
    }

    /// The entry with these effects on the operated grounding and on its twin.
    pub fn from_parts(operated: Effect, twin: Effect) -> Effect {
        match (operated, twin) {
            (Effect::Add, Effect::Del) => Effect::MoveIn,
            (Effect::Del, Effect::Add) => Effect::MoveOut,
            (e, _) => e,
        }
    }

    /// Whether it adds anything (the operated grounding or its twin).
    pub fn adds(self) -> bool {
        self.at_operated() == Effect::Add || self.at_twin() == Effect::Add
    }

    /// Whether it deletes anything.
    pub fn deletes(self) -> bool {
        self.at_operated() == Effect::Del || self.at_twin() == Effect::Del
    }
}

/// One [`Effect`] per controller, in the domain's controller order.
pub type EffectVector = Vec<Effect>;

/// The effect vector a spec predicate has under the spec's oracle operators: add where some
/// operator of the controller adds it, delete where one deletes it. Used to check the learner
/// against known answers (tests, benchmarks); invention never reads it.
pub fn oracle_vector(domain: &Domain, pred: usize) -> EffectVector {
    (0..domain.controllers.len())
        .map(|c| {
            let ops: Vec<_> = domain
                .operators
                .iter()
                .filter(|o| o.controller == c)
                .collect();
            if ops.iter().any(|o| o.add.iter().any(|a| a.pred == pred)) {
                Effect::Add
            } else if ops.iter().any(|o| o.del.iter().any(|a| a.pred == pred)) {
                Effect::Del
            } else {
                Effect::None
            }
        })
        .collect()
}

/// Every grounding of a group's types in a state (binary: of distinct objects).
pub fn groundings(group: &Group, state: &State) -> Vec<Vec<ObjId>> {
    let objs = &state.objects;
    let of = |t: usize| objs.by_type.get(t).cloned().unwrap_or_default();
    match group.types.as_slice() {
        [t] => of(*t).into_iter().map(|o| vec![o]).collect(),
        [t1, t2] => {
            let (a, b) = (of(*t1), of(*t2));
            a.iter()
                .flat_map(|&x| b.iter().filter(move |&&y| y != x).map(move |&y| vec![x, y]))
                .collect()
        }
        _ => Vec::new(),
    }
}

/// The classifier input of a group's groundings: the flat features of its objects,
/// concatenated, and for a binary group the differences `first − second` of every float of the
/// features the two types share by name and kind (positions, say), then their absolute values;
/// pose features get [`crate::poses`]' encodings and id features [`crate::ids`]' equalities.
/// A relational input, as the reference's `PosRelRot` encoders give the Climb domains; without
/// it a binary MLP on raw features settles on shortcuts (Blocks `On` learned as "the first
/// block is not lifted", 20–30% agreement; with the differences it is recovered).
///
/// The absolute values make "close in y" one threshold instead of a bump two units must carve
/// out of a signed difference. Blocks `On` trained on its true effect vector (500 demos, six
/// training seeds) judged 1000 held-out initial states with 0–5 false positives per seed (one
/// run failed outright with 3492) — a block on a neighbouring pile 0.1 away, which then never
/// looks clear — and with the absolute values 0 in every run.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Encoder {
    /// The group's argument types.
    types: Vec<usize>,
    /// Float offset of each argument's block within the input.
    widths: Vec<usize>,
    /// `(float of the first argument, float of the second)` whose difference, and then its
    /// absolute value, is appended (features the two types share by name and kind, poses
    /// excepted: those get [`crate::poses`]' relative encodings instead).
    pub differences: Vec<(usize, usize)>,
    /// The domain's pose features.
    poses: crate::poses::PoseLayout,
    /// The domain's id features ([`crate::ids`]).
    ids: crate::ids::IdLayout,
    /// The domain's cloud features ([`crate::clouds`]).
    clouds: crate::clouds::CloudLayout,
    /// Whether the differences' absolute values follow them (switched off by
    /// [`crate::ablation::Ablation::AbsDifferences`]).
    abs_differences: bool,
}

impl Encoder {
    /// The encoder of a group, with ivntr's encodings.
    pub fn new(domain: &Domain, group: &Group) -> Self {
        Self::with_input(domain, group, crate::ablation::Input::default())
    }

    /// The encoder of a group, with the encodings `input` keeps.
    pub fn with_input(domain: &Domain, group: &Group, input: crate::ablation::Input) -> Self {
        let clouds = crate::clouds::CloudLayout::new(domain);
        let widths: Vec<usize> = group
            .types
            .iter()
            .map(|&t| clouds.flat_width(t, domain.types[t].width))
            .collect();
        let mut differences = Vec::new();
        if let [t1, t2] = group.types.as_slice() {
            let (a, b) = (&domain.types[*t1], &domain.types[*t2]);
            for f in &a.features {
                if let Some(g) = b.feature(&f.name)
                    && g.kind == f.kind
                    && f.observed
                    && g.observed
                    && !matches!(
                        f.kind,
                        FeatureKind::Pose3
                            | FeatureKind::Pose2
                            | FeatureKind::Id
                            | FeatureKind::Cloud(_)
                    )
                {
                    let n = f.kind.width();
                    differences.extend((0..n).map(|c| (f.offset + c, g.offset + c)));
                }
            }
        }
        Encoder {
            types: group.types.clone(),
            widths,
            differences,
            poses: crate::poses::PoseLayout::new(domain),
            ids: crate::ids::IdLayout::new(domain),
            clouds,
            abs_differences: input.abs_differences,
        }
    }

    /// Input width.
    pub fn width(&self) -> usize {
        self.cloud_shape().width()
    }

    /// Where the input's point sets lie ([`crate::clouds`]); no set for a group whose types
    /// have no observed cloud.
    pub fn cloud_shape(&self) -> crate::clouds::CloudShape {
        let sets: usize = self.types.iter().map(|&t| self.clouds.sets(t)).sum();
        let points = if sets == 0 { 0 } else { crate::clouds::POINTS };
        let channels = if sets == 0 { 0 } else { self.clouds.channels() };
        let flat = self.width_without_points();
        crate::clouds::CloudShape {
            flat,
            sets,
            points,
            channels,
        }
    }

    fn width_without_points(&self) -> usize {
        let unary: usize = self.types.iter().map(|&t| self.poses.unary_width(t)).sum();
        let pair = match self.types.as_slice() {
            [a, b] => self.poses.pair_width(*a, *b) + self.ids.pair_width(*a, *b),
            _ => 0,
        };
        let per_difference = if self.abs_differences { 2 } else { 1 };
        self.widths.iter().sum::<usize>() + unary + per_difference * self.differences.len() + pair
    }

    /// Appends the input of `grounding` in `state` to `out`: the objects' flat features (ids
    /// read as 0), their pose orientations, then for a binary group the shared features'
    /// differences and their absolute values, the relative poses and the id equalities; last,
    /// each object's point sets ([`crate::clouds`]; cloud features leave the flat part as
    /// centroids).
    pub fn encode(&self, state: &State, grounding: &[ObjId], out: &mut Vec<f32>) {
        for (&o, &t) in grounding.iter().zip(&self.types) {
            self.clouds.object(&self.ids, t, state.object(o), out);
        }
        for (&o, &t) in grounding.iter().zip(&self.types) {
            self.poses.unary(t, state.object(o), out);
        }
        if let [x, y] = grounding {
            let (a, b) = (state.object(*x), state.object(*y));
            if !self.differences.is_empty() {
                out.extend(self.differences.iter().map(|&(i, j)| (a[i] - b[j]) as f32));
                if self.abs_differences {
                    out.extend(
                        self.differences
                            .iter()
                            .map(|&(i, j)| (a[i] - b[j]).abs() as f32),
                    );
                }
            }
            self.poses.pair(self.types[0], a, self.types[1], b, out);
            self.ids.pair(self.types[0], a, self.types[1], b, out);
        }
        for (&o, &t) in grounding.iter().zip(&self.types) {
            self.clouds.points(t, state.object(o), out);
        }
    }
}

/// The labels an effect vector gives a group's [`Pairs`].
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Labels {
    /// L_one: `(pair, added)`: the pair's grounding is false before and true after the step
    /// when `added`, the reverse otherwise.
    pub one: Vec<(usize, bool)>,
    /// L_zero: pairs whose grounding keeps its value over the step (those whose input
    /// changes; see [`Pairs::changed`]).
    pub zero: Vec<usize>,
}

impl Labels {
    /// The labels of `vector` on `pairs`.
    pub fn new(pairs: &Pairs, vector: &EffectVector) -> Self {
        let mut l = Labels::default();
        for (i, (&c, &kind)) in pairs.controller.iter().zip(&pairs.kind).enumerate() {
            match (vector.get(c).copied().unwrap_or(Effect::None), kind) {
                // Only pairs whose input changes: the others' L_zero term is zero whatever
                // the classifier, and sampling them would dilute the mini-batches (in Blocks
                // most pairs of a step do not involve the moved block).
                (Effect::None, _) | (_, PairKind::Other) => {
                    if pairs.changed[i] {
                        l.zero.push(i)
                    }
                }
                (e, PairKind::Operated) => l.one.push((i, e.at_operated() == Effect::Add)),
                (e, PairKind::Twin) => match e.at_twin() {
                    Effect::None => {
                        if pairs.changed[i] {
                            l.zero.push(i)
                        }
                    }
                    t => l.one.push((i, t == Effect::Add)),
                },
                (e, PairKind::TwinArgument) => match e.at_twin() {
                    Effect::None => {}
                    t => l.one.push((i, t == Effect::Add)),
                },
                (_, PairKind::OtherArgument) => {}
            }
        }
        l
    }

    /// The labels of a *probe* of `vector` ([`crate::search::induced_vectors`]): those of its
    /// non-zero rows only. A zero row says nothing, where [`Labels::new`] has it keep every
    /// grounding's value, so that the classifier is free to change the predicate wherever
    /// what it learned from the other rows' steps says it changes.
    pub fn probe(pairs: &Pairs, vector: &EffectVector) -> Self {
        let mut l = Labels::new(pairs, vector);
        let silent = |i: &usize| vector.get(pairs.controller[*i]) == Some(&Effect::None);
        l.zero.retain(|i| !silent(i));
        l
    }
}
