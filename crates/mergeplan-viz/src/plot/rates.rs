//! The headline table as a picture: per true c and strategy (report order) the share of
//! trials with a close approach (the paper's hard-brake indicator, its Table II) and with a
//! hard brake, as bars with their Wilson 95 % intervals, and the trials each bar counts.

use super::{
    C_T, DrawResult, FONT, PlotError, TRUE_RED, area_coord, de, draw_caption, draw_text,
    driver_kind, panels, register_fonts, strategy_color,
};
use mergeplan::record::{FailedRow, StrategyName, TrialRecord};
use mergeplan::summary::{Z95, wilson_interval};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::path::Path;

/// A rate of the bar chart: which trials it counts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rate {
    /// The ego-trailing centre distance fell below d_safety with the ego in T's lane
    /// ([`TrialRecord::close_approach`]): the paper's hard-brake indicator.
    CloseApproach,
    /// A main-lane driver braked at b_hard or harder because of the ego
    /// ([`TrialRecord::hard_brake`]).
    HardBrake,
}

impl Rate {
    /// Both rates, in the rows of the chart.
    pub const ALL: [Rate; 2] = [Rate::CloseApproach, Rate::HardBrake];

    /// Whether trial `r` counts.
    pub fn counts(self, r: &TrialRecord) -> bool {
        match self {
            Rate::CloseApproach => r.close_approach,
            Rate::HardBrake => r.hard_brake,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Rate::CloseApproach => "Close approach (the paper's hard-brake indicator)",
            Rate::HardBrake => "Hard brake of a main-lane driver",
        }
    }

    fn axis(self) -> &'static str {
        match self {
            Rate::CloseApproach => "trials with a close approach (%)",
            Rate::HardBrake => "trials with a hard brake (%)",
        }
    }
}

/// Horizontal room of one bar and its labels, pixels.
const SLOT: u32 = 150;
/// Height of one row of panels, pixels.
const ROW: u32 = 430;
/// Height of the figure's caption, pixels.
const CAPTION: u32 = 50;
/// Top of the y axis, %: room above 100 % for a bar's label.
const Y_TOP: f64 = 112.0;

/// The bar chart of the headline table into `path_stem.png` and `.svg`: a row of panels per
/// [`Rate`], a panel per true c (cooperative first), in each a bar per strategy (in `order`,
/// then any other strategy of `records`) of the rate over the completed trials, coloured as
/// in every plot, with its Wilson 95 % interval as an error bar, the rate written above it
/// and the trials counted (and failed, left out) under the strategy's name. The trials of
/// `failed` (whose last attempt failed) are counted, not drawn.
pub fn hard_brake_bars(
    path_stem: &Path,
    records: &[TrialRecord],
    failed: &[FailedRow],
    order: &[StrategyName],
) -> Result<(), PlotError> {
    let panels = panels(records, failed, order);
    if panels.is_empty() {
        return Err(PlotError::NoData("no trial records".into()));
    }
    register_fonts()?;
    let width = panels
        .iter()
        .map(|(_, g)| SLOT * g.len() as u32 + 130)
        .max()
        .unwrap_or(600)
        .max(520);
    let size = (
        width * panels.len() as u32,
        ROW * Rate::ALL.len() as u32 + CAPTION,
    );
    let caption = [
        "Close approach: the ego-trailing centre distance fell below d_safety with the ego in \
         the trailing car's lane (the paper's Table II). Hard brake: a main-lane driver braked \
         at b_hard or harder because of the ego.",
        "Bars: share of the completed trials; error bars: Wilson 95 % intervals; n: the \
         completed trials of the bar (failed trials are left out, and counted).",
    ];
    render_both!(path_stem, size, |root: &DrawingArea<_, Shift>| {
        root.fill(&WHITE).map_err(de)?;
        let (body, foot) = root.split_vertically(size.1 - CAPTION);
        draw_caption(&foot, &caption)?;
        let cells = body.split_evenly((Rate::ALL.len(), panels.len()));
        let mut cells = cells.iter();
        for rate in Rate::ALL {
            for (c, groups) in &panels {
                let cell = cells.next().expect("one cell per rate and c");
                let failed_here: Vec<&FailedRow> =
                    failed.iter().filter(|f| f.c_true == *c).collect();
                draw_rate_panel(cell, rate, *c, groups, &failed_here)?;
            }
        }
        Ok(())
    })
}

