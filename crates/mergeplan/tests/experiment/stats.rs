//! Statistics, seeds, configuration and shard parsing of the experiment harness, each
//! against an independent reference (published values, closed forms, hand calculations).

use mergeplan::experiment_config::{
    ExperimentConfig, ExperimentConfigError, Shard, plan_trials, splitmix64,
};
use mergeplan::record::{StrategyName, TrialRecord, TrialSpec};
use mergeplan::summary::{
    Quartiles, Z95, aggregate, newcombe_difference, quantile_sorted, wilson_interval,
};

#[test]
fn z95_is_the_normal_975_quantile() {
    use statrs::distribution::{ContinuousCDF, Normal};
    let n = Normal::standard();
    assert!((n.inverse_cdf(0.975) - Z95).abs() < 1e-9);
}

#[test]
fn wilson_matches_newcombe_1998_table() {
    // Newcombe (1998), Statistics in Medicine 17:857, Table II, method 3 (score interval
    // without continuity correction), four decimals.
    let cases = [
        (81, 263, 0.2553, 0.3662),
        (15, 148, 0.0624, 0.1605),
        (0, 20, 0.0000, 0.1611),
        (1, 29, 0.0061, 0.1718),
    ];
    for (k, n, lo, hi) in cases {
        let (l, h) = wilson_interval(k, n, Z95);
        assert!((l - lo).abs() < 5e-5, "{k}/{n}: lo {l} vs {lo}");
        assert!((h - hi).abs() < 5e-5, "{k}/{n}: hi {h} vs {hi}");
    }
}

#[test]
fn difference_interval_matches_newcombe_1998_difference_table() {
    // Newcombe (1998), Statistics in Medicine 17:873, Table II, method 10 (score interval
    // for the difference, no continuity correction), four decimals.
    let cases = [
        ((56, 70, 48, 80), (0.0524, 0.3339)),
        ((9, 10, 3, 10), (0.1705, 0.8090)),
        ((6, 7, 2, 7), (0.0582, 0.8062)),
        ((5, 56, 0, 29), (-0.0381, 0.1926)),
        ((0, 10, 0, 20), (-0.1611, 0.2775)),
        ((0, 10, 0, 10), (-0.2775, 0.2775)),
    ];
    for ((k1, n1, k2, n2), (lo, hi)) in cases {
        let (l, h) = newcombe_difference(k1, n1, k2, n2, Z95);
        assert!((l - lo).abs() < 5e-5, "{k1}/{n1}-{k2}/{n2}: lo {l} vs {lo}");
        assert!((h - hi).abs() < 5e-5, "{k1}/{n1}-{k2}/{n2}: hi {h} vs {hi}");
    }
}

#[test]
fn wilson_closed_forms_at_zero_and_all() {
    // 0/n: [0, z^2/(n+z^2)];  n/n: [n/(n+z^2), 1].
    let z2 = Z95 * Z95;
    let (l, h) = wilson_interval(0, 250, Z95);
    assert_eq!(l, 0.0);
    assert!((h - z2 / (250.0 + z2)).abs() < 1e-12);
    assert!((h - 0.015133).abs() < 1e-6);
    let (l, h) = wilson_interval(250, 250, Z95);
    assert_eq!(h, 1.0);
    assert!((l - 250.0 / (250.0 + z2)).abs() < 1e-12);
    assert!((l - 0.984867).abs() < 1e-6);
    assert_eq!(wilson_interval(0, 0, Z95), (0.0, 1.0));
}

#[test]
fn wilson_bounds_solve_the_score_equation() {
    // The Wilson bounds are the two roots p of (phat - p)^2 = z^2 p (1 - p) / n.
    // For 163/250, phat = 0.652; hand calculation: roots 0.591057 and 0.708343.
    let (k, n) = (163u64, 250u64);
    let phat = k as f64 / n as f64;
    let (l, h) = wilson_interval(k, n, Z95);
    for p in [l, h] {
        let lhs = (phat - p).powi(2);
        let rhs = Z95 * Z95 * p * (1.0 - p) / n as f64;
        assert!((lhs - rhs).abs() < 1e-12, "p = {p}");
    }
    assert!(l < phat && phat < h);
    assert!((l - 0.591057).abs() < 1e-6 && (h - 0.708343).abs() < 1e-6);
}

