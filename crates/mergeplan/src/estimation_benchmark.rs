//! The estimation benchmark: how well one strategy's estimates (its `estimates.csv` rows)
//! tell cooperative from non-cooperative drivers and how close its learned driver parameters
//! come to the truth, at fixed times and when the ego reaches the merge point
//! ([`evaluate`], rendered by [`render_markdown`]; `mergeplan estimation DIR`). A pure
//! function of the trial records and the estimation rows.
//!
//! Per instant ("at t" = the last estimate at or before t, in trials whose trace reaches t;
//! "at merge" = the last estimate at or before the trial's time to merge, or its last
//! estimate when the ego never reached the merge point; in a world with an acceleration
//! lane also "at lane change" = the last estimate at or before the ego's lane change onto
//! the main lane, in trials that made it):
//!
//! - the AUC between the estimates of c of the cooperative (true c > 1/2) and the
//!   non-cooperative (true c < 1/2) trials: the Mann-Whitney probability that a cooperative
//!   trial's estimate is above a non-cooperative one's, ties counting one half, with Hanley
//!   and McNeil's (1982) 95 % interval (clipped to [0, 1]; it collapses to a point at AUC 1);
//! - the two groups' median estimates;
//! - the coverage of the true c by the 90 % band (`q05 <= c <= q95`) over all trials, with
//!   its Wilson 95 % interval;
//! - per learned driver parameter (where the row has both an estimate and the truth): the
//!   mean error `mean - truth` and the mean absolute and relative absolute error, each with
//!   a normal 95 % interval of the mean, and the band's coverage of the truth.
//!
//! ```
//! use mergeplan::estimation_benchmark::{auc, auc_interval};
//! // 3 x 2 pairs: (0.9 > 0.2), (0.9 > 0.5), (0.5 = 0.5) counts 1/2, (0.4 > 0.2), (0.4 < 0.5).
//! let a = auc(&[0.9, 0.5, 0.4], &[0.2, 0.5]);
//! assert!((a - 4.5 / 6.0).abs() < 1e-12);
//! let (lo, hi) = auc_interval(1.0, 10, 10);
//! assert_eq!((lo, hi), (1.0, 1.0));
//! ```

use crate::record::{DRIVER_PARAM_NAMES, EstimatePoint, EstimateRow, StrategyName, TrialRecord};
use crate::summary::{Quartiles, Z95, wilson_interval};
use crate::switching::{
    EstimateQuality, KaplanMeier, after_one_switch, estimate_quality, regime_midpoint,
    render_quality,
};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Slack for comparing an estimate's time with a requested time (planner steps are 0.2 s).
const TIME_EPS: f64 = 1e-9;

/// The Mann-Whitney AUC: the probability that an element of `pos` exceeds one of `neg`,
/// ties counting one half. NaN when either is empty.
pub fn auc(pos: &[f64], neg: &[f64]) -> f64 {
    if pos.is_empty() || neg.is_empty() {
        return f64::NAN;
    }
    let mut s = 0.0;
    for &p in pos {
        for &n in neg {
            s += if p > n {
                1.0
            } else if p == n {
                0.5
            } else {
                0.0
            };
        }
    }
    s / (pos.len() * neg.len()) as f64
}

/// Hanley and McNeil's (1982) 95 % interval of an AUC `a` from `n_pos` and `n_neg`
/// observations: `a +- 1.96 se`, `se^2 = (a (1 - a) + (n_pos - 1) (Q1 - a^2) + (n_neg - 1)
/// (Q2 - a^2)) / (n_pos n_neg)`, `Q1 = a / (2 - a)`, `Q2 = 2 a^2 / (1 + a)`, clipped to
/// [0, 1].
pub fn auc_interval(a: f64, n_pos: usize, n_neg: usize) -> (f64, f64) {
    if n_pos == 0 || n_neg == 0 || a.is_nan() {
        return (f64::NAN, f64::NAN);
    }
    let (n1, n2) = (n_pos as f64, n_neg as f64);
    let q1 = a / (2.0 - a);
    let q2 = 2.0 * a * a / (1.0 + a);
    let var = (a * (1.0 - a) + (n1 - 1.0) * (q1 - a * a) + (n2 - 1.0) * (q2 - a * a)) / (n1 * n2);
    let se = var.max(0.0).sqrt();
    ((a - Z95 * se).max(0.0), (a + Z95 * se).min(1.0))
}

/// Mean of `xs` and the half-width of its normal 95 % interval (`1.96 s / sqrt(n)`, NaN for
/// fewer than two values).
pub fn mean_ci(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    if xs.len() < 2 {
        return (m, f64::NAN);
    }
    let var = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, Z95 * (var / n).sqrt())
}

/// A mean with the half-width of its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MeanCi {
    /// The mean.
    pub mean: f64,
    /// Half-width of the 95 % interval.
    pub half: f64,
}

impl MeanCi {
    fn of(xs: &[f64]) -> Self {
        let (mean, half) = mean_ci(xs);
        MeanCi { mean, half }
    }
}

