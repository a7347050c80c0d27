//! The estimation figure over all trials: statistics on one time grid, a trial counted only
//! while it runs, every true c on one time axis, and the curves where the numbers put them.

use crate::svg::{polylines_of_width, subscript_ts, texts};
use mergeplan::record::EstimatePoint;
use mergeplan_viz::plot::{
    DEFAULT_GRID_STEP, Trace, estimate_spread, estimation_over_trials, grid_step,
};
use std::fs;

/// A trial's estimate held at `mean` for `steps` planner steps of 0.2 s, its times summed
/// step by step as a trial's clock sums them (so 9.600000000000001, not 9.6).
fn trace(mean: f64, steps: usize) -> Vec<EstimatePoint> {
    let mut t = 0.0;
    (0..=steps)
        .map(|i| {
            if i > 0 {
                t += 0.2;
            }
            EstimatePoint {
                time: t,
                mean,
                q05: (mean - 0.2).max(0.0),
                q95: (mean + 0.2).min(1.0),
                driver: None,
            }
        })
        .collect()
}

/// c = 1: twelve trials of 5 s, each its own constant estimate 0.55 + 0.03 i (mean 0.715).
/// c = 0: three trials of 10 s at 0.1 and three of 4 s at 0.4.
fn study() -> Vec<(u64, f64, Vec<EstimatePoint>)> {
    let mut out = Vec::new();
    for i in 0..12u64 {
        out.push((2 * i + 1, 1.0, trace(0.55 + 0.03 * i as f64, 25)));
    }
    for i in 0..6u64 {
        let (mean, steps) = if i < 3 { (0.1, 50) } else { (0.4, 20) };
        out.push((2 * i, 0.0, trace(mean, steps)));
    }
    out
}

fn traces(s: &[(u64, f64, Vec<EstimatePoint>)]) -> Vec<Trace<'_>> {
    s.iter().map(|(i, c, p)| (*i, *c, p.as_slice())).collect()
}

#[test]
fn the_spread_counts_a_trial_only_while_it_runs() {
    let s = study();
    let t = traces(&s);
    assert!((grid_step(&t) - 0.2).abs() < 1e-12, "{}", grid_step(&t));
    let spreads = estimate_spread(&t);
    assert_eq!(spreads.len(), 2);
    let (coop, non) = (&spreads[0], &spreads[1]);
    assert_eq!((coop.c_true, coop.trials), (1.0, 12));
    assert_eq!((non.c_true, non.trials), (0.0, 6));
    // c = 1: every trial runs to 5 s; the mean and quantiles of 0.55, 0.58, ..., 0.88.
    assert_eq!(coop.points.len(), 26);
    let p = coop.points[10];
    assert_eq!(p.running, 12);
    assert!((p.time - 2.0).abs() < 1e-9);
    assert!((p.mean - 0.715).abs() < 1e-9, "{p:?}");
    // R type 7 over 12 values spaced 0.03: q10 at h = 1.1, q25 at 2.75, q75 at 8.25.
    assert!((p.q10 - (0.55 + 0.03 * 1.1)).abs() < 1e-9, "{p:?}");
    assert!((p.q25 - (0.55 + 0.03 * 2.75)).abs() < 1e-9, "{p:?}");
    assert!((p.q75 - (0.55 + 0.03 * 8.25)).abs() < 1e-9, "{p:?}");
    assert!((p.q90 - (0.55 + 0.03 * 9.9)).abs() < 1e-9, "{p:?}");
    assert_eq!(coop.drawn().len(), 26);
    // c = 0: six trials to 4 s, three after. An ended trial contributes nothing: after 4 s
    // the mean is the long trials' 0.1, not 0.25 as if the short ones held their last value.
    assert_eq!(non.points.len(), 51);
    assert!(non.points[..=20].iter().all(|p| p.running == 6));
    assert!(non.points[21..].iter().all(|p| p.running == 3));
    assert!((non.points[20].mean - 0.25).abs() < 1e-9);
    assert!((non.points[20].q25 - 0.1).abs() < 1e-9 && (non.points[20].q75 - 0.4).abs() < 1e-9);
    assert!((non.points[30].mean - 0.1).abs() < 1e-9);
    // Half of six is three, but never fewer than five: the curve ends at 4 s.
    assert_eq!(non.min_running(), 5);
    let drawn = non.drawn();
    assert_eq!(drawn.len(), 21);
    assert!((drawn[20].time - 4.0).abs() < 1e-9);
    // The order of the traces changes nothing, to the bit.
    let mut reversed = t.clone();
    reversed.reverse();
    assert_eq!(estimate_spread(&reversed), spreads);
    // One estimate per trial: no step to read off, the planner's default.
    let single = [EstimatePoint {
        time: 0.0,
        mean: 0.5,
        q05: 0.1,
        q95: 0.9,
        driver: None,
    }];
    assert_eq!(grid_step(&[(0, 1.0, &single[..])]), DEFAULT_GRID_STEP);
}