#[test]
fn quantiles_match_hand_calculation() {
    // Type 7: h = (n - 1) p, interpolate between order statistics h floor and ceil.
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(quantile_sorted(&v, 0.25), Some(1.75)); // h = 0.75
    assert_eq!(quantile_sorted(&v, 0.5), Some(2.5)); // h = 1.5
    assert_eq!(quantile_sorted(&v, 1.0), Some(4.0));
    let q = Quartiles::of(&[3.0, 1.0, 4.0, 1.0, 5.0]).unwrap(); // sorted 1 1 3 4 5
    assert_eq!((q.q25, q.median, q.q75), (1.0, 3.0, 4.0));
    let s = [1.0, 1.0, 3.0, 4.0, 5.0];
    assert!((quantile_sorted(&s, 0.9).unwrap() - 4.6).abs() < 1e-12); // h = 3.6
    assert!((quantile_sorted(&s, 0.1).unwrap() - 1.0).abs() < 1e-12); // h = 0.4
    assert_eq!(quantile_sorted(&[], 0.5), None);
    assert_eq!(quantile_sorted(&v, 1.5), None);
}

#[test]
fn quantiles_treat_infinity_as_largest_value() {
    let q = Quartiles::of(&[f64::INFINITY, 2.0, 1.0]).unwrap(); // sorted 1 2 inf
    assert_eq!(q.q25, 1.5); // h = 0.5
    assert_eq!(q.median, 2.0); // h = 1, exactly on the finite value
    assert_eq!(q.q75, f64::INFINITY); // h = 1.5, towards inf
    assert_eq!(
        quantile_sorted(&[f64::INFINITY; 3], 0.5),
        Some(f64::INFINITY)
    );
}

#[test]
fn splitmix64_matches_reference_vector() {
    // Outputs 1..3 of Vigna's splitmix64.c from state 0.
    assert_eq!(splitmix64(0, 0), 0xe220a8397b1dcdaf);
    assert_eq!(splitmix64(0, 1), 0x6e789e6aa1b965f4);
    assert_eq!(splitmix64(0, 2), 0x06c45d188009454f);
}

#[test]
fn plan_uses_common_random_numbers_and_balances_c() {
    let cfg = ExperimentConfig::default();
    let specs = plan_trials(&cfg);
    assert_eq!(specs.len(), 2500);
    for s in &specs {
        assert_eq!(s.seed, splitmix64(cfg.seed, s.trial_id));
        assert_eq!(s.c_true, if s.trial_id % 2 == 0 { 0.0 } else { 1.0 });
    }
    for strategy in StrategyName::ALL {
        let c0 = specs
            .iter()
            .filter(|s| s.strategy == strategy && s.c_true == 0.0)
            .count();
        assert_eq!(c0, 250);
    }
    let seeds: std::collections::HashSet<u64> = specs.iter().map(|s| s.seed).collect();
    assert_eq!(seeds.len(), 500);
    // Deterministic: same plan twice; different with another seed.
    assert_eq!(plan_trials(&cfg), specs);
    let other = plan_trials(&ExperimentConfig {
        seed: 1,
        ..cfg.clone()
    });
    assert_ne!(other[0].seed, specs[0].seed);
}

