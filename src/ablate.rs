//! `--ablate`: the deviations from the reference a run switches off
//! ([`ivntr_learner::ablation`]), and `--budget`: planning bounded by counts, not the clock.

use crate::fail::Failure;
use ivntr_learner::ablation::{Ablation, Ablations};
use ivntr_planner::budget::Budget;

/// `--ablate`'s values: the names of [`Ablation::ALL`], listed in `--help` and in the error
/// for an unknown one.
fn ablation_parser() -> impl clap::builder::TypedValueParser<Value = Ablation> {
    use clap::builder::TypedValueParser as _;
    clap::builder::PossibleValuesParser::new(Ablation::ALL.map(Ablation::name))
        .map(|name: String| Ablation::parse(&name).expect("a possible value names an ablation"))
}

/// `--ablate A,B,...`.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct AblateArgs {
    /// Deviations from the reference to switch off, comma-separated, to measure what each
    /// buys (docs/deviations.md). The model records them.
    #[arg(long, value_delimiter = ',', value_name = "LIST", value_parser = ablation_parser())]
    pub ablate: Vec<Ablation>,
}

impl AblateArgs {
    /// The set asked for.
    pub fn ablations(&self) -> Ablations {
        Ablations::new(self.ablate.iter().copied())
    }
}

/// `--budget nodes:N,samples:M`, checked.
pub fn budget(text: Option<&str>) -> Result<Option<Budget>, Failure> {
    text.map(|t| Budget::parse(t).map_err(|e| Failure::user(format!("--{e}"))))
        .transpose()
}