/// A count with its Wilson 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Rate {
    /// Successes.
    pub k: u64,
    /// Trials.
    pub n: u64,
    /// Wilson 95 % interval of `k / n`.
    pub ci95: [f64; 2],
}

impl Rate {
    fn of(k: u64, n: u64) -> Self {
        let (lo, hi) = wilson_interval(k, n, Z95);
        Rate {
            k,
            n,
            ci95: [lo, hi],
        }
    }

    /// `k / n` (NaN for `n = 0`).
    pub fn value(&self) -> f64 {
        self.k as f64 / self.n as f64
    }
}

/// The figures of one learned driver parameter at one instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParamFigures {
    /// The parameter's name ([`DRIVER_PARAM_NAMES`]).
    pub name: &'static str,
    /// Trials with an estimate and a known truth.
    pub n: usize,
    /// Mean of `estimate - truth`.
    pub error: MeanCi,
    /// Mean of `|estimate - truth|`.
    pub abs_error: MeanCi,
    /// Mean of `|estimate - truth| / truth`.
    pub rel_abs_error: MeanCi,
    /// The 90 % band's coverage of the truth.
    pub coverage: Rate,
}

/// The figures at one instant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InstantFigures {
    /// `t = 2.0 s` or `merge`.
    pub when: String,
    /// Cooperative trials (true c > 1/2) with an estimate at this instant.
    pub n_coop: usize,
    /// Non-cooperative trials (true c < 1/2).
    pub n_non: usize,
    /// AUC of the estimate of c between the two groups.
    pub auc: f64,
    /// Hanley-McNeil 95 % interval of the AUC.
    pub auc_ci95: [f64; 2],
    /// Median estimate of the cooperative trials.
    pub median_coop: f64,
    /// Median estimate of the non-cooperative trials.
    pub median_non: f64,
    /// The 90 % band's coverage of the true c, over all trials with an estimate.
    pub coverage: Rate,
    /// The learned driver parameters.
    pub params: Vec<ParamFigures>,
}

/// How fast the estimate followed drivers who changed their mind, for one direction of the
/// switch (`world.cooperation_switch`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchFigures {
    /// The c before the switch.
    pub from: f64,
    /// The c after the switch.
    pub to: f64,
    /// Trials that switched this way (with an estimation trace).
    pub trials: usize,
    /// Of those, trials whose estimate was past the midpoint already at the switch (it had
    /// not learned the old c; no delay).
    pub already_past: usize,
    /// Of those, trials whose posterior mean crossed the midpoint toward the new c after the
    /// switch, before the trial ended ([`Detection::After`]).
    pub detected: usize,
    /// Their detection delays, s, as quartiles.
    pub delay: Option<Quartiles>,
    /// A distribution-free 95 % interval of the median delay ([`median_interval`]); `None`
    /// under 6 detections.
    pub median_ci95: Option<[f64; 2]>,
    /// The median delay over every trial on the old side at the switch, those never
    /// detected censored at their last estimate (Kaplan-Meier); `None`: half or more were
    /// never detected.
    pub km_median: Option<f64>,
    /// Its 95 % interval (log-log band); an end `None` is unbounded above.
    pub km_median_ci95: [Option<f64>; 2],
    /// `None`: every trial of the direction; `Some(b)`: only those whose driver's behaviour
    /// changed with the switch (`b`) or not, by the world's run without it
    /// (`behaviour_changed` of `trials.csv`).
    pub behaviour_changed: Option<bool>,
    /// Of the trials whose ground truth says, those whose behaviour changed (the row of every
    /// trial only; `None` where no trial says).
    pub changed: Option<Rate>,
}

/// How the estimate met a switch from `from` to `to`: the first estimate at or after the
/// switch on the old side of the midpoint `(from + to) / 2`, then a crossing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Detection {
    /// The posterior mean crossed the midpoint toward `to` this long after the switch, s.
    After(f64),
    /// It was already past the midpoint at the switch (it had not learned the old c): no
    /// delay to measure.
    AlreadyPast,
    /// It never crossed before the trial ended (or the trace ended at the switch).
    Never,
}

/// The detection of a switch at `switch_time` from `from` to `to` in a time-ordered trace.
///
/// ```
/// use mergeplan::estimation_benchmark::{detection_delay, Detection};
/// use mergeplan::record::EstimatePoint;
/// let p = |time, mean| EstimatePoint { time, mean, q05: 0.0, q95: 1.0, driver: None };
/// let trace = [p(0.0, 0.9), p(0.2, 0.8), p(0.4, 0.6), p(0.6, 0.45), p(0.8, 0.2)];
/// assert_eq!(detection_delay(&trace, 0.2, 1.0, 0.0), Detection::After(0.6 - 0.2));
/// // Toward 1 the estimate was past 0.5 already at the switch.
/// assert_eq!(detection_delay(&trace, 0.2, 0.0, 1.0), Detection::AlreadyPast);
/// assert_eq!(detection_delay(&trace[..3], 0.2, 1.0, 0.0), Detection::Never);
/// ```
pub fn detection_delay(trace: &[EstimatePoint], switch_time: f64, from: f64, to: f64) -> Detection {
    let mid = 0.5 * (from + to);
    let past = |p: &EstimatePoint| {
        if to > from {
            p.mean > mid
        } else {
            p.mean < mid
        }
    };
    let mut after = trace.iter().filter(|p| p.time + TIME_EPS >= switch_time);
    match after.next() {
        None => Detection::Never,
        Some(first) if past(first) => Detection::AlreadyPast,
        Some(_) => after
            .find(|p| past(p))
            .map_or(Detection::Never, |p| Detection::After(p.time - switch_time)),
    }
}

