//! Aggregation of trial records: per (strategy, true c) the rates of close approaches (the
//! paper's hard-brake indicator), hard brakes (decelerations), collisions and critical TTCs
//! with Wilson 95 % intervals, failed merges, quartiles of minimum TTC, of time to merge and
//! of the lane change, mean return with its standard error and planning-time figures ([`Summary`], the content of
//! `DIR/summary.json`), and its Markdown rendering ([`render_markdown`], `DIR/summary.md`:
//! the paper's Table II beside ours, the other metrics, and a generated account of where our
//! figures differ from the paper's). Pure functions of the records and the plan: the files
//! are read and written by [`crate::report`].
//!
//! The summary does not depend on the order of the records (they are sorted by strategy and
//! trial), so a single run, an interrupted and resumed run and merged shards give
//! byte-identical reports apart from `wall_seconds`.
//!
//! The paper's claims are judged on 95 % intervals with a margin ([`Verdict`]): a claim
//! holds when its interval lies on the claim's side, does not hold when it lies on the other
//! side of the margin, and is *inconclusive at this n* when it straddles (the rule is
//! written out in the report, [`DECISION_RULE`]); the paper's hard brakes are our close
//! approaches, so its claims are judged on those. Differences of rates use
//! [`newcombe_difference`] (overlapping Wilson intervals alone would call 10/20 and 2/20
//! alike). The paper's columns and the cell-by-cell comparison appear only when the
//! configuration is the paper's scenario (`Summary::paper_scenario_differences` empty).
//!
//! Failed trials (`failed.csv`) are counted apart from missing ones: `trials_failed` with
//! their reasons per (strategy, true c), and the report says when it is computed on fewer
//! trials than planned and why.
//!
//! Conventions, chosen to be reproducible with any statistics package:
//! - quantiles are R's type 7 / NumPy's default (linear interpolation between order
//!   statistics, `h = (n - 1) p`); an infinite minimum TTC (the cars never closed) counts as
//!   `+inf` and so a quantile falling on or beyond it is `+inf`;
//! - in `summary.json` every non-finite number is written as `null` (JSON has no infinity):
//!   in `min_ttc` a `null` quartile means `+inf`, and `min_ttc_infinite` counts such trials;
//!   `time_to_merge` is `null` when no trial of the group merged;
//! - `mean_return` is the mean discounted return, `return_se` its standard error
//!   (sample standard deviation / sqrt(n), `null` for a single trial);
//! - `plan_ms_median` is the median over trials of each trial's median planning time per
//!   step; `plan_ms_p99` is the 99th percentile over trials of each trial's *maximum*
//!   planning time (a per-step p99 over all steps would need every step's time, which the
//!   trial record does not keep; the per-trial maximum is the conservative stand-in).
//!
//! ```
//! use mergeplan::summary::{quantile_sorted, wilson_interval, Z95};
//! let (lo, hi) = wilson_interval(0, 250, Z95);
//! assert_eq!(lo, 0.0);
//! assert!((hi - 0.015133).abs() < 1e-6);
//! assert_eq!(quantile_sorted(&[1.0, 2.0, 4.0, f64::INFINITY], 0.5), Some(3.0));
//! ```

use crate::experiment_config::{ExperimentConfig, plan_trials};
use crate::paired::{StrategyPair, fmt_paired, fmt_points, ordered_key, strategy_pairs};
use crate::record::{FailedRow, StrategyName, TrialKey, TrialRecord};
use crate::switching::{SwitchCell, render_cells, switch_cells};
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;

// One Wilson interval for the whole project: the traffic crate's, used by its own conflict
// check too.
pub use traffic::metrics::{Z95, wilson_interval};

/// Newcombe's hybrid score interval (Newcombe 1998, Stat. Med. 17:873, method 10) for the
/// difference of two independent proportions k1/n1 - k2/n2, built from the two Wilson
/// intervals. It stays inside [-1, 1] and behaves at 0 % and 100 %, where the Wald interval
/// collapses.
pub fn newcombe_difference(k1: u64, n1: u64, k2: u64, n2: u64, z: f64) -> (f64, f64) {
    let p = |k: u64, n: u64| {
        if n == 0 {
            0.0
        } else {
            k.min(n) as f64 / n as f64
        }
    };
    let (p1, p2) = (p(k1, n1), p(k2, n2));
    let (l1, u1) = wilson_interval(k1, n1, z);
    let (l2, u2) = wilson_interval(k2, n2, z);
    let d = p1 - p2;
    let lo = d - ((p1 - l1).powi(2) + (u2 - p2).powi(2)).sqrt();
    let hi = d + ((u1 - p1).powi(2) + (p2 - l2).powi(2)).sqrt();
    (lo.max(-1.0), hi.min(1.0))
}

/// Quantile `p` in [0, 1] of an ascending-sorted slice (R type 7, linear interpolation).
/// `+inf` entries are allowed: a quantile that interpolates towards one is `+inf`.
/// Empty input or `p` outside [0, 1] gives `None`.
pub fn quantile_sorted(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let frac = h - lo as f64;
    if frac == 0.0 || lo + 1 >= sorted.len() {
        return Some(sorted[lo]);
    }
    let (a, b) = (sorted[lo], sorted[lo + 1]);
    if b.is_infinite() {
        // a + frac * (inf - a) is inf for frac > 0, but inf - inf would be NaN.
        return Some(b);
    }
    Some(a + frac * (b - a))
}

/// Median and quartiles of a sample.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Quartiles {
    /// 50 % quantile.
    pub median: f64,
    /// 25 % quantile.
    pub q25: f64,
    /// 75 % quantile.
    pub q75: f64,
}

impl Quartiles {
    /// Quartiles of `values` (any order); `None` when empty.
    pub fn of(values: &[f64]) -> Option<Quartiles> {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Some(Quartiles {
            median: quantile_sorted(&v, 0.5)?,
            q25: quantile_sorted(&v, 0.25)?,
            q75: quantile_sorted(&v, 0.75)?,
        })
    }
}

