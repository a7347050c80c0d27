//! The records one trial produces: what identifies a trial ([`TrialSpec`]), its summary row
//! (one line of `trials.csv`, [`TrialRecord`]) and its cooperation estimates (lines of
//! `estimates.csv`, [`EstimateRow`]). Trials produce these; the results directory
//! ([`crate::store`]), the aggregate ([`crate::summary`]) and the report consume them. This
//! module knows nothing of any other module of the crate.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The five ego strategies of the experiment (docs/model.md section 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StrategyName {
    /// Particle filter over c + POMCPOW; root states take c from the particles.
    Learned,
    /// POMCPOW assuming c = 0 (never cooperates).
    Fixed0,
    /// POMCPOW assuming c = 1 (always cooperates).
    Fixed1,
    /// POMCPOW knowing the true c.
    Oracle,
    /// Stochastic IDM ego, no planner.
    Sidm,
}

impl StrategyName {
    /// All strategies, in report order.
    pub const ALL: [StrategyName; 5] = [
        StrategyName::Learned,
        StrategyName::Fixed0,
        StrategyName::Fixed1,
        StrategyName::Oracle,
        StrategyName::Sidm,
    ];

    /// The lowercase name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            StrategyName::Learned => "learned",
            StrategyName::Fixed0 => "fixed0",
            StrategyName::Fixed1 => "fixed1",
            StrategyName::Oracle => "oracle",
            StrategyName::Sidm => "sidm",
        }
    }
}

impl fmt::Display for StrategyName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// Error for an unknown strategy name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown strategy `{0}`: expected one of learned, fixed0, fixed1, oracle, sidm")]
pub struct UnknownStrategy(pub String);

impl FromStr for StrategyName {
    type Err = UnknownStrategy;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StrategyName::ALL
            .into_iter()
            .find(|n| n.as_str() == s)
            .ok_or_else(|| UnknownStrategy(s.to_string()))
    }
}

/// What identifies one trial: with common random numbers, trials with the same `trial_id`
/// (and so the same `seed`) see the same initial jitter and world noise under every strategy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialSpec {
    /// Strategy driving the ego.
    pub strategy: StrategyName,
    /// True cooperation level of the trailing driver.
    pub c_true: f64,
    /// Index of the trial within the experiment.
    pub trial_id: u64,
    /// Seed of the trial: the world's streams (jitter, driver parameters, noise) and the
    /// agent's stream are all derived from it (`traffic::rng::TrialStreams`), the same for
    /// every strategy (common random numbers).
    pub seed: u64,
}

/// One line of `trials.csv`: everything the aggregate report needs about one trial.
///
/// `min_ttc` is `inf` when nobody closes on the ego in the main lane (or it never got
/// there), `min_ttc_projected_all` when the ego and the trailing car never close on each
/// other;
/// `time_to_merge` is empty when the ego never reached the merge point; `final_c_estimate`
/// is empty for strategies without an estimator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Strategy driving the ego.
    pub strategy: StrategyName,
    /// True cooperation level of the trailing driver.
    pub c_true: f64,
    /// Index of the trial within the experiment.
    pub trial_id: u64,
    /// World seed of the trial.
    pub seed: u64,
    /// The safety layer fired or the ego-trailing distance fell below d_safety.
    pub hard_brake: bool,
    /// Time of the first hard brake, s.
    pub hard_brake_time: Option<f64>,
    /// The vehicles' rectangles overlapped.
    pub collision: bool,
    /// Minimum time-to-collision of the ego in the main lane, s: to its neighbours in the
    /// lane order, from the first world step at which it shares the main lane to the end
    /// (docs/model.md section 5.3).
    #[serde(deserialize_with = "infinite_if_null")]
    pub min_ttc: f64,
    /// Minimum projected E-T time-to-collision over the whole trial from t = 0, s (the
    /// definition `min_ttc` had before; with a cooperative driver usually set at t = 0 by
    /// the initial placement).
    #[serde(deserialize_with = "infinite_if_null")]
    pub min_ttc_projected_all: f64,
    /// Time until the ego reached the merge point, s.
    pub time_to_merge: Option<f64>,
    /// Sum of gamma^t r_t under the paper's reward, per planner step.
    pub discounted_return: f64,
    /// Sum of r_t.
    pub undiscounted_return: f64,
    /// Maximum |a| of the ego, m/s^2.
    pub max_abs_accel: f64,
    /// Maximum |j| of the ego, m/s^3.
    pub max_abs_jerk: f64,
    /// Estimated c (posterior mean) at the end of the trial.
    pub final_c_estimate: Option<f64>,
    /// Median planning time per step, ms.
    pub plan_ms_median: f64,
    /// Maximum planning time per step, ms.
    pub plan_ms_max: f64,
    /// Mean tree iterations per planning step.
    pub iterations_mean: f64,
    /// Planner steps simulated.
    pub steps: u32,
}

