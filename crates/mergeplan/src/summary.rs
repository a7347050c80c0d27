//! Aggregation of trial records: per (strategy, true c) the hard-brake rate with a Wilson
//! 95 % interval, collisions, quartiles of minimum TTC and of time to merge, mean return with
//! its standard error and planning-time figures ([`Summary`], the content of
//! `DIR/summary.json`), and its Markdown rendering ([`render_markdown`], `DIR/summary.md`:
//! the paper's Table II beside ours, the other metrics, and a generated account of where our
//! figures differ from the paper's). Pure functions of the records and the plan: the files
//! are read and written by [`crate::report`].
//!
//! The summary does not depend on the order of the records (they are sorted by strategy and
//! trial), so a single run, an interrupted and resumed run and merged shards give
//! byte-identical reports apart from `wall_seconds`.
//!
//! The comparison with the paper judges "clearly more often" and "as safe as" by
//! [`newcombe_difference`], the 95 % interval for the difference of two hard-brake rates
//! (overlapping Wilson intervals alone would call 10/20 and 2/20 alike).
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

use crate::plan::{ExperimentConfig, plan_trials};
use crate::record::{StrategyName, TrialKey, TrialRecord};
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
    /// Trials with a hard brake.
    pub hard_brakes: u64,
    /// hard_brakes / trials.
    pub hard_brake_rate: f64,
    /// Wilson 95 % interval of the rate.
    pub hard_brake_ci95: [f64; 2],
    /// Trials with a collision.
    pub collisions: u64,
    /// Quartiles of the minimum TTC, s (`null` entries mean +inf).
    pub min_ttc: Quartiles,
    /// Trials whose minimum TTC is infinite (never closing).
    pub min_ttc_infinite: u64,
    /// Quartiles of the time to merge over trials that merged, s.
    pub time_to_merge: Option<Quartiles>,
    /// Trials that merged.
    pub merged: u64,
    /// Trials that did not reach the merge point.
    pub not_merged: u64,
    /// Mean discounted return.
    pub mean_return: f64,
    /// Standard error of `mean_return`.
    pub return_se: Option<f64>,
    /// Mean |final estimate of c - true c| over trials with an estimate.
    pub final_c_mean_abs_error: Option<f64>,
    /// Median over trials of the per-trial median planning time, ms.
    pub plan_ms_median: f64,
    /// 99th percentile over trials of the per-trial maximum planning time, ms.
    pub plan_ms_p99: f64,
}

/// The content of `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    /// Planned trials absent from `trials.csv` (a shard, or an unfinished run).
    pub trials_missing: u64,
    /// One entry per (strategy, true c), strategies in config order, c ascending.
    pub strategies: Vec<StrategySummary>,
}

fn mean(xs: &[f64]) -> f64 {
    xs.iter().sum::<f64>() / xs.len() as f64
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

/// A key whose integer order is the total order of f64.
fn ordered_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

fn summarise_group(g: &[&TrialRecord]) -> StrategySummary {
    let n = g.len() as u64;
    let hard_brakes = g.iter().filter(|r| r.hard_brake).count() as u64;
    let (lo, hi) = wilson_interval(hard_brakes, n, Z95);
    let ttc: Vec<f64> = g.iter().map(|r| r.min_ttc).collect();
    let ttm: Vec<f64> = g.iter().filter_map(|r| r.time_to_merge).collect();
    let returns: Vec<f64> = g.iter().map(|r| r.discounted_return).collect();
    let mean_return = mean(&returns);
    let return_se = (returns.len() > 1).then(|| {
        let ss: f64 = returns.iter().map(|x| (x - mean_return).powi(2)).sum();
        (ss / (returns.len() - 1) as f64).sqrt() / (returns.len() as f64).sqrt()
    });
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
        hard_brakes,
        hard_brake_rate: hard_brakes as f64 / n as f64,
        hard_brake_ci95: [lo, hi],
        collisions: g.iter().filter(|r| r.collision).count() as u64,
        min_ttc: Quartiles::of(&ttc).expect("groups are never empty"),
        min_ttc_infinite: ttc.iter().filter(|x| x.is_infinite()).count() as u64,
        time_to_merge: Quartiles::of(&ttm),
        merged: ttm.len() as u64,
        not_merged: n - ttm.len() as u64,
        mean_return,
        return_se,
        final_c_mean_abs_error: (!c_err.is_empty()).then(|| mean(&c_err)),
        plan_ms_median: quantile_sorted(&plan_med, 0.5).unwrap_or(f64::NAN),
        plan_ms_p99: quantile_sorted(&plan_max, 0.99).unwrap_or(f64::NAN),
    }
}

