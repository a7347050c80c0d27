//! Two experiments side by side (`mergeplan compare DIR_A DIR_B`): per strategy and true c,
//! on the trials both directories ran (same strategy, trial_id, seed and true c: under
//! common random numbers the same situation, [`crate::paired`]), the differences B - A of the
//! close-approach rates (the paper's hard-brake indicator) and of the hard-brake rates with
//! Newcombe's 95 % interval for paired proportions, and the paired differences of the
//! discounted return, the time to merge and the minimum TTC, each a mean with its 95 %
//! Student-t interval. Where the two share no trial (other seeds), the rates of all trials
//! are compared as independent samples. A pure function of the records ([`compare`]) and
//! its Markdown ([`render_markdown`]); [`read_study`] reads a directory through
//! [`crate::store`].
//!
//! Pairs enter a metric only where both values are finite: time to merge needs both trials
//! to have merged, minimum TTC both to be finite (an infinite TTC, cars never closing, has no
//! difference). The counts of pairs used are reported beside each mean.
//!
//! ```
//! use mergeplan::compare::compare;
//! use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
//! # fn rec(id: u64, hard: bool, ret: f64) -> TrialRecord {
//! #     let spec = TrialSpec { strategy: StrategyName::Learned, c_true: 0.0, trial_id: id, seed: id };
//! #     TrialRecord { close_approach: hard, hard_brake: hard, min_ttc: 3.0,
//! #         min_ttc_projected_all: 3.0, time_to_merge: Some(7.0), discounted_return: ret,
//! #         undiscounted_return: ret, ..TrialRecord::new(&spec) }
//! # }
//! let a = [rec(0, true, -10.0), rec(1, false, -12.0)];
//! let b = [rec(0, false, -9.0), rec(1, false, -10.0)];
//! let c = compare(&a, &b, &[StrategyName::Learned]).unwrap();
//! let g = &c.groups[0];
//! assert_eq!(g.close_approaches.difference, -0.5);
//! let r = g.discounted_return.as_ref().unwrap();
//! assert_eq!((r.pairs, r.mean_difference), (2, 1.5)); // (1 + 2) / 2
//! ```