#[test]
fn config_validation_names_field_value_and_range() {
    // The whole message, worded by the bounds crate: field, value as given, allowed set.
    let bad = |cfg: ExperimentConfig, field: &str, message: &str| {
        let ExperimentConfigError::Range(e) = cfg.validate().unwrap_err() else {
            panic!("not a range error")
        };
        assert_eq!(e.field, field, "{e}");
        assert_eq!(e.to_string(), message);
    };
    let d = ExperimentConfig::default;
    bad(
        ExperimentConfig { trials: 0, ..d() },
        "experiment.trials",
        "experiment.trials = 0 is out of range; allowed: 1 ..= 100000000",
    );
    bad(
        ExperimentConfig {
            strategies: vec![StrategyName::Learned, StrategyName::Learned],
            ..d()
        },
        "experiment.strategies",
        "experiment.strategies = [Learned, Learned] is out of range; allowed: each strategy \
         at most once (`learned` is repeated)",
    );
    bad(
        ExperimentConfig {
            strategies: vec![],
            ..d()
        },
        "experiment.strategies",
        "experiment.strategies = [] is out of range; allowed: at least one strategy",
    );
    bad(
        ExperimentConfig {
            c_values: vec![0.0, f64::NAN],
            ..d()
        },
        "experiment.c_values",
        "experiment.c_values = NaN (entry 1) is out of range; allowed: [0, 1]",
    );
    bad(
        ExperimentConfig {
            c_values: vec![1.5],
            ..d()
        },
        "experiment.c_values",
        "experiment.c_values = 1.5 (entry 0) is out of range; allowed: [0, 1]",
    );
    bad(
        ExperimentConfig {
            c_values: vec![0.0, 0.0],
            ..d()
        },
        "experiment.c_values",
        "experiment.c_values = [0.0, 0.0] is out of range; allowed: distinct values (`0` is \
         repeated)",
    );
    bad(
        ExperimentConfig {
            threads: Some(0),
            ..d()
        },
        "experiment.threads",
        "experiment.threads = 0 is out of range; allowed: 1 ..= 4096",
    );
    bad(
        ExperimentConfig { trials: 1, ..d() },
        "experiment.trials",
        "experiment.trials = 1 is out of range; allowed: at least one trial per true c value \
         (2 values)",
    );
    assert!(d().validate().is_ok());
    assert!(toml::from_str::<ExperimentConfig>("strategies = [\"fixed2\"]").is_err());
    assert!(toml::from_str::<ExperimentConfig>("trial = 3").is_err());
}

#[test]
fn shard_parse_accepts_k_of_n_and_rejects_the_rest() {
    assert_eq!(
        "3/8".parse::<Shard>().unwrap(),
        Shard { index: 3, count: 8 }
    );
    assert_eq!("1/1".parse::<Shard>().unwrap(), Shard::WHOLE);
    for (text, why) in [
        ("0/3", "K is 0"),
        ("4/3", "larger than N"),
        ("1/0", "N is 0"),
        ("3", "no `/`"),
        ("a/3", "K is not"),
        ("1/b", "N is not"),
        ("-1/3", "K is not"),
        ("", "no `/`"),
    ] {
        let e = text.parse::<Shard>().unwrap_err().to_string();
        assert!(
            e.contains(why) && e.contains(&format!("`{text}`")),
            "{text}: {e}"
        );
    }
}

#[test]
fn shards_partition_the_plan() {
    let cfg = ExperimentConfig {
        trials: 31,
        ..ExperimentConfig::default()
    };
    let specs = plan_trials(&cfg);
    let mut seen = std::collections::HashSet::new();
    for k in 1..=4 {
        let shard = Shard { index: k, count: 4 };
        let part = shard.select(&specs);
        for s in &part {
            assert!(seen.insert((s.strategy, s.trial_id)));
        }
        // Every strategy and both c values in every shard.
        for st in StrategyName::ALL {
            for c in [0.0, 1.0] {
                assert!(part.iter().any(|s| s.strategy == st && s.c_true == c));
            }
        }
    }
    assert_eq!(seen.len(), specs.len());
}

fn record(
    strategy: StrategyName,
    id: u64,
    hb: bool,
    ttc: f64,
    ttm: Option<f64>,
    ret: f64,
) -> TrialRecord {
    let spec = TrialSpec {
        strategy,
        c_true: 0.0,
        trial_id: id,
        seed: id,
    };
    TrialRecord {
        close_approach: hb,
        close_approach_time: hb.then_some(5.0),
        hard_brake: hb,
        hard_brake_time: hb.then_some(5.0),
        failed_merge: false,
        collision: false,
        collision_with: None,
        min_ttc: ttc,
        min_ttc_projected_all: ttc,
        time_to_merge: ttm,
        discounted_return: ret,
        undiscounted_return: ret,
        max_abs_accel: 1.0,
        max_abs_jerk: 0.5,
        final_c_estimate: Some(0.2),
        plan_ms_median: id as f64,
        plan_ms_max: 10.0 * id as f64,
        iterations_mean: 100.0,
        steps: 50,
        ..TrialRecord::new(&spec)
    }
}

