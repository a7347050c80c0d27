//! A driver who changes its mind (`world.cooperation_switch`), measured: the merge metrics on
//! either side of the switch, each strategy against `learned` and against the oracle of c(t)
//! on the trials both ran ([`switch_cells`], in `summary.md`), and how the estimate behaves
//! while nothing switches: false alarms per minute of driving and the Brier score
//! ([`estimate_quality`], in `mergeplan estimation`).
//!
//! Which side of the switch an event is on is decided by its first occurrence: a trial whose
//! T first braked hard before the switch counts as a hard brake before it, whatever came
//! later. The c after the switch is the other regime of the trial (`driver_coop` when it
//! switched once); trials that switched more than once (mode "markov") have no single "after"
//! and are left out of the split, counted in `multiple`.

use crate::paired::{PairedDifference, PairedRateDifference, pair_trials};
use crate::record::{EstimatePoint, StrategyName, TrialRecord};
use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};
use std::collections::BTreeMap;
use traffic::metrics::{Z95, wilson_interval};

/// `k` of `n` trials with their Wilson 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Count {
    /// Trials with the event.
    pub k: u64,
    /// Trials.
    pub n: u64,
    /// Wilson 95 % interval of `k / n`.
    pub ci95: [f64; 2],
}

impl Count {
    fn of(k: u64, n: u64) -> Self {
        let (lo, hi) = wilson_interval(k, n, Z95);
        Count {
            k,
            n,
            ci95: [lo, hi],
        }
    }
}

/// One strategy against a reference on the trials both ran, after the switch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchPair {
    /// The reference (`learned` or `oracle`).
    pub reference: StrategyName,
    /// Hard brakes after the switch, this strategy minus the reference.
    pub hard_brakes_after: PairedRateDifference,
    /// Close approaches after the switch, this strategy minus the reference.
    pub close_approaches_after: PairedRateDifference,
    /// Time to merge, s, this strategy minus the reference (pairs where both merged).
    pub time_to_merge: Option<PairedDifference>,
}

/// One (strategy, c before the switch) cell of a study with switching drivers.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SwitchCell {
    /// The strategy.
    pub strategy: StrategyName,
    /// T's c at the start.
    pub from: f64,
    /// T's c after its first switch (the other regime).
    pub to: f64,
    /// Trials in the cell.
    pub trials: u64,
    /// Of them, trials in which T switched (a trial can end before its switch came).
    pub switched: u64,
    /// Of them, trials that switched more than once (left out of the split below).
    pub multiple: u64,
    /// Trials whose T first braked hard before its switch.
    pub hard_brakes_before: Count,
    /// Trials whose T first braked hard after its switch (all trials of the cell: one that
    /// never switched has no "after").
    pub hard_brakes_after: Count,
    /// Trials with a first close approach after the switch.
    pub close_approaches_after: Count,
    /// Trials in which the ego merged after the switch.
    pub merged_after: Count,
    /// Against `learned` and against `oracle`, where present and not this strategy.
    pub against: Vec<SwitchPair>,
}

/// The c after `r`'s first switch, the trial's regime after it: `driver_coop` after one
/// switch, and `None` for a trial without exactly one (no single "after").
pub fn after_one_switch(r: &TrialRecord) -> Option<f64> {
    (r.switch_time.is_some() && r.switches <= 1)
        .then_some(r.driver_coop)
        .flatten()
}

/// The midpoint between a trial's two regimes: its c and the c after its switch (where it
/// switched once), else the other end of [0, 1] (the default `1 - c`).
///
/// ```
/// use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
/// use mergeplan::switching::regime_midpoint;
/// let r = TrialRecord::new(&TrialSpec { strategy: StrategyName::Learned, c_true: 1.0, trial_id: 0, seed: 0 });
/// assert_eq!(regime_midpoint(&r), 0.5);
/// let r = TrialRecord { switch_time: Some(3.0), switches: 1, driver_coop: Some(0.4), ..r };
/// assert_eq!(regime_midpoint(&r), 0.7);
/// ```
pub fn regime_midpoint(r: &TrialRecord) -> f64 {
    0.5 * (r.c_true + after_one_switch(r).unwrap_or(1.0 - r.c_true))
}