use crate::experiment_config::{ExperimentConfig, ExperimentConfigError};
pub use crate::paired::{PairedDifference, PairedRateDifference, t_quantile_975};
use crate::paired::{fmt_paired, pair_trials};
use crate::record::{StrategyName, TrialRecord};
use crate::store::{self, CONFIG_TOML, StoreError, TRIALS_CSV, read_trials};
use crate::summary::{Z95, newcombe_difference};
use serde::Serialize;
use std::collections::{BTreeMap, HashSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Why two directories could not be compared.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A directory's files cannot be read or are inconsistent.
    #[error(transparent)]
    Store(#[from] StoreError),
    /// A directory's configuration is unusable.
    #[error(transparent)]
    Config(#[from] ExperimentConfigError),
    /// The directory has no `config.toml`.
    #[error("{0} is not an experiment directory (no {CONFIG_TOML})")]
    NotExperimentDir(PathBuf),
    /// A trial appears twice among the records of one side.
    #[error("trial {strategy} #{trial_id} appears more than once in {side}")]
    DuplicateTrial {
        /// Strategy.
        strategy: StrategyName,
        /// Trial index.
        trial_id: u64,
        /// `A` or `B` (or the file).
        side: String,
    },
}

/// An experiment directory's configuration text, `[experiment]` section and trial records.
#[derive(Clone, Debug)]
pub struct Study {
    /// `config.toml` as stored.
    pub config_text: String,
    /// Its `[experiment]` section.
    pub experiment: ExperimentConfig,
    /// The complete lines of `trials.csv`.
    pub records: Vec<TrialRecord>,
}

/// Reads the experiment directory `dir` (a finished, interrupted or merged one).
pub fn read_study(dir: &Path) -> Result<Study, CompareError> {
    let config_path = dir.join(CONFIG_TOML);
    if !config_path.is_file() {
        return Err(CompareError::NotExperimentDir(dir.to_path_buf()));
    }
    let config_text = store::read_text(&config_path)?;
    let experiment = ExperimentConfig::from_project_toml(&config_text)?;
    let (records, _) = read_trials(&dir.join(TRIALS_CSV))?;
    Ok(Study {
        config_text,
        experiment,
        records,
    })
}

/// One (strategy, true c) cell of the comparison; rates are fractions, differences B - A.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GroupComparison {
    /// Strategy.
    pub strategy: StrategyName,
    /// True cooperation level.
    pub c_true: f64,
    /// Trials of A.
    pub trials_a: u64,
    /// Trials of B.
    pub trials_b: u64,
    /// Close approaches (the paper's hard-brake indicator) in all trials of A and of B.
    pub close_approaches: RateDifference,
    /// Hard brakes (a main-lane driver braking at b_hard because of the ego) in all trials
    /// of A and of B.
    pub hard_brakes: RateDifference,
    /// Trials present in both with the same trial_id, seed and true c.
    pub paired_trials: u64,
    /// Close approaches over the paired trials (`null` without any).
    pub paired_close_approaches: Option<PairedRateDifference>,
    /// Hard brakes over the paired trials (`null` without any).
    pub paired_hard_brakes: Option<PairedRateDifference>,
    /// Whether A and B hold exactly the same trials (every trial paired).
    pub same_trials: bool,
    /// Paired difference of the discounted return.
    pub discounted_return: Option<PairedDifference>,
    /// Paired difference of the time to merge, s (pairs where both merged).
    pub time_to_merge: Option<PairedDifference>,
    /// Paired difference of the minimum TTC, s (pairs where both are finite).
    pub min_ttc: Option<PairedDifference>,
}

/// A count of trials in A and in B and the difference of their rates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RateDifference {
    /// Trials with the event in A.
    pub a: u64,
    /// Trials with the event in B.
    pub b: u64,
    /// Rate of B minus rate of A.
    pub difference: f64,
    /// Newcombe's 95 % interval of that difference.
    pub ci95: [f64; 2],
}

impl RateDifference {
    /// The difference of the rates of the trials of `a` and of `b` for which `event` holds.
    fn of(a: &[&TrialRecord], b: &[&TrialRecord], event: fn(&TrialRecord) -> bool) -> Self {
        let count = |rs: &[&TrialRecord]| rs.iter().filter(|r| event(r)).count() as u64;
        let (na, nb) = (a.len() as u64, b.len() as u64);
        let (ka, kb) = (count(a), count(b));
        let (lo, hi) = newcombe_difference(kb, nb, ka, na, Z95);
        RateDifference {
            a: ka,
            b: kb,
            difference: kb as f64 / nb as f64 - ka as f64 / na as f64,
            ci95: [lo, hi],
        }
    }
}

/// The comparison of two sets of trial records.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comparison {
    /// One entry per (strategy, true c) present on both sides: strategies in the order
    /// given, c descending (cooperative first, as in the summary's table).
    pub groups: Vec<GroupComparison>,
    /// (strategy, true c) cells present only in A.
    pub only_in_a: Vec<(StrategyName, f64)>,
    /// (strategy, true c) cells present only in B.
    pub only_in_b: Vec<(StrategyName, f64)>,
}

type Cell = (StrategyName, u64);

fn by_cell<'a>(
    records: &'a [TrialRecord],
    side: &str,
) -> Result<BTreeMap<Cell, Vec<&'a TrialRecord>>, CompareError> {
    let mut seen = HashSet::new();
    let mut cells: BTreeMap<Cell, Vec<&TrialRecord>> = BTreeMap::new();
    for r in records {
        if !seen.insert((r.strategy, r.trial_id)) {
            return Err(CompareError::DuplicateTrial {
                strategy: r.strategy,
                trial_id: r.trial_id,
                side: side.into(),
            });
        }
        cells
            .entry((r.strategy, r.c_true.to_bits()))
            .or_default()
            .push(r);
    }
    Ok(cells)
}