/// The aggregate of one (strategy, true c) group. Non-finite numbers serialise as `null`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrategySummary {
    /// Strategy.
    pub name: StrategyName,
    /// True cooperation level.
    pub c_true: f64,
    /// Trials in the group.
    pub trials: u64,
    /// Trials with a close approach (the E-T centres closer than d_safety with the ego in
    /// T's lane: the paper's hard-brake indicator, its Table II).
    pub close_approaches: u64,
    /// close_approaches / trials.
    pub close_approach_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub close_approach_ci95: [f64; 2],
    /// Trials in which a main-lane driver braked at b_hard or harder because of the ego.
    pub hard_brakes: u64,
    /// hard_brakes / trials.
    pub hard_brake_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub hard_brake_ci95: [f64; 2],
    /// Trials with a collision.
    pub collisions: u64,
    /// Wilson 95 % interval of the collision rate.
    pub collision_ci95: [f64; 2],
    /// Trials in which the ego stood at the end of its acceleration lane (a failed merge).
    pub failed_merges: u64,
    /// Quartiles of the minimum TTC in the main lane, s (`null` entries mean +inf).
    pub min_ttc: Quartiles,
    /// Trials whose minimum TTC is infinite (nobody closing in the lane).
    pub min_ttc_infinite: u64,
    /// Trials whose minimum TTC is below [`TTC_CRITICAL`].
    pub min_ttc_critical: u64,
    /// min_ttc_critical / trials.
    pub min_ttc_critical_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub min_ttc_critical_ci95: [f64; 2],
    /// Quartiles of the minimum projected E-T TTC over the whole trial (the older
    /// definition), s.
    pub min_ttc_projected_all: Quartiles,
    /// Quartiles of the time to merge over trials that merged, s.
    pub time_to_merge: Option<Quartiles>,
    /// Mean time to merge over trials that merged, s.
    pub time_to_merge_mean: Option<f64>,
    /// Its standard error (`null` below two merged trials).
    pub time_to_merge_se: Option<f64>,
    /// Trials that merged.
    pub merged: u64,
    /// Trials that did not reach the merge point.
    pub not_merged: u64,
    /// Quartiles of the time of the ego's lane change, over trials that changed lanes (a
    /// world with an acceleration lane), s.
    pub lane_change: Option<Quartiles>,
    /// Mean time of the lane change, s.
    pub lane_change_mean: Option<f64>,
    /// Its standard error (`null` below two lane changes).
    pub lane_change_se: Option<f64>,
    /// Mean discounted return.
    pub mean_return: f64,
    /// Standard error of `mean_return`.
    pub return_se: Option<f64>,
    /// Mean |final estimate of c - true c| over trials with an estimate.
    pub final_c_mean_abs_error: Option<f64>,
    /// Trials in which the world's simulator warned (SUMO; the messages are in
    /// `warnings.csv`).
    pub trials_with_warnings: u64,
    /// Its warnings in all.
    pub world_warnings: u64,
    /// Median over trials of the per-trial median planning time, ms.
    pub plan_ms_median: f64,
    /// 99th percentile over trials of the per-trial maximum planning time, ms.
    pub plan_ms_p99: f64,
}

/// How many failed trials of one (strategy, true c) gave one reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailureReason {
    /// The error message with its numbers replaced by `N` ([`failure_reason`]).
    pub reason: String,
    /// Trials that failed so.
    pub trials: u64,
    /// The lowest-numbered such trial.
    pub example_trial: u64,
}

/// The failed trials of one (strategy, true c).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FailureGroup {
    /// Strategy.
    pub name: StrategyName,
    /// True cooperation level.
    pub c_true: f64,
    /// Trials whose last attempt failed.
    pub trials: u64,
    /// Their reasons, most frequent first.
    pub reasons: Vec<FailureReason>,
}

/// An error message with its numbers replaced by `N`, so that failures of one cause on
/// different trials (different seeds, drawn values) group together.
///
/// ```
/// use mergeplan::summary::failure_reason;
/// assert_eq!(
///     failure_reason("trial 7: scenario.trailing.speed = 28.41: must be below v0 = -27.9"),
///     "trial N: scenario.trailing.speed = N: must be below v0 = N"
/// );
/// ```
pub fn failure_reason(message: &str) -> String {
    let chars: Vec<char> = message.chars().collect();
    let mut out = String::with_capacity(message.len());
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        let starts_number = c.is_ascii_digit()
            || (c == '-'
                && chars.get(i + 1).is_some_and(|d| d.is_ascii_digit())
                && (i == 0 || !chars[i - 1].is_alphanumeric()));
        let in_word = i > 0 && (chars[i - 1].is_alphanumeric() || chars[i - 1] == '_');
        if starts_number && !in_word {
            i += 1;
            while i < chars.len() && (chars[i].is_ascii_digit() || chars[i] == '.') {
                i += 1;
            }
            // A trailing full stop ends the sentence, not the number.
            out.push_str(if chars[i - 1] == '.' { "N." } else { "N" });
            continue;
        }
        out.push(c);
        i += 1;
    }
    out
}

/// The failure groups of the failures that stand (trials with no record), strategies in
/// `order`, c ascending.
pub fn failure_groups(failed: &[FailedRow], order: &[StrategyName]) -> Vec<FailureGroup> {
    let rank = |s: StrategyName| order.iter().position(|x| *x == s).unwrap_or(order.len());
    // Strategies outside `order` come after it, in their own order.
    type Key = (usize, StrategyName, i64);
    let mut groups: BTreeMap<Key, (StrategyName, f64, Vec<&FailedRow>)> = BTreeMap::new();
    for f in failed {
        groups
            .entry((rank(f.strategy), f.strategy, ordered_key(f.c_true)))
            .or_insert((f.strategy, f.c_true, Vec::new()))
            .2
            .push(f);
    }
    groups
        .into_values()
        .map(|(name, c_true, rows)| {
            let mut by_reason: BTreeMap<String, (u64, u64)> = BTreeMap::new();
            for f in &rows {
                let e = by_reason
                    .entry(failure_reason(&f.error))
                    .or_insert((0, f.trial_id));
                e.0 += 1;
                e.1 = e.1.min(f.trial_id);
            }
            let mut reasons: Vec<FailureReason> = by_reason
                .into_iter()
                .map(|(reason, (trials, example_trial))| FailureReason {
                    reason,
                    trials,
                    example_trial,
                })
                .collect();
            reasons.sort_by(|a, b| b.trials.cmp(&a.trials).then(a.reason.cmp(&b.reason)));
            FailureGroup {
                name,
                c_true,
                trials: rows.len() as u64,
                reasons,
            }
        })
        .collect()
}