fn after(time: Option<f64>, r: &TrialRecord) -> bool {
    match (time, r.switch_time) {
        (Some(t), Some(at)) if after_one_switch(r).is_some() => t >= at,
        _ => false,
    }
}

fn hard_brake_after(r: &TrialRecord) -> bool {
    r.hard_brake && after(r.hard_brake_time, r)
}

fn close_approach_after(r: &TrialRecord) -> bool {
    r.close_approach && after(r.close_approach_time, r)
}

fn merged_after(r: &TrialRecord) -> bool {
    after(r.time_to_merge, r)
}

/// The switch cells of a study, strategies in `order` (others after), c descending; empty
/// when no trial switched.
///
/// ```
/// use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
/// use mergeplan::switching::switch_cells;
/// let rec = |s, id, brake_at: Option<f64>| TrialRecord {
///     switch_time: Some(5.0),
///     switches: 1,
///     driver_coop: Some(0.0),
///     hard_brake: brake_at.is_some(),
///     hard_brake_time: brake_at,
///     ..TrialRecord::new(&TrialSpec { strategy: s, c_true: 1.0, trial_id: id, seed: id })
/// };
/// let (l, o) = (StrategyName::Learned, StrategyName::Oracle);
/// let records = [rec(l, 0, Some(6.0)), rec(l, 1, Some(4.0)), rec(o, 0, None), rec(o, 1, None)];
/// let cells = switch_cells(&records, &[l, o]);
/// assert_eq!((cells[0].hard_brakes_after.k, cells[0].hard_brakes_before.k), (1, 1));
/// // The oracle against learned: one hard brake after the switch fewer in two pairs.
/// assert_eq!(cells[1].against[0].hard_brakes_after.difference, -0.5);
/// ```
pub fn switch_cells(records: &[TrialRecord], order: &[StrategyName]) -> Vec<SwitchCell> {
    if !records.iter().any(|r| r.switch_time.is_some()) {
        return Vec::new();
    }
    let rank = |s: StrategyName| order.iter().position(|x| *x == s).unwrap_or(order.len());
    let mut cells: BTreeMap<(usize, StrategyName, std::cmp::Reverse<u64>), Vec<&TrialRecord>> =
        BTreeMap::new();
    for r in records {
        // c in [0, 1]: the bits of a non-negative float order as the numbers.
        let key = std::cmp::Reverse((r.c_true + 0.0).to_bits());
        cells
            .entry((rank(r.strategy), r.strategy, key))
            .or_default()
            .push(r);
    }
    let of = |s: StrategyName, c: f64| -> Vec<&TrialRecord> {
        records
            .iter()
            .filter(|r| r.strategy == s && r.c_true == c)
            .collect()
    };
    cells
        .iter()
        .map(|(&(_, strategy, _), rs)| {
            let from = rs[0].c_true;
            let count = |f: fn(&TrialRecord) -> bool| {
                Count::of(rs.iter().filter(|r| f(r)).count() as u64, rs.len() as u64)
            };
            let to = rs
                .iter()
                .find_map(|r| after_one_switch(r))
                .unwrap_or(1.0 - from);
            let against = [StrategyName::Learned, StrategyName::Oracle]
                .into_iter()
                .filter(|&reference| reference != strategy)
                .filter_map(|reference| {
                    let pairs = pair_trials(&of(reference, from), rs);
                    (!pairs.is_empty()).then(|| {
                        let ttm: Vec<(f64, f64)> = pairs
                            .iter()
                            .map(|(a, b)| {
                                let t = |r: &TrialRecord| r.time_to_merge.unwrap_or(f64::NAN);
                                (t(a), t(b))
                            })
                            .collect();
                        SwitchPair {
                            reference,
                            hard_brakes_after: PairedRateDifference::of(&pairs, hard_brake_after),
                            close_approaches_after: PairedRateDifference::of(
                                &pairs,
                                close_approach_after,
                            ),
                            time_to_merge: PairedDifference::of(&ttm),
                        }
                    })
                })
                .collect();
            SwitchCell {
                strategy,
                from,
                to,
                trials: rs.len() as u64,
                switched: rs.iter().filter(|r| r.switch_time.is_some()).count() as u64,
                multiple: rs.iter().filter(|r| r.switches > 1).count() as u64,
                hard_brakes_before: count(|r| {
                    r.hard_brake
                        && match (r.hard_brake_time, r.switch_time) {
                            (Some(t), Some(at)) => t < at,
                            (Some(_), None) => true,
                            _ => false,
                        }
                }),
                hard_brakes_after: count(hard_brake_after),
                close_approaches_after: count(close_approach_after),
                merged_after: count(merged_after),
                against,
            }
        })
        .collect()
}

