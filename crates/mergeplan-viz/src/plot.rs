//! Plots of the experiment, each written as PNG and SVG ([`experiment_plots`] writes the
//! [`EXPERIMENT_PLOTS`]): the estimate of c over every `learned` trial, per true c its mean
//! and spread across trials against time on one time grid ([`estimation_over_trials`], the
//! paper's Fig. 3); single trials' estimates side by side ([`estimation_pair`]) and one
//! trial's estimate (with a learned driver also each learned parameter's mean, 90 % band and
//! true value, [`estimation_single`]); the headline table's close-approach and hard-brake
//! rates per strategy and true c as bars with their Wilson intervals ([`hard_brake_bars`]);
//! and the distributions of minimum time-to-collision and of time to merge per strategy, one
//! panel per true c, as box plots with the trials drawn as points (at most
//! [`MAX_POINTS_PER_BOX`] per box) and the rates written above each box. Failed trials are
//! left out of every statistic; the box plots count them in each panel's title and under
//! each box, the bars under each bar.
//! Labels write the trailing driver's cooperation as c with a subscript T ([`C_T`]).
//!
//! DejaVu Sans is compiled into the binary (the `dejavu` crate) and registered with plotters
//! by [`register_fonts`] (every plotting function calls it), so text renders on a machine
//! with no system fonts.
//!
//! ```no_run
//! use mergeplan::record::EstimatePoint;
//! let trace: Vec<EstimatePoint> = (0..40)
//!     .map(|i| EstimatePoint { time: i as f64 * 0.2, mean: 0.8, q05: 0.6, q95: 0.95, driver: None })
//!     .collect();
//! // Writes /tmp/estimate.png and /tmp/estimate.svg.
//! mergeplan_viz::plot::estimation_single(std::path::Path::new("/tmp/estimate"), &trace, 1.0).unwrap();
//! ```

use mergeplan::experiment_config::splitmix64;
use mergeplan::record::{
    DRIVER_PARAM_NAMES, EstimatePoint, EstimateRow, FailedRow, StrategyName, TrialRecord,
};
use mergeplan::report::{DrawPlots, plot_inputs};
use mergeplan::store::{PLOTS_DIR, StoreError};
use mergeplan::summary::Quartiles;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// Floor of the logarithmic minimum-TTC axis, s: smaller values (a collision has TTC 0) are
/// drawn at the floor.
pub const TTC_AXIS_MIN: f64 = 0.1;

/// Ceiling of the logarithmic minimum-TTC axis, s: larger finite values are drawn at the
/// ceiling; infinite ones (the cars never closed on each other) get a row of their own above
/// it. The axis is logarithmic because both ends matter: 1 to 10 s is where safety is
/// decided, while with a cooperative driver most trials' minima lie between a minute and
/// hours, and the strategies differ there (a linear axis capped at 20 s drew them all on
/// the cap).
pub const TTC_AXIS_MAX: f64 = 1.0e4;

/// Height of the infinite-TTC row, in log10 seconds: a decade above the ceiling, so that
/// its tick is as far from the ceiling's as the decades' ticks are from each other.
const TTC_INF_ROW: f64 = 5.0;

/// Where the axis breaks between the ceiling and the infinite row, in log10 seconds.
const TTC_AXIS_BREAK: f64 = 4.5;

/// Where a minimum TTC (s) is drawn on the logarithmic axis, in log10 seconds.
fn ttc_axis(ttc: f64) -> f64 {
    if ttc == f64::INFINITY {
        TTC_INF_ROW
    } else {
        ttc.clamp(TTC_AXIS_MIN, TTC_AXIS_MAX).log10()
    }
}

/// Tick label of the logarithmic TTC axis at `y` log10 seconds: the decades up to the
/// ceiling; nothing in between (the infinite row's label is drawn larger, on its own).
fn ttc_tick(y: f64) -> String {
    let d = y.round();
    if (y - d).abs() > 1e-6 || d < TTC_AXIS_MIN.log10() - 1e-9 || d > TTC_AXIS_MAX.log10() + 1e-9 {
        return String::new();
    }
    let v = 10f64.powi(d as i32);
    if v < 1.0 {
        format!("{v}")
    } else {
        format!("{v:.0}")
    }
}

/// Trials drawn as points per box at most; above this an evenly spaced subset is drawn.
pub const MAX_POINTS_PER_BOX: usize = 400;

/// Plotting errors.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlotError {
    /// The embedded font could not be registered.
    #[error("cannot register the embedded DejaVu Sans font")]
    Font,
    /// Nothing to plot.
    #[error("nothing to plot: {0}")]
    NoData(String),
    /// A drawing backend error (file not writable, encoder failure, ...).
    #[error("cannot draw {path}: {message}")]
    Draw {
        /// Output file.
        path: PathBuf,
        /// Backend message.
        message: String,
    },
}

/// Registers DejaVu Sans as plotters' `sans-serif` family (the replay view's
/// [`mergeplan_replay::render::register_fonts`], shared so that both register it once).
pub fn register_fonts() -> Result<(), PlotError> {
    mergeplan_replay::render::register_fonts().map_err(|_| PlotError::Font)
}

const FONT: &str = "sans-serif";
const BLUE: RGBColor = RGBColor(31, 119, 180);
const LIGHT_BLUE: RGBColor = RGBColor(140, 185, 225);
const TRUE_RED: RGBColor = RGBColor(214, 39, 40);

/// How a title names the trailing driver of true cooperation `c`.
pub(crate) fn driver_kind(c: f64) -> &'static str {
    if c >= 0.5 {
        "cooperative"
    } else {
        "non-cooperative"
    }
}

/// Colour of a strategy, the same in every plot.
pub fn strategy_color(s: StrategyName) -> RGBColor {
    match s {
        StrategyName::Learned => RGBColor(31, 119, 180),
        StrategyName::Fixed0 => RGBColor(44, 160, 44),
        StrategyName::Fixed1 => RGBColor(255, 127, 14),
        // From fixed0's green (C = 0) to fixed1's orange (C = 1).
        StrategyName::Fixed(c) => {
            let (a, b) = ((44.0, 160.0, 44.0), (255.0, 127.0, 14.0));
            let t = c.value();
            let mix = |x: f64, y: f64| (x + t * (y - x)).round() as u8;
            RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
        }
        StrategyName::Oracle => RGBColor(148, 103, 189),
        StrategyName::Sidm => RGBColor(140, 86, 75),
        StrategyName::OracleFull => RGBColor(227, 119, 194),
        StrategyName::LearnedSwitching => RGBColor(23, 190, 207),
    }
}

