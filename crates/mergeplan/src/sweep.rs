//! The comparison table of a sweep (`mergeplan sweep --set KEY=V1,V2,...`): each point of
//! the grid is an experiment of its own (its own directory); this module turns their
//! summaries into one table ([`SweepTable::new`]: per point, strategy and true c the
//! hard-brake rate with its Wilson interval, the time to merge's median and quartiles, the
//! mean discounted return with its 95 % t interval and the planning time), renders it as
//! Markdown ([`SweepTable::markdown`]), CSV ([`SweepTable::csv`]) and JSON (serde); the
//! visual crate draws each metric against the swept value. Pure functions of the
//! summaries: the binary runs the points.
//!
//! ```
//! use mergeplan::settings::Setting;
//! use mergeplan::sweep::{SweepPoint, SweepTable};
//! let point = SweepPoint {
//!     name: "planner.max_queries=100".into(),
//!     settings: vec!["planner.max_queries=100".parse::<Setting>().unwrap()],
//!     strategies: Vec::new(),
//!     trials_missing: 0,
//! };
//! let t = SweepTable::new(&[point]);
//! assert_eq!(t.keys, ["planner.max_queries"]);
//! assert!(t.csv().unwrap().starts_with("point,planner.max_queries,strategy,c_true,"));
//! ```

use crate::paired::t_quantile_975;
use crate::record::StrategyName;
use crate::settings::{Setting, value_label};
use crate::summary::{Quartiles, StrategySummary};
use serde::Serialize;
use std::fmt::Write as _;

/// Markdown file of a sweep directory.
pub const SWEEP_MD: &str = "sweep.md";
/// CSV file of a sweep directory.
pub const SWEEP_CSV: &str = "sweep.csv";
/// JSON file of a sweep directory.
pub const SWEEP_JSON: &str = "sweep.json";

/// One point of a sweep: its settings and the summary of its experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// Directory name of the point (under the sweep directory).
    pub name: String,
    /// The swept settings of the point, one per swept key in key order.
    pub settings: Vec<Setting>,
    /// The point's summary: one entry per (strategy, true c).
    pub strategies: Vec<StrategySummary>,
    /// Planned trials of the point absent from its directory.
    pub trials_missing: u64,
}

/// One row of the table: a (point, strategy, true c).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    /// Directory name of the point.
    pub point: String,
    /// The point's value of each swept key, in [`SweepTable::keys`] order.
    pub values: Vec<toml::Value>,
    /// Strategy.
    pub strategy: StrategyName,
    /// True cooperation level.
    pub c_true: f64,
    /// Trials.
    pub trials: u64,
    /// Trials with a close approach (the paper's hard-brake indicator).
    pub close_approaches: u64,
    /// close_approaches / trials.
    pub close_approach_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub close_approach_ci95: [f64; 2],
    /// Trials with a hard brake (a main-lane driver braking at b_hard because of the ego).
    pub hard_brakes: u64,
    /// hard_brakes / trials.
    pub hard_brake_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub hard_brake_ci95: [f64; 2],
    /// Median and quartiles of the time to merge over the trials that merged, s.
    pub time_to_merge: Option<Quartiles>,
    /// Trials that merged.
    pub merged: u64,
    /// Mean discounted return.
    pub mean_return: f64,
    /// Student-t 95 % interval of the mean return (`null` for a single trial).
    pub return_ci95: Option<[f64; 2]>,
    /// Median over trials of the per-trial median planning time per step, ms.
    pub plan_ms_median: f64,
    /// 99th percentile over trials of the per-trial maximum planning time, ms.
    pub plan_ms_p99: f64,
}

/// The comparison table of a sweep.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepTable {
    /// The swept keys (the first is the x axis of the plots).
    pub keys: Vec<String>,
    /// The points' directory names, in grid order.
    pub points: Vec<String>,
    /// Planned trials missing, per point (in `points` order).
    pub trials_missing: Vec<u64>,
    /// Whether the points ran the synthetic `--dry-run` trial (said in the title, as its
    /// numbers measure nothing).
    pub dry_run: bool,
    /// Rows ordered by strategy (the points' order of appearance), true c descending, then
    /// point in grid order: each metric's curve over the swept values is a run of rows.
    pub rows: Vec<SweepRow>,
}

