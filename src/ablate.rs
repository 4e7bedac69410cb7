//! `--ablate`: the deviations from the reference a run switches off
//! ([`ivntr_learner::ablation`]), and `--budget`: planning bounded by counts, not the clock.

use crate::fail::Failure;
use ivntr_learner::ablation::{Ablation, Ablations};
use ivntr_planner::budget::Budget;

/// A deviation from the reference to switch off (docs/deviations.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum AblationArg {
    /// Skeleton search without duplicate detection, as the reference (evaluation).
    Duplicates,
    /// Learned operators without `x != y`.
    NotEqual,
    /// Binary classifier inputs without the differences' absolute values.
    AbsDifferences,
    /// Network inputs not clamped to their training range.
    Clamp,
    /// Samplers without their acceptance classifier.
    Acceptor,
    /// Preconditions by strict intersection over every step, as the reference.
    Tolerant,
    /// Selection with the reference's length distance only.
    StepsDistance,
}

impl AblationArg {
    fn ablation(self) -> Ablation {
        match self {
            AblationArg::Duplicates => Ablation::Duplicates,
            AblationArg::NotEqual => Ablation::NotEqual,
            AblationArg::AbsDifferences => Ablation::AbsDifferences,
            AblationArg::Clamp => Ablation::Clamp,
            AblationArg::Acceptor => Ablation::Acceptor,
            AblationArg::Tolerant => Ablation::Tolerant,
            AblationArg::StepsDistance => Ablation::StepsDistance,
        }
    }
}

/// `--ablate A,B,...`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct AblateArgs {
    /// Deviations from the reference to switch off, comma-separated, to measure what each
    /// buys: duplicates, not-equal, abs-differences, clamp, acceptor, tolerant, steps-distance
    /// (docs/deviations.md). The model records them.
    #[arg(long, value_enum, value_delimiter = ',', value_name = "LIST")]
    pub ablate: Vec<AblationArg>,
}

impl AblateArgs {
    /// The set asked for.
    pub fn ablations(&self) -> Ablations {
        Ablations::new(self.ablate.iter().map(|a| a.ablation()))
    }
}

/// `--budget nodes:N,samples:M`, checked.
pub fn budget(text: Option<&str>) -> Result<Option<Budget>, Failure> {
    text.map(|t| Budget::parse(t).map_err(|e| Failure::user(format!("--{e}"))))
        .transpose()
}
