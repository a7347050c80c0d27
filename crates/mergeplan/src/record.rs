//! The records one trial produces: what identifies a trial ([`TrialSpec`]), its summary row
//! (one line of `trials.csv`, [`TrialRecord`]) and its cooperation estimates (lines of
//! `estimates.csv`, [`EstimateRow`]). Trials produce these; the results directory
//! ([`crate::store`]), the aggregate ([`crate::summary`]) and the report consume them. This
//! module knows nothing of any other module of the crate.

use serde::{Deserialize, Serialize};

pub use merge_planner::driver::{DRIVER_PARAM_NAMES, DRIVER_PARAMS, DriverPoint};
pub use merge_planner::strategy_name::{FixedC, StrategyName, StrategyParseError};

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
    /// The ego-trailing centre distance fell below d_safety with the ego in T's lane (with
    /// the safety layer on, exactly when the layer fired): the paper's hard-brake indicator,
    /// its Table II.
    pub close_approach: bool,
    /// Time of the first close approach, s.
    pub close_approach_time: Option<f64>,
    /// A main-lane driver braked at b_hard or harder because of the ego (its deceleration
    /// against its deceleration without the ego, or the safety layer braked it).
    pub hard_brake: bool,
    /// End of the first world step with a hard brake, s.
    pub hard_brake_time: Option<f64>,
    /// The ego stood still at the end of its acceleration lane before it could change
    /// lanes (always false on the built-in road, which has none).
    pub failed_merge: bool,
    /// The vehicles' rectangles overlapped.
    pub collision: bool,
    /// Which two collided first, `ego-trailing`, `ego-lead` or `trailing-lead` (empty
    /// without a collision, and in files written before the column existed): a collision
    /// with the lead car is outside the merge the planner plans.
    #[serde(default)]
    pub collision_with: Option<String>,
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
    /// The trailing driver's type in the world's population (SUMO).
    #[serde(default)]
    pub driver: Option<String>,
    /// Its car-following model (`C-IDM`; SUMO's `carFollowModel`).
    #[serde(default)]
    pub driver_model: Option<String>,
    /// Its cooperation at the end of the trial (c of C-IDM; SUMO's `lcCooperative`): the
    /// trial's c, unless T changed its mind (`switch_time`).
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
    /// Warnings the world's simulator gave during the trial (SUMO's; their text is in
    /// `warnings.csv`).
    #[serde(default)]
    pub world_warnings: u32,
    /// When T changed its mind, s (`world.cooperation_switch`; `driver_coop` is then its c
    /// after the switch, `c_true` the one before).
    #[serde(default)]
    pub switch_time: Option<f64>,
    /// How many times T's cooperation switched (`world.cooperation_switch`; more than one
    /// only in mode "markov").
    #[serde(default)]
    pub switches: u32,
    /// T's switch changed what it did: its speed differed by more than
    /// `world.cooperation_switch.behaviour_threshold` from the same trial run without the switch, the ego under
    /// the same commands, at some step after the switch (SUMO with `sumo.counterfactual`;
    /// empty without a switch).
    #[serde(default)]
    pub behaviour_changed: Option<bool>,
    /// The largest difference of T's speed between the trial and that run without the
    /// switch, m/s.
    #[serde(default)]
    pub switch_speed_difference: Option<f64>,
}