/// A rate of events over an exposure with its exact (Garwood) 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct EventRate {
    /// Events counted.
    pub events: u64,
    /// Exposure, minutes.
    pub minutes: f64,
    /// Events per minute.
    pub per_minute: f64,
    /// Garwood's exact Poisson 95 % interval, per minute. Crossings cluster within trials,
    /// so it is a lower bound on the uncertainty when they do.
    pub ci95: [f64; 2],
}

impl EventRate {
    /// `events` in `minutes` of exposure.
    ///
    /// ```
    /// use mergeplan::switching::EventRate;
    /// // Garwood's interval for 0 events: [0, 3.689] per unit (chi-square 0.975 quantile of
    /// // 2 degrees of freedom, halved).
    /// let r = EventRate::of(0, 1.0);
    /// assert!(r.ci95[0] == 0.0 && (r.ci95[1] - 3.6889).abs() < 1e-4);
    /// // 10 events: [4.795, 18.390] (the published table's values).
    /// let r = EventRate::of(10, 1.0);
    /// assert!((r.ci95[0] - 4.7954).abs() < 1e-3 && (r.ci95[1] - 18.390).abs() < 1e-3);
    /// ```
    pub fn of(events: u64, minutes: f64) -> Self {
        let quantile = |p: f64, df: f64| {
            ChiSquared::new(df)
                .map(|d| d.inverse_cdf(p))
                .unwrap_or(f64::NAN)
        };
        let k = events as f64;
        let lo = if events == 0 {
            0.0
        } else {
            quantile(0.025, 2.0 * k) / 2.0
        };
        let hi = quantile(0.975, 2.0 * k + 2.0) / 2.0;
        EventRate {
            events,
            minutes,
            per_minute: k / minutes,
            ci95: [lo / minutes, hi / minutes],
        }
    }
}

/// A mean over trials with its Student-t 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TrialMean {
    /// Trials.
    pub n: u64,
    /// Mean of the per-trial values.
    pub mean: f64,
    /// Student-t 95 % interval (`None` for a single trial).
    pub ci95: Option<[f64; 2]>,
}

impl TrialMean {
    fn of(values: &[f64]) -> Option<Self> {
        let d = PairedDifference::of(&values.iter().map(|&v| (0.0, v)).collect::<Vec<_>>())?;
        Some(TrialMean {
            n: d.pairs,
            mean: d.mean_difference,
            ci95: d.ci95,
        })
    }
}

/// How the estimate of one strategy behaves around switches and without them.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EstimateQuality {
    /// False alarms: steps at which the posterior mean crossed the midpoint between the two
    /// regimes away from T's c while T had not switched, over the driving before any switch
    /// (the whole trial without one; the first estimate's step, where the prior's mean is
    /// the midpoint, is no crossing).
    pub false_alarms: EventRate,
    /// The false alarms of an estimate that had been confident of T's c: its 90 % band lay
    /// wholly on T's side of the midpoint at some step before the crossing. The prior's mean
    /// is the midpoint, so an estimate that has not yet learned anything crosses it on noise;
    /// these are the crossings that undo something learned.
    pub confident_false_alarms: EventRate,
    /// Trials that contributed driving to `false_alarms`.
    pub no_switch_trials: u64,
    /// Brier score of the posterior mean as the forecast of "T cooperates now" (c(t) above
    /// the midpoint), per trial averaged over its steps before the switch (all steps
    /// without one), then over trials.
    pub brier_before: Option<TrialMean>,
    /// The same over the steps after the switch (trials that switched once).
    pub brier_after: Option<TrialMean>,
}

