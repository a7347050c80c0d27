//! The plots of a sweep: each metric of [`SweepTable`] against the first swept key, one
//! panel per true c (cooperative first), one line per strategy (coloured as in every plot)
//! and, with a second swept key, per value of it (dash pattern and marker), with the 95 %
//! intervals (quartiles for the time to merge) as error bars. Written as PNG and SVG.
//!
//! Every point is a marker, so a line of one point shows too; the lines' points at one
//! swept value sit a few pixels apart, so that equal values show every line's marker and
//! error bar side by side. The legend gives a swatch only to lines drawn: one without any
//! value of the plot's metric (a strategy that plans nothing, in the planning-time plot) is
//! listed as having no data, and one drawn in some panels only is named under the others.
//!
//! The x axis is logarithmic when the swept values are positive numbers spanning a factor
//! of 10 or more (tree-query or time budgets), linear for other numbers, and one evenly
//! spaced position per value for anything else (strings, booleans, arrays).

use crate::plot::{C_T, PlotError, draw_text, driver_kind, register_fonts, strategy_color};
use mergeplan::record::StrategyName;
use mergeplan::settings::value_label;
use mergeplan::sweep::{SweepRow, SweepTable};
use plotters::coord::Shift;
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::element::{Drawable, PointCollection};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

const FONT: &str = "sans-serif";

/// A metric of the sweep plots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepMetric {
    /// Close-approach rate (the paper's hard-brake indicator), %, with its Wilson 95 %
    /// interval.
    CloseApproach,
    /// Hard-brake rate (a main-lane driver braking at b_hard because of the ego), %, with
    /// its Wilson 95 % interval.
    HardBrake,
    /// Time to merge, median with the quartiles, s.
    TimeToMerge,
    /// Mean discounted return with its 95 % t interval.
    Return,
    /// Median planning time per step, ms (strategies that plan).
    PlanMs,
}

impl SweepMetric {
    /// Every metric, in file order.
    pub const ALL: [SweepMetric; 5] = [
        SweepMetric::CloseApproach,
        SweepMetric::HardBrake,
        SweepMetric::TimeToMerge,
        SweepMetric::Return,
        SweepMetric::PlanMs,
    ];

    /// The file stem of the metric's plot.
    pub fn stem(self) -> &'static str {
        match self {
            SweepMetric::CloseApproach => "sweep_close_approach",
            SweepMetric::HardBrake => "sweep_hard_brake",
            SweepMetric::TimeToMerge => "sweep_time_to_merge",
            SweepMetric::Return => "sweep_return",
            SweepMetric::PlanMs => "sweep_plan_ms",
        }
    }

    fn label(self) -> &'static str {
        match self {
            SweepMetric::CloseApproach => "close-approach rate (%), Wilson 95 % interval",
            SweepMetric::HardBrake => "hard-brake rate (%), Wilson 95 % interval",
            SweepMetric::TimeToMerge => "time to merge (s), median and quartiles",
            SweepMetric::Return => "mean discounted return, 95 % interval",
            SweepMetric::PlanMs => "planning time per step (ms), median",
        }
    }

    /// (low, value, high) of a row; `None` where the metric is undefined.
    fn of(self, r: &SweepRow) -> Option<(f64, f64, f64)> {
        match self {
            SweepMetric::CloseApproach => Some((
                100.0 * r.close_approach_ci95[0],
                100.0 * r.close_approach_rate,
                100.0 * r.close_approach_ci95[1],
            )),
            SweepMetric::HardBrake => Some((
                100.0 * r.hard_brake_ci95[0],
                100.0 * r.hard_brake_rate,
                100.0 * r.hard_brake_ci95[1],
            )),
            SweepMetric::TimeToMerge => r.time_to_merge.map(|q| (q.q25, q.median, q.q75)),
            SweepMetric::Return => {
                let [lo, hi] = r.return_ci95.unwrap_or([r.mean_return; 2]);
                Some((lo, r.mean_return, hi))
            }
            // Strategies without a planner (sidm) take no planning time: no line.
            SweepMetric::PlanMs => (r.plan_ms_median > 0.0).then_some((
                r.plan_ms_median,
                r.plan_ms_median,
                r.plan_ms_median,
            )),
        }
    }
}