type DrawResult = Result<(), String>;

fn de<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// How a label writes the trailing driver's cooperation level: every plot draws it as c with
/// a subscript T (plotters lays out no subscripts of its own, so the plots set the T smaller
/// and lower themselves).
pub const C_T: &str = "c_T";

/// `text` in runs of plain text and subscripts: every [`C_T`] becomes the `c` (closing the
/// plain run before it) and a subscript `T`.
fn text_runs(text: &str) -> Vec<(&str, bool)> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(C_T) {
        out.push((&rest[..i + 1], false));
        out.push((&rest[i + 2..i + 3], true));
        rest = &rest[i + 3..];
    }
    if !rest.is_empty() {
        out.push((rest, false));
    }
    out
}

/// Font size of a subscript to text of `size` pixels.
fn subscript_size(size: u32) -> u32 {
    (size * 7).div_ceil(10)
}

/// Each run of `text` at `size` pixels: its text without leading blanks, its subscript flag,
/// its font, where it starts (after the blanks) and where it ends, from the start of the
/// text, in pixels. The blanks are measured and skipped, not drawn: an SVG viewer drops
/// leading white space inside a `<text>`, which would glue a subscript to the next word.
type Run<'a> = (&'a str, bool, FontDesc<'static>, i32, i32);

fn layout_runs(text: &str, size: u32) -> Result<Vec<Run<'_>>, String> {
    let width = |s: &str, font: &FontDesc<'_>| -> Result<i32, String> {
        if s.is_empty() {
            return Ok(0);
        }
        Ok(font.box_size(s).map_err(de)?.0 as i32)
    };
    let mut x = 0;
    let mut out = Vec::new();
    for (run, sub) in text_runs(text) {
        let font = FontDesc::new(
            FontFamily::from(FONT),
            if sub { subscript_size(size) } else { size } as f64,
            FontStyle::Normal,
        );
        let trimmed = run.trim_start_matches(' ');
        let blanks = (run.len() - trimmed.len()) as i32;
        if blanks > 0 {
            // A blank's advance: the width it adds between two letters.
            x += blanks * (width("x x", &font)? - width("xx", &font)?);
        }
        let w = width(trimmed, &font)?;
        out.push((trimmed, sub, font, x, x + w));
        x += w;
        if sub {
            // A subscript keeps a little room from what follows it, as in typeset formulas.
            x += (size as i32 + 5) / 10;
        }
    }
    Ok(out)
}

/// Width of `text` as [`draw_text`] draws it at `size` pixels.
pub(crate) fn text_width(text: &str, size: u32) -> Result<i32, String> {
    Ok(layout_runs(text, size)?.last().map_or(0, |r| r.4))
}

/// A figure's caption: its lines in `area`, one every 20 pixels, in the caption's grey.
pub(crate) fn draw_caption<DB: DrawingBackend, S: AsRef<str>>(
    area: &DrawingArea<DB, Shift>,
    lines: &[S],
) -> DrawResult {
    for (k, line) in lines.iter().enumerate() {
        let y = 14 + 20 * k as i32;
        draw_text(
            area,
            line.as_ref(),
            (12, y),
            14,
            RGBColor(60, 60, 60),
            HPos::Left,
        )?;
    }
    Ok(())
}

/// Draws `text` at `size` pixels in `color`, vertically centred on `at.1` and left of,
/// centred on or right of `at.0` by `h`, with every [`C_T`] as c with a subscript T.
pub(crate) fn draw_text<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    at: (i32, i32),
    size: u32,
    color: RGBColor,
    h: HPos,
) -> DrawResult {
    let runs = layout_runs(text, size)?;
    let total = runs.last().map_or(0, |r| r.4);
    let x0 = match h {
        HPos::Left => at.0,
        HPos::Center => at.0 - total / 2,
        HPos::Right => at.0 - total,
    };
    // The subscript's centre sits a third of the text's size below the text's centre.
    let drop = (size as i32 + 1) / 3;
    for (run, sub, font, start, _) in runs {
        if run.is_empty() {
            continue;
        }
        let y = if sub { at.1 + drop } else { at.1 };
        let style = font.color(&color).pos(Pos::new(HPos::Left, VPos::Center));
        area.draw(&Text::new(run.to_string(), (x0 + start, y), style))
            .map_err(de)?;
    }
    Ok(())
}

/// `dir/.name.tmp.ext` for `dir/name.ext`: drawn there, then renamed, so a reader never
/// sees a half-written plot (the extension stays last: the bitmap encoder goes by it).
fn tmp_path(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.tmp.{ext}"))
}

fn finish(tmp: &Path, path: &Path, drawn: DrawResult) -> Result<(), PlotError> {
    let err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    drawn.map_err(err)?;
    std::fs::rename(tmp, path).map_err(|e| err(e.to_string()))
}

/// Renders `draw` once into `stem.png` and once into `stem.svg`.
macro_rules! render_both {
    ($stem:expr, $size:expr, $draw:expr) => {{
        $crate::plot::register_fonts()?;
        let stem: &std::path::Path = $stem;
        let png = stem.with_extension("png");
        let svg = stem.with_extension("svg");
        if let Some(parent) = stem.parent()
            && !parent.as_os_str().is_empty()
        {
            let _ = std::fs::create_dir_all(parent);
        }
        let (png_tmp, svg_tmp) = ($crate::plot::tmp_path(&png), $crate::plot::tmp_path(&svg));
        let drawn = {
            let root = plotters::prelude::BitMapBackend::new(&png_tmp, $size).into_drawing_area();
            ($draw)(&root).and_then(|_| root.present().map_err($crate::plot::de))
        };
        $crate::plot::finish(&png_tmp, &png, drawn)?;
        let drawn = {
            let root = plotters::prelude::SVGBackend::new(&svg_tmp, $size).into_drawing_area();
            ($draw)(&root).and_then(|_| root.present().map_err($crate::plot::de))
        };
        $crate::plot::finish(&svg_tmp, &svg, drawn)?;
        Ok::<(), $crate::plot::PlotError>(())
    }};
}

