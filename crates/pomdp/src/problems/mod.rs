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
    #[error(transparent)]
    OutOfRange(#[from] bounds::RangeError),
    /// A rock or start position outside the grid, or two rocks on one cell.
    #[error("invalid RockSample layout: {0}")]
    Layout(String),
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The messages are derived from the checked interval, so they name exactly what the
    /// check accepts.
    #[test]
    fn parameter_errors_name_field_value_and_range() {
        let msg = |e: ProblemError| e.to_string();
        assert_eq!(
            msg(Tiger::with_params(0.0, 0.85, false).unwrap_err()),
            "discount = 0 is out of range; allowed: (0, 1]"
        );
        assert_eq!(
            msg(Tiger::with_params(0.95, f64::NAN, false).unwrap_err()),
            "listen_accuracy = NaN is out of range; allowed: [0, 1]"
        );
        assert!(Tiger::with_params(1.0, 1.0, true).is_ok());
        assert_eq!(
            msg(SimpleLightDark::with_params(10, 11, 0.95).unwrap_err()),
            "light = 11 is out of range; allowed: -10 ..= 10 (within the radius)"
        );
        assert_eq!(
            msg(SimpleLightDark::with_params(10, 0, 1.0).unwrap_err()),
            "discount = 1 is out of range; allowed: (0, 1)"
        );
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(0);
        // A 2 x 2 grid has 3 cells besides the start.
        assert_eq!(
            msg(RockSample::generate(2, 4, &mut rng).unwrap_err()),
            "k = 4 is out of range; allowed: 0 ..= 3 (at most 16 rocks, on cells other than the start)"
        );
        assert_eq!(
            RockSample::generate(2, 3, &mut rng).unwrap().rocks().len(),
            3
        );
        assert_eq!(
            msg(RockSample::new(0, &[], (0, 0)).unwrap_err()),
            "n = 0 is out of range; allowed: 1 ..= 100"
        );
        assert_eq!(
            msg(RockSample::rs_7_8()
                .with_half_efficiency_distance(f64::INFINITY)
                .unwrap_err()),
            "half_efficiency_distance = inf is out of range; allowed: (0, inf)"
        );
    }
}
