//! The headline table as bars: one bar per strategy, true c and rate, as high as the rate
//! on the axis, in report order, with its interval and the trials it counts.

use crate::svg::{hex, polylines_of_width, rects, subscript_ts, texts};
use mergeplan::experiment::synthetic_trial;
use mergeplan::record::{FailedRow, StrategyName, TrialRecord, TrialSpec};
use mergeplan::summary::{Z95, wilson_interval};
use mergeplan_viz::plot::{hard_brake_bars, strategy_color};
use std::fs;

/// `n` trials of `strategy` at `c`, the first `close` with a close approach and the first
/// `hard` with a hard brake.
fn trials(strategy: StrategyName, c: f64, n: u64, close: u64, hard: u64) -> Vec<TrialRecord> {
    (0..n)
        .map(|i| {
            let id = 2 * i + u64::from(c < 0.5);
            let spec = TrialSpec {
                strategy,
                c_true: c,
                trial_id: id,
                seed: id,
            };
            let Ok(out) = synthetic_trial(&spec);
            let mut r = out.record;
            r.close_approach = i < close;
            r.hard_brake = i < hard;
            r
        })
        .collect()
}

#[test]
fn the_bar_chart_draws_each_rate_of_each_strategy_and_c_at_its_height() {
    use StrategyName::{Fixed0, Learned};
    // (strategy, c, trials, close approaches, hard brakes)
    let cells = [
        (Fixed0, 1.0, 10, 3, 5),
        (Learned, 1.0, 10, 0, 1),
        (Fixed0, 0.0, 8, 8, 2),
        (Learned, 0.0, 9, 4, 9),
    ];
    // Records in no particular order; the report order puts fixed0 first.
    let mut records: Vec<TrialRecord> = Vec::new();
    for &(s, c, n, close, hard) in cells.iter().rev() {
        records.extend(trials(s, c, n, close, hard));
    }
    let failed = [FailedRow {
        strategy: Learned,
        c_true: 0.0,
        trial_id: 99,
        seed: 99,
        attempt: 1,
        error: "diverged".into(),
    }];
    let dir = std::env::temp_dir().join(format!("mergeplan-rates-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let stem = dir.join("hard_brakes");
    hard_brake_bars(&stem, &records, &failed, &[Fixed0, Learned]).unwrap();
    assert!(stem.with_extension("png").exists());
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    let all = texts(&svg);
    // The y axis of each row of panels: its 0 and 100 % ticks (labels centred on them).
    let mut zero: Vec<f64> = all.iter().filter(|t| t.text == "0").map(|t| t.y).collect();
    let mut hundred: Vec<f64> = all
        .iter()
        .filter(|t| t.text == "100")
        .map(|t| t.y)
        .collect();
    zero.sort_by(f64::total_cmp);
    zero.dedup();
    hundred.sort_by(f64::total_cmp);
    hundred.dedup();
    assert_eq!((zero.len(), hundred.len()), (2, 2), "{zero:?} {hundred:?}");
    let width = svg_width(&svg);
    for (k, &(s, c, n, close, hard)) in cells.iter().enumerate() {
        let column = usize::from(c < 0.5);
        // Bars of strategy s: four, one per rate and c, row by row, left to right.
        let mut bars = rects(&svg, &hex(strategy_color(s)));
        bars.sort_by(|a, b| {
            (a.y + a.h)
                .total_cmp(&(b.y + b.h))
                .then(a.x.total_cmp(&b.x))
        });
        assert_eq!(bars.len(), 4, "{s}: {bars:?}");
        for (row, count) in [close, hard].into_iter().enumerate() {
            let bar = &bars[2 * row + column];
            // In its panel's half of the figure, fixed0 left of learned.
            let centre = bar.x + bar.w / 2.0;
            assert_eq!((centre > width / 2.0) as usize, column, "{s} {c}: {bar:?}");
            let rate = 100.0 * count as f64 / n as f64;
            let y_of = |v: f64| zero[row] + v / 100.0 * (hundred[row] - zero[row]);
            assert!((bar.y + bar.h - y_of(0.0)).abs() <= 1.5, "{s} {c}: {bar:?}");
            assert!(
                (bar.y - y_of(rate)).abs() <= 1.5,
                "{s} c = {c} row {row}: top {} for {rate} % at {}",
                bar.y,
                y_of(rate)
            );
            // The Wilson interval: a vertical dark line through the bar's centre, in its row.
            let (lo, hi) = wilson_interval(count, n, Z95);
            let in_row = |y: f64| y <= y_of(0.0) + 1.0 && y >= y_of(100.0) - 1.0;
            let line = polylines_of_width(&svg, "#323232", "2")
                .into_iter()
                .find(|l| {
                    l.len() == 2
                        && l[0].0 == l[1].0
                        && (l[0].0 - centre).abs() <= 1.0
                        && l.iter().all(|p| in_row(p.1))
                })
                .unwrap_or_else(|| panic!("no interval on {s} c = {c} row {row}"));
            let (top, bottom) = (line[0].1.min(line[1].1), line[0].1.max(line[1].1));
            assert!(
                (top - y_of(100.0 * hi)).abs() <= 1.5 && (bottom - y_of(100.0 * lo)).abs() <= 1.5,
                "{s} c = {c} row {row}: interval {line:?} for [{lo}, {hi}]"
            );
            assert!(
                all.iter().any(|t| t.text == format!("{rate:.1} %")),
                "{rate}"
            );
        }
        let count = if k == 3 {
            format!("n = {n}, 1 failed")
        } else {
            format!("n = {n}")
        };
        assert!(all.iter().any(|t| t.text == count), "no {count:?}");
    }
    let x_of = |s: StrategyName| {
        let mut b = rects(&svg, &hex(strategy_color(s)));
        b.sort_by(|a, b| a.x.total_cmp(&b.x));
        b[0].x
    };
    assert!(x_of(Fixed0) < x_of(Learned), "report order");
    // Four panel titles with c and a subscript T.
    assert_eq!(subscript_ts(&svg), 4);
    fs::remove_dir_all(dir).unwrap();
}

/// The width of an SVG, pixels.
fn svg_width(svg: &str) -> f64 {
    let open = &svg[svg.find("<svg").unwrap()..];
    let key = "width=\"";
    let start = open.find(key).unwrap() + key.len();
    open[start..start + open[start..].find('"').unwrap()]
        .parse()
        .unwrap()
}
