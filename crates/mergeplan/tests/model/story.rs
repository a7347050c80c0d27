//! The paper's story in the default suite, fast: the paper's configuration, 60 trials per
//! strategy and true c on the experiment's seeds (about 10 s on 2 cores in the optimised test
//! profile), and the claims of its Table II and Fig. 4 that a broken `learned` would break:
//!
//! - against a non-cooperative driver, learned's close approaches (the paper's hard brakes)
//!   stay within 10 points of fixed0's and at least 50 points below fixed1's (measured on the
//!   default experiment's 250 trials per cell: 2.0 %, 0.8 % and 100 %);
//! - with a cooperative driver, learned's mean time to merge is nearer the oracle's than
//!   fixed0's is (measured: learned 0.03 s and fixed0 0.17 s from the oracle, medians), and
//!   within 0.10 s of it;
//! - the estimate has moved to the right side of 1/2 by the merge point in at least 90 % of
//!   the trials of each c (measured: 96 % and 100 %).
//!
//! A learned that plans with c = 1 fails the first (it brakes like fixed1); one that ignores
//! its posterior (c from the prior in every root state) fails the first or the second.

use mergeplan::config::Config;
use mergeplan::experiment_config::splitmix64;
use mergeplan::record::{StrategyName, TrialSpec};
use mergeplan::trial::{TrialOutcome, run_trial};
use rayon::prelude::*;

/// Trials per (strategy, c).
const N: u64 = 60;

/// The trials of `strategy` at true c `c` on the default experiment's seeds and trial ids
/// (it alternates c = 0, 1 by trial id).
fn trials(cfg: &Config, strategy: StrategyName, c: f64) -> Vec<TrialOutcome> {
    (0..N)
        .into_par_iter()
        .map(|k| {
            let trial_id = 2 * k + u64::from(c == 1.0);
            let spec = TrialSpec {
                strategy,
                c_true: c,
                trial_id,
                seed: splitmix64(cfg.experiment.seed, trial_id),
            };
            run_trial(cfg, &spec, false).unwrap()
        })
        .collect()
}

fn close_rate(outs: &[TrialOutcome]) -> f64 {
    outs.iter().filter(|o| o.record.close_approach).count() as f64 / outs.len() as f64
}

fn mean_time_to_merge(outs: &[TrialOutcome]) -> f64 {
    let t: Vec<f64> = outs.iter().filter_map(|o| o.record.time_to_merge).collect();
    assert_eq!(t.len(), outs.len(), "every trial merges");
    t.iter().sum::<f64>() / t.len() as f64
}

#[test]
fn learned_keeps_the_papers_story() {
    let cfg = Config::default();
    let learned0 = trials(&cfg, StrategyName::Learned, 0.0);
    let fixed0_0 = trials(&cfg, StrategyName::Fixed0, 0.0);
    let fixed1_0 = trials(&cfg, StrategyName::Fixed1, 0.0);
    let (l, f0, f1) = (
        close_rate(&learned0),
        close_rate(&fixed0_0),
        close_rate(&fixed1_0),
    );
    eprintln!("close approaches at c = 0: learned {l:.3}, fixed0 {f0:.3}, fixed1 {f1:.3}");
    assert!(l <= f0 + 0.10, "learned {l} against fixed0 {f0} at c = 0");
    assert!(f1 - l >= 0.50, "learned {l} against fixed1 {f1} at c = 0");

    let learned1 = trials(&cfg, StrategyName::Learned, 1.0);
    let fixed0_1 = trials(&cfg, StrategyName::Fixed0, 1.0);
    let oracle1 = trials(&cfg, StrategyName::Oracle, 1.0);
    let (tl, tf, to) = (
        mean_time_to_merge(&learned1),
        mean_time_to_merge(&fixed0_1),
        mean_time_to_merge(&oracle1),
    );
    eprintln!("mean time to merge at c = 1: learned {tl:.3}, fixed0 {tf:.3}, oracle {to:.3} s");
    assert!(
        (tl - to).abs() < (tf - to).abs(),
        "learned {tl} s is not nearer the oracle's {to} s than fixed0's {tf} s"
    );
    assert!((tl - to).abs() <= 0.10, "learned {tl} s, oracle {to} s");

    // The estimate by the merge point.
    for (outs, c) in [(&learned0, 0.0), (&learned1, 1.0)] {
        let right = outs
            .iter()
            .filter(|o| {
                let ttm = o.record.time_to_merge.unwrap();
                let before: Vec<_> = o.estimates.iter().filter(|e| e.time < ttm).collect();
                before.last().is_some_and(|e| (e.mean > 0.5) == (c == 1.0))
            })
            .count();
        eprintln!("c = {c}: the estimate on the right side by the merge point in {right}/{N}");
        assert!(right as f64 >= 0.9 * N as f64, "c = {c}: {right}/{N}");
    }
}