impl TrialRecord {
    /// The record of `spec` before anything is measured: no event, infinite TTCs, no merge,
    /// zero returns, planning statistics and steps, no estimate and no world driver recorded.
    /// A record sets what its trial measured and takes the rest from here, so that a column
    /// one world lacks (the SUMO driver's) need not be written out as `None` everywhere:
    ///
    /// ```
    /// use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
    /// let spec = TrialSpec { strategy: StrategyName::Learned, c_true: 0.5, trial_id: 3, seed: 9 };
    /// let r = TrialRecord { min_ttc: 2.5, steps: 40, ..TrialRecord::new(&spec) };
    /// assert_eq!((r.trial_id, r.min_ttc, r.driver_v0), (3, 2.5, None));
    /// assert!(!r.hard_brake && r.min_ttc_projected_all == f64::INFINITY);
    /// ```
    pub fn new(spec: &TrialSpec) -> TrialRecord {
        TrialRecord {
            strategy: spec.strategy,
            c_true: spec.c_true,
            trial_id: spec.trial_id,
            seed: spec.seed,
            close_approach: false,
            close_approach_time: None,
            hard_brake: false,
            hard_brake_time: None,
            failed_merge: false,
            collision: false,
            collision_with: None,
            min_ttc: f64::INFINITY,
            min_ttc_projected_all: f64::INFINITY,
            time_to_merge: None,
            discounted_return: 0.0,
            undiscounted_return: 0.0,
            max_abs_accel: 0.0,
            max_abs_jerk: 0.0,
            final_c_estimate: None,
            plan_ms_median: 0.0,
            plan_ms_max: 0.0,
            iterations_mean: 0.0,
            steps: 0,
            driver: None,
            driver_model: None,
            driver_coop: None,
            driver_v0: None,
            driver_accel: None,
            driver_decel: None,
            driver_tau: None,
            driver_min_gap: None,
            driver_sigma: None,
            driver_speed_factor: None,
            gave_way: None,
            speed_loss: None,
            lane_change_time: None,
            world_warnings: 0,
            switch_time: None,
            switches: 0,
            behaviour_changed: None,
            switch_speed_difference: None,
        }
    }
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

/// What a trial function returns: the summary row, the estimation trace (empty for
/// strategies without an estimator) and the world's warnings (empty but for SUMO's).
#[derive(Clone, Debug, PartialEq)]
pub struct TrialOutput {
    /// The row for `trials.csv`.
    pub record: TrialRecord,
    /// The cooperation estimate per planner step, for `estimates.csv`.
    pub estimates: Vec<EstimatePoint>,
    /// The world's warnings, for `warnings.csv`.
    pub warnings: Vec<String>,
}

/// One line of `warnings.csv`: a warning the world's simulator gave during a trial.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WarningRow {
    /// Strategy of the trial.
    pub strategy: StrategyName,
    /// True c of the trial.
    pub c_true: f64,
    /// Trial index.
    pub trial_id: u64,
    /// World seed of the trial.
    pub seed: u64,
    /// The message.
    pub message: String,
}