/// Compares the records of A and B per (strategy, true c); `order` ranks the strategies
/// (others follow in their own order). A trial appearing twice on one side is an error.
pub fn compare(
    a: &[TrialRecord],
    b: &[TrialRecord],
    order: &[StrategyName],
) -> Result<Comparison, CompareError> {
    let (ca, cb) = (by_cell(a, "A")?, by_cell(b, "B")?);
    let rank = |s: StrategyName| order.iter().position(|x| *x == s).unwrap_or(order.len());
    let sort_cells = |cells: &mut Vec<Cell>| {
        cells.sort_by(|x, y| {
            (rank(x.0), x.0)
                .cmp(&(rank(y.0), y.0))
                .then(f64::from_bits(y.1).total_cmp(&f64::from_bits(x.1)))
        })
    };
    let mut both: Vec<Cell> = ca.keys().filter(|k| cb.contains_key(k)).copied().collect();
    sort_cells(&mut both);
    let only = |x: &BTreeMap<Cell, Vec<&TrialRecord>>, y: &BTreeMap<Cell, Vec<&TrialRecord>>| {
        let mut v: Vec<Cell> = x.keys().filter(|k| !y.contains_key(k)).copied().collect();
        sort_cells(&mut v);
        v.into_iter()
            .map(|(s, c)| (s, f64::from_bits(c)))
            .collect::<Vec<_>>()
    };
    let groups = both
        .iter()
        .map(|cell| compare_cell(cell, &ca[cell], &cb[cell]))
        .collect();
    Ok(Comparison {
        groups,
        only_in_a: only(&ca, &cb),
        only_in_b: only(&cb, &ca),
    })
}

fn compare_cell(cell: &Cell, a: &[&TrialRecord], b: &[&TrialRecord]) -> GroupComparison {
    let (na, nb) = (a.len() as u64, b.len() as u64);
    let pairs = pair_trials(a, b);
    let metric = |f: &dyn Fn(&TrialRecord) -> f64| {
        let values: Vec<(f64, f64)> = pairs.iter().map(|(x, y)| (f(x), f(y))).collect();
        PairedDifference::of(&values)
    };
    let paired = pairs.len() as u64;
    let paired_rate = |event: fn(&TrialRecord) -> bool| {
        (!pairs.is_empty()).then(|| PairedRateDifference::of(&pairs, event))
    };
    GroupComparison {
        strategy: cell.0,
        c_true: f64::from_bits(cell.1),
        trials_a: na,
        trials_b: nb,
        close_approaches: RateDifference::of(a, b, |r| r.close_approach),
        hard_brakes: RateDifference::of(a, b, |r| r.hard_brake),
        paired_trials: paired,
        paired_close_approaches: paired_rate(|r| r.close_approach),
        paired_hard_brakes: paired_rate(|r| r.hard_brake),
        same_trials: paired == na && paired == nb,
        discounted_return: metric(&|r| r.discounted_return),
        time_to_merge: metric(&|r| r.time_to_merge.unwrap_or(f64::NAN)),
        min_ttc: metric(&|r| r.min_ttc),
    }
}