/// The estimate quality of one strategy's trials: `traces` by trial id (each time-ordered),
/// the records by trial id, `planner_dt` the time each estimate stands for, `midpoint` the
/// midpoint between the regimes of a trial ([`regime_midpoint`]).
///
/// ```
/// use mergeplan::record::{EstimatePoint, StrategyName, TrialRecord, TrialSpec};
/// use mergeplan::switching::{estimate_quality, regime_midpoint};
/// use std::collections::BTreeMap;
/// let p = |time, mean| EstimatePoint { time, mean, q05: 0.0, q95: 1.0, driver: None };
/// let r = TrialRecord::new(&TrialSpec { strategy: StrategyName::Learned, c_true: 1.0, trial_id: 0, seed: 0 });
/// // Right side, wrong side (a false alarm), right side again: one alarm in 4 steps of 0.2 s.
/// let traces = BTreeMap::from([(0, vec![p(0.0, 0.5), p(0.2, 0.7), p(0.4, 0.4), p(0.6, 0.8)])]);
/// let q = estimate_quality(&traces, &BTreeMap::from([(0, &r)]), 0.2, regime_midpoint);
/// assert_eq!(q.false_alarms.events, 1);
/// assert!((q.false_alarms.minutes - 0.8 / 60.0).abs() < 1e-12);
/// let brier = (0.25 + 0.09 + 0.36 + 0.04) / 4.0;
/// assert!((q.brier_before.unwrap().mean - brier).abs() < 1e-12);
/// ```
pub fn estimate_quality(
    traces: &BTreeMap<u64, Vec<EstimatePoint>>,
    records: &BTreeMap<u64, &TrialRecord>,
    planner_dt: f64,
    midpoint: impl Fn(&TrialRecord) -> f64,
) -> EstimateQuality {
    let (mut alarms, mut confident_alarms, mut steps, mut no_switch_trials) = (0u64, 0, 0u64, 0u64);
    let (mut brier_before, mut brier_after) = (Vec::new(), Vec::new());
    for (id, pts) in traces {
        let Some(r) = records.get(id) else { continue };
        let mid = midpoint(r);
        let at = r.switch_time.unwrap_or(f64::INFINITY);
        let before: Vec<&EstimatePoint> = pts.iter().filter(|p| p.time < at).collect();
        if !before.is_empty() {
            no_switch_trials += 1;
            steps += before.len() as u64;
            let coop = r.c_true > mid;
            // +1 on T's side, -1 on the other, 0 on the midpoint (no side).
            let side = |m: f64| {
                if m == mid {
                    0
                } else if (m > mid) == coop {
                    1
                } else {
                    -1
                }
            };
            // The 90 % band wholly on T's side.
            let sure = |p: &EstimatePoint| if coop { p.q05 > mid } else { p.q95 < mid };
            let (mut last, mut confident) = (0, false);
            for p in &before {
                let s = side(p.mean);
                if s == -1 && last == 1 {
                    alarms += 1;
                    confident_alarms += u64::from(confident);
                }
                if s != 0 {
                    last = s;
                }
                confident |= sure(p);
            }
        }
        let brier = |ps: &[&EstimatePoint], c: f64| {
            let y = if c > mid { 1.0 } else { 0.0 };
            ps.iter().map(|p| (p.mean - y).powi(2)).sum::<f64>() / ps.len() as f64
        };
        if !before.is_empty() {
            brier_before.push(brier(&before, r.c_true));
        }
        if let Some(c_after) = after_one_switch(r) {
            let later: Vec<&EstimatePoint> = pts.iter().filter(|p| p.time >= at).collect();
            if !later.is_empty() {
                brier_after.push(brier(&later, c_after));
            }
        }
    }
    let minutes = steps as f64 * planner_dt / 60.0;
    EstimateQuality {
        false_alarms: EventRate::of(alarms, minutes),
        confident_false_alarms: EventRate::of(confident_alarms, minutes),
        no_switch_trials,
        brier_before: TrialMean::of(&brier_before),
        brier_after: TrialMean::of(&brier_after),
    }
}