/// Moments of one trial marked on its plots (vertical lines, named in the legend).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TrialMarks {
    /// When the ego reached the merge point, s.
    pub merge_time: Option<f64>,
    /// When the first hard brake happened, s.
    pub hard_brake_time: Option<f64>,
}

const MERGE_MARK: RGBColor = RGBColor(40, 40, 40);
const BRAKE_MARK: RGBColor = RGBColor(148, 103, 189);

/// One legend entry drawn by [`draw_legend_row`]: its swatch and its text.
enum Swatch {
    Line(RGBColor, u32),
    Dashed(RGBColor, u32),
    Box(RGBAColor),
}

/// A legend as one row of entries in `area` (above a chart, so it never covers a curve).
fn draw_legend_row<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[(Swatch, String)],
    x0: i32,
) -> DrawResult {
    let y = area.dim_in_pixel().1 as i32 / 2;
    let mut x = x0;
    for (swatch, text) in entries {
        match swatch {
            Swatch::Line(c, w) => area
                .draw(&PathElement::new(
                    vec![(x, y), (x + 24, y)],
                    c.stroke_width(*w),
                ))
                .map_err(de)?,
            Swatch::Dashed(c, w) => {
                for k in 0..3 {
                    let a = x + 9 * k;
                    area.draw(&PathElement::new(
                        vec![(a, y), (a + 5, y)],
                        c.stroke_width(*w),
                    ))
                    .map_err(de)?;
                }
            }
            Swatch::Box(c) => area
                .draw(&Rectangle::new([(x, y - 6), (x + 24, y + 6)], c.filled()))
                .map_err(de)?,
        }
        draw_text(area, text, (x + 30, y), 15, BLACK, HPos::Left)?;
        x += 30 + text_width(text, 15)? + 22;
    }
    Ok(())
}

/// The legend entries of the trial marks that are set.
fn mark_entries(marks: &TrialMarks) -> Vec<(Swatch, String)> {
    let mut out = Vec::new();
    if let Some(t) = marks.merge_time {
        out.push((Swatch::Dashed(MERGE_MARK, 2), format!("merge ({t:.2} s)")));
    }
    if let Some(t) = marks.hard_brake_time {
        out.push((
            Swatch::Line(BRAKE_MARK, 3),
            format!("hard brake ({t:.2} s)"),
        ));
    }
    out
}

/// Draws the set marks as vertical lines across `y_range` of `chart`.
fn draw_marks<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    marks: &TrialMarks,
    y_range: (f64, f64),
) -> DrawResult {
    if let Some(t) = marks.merge_time {
        chart
            .draw_series(DashedLineSeries::new(
                [(t, y_range.0), (t, y_range.1)],
                7,
                6,
                MERGE_MARK.stroke_width(2),
            ))
            .map_err(de)?;
    }
    if let Some(t) = marks.hard_brake_time {
        chart
            .draw_series(LineSeries::new(
                [(t, y_range.0), (t, y_range.1)],
                BRAKE_MARK.stroke_width(3),
            ))
            .map_err(de)?;
    }
    Ok(())
}

/// A drawing area in pixel coordinates.
type Area<DB> = DrawingArea<DB, Shift>;

/// Splits `area` into a title line, a legend row and the chart below them.
fn titled<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
) -> Result<(Area<DB>, Area<DB>), String> {
    let (head, body) = area.split_vertically(66);
    let (title_area, legend) = head.split_vertically(34);
    let (w, _) = title_area.dim_in_pixel();
    draw_text(
        &title_area,
        title,
        (w as i32 / 2, 20),
        22,
        BLACK,
        HPos::Center,
    )?;
    Ok((legend, body))
}

/// The end of the time axis of an estimation panel: the trial's last estimate or mark, at
/// least 1 s.
fn estimation_t_max(points: &[EstimatePoint], marks: &TrialMarks) -> f64 {
    points
        .iter()
        .map(|p| p.time)
        .chain(marks.merge_time)
        .chain(marks.hard_brake_time)
        .fold(0.0f64, f64::max)
        .max(1.0)
}

/// One estimation panel over 0 to `t_max` s: mean line, shaded 90 % band, true c as a red
/// line, the trial's marks as vertical lines; the legend in a row above the chart.
fn draw_estimation_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: &[EstimatePoint],
    c_true: f64,
    title: &str,
    marks: &TrialMarks,
    t_max: f64,
) -> DrawResult {
    let (legend, body) = titled(area, title)?;
    let band_color = LIGHT_BLUE.mix(0.45);
    let mut entries = vec![
        (Swatch::Box(band_color), "90 % band".to_string()),
        (Swatch::Line(BLUE, 3), "estimate ĉ".to_string()),
        (Swatch::Line(TRUE_RED, 3), format!("true c = {c_true}")),
    ];
    entries.extend(mark_entries(marks));
    draw_legend_row(&legend, &entries, 70)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_top(4)
        .x_label_area_size(48)
        .y_label_area_size(58)
        .build_cartesian_2d(0.0..t_max, 0.0..1.0)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("simulation time (s)")
        .y_desc("estimated cooperation ĉ")
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(238, 238, 238))
        .x_max_light_lines(1)
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let band: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.time, p.q95))
        .chain(points.iter().rev().map(|p| (p.time, p.q05)))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(band, band_color.filled())))
        .map_err(de)?;
    chart
        .draw_series(LineSeries::new(
            points.iter().map(|p| (p.time, p.mean)),
            BLUE.stroke_width(3),
        ))
        .map_err(de)?;
    chart
        .draw_series(LineSeries::new(
            [(0.0, c_true), (t_max, c_true)],
            TRUE_RED.stroke_width(3),
        ))
        .map_err(de)?;
    draw_marks(&mut chart, marks, (0.0, 1.0))?;
    Ok(())
}

/// Plots one trial's estimation trace to `path_stem.png` and `path_stem.svg`; when the
/// points carry learned driver parameters, one panel per parameter below the panel of c
/// (mean, 90 % band, true value in red where the world knows it).
pub fn estimation_single(
    path_stem: &Path,
    points: &[EstimatePoint],
    c_true: f64,
) -> Result<(), PlotError> {
    estimation_marked(path_stem, points, c_true, &TrialMarks::default())
}