fn return_ci95(g: &StrategySummary) -> Option<[f64; 2]> {
    let se = g.return_se?;
    let half = t_quantile_975(g.trials as f64 - 1.0) * se;
    Some([g.mean_return - half, g.mean_return + half])
}

impl SweepTable {
    /// The table of `points` (in grid order; all with the same swept keys), of real trials
    /// (set [`SweepTable::dry_run`] for a dry run).
    pub fn new(points: &[SweepPoint]) -> SweepTable {
        let keys: Vec<String> = points
            .first()
            .map(|p| p.settings.iter().map(|s| s.key.clone()).collect())
            .unwrap_or_default();
        let mut strategies: Vec<StrategyName> = Vec::new();
        for p in points {
            for g in &p.strategies {
                if !strategies.contains(&g.name) {
                    strategies.push(g.name);
                }
            }
        }
        let mut rows = Vec::new();
        for (pi, p) in points.iter().enumerate() {
            for g in &p.strategies {
                rows.push((
                    pi,
                    SweepRow {
                        point: p.name.clone(),
                        values: p.settings.iter().map(|s| s.value.clone()).collect(),
                        strategy: g.name,
                        c_true: g.c_true,
                        trials: g.trials,
                        close_approaches: g.close_approaches,
                        close_approach_rate: g.close_approach_rate,
                        close_approach_ci95: g.close_approach_ci95,
                        hard_brakes: g.hard_brakes,
                        hard_brake_rate: g.hard_brake_rate,
                        hard_brake_ci95: g.hard_brake_ci95,
                        time_to_merge: g.time_to_merge,
                        merged: g.merged,
                        mean_return: g.mean_return,
                        return_ci95: return_ci95(g),
                        plan_ms_median: g.plan_ms_median,
                        plan_ms_p99: g.plan_ms_p99,
                    },
                ));
            }
        }
        let rank = |s: StrategyName| strategies.iter().position(|x| *x == s);
        rows.sort_by(|(pa, a), (pb, b)| {
            rank(a.strategy)
                .cmp(&rank(b.strategy))
                .then(b.c_true.total_cmp(&a.c_true))
                .then(pa.cmp(pb))
        });
        SweepTable {
            keys,
            points: points.iter().map(|p| p.name.clone()).collect(),
            trials_missing: points.iter().map(|p| p.trials_missing).collect(),
            dry_run: false,
            rows: rows.into_iter().map(|(_, r)| r).collect(),
        }
    }

