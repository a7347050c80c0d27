//! The per-step trace of one trial (`trace.csv`): one row per planner step with the true
//! state of the three vehicles at the start of the step, what the agent observed, what it
//! commanded, its cooperation estimate and its planning effort. The observation and the
//! jerk columns are enough to replay the estimator offline (the particle-vs-grid check does
//! exactly that, see [`TraceRow::observation`]). With `[driver] learn = true` the last
//! columns hold each driver parameter's estimate (`NAME_mean`, `NAME_q05`, `NAME_q95`) and
//! the world's true value (`NAME_true`), NAME in `v0`, `time_headway`, `a_max`, `b_comf`,
//! `onset_gap`, `strength`; NaN where not learned.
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

use crate::model::MergeObs;
use crate::strategy::Decision;
use serde::{Deserialize, Serialize};
use std::path::Path;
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

/// One planner step of a trial. Units: s, m, m/s, m/s^2, m/s^3, ms. Estimate columns are
/// NaN for strategies without an estimator; `jerk` is NaN for `sidm`.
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
    /// Driver parameter `onset_gap`: posterior mean (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_gap_mean: f64,
    /// Driver parameter `onset_gap`: 5 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_gap_q05: f64,
    /// Driver parameter `onset_gap`: 95 % quantile (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_gap_q95: f64,
    /// Driver parameter `onset_gap`: true value (NaN unless learned; the truth is the world's).
    #[serde(default = "nan")]
    pub onset_gap_true: f64,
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
}

fn nan() -> f64 {
    f64::NAN
}

impl TraceRow {
    /// The row of a step that started in `snap`, observed `obs` and decided `d`.
    pub fn new(snap: &Snapshot, obs: &MergeObs, d: &Decision) -> Self {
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
            onset_gap_mean: drv.mean[4],
            onset_gap_q05: drv.q05[4],
            onset_gap_q95: drv.q95[4],
            onset_gap_true: drv.truth[4],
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