/// One panel: the bars of `rate` at true c `c`.
fn draw_rate_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    rate: Rate,
    c: f64,
    groups: &[(StrategyName, Vec<&TrialRecord>)],
    failed: &[&FailedRow],
) -> DrawResult {
    let (w, h) = area.dim_in_pixel();
    let title = format!("{}, true {C_T} = {c} ({})", rate.name(), driver_kind(c));
    let n = groups.len();
    if n == 0 {
        let note = format!("{title}: every trial failed ({} left out)", failed.len());
        return draw_text(
            area,
            &note,
            (w as i32 / 2, h as i32 / 2),
            18,
            TRUE_RED,
            HPos::Center,
        );
    }
    let (head, body) = area.split_vertically(36);
    draw_text(&head, &title, (w as i32 / 2, 20), 19, BLACK, HPos::Center)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_top(4)
        .x_label_area_size(52)
        .y_label_area_size(62)
        .build_cartesian_2d(-0.5..(n as f64 - 0.5), 0.0..Y_TOP)
        .map_err(de)?;
    let pct = |y: &f64| {
        if *y <= 100.0 + 1e-9 {
            format!("{y:.0}")
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(0)
        .x_label_formatter(&|_| String::new())
        .y_labels(12)
        .y_label_formatter(&pct)
        .y_desc(rate.axis())
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .y_max_light_lines(1)
        .draw()
        .map_err(de)?;
    let grey = RGBColor(50, 50, 50);
    for (i, (strategy, recs)) in groups.iter().enumerate() {
        let x = i as f64;
        let trials = recs.len() as u64;
        let k = recs.iter().filter(|r| rate.counts(r)).count() as u64;
        let value = 100.0 * k as f64 / trials.max(1) as f64;
        let (lo, hi) = wilson_interval(k, trials, Z95);
        let (lo, hi) = (100.0 * lo, 100.0 * hi);
        let color = strategy_color(*strategy);
        chart
            .draw_series([
                Rectangle::new([(x - 0.3, 0.0), (x + 0.3, value)], color.filled()),
                Rectangle::new([(x - 0.3, 0.0), (x + 0.3, value)], grey.stroke_width(1)),
            ])
            .map_err(de)?;
        let stroke = grey.stroke_width(2);
        chart
            .draw_series([
                PathElement::new(vec![(x, lo), (x, hi)], stroke),
                PathElement::new(vec![(x - 0.08, lo), (x + 0.08, lo)], stroke),
                PathElement::new(vec![(x - 0.08, hi), (x + 0.08, hi)], stroke),
            ])
            .map_err(de)?;
        let (px, py) = area_coord(&body, &chart, &(x, hi.max(value)));
        draw_text(
            &body,
            &format!("{value:.1} %"),
            (px, py - 12),
            15,
            BLACK,
            HPos::Center,
        )?;
        let (px, py) = area_coord(&body, &chart, &(x, 0.0));
        draw_text(
            &body,
            &strategy.to_string(),
            (px, py + 14),
            15,
            BLACK,
            HPos::Center,
        )?;
        let failed_here = failed.iter().filter(|f| f.strategy == *strategy).count();
        let mut count = format!("n = {trials}");
        if failed_here > 0 {
            count.push_str(&format!(", {failed_here} failed"));
        }
        draw_text(&body, &count, (px, py + 33), 13, grey, HPos::Center)?;
    }
    Ok(())
}