/// [`estimation_single`] with the trial's merge and hard brake marked.
pub fn estimation_marked(
    path_stem: &Path,
    points: &[EstimatePoint],
    c_true: f64,
    marks: &TrialMarks,
) -> Result<(), PlotError> {
    if points.is_empty() {
        return Err(PlotError::NoData("empty estimation trace".into()));
    }
    let title = format!("Cooperation estimate, true c = {c_true}");
    let t_max = estimation_t_max(points, marks);
    let learned = learned_params(points);
    if learned.is_empty() {
        return render_both!(path_stem, (900, 500), |root: &DrawingArea<_, Shift>| {
            root.fill(&WHITE).map_err(de)?;
            draw_estimation_panel(root, points, c_true, &title, marks, t_max)
        });
    }
    // c on top, then the learned driver parameters two to a row.
    let rows = learned.len().div_ceil(2) as u32;
    render_both!(path_stem, (900, 500 + 300 * rows), |root: &DrawingArea<
        _,
        Shift,
    >| {
        root.fill(&WHITE).map_err(de)?;
        let (top, rest) = root.split_vertically(500);
        draw_estimation_panel(&top, points, c_true, &title, marks, t_max)?;
        let cells = rest.split_evenly((rows as usize, 2));
        for (cell, &i) in cells.iter().zip(&learned) {
            draw_param_panel(cell, points, i)?;
        }
        Ok(())
    })
}

/// The indices of the driver parameters estimated somewhere in `points`.
fn learned_params(points: &[EstimatePoint]) -> Vec<usize> {
    (0..DRIVER_PARAM_NAMES.len())
        .filter(|&i| {
            points
                .iter()
                .any(|p| p.driver.is_some_and(|d| d.mean[i].is_finite()))
        })
        .collect()
}

/// One driver parameter's estimate: mean line, 90 % band, the true value where known.
fn draw_param_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    points: &[EstimatePoint],
    i: usize,
) -> DrawResult {
    let pts: Vec<(f64, f64, f64, f64, f64)> = points
        .iter()
        .filter_map(|p| {
            let d = p.driver?;
            d.mean[i]
                .is_finite()
                .then_some((p.time, d.mean[i], d.q05[i], d.q95[i], d.truth[i]))
        })
        .collect();
    let t_max = pts.iter().map(|p| p.0).fold(0.0f64, f64::max).max(1.0);
    let truth = pts.iter().map(|p| p.4).find(|t| t.is_finite());
    let (mut lo, mut hi) = pts
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.2), hi.max(p.3))
        });
    if let Some(t) = truth {
        (lo, hi) = (lo.min(t), hi.max(t));
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    let mut chart = ChartBuilder::on(area)
        .caption(DRIVER_PARAM_NAMES[i], (FONT, 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(58)
        .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("simulation time (s)")
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 14))
        .light_line_style(RGBColor(238, 238, 238))
        .x_max_light_lines(1)
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let band: Vec<(f64, f64)> = pts
        .iter()
        .map(|p| (p.0, p.3))
        .chain(pts.iter().rev().map(|p| (p.0, p.2)))
        .collect();
    chart
        .draw_series(std::iter::once(Polygon::new(
            band,
            LIGHT_BLUE.mix(0.45).filled(),
        )))
        .map_err(de)?;
    chart
        .draw_series(LineSeries::new(
            pts.iter().map(|p| (p.0, p.1)),
            BLUE.stroke_width(2),
        ))
        .map_err(de)?;
    if let Some(t) = truth {
        chart
            .draw_series(LineSeries::new(
                [(0.0, t), (t_max, t)],
                TRUE_RED.stroke_width(2),
            ))
            .map_err(de)?;
    }
    Ok(())
}

/// A trial's trace to plot: its id, true c and points.
pub type Trace<'a> = (u64, f64, &'a [EstimatePoint]);

mod detection;
mod estimation;
mod rates;

pub use detection::{DetectionCurve, detection_curves, detection_delays};
pub use estimation::{
    DEFAULT_GRID_STEP, EstimateSpread, MIN_RUNNING, SpreadPoint, estimate_spread,
    estimation_over_trials, grid_step,
};
pub use rates::{Rate, hard_brake_bars};