impl TrialOutput {
    /// The rows of `warnings.csv` for this trial.
    pub fn warning_rows(&self) -> Vec<WarningRow> {
        let r = &self.record;
        self.warnings
            .iter()
            .map(|m| WarningRow {
                strategy: r.strategy,
                c_true: r.c_true,
                trial_id: r.trial_id,
                seed: r.seed,
                message: m.clone(),
            })
            .collect()
    }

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
                    onset_time_mean: finite_or_none(d.mean[4]),
                    onset_time_q05: finite_or_none(d.q05[4]),
                    onset_time_q95: finite_or_none(d.q95[4]),
                    onset_time_true: finite_or_none(d.truth[4]),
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
    /// `onset_time`: posterior mean (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_time_mean: Option<f64>,
    /// `onset_time`: 5 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_time_q05: Option<f64>,
    /// `onset_time`: 95 % quantile (empty unless learned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_time_q95: Option<f64>,
    /// `onset_time`: true value (empty unless learned / known).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub onset_time_true: Option<f64>,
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
            self.onset_time_mean,
            self.strength_mean,
        ];
        let driver = means.iter().any(Option::is_some).then(|| DriverPoint {
            mean: means.map(nan),
            q05: [
                self.v0_q05,
                self.time_headway_q05,
                self.a_max_q05,
                self.b_comf_q05,
                self.onset_time_q05,
                self.strength_q05,
            ]
            .map(nan),
            q95: [
                self.v0_q95,
                self.time_headway_q95,
                self.a_max_q95,
                self.b_comf_q95,
                self.onset_time_q95,
                self.strength_q95,
            ]
            .map(nan),
            truth: [
                self.v0_true,
                self.time_headway_true,
                self.a_max_true,
                self.b_comf_true,
                self.onset_time_true,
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
        assert!(err.to_string().contains("fixed:C"), "{err}");
    }

    #[test]
    fn fixed_c_has_one_value_and_one_name_per_level() {
        use StrategyName::*;
        // The paper's two fixed strategies are the ends of fixed:C, under either name.
        for (text, want) in [
            ("fixed:0", Fixed0),
            ("fixed:0.0", Fixed0),
            ("fixed:-0", Fixed0),
            ("fixed:1", Fixed1),
            ("fixed:1.000", Fixed1),
            ("fixed0", Fixed0),
            ("fixed1", Fixed1),
        ] {
            assert_eq!(text.parse::<StrategyName>().unwrap(), want, "{text}");
        }
        assert_eq!(Fixed0.to_string(), "fixed0");
        assert_eq!(Fixed1.to_string(), "fixed1");
        // In between: the shortest decimal that reads back to the same f64.
        for (text, c, shown) in [
            ("fixed:0.3", 0.3, "fixed:0.3"),
            ("fixed:.25", 0.25, "fixed:0.25"),
            ("fixed:3e-1", 0.3, "fixed:0.3"),
            (
                "fixed:0.1234567890123",
                0.1234567890123,
                "fixed:0.1234567890123",
            ),
        ] {
            let s: StrategyName = text.parse().unwrap();
            assert_eq!(s.fixed_c(), Some(c));
            assert_eq!(s.to_string(), shown);
            assert_eq!(shown.parse::<StrategyName>().unwrap(), s);
        }
        assert_eq!(
            "fixed:0.30".parse::<StrategyName>().unwrap(),
            "fixed:0.3".parse::<StrategyName>().unwrap()
        );
        for bad in ["fixed:1.5", "fixed:-0.1", "fixed:nan", "fixed:inf"] {
            let e = bad.parse::<StrategyName>().unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains("allowed: [0, 1]"), "{e}");
        }
        for bad in ["fixed:", "fixed:x", "fixed:0.3.1", "Fixed:0.3"] {
            let e = bad.parse::<StrategyName>().unwrap_err();
            assert_eq!(e, StrategyParseError::Unknown(bad.into()));
        }
        assert_eq!(Learned.fixed_c(), None);
        assert!(StrategyName::fixed(f64::NAN).is_err());
    }

    #[test]
    fn strategies_sort_in_report_order_with_fixed_levels_by_c() {
        let mut v: Vec<StrategyName> = ["sidm", "fixed:0.7", "oracle", "fixed1", "fixed:0.2"]
            .into_iter()
            .chain(["learned", "fixed0"])
            .map(|s| s.parse().unwrap())
            .collect();
        v.sort();
        let names: Vec<String> = v.iter().map(|s| s.to_string()).collect();
        assert_eq!(
            names,
            [
                "learned",
                "fixed0",
                "fixed:0.2",
                "fixed:0.7",
                "fixed1",
                "oracle",
                "sidm"
            ]
        );
    }

    #[test]
    fn strategy_names_serialise_as_their_names() {
        let s: Vec<StrategyName> = vec!["fixed:0.3".parse().unwrap(), StrategyName::Fixed0];
        let json = serde_json::to_string(&s).unwrap();
        assert_eq!(json, r#"["fixed:0.3","fixed0"]"#);
        assert_eq!(serde_json::from_str::<Vec<StrategyName>>(&json).unwrap(), s);
        let e = serde_json::from_str::<StrategyName>(r#""fixed:2""#).unwrap_err();
        assert!(e.to_string().contains("allowed: [0, 1]"), "{e}");
    }

    #[test]
    fn trial_record_csv_round_trip_keeps_infinities_and_missing_values() {
        let rec = TrialRecord {
            strategy: StrategyName::Fixed1,
            c_true: 0.0,
            trial_id: 7,
            seed: 42,
            close_approach: true,
            close_approach_time: Some(5.25),
            hard_brake: true,
            hard_brake_time: Some(5.25),
            failed_merge: false,
            collision: true,
            collision_with: Some("ego-lead".into()),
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
            world_warnings: 0,
            switch_time: Some(3.25),
            switches: 1,
            behaviour_changed: Some(true),
            switch_speed_difference: Some(1.5),
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&rec).unwrap();
        let bytes = w.into_inner().unwrap();
        let mut r = csv::Reader::from_reader(bytes.as_slice());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!(back, rec);
        // A fixed:C strategy is its name in the CSV line, and reads back to itself.
        let rec = TrialRecord {
            strategy: "fixed:0.3".parse().unwrap(),
            ..rec
        };
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(&rec).unwrap();
        let bytes = w.into_inner().unwrap();
        assert!(String::from_utf8_lossy(&bytes).contains("\nfixed:0.3,0.0,7,42,"));
        let mut r = csv::Reader::from_reader(bytes.as_slice());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!(back, rec);
    }

    #[test]
    fn rows_without_the_ground_truth_columns_read_with_them_empty() {
        let text = "strategy,c_true,trial_id,seed,close_approach,close_approach_time,hard_brake,\
hard_brake_time,failed_merge,collision,min_ttc,\
min_ttc_projected_all,time_to_merge,discounted_return,undiscounted_return,max_abs_accel,max_abs_jerk,final_c_estimate,\
plan_ms_median,plan_ms_max,iterations_mean,steps\n\
learned,1.0,3,9,false,,false,,false,false,inf,inf,6.9,-40.5,-80.25,1.5,0.6,0.8,2.0,7.5,1000.0,50\n";
        let mut r = csv::Reader::from_reader(text.as_bytes());
        let back: TrialRecord = r.deserialize().next().unwrap().unwrap();
        assert_eq!((back.trial_id, back.steps), (3, 50));
        assert_eq!(
            (back.driver, back.gave_way, back.driver_v0),
            (None, None, None)
        );
    }
}