fn fmt_count(c: &Count) -> String {
    if c.n == 0 {
        return "–".into();
    }
    format!(
        "{:.1} [{:.1}, {:.1}] ({}/{})",
        100.0 * c.k as f64 / c.n as f64,
        100.0 * c.ci95[0],
        100.0 * c.ci95[1],
        c.k,
        c.n
    )
}

/// The switch cells as a Markdown section of `summary.md`; empty without cells.
pub fn render_cells(cells: &[SwitchCell]) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    if cells.is_empty() {
        return md;
    }
    let _ = writeln!(md, "\n## Drivers who change their mind\n");
    let _ = writeln!(
        md,
        "T's cooperation switched during the trial (`world.cooperation_switch`): c_T above is its \
         c at the start, `from -> to` below its first switch. An event counts on the side of \
         the switch where it first came; trials that switched more than once are on neither \
         side. Rates in % with Wilson 95 % intervals over all trials of the cell.\n"
    );
    let _ = writeln!(
        md,
        "| strategy | c_T | switched | hard brakes before | hard brakes after | close approaches after | merged after |"
    );
    let _ = writeln!(md, "|---|---|---:|---:|---:|---:|---:|");
    for c in cells {
        let _ = writeln!(
            md,
            "| {} | {} -> {} | {}/{}{} | {} | {} | {} | {} |",
            c.strategy,
            c.from,
            c.to,
            c.switched,
            c.trials,
            if c.multiple > 0 {
                format!(" ({} more than once)", c.multiple)
            } else {
                String::new()
            },
            fmt_count(&c.hard_brakes_before),
            fmt_count(&c.hard_brakes_after),
            fmt_count(&c.close_approaches_after),
            fmt_count(&c.merged_after),
        );
    }
    if cells.iter().any(|c| !c.against.is_empty()) {
        let _ = writeln!(
            md,
            "\nEach strategy B against learned and against the oracle of c(t), on the trials \
             both ran, B - reference: events after the switch in percentage points with \
             Newcombe's 95 % interval for paired proportions, time to merge as the mean paired \
             difference with its t interval.\n"
        );
        let _ = writeln!(
            md,
            "| B | c_T | reference | pairs | hard brakes after (points) | close approaches after (points) | time to merge (s) |"
        );
        let _ = writeln!(md, "|---|---|---|---:|---:|---:|---:|");
        for c in cells {
            for p in &c.against {
                let _ = writeln!(
                    md,
                    "| {} | {} -> {} | {} | {} | {} | {} | {} |",
                    c.strategy,
                    c.from,
                    c.to,
                    p.reference,
                    p.hard_brakes_after.pairs,
                    crate::paired::fmt_points(&p.hard_brakes_after),
                    crate::paired::fmt_points(&p.close_approaches_after),
                    crate::paired::fmt_paired(&p.time_to_merge, 3),
                );
            }
        }
    }
    md
}

/// The estimate quality as Markdown lines for `mergeplan estimation`.
pub fn render_quality(q: &EstimateQuality) -> String {
    use std::fmt::Write;
    let mut md = String::new();
    let f = &q.false_alarms;
    let _ = writeln!(
        md,
        "False alarms (the estimate crossing the midpoint away from T's c before any switch): \
         {} in {:.2} min of driving over {} trials, {:.3} per minute [{:.3}, {:.3}] \
         (Garwood 95 %), one per {:.1} min.",
        f.events,
        f.minutes,
        q.no_switch_trials,
        f.per_minute,
        f.ci95[0],
        f.ci95[1],
        if f.events == 0 {
            f64::INFINITY
        } else {
            f.minutes / f.events as f64
        }
    );
    let g = &q.confident_false_alarms;
    let _ = writeln!(
        md,
        "\nOf them, crossings of an estimate that had been confident of T's c (its 90 % band \
         wholly on T's side before): {}, {:.3} per minute [{:.3}, {:.3}].",
        g.events, g.per_minute, g.ci95[0], g.ci95[1]
    );
    let brier = |m: &Option<TrialMean>| match m {
        None => "–".to_string(),
        Some(m) => match m.ci95 {
            Some([lo, hi]) => format!("{:.4} [{lo:.4}, {hi:.4}] (n = {})", m.mean, m.n),
            None => format!("{:.4} (n = {})", m.mean, m.n),
        },
    };
    let _ = writeln!(
        md,
        "\nBrier score of the posterior mean as the forecast that T cooperates now (0 is \
         perfect, 0.25 a constant 0.5), mean over trials with its t interval: before the \
         switch (or without one) {}; after the switch {}.",
        brier(&q.brier_before),
        brier(&q.brier_after)
    );
    md
}

