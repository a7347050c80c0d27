//! Paired differences of two sets of trials that ran the same situations: trials with the same
//! trial id, seed and true c (under common random numbers, the same world draws), whether of
//! two strategies of one study ([`strategy_pairs`], in `summary.md`) or of one strategy in two
//! studies (`mergeplan compare`). A rate's difference is taken over the paired trials only,
//! with Newcombe's interval for paired proportions ([`paired_rate_difference`]); a metric's is
//! the mean of the per-pair differences with its Student-t interval ([`PairedDifference`]).
//! Pairing removes the between-situation spread that two independent samples carry, so the
//! intervals are narrower for the same number of trials.
//!
//! ```
//! use mergeplan::paired::paired_rate_difference;
//! // B braked in 6 trials A did not, A in 16 that B did not, both in 59, neither in 80.
//! let d = paired_rate_difference(59, 16, 6, 80);
//! assert!((d.difference - (-10.0 / 161.0)).abs() < 1e-12);
//! assert!((d.ci95[0] - -0.1186).abs() < 5e-5 && (d.ci95[1] - -0.0046).abs() < 5e-5);
//! ```

use crate::record::{StrategyName, TrialRecord};
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};
use std::cmp::Reverse;
use std::collections::{BTreeMap, HashMap};
use traffic::metrics::{Z95, wilson_interval};

/// The 97.5 % quantile of Student's t with `df` degrees of freedom (df >= 1).
pub fn t_quantile_975(df: f64) -> f64 {
    StudentsT::new(0.0, 1.0, df)
        .map(|t| t.inverse_cdf(0.975))
        .unwrap_or(f64::NAN)
}

/// The mean of paired differences B - A with its 95 % interval.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairedDifference {
    /// Pairs with both values finite.
    pub pairs: u64,
    /// Mean of A over those pairs.
    pub mean_a: f64,
    /// Mean of B over those pairs.
    pub mean_b: f64,
    /// Mean of B - A.
    pub mean_difference: f64,
    /// Student-t 95 % interval of the mean difference (`null` for a single pair).
    pub ci95: Option<[f64; 2]>,
}

impl PairedDifference {
    /// The paired difference of `(a, b)` values, skipping pairs with a non-finite value;
    /// `None` when no pair is left.
    pub fn of(pairs: &[(f64, f64)]) -> Option<PairedDifference> {
        let used: Vec<(f64, f64)> = pairs
            .iter()
            .copied()
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .collect();
        if used.is_empty() {
            return None;
        }
        let n = used.len() as f64;
        let mean_a = used.iter().map(|p| p.0).sum::<f64>() / n;
        let mean_b = used.iter().map(|p| p.1).sum::<f64>() / n;
        let d: Vec<f64> = used.iter().map(|(a, b)| b - a).collect();
        let mean = d.iter().sum::<f64>() / n;
        let ci95 = (used.len() > 1).then(|| {
            let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
            let half = t_quantile_975(n - 1.0) * (var / n).sqrt();
            [mean - half, mean + half]
        });
        Some(PairedDifference {
            pairs: used.len() as u64,
            mean_a,
            mean_b,
            mean_difference: mean,
            ci95,
        })
    }
}

/// The difference of two event rates B - A over the same trials, from the four cells of the
/// paired table.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PairedRateDifference {
    /// Paired trials.
    pub pairs: u64,
    /// Of them, trials with the event in A.
    pub a: u64,
    /// Of them, trials with the event in B.
    pub b: u64,
    /// Trials with the event in A and not in B.
    pub only_a: u64,
    /// Trials with the event in B and not in A.
    pub only_b: u64,
    /// Rate of B minus rate of A, (only_b - only_a) / pairs.
    pub difference: f64,
    /// Newcombe's 95 % interval for the difference of paired proportions.
    pub ci95: [f64; 2],
}

impl PairedRateDifference {
    /// The rate difference of `event` over `pairs` of (A, B) trials.
    pub fn of(pairs: &[(&TrialRecord, &TrialRecord)], event: fn(&TrialRecord) -> bool) -> Self {
        let (mut both, mut only_a, mut only_b, mut neither) = (0, 0, 0, 0);
        for (a, b) in pairs {
            match (event(a), event(b)) {
                (true, true) => both += 1,
                (true, false) => only_a += 1,
                (false, true) => only_b += 1,
                (false, false) => neither += 1,
            }
        }
        paired_rate_difference(both, only_a, only_b, neither)
    }
}