/// The summary of `records` (each trial at most once) from an experiment of `exp`, whose
/// whole configuration is `config` (the parsed `config.toml`, as JSON). Trials outside the
/// plan are aggregated but do not count as present.
pub fn summarise(
    exp: &ExperimentConfig,
    config: serde_json::Value,
    records: &[TrialRecord],
    wall_seconds: f64,
) -> Summary {
    let plan = plan_trials(exp);
    let planned: HashSet<TrialKey> = plan.iter().map(|s| (s.strategy, s.trial_id)).collect();
    let present = records
        .iter()
        .filter(|r| planned.contains(&(r.strategy, r.trial_id)))
        .count() as u64;
    Summary {
        config,
        seed: exp.seed,
        wall_seconds,
        trials_planned: plan.len() as u64,
        trials_missing: plan.len() as u64 - present,
        strategies: aggregate(records, &exp.strategies),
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

/// The hard-brake cell: rate % with its 95 % interval.
fn fmt_rate(g: &StrategySummary) -> String {
    format!(
        "{:.1} [{:.1}, {:.1}] (n = {})",
        100.0 * g.hard_brake_rate,
        100.0 * g.hard_brake_ci95[0],
        100.0 * g.hard_brake_ci95[1],
        g.trials
    )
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
    let find = |name: StrategyName, c: f64| {
        s.strategies
            .iter()
            .find(|g| g.name == name && g.c_true == c)
    };
    let _ = writeln!(md, "# Merge experiment: results\n");
    let _ = writeln!(
        md,
        "Seed {}, {} of {} planned trials present{}. Hard-brake rates in %, with Wilson 95 % \
         intervals; the paper's figures (Table II) beside ours.\n",
        s.seed,
        s.trials_planned - s.trials_missing,
        s.trials_planned,
        if s.trials_missing > 0 {
            format!(
                " (**{} missing**: a shard or an unfinished run)",
                s.trials_missing
            )
        } else {
            String::new()
        }
    );
    let _ = writeln!(md, "## Hard-brake rate (the paper's Table II)\n");
    let mut header = String::from("| Driving strategy |");
    let mut rule = String::from("|---|");
    for &c in &cs {
        let _ = write!(
            header,
            " c_T = {} (ours) | c_T = {} (paper) |",
            fmt_c(c),
            fmt_c(c)
        );
        rule.push_str("---:|---:|");
    }
    let _ = writeln!(md, "{header}\n{rule}");
    for &name in &order {
        let mut row = format!("| {} |", paper_label(name));
        for &c in &cs {
            let ours = find(name, c).map_or("–".to_string(), fmt_rate);
            let paper =
                paper_rate(name, c).map_or("not in paper".to_string(), |p| format!("{p:.1}"));
            let _ = write!(row, " {ours} | {paper} |");
        }
        let _ = writeln!(md, "{row}");
    }

    let _ = writeln!(md, "\n## Other metrics\n");
    let _ = writeln!(
        md,
        "Quartiles as median [q25, q75]. Min TTC in s (∞: the cars never closed on each other); \
         time to merge in s over trials that merged; return = discounted return, mean ± standard \
         error; ĉ error = mean |final estimate - true c|; plan ms = median of per-trial median \
         planning time per step, and 99th percentile of per-trial maxima.\n"
    );
    let _ = writeln!(
        md,
        "| Strategy | c_T | trials | hard brakes | collisions | min TTC (s) | TTC ∞ | time to merge (s) | not merged | return | ĉ error | plan ms median | plan ms p99 |"
    );
    let _ = writeln!(
        md,
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    );
    for g in &s.strategies {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} ± {} | {} | {:.2} | {:.2} |",
            g.name,
            fmt_c(g.c_true),
            g.trials,
            g.hard_brakes,
            g.collisions,
            fmt_q(&g.min_ttc),
            g.min_ttc_infinite,
            g.time_to_merge.as_ref().map_or("–".into(), fmt_q),
            g.not_merged,
            g.mean_return,
            g.return_se.map_or("–".into(), |x| format!("{x:.2}")),
            g.final_c_mean_abs_error
                .map_or("–".into(), |x| format!("{x:.3}")),
            g.plan_ms_median,
            g.plan_ms_p99,
        );
    }

    let _ = writeln!(
        md,
        "\n## Where our figures differ from the paper's, and why\n"
    );
    for line in comparison_notes(s) {
        let _ = writeln!(md, "- {line}");
    }
    let _ = writeln!(
        md,
        "\nStructural reasons for differences in level (not in ordering): our world is a \
         simplified simulator, not the Applied Intuition engine the paper used (driver \
         parameters, sensor noise, actuator lag and initial conditions are our choices, see \
         docs/model.md section 2); a hard brake here is defined by our safety layer (ego and trailing \
         car closer than d_safety between centres, or the layer firing), which need not match \
         the paper's detector; and the paper reports no intervals, so a paper figure outside \
         our 95 % interval is a real difference only if their sample was like ours."
    );
    md
}