/// A distribution-free 95 % interval of the median of `sorted` (ascending): the order
/// statistics at ranks `n/2 -+ 1.96 sqrt(n)/2` (rounded outward, 1-based, the normal
/// approximation of the binomial(n, 1/2) ranks); `None` under 6 values.
pub fn median_interval(sorted: &[f64]) -> Option<[f64; 2]> {
    let n = sorted.len();
    if n < 6 {
        return None;
    }
    let half = Z95 * (n as f64).sqrt() / 2.0;
    let lo = ((n as f64 / 2.0 - half).floor() as usize).max(1);
    let hi = ((1.0 + n as f64 / 2.0 + half).ceil() as usize).min(n);
    Some([sorted[lo - 1], sorted[hi - 1]])
}

fn switch_figures(
    traces: &BTreeMap<u64, Vec<EstimatePoint>>,
    trials: &BTreeMap<u64, &TrialRecord>,
) -> Vec<SwitchFigures> {
    // (trials, already past, delays, censoring times, behaviour changed: known, yes) per
    // (from, to), for all trials and apart by the ground truth of a change where it is known
    type Tally = (usize, usize, Vec<f64>, Vec<f64>, u64, u64);
    let mut by_direction: BTreeMap<(u64, u64, Option<bool>), Tally> = BTreeMap::new();
    for (id, pts) in traces {
        let r = trials[id];
        // A trial that switched more than once has no single delay.
        let (Some(at), Some(to)) = (r.switch_time, after_one_switch(r)) else {
            continue;
        };
        let detection = detection_delay(pts, at, r.c_true, to);
        let groups = std::iter::once(None).chain(r.behaviour_changed.map(Some));
        for group in groups {
            let e = by_direction
                .entry((r.c_true.to_bits(), to.to_bits(), group))
                .or_default();
            e.0 += 1;
            match detection {
                Detection::After(d) => e.2.push(d),
                Detection::AlreadyPast => e.1 += 1,
                Detection::Never => e.3.push(pts.last().map_or(0.0, |p| (p.time - at).max(0.0))),
            }
            if let Some(b) = r.behaviour_changed {
                e.4 += 1;
                e.5 += u64::from(b);
            }
        }
    }
    by_direction
        .into_iter()
        .map(
            |((from, to, group), (trials, already_past, mut delays, censored, known, yes))| {
                delays.sort_by(f64::total_cmp);
                let observed: Vec<(f64, bool)> = delays
                    .iter()
                    .map(|&d| (d, true))
                    .chain(censored.iter().map(|&c| (c, false)))
                    .collect();
                let km = KaplanMeier::of(&observed);
                SwitchFigures {
                    from: f64::from_bits(from),
                    to: f64::from_bits(to),
                    trials,
                    already_past,
                    detected: delays.len(),
                    delay: Quartiles::of(&delays),
                    median_ci95: median_interval(&delays),
                    km_median: km.median(),
                    km_median_ci95: km.median_ci95(),
                    behaviour_changed: group,
                    changed: (group.is_none() && known > 0).then(|| Rate::of(yes, known)),
                }
            },
        )
        .collect()
}

/// The benchmark of one strategy of an experiment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimationReport {
    /// The strategy evaluated.
    pub strategy: StrategyName,
    /// Trials with an estimation trace.
    pub trials: usize,
    /// Of those, trials whose ego never reached the merge point ("at merge" is their last
    /// estimate).
    pub not_merged: usize,
    /// One entry per requested time, then `merge`.
    pub instants: Vec<InstantFigures>,
    /// Per direction of a switch of the driver's cooperation, where trials switched.
    pub switches: Vec<SwitchFigures>,
    /// False alarms before any switch and the Brier score ([`crate::switching`]).
    pub quality: EstimateQuality,
}

fn median(xs: &[f64]) -> f64 {
    Quartiles::of(xs).map_or(f64::NAN, |q| q.median)
}

/// The last point at or before `t` of a time-ordered trace.
fn at_time(points: &[EstimatePoint], t: f64) -> Option<&EstimatePoint> {
    points.iter().rev().find(|p| p.time <= t + TIME_EPS)
}