/// Newcombe's interval for the difference of two proportions measured on the same units
/// (Newcombe 1998, Stat. Med. 17:2635, method 10): the Wilson intervals of the two margins
/// combined with the estimated correlation of the pair, phi, which is set to 0 for a
/// positive correlation up to the continuity margin n/2 of the cross product and to 0 when a
/// margin is empty. The cells: trials with the event in both, in A only, in B only, in
/// neither; the difference is B - A. All zero: difference 0 with the interval [-1, 1].
pub fn paired_rate_difference(
    both: u64,
    only_a: u64,
    only_b: u64,
    neither: u64,
) -> PairedRateDifference {
    let n = both + only_a + only_b + neither;
    let (ka, kb) = (both + only_a, both + only_b);
    if n == 0 {
        return PairedRateDifference {
            pairs: 0,
            a: 0,
            b: 0,
            only_a,
            only_b,
            difference: 0.0,
            ci95: [-1.0, 1.0],
        };
    }
    let nf = n as f64;
    let (pa, pb) = (ka as f64 / nf, kb as f64 / nf);
    let (la, ua) = wilson_interval(ka, n, Z95);
    let (lb, ub) = wilson_interval(kb, n, Z95);
    let margins = [ka, n - ka, kb, n - kb];
    let phi = if margins.contains(&0) {
        0.0
    } else {
        let cross = both as f64 * neither as f64 - only_a as f64 * only_b as f64;
        let c = if cross > nf / 2.0 {
            cross - nf / 2.0
        } else if cross >= 0.0 {
            0.0
        } else {
            cross
        };
        c / margins.iter().map(|&m| m as f64).product::<f64>().sqrt()
    };
    let d = pb - pa;
    // B's lower error against A's upper one bounds the difference from below, and the
    // other way round; phi takes out what the two share.
    let (eb_lo, ea_hi) = (pb - lb, ua - pa);
    let (eb_hi, ea_lo) = (ub - pb, pa - la);
    let lo = d - (eb_lo.powi(2) + ea_hi.powi(2) - 2.0 * phi * eb_lo * ea_hi).sqrt();
    let hi = d + (eb_hi.powi(2) + ea_lo.powi(2) - 2.0 * phi * eb_hi * ea_lo).sqrt();
    PairedRateDifference {
        pairs: n,
        a: ka,
        b: kb,
        only_a,
        only_b,
        difference: d,
        ci95: [lo.max(-1.0), hi.min(1.0)],
    }
}

/// The trials of `a` and `b` that ran the same situation (same trial id, seed and true c),
/// as (A, B) pairs in trial-id order, so that sums do not depend on file order.
pub fn pair_trials<'a>(
    a: &[&'a TrialRecord],
    b: &[&'a TrialRecord],
) -> Vec<(&'a TrialRecord, &'a TrialRecord)> {
    let b_by_id: HashMap<u64, &TrialRecord> = b.iter().map(|r| (r.trial_id, *r)).collect();
    let mut pairs: Vec<(&TrialRecord, &TrialRecord)> = a
        .iter()
        .filter_map(|ra| {
            b_by_id
                .get(&ra.trial_id)
                .filter(|rb| rb.seed == ra.seed && rb.c_true == ra.c_true)
                .map(|rb| (*ra, *rb))
        })
        .collect();
    pairs.sort_by_key(|(ra, _)| ra.trial_id);
    pairs
}

/// Strategy B against strategy A at one true c, over the trials both ran; differences B - A.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StrategyPair {
    /// The reference strategy A.
    pub a: StrategyName,
    /// The strategy B set against it.
    pub b: StrategyName,
    /// True cooperation level.
    pub c_true: f64,
    /// Trials both ran.
    pub pairs: u64,
    /// Close approaches (the paper's hard-brake indicator).
    pub close_approaches: PairedRateDifference,
    /// Hard brakes (a main-lane driver braking at b_hard because of the ego).
    pub hard_brakes: PairedRateDifference,
    /// Discounted return.
    pub discounted_return: Option<PairedDifference>,
    /// Time to merge, s (pairs where both merged).
    pub time_to_merge: Option<PairedDifference>,
    /// Minimum TTC, s (pairs where both are finite).
    pub min_ttc: Option<PairedDifference>,
}