/// Single trials' estimates side by side (e.g. one cooperative and one non-cooperative
/// trial), on one time axis, into `path_stem.png` and `path_stem.svg`; the distribution
/// over all trials is [`estimation_over_trials`].
pub fn estimation_pair(path_stem: &Path, traces: &[Trace<'_>]) -> Result<(), PlotError> {
    estimation_pair_marked(path_stem, traces, &[])
}

/// [`estimation_pair`] with each trial's merge and hard brake marked (`marks[i]` for
/// `traces[i]`; missing entries mark nothing).
pub fn estimation_pair_marked(
    path_stem: &Path,
    traces: &[Trace<'_>],
    marks: &[TrialMarks],
) -> Result<(), PlotError> {
    if traces.is_empty() {
        return Err(PlotError::NoData("no estimation trace".into()));
    }
    let n = traces.len();
    let mark = |k: usize| marks.get(k).copied().unwrap_or_default();
    // One time axis for every panel, so that the panels compare at a glance.
    let t_max = traces
        .iter()
        .enumerate()
        .map(|(k, t)| estimation_t_max(t.2, &mark(k)))
        .fold(1.0, f64::max);
    render_both!(path_stem, (820 * n as u32, 520), |root: &DrawingArea<
        _,
        Shift,
    >| {
        root.fill(&WHITE).map_err(de)?;
        let panels = root.split_evenly((1, n));
        for (k, (panel, &(id, c, pts))) in panels.iter().zip(traces).enumerate() {
            let title = format!(
                "learned, true {C_T} = {c} ({}), trial #{id}",
                driver_kind(c)
            );
            draw_estimation_panel(panel, pts, c, &title, &mark(k), t_max)?;
        }
        Ok(())
    })
}

/// Which per-trial metric a distribution plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Minimum time-to-collision, on a logarithmic axis from [`TTC_AXIS_MIN`] to
    /// [`TTC_AXIS_MAX`] with a row for the infinite values.
    MinTtc,
    /// Time to merge, over the trials that merged.
    TimeToMerge,
}

impl Metric {
    fn values(self, records: &[&TrialRecord]) -> Vec<f64> {
        match self {
            Metric::MinTtc => records.iter().map(|r| ttc_axis(r.min_ttc)).collect(),
            Metric::TimeToMerge => records.iter().filter_map(|r| r.time_to_merge).collect(),
        }
    }
}

/// Small deterministic jitter in [-1, 1] so overlapping points spread horizontally.
fn jitter(i: usize) -> f64 {
    let h = splitmix64(0x5eed, i as u64);
    (h >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
}

/// The lines written above a box, top to bottom: the hard-brake rate (red when there is
/// any), the close-approach rate, and the trials counted (with the trials that did not
/// merge, for the time to merge, and the failed ones left out). The rates' intervals are
/// in the `hard_brakes` bar chart.
fn box_annotation(
    metric: Metric,
    recs: &[&TrialRecord],
    failed_here: usize,
) -> [(String, u32, RGBColor); 3] {
    let trials = recs.len();
    let hb = recs.iter().filter(|r| r.hard_brake).count();
    let close = recs.iter().filter(|r| r.close_approach).count();
    let rate = |k: usize| 100.0 * k as f64 / trials.max(1) as f64;
    let hb_color = if hb > 0 {
        TRUE_RED
    } else {
        RGBColor(90, 90, 90)
    };
    let mut count = format!("n = {trials}");
    if metric == Metric::TimeToMerge {
        let merged = metric.values(recs).len();
        count.push_str(&format!(", not merged {}", trials - merged));
    }
    if failed_here > 0 {
        count.push_str(&format!(", {failed_here} failed"));
    }
    [
        (format!("hard brake {:.1} %", rate(hb)), 15, hb_color),
        (
            format!("close approach {:.1} %", rate(close)),
            14,
            RGBColor(70, 70, 70),
        ),
        (count, 13, RGBColor(70, 70, 70)),
    ]
}

/// Horizontal room of one box of a distribution panel, pixels: enough for its widest line
/// of annotation, so that neighbouring boxes' lines never run into each other.
const BOX_SLOT_MIN: u32 = 170;

/// The pixel position of `at` of `chart` in `area`'s own coordinates.
fn area_coord<DB: DrawingBackend, CT: CoordTranslate>(
    area: &DrawingArea<DB, Shift>,
    chart: &ChartContext<'_, DB, CT>,
    at: &CT::From,
) -> (i32, i32) {
    let (px, py) = chart.as_coord_spec().translate(at);
    let base = area.get_base_pixel();
    (px - base.0, py - base.1)
}

/// One distribution panel: a box per strategy (quartiles, whiskers at the most extreme
/// points within 1.5 IQR), the trials as faint points (at most [`MAX_POINTS_PER_BOX`]), the
/// hard-brake and close-approach rates and the trials counted above each box.
fn draw_distribution_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    metric: Metric,
    groups: &[(StrategyName, Vec<&TrialRecord>)],
    failed: &[&FailedRow],
    c_true: f64,
    y_range: (f64, f64),
) -> DrawResult {
    let n = groups.len();
    let (y_lo, y_hi) = y_range;
    // Room above the data for three lines of annotation.
    let y_top = y_hi + 0.22 * (y_hi - y_lo);
    let mut title = format!(
        "true {C_T} = {c_true} ({} trailing driver)",
        driver_kind(c_true)
    );
    if !failed.is_empty() {
        let n = failed.len();
        let plural = if n == 1 { "" } else { "s" };
        title.push_str(&format!("; {n} failed trial{plural} left out"));
    }
    let (w, h) = area.dim_in_pixel();
    if n == 0 {
        // Every trial of this panel failed: the title says so, there is nothing to draw.
        return draw_text(
            area,
            &title,
            (w as i32 / 2, h as i32 / 2),
            20,
            TRUE_RED,
            HPos::Center,
        );
    }
    let (head, body) = area.split_vertically(36);
    draw_text(&head, &title, (w as i32 / 2, 20), 22, BLACK, HPos::Center)?;
    let names: Vec<String> = groups.iter().map(|(s, _)| s.to_string()).collect();
    let fmt = |x: &f64| {
        let i = x.round();
        if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < names.len() {
            names[i as usize].clone()
        } else {
            String::new()
        }
    };
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_top(4)
        .x_label_area_size(48)
        .y_label_area_size(76)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), y_lo..y_top)
        .map_err(de)?;
    let y_desc = match metric {
        Metric::MinTtc => "minimum TTC in the main lane (s, log scale)".to_string(),
        Metric::TimeToMerge => "time to merge (s)".to_string(),
    };
    let ttc_fmt = |y: &f64| ttc_tick(*y);
    // No ticks in the band of the annotations: its numbers would read as data.
    let data_fmt = |y: &f64| {
        if *y <= y_hi + 1e-9 {
            let s = format!("{y:.3}");
            let s = s.trim_end_matches('0');
            if s.ends_with('.') {
                format!("{s}0")
            } else {
                s.to_string()
            }
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&fmt)
        .x_desc("strategy")
        .y_desc(y_desc)
        .label_style((FONT, 16))
        .axis_desc_style((FONT, 18))
        .light_line_style(RGBColor(238, 238, 238))
        .x_max_light_lines(1)
        .y_max_light_lines(1);
    match metric {
        // Ticks every half decade, labelled at the decades (the infinite row's below).
        Metric::MinTtc => mesh.y_labels(16).y_label_formatter(&ttc_fmt),
        Metric::TimeToMerge => mesh.y_label_formatter(&data_fmt),
    };
    mesh.draw().map_err(de)?;
    if metric == Metric::MinTtc {
        // The finite values end at the ceiling; the infinite row sits a decade above it,
        // past a break in the axis (a line across the chart, two strokes across the axis).
        let sep = TTC_AXIS_BREAK;
        chart
            .draw_series(LineSeries::new(
                [(-0.5, sep), (n as f64 - 0.5, sep)],
                BLACK.mix(0.35).stroke_width(1),
            ))
            .map_err(de)?;
        // The glyph is small at the ticks' size: drawn larger, where a tick label goes.
        let (ax, ay) = area_coord(&body, &chart, &(-0.5, TTC_INF_ROW));
        draw_text(&body, "∞", (ax - 10, ay), 24, BLACK, HPos::Right)?;
        let (ax, ay) = area_coord(&body, &chart, &(-0.5, sep));
        body.draw(&Rectangle::new(
            [(ax - 7, ay - 4), (ax + 7, ay + 4)],
            WHITE.filled(),
        ))
        .map_err(de)?;
        for dy in [-4, 4] {
            body.draw(&PathElement::new(
                vec![(ax - 7, ay + dy + 3), (ax + 7, ay + dy - 3)],
                BLACK.stroke_width(1),
            ))
            .map_err(de)?;
        }
    }
    // A clean band above the data for the per-box annotations.
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(-0.5, y_hi + 0.02 * (y_hi - y_lo)), (n as f64 - 0.5, y_top)],
            WHITE.filled(),
        )))
        .map_err(de)?;
    let mut point_index = 0usize;
    for (i, (strategy, recs)) in groups.iter().enumerate() {
        let x = i as f64;
        let color = strategy_color(*strategy);
        let values = metric.values(recs);
        // Large studies: draw an evenly spaced subset (in trial order) so files stay small;
        // the box still summarises every trial.
        let stride = values.len().div_ceil(MAX_POINTS_PER_BOX).max(1);
        let points: Vec<Circle<(f64, f64), i32>> = values
            .iter()
            .step_by(stride)
            .map(|v| {
                let jx = x + 0.22 * jitter(point_index);
                point_index += 1;
                Circle::new((jx, *v), 2, color.mix(0.35).filled())
            })
            .collect();
        chart.draw_series(points).map_err(de)?;
        if let Some(q) = Quartiles::of(&values) {
            let iqr = q.q75 - q.q25;
            let lo_fence = q.q25 - 1.5 * iqr;
            let hi_fence = q.q75 + 1.5 * iqr;
            let w_lo = values
                .iter()
                .copied()
                .filter(|v| *v >= lo_fence)
                .fold(f64::INFINITY, f64::min);
            let w_hi = values
                .iter()
                .copied()
                .filter(|v| *v <= hi_fence)
                .fold(f64::NEG_INFINITY, f64::max);
            let stroke = color.stroke_width(2);
            chart
                .draw_series([
                    PathElement::new(vec![(x, q.q75), (x, w_hi)], stroke),
                    PathElement::new(vec![(x, q.q25), (x, w_lo)], stroke),
                    PathElement::new(vec![(x - 0.12, w_hi), (x + 0.12, w_hi)], stroke),
                    PathElement::new(vec![(x - 0.12, w_lo), (x + 0.12, w_lo)], stroke),
                ])
                .map_err(de)?;
            chart
                .draw_series([
                    Rectangle::new(
                        [(x - 0.3, q.q25), (x + 0.3, q.q75)],
                        color.mix(0.25).filled(),
                    ),
                    Rectangle::new([(x - 0.3, q.q25), (x + 0.3, q.q75)], stroke),
                ])
                .map_err(de)?;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x - 0.3, q.median), (x + 0.3, q.median)],
                    BLACK.stroke_width(3),
                )))
                .map_err(de)?;
        }
        let failed_here = failed.iter().filter(|f| f.strategy == *strategy).count();
        let lines = box_annotation(metric, recs, failed_here);
        for (k, (text, size, color)) in lines.iter().enumerate() {
            let y = y_hi + (0.18 - 0.06 * k as f64) * (y_hi - y_lo);
            let at = area_coord(&body, &chart, &(x, y));
            draw_text(&body, text, at, *size, *color, HPos::Center)?;
        }
    }
    Ok(())
}

