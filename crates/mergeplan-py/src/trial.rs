//! One trial as `mergeplan run` runs it ([`mergeplan::trial::run_trial`] with the trace),
//! handed over as named columns of its per-step trace plus its summary, so that Python
//! compares an environment's trajectory with the command's number for number.

use mergeplan::config::Config;
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trace::TraceRow;
use traffic::metrics::Termination;

/// Reads one column's value of a row.
pub type Column = fn(&TraceRow) -> f64;

/// The trace columns handed over, in order, each with its [`TraceRow`] field (the names
/// of `trace.csv`).
pub const COLUMNS: [(&str, Column); 14] = [
    ("time", |r| r.time),
    ("obs_ego_s", |r| r.obs_ego_s),
    ("obs_ego_v", |r| r.obs_ego_v),
    ("obs_ego_a", |r| r.obs_ego_a),
    ("obs_trailing_s", |r| r.obs_trailing_s),
    ("obs_trailing_v", |r| r.obs_trailing_v),
    ("obs_lead_s", |r| r.obs_lead_s),
    ("obs_lead_v", |r| r.obs_lead_v),
    ("jerk", |r| r.jerk),
    ("accel_cmd", |r| r.accel_cmd),
    ("reward", |r| r.reward),
    ("c_mean", |r| r.c_mean),
    ("c_q05", |r| r.c_q05),
    ("c_q95", |r| r.c_q95),
];

/// A trial's trace as columns and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialColumns {
    /// `(name, values)` per entry of [`COLUMNS`].
    pub columns: Vec<(&'static str, Vec<f64>)>,
    /// Why the trial ended.
    pub termination: Option<Termination>,
    /// The discounted return.
    pub discounted_return: f64,
    /// Whether the ego and T came closer than d_safety (the paper's hard-brake indicator).
    pub close_approach: bool,
    /// Whether a collision happened.
    pub collision: bool,
    /// Time to merge, s, if the ego merged.
    pub time_to_merge: Option<f64>,
}

/// Runs the trial of `strategy` (its name as the command spells it), true c `c` and seed
/// `seed`; the error is the message the command prints.
pub fn trial_columns(
    cfg: &Config,
    strategy: &str,
    c: f64,
    seed: u64,
) -> Result<TrialColumns, String> {
    let strategy: StrategyName = strategy.parse().map_err(|e| format!("{e}"))?;
    if !(0.0..=1.0).contains(&c) {
        return Err(format!("--c = {c} is out of range; allowed: [0, 1]"));
    }
    cfg.check_switch_rate(&[strategy])
        .map_err(|e| e.to_string())?;
    let spec = TrialSpec {
        strategy,
        c_true: c,
        trial_id: 0,
        seed,
    };
    let out = mergeplan::trial::run_trial(cfg, &spec, true).map_err(|e| e.to_string())?;
    let rows = out.trace.unwrap_or_default();
    Ok(TrialColumns {
        columns: COLUMNS
            .iter()
            .map(|(name, f)| (*name, rows.iter().map(f).collect()))
            .collect(),
        termination: out.termination,
        discounted_return: out.record.discounted_return,
        close_approach: out.record.close_approach,
        collision: out.record.collision,
        time_to_merge: out.record.time_to_merge,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_have_one_value_per_step() {
        let mut cfg = Config::default();
        cfg.planner.search.max_queries = Some(20);
        let t = trial_columns(&cfg, "fixed0", 0.0, 3).unwrap();
        let n = t.columns[0].1.len();
        assert!(n > 10);
        assert!(t.columns.iter().all(|(_, v)| v.len() == n));
        assert!(t.termination.is_some());
    }

    #[test]
    fn a_bad_strategy_or_c_is_refused_with_the_commands_words() {
        let cfg = Config::default();
        assert!(trial_columns(&cfg, "fixed2", 0.0, 1).is_err());
        let err = trial_columns(&cfg, "fixed0", 2.0, 1).unwrap_err();
        assert_eq!(err, "--c = 2 is out of range; allowed: [0, 1]");
    }
}
