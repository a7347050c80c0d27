//! The per-step trace of one trial (`trace.csv`): one row per planner step with the true
//! state of the three vehicles at the start of the step (path coordinate, x, y, heading,
//! speed, acceleration), what the agent observed, what it commanded, its cooperation
//! estimate, its planning effort, the trailing driver's yield decision, the safety layer's
//! state and the reward of the step. The observation and the jerk columns are enough to
//! replay the estimator offline (the particle-vs-grid check does exactly that, see
//! [`TraceRow::observation`]).
//!
//! Columns are read by name: new columns are added at the end, existing ones keep their
//! names and order. The decision and safety columns describe the last world step that led to
//! the row's state (at t = 0: the decision for the initial state, no braking), like
//! `trailing_a`; the reward is that of the state the step reached (the paper's reward, the
//! one [`crate::trial`] sums into the returns).
//!
//! With `[driver] learn = true` the last columns hold each driver parameter's estimate
//! (`NAME_mean`, `NAME_q05`, `NAME_q95`) and the world's true value (`NAME_true`), NAME in
//! `v0`, `time_headway`, `a_max`, `b_comf`, `onset_time`, `strength`; NaN where not learned.
//!
//! ```
//! use mergeplan::config::Config;
//! use mergeplan::record::{StrategyName, TrialSpec};
//! use mergeplan::trace::{read_trace, write_trace};
//!
//! let mut cfg = Config::default();
//! cfg.planner.search.max_queries = Some(20);
//! let spec = TrialSpec { strategy: StrategyName::Learned, c_true: 1.0, trial_id: 0, seed: 3 };
//! let rows = mergeplan::trial::run_trial(&cfg, &spec, true).unwrap().trace.unwrap();
//! let dir = std::env::temp_dir().join("mergeplan-trace-doctest");
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("trace.csv");
//! write_trace(&path, &rows).unwrap();
//! let back = read_trace(&path).unwrap();
//! assert_eq!(back.len(), rows.len());
//! assert_eq!(back[3].obs_trailing_s, rows[3].obs_trailing_s);
//! ```

use merge_planner::model::MergeObs;
use merge_planner::strategy::Decision;
use serde::{Deserialize, Serialize};
use std::path::Path;
use traffic::cidm::{IgnoreReason, YieldDecision as CidmDecision};
use traffic::vehicle::VehicleId;
use traffic::{snapshot::Snapshot, world::EgoCommand};

/// Writing or reading a trace failed.
#[derive(Debug, thiserror::Error)]
pub enum TraceError {
    /// File system error.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// CSV encoding or decoding error.
    #[error("{path}: {source}")]
    Csv {
        /// The file.
        path: String,
        /// The error.
        source: csv::Error,
    },
}

/// The trailing driver's C-IDM decision (`trailing_decision` column).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrailingDecision {
    /// T yields: it also follows the ego's projection.
    Yield,
    /// T considers the ego but does not yield (`TTM(E) >= c TTM(T)`).
    NoYield,
    /// The ego is at or past the merge point: an ordinary main-lane vehicle.
    EgoMerged,
    /// T is past the merge point.
    TrailingPassed,
    /// T is stopped short of the merge point.
    TrailingStopped,
    /// The ego would arrive after T.
    EgoArrivesLater,
}

impl From<CidmDecision> for TrailingDecision {
    fn from(d: CidmDecision) -> Self {
        match d {
            CidmDecision::Yield => TrailingDecision::Yield,
            CidmDecision::NoYield => TrailingDecision::NoYield,
            CidmDecision::Ignored(IgnoreReason::EgoMerged) => TrailingDecision::EgoMerged,
            CidmDecision::Ignored(IgnoreReason::TrailingPassed) => TrailingDecision::TrailingPassed,
            CidmDecision::Ignored(IgnoreReason::TrailingStopped) => {
                TrailingDecision::TrailingStopped
            }
            CidmDecision::Ignored(IgnoreReason::EgoArrivesLater) => {
                TrailingDecision::EgoArrivesLater
            }
        }
    }
}

impl TrailingDecision {
    /// The column's text (`yield`, `no_yield`, `ego_merged`, ...).
    pub fn as_str(self) -> &'static str {
        match self {
            TrailingDecision::Yield => "yield",
            TrailingDecision::NoYield => "no_yield",
            TrailingDecision::EgoMerged => "ego_merged",
            TrailingDecision::TrailingPassed => "trailing_passed",
            TrailingDecision::TrailingStopped => "trailing_stopped",
            TrailingDecision::EgoArrivesLater => "ego_arrives_later",
        }
    }
}

/// What the safety layer did (`safety` column): nothing, or which vehicle it braked.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SafetyState {
    /// The layer did not brake (off, or the E-T distance at or above d_safety).
    Idle,
    /// It braked the ego (the ego was behind in projected order).
    BrakingEgo,
    /// It braked the trailing car.
    BrakingTrailing,
}

impl SafetyState {
    fn of(v: Option<VehicleId>) -> Self {
        match v {
            None => SafetyState::Idle,
            Some(VehicleId::Ego) => SafetyState::BrakingEgo,
            // The layer brakes the vehicle behind of E and T; the lead is never behind.
            Some(VehicleId::Trailing | VehicleId::Lead) => SafetyState::BrakingTrailing,
        }
    }