/// The content of `summary.json`.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Summary {
    /// The configuration used (from `config.toml`), as JSON.
    pub config: serde_json::Value,
    /// Experiment seed.
    pub seed: u64,
    /// Wall-clock time of the invocation that wrote the report, s (for a merge: the sum of
    /// the shards' values). The one field that is not a function of the trials.
    pub wall_seconds: f64,
    /// Trials in the whole plan.
    pub trials_planned: u64,
    /// Planned trials neither in `trials.csv` nor failed (a shard, or an unfinished run).
    pub trials_missing: u64,
    /// Planned trials whose last attempt failed (`failed.csv`), left out of every figure.
    pub trials_failed: u64,
    /// The failed trials per (strategy, true c), with their reasons.
    pub failures: Vec<FailureGroup>,
    /// One entry per (strategy, true c), strategies in config order, c ascending.
    pub strategies: Vec<StrategySummary>,
    /// Each other strategy against `learned` (else the first strategy) per true c, on the
    /// trials both ran ([`strategy_pairs`]).
    pub paired: Vec<StrategyPair>,
    /// Drivers who changed their mind: each (strategy, c at the start) cell split at the
    /// switch (absent when no trial switched).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub switching: Vec<SwitchCell>,
    /// The trials are synthetic (`--dry-run`): no simulation ran.
    pub dry_run: bool,
    /// Settings where the configuration differs from the paper's scenario (`[scenario]`,
    /// `[world]`, `[reward]` and the true c values); empty: the paper's scenario, and the
    /// report sets the paper's figures beside ours.
    pub paper_scenario_differences: Vec<String>,
    /// Strategy settings (`[planner]`, `[filter]`) changed from the defaults.
    pub strategy_setting_differences: Vec<String>,
    /// Where the estimator's or the planner's model disagrees with the world (one line
    /// each, as `mergeplan` prints them on stderr).
    pub config_warnings: Vec<String>,
}

impl Summary {
    /// The group of strategy `name` at true cooperation level `c`, if the data has it.
    pub fn group(&self, name: StrategyName, c: f64) -> Option<&StrategySummary> {
        self.strategies
            .iter()
            .find(|g| g.name == name && g.c_true == c)
    }
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
}

/// Sample standard deviation / sqrt(n); `None` below two values.
fn standard_error(xs: &[f64], mean: f64) -> Option<f64> {
    (xs.len() > 1).then(|| {
        let ss: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
        (ss / (xs.len() - 1) as f64).sqrt() / (xs.len() as f64).sqrt()
    })
}

/// Aggregates `records` per (strategy, true c). Records are sorted first (strategy in
/// `strategy_order`, then by trial), so the result does not depend on their order.
pub fn aggregate(records: &[TrialRecord], strategy_order: &[StrategyName]) -> Vec<StrategySummary> {
    // Strategies outside `strategy_order` come after it, in their own order (the key
    // below holds the strategy too, so two of them never share a group).
    let rank = |s: StrategyName| {
        strategy_order
            .iter()
            .position(|x| *x == s)
            .unwrap_or(strategy_order.len())
    };
    let mut sorted: Vec<&TrialRecord> = records.iter().collect();
    sorted.sort_by(|a, b| {
        (rank(a.strategy), a.strategy, a.trial_id)
            .cmp(&(rank(b.strategy), b.strategy, b.trial_id))
            .then(a.c_true.total_cmp(&b.c_true))
    });
    // Key on the bit pattern of c so groups are exact; order by (strategy rank, c).
    let mut groups: BTreeMap<(usize, StrategyName, i64), Vec<&TrialRecord>> = BTreeMap::new();
    for r in sorted {
        let c_key = ordered_key(r.c_true);
        groups
            .entry((rank(r.strategy), r.strategy, c_key))
            .or_default()
            .push(r);
    }
    groups.into_values().map(|g| summarise_group(&g)).collect()
}

/// The minimum TTC below which a trial counts as critical, s: the usual threshold of a
/// serious conflict in traffic-conflict studies (Hayward 1972; Minderhoud and Bovy 2001 take
/// 1.5 s among the thresholds of their TTC measures).
pub const TTC_CRITICAL: f64 = 1.5;