/// The records of one panel: its true c and, per strategy, the trials.
type Panel<'a> = (f64, Vec<(StrategyName, Vec<&'a TrialRecord>)>);

/// Groups records by true c (descending, cooperative first) then strategy (given order);
/// a c whose trials all failed gets a panel without groups.
fn panels<'a>(
    records: &'a [TrialRecord],
    failed: &[FailedRow],
    order: &[StrategyName],
) -> Vec<Panel<'a>> {
    let mut cs: Vec<f64> = Vec::new();
    for c in records
        .iter()
        .map(|r| r.c_true)
        .chain(failed.iter().map(|f| f.c_true))
    {
        if !cs.contains(&c) {
            cs.push(c);
        }
    }
    cs.sort_by(|a, b| b.total_cmp(a));
    let mut strategies: Vec<StrategyName> = order.to_vec();
    for r in records {
        if !strategies.contains(&r.strategy) {
            strategies.push(r.strategy);
        }
    }
    cs.into_iter()
        .map(|c| {
            let groups = strategies
                .iter()
                .filter_map(|&s| {
                    let mut g: Vec<&TrialRecord> = records
                        .iter()
                        .filter(|r| r.strategy == s && r.c_true == c)
                        .collect();
                    g.sort_by_key(|r| r.trial_id);
                    (!g.is_empty()).then_some((s, g))
                })
                .collect();
            (c, groups)
        })
        .collect()
}

