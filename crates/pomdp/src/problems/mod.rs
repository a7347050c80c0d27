//! Classic test problems for checking solvers and filters against published values: Tiger,
//! RockSample(n, k) and SimpleLightDark. Each implements [`Pomdp`](crate::Pomdp) and
//! [`ObservationModel`](crate::ObservationModel).

pub mod lightdark;
pub mod rocksample;
pub mod tiger;

pub use lightdark::SimpleLightDark;
pub use rocksample::{
    KnowledgeSync, PreferredActions, RockAction, RockKnowledge, RockObs, RockSample,
    RockSampleRules, RockState,
};
pub use tiger::{Tiger, TigerAction, TigerExactBelief, TigerExactUpdater, TigerObs, TigerState};

/// Invalid problem parameters.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ProblemError {
    /// A numeric parameter outside its allowed range.
    #[error("{field} = {value} is out of range (allowed: {range})")]
    OutOfRange {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// A rock or start position outside the grid, or two rocks on one cell.
    #[error("invalid RockSample layout: {0}")]
    Layout(String),
}