#[test]
fn aggregate_matches_hand_calculation() {
    use StrategyName::*;
    let recs = vec![
        record(Fixed1, 3, true, 1.0, Some(7.0), -10.0),
        record(Fixed1, 1, false, f64::INFINITY, None, -20.0),
        record(Fixed1, 2, true, 2.0, Some(8.0), -30.0),
        record(Fixed1, 4, false, 9.0, Some(6.0), -40.0),
        record(Sidm, 1, true, 0.5, Some(9.0), -5.0),
    ];
    let groups = aggregate(&recs, &[Sidm, Fixed1]);
    assert_eq!(groups.len(), 2);
    assert_eq!(groups[0].name, Sidm); // config order
    let g = &groups[1];
    assert_eq!((g.trials, g.hard_brakes), (4, 2));
    assert_eq!(g.hard_brake_rate, 0.5);
    let (lo, hi) = wilson_interval(2, 4, Z95);
    assert_eq!(g.hard_brake_ci95, [lo, hi]);
    // min TTC sorted 1 2 9 inf: q25 h=0.75 -> 1.75, median h=1.5 -> 5.5, q75 h=2.25 -> inf.
    assert_eq!(g.min_ttc.q25, 1.75);
    assert_eq!(g.min_ttc.median, 5.5);
    assert_eq!(g.min_ttc.q75, f64::INFINITY);
    assert_eq!(g.min_ttc_infinite, 1);
    // merged: 6 7 8 -> median 7, q25 6.5, q75 7.5; one not merged.
    let t = g.time_to_merge.unwrap();
    assert_eq!((t.q25, t.median, t.q75), (6.5, 7.0, 7.5));
    assert_eq!((g.merged, g.not_merged), (3, 1));
    // returns -10 -20 -30 -40: mean -25, sample sd sqrt(500/3), se = sd / 2.
    assert_eq!(g.mean_return, -25.0);
    assert!((g.return_se.unwrap() - (500.0f64 / 3.0).sqrt() / 2.0).abs() < 1e-12);
    assert!((g.final_c_mean_abs_error.unwrap() - 0.2).abs() < 1e-12);
    // plan medians 1 2 3 4 -> 2.5; maxima 10..40, p99: h = 2.97 -> 30 + 0.97*10.
    assert_eq!(g.plan_ms_median, 2.5);
    assert!((g.plan_ms_p99 - 39.7).abs() < 1e-9);
    assert_eq!(groups[0].return_se, None);
    // The order of records does not matter.
    let mut rev = recs.clone();
    rev.reverse();
    assert_eq!(aggregate(&rev, &[Sidm, Fixed1]), groups);
}

/// `n` records of one group, the first `hard` of them with a hard brake.
fn group(strategy: StrategyName, c: f64, n: u64, hard: u64, ttm: f64) -> Vec<TrialRecord> {
    (0..n)
        .map(|i| TrialRecord {
            c_true: c,
            ..record(
                strategy,
                2 * i + (c as u64),
                i < hard,
                5.0,
                Some(ttm),
                -30.0,
            )
        })
        .collect()
}

