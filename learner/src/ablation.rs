//! Ablations: ivntr's deviations from the reference that change results, each of which can be
//! switched off to measure what it buys (`ivntr run --ablate`, docs/deviations.md).
//!
//! A deviation switched off is recorded where it changes what a file means: a pool's base
//! classifiers record the input encodings they were trained with, a model every ablation it
//! was learned under, so that loading one reads its inputs as they were written.

use serde::{Deserialize, Serialize};

/// One deviation from the reference, switched off.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Ablation {
    /// Skeleton search without duplicate detection: every path to a state is expanded, as in
    /// the reference (planning at evaluation; selection keeps it, as its node budget would
    /// otherwise go to interleavings of independent steps).
    Duplicates,
    /// Learned operators without `x != y` for two arguments of a type that the demonstrations
    /// only ever applied to distinct objects.
    NotEqual,
    /// Binary classifier inputs without the absolute values of the shared features'
    /// differences (the signed differences stay).
    AbsDifferences,
    /// Network inputs (classifiers, samplers, acceptors) not clamped to the range their
    /// normaliser was fit on.
    Clamp,
    /// Samplers without their acceptance classifier: every in-box draw of the regressor is
    /// taken, as in the reference.
    Acceptor,
    /// Operator preconditions by strict intersection over every step of the controller, as in
    /// the reference, instead of the atoms true before 99% of them.
    Tolerant,
    /// Selection's planning cost with the reference's length distance instead of the steps
    /// distance.
    StepsDistance,
    /// Invention's tree search without probes ([`crate::search::induced_vectors`]): only the
    /// tree proposes vectors, as in the reference.
    Probes,
    /// Learned operators keep every precondition read off the demonstrations, instead of
    /// dropping those the feasibility walks show unnecessary ([`crate::relaxation`]).
    Relax,
    /// Selection without the larger tasks ([`crate::larger`]): a set is scored on the
    /// demonstrations and the feasibility sample alone, as in the reference (which has no
    /// feasibility sample either).
    Larger,
    /// Selection offered every candidate, also those whose effect vector contradicts itself
    /// along the demonstrations ([`crate::consistency`]), as in the reference.
    Contradictions,
    /// Parameter regressors read a full-turn parameter (an angle in `[-π, π]`) on the line, as
    /// the reference does, instead of on the circle ([`crate::samplers::circular`]).
    Circular,
    /// Classifiers of a group whose types carry clouds always read the pooled cloud features,
    /// without a classifier of the flat features alone tried first
    /// ([`crate::search::GroupData::train_all`]).
    FlatFirst,
    /// Planning without the path fallback ([`ivntr_planner::sesame::Settings::path_fallback`]):
    /// once the skeleton search with duplicate detection is exhausted, the task is given up,
    /// where the fallback goes on with the paths it pruned (at evaluation; selection does not
    /// refine).
    PathFallback,
    /// Precondition relaxation without its rate condition
    /// ([`crate::relaxation::RATE_FRACTION`]): a set of preconditions is dropped however
    /// often the steps that ran without it failed to do the operator's change, as before the
    /// condition existed.
    RelaxRate,
    /// Planning without the sample deepening
    /// ([`ivntr_planner::sesame::Settings::sample_deepening`]): once the skeletons have run
    /// out, the task is given up, where the deepening refines each exhausted skeleton once more
    /// with more tries per step (at evaluation; selection does not refine).
    SampleDeepening,
    /// Planning without noise rollouts ([`ivntr_planner::sesame::Settings::noise_rollouts`]):
    /// a refined plan is kept whatever other draws of the simulator's noise would do to it, as
    /// in the reference (at evaluation; the oracle's demonstrations are planned without them).
    NoiseRollouts,
    /// Selection without the check on the larger tasks ([`crate::repair`]): the climb's set
    /// is kept whatever its model does when planning them, as in the reference.
    Repair,
}

impl Ablation {
    /// Every ablation, in the order `--ablate` lists them.
    pub const ALL: [Ablation; 18] = [
        Ablation::Duplicates,
        Ablation::NotEqual,
        Ablation::AbsDifferences,
        Ablation::Clamp,
        Ablation::Acceptor,
        Ablation::Tolerant,
        Ablation::StepsDistance,
        Ablation::Probes,
        Ablation::Relax,
        Ablation::Larger,
        Ablation::Contradictions,
        Ablation::Circular,
        Ablation::FlatFirst,
        Ablation::PathFallback,
        Ablation::RelaxRate,
        Ablation::SampleDeepening,
        Ablation::NoiseRollouts,
        Ablation::Repair,
    ];

    /// As `--ablate` and the files spell it.
    pub fn name(self) -> &'static str {
        match self {
            Ablation::Duplicates => "duplicates",
            Ablation::NotEqual => "not-equal",
            Ablation::AbsDifferences => "abs-differences",
            Ablation::Clamp => "clamp",
            Ablation::Acceptor => "acceptor",
            Ablation::Tolerant => "tolerant",
            Ablation::StepsDistance => "steps-distance",
            Ablation::Probes => "probes",
            Ablation::Relax => "relax",
            Ablation::Larger => "larger",
            Ablation::Contradictions => "contradictions",
            Ablation::Circular => "circular",
            Ablation::FlatFirst => "flat-first",
            Ablation::PathFallback => "path-fallback",
            Ablation::RelaxRate => "relax-rate",
            Ablation::SampleDeepening => "sample-deepening",
            Ablation::NoiseRollouts => "noise-rollouts",
            Ablation::Repair => "repair",
        }
    }

    /// The ablation spelled `name`.
    pub fn parse(name: &str) -> Option<Ablation> {
        Ablation::ALL.into_iter().find(|a| a.name() == name)
    }
}

/// A set of ablations, sorted, without repeats (empty: ivntr as it is).
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Ablations(Vec<Ablation>);

impl Ablations {
    /// The set of `list`.
    pub fn new(list: impl IntoIterator<Item = Ablation>) -> Self {
        let mut v: Vec<Ablation> = list.into_iter().collect();
        v.sort();
        v.dedup();
        Ablations(v)
    }

    /// Whether `a` is switched off.
    pub fn has(&self, a: Ablation) -> bool {
        self.0.contains(&a)
    }

    /// Whether nothing is switched off.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// The ablations, sorted.
    pub fn list(&self) -> &[Ablation] {
        &self.0
    }

    /// The names, comma-separated (`none` when empty).
    pub fn names(&self) -> String {
        if self.0.is_empty() {
            return "none".into();
        }
        self.0
            .iter()
            .map(|a| a.name())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// The ablations among these that concern network inputs ([`Input`]).
    pub fn input(&self) -> Input {
        Input {
            abs_differences: !self.has(Ablation::AbsDifferences),
            clamp: !self.has(Ablation::Clamp),
        }
    }
}

/// How a network reads its inputs: ivntr's encodings, or the reference's where ablated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Input {
    /// A binary group's input has the absolute values of the shared features' differences.
    pub abs_differences: bool,
    /// Normalised inputs are clamped to the range their normaliser was fit on.
    pub clamp: bool,
}

impl Default for Input {
    fn default() -> Self {
        Input {
            abs_differences: true,
            clamp: true,
        }
    }
}

impl Input {
    /// The ablations this input switches off, as a file records them.
    pub fn ablations(&self) -> Ablations {
        let mut v = Vec::new();
        if !self.abs_differences {
            v.push(Ablation::AbsDifferences);
        }
        if !self.clamp {
            v.push(Ablation::Clamp);
        }
        Ablations::new(v)
    }
}