    /// True while the layer brakes a vehicle.
    pub fn braking(self) -> bool {
        self != SafetyState::Idle
    }
}

/// One planner step of a trial. Units: s, m, m/s, m/s^2, m/s^3, ms, rad. Estimate columns
/// are NaN for strategies without an estimator; `jerk` is NaN for `sidm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceRow {
    /// Simulation time at the start of the step.
    pub time: f64,
    /// Ego path coordinate (merge point at 0).
    pub ego_s: f64,
    /// Ego x.
    pub ego_x: f64,
    /// Ego y.
    pub ego_y: f64,
    /// Ego heading, rad.
    pub ego_heading: f64,
    /// Ego speed.
    pub ego_v: f64,
    /// Ego actual acceleration.
    pub ego_a: f64,
    /// Ego commanded acceleration.
    pub ego_a_cmd: f64,
    /// Trailing path coordinate (= x).
    pub trailing_s: f64,
    /// Trailing speed.
    pub trailing_v: f64,
    /// Trailing acceleration (applied in the previous world step).
    pub trailing_a: f64,
    /// Lead path coordinate (= x).
    pub lead_s: f64,
    /// Lead speed.
    pub lead_v: f64,
    /// E-T centre distance.
    pub distance_et: f64,
    /// Observed ego path coordinate.
    pub obs_ego_s: f64,
    /// Observed ego speed.
    pub obs_ego_v: f64,
    /// Ego commanded acceleration as the agent knows it.
    pub obs_ego_a: f64,
    /// Observed trailing path coordinate.
    pub obs_trailing_s: f64,
    /// Observed trailing speed.
    pub obs_trailing_v: f64,
    /// Observed lead path coordinate.
    pub obs_lead_s: f64,
    /// Observed lead speed.
    pub obs_lead_v: f64,
    /// The jerk commanded for this step.
    pub jerk: f64,
    /// The acceleration commanded (`sidm`), else NaN.
    pub accel_cmd: f64,
    /// Posterior mean of c after this step's observation.
    pub c_mean: f64,
    /// Its 5 % quantile.
    pub c_q05: f64,
    /// Its 95 % quantile.
    pub c_q95: f64,
    /// Planning time, ms.
    pub plan_ms: f64,
    /// Tree queries run.
    pub iterations: u64,
    /// Trailing x (= its path coordinate on the straight main lane).
    pub trailing_x: f64,
    /// Trailing y.
    pub trailing_y: f64,
    /// Trailing heading, rad.
    pub trailing_heading: f64,
    /// Lead x.
    pub lead_x: f64,
    /// Lead y.
    pub lead_y: f64,
    /// Lead heading, rad.
    pub lead_heading: f64,
    /// The trailing driver yields to the ego (C-IDM), in the world step that led here.
    pub trailing_yields: bool,
    /// The trailing driver's decision in detail (why it does not yield).
    pub trailing_decision: TrailingDecision,
    /// The safety layer in the world step that led here.
    pub safety: SafetyState,
    /// The vehicles' footprints overlap at the start of the step.
    pub collision: bool,
    /// The paper's reward of the state this step reached.
    pub reward: f64,
    /// Driver parameter `v0`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub v0_mean: f64,
    /// Driver parameter `v0`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub v0_q05: f64,
    /// Driver parameter `v0`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub v0_q95: f64,
    /// Driver parameter `v0`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub v0_true: f64,
    /// Driver parameter `time_headway`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub time_headway_mean: f64,
    /// Driver parameter `time_headway`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub time_headway_q05: f64,
    /// Driver parameter `time_headway`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub time_headway_q95: f64,
    /// Driver parameter `time_headway`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub time_headway_true: f64,
    /// Driver parameter `a_max`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub a_max_mean: f64,
    /// Driver parameter `a_max`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub a_max_q05: f64,
    /// Driver parameter `a_max`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub a_max_q95: f64,
    /// Driver parameter `a_max`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub a_max_true: f64,
    /// Driver parameter `b_comf`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub b_comf_mean: f64,
    /// Driver parameter `b_comf`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub b_comf_q05: f64,
    /// Driver parameter `b_comf`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub b_comf_q95: f64,
    /// Driver parameter `b_comf`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub b_comf_true: f64,
    /// Driver parameter `onset_time`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_time_mean: f64,
    /// Driver parameter `onset_time`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_time_q05: f64,
    /// Driver parameter `onset_time`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_time_q95: f64,
    /// Driver parameter `onset_time`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_time_true: f64,
    /// Driver parameter `strength`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub strength_mean: f64,
    /// Driver parameter `strength`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub strength_q05: f64,
    /// Driver parameter `strength`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub strength_q95: f64,
    /// Driver parameter `strength`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub strength_true: f64,
    /// The observation said the ego was beside T on an acceleration lane (false in files
    /// written before the column existed, all of the built-in road).
    #[serde(default)]
    pub obs_ego_beside: bool,
    /// T's true cooperation c at the start of the step: the trial's c, or where T changes its
    /// mind (`world.cooperation_switch`) its c of the moment (NaN in files written before the
    /// column existed).
    #[serde(default = "nan")]
    pub trailing_c: f64,
}