/// Generated statements comparing the data with the paper: per cell whether the paper's rate
/// lies inside our 95 % interval, then the paper's qualitative claims checked one by one.
pub fn comparison_notes(s: &Summary) -> Vec<String> {
    let find = |name: StrategyName, c: f64| {
        s.strategies
            .iter()
            .find(|g| g.name == name && g.c_true == c)
    };
    let pct = |x: f64| format!("{:.1} %", 100.0 * x);
    let mut notes = Vec::new();
    let mut inside = Vec::new();
    for &(name, _, _) in &PAPER_TABLE_II {
        for c in [1.0, 0.0] {
            let (Some(g), Some(p)) = (find(name, c), paper_rate(name, c)) else {
                continue;
            };
            let (lo, hi) = (100.0 * g.hard_brake_ci95[0], 100.0 * g.hard_brake_ci95[1]);
            if p >= lo - 1e-9 && p <= hi + 1e-9 {
                inside.push(format!("{name} at c_T = {}", fmt_c(c)));
            } else {
                notes.push(format!(
                    "**Differs**: {name} at c_T = {}: ours {} [{:.1}, {:.1}], paper {p:.1} % \
                     ({} the paper's).",
                    fmt_c(c),
                    pct(g.hard_brake_rate),
                    lo,
                    hi,
                    if 100.0 * g.hard_brake_rate > p {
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
    // The paper's qualitative story. "Clearly more" = the 95 % interval of the difference
    // of rates (Newcombe) lies above 0; "as safe as" = it contains 0.
    let diff = |a: &StrategySummary, b: &StrategySummary| {
        newcombe_difference(a.hard_brakes, a.trials, b.hard_brakes, b.trials, Z95)
    };
    let fmt_diff = |(lo, hi): (f64, f64)| {
        format!(
            "difference 95 % interval [{:.1}, {:.1}] points",
            100.0 * lo,
            100.0 * hi
        )
    };
    let verdict = |ok: bool| if ok { "holds" } else { "**does not hold**" };
    let use_ = StrategyName::Learned;
    if let (Some(f1), Some(f0)) = (
        find(StrategyName::Fixed1, 0.0),
        find(StrategyName::Fixed0, 0.0),
    ) {
        let d = diff(f1, f0);
        notes.push(format!(
            "Claim \"assuming cooperation is unsafe against a non-cooperative driver\" (fixed1 \
             brakes hard clearly more often than fixed0 at c_T = 0): {} ({} vs {}, {}).",
            verdict(d.0 > 0.0),
            pct(f1.hard_brake_rate),
            pct(f0.hard_brake_rate),
            fmt_diff(d)
        ));
    }
    if let Some(sidm) = find(StrategyName::Sidm, 0.0) {
        // The paper's SIDM brakes hard in every non-cooperative trial; "nearly every" is read
        // as: the 95 % interval's lower end is at least 90 %.
        let lo = sidm.hard_brake_ci95[0];
        notes.push(format!(
            "Claim \"SIDM brakes hard in (nearly) every trial against a non-cooperative \
             driver\" (Wilson 95 % lower bound at least 90 %): {} (SIDM {}, lower bound {}).",
            verdict(lo >= 0.9),
            pct(sidm.hard_brake_rate),
            pct(lo)
        ));
    }
    if let (Some(l), Some(f0)) = (find(use_, 0.0), find(StrategyName::Fixed0, 0.0)) {
        let d = diff(l, f0);
        notes.push(format!(
            "Claim \"learned is as safe as fixed0 against a non-cooperative driver\" (no \
             significant difference in hard-brake rate): {} ({} vs {}, {}).",
            verdict(d.0 <= 0.0 && d.1 >= 0.0),
            pct(l.hard_brake_rate),
            pct(f0.hard_brake_rate),
            fmt_diff(d)
        ));
    }
    if let (Some(l), Some(f1)) = (find(use_, 1.0), find(StrategyName::Fixed1, 1.0))
        && let (Some(tl), Some(tf)) = (l.time_to_merge, f1.time_to_merge)
    {
        let ok = tl.median >= tf.q25 && tl.median <= tf.q75;
        notes.push(format!(
            "Claim \"learned is as efficient as fixed1 with a cooperative driver\" (learned's \
             median time to merge inside fixed1's interquartile range): {} ({} s vs {} s [{} s, \
             {} s]).",
            verdict(ok),
            fmt_s(tl.median),
            fmt_s(tf.median),
            fmt_s(tf.q25),
            fmt_s(tf.q75)
        ));
    }
    if let Some(o0) = find(StrategyName::Oracle, 0.0) {
        let better: Vec<String> = s
            .strategies
            .iter()
            .filter(|g| g.c_true == 0.0 && g.name != StrategyName::Oracle && diff(o0, g).0 > 0.0)
            .map(|g| g.name.to_string())
            .collect();
        notes.push(format!(
            "Check \"oracle is the upper bound\" (no strategy brakes hard significantly less \
             often than oracle at c_T = 0): {}{}.",
            verdict(better.is_empty()),
            if better.is_empty() {
                String::new()
            } else {
                format!(" ({} do better)", better.join(", "))
            }
        ));
    }
    if notes.is_empty() {
        notes.push("No strategy of the paper's Table II is present in the data.".into());
    }
    notes
}