/// The Kaplan-Meier estimate of the time to an event some of whose times are right-censored
/// (a trial that ended before its estimate detected the switch), with the log-log
/// (exponential Greenwood) 95 % band of the survival function.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KaplanMeier {
    /// The distinct times at which an event came, ascending.
    pub times: Vec<f64>,
    /// The share still without the event just after each time.
    pub survival: Vec<f64>,
    /// Lower end of its 95 % band.
    pub lower: Vec<f64>,
    /// Upper end of its 95 % band.
    pub upper: Vec<f64>,
}

impl KaplanMeier {
    /// The estimate from `(time, event)` pairs: `event` false for a time at which the
    /// observation stopped without the event. At a tie the events come first.
    ///
    /// ```
    /// use mergeplan::switching::KaplanMeier;
    /// // Events at 1, 2, 4, a censoring at 3: S = 3/4 after 1, 1/2 after 2, 0 after 4.
    /// let km = KaplanMeier::of(&[(1.0, true), (2.0, true), (3.0, false), (4.0, true)]);
    /// assert_eq!(km.times, [1.0, 2.0, 4.0]);
    /// assert_eq!(km.survival, [0.75, 0.5, 0.0]);
    /// assert_eq!(km.median(), Some(2.0));
    /// ```
    pub fn of(observations: &[(f64, bool)]) -> Self {
        let mut obs: Vec<(f64, bool)> = observations
            .iter()
            .copied()
            .filter(|(t, _)| t.is_finite())
            .collect();
        // Events before censorings at the same time.
        obs.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)));
        let mut km = KaplanMeier {
            times: Vec::new(),
            survival: Vec::new(),
            lower: Vec::new(),
            upper: Vec::new(),
        };
        let (mut at_risk, mut s, mut greenwood) = (obs.len() as f64, 1.0f64, 0.0f64);
        let mut i = 0;
        while i < obs.len() {
            let t = obs[i].0;
            let same = obs[i..].iter().take_while(|o| o.0 == t).count();
            let events = obs[i..i + same].iter().filter(|o| o.1).count() as f64;
            if events > 0.0 {
                s *= 1.0 - events / at_risk;
                if at_risk > events {
                    greenwood += events / (at_risk * (at_risk - events));
                }
                // log-log band: S^exp(+-z se), se of log(-log S) = sqrt(greenwood) / |log S|.
                let (lo, hi) = if s > 0.0 && s < 1.0 {
                    let se = greenwood.sqrt() / s.ln().abs();
                    (s.powf((Z95 * se).exp()), s.powf((-Z95 * se).exp()))
                } else {
                    (s, s)
                };
                km.times.push(t);
                km.survival.push(s);
                km.lower.push(lo);
                km.upper.push(hi);
            }
            at_risk -= same as f64;
            i += same;
        }
        km
    }

    fn first_at_or_below_half(&self, curve: &[f64]) -> Option<f64> {
        self.times
            .iter()
            .zip(curve)
            .find(|(_, s)| **s <= 0.5)
            .map(|(t, _)| *t)
    }

    /// The median time: the first time the survival is at or below one half; `None` when it
    /// never is (most observations ended without the event).
    pub fn median(&self) -> Option<f64> {
        self.first_at_or_below_half(&self.survival)
    }

    /// The 95 % interval of the median: where the lower and the upper end of the band first
    /// reach one half (`None` for an end that never does: unbounded above).
    pub fn median_ci95(&self) -> [Option<f64>; 2] {
        [
            self.first_at_or_below_half(&self.lower),
            self.first_at_or_below_half(&self.upper),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::TrialSpec;

    fn rec(strategy: StrategyName, id: u64, c: f64) -> TrialRecord {
        TrialRecord::new(&TrialSpec {
            strategy,
            c_true: c,
            trial_id: id,
            seed: id,
        })
    }

    #[test]
    fn events_fall_on_the_side_of_the_switch_they_first_came_on() {
        let s = StrategyName::Learned;
        let switched = |id, event: Option<f64>, merge: Option<f64>| TrialRecord {
            switch_time: Some(2.0),
            switches: 1,
            driver_coop: Some(0.0),
            hard_brake: event.is_some(),
            hard_brake_time: event,
            close_approach: event.is_some(),
            close_approach_time: event,
            time_to_merge: merge,
            ..rec(s, id, 1.0)
        };
        let twice = TrialRecord {
            switches: 2,
            driver_coop: Some(1.0),
            ..switched(4, Some(3.0), Some(3.0))
        };
        let never = rec(s, 5, 1.0);
        let records = [
            switched(0, Some(2.0), Some(1.5)),
            switched(1, Some(1.9), Some(2.5)),
            switched(2, None, Some(2.0)),
            switched(3, Some(2.6), None),
            twice,
            never,
        ];
        let c = &switch_cells(&records, &[s])[0];
        assert_eq!((c.trials, c.switched, c.multiple), (6, 5, 1));
        assert_eq!((c.from, c.to), (1.0, 0.0));
        // At the switch counts as after it; the twice-switched trial is on neither side.
        assert_eq!(c.hard_brakes_after.k, 2);
        assert_eq!(c.close_approaches_after.k, 2);
        assert_eq!(c.hard_brakes_before.k, 1);
        assert_eq!(c.merged_after.k, 2);
        assert_eq!(c.hard_brakes_after.n, 6);
        assert!(c.against.is_empty());
        // No switch anywhere: no section.
        assert!(switch_cells(&[rec(s, 0, 1.0)], &[s]).is_empty());
    }

    #[test]
    fn false_alarms_need_the_right_side_first_and_stop_at_the_switch() {
        let p = |time, mean| EstimatePoint {
            time,
            mean,
            q05: 0.0,
            q95: 1.0,
            driver: None,
        };
        // c = 0: wrong side at first (not an alarm), right, midpoint (no side), wrong (an
        // alarm), right, wrong at the switch and after (not counted: T has switched).
        let r = TrialRecord {
            switch_time: Some(1.2),
            switches: 1,
            driver_coop: Some(1.0),
            ..rec(StrategyName::Learned, 0, 0.0)
        };
        let pts = vec![
            p(0.0, 0.6),
            p(0.2, 0.3),
            p(0.4, 0.5),
            p(0.6, 0.55),
            p(0.8, 0.2),
            p(1.0, 0.1),
            p(1.2, 0.7),
            p(1.4, 0.9),
        ];
        let traces = BTreeMap::from([(0, pts)]);
        let q = estimate_quality(&traces, &BTreeMap::from([(0, &r)]), 0.2, regime_midpoint);
        assert_eq!(q.false_alarms.events, 1);
        // Its bands span [0, 1]: never confident.
        assert_eq!(q.confident_false_alarms.events, 0);
        assert!((q.false_alarms.minutes - 6.0 * 0.2 / 60.0).abs() < 1e-12);
        assert_eq!(q.no_switch_trials, 1);
        // Before: truth 0; after: truth 1.
        let before = [0.6f64, 0.3, 0.5, 0.55, 0.2, 0.1]
            .iter()
            .map(|m| m * m)
            .sum::<f64>()
            / 6.0;
        let after = ((0.3f64).powi(2) + (0.1f64).powi(2)) / 2.0;
        assert!((q.brier_before.unwrap().mean - before).abs() < 1e-12);
        assert!((q.brier_after.unwrap().mean - after).abs() < 1e-12);
    }

    #[test]
    fn a_confident_false_alarm_needs_the_band_on_t_side_first() {
        let p = |time, mean, q05, q95| EstimatePoint {
            time,
            mean,
            q05,
            q95,
            driver: None,
        };
        let r = rec(StrategyName::Learned, 0, 1.0);
        // c = 1: unsure crossing at 0.4 s, then a band above 0.5 at 0.8 s, then a crossing.
        let pts = vec![
            p(0.0, 0.5, 0.05, 0.95),
            p(0.2, 0.52, 0.1, 0.95),
            p(0.4, 0.48, 0.1, 0.9),
            p(0.6, 0.7, 0.3, 0.95),
            p(0.8, 0.8, 0.6, 0.95),
            p(1.0, 0.45, 0.1, 0.8),
        ];
        let traces = BTreeMap::from([(0, pts)]);
        let q = estimate_quality(&traces, &BTreeMap::from([(0, &r)]), 0.2, regime_midpoint);
        assert_eq!(q.false_alarms.events, 2);
        assert_eq!(q.confident_false_alarms.events, 1);
    }

    /// Against lifelines 0.30.3 (`KaplanMeierFitter().fit(T, E)`, its default log-log band)
    /// on the same 15 observations, run side by side once: survival, band and median.
    #[test]
    fn kaplan_meier_matches_lifelines() {
        let t = [
            0.2, 0.4, 0.4, 0.6, 0.8, 0.8, 1.0, 1.2, 1.4, 1.4, 1.6, 2.0, 2.2, 2.6, 3.0,
        ];
        let e = [1, 1, 0, 1, 1, 1, 0, 1, 0, 1, 1, 0, 1, 0, 1];
        let obs: Vec<(f64, bool)> = t.iter().zip(e).map(|(&t, e)| (t, e == 1)).collect();
        let km = KaplanMeier::of(&obs);
        assert_eq!(km.times, [0.2, 0.4, 0.6, 0.8, 1.2, 1.4, 1.6, 2.2, 3.0]);
        let want = [
            (0.93333333, 0.61264124, 0.99033224),
            (0.86666667, 0.56391201, 0.9648845),
            (0.79444444, 0.4879052, 0.92887009),
            (0.65, 0.35127109, 0.83746189),
            (0.56875, 0.27728942, 0.78015151),
            (0.4875, 0.21183545, 0.71705009),
            (0.39, 0.13633294, 0.64085804),
            (0.26, 0.05108146, 0.54330267),
            (0.0, 0.0, 0.0),
        ];
        for (k, (s, lo, hi)) in want.into_iter().enumerate() {
            assert!((km.survival[k] - s).abs() < 1e-7, "S at {k}");
            assert!(
                (km.lower[k] - lo).abs() < 1e-6,
                "lower at {k}: {}",
                km.lower[k]
            );
            assert!(
                (km.upper[k] - hi).abs() < 1e-6,
                "upper at {k}: {}",
                km.upper[k]
            );
        }
        assert_eq!(km.median(), Some(1.4));
        assert_eq!(km.median_ci95(), [Some(0.6), Some(3.0)]);
        // Mostly censored: no median, the band's upper end never reaches a half.
        let few = KaplanMeier::of(&[(1.0, true), (2.0, false), (3.0, false)]);
        assert_eq!(few.median(), None);
        assert_eq!(few.median_ci95()[1], None);
    }

    #[test]
    fn garwood_interval_covers_the_poisson_mean_at_its_level() {
        // Exact coverage of a Poisson mean of 4 over the counts 0..40, summed by hand from
        // the probability mass: Garwood's interval is conservative, so at least 95 %.
        let mu = 4.0f64;
        let mut coverage = 0.0;
        let mut pmf = (-mu).exp();
        for k in 0..40u64 {
            if k > 0 {
                pmf *= mu / k as f64;
            }
            let r = EventRate::of(k, 1.0);
            if r.ci95[0] <= mu && mu <= r.ci95[1] {
                coverage += pmf;
            }
        }
        assert!((0.95..0.995).contains(&coverage), "{coverage}");
    }
}
