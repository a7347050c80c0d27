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
    /// POMCPOW knowing the true c and T's true driver parameters (not one of the paper's
    /// five, so not in [`StrategyName::ALL`]).
    #[serde(rename = "oracle_full")]
    OracleFull,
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

    /// Every strategy: the paper's five, then `oracle_full`.
    pub const EVERY: [StrategyName; 6] = [
        StrategyName::Learned,
        StrategyName::Fixed0,
        StrategyName::Fixed1,
        StrategyName::Oracle,
        StrategyName::Sidm,
        StrategyName::OracleFull,
    ];

    /// The lowercase name used on the command line and in files.
    pub fn as_str(self) -> &'static str {
        match self {
            StrategyName::OracleFull => "oracle_full",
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
#[error(
    "unknown strategy `{0}`: expected one of learned, fixed0, fixed1, oracle, sidm, oracle_full"
)]
pub struct UnknownStrategy(pub String);

impl FromStr for StrategyName {
    type Err = UnknownStrategy;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        StrategyName::EVERY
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
/// `min_ttc` is `inf` when the ego and the trailing car never close on each other;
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
    /// Minimum time-to-collision between ego and trailing car, s (projected on the main lane).
    pub min_ttc: f64,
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

/// Number of driver parameters a [`DriverPoint`] holds.
pub const DRIVER_PARAMS: usize = 6;

/// The trailing driver's parameter names, in the order of [`DriverPoint`]'s arrays (the
/// column prefixes of `estimates.csv` and `trace.csv`).
pub const DRIVER_PARAM_NAMES: [&str; DRIVER_PARAMS] = [
    "v0",
    "time_headway",
    "a_max",
    "b_comf",
    "onset_gap",
    "strength",
];

/// The estimates of the trailing driver's parameters at one step and their true values:
/// per parameter (order of [`DRIVER_PARAM_NAMES`]) posterior mean, 5 % and 95 % quantile
/// (NaN where the parameter is not learned) and the truth (NaN where the world does not know
/// it, e.g. C-IDM's infinite onset).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriverPoint {
    /// Posterior means.
    pub mean: [f64; DRIVER_PARAMS],
    /// 5 % quantiles.
    pub q05: [f64; DRIVER_PARAMS],
    /// 95 % quantiles.
    pub q95: [f64; DRIVER_PARAMS],
    /// True values.
    pub truth: [f64; DRIVER_PARAMS],
}

impl Default for DriverPoint {
    fn default() -> Self {
        DriverPoint {
            mean: [f64::NAN; DRIVER_PARAMS],
            q05: [f64::NAN; DRIVER_PARAMS],
            q95: [f64::NAN; DRIVER_PARAMS],
            truth: [f64::NAN; DRIVER_PARAMS],
        }
    }
}

/// The cooperation estimate at one step: posterior mean and the 90 % band; with a learned
/// driver also its parameters' estimates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatePoint {
    /// Simulation time, s.
    pub time: f64,
    /// Posterior mean of c.
    pub mean: f64,
    /// 5 % quantile.
    pub q05: f64,
    /// 95 % quantile.
    pub q95: f64,
    /// The driver parameters' estimates and truth (`None`: c only).
    pub driver: Option<DriverPoint>,
}