#[test]
fn markdown_report_sets_our_rates_beside_the_papers_and_flags_differences() {
    use StrategyName::*;
    use mergeplan::summary::{Summary, comparison_notes, render_markdown};
    let mut recs = Vec::new();
    recs.extend(group(Learned, 1.0, 250, 0, 7.0));
    recs.extend(group(Learned, 0.0, 250, 0, 6.4));
    recs.extend(group(Fixed0, 0.0, 250, 0, 6.4));
    recs.extend(group(Fixed1, 1.0, 250, 1, 7.0));
    // 20 % where the paper has 65.2 %: must be flagged as a difference (below).
    recs.extend(group(Fixed1, 0.0, 250, 50, 7.2));
    recs.extend(group(Sidm, 0.0, 250, 250, 8.5));
    let order = [Learned, Fixed0, Fixed1, Sidm];
    let s = Summary {
        config: serde_json::Value::Null,
        seed: 1,
        wall_seconds: 0.0,
        trials_planned: 1500,
        trials_missing: 0,
        strategies: aggregate(&recs, &order),
        ..Summary::default()
    };
    let md = render_markdown(&s);
    // 50/250 = 20.0 %, Wilson [15.5, 25.4] (from the closed form, checked above).
    let (lo, hi) = wilson_interval(50, 250, Z95);
    let cell = format!(
        "20.0 [{:.1}, {:.1}] (n = 250) | 65.2 |",
        100.0 * lo,
        100.0 * hi
    );
    assert!(md.contains(&cell), "{md}");
    assert!(
        md.contains(
            "| SIDM | – | 4.0 | – | 100.0 [98.5, 100.0] (n = 250) | 100.0 | 100.0 [98.5, 100.0] (n = 250) |"
        ),
        "{md}"
    );
    let notes = comparison_notes(&s);
    let differs: Vec<&String> = notes.iter().filter(|n| n.contains("**Differs**")).collect();
    assert_eq!(differs.len(), 1, "{notes:#?}");
    assert!(differs[0].contains("fixed1 at c_T = 0.0") && differs[0].contains("below"));
    let claim = |needle: &str| notes.iter().find(|n| n.contains(needle)).unwrap().clone();
    assert!(claim("assuming cooperation is unsafe").contains("holds"));
    assert!(claim("SIDM brakes hard in (nearly) every trial").contains("holds"));
    assert!(claim("as safe as fixed0").contains("holds"));
    assert!(claim("as efficient as fixed1").contains("holds"));
    // Overlapping Wilson intervals are not enough: 10/20 vs 2/20 ([29.9, 70.1] and
    // [2.8, 30.1] overlap) differ significantly.
    let (lo, _) = newcombe_difference(10, 20, 2, 20, Z95);
    assert!(lo > 0.0);
    let mut small = group(Learned, 0.0, 20, 10, 6.4);
    small.extend(group(Fixed0, 0.0, 20, 2, 6.4));
    let s_small = Summary {
        strategies: aggregate(&small, &order),
        ..s.clone()
    };
    assert!(
        comparison_notes(&s_small)
            .iter()
            .find(|n| n.contains("as safe as fixed0"))
            .unwrap()
            .contains("does not hold")
    );
    // Now make learned unsafe against c = 0: the safety claim must fail.
    let mut worse = recs.clone();
    for r in worse
        .iter_mut()
        .filter(|r| r.strategy == Learned && r.c_true == 0.0)
    {
        r.close_approach = r.trial_id % 4 == 0;
    }
    let s2 = Summary {
        strategies: aggregate(&worse, &order),
        ..s
    };
    let notes = comparison_notes(&s2);
    assert!(
        notes
            .iter()
            .find(|n| n.contains("as safe as fixed0"))
            .unwrap()
            .contains("does not hold")
    );
}