/// Reads a TTC that JSON wrote as `null` (its encoding of +inf) back as +inf; CSV's `inf`
/// and any number read as they are.
fn infinite_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::INFINITY))
}

/// One line of `failed.csv`: an attempt at a trial that returned an error or panicked. A
/// trial may fail in several attempts (`--resume` runs it again); a later success in
/// `trials.csv` supersedes its failures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FailedRow {
    /// Strategy of the trial.
    pub strategy: StrategyName,
    /// True c of the trial.
    pub c_true: f64,
    /// Trial index.
    pub trial_id: u64,
    /// World seed of the trial.
    pub seed: u64,
    /// Which attempt at this trial failed (1 = the first run).
    pub attempt: u32,
    /// The error message.
    pub error: String,
}

impl FailedRow {
    /// The row of attempt `attempt` at `spec`, failing with `error`.
    pub fn new(spec: &TrialSpec, attempt: u32, error: impl Into<String>) -> FailedRow {
        FailedRow {
            strategy: spec.strategy,
            c_true: spec.c_true,
            trial_id: spec.trial_id,
            seed: spec.seed,
            attempt,
            error: error.into(),
        }
    }

    /// The trial's key.
    pub fn key(&self) -> TrialKey {
        (self.strategy, self.trial_id)
    }
}

/// The cooperation estimate at one step: posterior mean and the 90 % band.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatePoint {
    /// Simulation time, s.
    pub time: f64,
    /// Posterior mean of c.
    pub mean: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// 95 % quantile.
    pub q95: f64,
}

/// Identifies a trial within an experiment: strategy and trial index.
pub type TrialKey = (StrategyName, u64);

/// What a trial function returns: the summary row and the estimation trace (empty for
/// strategies without an estimator).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutput {
    /// The row for `trials.csv`.
    pub record: TrialRecord,
    /// The cooperation estimate per planner step, for `estimates.csv`.
    pub estimates: Vec<EstimatePoint>,
}

impl TrialOutput {
    /// The rows of `estimates.csv` for this trial, in time order.
    pub fn estimate_rows(&self) -> Vec<EstimateRow> {
        let r = &self.record;
        self.estimates
            .iter()
            .map(|p| EstimateRow {
                strategy: r.strategy,
                c_true: r.c_true,
                trial_id: r.trial_id,
                time: p.time,
                mean: p.mean,
                q05: p.q05,
                q95: p.q95,
            })
            .collect()
    }
}

/// One line of `estimates.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimateRow {
    /// Strategy of the trial.
    pub strategy: StrategyName,
    /// True c of the trial.
    pub c_true: f64,
    /// Trial index.
    pub trial_id: u64,
    /// Simulation time, s.
    pub time: f64,
    /// Posterior mean of c.
    pub mean: f64,
    /// 5 % quantile of c.
    pub q05: f64,
    /// 95 % quantile of c.
    pub q95: f64,
}

impl EstimateRow {
    /// The estimate point of this row.
    pub fn point(&self) -> EstimatePoint {
        EstimatePoint {
            time: self.time,
            mean: self.mean,
            q05: self.q05,
            q95: self.q95,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_names_round_trip_and_reject_unknown() {
        for s in StrategyName::ALL {
            assert_eq!(s.as_str().parse::<StrategyName>().unwrap(), s);
        }
        let err = "fixed2".parse::<StrategyName>().unwrap_err();
        assert!(err.to_string().contains("fixed2"));
    }

    #[test]
    fn trial_record_csv_round_trip_keeps_infinities_and_missing_values() {
        let rec = TrialRecord {
            strategy: StrategyName::Fixed1,
            c_true: 0.0,
            trial_id: 7,
            seed: 42,
            hard_brake: true,
            hard_brake_time: Some(5.25),
            collision: false,
            min_ttc: f64::INFINITY,
            min_ttc_projected_all: 3.5,
            time_to_merge: None,
            discounted_return: -123.5,
            undiscounted_return: -200.0,
            max_abs_accel: 1.5,
            max_abs_jerk: 0.6,
            final_c_estimate: None,
            plan_ms_median: 12.0,
            plan_ms_max: 30.5,
            iterations_mean: 1000.0,
            steps: 80,
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&rec).unwrap();
        let bytes = w.into_inner().unwrap();
        let mut r = csv::Reader::from_reader(bytes.as_slice());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!(back, rec);
    }
}