/// Distribution plot of `metric` per strategy, one panel per true c, into `path_stem.png`
/// and `path_stem.svg`; the trials of `failed` (whose last attempt failed) are counted in
/// the panels' titles and under the boxes.
pub fn distributions(
    path_stem: &Path,
    metric: Metric,
    records: &[TrialRecord],
    failed: &[FailedRow],
    order: &[StrategyName],
) -> Result<(), PlotError> {
    let panels = panels(records, failed, order);
    if panels.is_empty() {
        return Err(PlotError::NoData("no trial records".into()));
    }
    let all: Vec<&TrialRecord> = records.iter().collect();
    let vals = metric.values(&all);
    let y_range = match metric {
        Metric::MinTtc => (TTC_AXIS_MIN.log10(), TTC_INF_ROW + 0.3),
        Metric::TimeToMerge => {
            let lo = vals.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = vals.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi.is_finite() {
                let pad = ((hi - lo) * 0.05).max(0.5);
                ((lo - pad).max(0.0), hi + pad)
            } else {
                (0.0, 20.0)
            }
        }
    };
    let caption = match metric {
        Metric::MinTtc => format!(
            "Minimum time-to-collision of the ego with the vehicle behind or ahead of it, from \
             when it shares the main lane to the end, on a logarithmic axis. Values below \
             {TTC_AXIS_MIN} s (a collision) are drawn at {TTC_AXIS_MIN} s, finite values above \
             {TTC_AXIS_MAX:.0} s at {TTC_AXIS_MAX:.0} s, infinite ones (nobody closing) in the \
             ∞ row, past the break in the axis.\nAbove each box: its hard-brake and \
             close-approach rates (their Wilson intervals: the hard_brakes plot) and its trials."
        ),
        Metric::TimeToMerge => "Time for the ego to reach the merge point, over trials that \
                                merged.\nAbove each box: its hard-brake and close-approach \
                                rates (their Wilson intervals: the hard_brakes plot) and its \
                                trials."
            .to_string(),
    };
    register_fonts()?;
    let mut slot = BOX_SLOT_MIN;
    for (c, groups) in &panels {
        for (s, recs) in groups {
            let failed_here = failed
                .iter()
                .filter(|f| f.c_true == *c && f.strategy == *s)
                .count();
            for (text, size, _) in box_annotation(metric, recs, failed_here) {
                let font = FontDesc::new(FontFamily::from(FONT), size as f64, FontStyle::Normal);
                let (w, _) = font.box_size(&text).map_err(|_| PlotError::Font)?;
                slot = slot.max(w + 24);
            }
        }
    }
    let np = panels.len() as u32;
    let width = panels
        .iter()
        .map(|(_, g)| slot * g.len() as u32 + 150)
        .max()
        .unwrap_or(600)
        .max(560);
    render_both!(path_stem, (width * np, 564), |root: &DrawingArea<
        _,
        Shift,
    >| {
        root.fill(&WHITE).map_err(de)?;
        let (body, foot) = root.split_vertically(520);
        for (k, line) in caption.lines().enumerate() {
            let y = 12 + 19 * k as i32;
            draw_text(&foot, line, (12, y), 14, RGBColor(60, 60, 60), HPos::Left)?;
        }
        let areas = body.split_evenly((1, panels.len()));
        for (area, (c, groups)) in areas.iter().zip(&panels) {
            let failed_here: Vec<&FailedRow> = failed.iter().filter(|f| f.c_true == *c).collect();
            draw_distribution_panel(area, metric, groups, &failed_here, *c, y_range)?;
        }
        Ok(())
    })
}

/// Stems of the experiment's plots, in the order [`experiment_plots`] writes them.
pub const EXPERIMENT_PLOTS: [&str; 5] = [
    "estimation",
    "estimation_example",
    "hard_brakes",
    "min_ttc",
    "time_to_merge",
];

/// Stem of the plot an experiment with drivers who change their mind adds
/// ([`detection_delays`]).
pub const DETECTION_PLOT: &str = "detection_delay";

/// All plots of an experiment into the existing directory `out` (each `.png` and `.svg`),
/// from its trial `records`, the estimate `rows`, the standing failures `failed` and the
/// report order of the strategies: `estimation`, the estimate of c over every `learned`
/// trial per true c ([`estimation_over_trials`]); `estimation_example`, one such trial per
/// true c, the lowest-numbered, with its posterior band, merge and hard brake
/// ([`estimation_pair_marked`]); `hard_brakes`, the headline table's rates as bars
/// ([`hard_brake_bars`]); `min_ttc` and `time_to_merge` ([`distributions`]); where trials
/// switched, `detection_delay` ([`detection_delays`]). Only the traces
/// of trials with a record count; the estimation plots are skipped when there is none, the
/// others when there are neither records nor failures. Returns the stems written.
pub fn experiment_plots(
    out: &Path,
    records: &[TrialRecord],
    rows: &[EstimateRow],
    failed: &[FailedRow],
    strategies: &[StrategyName],
) -> Result<Vec<PathBuf>, PlotError> {
    let mut written = Vec::new();

    // Only traces of trials that are complete (have their line in trials.csv), in trial
    // order whatever the files' order, so that shards and a single run draw the same.
    let done: std::collections::HashSet<(StrategyName, u64)> =
        records.iter().map(|r| (r.strategy, r.trial_id)).collect();
    let mut by_trial: std::collections::BTreeMap<u64, (f64, Vec<EstimatePoint>)> =
        std::collections::BTreeMap::new();
    for r in rows
        .iter()
        .filter(|r| r.strategy == StrategyName::Learned && done.contains(&(r.strategy, r.trial_id)))
    {
        by_trial
            .entry(r.trial_id)
            .or_insert_with(|| (r.c_true, Vec::new()))
            .1
            .push(r.point());
    }
    for (_, pts) in by_trial.values_mut() {
        pts.sort_by(|a, b| a.time.total_cmp(&b.time));
    }
    let traces: Vec<Trace<'_>> = by_trial
        .iter()
        .map(|(id, (c, pts))| (*id, *c, pts.as_slice()))
        .collect();
    if !traces.is_empty() {
        let stem = out.join(EXPERIMENT_PLOTS[0]);
        match estimation_over_trials(&stem, &traces) {
            Ok(()) => written.push(stem),
            // Traces without a finite estimate: nothing to average, no figure.
            Err(PlotError::NoData(_)) => {}
            Err(e) => return Err(e),
        }
        let mut cs: Vec<f64> = traces.iter().map(|t| t.1).collect();
        cs.sort_by(|a, b| b.total_cmp(a));
        cs.dedup();
        let examples: Vec<Trace<'_>> = cs
            .iter()
            .filter_map(|c| traces.iter().find(|t| t.1 == *c).copied())
            .collect();
        let marks: Vec<TrialMarks> = examples
            .iter()
            .map(|(id, _, _)| {
                records
                    .iter()
                    .find(|r| r.strategy == StrategyName::Learned && r.trial_id == *id)
                    .map_or_else(TrialMarks::default, |r| TrialMarks {
                        merge_time: r.time_to_merge,
                        hard_brake_time: r.hard_brake_time,
                    })
            })
            .collect();
        let stem = out.join(EXPERIMENT_PLOTS[1]);
        estimation_pair_marked(&stem, &examples, &marks)?;
        written.push(stem);
    }
    if !records.is_empty() || !failed.is_empty() {
        let stem = out.join(EXPERIMENT_PLOTS[2]);
        hard_brake_bars(&stem, records, failed, strategies)?;
        written.push(stem);
        for (name, metric) in [
            (EXPERIMENT_PLOTS[3], Metric::MinTtc),
            (EXPERIMENT_PLOTS[4], Metric::TimeToMerge),
        ] {
            let stem = out.join(name);
            distributions(&stem, metric, records, failed, strategies)?;
            written.push(stem);
        }
    }
    let curves = detection_curves(records, rows);
    if !curves.is_empty() {
        let stem = out.join(DETECTION_PLOT);
        detection_delays(&stem, &curves, None)?;
        written.push(stem);
    }
    Ok(written)
}