fn instant(when: String, picked: &[(f64, EstimatePoint)]) -> InstantFigures {
    let coop: Vec<f64> = picked
        .iter()
        .filter(|(c, _)| *c > 0.5)
        .map(|(_, p)| p.mean)
        .collect();
    let non: Vec<f64> = picked
        .iter()
        .filter(|(c, _)| *c < 0.5)
        .map(|(_, p)| p.mean)
        .collect();
    let a = auc(&coop, &non);
    let (lo, hi) = auc_interval(a, coop.len(), non.len());
    let covered = picked
        .iter()
        .filter(|(c, p)| p.q05 <= *c && *c <= p.q95)
        .count() as u64;
    let mut params = Vec::new();
    for (i, name) in DRIVER_PARAM_NAMES.iter().enumerate() {
        let (mut err, mut abs, mut rel, mut cov) = (Vec::new(), Vec::new(), Vec::new(), 0u64);
        for (_, p) in picked {
            let Some(d) = p.driver else { continue };
            let (m, truth) = (d.mean[i], d.truth[i]);
            if !m.is_finite() || !truth.is_finite() {
                continue;
            }
            err.push(m - truth);
            abs.push((m - truth).abs());
            rel.push((m - truth).abs() / truth.abs());
            cov += u64::from(d.q05[i] <= truth && truth <= d.q95[i]);
        }
        if !err.is_empty() {
            params.push(ParamFigures {
                name,
                n: err.len(),
                error: MeanCi::of(&err),
                abs_error: MeanCi::of(&abs),
                rel_abs_error: MeanCi::of(&rel),
                coverage: Rate::of(cov, err.len() as u64),
            });
        }
    }
    InstantFigures {
        when,
        n_coop: coop.len(),
        n_non: non.len(),
        auc: a,
        auc_ci95: [lo, hi],
        median_coop: median(&coop),
        median_non: median(&non),
        coverage: Rate::of(covered, picked.len() as u64),
        params,
    }
}

/// Why a strategy's estimation cannot be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimationError {
    /// The strategy has no trial in the records.
    #[error("strategy {strategy} is not in this run; its strategies: {present}")]
    NotInRun {
        /// The strategy asked for.
        strategy: StrategyName,
        /// The strategies that are, comma-separated.
        present: String,
    },
    /// The strategy ran but wrote no estimates (only `learned` estimates c).
    #[error(
        "strategy {strategy} has no estimates in this run (only learned estimates the \
         cooperation level); strategies with estimates: {with}"
    )]
    NoEstimates {
        /// The strategy asked for.
        strategy: StrategyName,
        /// The strategies with estimates, comma-separated (`none` when none).
        with: String,
    },
}

/// The strategies of `xs` in their order, once each, comma-separated (`none` when empty).
fn names(xs: impl Iterator<Item = StrategyName>) -> String {
    let mut seen: Vec<StrategyName> = Vec::new();
    for s in xs {
        if !seen.contains(&s) {
            seen.push(s);
        }
    }
    seen.sort();
    if seen.is_empty() {
        return "none".into();
    }
    seen.iter()
        .map(|s| s.to_string())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The figures of `picked` (trial, (true c, estimate)) at `when`, and, where the world knows
/// whether T gave way in each trial (SUMO's no-ego replay), the same split by what behaviour
/// can show: the cooperative drivers that gave way against the non-cooperative ones (a
/// cooperative driver that never gave way drove as a non-cooperative one does).
fn instants_at(
    out: &mut Vec<InstantFigures>,
    when: &str,
    picked: &[(u64, (f64, EstimatePoint))],
    trials: &BTreeMap<u64, &TrialRecord>,
) {
    let all: Vec<(f64, EstimatePoint)> = picked.iter().map(|(_, p)| *p).collect();
    out.push(instant(when.to_string(), &all));
    if trials.values().any(|r| r.gave_way.is_some()) {
        let shown: Vec<(f64, EstimatePoint)> = picked
            .iter()
            .filter(|(id, (c, _))| *c < 0.5 || trials[id].gave_way == Some(true))
            .map(|(_, p)| *p)
            .collect();
        out.push(instant(format!("{when}, gave way vs non-coop."), &shown));
    }
}

/// The benchmark of `strategy` over `records` and their estimation `rows` at `times` (s),
/// at the merge point and (a world with an acceleration lane) at the lane change, each also
/// split by the world's ground truth where it has one (`instants_at`). Rows of other
/// strategies are ignored; a trial without a record is skipped. A strategy not in the
/// records, or without estimates, is an error.
pub fn evaluate(
    records: &[TrialRecord],
    rows: &[EstimateRow],
    strategy: StrategyName,
    times: &[f64],
) -> Result<EstimationReport, EstimationError> {
    let trials: BTreeMap<u64, &TrialRecord> = records
        .iter()
        .filter(|r| r.strategy == strategy)
        .map(|r| (r.trial_id, r))
        .collect();
    if trials.is_empty() {
        return Err(EstimationError::NotInRun {
            strategy,
            present: names(records.iter().map(|r| r.strategy)),
        });
    }
    let mut traces: BTreeMap<u64, Vec<EstimatePoint>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.strategy == strategy) {
        if trials.contains_key(&r.trial_id) {
            traces.entry(r.trial_id).or_default().push(r.point());
        }
    }
    if traces.is_empty() {
        return Err(EstimationError::NoEstimates {
            strategy,
            with: names(rows.iter().map(|r| r.strategy)),
        });
    }
    for t in traces.values_mut() {
        t.sort_by(|a, b| a.time.total_cmp(&b.time));
    }
    let mut instants = Vec::new();
    for &t in times {
        let picked: Vec<(u64, (f64, EstimatePoint))> = traces
            .iter()
            .filter(|(_, pts)| pts.last().is_some_and(|p| p.time >= t - TIME_EPS))
            .filter_map(|(id, pts)| at_time(pts, t).map(|p| (*id, (trials[id].c_true, *p))))
            .collect();
        instants_at(&mut instants, &format!("t = {t:.1} s"), &picked, &trials);
    }
    let mut not_merged = 0;
    let picked: Vec<(u64, (f64, EstimatePoint))> = traces
        .iter()
        .filter_map(|(id, pts)| {
            let c = trials[id].c_true;
            let p = match trials[id].time_to_merge {
                Some(t) => at_time(pts, t),
                None => {
                    not_merged += 1;
                    pts.last()
                }
            };
            p.map(|p| (*id, (c, *p)))
        })
        .collect();
    instants_at(&mut instants, "merge", &picked, &trials);
    if trials.values().any(|r| r.lane_change_time.is_some()) {
        // A world with an acceleration lane: the ego joins T's lane at its lane change,
        // after the merge point; what T did while the ego drove beside it is known then.
        let picked: Vec<(u64, (f64, EstimatePoint))> = traces
            .iter()
            .filter_map(|(id, pts)| {
                let t = trials[id].lane_change_time?;
                at_time(pts, t).map(|p| (*id, (trials[id].c_true, *p)))
            })
            .collect();
        instants_at(&mut instants, "lane change", &picked, &trials);
    }
    Ok(EstimationReport {
        strategy,
        trials: traces.len(),
        not_merged,
        switches: switch_figures(&traces, &trials),
        quality: estimate_quality(&traces, &trials, step_of(&traces), regime_midpoint),
        instants,
    })
}