/// How the swept values sit on the x axis.
#[derive(Clone, Debug, PartialEq)]
pub enum XAxis {
    /// Positive numbers spanning a factor of 10 or more.
    Log,
    /// Other numbers.
    Linear,
    /// One position (0, 1, ...) per value, labelled with the value.
    Categories(Vec<String>),
}

impl XAxis {
    /// The axis of the first swept key's values (in the order of the points).
    pub fn of(values: &[toml::Value]) -> XAxis {
        let nums: Option<Vec<f64>> = values.iter().map(number).collect();
        match nums {
            Some(v) if !v.is_empty() => {
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                if lo > 0.0 && hi / lo >= 10.0 {
                    XAxis::Log
                } else {
                    XAxis::Linear
                }
            }
            _ => {
                let mut labels: Vec<String> = Vec::new();
                for v in values {
                    let l = value_label(v);
                    if !labels.contains(&l) {
                        labels.push(l);
                    }
                }
                XAxis::Categories(labels)
            }
        }
    }

    /// The x coordinate of a value.
    fn x(&self, v: &toml::Value) -> f64 {
        match self {
            XAxis::Log | XAxis::Linear => number(v).unwrap_or(f64::NAN),
            XAxis::Categories(l) => {
                let label = value_label(v);
                l.iter().position(|x| *x == label).unwrap_or(0) as f64
            }
        }
    }
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) if f.is_finite() => Some(*f),
        _ => None,
    }
}

/// A line of the plots: a strategy and, with a second swept key, one of its values.
type Series = (StrategyName, Option<String>);

/// One line of a panel: its index in the figure's series and its points (x, lo, y, hi).
type Line = (usize, Vec<(f64, f64, f64, f64)>);

/// What every panel of a figure shares: the axis, its ticks, the lines and their styles.
struct Figure<'a> {
    table: &'a SweepTable,
    axis: XAxis,
    /// (x, label) of each swept value of the first key.
    ticks: Vec<(f64, String)>,
    /// Every line, in table order; its index picks its shift at a shared x.
    series: Vec<Series>,
    /// The second key's values (line style index).
    seconds: Vec<Option<String>>,
}

impl Figure<'_> {
    /// The lines of `metric` at true c `c`.
    fn lines(&self, metric: SweepMetric, c: f64) -> Vec<Line> {
        let mut out: Vec<Line> = Vec::new();
        for r in self.table.rows.iter().filter(|r| r.c_true == c) {
            let Some((lo, y, hi)) = metric.of(r) else {
                continue;
            };
            // An undefined value draws nothing; an undefined interval, no error bar.
            if !y.is_finite() {
                continue;
            }
            let (lo, hi) = (
                if lo.is_finite() { lo } else { y },
                if hi.is_finite() { hi } else { y },
            );
            let key = (r.strategy, r.values.get(1).map(value_label));
            let Some(i) = self.series.iter().position(|s| *s == key) else {
                continue;
            };
            let x = self.axis.x(&r.values[0]);
            if !x.is_finite() {
                continue;
            }
            match out.iter_mut().find(|(j, _)| *j == i) {
                Some(line) => line.1.push((x, lo, y, hi)),
                None => out.push((i, vec![(x, lo, y, hi)])),
            }
        }
        for l in &mut out {
            l.1.sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        out
    }

    /// Whether series `i` has a point of `metric` in some panel (panels at `cs`).
    fn drawn(&self, metric: SweepMetric, cs: &[f64], i: usize) -> bool {
        cs.iter()
            .any(|&c| self.lines(metric, c).iter().any(|(j, _)| *j == i))
    }

    fn style_index(&self, series: usize) -> usize {
        let second = &self.series[series].1;
        self.seconds.iter().position(|s| s == second).unwrap_or(0)
    }

    fn label(&self, series: usize) -> String {
        match &self.series[series] {
            (s, Some(v)) => format!("{s}, {}={v}", self.table.keys[1]),
            (s, None) => s.to_string(),
        }
    }
}