impl StrategyPair {
    /// B against A over `pairs` of (A, B) trials at true c `c_true`.
    pub fn of(
        a: StrategyName,
        b: StrategyName,
        c_true: f64,
        pairs: &[(&TrialRecord, &TrialRecord)],
    ) -> StrategyPair {
        let metric = |f: fn(&TrialRecord) -> f64| {
            let values: Vec<(f64, f64)> = pairs.iter().map(|(x, y)| (f(x), f(y))).collect();
            PairedDifference::of(&values)
        };
        StrategyPair {
            a,
            b,
            c_true,
            pairs: pairs.len() as u64,
            close_approaches: PairedRateDifference::of(pairs, |r| r.close_approach),
            hard_brakes: PairedRateDifference::of(pairs, |r| r.hard_brake),
            discounted_return: metric(|r| r.discounted_return),
            time_to_merge: metric(|r| r.time_to_merge.unwrap_or(f64::NAN)),
            min_ttc: metric(|r| r.min_ttc),
        }
    }
}

/// The reference strategy of a study's paired comparison: `learned` when present, else the
/// first of `order` that has trials.
pub fn reference_strategy(records: &[TrialRecord], order: &[StrategyName]) -> Option<StrategyName> {
    let present = |s: &StrategyName| records.iter().any(|r| r.strategy == *s);
    if present(&StrategyName::Learned) {
        return Some(StrategyName::Learned);
    }
    order
        .iter()
        .copied()
        .find(present)
        .or_else(|| records.first().map(|r| r.strategy))
}

/// Every other strategy of one study against the reference ([`reference_strategy`]), per
/// true c (descending, cooperative first, as in the summary's table), on the trials both
/// ran; strategies in `order` (others after, in their own order). Empty with fewer than two
/// strategies.
///
/// ```
/// use mergeplan::paired::strategy_pairs;
/// use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
/// let rec = |s: StrategyName, id: u64, hard: bool| TrialRecord {
///     hard_brake: hard,
///     ..TrialRecord::new(&TrialSpec { strategy: s, c_true: 0.0, trial_id: id, seed: id })
/// };
/// let (l, f) = (StrategyName::Learned, StrategyName::Fixed1);
/// let records = [rec(l, 0, false), rec(l, 1, false), rec(f, 0, true), rec(f, 1, false)];
/// let p = &strategy_pairs(&records, &[l, f])[0];
/// assert_eq!((p.a, p.b, p.pairs), (l, f, 2));
/// assert_eq!(p.hard_brakes.difference, 0.5); // fixed1 - learned
/// ```
pub fn strategy_pairs(records: &[TrialRecord], order: &[StrategyName]) -> Vec<StrategyPair> {
    let Some(reference) = reference_strategy(records, order) else {
        return Vec::new();
    };
    let rank = |s: StrategyName| order.iter().position(|x| *x == s).unwrap_or(order.len());
    let mut cells: BTreeMap<(usize, StrategyName, Reverse<i64>), Vec<&TrialRecord>> =
        BTreeMap::new();
    for r in records {
        // c descending, cooperative first.
        cells
            .entry((rank(r.strategy), r.strategy, Reverse(ordered_key(r.c_true))))
            .or_default()
            .push(r);
    }
    let of = |s: StrategyName, c: Reverse<i64>| {
        cells
            .get(&(rank(s), s, c))
            .map(Vec::as_slice)
            .unwrap_or_default()
    };
    cells
        .iter()
        .filter(|((_, s, _), _)| *s != reference)
        .filter_map(|(&(_, s, c), b)| {
            let pairs = pair_trials(of(reference, c), b);
            (!pairs.is_empty()).then(|| StrategyPair::of(reference, s, b[0].c_true, &pairs))
        })
        .collect()
}

/// A paired difference as table text: `mean [lo, hi] (n = pairs)` with `digits` decimals,
/// signed; "–" for none.
pub fn fmt_paired(p: &Option<PairedDifference>, digits: usize) -> String {
    match p {
        None => "–".into(),
        Some(p) => {
            let ci = p.ci95.map_or("–".into(), |[lo, hi]| {
                format!("[{lo:+.digits$}, {hi:+.digits$}]")
            });
            format!("{:+.digits$} {ci} (n = {})", p.mean_difference, p.pairs)
        }
    }
}

