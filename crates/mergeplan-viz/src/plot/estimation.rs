//! The estimate of c over all `learned` trials of each true c: per true c, against time,
//! the mean over trials of each trial's posterior mean ĉ and its spread across trials (the
//! 10-90 % and 25-75 % ranges), the true c, and how many trials are still running.
//!
//! Trials end at different times (a trial stops some seconds after its merge), so the
//! statistics are taken on one time grid, the planner's step (read off the traces: the
//! median step between consecutive estimates), and a trial counts at a grid time from its
//! first to its last estimate only: a trial that ended says nothing about later times.
//! Where most trials have ended the few left are not the population any more (they are the
//! slow merges): each curve stops where fewer than [`EstimateSpread::min_running`] trials
//! remain, and the panel's lower strip shows the count n(t) with that threshold.

use super::{
    BLUE, C_T, DrawResult, FONT, LIGHT_BLUE, PlotError, Swatch, TRUE_RED, Trace, de, draw_caption,
    draw_legend_row, draw_text, driver_kind, register_fonts, titled,
};
use mergeplan::record::EstimatePoint;
use mergeplan::summary::quantile_sorted;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::Path;

/// Grid step when no trace has two estimates, s (the planner's default step).
pub const DEFAULT_GRID_STEP: f64 = 0.2;

/// Fewest trials a curve is drawn on (unless a c has fewer trials in all: then all of them).
pub const MIN_RUNNING: usize = 5;

/// Lower quantile of the outer band, across trials.
const OUTER_LO: f64 = 0.10;
/// Upper quantile of the outer band, across trials.
const OUTER_HI: f64 = 0.90;

/// The trials of one true c at one time of the grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpreadPoint {
    /// Time, s (a multiple of the grid step).
    pub time: f64,
    /// Trials running at `time`: with an estimate at or before it and one at or after it.
    pub running: usize,
    /// Mean over the running trials of their posterior mean of c.
    pub mean: f64,
    /// 10 % quantile across the running trials (R type 7).
    pub q10: f64,
    /// 25 % quantile across the running trials.
    pub q25: f64,
    /// 75 % quantile across the running trials.
    pub q75: f64,
    /// 90 % quantile across the running trials.
    pub q90: f64,
}

/// The estimate of c across the trials of one true c, on the common grid.
#[derive(Clone, Debug, PartialEq)]
pub struct EstimateSpread {
    /// The true c.
    pub c_true: f64,
    /// Trials with at least one finite estimate.
    pub trials: usize,
    /// Grid step, s.
    pub step: f64,
    /// Every grid time at which at least one trial runs, in time order.
    pub points: Vec<SpreadPoint>,
}

impl EstimateSpread {
    /// Fewest running trials at which the statistics are drawn: half of the trials, and at
    /// least [`MIN_RUNNING`] (all of them when there are fewer).
    pub fn min_running(&self) -> usize {
        self.trials.div_ceil(2).max(MIN_RUNNING.min(self.trials))
    }

    /// The points drawn: the first run of points with at least
    /// [`min_running`](Self::min_running) trials running.
    pub fn drawn(&self) -> &[SpreadPoint] {
        let k = self.min_running();
        let start = self
            .points
            .iter()
            .position(|p| p.running >= k)
            .unwrap_or(self.points.len());
        let len = self.points[start..]
            .iter()
            .take_while(|p| p.running >= k)
            .count();
        &self.points[start..start + len]
    }
}

/// The grid step of `traces`, s: the median step between consecutive estimates of a trial
/// (rounded to the microsecond, as times are sums of steps), or [`DEFAULT_GRID_STEP`] when
/// no trial has two.
pub fn grid_step(traces: &[Trace<'_>]) -> f64 {
    let mut steps: Vec<f64> = Vec::new();
    for (_, _, points) in traces {
        let mut times: Vec<f64> = points
            .iter()
            .map(|p| p.time)
            .filter(|t| t.is_finite())
            .collect();
        times.sort_by(f64::total_cmp);
        steps.extend(times.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 1e-9));
    }
    if steps.is_empty() {
        return DEFAULT_GRID_STEP;
    }
    steps.sort_by(f64::total_cmp);
    (steps[steps.len() / 2] * 1e6).round() / 1e6
}

/// One trial on the grid: its first grid index and its estimate at each index from there
/// to its last one (the latest estimate at or before the grid time); `None` without a
/// finite estimate.
fn on_grid(points: &[EstimatePoint], step: f64) -> Option<(usize, Vec<f64>)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.time.is_finite() && p.mean.is_finite())
        .map(|p| (p.time, p.mean))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let index = |t: f64| (t / step).round().max(0.0) as usize;
    let (k0, k1) = (index(pts.first()?.0), index(pts.last()?.0));
    let mut values = Vec::with_capacity(k1 - k0 + 1);
    let (mut j, mut current) = (0, pts[0].1);
    for k in k0..=k1 {
        while j < pts.len() && index(pts[j].0) <= k {
            current = pts[j].1;
            j += 1;
        }
        values.push(current);
    }
    Some((k0, values))
}