fn summarise_group(g: &[&TrialRecord]) -> StrategySummary {
    let n = g.len() as u64;
    let count = |f: &dyn Fn(&TrialRecord) -> bool| g.iter().filter(|r| f(r)).count() as u64;
    let ci = |k: u64| {
        let (lo, hi) = wilson_interval(k, n, Z95);
        [lo, hi]
    };
    let close_approaches = count(&|r| r.close_approach);
    let hard_brakes = count(&|r| r.hard_brake);
    let collisions = count(&|r| r.collision);
    let critical = count(&|r| r.min_ttc < TTC_CRITICAL);
    let ttc: Vec<f64> = g.iter().map(|r| r.min_ttc).collect();
    let ttm: Vec<f64> = g.iter().filter_map(|r| r.time_to_merge).collect();
    let lane_change: Vec<f64> = g.iter().filter_map(|r| r.lane_change_time).collect();
    let lane_change_mean = (!lane_change.is_empty()).then(|| mean(&lane_change));
    let returns: Vec<f64> = g.iter().map(|r| r.discounted_return).collect();
    let mean_return = mean(&returns);
    let return_se = standard_error(&returns, mean_return);
    let ttm_mean = (!ttm.is_empty()).then(|| mean(&ttm));
    let ttc_all: Vec<f64> = g.iter().map(|r| r.min_ttc_projected_all).collect();
    let c_err: Vec<f64> = g
        .iter()
        .filter_map(|r| r.final_c_estimate.map(|e| (e - r.c_true).abs()))
        .collect();
    let mut plan_med: Vec<f64> = g.iter().map(|r| r.plan_ms_median).collect();
    plan_med.sort_by(f64::total_cmp);
    let mut plan_max: Vec<f64> = g.iter().map(|r| r.plan_ms_max).collect();
    plan_max.sort_by(f64::total_cmp);
    StrategySummary {
        name: g[0].strategy,
        c_true: g[0].c_true,
        trials: n,
        close_approaches,
        close_approach_rate: close_approaches as f64 / n as f64,
        close_approach_ci95: ci(close_approaches),
        hard_brakes,
        hard_brake_rate: hard_brakes as f64 / n as f64,
        hard_brake_ci95: ci(hard_brakes),
        collisions,
        collision_ci95: ci(collisions),
        failed_merges: count(&|r| r.failed_merge),
        min_ttc: Quartiles::of(&ttc).expect("groups are never empty"),
        min_ttc_infinite: ttc.iter().filter(|x| x.is_infinite()).count() as u64,
        min_ttc_critical: critical,
        min_ttc_critical_rate: critical as f64 / n as f64,
        min_ttc_critical_ci95: ci(critical),
        min_ttc_projected_all: Quartiles::of(&ttc_all).expect("groups are never empty"),
        time_to_merge: Quartiles::of(&ttm),
        time_to_merge_mean: ttm_mean,
        time_to_merge_se: ttm_mean.and_then(|m| standard_error(&ttm, m)),
        merged: ttm.len() as u64,
        not_merged: n - ttm.len() as u64,
        lane_change: Quartiles::of(&lane_change),
        lane_change_mean,
        lane_change_se: lane_change_mean.and_then(|m| standard_error(&lane_change, m)),
        mean_return,
        return_se,
        final_c_mean_abs_error: (!c_err.is_empty()).then(|| mean(&c_err)),
        trials_with_warnings: count(&|r| r.world_warnings > 0),
        world_warnings: g.iter().map(|r| u64::from(r.world_warnings)).sum(),
        plan_ms_median: quantile_sorted(&plan_med, 0.5).unwrap_or(f64::NAN),
        plan_ms_p99: quantile_sorted(&plan_max, 0.99).unwrap_or(f64::NAN),
    }
}

/// The summary of `records` (each trial at most once) from an experiment of `exp`, whose
/// whole configuration is `config` (the parsed `config.toml`, as JSON), with the failed
/// attempts `failed` (the lines of `failed.csv`: a trial with a record is not failed, and
/// of a trial that failed more than once its last attempt counts). Trials outside the plan
/// are aggregated but do not count as present. The fields that describe the configuration
/// (`dry_run`, `paper_scenario_differences`, `strategy_setting_differences`,
/// `config_warnings`) are left empty for the caller who knows the configuration.
pub fn summarise(
    exp: &ExperimentConfig,
    config: serde_json::Value,
    records: &[TrialRecord],
    failed: &[FailedRow],
    wall_seconds: f64,
) -> Summary {
    let plan = plan_trials(exp);
    let planned: HashSet<TrialKey> = plan.iter().map(|s| (s.strategy, s.trial_id)).collect();
    let done: HashSet<TrialKey> = records.iter().map(|r| (r.strategy, r.trial_id)).collect();
    let present = done.iter().filter(|k| planned.contains(k)).count() as u64;
    let mut last: BTreeMap<TrialKey, &FailedRow> = BTreeMap::new();
    for f in failed
        .iter()
        .filter(|f| planned.contains(&f.key()) && !done.contains(&f.key()))
    {
        let e = last.entry(f.key()).or_insert(f);
        if f.attempt >= e.attempt {
            *e = f;
        }
    }
    let standing: Vec<FailedRow> = last.into_values().cloned().collect();
    let trials_failed = standing.len() as u64;
    Summary {
        config,
        seed: exp.seed,
        wall_seconds,
        trials_planned: plan.len() as u64,
        trials_missing: plan.len() as u64 - present - trials_failed,
        trials_failed,
        failures: failure_groups(&standing, &exp.strategies),
        strategies: aggregate(records, &exp.strategies),
        paired: strategy_pairs(records, &exp.strategies),
        switching: switch_cells(records, &exp.strategies),
        ..Summary::default()
    }
}

/// The paper's Table II: hard-brake rate in %, (c_T = 1, c_T = 0).
pub const PAPER_TABLE_II: [(StrategyName, f64, f64); 4] = [
    (StrategyName::Learned, 0.0, 0.0),
    (StrategyName::Fixed0, 0.0, 0.0),
    (StrategyName::Fixed1, 0.4, 65.2),
    (StrategyName::Sidm, 4.0, 100.0),
];

/// The paper's hard-brake rate (%) of `strategy` at true c `c` (0 or 1), if it reports one.
pub fn paper_rate(strategy: StrategyName, c: f64) -> Option<f64> {
    PAPER_TABLE_II
        .iter()
        .find(|(s, _, _)| *s == strategy)
        .and_then(|&(_, c1, c0)| {
            if c == 1.0 {
                Some(c1)
            } else if c == 0.0 {
                Some(c0)
            } else {
                None
            }
        })
}

/// The paper's row label of a strategy (`fixed:C`: "Fixed c = C").
pub fn paper_label(s: StrategyName) -> std::borrow::Cow<'static, str> {
    match s {
        StrategyName::Learned => "Learned c".into(),
        StrategyName::Fixed0 => "Fixed c = 0.0".into(),
        StrategyName::Fixed1 => "Fixed c = 1.0".into(),
        StrategyName::Fixed(c) => format!("Fixed c = {}", c.value()).into(),
        StrategyName::Oracle => "Oracle (true c)".into(),
        StrategyName::Sidm => "SIDM".into(),
        StrategyName::OracleFull => "Oracle (true c and driver)".into(),
        StrategyName::LearnedSwitching => "Learned c, switching".into(),
    }
}

fn fmt_s(x: f64) -> String {
    if x.is_infinite() {
        "∞".into()
    } else {
        format!("{x:.2}")
    }
}

fn fmt_q(q: &Quartiles) -> String {
    format!("{} [{}, {}]", fmt_s(q.median), fmt_s(q.q25), fmt_s(q.q75))
}

fn fmt_c(c: f64) -> String {
    format!("{c:.1}")
}

/// A rate cell of Table II: rate % with its 95 % interval and the group's size.
fn fmt_rate(rate: f64, ci: [f64; 2], n: u64) -> String {
    format!(
        "{:.1} [{:.1}, {:.1}] (n = {n})",
        100.0 * rate,
        100.0 * ci[0],
        100.0 * ci[1],
    )
}