/// The comparison as Markdown: a header naming A and B (and the configuration keys where
/// they differ, `config_differences`), then one row per (strategy, true c), then what could
/// not be paired or compared.
pub fn render_markdown(
    c: &Comparison,
    label_a: &str,
    label_b: &str,
    config_differences: &[String],
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Comparison: B - A\n");
    let _ = writeln!(md, "- A: `{label_a}`\n- B: `{label_b}`");
    let _ = writeln!(
        md,
        "- Configurations differ at: {}\n",
        if config_differences.is_empty() {
            "nothing (same configuration)".to_string()
        } else {
            config_differences.join(", ")
        }
    );
    let _ = writeln!(
        md,
        "Close approaches (the paper's hard-brake indicator) and hard brakes (a main-lane \
         driver braking at b_hard because of the ego): rates in % with the counts over the \
         trials both ran (same trial_id, seed and true c: the same situations), B - A in \
         points with Newcombe's 95 % interval for paired proportions; where A and B share no \
         trial, over all trials of each with Newcombe's interval for independent samples \
         (marked \"indep.\"). The other columns: mean of the paired differences B - A over \
         the trials both ran, with its 95 % t interval and the number of pairs used (time to \
         merge: both merged; min TTC: both finite).\n"
    );
    let _ = writeln!(
        md,
        "| strategy | c_T | trials A, B (paired) | close approaches A → B | B - A (points) | hard brakes A → B | B - A (points) | return B - A | time to merge B - A (s) | min TTC B - A (s) |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let pct = |k: u64, n: u64| format!("{:.1} ({k}/{n})", 100.0 * k as f64 / n as f64);
    let diff = |d: f64, [lo, hi]: [f64; 2]| {
        format!("{:+.1} [{:+.1}, {:+.1}]", 100.0 * d, 100.0 * lo, 100.0 * hi)
    };
    let cells = |paired: &Option<PairedRateDifference>, all: &RateDifference, na: u64, nb: u64| {
        match paired {
            Some(p) => format!(
                "{} → {} | {}",
                pct(p.a, p.pairs),
                pct(p.b, p.pairs),
                diff(p.difference, p.ci95)
            ),
            None => format!(
                "{} → {} | {} indep.",
                pct(all.a, na),
                pct(all.b, nb),
                diff(all.difference, all.ci95)
            ),
        }
    };
    for g in &c.groups {
        let _ = writeln!(
            md,
            "| {} | {:.1} | {}, {} ({}) | {} | {} | {} | {} | {} |",
            g.strategy,
            g.c_true,
            g.trials_a,
            g.trials_b,
            g.paired_trials,
            cells(
                &g.paired_close_approaches,
                &g.close_approaches,
                g.trials_a,
                g.trials_b
            ),
            cells(
                &g.paired_hard_brakes,
                &g.hard_brakes,
                g.trials_a,
                g.trials_b
            ),
            fmt_paired(&g.discounted_return, 2),
            fmt_paired(&g.time_to_merge, 3),
            fmt_paired(&g.min_ttc, 3),
        );
    }
    let mut notes = Vec::new();
    for g in &c.groups {
        if g.paired_trials == 0 {
            notes.push(format!(
                "{} at c_T = {:.1}: A and B share no trial (different seeds or trial ids), so \
                 there are no paired differences; only the rates are compared.",
                g.strategy, g.c_true
            ));
        } else if !g.same_trials {
            let all = |k: u64, n: u64| format!("{:.1} % ({k}/{n})", 100.0 * k as f64 / n as f64);
            notes.push(format!(
                "{} at c_T = {:.1}: not the same trials: {} of A's {} and B's {} are paired; the \
                 rates and differences use those only (over all trials: close approaches A {}, \
                 B {}; hard brakes A {}, B {}).",
                g.strategy,
                g.c_true,
                g.paired_trials,
                g.trials_a,
                g.trials_b,
                all(g.close_approaches.a, g.trials_a),
                all(g.close_approaches.b, g.trials_b),
                all(g.hard_brakes.a, g.trials_a),
                all(g.hard_brakes.b, g.trials_b),
            ));
        }
    }
    for (side, cells) in [("A", &c.only_in_a), ("B", &c.only_in_b)] {
        for (s, ct) in cells.iter() {
            notes.push(format!(
                "{s} at c_T = {ct:.1} is only in {side}: not compared."
            ));
        }
    }
    if c.groups.is_empty() {
        notes.push("A and B have no (strategy, true c) in common.".into());
    }
    if !notes.is_empty() {
        let _ = writeln!(md);
        for n in notes {
            let _ = writeln!(md, "- {n}");
        }
    }
    md
}
