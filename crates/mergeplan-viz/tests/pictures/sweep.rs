//! A sweep's plots draw every line their legend names: equal values side by side, a single
//! point as a marker, and a line without data named as such instead of given a swatch.

use crate::svg::{circles, hex, subscript_ts, texts};
use mergeplan::record::StrategyName;
use mergeplan::summary::Quartiles;
use mergeplan::sweep::{SweepRow, SweepTable};
use mergeplan_viz::plot::strategy_color;
use mergeplan_viz::sweep_plot::{SweepMetric, sweep_plots};
use std::fs;

fn row(strategy: StrategyName, c: f64, queries: i64) -> SweepRow {
    let q = queries as f64;
    SweepRow {
        point: format!("planner.max_queries={queries}"),
        values: vec![toml::Value::Integer(queries)],
        strategy,
        c_true: c,
        trials: 20,
        close_approaches: 2,
        close_approach_rate: 0.1,
        close_approach_ci95: [0.03, 0.3],
        hard_brakes: 4,
        hard_brake_rate: 0.2,
        hard_brake_ci95: [0.08, 0.42],
        time_to_merge: Some(Quartiles {
            median: 7.0,
            q25: 6.8,
            q75: 7.2,
        }),
        merged: 20,
        mean_return: -10.0,
        return_ci95: Some([-12.0, -8.0]),
        plan_ms_median: q / 100.0,
        plan_ms_p99: q / 50.0,
    }
}

/// Five strategies at 100 and 1000 queries: learned and fixed0 alike to the last digit
/// (the one drawn second used to cover the other), sidm without a planner (no planning
/// time), fixed1 never merging with the non-cooperative driver, oracle run at 100 only.
fn table() -> SweepTable {
    use StrategyName::{Fixed0, Fixed1, Learned, Oracle, Sidm};
    let mut rows = Vec::new();
    for s in [Learned, Fixed0, Sidm, Fixed1, Oracle] {
        for c in [1.0, 0.0] {
            for q in [100, 1000] {
                if s == Oracle && q == 1000 {
                    continue;
                }
                let mut r = row(s, c, q);
                if s == Sidm {
                    r.plan_ms_median = 0.0;
                }
                if s == Fixed1 && c == 0.0 {
                    (r.time_to_merge, r.merged) = (None, 0);
                }
                rows.push(r);
            }
        }
    }
    SweepTable {
        keys: vec!["planner.max_queries".into()],
        points: vec![
            "planner.max_queries=100".into(),
            "planner.max_queries=1000".into(),
        ],
        trials_missing: vec![0, 0],
        dry_run: false,
        rows,
    }
}

#[test]
fn every_line_in_a_sweep_legend_is_drawn_and_none_hides_another() {
    use StrategyName::{Fixed0, Fixed1, Learned, Oracle, Sidm};
    let dir = std::env::temp_dir().join(format!("mergeplan-sweep-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let stems = sweep_plots(&dir, &table()).unwrap();
    assert_eq!(stems.len(), SweepMetric::ALL.len());
    for metric in SweepMetric::ALL {
        let svg = fs::read_to_string(dir.join(metric.stem()).with_extension("svg")).unwrap();
        let all = texts(&svg);
        let no_data = |s: StrategyName| format!("{s}: no data");
        // The legend is the strip below the panels: where its entries' names are.
        let legend_top = all
            .iter()
            .filter(|t| t.text == Learned.to_string() || t.text == no_data(Learned))
            .map(|t| t.y)
            .fold(f64::INFINITY, f64::min)
            - 12.0;
        assert!(legend_top.is_finite(), "{metric:?}: no legend");
        let marks = circles(&svg);
        let (legend, panels): (Vec<_>, Vec<_>) = marks.iter().partition(|c| c.y > legend_top);
        let without_data = if metric == SweepMetric::PlanMs {
            vec![Sidm]
        } else {
            vec![]
        };
        for s in [Learned, Fixed0, Sidm, Fixed1, Oracle] {
            let color = hex(strategy_color(s));
            let swatch = legend.iter().any(|c| c.fill == color);
            let drawn = panels.iter().filter(|c| c.fill == color).count();
            if without_data.contains(&s) {
                assert!(!swatch && drawn == 0, "{metric:?}: {s} has marks");
                assert!(all.iter().any(|t| t.text == no_data(s)), "{metric:?}: {s}");
            } else {
                assert!(swatch, "{metric:?}: {s} has no legend swatch");
                assert!(all.iter().any(|t| t.text == s.to_string()));
                // A marker per point: oracle's single point too, fixed1 without its
                // non-cooperative time to merge.
                let points = match (s, metric) {
                    (Oracle, _) => 2,
                    (Fixed1, SweepMetric::TimeToMerge) => 2,
                    _ => 4,
                };
                assert_eq!(drawn, points, "{metric:?}: markers of {s}");
            }
        }
        // Markers of different lines never sit on one another, even at equal values.
        for (i, a) in panels.iter().enumerate() {
            for b in &panels[i + 1..] {
                if a.fill != b.fill {
                    let d = (a.x - b.x).hypot(a.y - b.y);
                    assert!(d >= a.r + b.r, "{metric:?}: {a:?} covers {b:?} ({d:.1} px)");
                }
            }
        }
        let note = "no data in this panel: fixed1";
        assert_eq!(
            all.iter().any(|t| t.text == note),
            metric == SweepMetric::TimeToMerge,
            "{metric:?}"
        );
        assert_eq!(subscript_ts(&svg), 2, "{metric:?}: titles");
    }
    fs::remove_dir_all(dir).unwrap();
}