#[test]
fn the_estimation_figure_draws_every_trial_of_each_c_on_one_time_axis() {
    let dir = std::env::temp_dir().join(format!("mergeplan-estimation-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let stem = dir.join("estimation");
    let s = study();
    estimation_over_trials(&stem, &traces(&s)).unwrap();
    assert!(stem.with_extension("png").exists());
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    let all = texts(&svg);
    let has = |t: &str| all.iter().any(|x| x.text.contains(t));
    for t in [
        "n = 12 trials",
        "n = 6 trials",
        "10-90 % of trials",
        "25-75 %",
    ] {
        assert!(has(t), "no text {t:?}");
    }
    // Titles ("true c_T = 1 ...") and legends ("true c_T = 1") write c with a subscript T.
    assert!(subscript_ts(&svg) >= 4, "{}", subscript_ts(&svg));

    // The true c, a red line across each panel's chart: the same length in both panels,
    // which share one time axis, from 0 to the end of the longest trial (10 s + a step).
    let mut red: Vec<Vec<(f64, f64)>> = polylines_of_width(&svg, "#D62728", "3")
        .into_iter()
        .filter(|l| l.len() == 2 && l[1].0 - l[0].0 > 100.0)
        .collect();
    red.sort_by(|a, b| a[0].0.total_cmp(&b[0].0));
    assert_eq!(red.len(), 2, "{red:?}");
    let len = |l: &[(f64, f64)]| l[1].0 - l[0].0;
    assert!((len(&red[0]) - len(&red[1])).abs() <= 1.0, "{red:?}");
    let t_end = 10.2;
    let x_of = |panel: usize, t: f64| red[panel][0].0 + t / t_end * len(&red[panel]);
    // Panels of one row share their y axis: c = 1 is the left panel's red line, c = 0 the
    // right one's.
    let (y1, y0) = (red[0][0].1, red[1][0].1);
    let y_of = |c: f64| y0 + c * (y1 - y0);

    // The mean over trials: blue, 3 px, one curve per panel.
    let mut means: Vec<Vec<(f64, f64)>> = polylines_of_width(&svg, "#1F77B4", "3")
        .into_iter()
        .filter(|l| l.len() > 2)
        .collect();
    means.sort_by(|a, b| a[0].0.total_cmp(&b[0].0));
    assert_eq!(means.len(), 2, "{means:?}");
    let near = |a: f64, b: f64| (a - b).abs() <= 1.5;
    // c = 1: at 0.715 from 0 to 5 s, the end of every trial.
    let m = &means[0];
    assert!(
        m.iter().all(|p| near(p.1, y_of(0.715))),
        "{m:?} vs {}",
        y_of(0.715)
    );
    assert!(near(m[0].0, x_of(0, 0.0)) && near(m[m.len() - 1].0, x_of(0, 5.0)));
    // c = 0: at 0.25 from 0 to 4 s, where fewer than five of the six trials still run.
    let m = &means[1];
    assert!(
        m.iter().all(|p| near(p.1, y_of(0.25))),
        "{m:?} vs {}",
        y_of(0.25)
    );
    assert!(near(m[0].0, x_of(1, 0.0)) && near(m[m.len() - 1].0, x_of(1, 4.0)));
    assert!(has("curves end at 4.0 s: n(t) < 5 after"));
    assert!(has("curves end at 5.0 s: n(t) < 6 after"));
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_example_trials_share_one_time_axis() {
    use mergeplan_viz::plot::estimation_pair;
    let dir = std::env::temp_dir().join(format!("mergeplan-example-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let stem = dir.join("estimation_example");
    // A 4 s and a 10 s trial.
    let (short, long) = (trace(0.8, 20), trace(0.2, 50));
    estimation_pair(&stem, &[(1, 1.0, &short), (0, 0.0, &long)]).unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    // The true c spans each panel's time axis: equal lengths, one axis.
    let mut red: Vec<Vec<(f64, f64)>> = polylines_of_width(&svg, "#D62728", "3")
        .into_iter()
        .filter(|l| l.len() == 2 && l[1].0 - l[0].0 > 100.0)
        .collect();
    red.sort_by(|a, b| a[0].0.total_cmp(&b[0].0));
    assert_eq!(red.len(), 2, "{red:?}");
    assert!(((red[0][1].0 - red[0][0].0) - (red[1][1].0 - red[1][0].0)).abs() <= 1.0);
    // The short trial's estimate ends 4/10 of the way along it.
    let mean = polylines_of_width(&svg, "#1F77B4", "3")
        .into_iter()
        .find(|l| l.len() == short.len())
        .unwrap();
    let along = (mean[mean.len() - 1].0 - red[0][0].0) / (red[0][1].0 - red[0][0].0);
    assert!((along - 0.4).abs() < 0.01, "{along}");
    assert!(subscript_ts(&svg) >= 2);
    fs::remove_dir_all(dir).unwrap();
}