/// A paired rate difference as table text, in percentage points: `+d [lo, hi]`.
pub fn fmt_points(d: &PairedRateDifference) -> String {
    let [lo, hi] = d.ci95;
    format!(
        "{:+.1} [{:+.1}, {:+.1}]",
        100.0 * d.difference,
        100.0 * lo,
        100.0 * hi
    )
}

/// A key whose integer order is the total order of f64 (for map keys).
pub(crate) fn ordered_key(x: f64) -> i64 {
    let bits = x.to_bits() as i64;
    bits ^ (((bits >> 63) as u64) >> 1) as i64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::TrialSpec;

    #[test]
    fn t_quantiles_match_the_table() {
        // Student-t 97.5 % points (any statistics table).
        for (df, t) in [
            (1.0, 12.7062),
            (2.0, 4.3027),
            (9.0, 2.2622),
            (120.0, 1.9799),
        ] {
            assert!((t_quantile_975(df) - t).abs() < 1e-4, "df {df}");
        }
    }

    #[test]
    fn paired_difference_by_hand() {
        // d = 1, 2, 6: mean 3, s^2 = (4 + 1 + 9) / 2 = 7, half width t(2) sqrt(7 / 3).
        let p = PairedDifference::of(&[(0.0, 1.0), (1.0, 3.0), (2.0, 8.0), (f64::INFINITY, 1.0)])
            .unwrap();
        assert_eq!(
            (p.pairs, p.mean_a, p.mean_b, p.mean_difference),
            (3, 1.0, 4.0, 3.0)
        );
        let half = 4.302_652_7 * (7.0f64 / 3.0).sqrt();
        let [lo, hi] = p.ci95.unwrap();
        assert!((lo - (3.0 - half)).abs() < 1e-6 && (hi - (3.0 + half)).abs() < 1e-6);
        let one = PairedDifference::of(&[(2.0, 1.5)]).unwrap();
        assert_eq!((one.mean_difference, one.ci95), (-0.5, None));
        assert_eq!(PairedDifference::of(&[(f64::NAN, 1.0)]), None);
    }

    /// Published values: Fagerland, Lydersen and Laake, "Statistical Analysis of
    /// Contingency Tables" (2017), chapter 8, Newcombe's square-and-add interval for paired
    /// proportions; Bentur et al. (2009), table [[1, 1], [7, 12]], and Cavo et al. (2012),
    /// [[59, 6], [16, 80]], the first measurement against the second (here B against A).
    #[test]
    fn paired_rate_intervals_match_the_published_examples() {
        let d = paired_rate_difference(59, 16, 6, 80);
        assert_eq!((d.pairs, d.a, d.b), (161, 75, 65));
        assert!((d.difference - -0.0621).abs() < 5e-5, "{d:?}");
        assert!((d.ci95[0] - -0.1186).abs() < 5e-5, "{d:?}");
        assert!((d.ci95[1] - -0.0046).abs() < 5e-5, "{d:?}");
        // The cross product 1 x 12 - 1 x 7 = 5 is within n/2 = 10.5: phi = 0, so the
        // interval is the independent one of the two margins (2/21 against 8/21).
        let d = paired_rate_difference(1, 7, 1, 12);
        let (lb, ub) = wilson_interval(2, 21, Z95);
        let (la, ua) = wilson_interval(8, 21, Z95);
        let (pb, pa) = (2.0 / 21.0, 8.0 / 21.0);
        let lo = pb - pa - ((pb - lb).powi(2) + (ua - pa).powi(2)).sqrt();
        let hi = pb - pa + ((ub - pb).powi(2) + (pa - la).powi(2)).sqrt();
        assert!((d.ci95[0] - lo).abs() < 1e-12 && (d.ci95[1] - hi).abs() < 1e-12);
    }

    #[test]
    fn paired_rates_at_the_edges_stay_in_range() {
        // No event anywhere: 0 with an interval around it; every event in both: the same.
        for (both, neither) in [(0, 50), (50, 0)] {
            let d = paired_rate_difference(both, 0, 0, neither);
            assert_eq!(d.difference, 0.0);
            assert!(
                d.ci95[0] < 0.0 && d.ci95[1] > 0.0 && d.ci95[1] < 0.1,
                "{d:?}"
            );
        }
        // B always, A never: 1 with an interval below it.
        let d = paired_rate_difference(0, 0, 40, 0);
        assert_eq!(d.difference, 1.0);
        assert!(d.ci95[1] == 1.0 && d.ci95[0] > 0.85, "{d:?}");
        assert_eq!(paired_rate_difference(0, 0, 0, 0).ci95, [-1.0, 1.0]);
    }

    /// Coverage: over many simulated paired samples with a known difference and a strong
    /// correlation, the interval holds the true difference near 95 % of the time, and is
    /// narrower than the independent-samples interval on the same data.
    #[test]
    fn paired_rate_interval_covers_and_is_narrower_than_the_independent_one() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(17);
        // Cells' probabilities: both 0.2, A only 0.05, B only 0.15, neither 0.6: B - A = 0.1.
        let (n, reps) = (100, 4000);
        let (mut covered, mut narrower) = (0, 0);
        for _ in 0..reps {
            let mut cells = [0u64; 4];
            for _ in 0..n {
                let u: f64 = rng.random();
                let k = if u < 0.2 {
                    0
                } else if u < 0.25 {
                    1
                } else if u < 0.4 {
                    2
                } else {
                    3
                };
                cells[k] += 1;
            }
            let d = paired_rate_difference(cells[0], cells[1], cells[2], cells[3]);
            if d.ci95[0] <= 0.1 && 0.1 <= d.ci95[1] {
                covered += 1;
            }
            let (ka, kb) = (cells[0] + cells[1], cells[0] + cells[2]);
            let (lo, hi) = crate::summary::newcombe_difference(kb, n, ka, n, Z95);
            if d.ci95[1] - d.ci95[0] < hi - lo {
                narrower += 1;
            }
        }
        let coverage = covered as f64 / reps as f64;
        // 95 % nominal; the binomial spread over 4000 repetitions is 0.35 points.
        assert!((0.93..=0.97).contains(&coverage), "coverage {coverage}");
        assert!(narrower as f64 > 0.95 * reps as f64, "{narrower} of {reps}");
    }

    #[test]
    fn strategies_are_paired_on_the_trials_both_ran() {
        let rec = |s: StrategyName, c: f64, id: u64, seed: u64, hard: bool| TrialRecord {
            hard_brake: hard,
            close_approach: hard,
            min_ttc: 2.0 + id as f64,
            discounted_return: -(id as f64),
            ..TrialRecord::new(&TrialSpec {
                strategy: s,
                c_true: c,
                trial_id: id,
                seed,
            })
        };
        let (l, f0, s) = (
            StrategyName::Learned,
            StrategyName::Fixed0,
            StrategyName::Sidm,
        );
        let records = vec![
            // sidm first in the file; learned is the reference whatever the order.
            rec(s, 0.0, 0, 10, true),
            rec(s, 0.0, 1, 11, true),
            rec(s, 0.0, 2, 99, true), // another seed: not the same situation
            rec(l, 0.0, 0, 10, false),
            rec(l, 0.0, 1, 11, true),
            rec(l, 0.0, 2, 12, false),
            rec(l, 1.0, 3, 13, false),
            rec(f0, 1.0, 3, 13, false),
        ];
        let p = strategy_pairs(&records, &[l, f0, s]);
        let cells: Vec<(StrategyName, f64, u64)> =
            p.iter().map(|x| (x.b, x.c_true, x.pairs)).collect();
        assert_eq!(cells, [(f0, 1.0, 1), (s, 0.0, 2)]);
        let sidm = &p[1];
        assert_eq!(sidm.a, l);
        assert_eq!((sidm.hard_brakes.only_b, sidm.hard_brakes.only_a), (1, 0));
        assert_eq!(sidm.hard_brakes.difference, 0.5);
        assert_eq!(sidm.min_ttc.as_ref().unwrap().mean_difference, 0.0);
        // Without learned, the first strategy of the order is the reference.
        let no_learned: Vec<TrialRecord> = records
            .iter()
            .filter(|r| r.strategy != l)
            .cloned()
            .collect();
        assert_eq!(reference_strategy(&no_learned, &[l, f0, s]), Some(f0));
        assert!(strategy_pairs(&no_learned, &[l, f0, s]).is_empty()); // no c in common
        assert!(strategy_pairs(&records[..3], &[s]).is_empty());
    }
}