/// `Some(x)` unless `x` is NaN.
fn finite_or_none(x: f64) -> Option<f64> {
    (!x.is_nan()).then_some(x)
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
            .map(|p| {
                let d = p.driver.unwrap_or_default();
                EstimateRow {
                    strategy: r.strategy,
                    c_true: r.c_true,
                    trial_id: r.trial_id,
                    time: p.time,
                    mean: p.mean,
                    q05: p.q05,
                    q95: p.q95,
                    v0_mean: finite_or_none(d.mean[0]),
                    v0_q05: finite_or_none(d.q05[0]),
                    v0_q95: finite_or_none(d.q95[0]),
                    v0_true: finite_or_none(d.truth[0]),
                    time_headway_mean: finite_or_none(d.mean[1]),
                    time_headway_q05: finite_or_none(d.q05[1]),
                    time_headway_q95: finite_or_none(d.q95[1]),
                    time_headway_true: finite_or_none(d.truth[1]),
                    a_max_mean: finite_or_none(d.mean[2]),
                    a_max_q05: finite_or_none(d.q05[2]),
                    a_max_q95: finite_or_none(d.q95[2]),
                    a_max_true: finite_or_none(d.truth[2]),
                    b_comf_mean: finite_or_none(d.mean[3]),
                    b_comf_q05: finite_or_none(d.q05[3]),
                    b_comf_q95: finite_or_none(d.q95[3]),
                    b_comf_true: finite_or_none(d.truth[3]),
                    onset_gap_mean: finite_or_none(d.mean[4]),
                    onset_gap_q05: finite_or_none(d.q05[4]),
                    onset_gap_q95: finite_or_none(d.q95[4]),
                    onset_gap_true: finite_or_none(d.truth[4]),
                    strength_mean: finite_or_none(d.mean[5]),
                    strength_q05: finite_or_none(d.q05[5]),
                    strength_q95: finite_or_none(d.q95[5]),
                    strength_true: finite_or_none(d.truth[5]),
                }
            })
            .collect()
    }
}

/// One line of `estimates.csv`. The driver parameters' columns are written only where they
/// hold a value (a learned parameter), so the paper's configuration writes the seven columns
/// it always wrote and a run directory of an older binary can be resumed.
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
    /// `v0`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v0_mean: Option<f64>,
    /// `v0`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v0_q05: Option<f64>,
    /// `v0`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v0_q95: Option<f64>,
    /// `v0`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub v0_true: Option<f64>,
    /// `time_headway`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_headway_mean: Option<f64>,
    /// `time_headway`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_headway_q05: Option<f64>,
    /// `time_headway`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_headway_q95: Option<f64>,
    /// `time_headway`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_headway_true: Option<f64>,
    /// `a_max`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_mean: Option<f64>,
    /// `a_max`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_q05: Option<f64>,
    /// `a_max`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_q95: Option<f64>,
    /// `a_max`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a_max_true: Option<f64>,
    /// `b_comf`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_comf_mean: Option<f64>,
    /// `b_comf`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_comf_q05: Option<f64>,
    /// `b_comf`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_comf_q95: Option<f64>,
    /// `b_comf`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b_comf_true: Option<f64>,
    /// `onset_gap`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_gap_mean: Option<f64>,
    /// `onset_gap`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_gap_q05: Option<f64>,
    /// `onset_gap`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_gap_q95: Option<f64>,
    /// `onset_gap`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_gap_true: Option<f64>,
    /// `strength`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength_mean: Option<f64>,
    /// `strength`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength_q05: Option<f64>,
    /// `strength`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength_q95: Option<f64>,
    /// `strength`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strength_true: Option<f64>,
}

impl EstimateRow {
    /// The estimate point of this row.
    pub fn point(&self) -> EstimatePoint {
        let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
        let means = [
            self.v0_mean,
            self.time_headway_mean,
            self.a_max_mean,
            self.b_comf_mean,
            self.onset_gap_mean,
            self.strength_mean,
        ];
        let driver = means.iter().any(Option::is_some).then(|| DriverPoint {
            mean: means.map(nan),
            q05: [
                self.v0_q05,
                self.time_headway_q05,
                self.a_max_q05,
                self.b_comf_q05,
                self.onset_gap_q05,
                self.strength_q05,
            ]
            .map(nan),
            q95: [
                self.v0_q95,
                self.time_headway_q95,
                self.a_max_q95,
                self.b_comf_q95,
                self.onset_gap_q95,
                self.strength_q95,
            ]
            .map(nan),
            truth: [
                self.v0_true,
                self.time_headway_true,
                self.a_max_true,
                self.b_comf_true,
                self.onset_gap_true,
                self.strength_true,
            ]
            .map(nan),
        });
        EstimatePoint {
            time: self.time,
            mean: self.mean,
            q05: self.q05,
            q95: self.q95,
            driver,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strategy_names_round_trip_and_reject_unknown() {
        for s in StrategyName::EVERY {
            assert_eq!(s.as_str().parse::<StrategyName>().unwrap(), s);
            let json = serde_json::to_string(&s).unwrap();
            assert_eq!(json, format!("\"{}\"", s.as_str()));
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