/// A number as a tick label: no trailing zeros (`300`, `0.25`).
fn tick_label(x: f64) -> String {
    let s = format!("{x:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Draws one plot per [`SweepMetric`] into `dir` (`sweep_*.png` and `.svg`); returns the
/// stems written.
pub fn sweep_plots(dir: &Path, t: &SweepTable) -> Result<Vec<PathBuf>, PlotError> {
    if t.rows.is_empty() || t.keys.is_empty() {
        return Err(PlotError::NoData("a sweep without results".into()));
    }
    register_fonts()?;
    let first: Vec<toml::Value> = t.rows.iter().map(|r| r.values[0].clone()).collect();
    let axis = XAxis::of(&first);
    let mut ticks: Vec<(f64, String)> = Vec::new();
    for v in &first {
        let x = axis.x(v);
        if !ticks.iter().any(|(y, _)| *y == x) {
            let label = match axis {
                XAxis::Categories(_) => value_label(v),
                XAxis::Log | XAxis::Linear => tick_label(x),
            };
            ticks.push((x, label));
        }
    }
    let (mut series, mut seconds, mut cs) = (Vec::new(), Vec::new(), Vec::new());
    for r in &t.rows {
        let key: Series = (r.strategy, r.values.get(1).map(value_label));
        if !seconds.contains(&key.1) {
            seconds.push(key.1.clone());
        }
        if !series.contains(&key) {
            series.push(key);
        }
        if !cs.contains(&r.c_true) {
            cs.push(r.c_true);
        }
    }
    cs.sort_by(|a: &f64, b| b.total_cmp(a));
    let fig = Figure {
        table: t,
        axis,
        ticks,
        series,
        seconds,
    };
    std::fs::create_dir_all(dir).map_err(|e| PlotError::Draw {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let legend_rows = fig.series.len().div_ceil(LEGEND_COLUMNS) as u32;
    let size = (
        (620 * cs.len() as u32).max(900),
        460 + NOTE_ROW + LEGEND_ROW * legend_rows + 16,
    );
    let mut stems = Vec::new();
    for metric in SweepMetric::ALL {
        let stem = dir.join(metric.stem());
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        let (png_tmp, svg_tmp) = (tmp_path(&png), tmp_path(&svg));
        {
            let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
            let drawn =
                draw_figure(&root, &fig, metric, &cs).and_then(|()| root.present().map_err(de));
            finish(&png_tmp, &png, drawn)?;
        }
        {
            let root = SVGBackend::new(&svg_tmp, size).into_drawing_area();
            let drawn =
                draw_figure(&root, &fig, metric, &cs).and_then(|()| root.present().map_err(de));
            finish(&svg_tmp, &svg, drawn)?;
        }
        stems.push(stem);
    }
    Ok(stems)
}

/// Legend entries per row of the legend strip.
const LEGEND_COLUMNS: usize = 4;
/// Height of one legend row, pixels.
const LEGEND_ROW: u32 = 24;

/// One figure: a panel per true c, and the legend in a strip below them (off the data).
fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure<'_>,
    metric: SweepMetric,
    cs: &[f64],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(de)?;
    let (w, h) = root.dim_in_pixel();
    let legend_rows = fig.series.len().div_ceil(LEGEND_COLUMNS) as u32;
    let (top, legend) = root.split_vertically(h - LEGEND_ROW * legend_rows - 16);
    let panels = top.split_evenly((1, cs.len()));
    for (area, &c) in panels.iter().zip(cs) {
        draw_panel(area, fig, metric, c, cs)?;
    }
    let col_w = (w as i32 - 40) / LEGEND_COLUMNS as i32;
    for i in 0..fig.series.len() {
        let (row, col) = ((i / LEGEND_COLUMNS) as i32, (i % LEGEND_COLUMNS) as i32);
        let (x, y) = (30 + col * col_w, 8 + row * LEGEND_ROW as i32 + 8);
        if !fig.drawn(metric, cs, i) {
            // Listed so that nobody looks for it, but with no swatch: nothing of it is drawn.
            let text = format!("{}: no data", fig.label(i));
            draw_text(&legend, &text, (x + 36, y), 15, NO_DATA, HPos::Left)?;
            continue;
        }
        let color = strategy_color(fig.series[i].0);
        let style = fig.style_index(i);
        let dash = if style == 0 { 28 } else { 4 + 4 * style as i32 };
        let mut x0 = x;
        while x0 < x + 28 {
            let x1 = (x0 + dash).min(x + 28);
            legend
                .draw(&PathElement::new(
                    vec![(x0, y), (x1, y)],
                    color.stroke_width(2),
                ))
                .map_err(de)?;
            x0 = x1 + 5;
        }
        legend
            .draw(&marker(style, (x + 14, y), color))
            .map_err(de)?;
        draw_text(&legend, &fig.label(i), (x + 36, y), 15, BLACK, HPos::Left)?;
    }
    Ok(())
}

/// Colour of the text that names what has no data.
const NO_DATA: RGBColor = RGBColor(110, 110, 110);

/// Horizontal distance between neighbouring lines' points at one swept value, pixels: wider
/// than a marker, so that equal values of two lines show both markers and both error bars
/// side by side instead of one over the other.
const DODGE_PX: f64 = 11.0;

/// Height under each panel for its note of the lines without data there, pixels.
const NOTE_ROW: u32 = 20;

/// The marker of line style `style` at pixel or data position `at`.
fn marker<C: Clone + 'static, DB: DrawingBackend>(
    style: usize,
    at: C,
    color: RGBColor,
) -> DynElement<'static, DB, C>
where
    Circle<C, i32>: Drawable<DB>,
    TriangleMarker<C, i32>: Drawable<DB>,
    Cross<C, i32>: Drawable<DB>,
    for<'b> &'b Circle<C, i32>: PointCollection<'b, C>,
    for<'b> &'b TriangleMarker<C, i32>: PointCollection<'b, C>,
    for<'b> &'b Cross<C, i32>: PointCollection<'b, C>,
{
    match style % 3 {
        0 => Circle::new(at, 4, color.filled()).into_dyn(),
        1 => TriangleMarker::new(at, 5, color.filled()).into_dyn(),
        _ => Cross::new(at, 5, color.stroke_width(2)).into_dyn(),
    }
}

fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// `dir/.name.tmp.ext`: drawn there, then renamed, so a reader never sees half a plot.
fn tmp_path(path: &Path) -> PathBuf {
    let name = |p: Option<&std::ffi::OsStr>| p.map(|n| n.to_string_lossy().into_owned());
    let stem = name(path.file_stem()).unwrap_or_default();
    let ext = name(path.extension()).unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp.{ext}"))
}

fn finish(tmp: &Path, path: &Path, drawn: Result<(), String>) -> Result<(), PlotError> {
    let err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    drawn.map_err(err)?;
    std::fs::rename(tmp, path).map_err(|e| err(e.to_string()))
}

/// One panel: the lines of `metric` at true c `c` (`cs`: every panel's c), its title above,
/// and under it the lines drawn elsewhere that have no data here.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure<'_>,
    metric: SweepMetric,
    c: f64,
    cs: &[f64],
) -> Result<(), String> {
    let lines = fig.lines(metric, c);
    let (mut x_lo, mut x_hi) = fig
        .ticks
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(x, _)| {
            (a.min(x), b.max(x))
        });
    if !x_lo.is_finite() {
        (x_lo, x_hi) = (0.0, 1.0);
    }
    let (mut y_lo, mut y_hi) = lines
        .iter()
        .flat_map(|l| l.1.iter())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.1), b.max(p.3))
        });
    if !y_lo.is_finite() {
        (y_lo, y_hi) = (0.0, 1.0);
    }
    match metric {
        SweepMetric::CloseApproach | SweepMetric::HardBrake => (y_lo, y_hi) = (0.0, 100.0),
        SweepMetric::PlanMs => y_lo = 0.0,
        SweepMetric::TimeToMerge | SweepMetric::Return => {}
    }
    let pad = if matches!(metric, SweepMetric::CloseApproach | SweepMetric::HardBrake) {
        2.0
    } else {
        ((y_hi - y_lo) * 0.08).max(1e-3)
    };
    let y = (y_lo - pad)..(y_hi + pad);
    let title = format!("true {C_T} = {c} ({} trailing driver)", driver_kind(c));
    let (w, h) = area.dim_in_pixel();
    let (head, rest) = area.split_vertically(34);
    let (body, foot) = rest.split_vertically(h - 34 - NOTE_ROW);
    draw_text(&head, &title, (w as i32 / 2, 20), 20, BLACK, HPos::Center)?;
    // Lines drawn in other panels but not in this one: said under it.
    let missing: Vec<String> = (0..fig.series.len())
        .filter(|&i| fig.drawn(metric, cs, i) && !lines.iter().any(|(j, _)| *j == i))
        .map(|i| fig.label(i))
        .collect();
    if !missing.is_empty() {
        let note = format!("no data in this panel: {}", missing.join(", "));
        draw_text(&foot, &note, (w as i32 / 2, 8), 14, NO_DATA, HPos::Center)?;
    }
    let builder = |area| {
        let mut b = ChartBuilder::on(area);
        b.margin(14)
            .margin_top(4)
            .x_label_area_size(46)
            .y_label_area_size(62);
        b
    };
    let xs: Vec<f64> = fig.ticks.iter().map(|t| t.0).collect();
    match fig.axis {
        XAxis::Log => {
            let (a, b) = (x_lo / 1.3, x_hi * 1.3);
            let chart = builder(&body)
                .build_cartesian_2d((a..b).log_scale(), y)
                .map_err(de)?;
            let width = chart.plotting_area().dim_in_pixel().0.max(1) as f64;
            let per_px = (b / a).log10() / width;
            let logs: Vec<f64> = xs.iter().map(|x| x.log10()).collect();
            let d = dodge(fig.series.len(), &logs, per_px);
            let shift = move |i: usize, x: f64| x * 10f64.powf(per_px * d(i));
            draw_lines(&body, chart, fig, &lines, metric, shift)
        }
        XAxis::Linear | XAxis::Categories(_) => {
            let span = if x_hi > x_lo { x_hi - x_lo } else { 1.0 };
            let (a, b) = (x_lo - 0.12 * span, x_hi + 0.12 * span);
            let chart = builder(&body).build_cartesian_2d(a..b, y).map_err(de)?;
            let width = chart.plotting_area().dim_in_pixel().0.max(1) as f64;
            let per_px = (b - a) / width;
            let d = dodge(fig.series.len(), &xs, per_px);
            let shift = move |i: usize, x: f64| x + per_px * d(i);
            draw_lines(&body, chart, fig, &lines, metric, shift)
        }
    }
}