/// One planner step of a trial for [`trajectory`]: positions along the road (path
/// coordinates, the merge point at 0) and the E-T centre distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryPoint {
    /// Simulation time, s.
    pub time: f64,
    /// Ego path coordinate, m.
    pub ego_s: f64,
    /// Trailing path coordinate, m.
    pub trailing_s: f64,
    /// Lead path coordinate, m.
    pub lead_s: f64,
    /// E-T centre distance, m.
    pub distance_et: f64,
}

const EGO_LINE: RGBColor = RGBColor(31, 119, 180);
const TRAILING_LINE: RGBColor = RGBColor(255, 127, 14);
const LEAD_LINE: RGBColor = RGBColor(44, 160, 44);

/// The trajectory plot of one trial into `path_stem.png` and `.svg`: the positions of E, T
/// and L along the road against time (merge point at 0), and the E-T distance against time
/// with the safety distance `d_safety`; the merge and the first hard brake marked in both.
pub fn trajectory(
    path_stem: &Path,
    points: &[TrajectoryPoint],
    d_safety: f64,
    marks: &TrialMarks,
    title: &str,
) -> Result<(), PlotError> {
    if points.is_empty() {
        return Err(PlotError::NoData("empty trajectory".into()));
    }
    let t_max = points
        .iter()
        .map(|p| p.time)
        .fold(0.0f64, f64::max)
        .max(1.0);
    let s_vals = points
        .iter()
        .flat_map(|p| [p.ego_s, p.trailing_s, p.lead_s]);
    let (s_lo, s_hi) = s_vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
        (l.min(v), h.max(v))
    });
    let pad = 0.04 * (s_hi - s_lo).max(1.0);
    let (s_lo, s_hi) = (s_lo - pad, s_hi + pad);
    let d_hi = points
        .iter()
        .map(|p| p.distance_et)
        .fold(d_safety, f64::max)
        * 1.08;
    render_both!(path_stem, (1000, 900), |root: &DrawingArea<_, Shift>| {
        root.fill(&WHITE).map_err(de)?;
        let (top, bottom) = root.split_vertically(470);
        let (legend, body) = titled(&top, title)?;
        let mut entries = vec![
            (Swatch::Line(EGO_LINE, 3), "ego E".to_string()),
            (Swatch::Line(TRAILING_LINE, 3), "trailing T".to_string()),
            (Swatch::Line(LEAD_LINE, 3), "lead L".to_string()),
        ];
        entries.extend(mark_entries(marks));
        draw_legend_row(&legend, &entries, 80)?;
        let mut chart = ChartBuilder::on(&body)
            .margin(12)
            .margin_top(4)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max, s_lo..s_hi)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("simulation time (s)")
            .y_desc("position along the road (m, merge point at 0)")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .x_max_light_lines(1)
            .y_max_light_lines(1)
            .draw()
            .map_err(de)?;
        if s_lo < 0.0 && s_hi > 0.0 {
            chart
                .draw_series(LineSeries::new(
                    [(0.0, 0.0), (t_max, 0.0)],
                    BLACK.mix(0.35).stroke_width(1),
                ))
                .map_err(de)?;
        }
        for (color, f) in [
            (
                EGO_LINE,
                (|p: &TrajectoryPoint| p.ego_s) as fn(&TrajectoryPoint) -> f64,
            ),
            (TRAILING_LINE, |p| p.trailing_s),
            (LEAD_LINE, |p| p.lead_s),
        ] {
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|p| (p.time, f(p))),
                    color.stroke_width(3),
                ))
                .map_err(de)?;
        }
        draw_marks(&mut chart, marks, (s_lo, s_hi))?;

        let (legend, body) = titled(&bottom, "Distance between ego and trailing car")?;
        let mut entries = vec![
            (Swatch::Line(BLACK, 3), "E-T centre distance".to_string()),
            (
                Swatch::Dashed(TRUE_RED, 3),
                format!("d_safety = {d_safety} m"),
            ),
        ];
        entries.extend(mark_entries(marks));
        draw_legend_row(&legend, &entries, 80)?;
        let mut chart = ChartBuilder::on(&body)
            .margin(12)
            .margin_top(4)
            .x_label_area_size(44)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_max, 0.0..d_hi)
            .map_err(de)?;
        chart
            .configure_mesh()
            .x_desc("simulation time (s)")
            .y_desc("E-T distance (m)")
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(238, 238, 238))
            .x_max_light_lines(1)
            .y_max_light_lines(1)
            .draw()
            .map_err(de)?;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(0.0, 0.0), (t_max, d_safety)],
                TRUE_RED.mix(0.08).filled(),
            )))
            .map_err(de)?;
        chart
            .draw_series(DashedLineSeries::new(
                [(0.0, d_safety), (t_max, d_safety)],
                8,
                6,
                TRUE_RED.stroke_width(3),
            ))
            .map_err(de)?;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|p| (p.time, p.distance_et)),
                BLACK.stroke_width(3),
            ))
            .map_err(de)?;
        draw_marks(&mut chart, marks, (0.0, d_hi))?;
        Ok(())
    })
}

/// The experiment's plots of a results directory, drawn from its files into `DIR/plots/`:
/// the [`DrawPlots`] the command line hands the study, so that a report, a resumed run and
/// combined shards draw the same plots as a single run.
///
/// ```no_run
/// use mergeplan::report::DrawPlots;
/// let stems = mergeplan_viz::plot::ExperimentPlots
///     .draw(std::path::Path::new("runs/default"))
///     .unwrap();
/// println!("{} plots", stems.len());
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct ExperimentPlots;

impl DrawPlots for ExperimentPlots {
    fn draw(&self, dir: &Path) -> Result<Vec<PathBuf>, Box<dyn std::error::Error + Send + Sync>> {
        let inputs = plot_inputs(dir)?;
        let out = dir.join(PLOTS_DIR);
        std::fs::create_dir_all(&out).map_err(|source| StoreError::Io {
            path: out.clone(),
            source,
        })?;
        Ok(experiment_plots(
            &out,
            &inputs.records,
            &inputs.estimates,
            &inputs.failed,
            &inputs.strategies,
        )?)
    }
}