/// A count with its rate % and 95 % interval.
fn fmt_count(k: u64, ci: [f64; 2], n: u64) -> String {
    format!(
        "{k} ({:.1} [{:.1}, {:.1}])",
        100.0 * k as f64 / n as f64,
        100.0 * ci[0],
        100.0 * ci[1]
    )
}

/// A mean with its 95 % interval (normal, from the standard error), s.
fn fmt_mean(mean: Option<f64>, se: Option<f64>) -> String {
    match (mean, se) {
        (Some(m), Some(se)) => format!("{m:.2} [{:.2}, {:.2}]", m - Z95 * se, m + Z95 * se),
        (Some(m), None) => format!("{m:.2}"),
        _ => "–".into(),
    }
}

/// The margin of the verdicts on hard-brake rates, as a fraction (5 percentage points).
pub const RATE_MARGIN: f64 = 0.05;
/// The margin of the verdict on mean times to merge, s.
pub const TIME_MARGIN: f64 = 0.5;
/// The rate the claim "SIDM brakes hard in nearly every trial" reads "nearly every" as.
pub const NEARLY_EVERY: f64 = 0.9;

/// The decision rule of the verdicts, as the report states it.
pub const DECISION_RULE: &str = "Each claim is judged on a 95 % interval and a margin \
(5 percentage points for hard-brake rates, 0.5 s for mean times to merge): it **holds** when \
the interval lies entirely on the claim's side, **does not hold** when it lies entirely on \
the other side of the margin, and is **inconclusive at this n** when it straddles, i.e. when \
more trials are needed to decide. A claim about a single rate (\"nearly every trial\", read \
as at least 90 %) compares its interval with that level alone. Differences of rates use \
Newcombe's hybrid score interval, single rates Wilson's, differences of means the normal interval of the difference \
(standard errors combined).";

/// The outcome of checking one claim against an interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The interval lies on the claim's side.
    Holds,
    /// The interval lies on the other side of the margin.
    DoesNotHold,
    /// The interval straddles: too wide to decide at this number of trials.
    Inconclusive,
}

impl Verdict {
    /// A claim that a quantity is positive ("clearly more"): holds when the interval
    /// `(lo, hi)` lies above 0, does not hold when it lies below `margin` (any excess is
    /// smaller than the margin).
    ///
    /// ```
    /// use mergeplan::summary::Verdict;
    /// assert_eq!(Verdict::above_zero((0.2, 0.6), 0.05), Verdict::Holds);
    /// assert_eq!(Verdict::above_zero((-0.03, 0.04), 0.05), Verdict::DoesNotHold);
    /// assert_eq!(Verdict::above_zero((-0.03, 0.30), 0.05), Verdict::Inconclusive);
    /// ```
    pub fn above_zero((lo, hi): (f64, f64), margin: f64) -> Verdict {
        if lo > 0.0 {
            Verdict::Holds
        } else if hi < margin {
            Verdict::DoesNotHold
        } else {
            Verdict::Inconclusive
        }
    }

    /// A claim that a quantity is at most `margin` ("as safe as", non-inferiority): holds
    /// when the interval lies below the margin, does not hold when it lies above it.
    ///
    /// ```
    /// use mergeplan::summary::Verdict;
    /// assert_eq!(Verdict::at_most((-0.015, 0.033), 0.05), Verdict::Holds);
    /// assert_eq!(Verdict::at_most((0.12, 0.55), 0.05), Verdict::DoesNotHold);
    /// assert_eq!(Verdict::at_most((-0.278, 0.278), 0.05), Verdict::Inconclusive);
    /// ```
    pub fn at_most((lo, hi): (f64, f64), margin: f64) -> Verdict {
        if hi <= margin {
            Verdict::Holds
        } else if lo > margin {
            Verdict::DoesNotHold
        } else {
            Verdict::Inconclusive
        }
    }

    /// A claim that a quantity is at least `level`: holds when the interval lies at or
    /// above it, does not hold when it lies below.
    pub fn at_least((lo, hi): (f64, f64), level: f64) -> Verdict {
        if lo >= level {
            Verdict::Holds
        } else if hi < level {
            Verdict::DoesNotHold
        } else {
            Verdict::Inconclusive
        }
    }

    /// The report's wording.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::DoesNotHold => "**does not hold**",
            Verdict::Inconclusive => "*inconclusive at this n*",
        }
    }
}

/// What the report's first lines say about the trials behind it: present of planned, and
/// why fewer (failed with reasons, missing).
fn coverage_lines(s: &Summary) -> Vec<String> {
    let present = s.trials_planned - s.trials_missing - s.trials_failed;
    let mut lines = vec![format!(
        "Seed {}, {present} of {} planned trials present.",
        s.seed, s.trials_planned
    )];
    if present < s.trials_planned {
        let mut why = Vec::new();
        if s.trials_failed > 0 {
            why.push(format!(
                "{} failed (recorded in failed.csv with their reasons, listed below; \
                 `--resume` runs them again)",
                s.trials_failed
            ));
        }
        if s.trials_missing > 0 {
            why.push(format!(
                "{} missing (never run: a shard, or an unfinished run)",
                s.trials_missing
            ));
        }
        lines.push(format!(
            "**This summary is computed on {present} of {} planned trials**: {}. The figures \
             describe the trials that ran; where failures depend on the trial's draws they \
             are a biased sample.",
            s.trials_planned,
            why.join("; ")
        ));
    }
    lines
}