/// The report as Markdown: one table for c, one for the driver parameters.
pub fn render_markdown(r: &EstimationReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Estimation: {} ({} trials, {} never reached the merge point)\n",
        r.strategy, r.trials, r.not_merged
    );
    let _ = writeln!(
        s,
        "| when | n (c=1 / c=0) | AUC [95 %] | median c est. (c=1 / c=0) | 90 % band covers c [95 %] |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|");
    for i in &r.instants {
        let _ = writeln!(
            s,
            "| {} | {} / {} | {:.3} [{:.3}, {:.3}] | {:.3} / {:.3} | {:.1} % [{:.1}, {:.1}] ({}/{}) |",
            i.when,
            i.n_coop,
            i.n_non,
            i.auc,
            i.auc_ci95[0],
            i.auc_ci95[1],
            i.median_coop,
            i.median_non,
            100.0 * i.coverage.value(),
            100.0 * i.coverage.ci95[0],
            100.0 * i.coverage.ci95[1],
            i.coverage.k,
            i.coverage.n
        );
    }
    if !r.switches.is_empty() {
        let _ = writeln!(
            s,
            "\nDrivers who changed their mind: the detection delay is the time from the switch \
             to the first estimate whose posterior mean crossed the midpoint toward the new c, \
             in trials where it was on the old side at the switch (quartiles; the median's \
             distribution-free 95 % interval); already past: it was on the new side at the \
             switch (it had not learned the old c). The Kaplan-Meier median counts every trial \
             on the old side, those never detected censored at their last estimate (log-log \
             95 % interval; ∞: unbounded).\n"
        );
        let _ = writeln!(
            s,
            "| switch | trials | already past | detected | delay median [q25, q75] (s) | median 95 % | Kaplan-Meier median [95 %] (s) |"
        );
        let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|");
        for w in &r.switches {
            let delay = w.delay.as_ref().map_or("–".into(), |q| {
                format!("{:.2} [{:.2}, {:.2}]", q.median, q.q25, q.q75)
            });
            let ci = w
                .median_ci95
                .map_or("–".into(), |[lo, hi]| format!("[{lo:.2}, {hi:.2}]"));
            let group = match w.behaviour_changed {
                None => "",
                Some(true) => ", behaviour changed",
                Some(false) => ", behaviour unchanged",
            };
            let end = |x: Option<f64>| x.map_or("∞".into(), |x| format!("{x:.2}"));
            let km = match w.km_median {
                None => "not reached".to_string(),
                Some(m) => format!(
                    "{m:.2} [{}, {}]",
                    end(w.km_median_ci95[0]),
                    end(w.km_median_ci95[1])
                ),
            };
            let _ = writeln!(
                s,
                "| c {} → {}{group} | {} | {} | {} | {delay} | {ci} | {km} |",
                w.from, w.to, w.trials, w.already_past, w.detected
            );
        }
        for w in &r.switches {
            if let Some(c) = &w.changed {
                let _ = writeln!(
                    s,
                    "\nc {} → {}: the driver's behaviour changed with the switch (its speed \
                     against the same trial without it) in {} of {} trials, {:.1} % [{:.1}, \
                     {:.1}] (Wilson 95 %).",
                    w.from,
                    w.to,
                    c.k,
                    c.n,
                    100.0 * c.value(),
                    100.0 * c.ci95[0],
                    100.0 * c.ci95[1]
                );
            }
        }
    }
    if r.instants.iter().any(|i| !i.params.is_empty()) {
        let _ = writeln!(
            s,
            "\n| when | parameter | n | mean error +- 95 % | mean abs. error +- 95 % | mean rel. abs. error +- 95 % | 90 % band covers truth [95 %] |"
        );
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for i in &r.instants {
            for p in &i.params {
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {:.3} +- {:.3} | {:.3} +- {:.3} | {:.1} % +- {:.1} | {:.1} % [{:.1}, {:.1}] |",
                    i.when,
                    p.name,
                    p.n,
                    p.error.mean,
                    p.error.half,
                    p.abs_error.mean,
                    p.abs_error.half,
                    100.0 * p.rel_abs_error.mean,
                    100.0 * p.rel_abs_error.half,
                    100.0 * p.coverage.value(),
                    100.0 * p.coverage.ci95[0],
                    100.0 * p.coverage.ci95[1],
                );
            }
        }
    }
    let _ = writeln!(s);
    s.push_str(&render_quality(&r.quality));
    s
}