/// The spread of the estimate across trials, per true c (descending: cooperative first).
/// Deterministic whatever the order of `traces`: trials are taken in trial order.
pub fn estimate_spread(traces: &[Trace<'_>]) -> Vec<EstimateSpread> {
    let step = grid_step(traces);
    let mut cs: Vec<f64> = traces.iter().map(|t| t.1).collect();
    cs.sort_by(|a, b| b.total_cmp(a));
    cs.dedup();
    cs.into_iter()
        .filter_map(|c| {
            let mut mine: Vec<&Trace<'_>> = traces.iter().filter(|t| t.1 == c).collect();
            mine.sort_by_key(|t| t.0);
            let series: Vec<(usize, Vec<f64>)> =
                mine.iter().filter_map(|t| on_grid(t.2, step)).collect();
            if series.is_empty() {
                return None;
            }
            let end = series.iter().map(|(k0, v)| k0 + v.len()).max().unwrap_or(0);
            let points = (0..end)
                .filter_map(|k| {
                    let mut v: Vec<f64> = series
                        .iter()
                        .filter_map(|(k0, vals)| vals.get(k.checked_sub(*k0)?).copied())
                        .collect();
                    if v.is_empty() {
                        return None;
                    }
                    let mean = v.iter().sum::<f64>() / v.len() as f64;
                    v.sort_by(f64::total_cmp);
                    let q = |p: f64| quantile_sorted(&v, p).unwrap_or(f64::NAN);
                    Some(SpreadPoint {
                        time: k as f64 * step,
                        running: v.len(),
                        mean,
                        q10: q(OUTER_LO),
                        q25: q(0.25),
                        q75: q(0.75),
                        q90: q(OUTER_HI),
                    })
                })
                .collect();
            Some(EstimateSpread {
                c_true: c,
                trials: series.len(),
                step,
                points,
            })
        })
        .collect()
}

/// Panels per row of the figure.
const COLUMNS: usize = 3;
/// Size of one panel, pixels.
const PANEL: (u32, u32) = (820, 560);
/// Height of the figure's caption, pixels.
const CAPTION: u32 = 54;

/// The estimation figure over all trials into `path_stem.png` and `.svg`: one panel per true
/// c (cooperative first, at most three to a row), every panel on one time axis, from 0 to
/// the end of the longest trial. In each panel, against time, the mean over trials of the
/// posterior mean ĉ (line), the 10-90 % and 25-75 % ranges across trials (bands) and the
/// true c (red); below, the trials still running, n(t), and the threshold under which the
/// curves stop ([`EstimateSpread::min_running`]). `traces` holds one entry per trial.
pub fn estimation_over_trials(path_stem: &Path, traces: &[Trace<'_>]) -> Result<(), PlotError> {
    let spreads = estimate_spread(traces);
    if spreads.is_empty() {
        return Err(PlotError::NoData("no estimation trace".into()));
    }
    register_fonts()?;
    let step = spreads[0].step;
    // Shared by every panel: the end of the last trial's last step.
    let t_end = spreads
        .iter()
        .filter_map(|s| s.points.last())
        .map(|p| p.time + step)
        .fold(1.0, f64::max);
    let cols = spreads.len().min(COLUMNS);
    let rows = spreads.len().div_ceil(COLUMNS);
    let size = (PANEL.0 * cols as u32, PANEL.1 * rows as u32 + CAPTION);
    let caption = [
        format!(
            "ĉ: posterior mean of c in each learned trial, on the planner's {step} s grid. Line: \
             mean over the trials running at t; bands: {lo}-{hi} % and 25-75 % of them \
             (quantiles across trials).",
            lo = (100.0 * OUTER_LO).round(),
            hi = (100.0 * OUTER_HI).round(),
        ),
        format!(
            "A trial counts from its first to its last step. A curve stops where fewer than \
             half of its trials, or fewer than {MIN_RUNNING}, still run: the lower strips show \
             n(t) and that threshold."
        ),
    ];
    render_both!(path_stem, size, |root: &DrawingArea<_, Shift>| {
        root.fill(&WHITE).map_err(de)?;
        let (body, foot) = root.split_vertically(size.1 - CAPTION);
        draw_caption(&foot, &caption)?;
        let cells = body.split_evenly((rows, cols));
        for (cell, s) in cells.iter().zip(&spreads) {
            draw_spread_panel(cell, s, t_end)?;
        }
        Ok(())
    })
}

/// One true c: the estimate's mean and bands across trials over 0 to `t_end` s, and n(t).
fn draw_spread_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &EstimateSpread,
    t_end: f64,
) -> DrawResult {
    let c = s.c_true;
    let title = format!(
        "true {C_T} = {c} ({} trailing driver), n = {} trials",
        driver_kind(c),
        s.trials
    );
    let (legend, body) = titled(area, &title)?;
    let outer = LIGHT_BLUE.mix(0.35);
    let inner = LIGHT_BLUE.mix(0.8);
    let entries = [
        (
            Swatch::Box(outer),
            format!(
                "{:.0}-{:.0} % of trials",
                100.0 * OUTER_LO,
                100.0 * OUTER_HI
            ),
        ),
        (Swatch::Box(inner), "25-75 %".to_string()),
        (Swatch::Line(BLUE, 3), "mean ĉ over trials".to_string()),
        (Swatch::Line(TRUE_RED, 3), format!("true {C_T} = {c}")),
    ];
    draw_legend_row(&legend, &entries, 70)?;
    let (_, h) = body.dim_in_pixel();
    let (top, strip) = body.split_vertically(h - 150);
    let mut chart = ChartBuilder::on(&top)
        .margin(12)
        .margin_top(4)
        .margin_bottom(0)
        .x_label_area_size(30)
        .y_label_area_size(58)
        .build_cartesian_2d(0.0..t_end, 0.0..1.0)
        .map_err(de)?;
    chart
        .configure_mesh()
        .y_desc("posterior mean ĉ")
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(238, 238, 238))
        .x_max_light_lines(1)
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let drawn = s.drawn();
    let band = |lo: fn(&SpreadPoint) -> f64, hi: fn(&SpreadPoint) -> f64| -> Vec<(f64, f64)> {
        drawn
            .iter()
            .map(|p| (p.time, hi(p)))
            .chain(drawn.iter().rev().map(|p| (p.time, lo(p))))
            .collect()
    };
    chart
        .draw_series(std::iter::once(Polygon::new(
            band(|p| p.q10, |p| p.q90),
            outer.filled(),
        )))
        .map_err(de)?;
    chart
        .draw_series(std::iter::once(Polygon::new(
            band(|p| p.q25, |p| p.q75),
            inner.filled(),
        )))
        .map_err(de)?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, c), (t_end, c)],
            TRUE_RED.stroke_width(3),
        ))
        .map_err(de)?;
    chart
        .draw_series(LineSeries::new(
            drawn.iter().map(|p| (p.time, p.mean)),
            BLUE.stroke_width(3),
        ))
        .map_err(de)?;

    // n(t): a trial runs over [t, t + step) for each of its grid times t.
    let k = s.min_running();
    let mut chart = ChartBuilder::on(&strip)
        .margin(12)
        .margin_top(24)
        .x_label_area_size(44)
        .y_label_area_size(58)
        .build_cartesian_2d(0.0..t_end, 0.0..(s.trials as f64 * 1.15).max(1.0))
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("simulation time (s)")
        .y_desc("n(t)")
        .y_labels(3)
        .y_label_formatter(&|y: &f64| {
            if (y - y.round()).abs() < 1e-9 {
                format!("{y:.0}")
            } else {
                String::new()
            }
        })
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .x_max_light_lines(1)
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let mut steps: Vec<(f64, f64)> = Vec::new();
    for p in &s.points {
        let n = p.running as f64;
        steps.push((p.time, n));
        steps.push((p.time + s.step, n));
    }
    if let Some(last) = s.points.last() {
        steps.push((last.time + s.step, 0.0));
    }
    chart
        .draw_series(LineSeries::new(steps, BLACK.stroke_width(2)))
        .map_err(de)?;
    chart
        .draw_series(DashedLineSeries::new(
            [(0.0, k as f64), (t_end, k as f64)],
            6,
            5,
            BLUE.stroke_width(1),
        ))
        .map_err(de)?;
    let note = match drawn.last() {
        Some(p) if p.time + s.step < t_end - 1e-9 => {
            format!("curves end at {:.1} s: n(t) < {k} after", p.time)
        }
        Some(_) => format!("n(t) ≥ {k} throughout"),
        None => format!("never {k} trials at once: no curve"),
    };
    let (w, _) = strip.dim_in_pixel();
    draw_text(
        &strip,
        &note,
        (w as i32 - 12, 12),
        14,
        RGBColor(60, 60, 60),
        HPos::Right,
    )?;
    Ok(())
}