/// The Markdown report of a summary.
pub fn render_markdown(s: &Summary) -> String {
    let mut md = String::new();
    let mut order: Vec<StrategyName> = Vec::new();
    let mut cs: Vec<f64> = Vec::new();
    for g in &s.strategies {
        if !order.contains(&g.name) {
            order.push(g.name);
        }
        if !cs.contains(&g.c_true) {
            cs.push(g.c_true);
        }
    }
    cs.sort_by(|a, b| b.total_cmp(a));
    let find = |name: StrategyName, c: f64| s.group(name, c);
    let paper = s.paper_scenario_differences.is_empty();
    if s.dry_run {
        let _ = writeln!(
            md,
            "# Merge experiment: SYNTHETIC results (--dry-run: no simulation ran)\n"
        );
        let _ = writeln!(
            md,
            "**Every number below is made up** by the dry-run trial function (shaped after \
             the paper, to test a study's layout); none of it measures a strategy.\n"
        );
    } else {
        let _ = writeln!(md, "# Merge experiment: results\n");
    }
    for line in coverage_lines(s) {
        let _ = writeln!(md, "{line}\n");
    }
    for w in &s.config_warnings {
        let _ = writeln!(md, "**Warning**: {w}\n");
    }
    let definitions = "A *close approach* is the paper's hard-brake indicator: the ego and the \
         trailing car closer than d_safety between centres with the ego in T's lane (with the \
         safety layer on, exactly when the layer fired). A *hard brake* is a deceleration: a \
         main-lane driver braking at b_hard or harder because of the ego (harder than it would \
         have without the ego, or braked by the safety layer). Rates in %, with Wilson 95 % \
         intervals";
    if paper {
        let _ = writeln!(
            md,
            "{definitions}; the paper's figures (Table II, its hard brakes: our close \
             approaches) beside ours.\n"
        );
    } else {
        let _ = writeln!(
            md,
            "{definitions}. **Not the paper's scenario**: it differs at {}; the paper's \
             figures are left out, as they were measured on another scenario.\n",
            s.paper_scenario_differences.join(", ")
        );
    }
    if !s.strategy_setting_differences.is_empty() {
        let _ = writeln!(
            md,
            "Strategy settings changed from the defaults: {}.\n",
            s.strategy_setting_differences.join(", ")
        );
    }
    let _ = writeln!(
        md,
        "## Close approaches{}, and hard brakes\n",
        if paper { " (the paper's Table II)" } else { "" }
    );
    let mut header = String::from("| Driving strategy |");
    let mut rule = String::from("|---|");
    for &c in &cs {
        if paper {
            let _ = write!(
                header,
                " close approach c_T = {} (ours) | c_T = {} (paper) |",
                fmt_c(c),
                fmt_c(c)
            );
            rule.push_str("---:|---:|");
        } else {
            let _ = write!(header, " close approach c_T = {} |", fmt_c(c));
            rule.push_str("---:|");
        }
        let _ = write!(header, " hard brake c_T = {} |", fmt_c(c));
        rule.push_str("---:|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for &name in &order {
        let mut row = format!("| {} |", paper_label(name));
        for &c in &cs {
            let g = find(name, c);
            let ours = g.map_or("–".to_string(), |g| {
                fmt_rate(g.close_approach_rate, g.close_approach_ci95, g.trials)
            });
            if paper {
                let p =
                    paper_rate(name, c).map_or("not in paper".to_string(), |p| format!("{p:.1}"));
                let _ = write!(row, " {ours} | {p} |");
            } else {
                let _ = write!(row, " {ours} |");
            }
            let hard = g.map_or("–".to_string(), |g| {
                fmt_rate(g.hard_brake_rate, g.hard_brake_ci95, g.trials)
            });
            let _ = write!(row, " {hard} |");
        }
        let _ = writeln!(md, "{row}");
    }

    if !s.failures.is_empty() {
        let _ = writeln!(md, "\n## Failed trials\n");
        let _ = writeln!(
            md,
            "Trials whose last attempt failed, left out of every figure (numbers in the \
             reasons replaced by N; `failed.csv` has each message):\n"
        );
        for f in &s.failures {
            let reasons: Vec<String> = f
                .reasons
                .iter()
                .map(|r| {
                    format!(
                        "{} × `{}` (e.g. trial #{})",
                        r.trials, r.reason, r.example_trial
                    )
                })
                .collect();
            let _ = writeln!(
                md,
                "- {} at c_T = {}: {} failed: {}",
                f.name,
                fmt_c(f.c_true),
                f.trials,
                reasons.join("; ")
            );
        }
    }

    let _ = writeln!(md, "\n## Safety\n");
    let _ = writeln!(
        md,
        "Counts with their rate in % and Wilson 95 % interval; quartiles as median [q25, q75]. \
         Min TTC in s: the minimum time-to-collision of the ego in the main lane, with the \
         vehicle directly behind or ahead of it, from when it first shares the lane (on an \
         acceleration lane: its lane change) to the end of the trial (∞: nobody closed on it \
         there); TTC ∞ counts those trials, TTC < {TTC_CRITICAL} s the critical ones. A failed \
         merge: the ego stood at the end of its acceleration lane.\n"
    );
    let _ = writeln!(
        md,
        "| Strategy | c_T | trials | close approaches | hard brakes | collisions | failed merges | min TTC (s) | TTC < {TTC_CRITICAL} s | TTC ∞ |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for g in &s.strategies {
        let n = g.trials;
        let _ = writeln!(
            md,
            "| {} | {} | {n} | {} | {} | {} | {} | {} | {} | {} |",
            g.name,
            fmt_c(g.c_true),
            fmt_count(g.close_approaches, g.close_approach_ci95, n),
            fmt_count(g.hard_brakes, g.hard_brake_ci95, n),
            fmt_count(g.collisions, g.collision_ci95, n),
            g.failed_merges,
            fmt_q(&g.min_ttc),
            fmt_count(g.min_ttc_critical, g.min_ttc_critical_ci95, n),
            g.min_ttc_infinite,
        );
    }

    let warned: Vec<String> = s
        .strategies
        .iter()
        .filter(|g| g.world_warnings > 0)
        .map(|g| {
            format!(
                "{} at c_T = {}: {} warnings in {} of {} trials",
                g.name,
                fmt_c(g.c_true),
                g.world_warnings,
                g.trials_with_warnings,
                g.trials
            )
        })
        .collect();
    if !warned.is_empty() {
        let _ = writeln!(
            md,
            "\nThe world's simulator warned (the messages, per trial, are in warnings.csv): {}.",
            warned.join("; ")
        );
    }

    let _ = writeln!(md, "\n## Efficiency and cost\n");
    let _ = writeln!(
        md,
        "Time to merge (the ego at the merge point) in s over trials that merged, and time of \
         the lane change (a world with an acceleration lane), each as its mean with a 95 % \
         interval and its quartiles; return = discounted return, mean ± standard error; ĉ \
         error = mean |final estimate - true c|; plan ms = median of per-trial median planning \
         time per step, and 99th percentile of per-trial maxima.\n"
    );
    let _ = writeln!(
        md,
        "| Strategy | c_T | time to merge (s) | quartiles | not merged | lane change (s) | quartiles | return | ĉ error | plan ms median | plan ms p99 |"
    );
    let _ = writeln!(
        md,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for g in &s.strategies {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} ± {} | {} | {:.2} | {:.2} |",
            g.name,
            fmt_c(g.c_true),
            fmt_mean(g.time_to_merge_mean, g.time_to_merge_se),
            g.time_to_merge.as_ref().map_or("–".into(), fmt_q),
            g.not_merged,
            fmt_mean(g.lane_change_mean, g.lane_change_se),
            g.lane_change.as_ref().map_or("–".into(), fmt_q),
            g.mean_return,
            g.return_se.map_or("–".into(), |x| format!("{x:.2}")),
            g.final_c_mean_abs_error
                .map_or("–".into(), |x| format!("{x:.3}")),
            g.plan_ms_median,
            g.plan_ms_p99,
        );
    }

    if let Some(reference) = s.paired.first().map(|p| p.a) {
        let _ = writeln!(
            md,
            "\n## Each strategy against {reference}, trial by trial\n"
        );
        let _ = writeln!(
            md,
            "Strategy B against {reference} on the trials both ran (same trial id and seed: the \
             same situation), per true c, B - {reference}: close approaches and hard brakes in \
             percentage points with Newcombe's 95 % interval for paired proportions; return, \
             time to merge (both merged) and min TTC (both finite) as the mean paired \
             difference with its 95 % t interval and the pairs used. An interval that excludes \
             0 is a difference these trials show.\n"
        );
        let _ = writeln!(
            md,
            "| B | c_T | paired trials | close approaches B - {reference} (points) | hard brakes B - {reference} (points) | return | time to merge (s) | min TTC (s) |"
        );
        let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|");
        for p in &s.paired {
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} | {} | {} |",
                p.b,
                fmt_c(p.c_true),
                p.pairs,
                fmt_points(&p.close_approaches),
                fmt_points(&p.hard_brakes),
                fmt_paired(&p.discounted_return, 2),
                fmt_paired(&p.time_to_merge, 3),
                fmt_paired(&p.min_ttc, 3),
            );
        }
    }

    md.push_str(&render_cells(&s.switching));

    let _ = writeln!(md, "\n## The paper's claims, checked\n");
    let _ = writeln!(
        md,
        "The paper's hard brakes are our close approaches: its claims are judged on those. \
         {DECISION_RULE}\n"
    );
    for line in claim_notes(s) {
        let _ = writeln!(md, "- {line}");
    }
    if paper {
        let _ = writeln!(
            md,
            "\n## Where our figures differ from the paper's, and why\n"
        );
        for line in cell_notes(s) {
            let _ = writeln!(md, "- {line}");
        }
        let _ = writeln!(
            md,
            "\nStructural reasons for differences in level (not in ordering): our world is a \
             simplified simulator, not the Applied Intuition engine the paper used (driver \
             parameters, sensor noise, actuator lag and initial conditions are our choices, see \
             docs/model.md section 2); the paper's hard brake is our close approach (ego and \
             trailing car closer than d_safety between centres, or the layer firing), which need \
             not match the paper's detector; and the paper reports no intervals, so a paper figure outside \
             our 95 % interval is a real difference only if their sample was like ours."
        );
    }
    md
}