fn nan() -> f64 {
    f64::NAN
}

impl TraceRow {
    /// The row of a step that started in `snap` with T's cooperation `trailing_c`, observed
    /// `obs`, decided `d` and earned `reward`.
    pub fn new(
        snap: &Snapshot,
        trailing_c: f64,
        obs: &MergeObs,
        d: &Decision,
        reward: f64,
    ) -> Self {
        let drv = d.driver.unwrap_or_default();
        let (c_mean, c_q05, c_q95) = match d.estimate {
            Some(e) => (e.mean, e.q05, e.q95),
            None => (f64::NAN, f64::NAN, f64::NAN),
        };
        TraceRow {
            time: snap.time,
            ego_s: snap.ego.s,
            ego_x: snap.ego.x,
            ego_y: snap.ego.y,
            ego_heading: snap.ego.heading,
            ego_v: snap.ego.v,
            ego_a: snap.ego.a,
            ego_a_cmd: snap.ego_accel_cmd,
            trailing_s: snap.trailing.s,
            trailing_v: snap.trailing.v,
            trailing_a: snap.trailing.a,
            lead_s: snap.lead.s,
            lead_v: snap.lead.v,
            distance_et: snap.distance_et,
            obs_ego_s: obs.ego_s,
            obs_ego_v: obs.ego_v,
            obs_ego_a: obs.ego_a,
            obs_trailing_s: obs.trailing_s,
            obs_trailing_v: obs.trailing_v,
            obs_lead_s: obs.lead_s,
            obs_lead_v: obs.lead_v,
            obs_ego_beside: obs.ego_beside,
            trailing_c,
            jerk: d.jerk,
            accel_cmd: match d.command {
                EgoCommand::Accel(a) => a,
                EgoCommand::Jerk(_) => f64::NAN,
            },
            c_mean,
            c_q05,
            c_q95,
            plan_ms: d.plan_ms,
            iterations: d.iterations,
            trailing_x: snap.trailing.x,
            trailing_y: snap.trailing.y,
            trailing_heading: snap.trailing.heading,
            lead_x: snap.lead.x,
            lead_y: snap.lead.y,
            lead_heading: snap.lead.heading,
            trailing_yields: snap.decision.yields(),
            trailing_decision: snap.decision.into(),
            safety: SafetyState::of(snap.safety),
            collision: snap.collision.is_some(),
            reward,
            v0_mean: drv.mean[0],
            v0_q05: drv.q05[0],
            v0_q95: drv.q95[0],
            v0_true: drv.truth[0],
            time_headway_mean: drv.mean[1],
            time_headway_q05: drv.q05[1],
            time_headway_q95: drv.q95[1],
            time_headway_true: drv.truth[1],
            a_max_mean: drv.mean[2],
            a_max_q05: drv.q05[2],
            a_max_q95: drv.q95[2],
            a_max_true: drv.truth[2],
            b_comf_mean: drv.mean[3],
            b_comf_q05: drv.q05[3],
            b_comf_q95: drv.q95[3],
            b_comf_true: drv.truth[3],
            onset_time_mean: drv.mean[4],
            onset_time_q05: drv.q05[4],
            onset_time_q95: drv.q95[4],
            onset_time_true: drv.truth[4],
            strength_mean: drv.mean[5],
            strength_q05: drv.q05[5],
            strength_q95: drv.q95[5],
            strength_true: drv.truth[5],
        }
    }

    /// The observation the agent received at the start of this step.
    pub fn observation(&self) -> MergeObs {
        MergeObs {
            ego_s: self.obs_ego_s,
            ego_v: self.obs_ego_v,
            ego_a: self.obs_ego_a,
            trailing_s: self.obs_trailing_s,
            trailing_v: self.obs_trailing_v,
            lead_s: self.obs_lead_s,
            lead_v: self.obs_lead_v,
            ego_beside: self.obs_ego_beside,
        }
    }
}

/// Writes `rows` as CSV with a header line.
pub fn write_trace(path: &Path, rows: &[TraceRow]) -> Result<(), TraceError> {
    let p = path.display().to_string();
    let mut w = csv::Writer::from_path(path).map_err(|source| TraceError::Csv {
        path: p.clone(),
        source,
    })?;
    for r in rows {
        w.serialize(r).map_err(|source| TraceError::Csv {
            path: p.clone(),
            source,
        })?;
    }
    w.flush()
        .map_err(|source| TraceError::Io { path: p, source })
}

/// Reads a trace written by [`write_trace`].
pub fn read_trace(path: &Path) -> Result<Vec<TraceRow>, TraceError> {
    let p = path.display().to_string();
    let mut r = csv::Reader::from_path(path).map_err(|source| TraceError::Csv {
        path: p.clone(),
        source,
    })?;
    r.deserialize()
        .collect::<Result<Vec<TraceRow>, _>>()
        .map_err(|source| TraceError::Csv { path: p, source })
}