/// The verdicts at small n: an interval too wide to decide is "inconclusive at this n" in
/// both directions (issue: 20/20 for SIDM is not "does not hold", 0/20 vs 0/20 is not
/// "holds"), the decision rule is in the report, the paper's columns appear only on the
/// paper's scenario, and a dry run says in its title that it is synthetic.
#[test]
fn small_samples_are_inconclusive_and_the_paper_is_shown_only_on_its_scenario() {
    use StrategyName::*;
    use mergeplan::summary::{Summary, Verdict, claim_notes, render_markdown};
    let order = [Learned, Fixed0, Fixed1, Sidm];
    let mut recs = Vec::new();
    recs.extend(group(Learned, 0.0, 20, 0, 6.4));
    recs.extend(group(Fixed0, 0.0, 20, 0, 6.4));
    recs.extend(group(Fixed1, 0.0, 20, 2, 7.2));
    recs.extend(group(Sidm, 0.0, 20, 20, 8.5));
    let s = Summary {
        seed: 1,
        trials_planned: 80,
        strategies: aggregate(&recs, &order),
        ..Summary::default()
    };
    let notes = claim_notes(&s);
    let claim = |needle: &str| notes.iter().find(|n| n.contains(needle)).unwrap().clone();
    // 20/20: Wilson [83.9, 100] straddles 90 %.
    let (lo, hi) = wilson_interval(20, 20, Z95);
    assert!(lo < 0.9 && hi == 1.0);
    let sidm = claim("SIDM brakes hard");
    assert!(sidm.contains("*inconclusive at this n*"), "{sidm}");
    assert!(
        sidm.contains(&format!("[{:.1} %, 100.0 %]", 100.0 * lo)),
        "{sidm}"
    );
    // 0/20 vs 0/20: Newcombe [-16.1, 16.1] points, beyond the 5-point margin.
    let d = newcombe_difference(0, 20, 0, 20, Z95);
    assert!(d.1 > 0.05 && d.0 < -0.05);
    assert_eq!(Verdict::at_most(d, 0.05), Verdict::Inconclusive);
    let safe = claim("as safe as fixed0");
    assert!(safe.contains("*inconclusive at this n*"), "{safe}");
    // 2/20 vs 0/20: neither clearly more nor ruled out.
    assert!(claim("assuming cooperation is unsafe").contains("*inconclusive at this n*"));
    // At n = 250 the same rates decide: 250/250 holds, 0/250 vs 0/250 holds.
    let mut big = Vec::new();
    big.extend(group(Learned, 0.0, 250, 0, 6.4));
    big.extend(group(Fixed0, 0.0, 250, 0, 6.4));
    big.extend(group(Sidm, 0.0, 250, 250, 8.5));
    let s_big = Summary {
        strategies: aggregate(&big, &order),
        ..s.clone()
    };
    let notes = claim_notes(&s_big);
    let claim = |needle: &str| notes.iter().find(|n| n.contains(needle)).unwrap().clone();
    assert!(claim("SIDM brakes hard").contains(": holds ("));
    assert!(claim("as safe as fixed0").contains(": holds ("));
    // A rate clearly below 90 % does not hold: 150/250 = 60 %, Wilson [53.8, 65.9].
    let mut low = big.clone();
    for r in low.iter_mut().filter(|r| r.strategy == Sidm) {
        r.close_approach = r.trial_id % 5 < 3;
    }
    let s_low = Summary {
        strategies: aggregate(&low, &order),
        ..s.clone()
    };
    assert!(
        claim_notes(&s_low)
            .iter()
            .any(|n| n.contains("SIDM brakes hard") && n.contains("**does not hold**"))
    );

    // The paper's scenario: its columns and cell notes; another: neither, and why.
    let md = render_markdown(&s);
    assert!(md.contains("c_T = 0.0 (paper)"), "{md}");
    assert!(
        md.contains("## Where our figures differ from the paper's"),
        "{md}"
    );
    assert!(md.contains("holds** when the interval lies entirely on the claim's side"));
    assert!(md.starts_with("# Merge experiment: results\n"));
    let other = Summary {
        paper_scenario_differences: vec!["world.sensor.position_std".into()],
        ..s.clone()
    };
    let md = render_markdown(&other);
    assert!(!md.contains("(paper)"), "{md}");
    assert!(
        !md.contains("Differs") && !md.contains("Consistent with the paper"),
        "{md}"
    );
    assert!(
        md.contains("**Not the paper's scenario**: it differs at world.sensor.position_std"),
        "{md}"
    );
    assert!(
        md.contains("| Driving strategy | close approach c_T = 0.0 | hard brake c_T = 0.0 |"),
        "{md}"
    );
    // The claims are still checked, by the same rule.
    assert!(md.contains("## The paper's claims, checked"), "{md}");
    // A dry run says so in its title.
    let dry = Summary { dry_run: true, ..s };
    let md = render_markdown(&dry);
    assert!(
        md.starts_with("# Merge experiment: SYNTHETIC results (--dry-run: no simulation ran)"),
        "{md}"
    );
}