/// The horizontal offset of line `i` of `n` at a swept value, pixels: [`DODGE_PX`] between
/// neighbours, centred on the value, narrowed where the swept values (`xs`, in axis units of
/// `per_px` per pixel) sit so close that the lines of one value would reach the next.
fn dodge(n: usize, xs: &[f64], per_px: f64) -> impl Fn(usize) -> f64 + Copy {
    let mut sorted = xs.to_vec();
    sorted.sort_by(f64::total_cmp);
    let gap_px = sorted
        .windows(2)
        .map(|w| (w[1] - w[0]) / per_px)
        .filter(|g| *g > 0.0)
        .fold(f64::INFINITY, f64::min);
    let spacing = DODGE_PX.min(0.7 * gap_px / n.max(1) as f64);
    let centre = (n.max(1) - 1) as f64 / 2.0;
    move |i: usize| spacing * (i as f64 - centre)
}

fn draw_lines<'a, DB: DrawingBackend + 'a, X>(
    area: &DrawingArea<DB, Shift>,
    mut chart: ChartContext<'a, DB, Cartesian2d<X, plotters::coord::types::RangedCoordf64>>,
    fig: &Figure<'_>,
    lines: &[Line],
    metric: SweepMetric,
    shift: impl Fn(usize, f64) -> f64,
) -> Result<(), String>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    // The x axis is labelled at the swept values only (a log axis' own ticks crowd).
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        // A log axis draws one label of its own even with no labels asked for.
        .x_label_formatter(&|_| String::new())
        .x_desc(fig.table.keys[0].as_str())
        .y_desc(metric.label())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let (y_range, base) = (chart.y_range(), area.get_base_pixel());
    for (x, label) in &fig.ticks {
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(*x, y_range.start), (*x, y_range.end)],
                RGBColor(225, 225, 225).stroke_width(1),
            )))
            .map_err(de)?;
        let (px, py) = chart.backend_coord(&(*x, y_range.start));
        let at = (px - base.0, py - base.1 + 6);
        let style = (FONT, 15)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Center, VPos::Top));
        area.draw(&Text::new(label.clone(), at, style))
            .map_err(de)?;
    }
    for (series, points) in lines {
        let i = *series;
        let color = strategy_color(fig.series[i].0);
        let style_index = fig.style_index(i);
        let stroke = color.stroke_width(2);
        let pts: Vec<(f64, f64)> = points.iter().map(|p| (shift(i, p.0), p.2)).collect();
        if style_index == 0 {
            chart
                .draw_series(LineSeries::new(pts.clone(), stroke))
                .map_err(de)?;
        } else {
            chart
                .draw_series(DashedLineSeries::new(
                    pts.clone(),
                    4 + 4 * style_index as u32,
                    5,
                    stroke,
                ))
                .map_err(de)?;
        }
        // Error bars: the interval in data coordinates, caps 8 pixels wide.
        chart
            .draw_series(points.iter().map(|p| {
                PathElement::new(
                    vec![(shift(i, p.0), p.1), (shift(i, p.0), p.3)],
                    color.stroke_width(1),
                )
            }))
            .map_err(de)?;
        chart
            .draw_series(
                points
                    .iter()
                    .flat_map(|p| [(shift(i, p.0), p.1), (shift(i, p.0), p.3)])
                    .map(|at| {
                        EmptyElement::at(at)
                            + PathElement::new(vec![(-4, 0), (4, 0)], color.stroke_width(1))
                    }),
            )
            .map_err(de)?;
        chart
            .draw_series(pts.iter().map(|&at| marker(style_index, at, color)))
            .map_err(de)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use toml::Value::*;

    #[test]
    fn budgets_get_a_log_axis_and_words_get_categories() {
        assert_eq!(
            XAxis::of(&[Integer(100), Integer(300), Integer(1000)]),
            XAxis::Log
        );
        assert_eq!(XAxis::of(&[Float(0.5), Float(2.0)]), XAxis::Linear);
        assert_eq!(XAxis::of(&[Integer(0), Integer(1000)]), XAxis::Linear);
        let cat = XAxis::of(&[
            String("hold".into()),
            String("commit".into()),
            String("hold".into()),
        ]);
        assert_eq!(cat, XAxis::Categories(vec!["hold".into(), "commit".into()]));
        assert_eq!(cat.x(&String("commit".into())), 1.0);
    }
}
