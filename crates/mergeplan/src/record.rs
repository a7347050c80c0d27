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
/// `min_ttc` is `inf` when the ego and the trailing car never close on each other;
/// `time_to_merge` is empty when the ego never reached the merge point; `final_c_estimate`
/// is empty for strategies without an estimator.
///
/// The `driver_*`, `gave_way`, `speed_loss` and `lane_change_time` columns are the world's
/// ground truth of the trailing driver (what the planner does not see), empty where the
/// world does not know it: the built-in world gives its C-IDM parameters and c; the SUMO
/// world its vehicle type and, from the trial replayed without the ego, whether it gave way.
/// They read as empty from files written before they existed.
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
    /// The trailing driver's type in the world's population (SUMO).
    #[serde(default)]
    pub driver: Option<String>,
    /// Its car-following model (`C-IDM`; SUMO's `carFollowModel`).
    #[serde(default)]
    pub driver_model: Option<String>,
    /// Its cooperation (c of C-IDM; SUMO's `lcCooperative`, the trial's c).
    #[serde(default)]
    pub driver_coop: Option<f64>,
    /// Its desired speed, m/s.
    #[serde(default)]
    pub driver_v0: Option<f64>,
    /// Its maximum acceleration, m/s^2.
    #[serde(default)]
    pub driver_accel: Option<f64>,
    /// Its comfortable deceleration, m/s^2.
    #[serde(default)]
    pub driver_decel: Option<f64>,
    /// Its desired time headway, s.
    #[serde(default)]
    pub driver_tau: Option<f64>,
    /// Its gap at standstill, m.
    #[serde(default)]
    pub driver_min_gap: Option<f64>,
    /// Its imperfection (SUMO's `sigma`, where its model has one).
    #[serde(default)]
    pub driver_sigma: Option<f64>,
    /// Its speed factor (SUMO).
    #[serde(default)]
    pub driver_speed_factor: Option<f64>,
    /// It gave way: its speed fell below the trial replayed without the ego by more than
    /// the world's threshold (SUMO).
    #[serde(default)]
    pub gave_way: Option<bool>,
    /// Its largest speed loss against that replay, m/s (SUMO).
    #[serde(default)]
    pub speed_loss: Option<f64>,
    /// When the ego changed onto the main lane, s (SUMO; the built-in world merges by
    /// geometry at s = 0, `time_to_merge`).
    #[serde(default)]
    pub lane_change_time: Option<f64>,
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
            driver: Some("idm".into()),
            driver_model: Some("IDM".into()),
            driver_coop: Some(0.0),
            driver_v0: Some(30.0),
            driver_accel: Some(2.6),
            driver_decel: Some(4.5),
            driver_tau: Some(1.0),
            driver_min_gap: Some(2.5),
            driver_sigma: None,
            driver_speed_factor: Some(1.0),
            gave_way: Some(false),
            speed_loss: Some(0.25),
            lane_change_time: None,
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&rec).unwrap();
        let bytes = w.into_inner().unwrap();
        let mut r = csv::Reader::from_reader(bytes.as_slice());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!(back, rec);
    }

    #[test]
    fn rows_without_the_ground_truth_columns_read_with_them_empty() {
        let text = "strategy,c_true,trial_id,seed,hard_brake,hard_brake_time,collision,min_ttc,\
time_to_merge,discounted_return,undiscounted_return,max_abs_accel,max_abs_jerk,final_c_estimate,\
plan_ms_median,plan_ms_max,iterations_mean,steps\n\
learned,1.0,3,9,false,,false,inf,6.9,-40.5,-80.25,1.5,0.6,0.8,2.0,7.5,1000.0,50\n";
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!((back.trial_id, back.steps), (3, 50));
        assert_eq!(
            (back.driver, back.gave_way, back.driver_v0),
            (None, None, None)
        );
    }
}