    /// The table as Markdown, with a line naming the points that miss trials.
    pub fn markdown(&self) -> String {
        let mut md = String::new();
        let synthetic = if self.dry_run {
            " (dry run: synthetic trials, not the simulation)"
        } else {
            ""
        };
        let _ = writeln!(md, "# Sweep over {}{synthetic}\n", self.keys.join(", "));
        let _ = writeln!(
            md,
            "{} points, one experiment directory each. Close-approach rate (the paper's \
             hard-brake indicator) and hard-brake rate (a main-lane driver braking at b_hard \
             because of the ego) in % with their Wilson 95 % intervals; time to merge in s, median [q25, q75] over the trials that merged; return \
             = mean discounted return with its 95 % t interval; plan ms = median of the \
             per-trial median planning time per step (p99 of per-trial maxima).\n",
            self.points.len()
        );
        let incomplete: Vec<String> = self
            .points
            .iter()
            .zip(&self.trials_missing)
            .filter(|(_, m)| **m > 0)
            .map(|(p, m)| format!("{p} ({m} missing)"))
            .collect();
        if !incomplete.is_empty() {
            let _ = writeln!(
                md,
                "**Incomplete points** (rerun with --resume): {}.\n",
                incomplete.join(", ")
            );
        }
        let mut header = String::from("|");
        let mut rule = String::from("|");
        for k in &self.keys {
            let _ = write!(header, " {k} |");
            rule.push_str("---:|");
        }
        header.push_str(
            " strategy | c_T | n | close approach % | hard brake % | time to merge (s) | return | plan ms (p99) |",
        );
        rule.push_str("---|---:|---:|---:|---:|---:|---:|---:|");
        let _ = writeln!(md, "{header}\n{rule}");
        for r in &self.rows {
            let mut line = String::from("|");
            for v in &r.values {
                let _ = write!(line, " {} |", value_label(v));
            }
            let rate = |k: f64, [lo, hi]: [f64; 2]| {
                format!("{:.1} [{:.1}, {:.1}]", 100.0 * k, 100.0 * lo, 100.0 * hi)
            };
            let ttm = r.time_to_merge.map_or("–".into(), |q| {
                format!("{:.2} [{:.2}, {:.2}]", q.median, q.q25, q.q75)
            });
            let ret = match r.return_ci95 {
                Some([a, b]) => format!("{:.2} [{a:.2}, {b:.2}]", r.mean_return),
                None => format!("{:.2}", r.mean_return),
            };
            let _ = writeln!(
                line,
                " {} | {:.1} | {} | {} | {} | {ttm} | {ret} | {:.2} ({:.2}) |",
                r.strategy,
                r.c_true,
                r.trials,
                rate(r.close_approach_rate, r.close_approach_ci95),
                rate(r.hard_brake_rate, r.hard_brake_ci95),
                r.plan_ms_median,
                r.plan_ms_p99
            );
            md.push_str(&line);
        }
        md
    }

    /// The table as CSV: one column per swept key, then the metrics (empty cells where a
    /// value is undefined: no trial merged, a single trial).
    pub fn csv(&self) -> Result<String, csv::Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec!["point".to_string()];
        header.extend(self.keys.iter().cloned());
        header.extend(
            [
                "strategy",
                "c_true",
                "trials",
                "close_approaches",
                "close_approach_rate",
                "close_approach_ci95_lo",
                "close_approach_ci95_hi",
                "hard_brakes",
                "hard_brake_rate",
                "hard_brake_ci95_lo",
                "hard_brake_ci95_hi",
                "merged",
                "time_to_merge_median",
                "time_to_merge_q25",
                "time_to_merge_q75",
                "mean_return",
                "return_ci95_lo",
                "return_ci95_hi",
                "plan_ms_median",
                "plan_ms_p99",
            ]
            .map(String::from),
        );
        w.write_record(&header)?;
        let opt = |x: Option<f64>| x.map_or(String::new(), |v| v.to_string());
        for r in &self.rows {
            let mut rec = vec![r.point.clone()];
            rec.extend(r.values.iter().map(value_label));
            let q = r.time_to_merge;
            rec.extend([
                r.strategy.to_string(),
                r.c_true.to_string(),
                r.trials.to_string(),
                r.close_approaches.to_string(),
                r.close_approach_rate.to_string(),
                r.close_approach_ci95[0].to_string(),
                r.close_approach_ci95[1].to_string(),
                r.hard_brakes.to_string(),
                r.hard_brake_rate.to_string(),
                r.hard_brake_ci95[0].to_string(),
                r.hard_brake_ci95[1].to_string(),
                r.merged.to_string(),
                opt(q.map(|q| q.median)),
                opt(q.map(|q| q.q25)),
                opt(q.map(|q| q.q75)),
                r.mean_return.to_string(),
                opt(r.return_ci95.map(|c| c[0])),
                opt(r.return_ci95.map(|c| c[1])),
                r.plan_ms_median.to_string(),
                r.plan_ms_p99.to_string(),
            ]);
            w.write_record(&rec)?;
        }
        let bytes = w.into_inner().map_err(|e| e.into_error())?;
        Ok(String::from_utf8(bytes).expect("the CSV writer writes the UTF-8 it is given"))
    }
}