/// The time an estimate stands for: the median spacing of consecutive estimates (one
/// planner step), 0 without two of them.
fn step_of(traces: &BTreeMap<u64, Vec<EstimatePoint>>) -> f64 {
    let gaps: Vec<f64> = traces
        .values()
        .flat_map(|pts| pts.windows(2).map(|w| w[1].time - w[0].time))
        .collect();
    if gaps.is_empty() { 0.0 } else { median(&gaps) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{DriverPoint, TrialOutput, TrialSpec};

    /// The median's interval for n = 100 is the 40th to the 61st value (the textbook ranks
    /// at the 95 % level); n = 10 spans the 1st to the 10th; under 6 values there is none.
    #[test]
    fn median_interval_takes_the_textbook_ranks() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(median_interval(&xs), Some([40.0, 61.0]));
        assert_eq!(median_interval(&xs[..10]), Some([1.0, 10.0]));
        assert_eq!(median_interval(&xs[..5]), None);
    }

    /// Switching trials are grouped by direction and their delays measured from the switch
    /// to the first estimate past the midpoint; a trial that never gets there is counted
    /// but not detected, one already past at the switch apart, and trials without a switch
    /// are left out.
    #[test]
    fn switches_are_timed_per_direction() {
        let p = |time: f64, mean: f64| EstimatePoint {
            time,
            mean,
            q05: 0.0,
            q95: 1.0,
            driver: None,
        };
        // (trial, c before, switch time, estimates as (time, mean)): trials 0-2 switch
        // 1 -> 0 at 1.0 s and cross 0.5 at 1.4, 1.6 and never; trial 3 switches 0 -> 1 at
        // 2.0 s and crosses at 2.2; trial 5 too, but was above 0.5 already; trial 4 does not
        // switch.
        type Case<'a> = (u64, f64, Option<f64>, &'a [(f64, f64)]);
        let cases: [Case; 6] = [
            (0, 1.0, Some(1.0), &[(0.8, 0.9), (1.2, 0.7), (1.4, 0.4)]),
            (1, 1.0, Some(1.0), &[(0.8, 0.9), (1.4, 0.6), (1.6, 0.3)]),
            (2, 1.0, Some(1.0), &[(0.8, 0.9), (1.4, 0.8)]),
            (3, 0.0, Some(2.0), &[(1.8, 0.1), (2.0, 0.2), (2.2, 0.7)]),
            (4, 1.0, None, &[(0.8, 0.9), (1.4, 0.2)]),
            (5, 0.0, Some(2.0), &[(1.8, 0.6), (2.2, 0.7)]),
        ];
        let (mut records, mut rows) = (Vec::new(), Vec::new());
        for (id, c, at, pts) in cases {
            let sp = TrialSpec {
                strategy: StrategyName::Learned,
                c_true: c,
                trial_id: id,
                seed: id,
            };
            let record = TrialRecord {
                switch_time: at,
                driver_coop: Some(if at.is_some() { 1.0 - c } else { c }),
                time_to_merge: Some(7.0),
                ..TrialRecord::new(&sp)
            };
            let out = TrialOutput {
                record: record.clone(),
                estimates: pts.iter().map(|&(t, m)| p(t, m)).collect(),
                warnings: Vec::new(),
            };
            rows.extend(out.estimate_rows());
            records.push(record);
        }
        let r = evaluate(&records, &rows, StrategyName::Learned, &[1.0]).unwrap();
        assert_eq!(r.switches.len(), 2);
        let down = r.switches.iter().find(|w| w.from == 1.0).unwrap();
        assert_eq!(
            (down.to, down.trials, down.already_past, down.detected),
            (0.0, 3, 0, 2)
        );
        let q = down.delay.as_ref().unwrap();
        assert!((q.median - 0.5).abs() < 1e-12, "{q:?}"); // delays 0.4 and 0.6
        // Kaplan-Meier over the three, the third censored: S = 2/3 after 0.4 s, then at most
        // 1/3 after 0.6 s.
        assert!((down.km_median.unwrap() - 0.6).abs() < 1e-12, "{down:?}");
        let up = r.switches.iter().find(|w| w.from == 0.0).unwrap();
        assert_eq!((up.trials, up.already_past, up.detected), (2, 1, 1));
        assert!((up.delay.as_ref().unwrap().median - 0.2).abs() < 1e-12);
        let md = render_markdown(&r);
        assert!(
            md.contains("| c 1 → 0 | 3 | 0 | 2 | 0.50 [0.45, 0.55] | – |"),
            "{md}"
        );
        assert!(r.switches.iter().all(|w| w.behaviour_changed.is_none()));
        assert!(!md.contains("behaviour"), "{md}");

        // With the world's ground truth of a change (trials 0 and 1 changed, 2 did not; trial
        // 3's is unknown): the rows apart, and the share of changes among the known.
        for (r, b) in records
            .iter_mut()
            .zip([Some(true), Some(true), Some(false)])
        {
            r.behaviour_changed = b;
        }
        let r = evaluate(&records, &rows, StrategyName::Learned, &[1.0]).unwrap();
        let down: Vec<_> = r.switches.iter().filter(|w| w.from == 1.0).collect();
        let row = |d: &SwitchFigures| (d.behaviour_changed, d.trials, d.detected);
        assert_eq!(
            down.iter().map(|d| row(d)).collect::<Vec<_>>(),
            [(None, 3, 2), (Some(false), 1, 0), (Some(true), 2, 2)]
        );
        let changed = down[0].changed.unwrap();
        assert_eq!((changed.k, changed.n), (2, 3));
        assert!(down[1].changed.is_none() && down[2].changed.is_none());
        let up = r.switches.iter().find(|w| w.from == 0.0).unwrap();
        assert!(up.changed.is_none());
        let md = render_markdown(&r);
        for line in [
            "| c 1 → 0, behaviour changed | 2 | 0 | 2 | 0.50 [0.45, 0.55] | – |",
            "| c 1 → 0, behaviour unchanged | 1 | 0 | 0 | – | – |",
            "in 2 of 3 trials, 66.7 % [20.8, 93.9] (Wilson 95 %)",
        ] {
            assert!(md.contains(line), "{line} not in {md}");
        }
    }

    /// Hanley and McNeil's standard error by hand for A = 0.8 with 50 and 50 cases:
    /// Q1 = 0.8 / 1.2 = 0.6667, Q2 = 1.28 / 1.8 = 0.7111, se^2 = (0.16 + 49 x 0.02667 +
    /// 49 x 0.07111) / 2500 = 0.001981, se = 0.0445.
    #[test]
    fn hanley_mcneil_against_hand_calculation() {
        let a = 0.8f64;
        let (q1, q2) = (a / (2.0 - a), 2.0 * a * a / (1.0 + a));
        let hand = ((a * (1.0 - a) + 49.0 * (q1 - a * a) + 49.0 * (q2 - a * a)) / 2500.0).sqrt();
        assert!((hand - 0.0445).abs() < 1e-4, "{hand}");
        let (lo, hi) = auc_interval(a, 50, 50);
        assert!((lo - (a - 1.959_964 * hand)).abs() < 1e-5);
        assert!((hi - (a + 1.959_964 * hand)).abs() < 1e-5);
        assert!(auc(&[], &[1.0]).is_nan());
        assert_eq!(auc(&[1.0, 2.0], &[0.0]), 1.0);
        assert_eq!(auc(&[0.0], &[1.0, 2.0]), 0.0);
    }

    fn record(trial_id: u64, c: f64, ttm: Option<f64>) -> TrialRecord {
        let spec = TrialSpec {
            strategy: StrategyName::Learned,
            c_true: c,
            trial_id,
            seed: trial_id,
        };
        TrialRecord {
            time_to_merge: ttm,
            ..TrialRecord::new(&spec)
        }
    }

    /// Four trials by hand: estimates linear in time, picked at t = 1 and at merge; one
    /// cooperative trial never merges (its last estimate counts).
    #[test]
    fn picks_instants_and_counts_by_hand() {
        let mk = |id: u64, c: f64, ttm: Option<f64>, slope: f64| {
            let estimates = (0..=10)
                .map(|k| {
                    let t = 0.5 * k as f64;
                    let mean = 0.5 + slope * t;
                    let mut d = DriverPoint::default();
                    d.mean[1] = 1.5 + 0.1 * t;
                    d.q05[1] = 1.0;
                    d.q95[1] = 2.0;
                    d.truth[1] = 1.7;
                    EstimatePoint {
                        time: t,
                        mean,
                        q05: mean - 0.2,
                        q95: mean + 0.2,
                        driver: Some(d),
                    }
                })
                .collect();
            TrialOutput {
                record: record(id, c, ttm),
                estimates,
                warnings: Vec::new(),
            }
        };
        let outs = [
            // Slopes of few binary digits, so that the tie below is exact.
            mk(0, 1.0, Some(4.0), 0.125),       // at merge 1.0: covers 1
            mk(1, 1.0, None, 0.015_625),        // last (t = 5) 0.578125: does not cover
            mk(2, 0.0, Some(3.0), -0.125),      // at merge 0.125: covers 0
            mk(3, 0.0, Some(2.2), 0.039_062_5), // at t = 2.0: 0.578125: does not cover
        ];
        let records: Vec<TrialRecord> = outs.iter().map(|o| o.record.clone()).collect();
        let rows: Vec<EstimateRow> = outs.iter().flat_map(|o| o.estimate_rows()).collect();
        let r = evaluate(&records, &rows, StrategyName::Learned, &[1.0, 9.0]).unwrap();
        assert_eq!((r.trials, r.not_merged), (4, 1));
        // t = 1: coop 0.625, 0.515625; non 0.375, 0.5390625: 0.625 > both, 0.515625 > 0.375
        // only: 3/4.
        let i = &r.instants[0];
        assert_eq!((i.n_coop, i.n_non), (2, 2));
        assert!((i.auc - 0.75).abs() < 1e-12);
        assert_eq!(i.median_coop, 0.570_312_5);
        // No trace reaches t = 9.
        assert_eq!(r.instants[1].coverage.n, 0);
        let m = &r.instants[2];
        assert_eq!(m.when, "merge");
        assert_eq!((m.coverage.k, m.coverage.n), (2, 4));
        // Merge: coop 1, 0.578125; non 0.125, 0.578125: 1 > both, 0.578125 > 0.125 and a
        // tie: 3.5/4.
        assert!((m.auc - 0.875).abs() < 1e-12);
        // Headway at merge: 1.9, 2.0, 1.8, 1.7 against 1.7; all bands [1, 2] cover 1.7.
        let p = &m.params[0];
        assert_eq!((p.name, p.n), ("time_headway", 4));
        assert!((p.error.mean - 0.15).abs() < 1e-12);
        assert!((p.rel_abs_error.mean - 0.15 / 1.7).abs() < 1e-12);
        assert_eq!(p.coverage.k, 4);
        let md = render_markdown(&r);
        assert!(md.contains("| merge | 2 / 2 | 0.875"), "{md}");
        assert!(md.contains("time_headway"));
        // No lane changes recorded (the built-in road): no such instant.
        assert_eq!(r.instants.len(), 3);

        // With an acceleration lane: trial 0 changes lanes at 4.6 s (its estimate at 4.5 s,
        // 1.0625), trial 2 at 3.2 s (0.125 at 3.0 s); trials 1 and 3 never did and are left
        // out. One pair, 1.0625 > 0.125: AUC 1.
        let mut records = records;
        records[0].lane_change_time = Some(4.6);
        records[2].lane_change_time = Some(3.2);
        let r = evaluate(&records, &rows, StrategyName::Learned, &[1.0]).unwrap();
        let l = r.instants.last().unwrap();
        assert_eq!(l.when, "lane change");
        assert_eq!((l.n_coop, l.n_non), (1, 1));
        assert_eq!((l.median_coop, l.median_non), (1.0625, 0.125));
        assert_eq!(l.auc, 1.0);

        // With the world's ground truth: trial 0 gave way, trial 1 did not; every instant
        // gets its split, which leaves trial 1 (cooperative, never gave way) out. At t = 1:
        // coop 0.625 (trial 0) against non 0.375 and 0.5390625: AUC 1.
        records[0].gave_way = Some(true);
        records[1].gave_way = Some(false);
        let r = evaluate(&records, &rows, StrategyName::Learned, &[1.0]).unwrap();
        let whens: Vec<&str> = r.instants.iter().map(|i| i.when.as_str()).collect();
        assert_eq!(
            whens,
            [
                "t = 1.0 s",
                "t = 1.0 s, gave way vs non-coop.",
                "merge",
                "merge, gave way vs non-coop.",
                "lane change",
                "lane change, gave way vs non-coop.",
            ]
        );
        let split = &r.instants[1];
        assert_eq!((split.n_coop, split.n_non), (1, 2));
        assert_eq!((split.median_coop, split.auc), (0.625, 1.0));
    }

    /// A strategy that is not in the run, or ran without estimates, is refused with the
    /// strategies that could be asked for.
    #[test]
    fn strategies_without_estimates_are_refused() {
        let mut fixed = record(0, 1.0, Some(4.0));
        fixed.strategy = StrategyName::Fixed0;
        let learned = record(1, 0.0, Some(4.0));
        let row = TrialOutput {
            record: learned.clone(),
            estimates: vec![EstimatePoint {
                time: 0.0,
                mean: 0.5,
                q05: 0.1,
                q95: 0.9,
                driver: None,
            }],
            warnings: Vec::new(),
        }
        .estimate_rows();
        let records = [fixed, learned];
        let e = evaluate(&records, &row, StrategyName::Fixed0, &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "strategy fixed0 has no estimates in this run (only learned estimates the \
             cooperation level); strategies with estimates: learned"
        );
        let e = evaluate(&records, &row, StrategyName::Oracle, &[]).unwrap_err();
        assert_eq!(
            e.to_string(),
            "strategy oracle is not in this run; its strategies: learned, fixed0"
        );
        assert!(evaluate(&records, &row, StrategyName::Learned, &[]).is_ok());
    }
}