/// Per cell of the paper's Table II: whether the paper's rate lies inside our 95 % interval
/// ("**Differs**" lines, then one "Consistent" line). Only meaningful on the paper's
/// scenario; [`render_markdown`] shows them only there.
pub fn cell_notes(s: &Summary) -> Vec<String> {
    let find = |name: StrategyName, c: f64| s.group(name, c);
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut notes = Vec::new();
    let mut inside = Vec::new();
    for &(name, _, _) in &PAPER_TABLE_II {
        for c in [1.0, 0.0] {
            let (Some(g), Some(p)) = (find(name, c), paper_rate(name, c)) else {
                continue;
            };
            let ci = g.close_approach_ci95;
            let (lo, hi) = (100.0 * ci[0], 100.0 * ci[1]);
            if p >= lo - 1e-9 && p <= hi + 1e-9 {
                inside.push(format!("{name} at c_T = {}", fmt_c(c)));
            } else {
                notes.push(format!(
                    "**Differs**: {name} at c_T = {}: ours {} [{:.1}, {:.1}], paper {p:.1} % \
                     ({} the paper's).",
                    fmt_c(c),
                    pct(g.close_approach_rate),
                    lo,
                    hi,
                    if 100.0 * g.close_approach_rate > p {
                        "above"
                    } else {
                        "below"
                    }
                ));
            }
        }
    }
    if !inside.is_empty() {
        notes.push(format!(
            "Consistent with the paper (its rate inside our 95 % interval): {}.",
            inside.join(", ")
        ));
    }
    notes
}

/// The paper's qualitative claims checked one by one on the data, each with its
/// [`Verdict`] under [`DECISION_RULE`].
pub fn claim_notes(s: &Summary) -> Vec<String> {
    let find = |name: StrategyName, c: f64| s.group(name, c);
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut notes = Vec::new();
    let diff = |a: &StrategySummary, b: &StrategySummary| {
        newcombe_difference(
            a.close_approaches,
            a.trials,
            b.close_approaches,
            b.trials,
            Z95,
        )
    };
    let fmt_diff = |(lo, hi): (f64, f64)| {
        format!(
            "difference 95 % interval [{:.1}, {:.1}] points",
            100.0 * lo,
            100.0 * hi
        )
    };
    if let (Some(f1), Some(f0)) = (
        find(StrategyName::Fixed1, 0.0),
        find(StrategyName::Fixed0, 0.0),
    ) {
        let d = diff(f1, f0);
        notes.push(format!(
            "Claim \"assuming cooperation is unsafe against a non-cooperative driver\" (fixed1 \
             brakes hard more often than fixed0 at c_T = 0): {} ({} vs {}, {}).",
            Verdict::above_zero(d, RATE_MARGIN).as_str(),
            pct(f1.close_approach_rate),
            pct(f0.close_approach_rate),
            fmt_diff(d)
        ));
    }
    if let Some(sidm) = find(StrategyName::Sidm, 0.0) {
        let ci = (sidm.close_approach_ci95[0], sidm.close_approach_ci95[1]);
        notes.push(format!(
            "Claim \"SIDM brakes hard in (nearly) every trial against a non-cooperative \
             driver\" (rate at least {}): {} (SIDM {}, Wilson 95 % interval [{}, {}]).",
            pct(NEARLY_EVERY),
            Verdict::at_least(ci, NEARLY_EVERY).as_str(),
            pct(sidm.close_approach_rate),
            pct(ci.0),
            pct(ci.1)
        ));
    }
    if let (Some(l), Some(f0)) = (
        find(StrategyName::Learned, 0.0),
        find(StrategyName::Fixed0, 0.0),
    ) {
        let d = diff(l, f0);
        notes.push(format!(
            "Claim \"learned is as safe as fixed0 against a non-cooperative driver\" \
             (learned's hard-brake rate at most {:.0} points above fixed0's): {} ({} vs {}, {}).",
            100.0 * RATE_MARGIN,
            Verdict::at_most(d, RATE_MARGIN).as_str(),
            pct(l.close_approach_rate),
            pct(f0.close_approach_rate),
            fmt_diff(d)
        ));
    }
    if let (Some(l), Some(f1)) = (
        find(StrategyName::Learned, 1.0),
        find(StrategyName::Fixed1, 1.0),
    ) && let (Some(ml), Some(mf)) = (l.time_to_merge_mean, f1.time_to_merge_mean)
    {
        let d = ml - mf;
        let interval = match (l.time_to_merge_se, f1.time_to_merge_se) {
            (Some(a), Some(b)) => {
                let half = Z95 * (a * a + b * b).sqrt();
                (d - half, d + half)
            }
            // Fewer than two merged trials on a side: no interval, nothing decided.
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        notes.push(format!(
            "Claim \"learned is as efficient as fixed1 with a cooperative driver\" (learned's \
             mean time to merge at most {TIME_MARGIN} s above fixed1's): {} ({:.2} s vs {:.2} \
             s, difference 95 % interval [{:.2}, {:.2}] s).",
            Verdict::at_most(interval, TIME_MARGIN).as_str(),
            ml,
            mf,
            interval.0,
            interval.1
        ));
    }
    if let Some(o0) = find(StrategyName::Oracle, 0.0) {
        // Oracle is the upper bound if no strategy brakes hard less often: for each other
        // strategy, oracle's excess over it is at most the margin.
        let others: Vec<(&StrategySummary, Verdict)> = s
            .strategies
            .iter()
            .filter(|g| g.c_true == 0.0 && g.name != StrategyName::Oracle)
            .map(|g| (g, Verdict::at_most(diff(o0, g), RATE_MARGIN)))
            .collect();
        let fails: Vec<String> = others
            .iter()
            .filter(|(_, v)| *v == Verdict::DoesNotHold)
            .map(|(g, _)| g.name.to_string())
            .collect();
        let open: Vec<String> = others
            .iter()
            .filter(|(_, v)| *v == Verdict::Inconclusive)
            .map(|(g, _)| g.name.to_string())
            .collect();
        let verdict = if !fails.is_empty() {
            Verdict::DoesNotHold
        } else if !open.is_empty() {
            Verdict::Inconclusive
        } else {
            Verdict::Holds
        };
        let detail = if !fails.is_empty() {
            format!(
                " ({} brake hard less often by more than the margin)",
                fails.join(", ")
            )
        } else if !open.is_empty() {
            format!(" (undecided against {})", open.join(", "))
        } else {
            String::new()
        };
        notes.push(format!(
            "Check \"oracle is the upper bound\" (at c_T = 0 oracle's hard-brake rate at most \
             {:.0} points above every other strategy's): {}{detail}.",
            100.0 * RATE_MARGIN,
            verdict.as_str()
        ));
    }
    // Against the oracle that knows c and the driver's parameters: two point checks (an
    // interval that reaches 0, a ratio within 2 %), so they hold or not; no inconclusive
    // outcome.
    let full = StrategyName::OracleFull;
    let learned = StrategyName::Learned;
    let verdict = |ok: bool| {
        if ok {
            Verdict::Holds.as_str()
        } else {
            Verdict::DoesNotHold.as_str()
        }
    };
    if let (Some(l), Some(o)) = (find(learned, 0.0), find(full, 0.0)) {
        let d = diff(l, o);
        let ok = d.0 <= 0.0 && (l.close_approach_rate <= 0.05 || o.close_approach_rate > 0.05);
        notes.push(format!(
            "Check \"learned is as safe as oracle_full against a non-cooperative driver\" (the \
             difference's 95 % interval reaches 0 or below, and learned's rate is at most 5 % \
             unless oracle_full's is above): {} ({} vs {}, {}).",
            verdict(ok),
            pct(l.close_approach_rate),
            pct(o.close_approach_rate),
            fmt_diff(d)
        ));
    }
    if let (Some(l), Some(o)) = (find(learned, 1.0), find(full, 1.0))
        && let (Some(tl), Some(to)) = (l.time_to_merge, o.time_to_merge)
    {
        let ratio = tl.median / to.median;
        notes.push(format!(
            "Check \"learned is as efficient as oracle_full with a cooperative driver\" \
             (learned's median time to merge within 2 % of oracle_full's): {} ({} s vs {} s, \
             {:+.1} %).",
            verdict((ratio - 1.0).abs() <= 0.02),
            fmt_s(tl.median),
            fmt_s(to.median),
            100.0 * (ratio - 1.0)
        ));
    }
    if notes.is_empty() {
        notes.push("No strategy of the paper's claims is present in the data.".into());
    }
    notes
}

/// [`claim_notes`] followed by [`cell_notes`].
pub fn comparison_notes(s: &Summary) -> Vec<String> {
    let mut notes = claim_notes(s);
    notes.extend(cell_notes(s));
    notes
}
