//! How fast each estimator notices a driver who changed its mind: per direction of the
//! switch, the share of trials whose posterior mean has crossed the midpoint toward the new c
//! by a given time after the switch, one curve per strategy that estimates c. A trial that
//! ended before its estimate crossed is censored at its end (Kaplan-Meier), so trials that
//! switched just before they ended do not count as missed detections.

use super::{
    DrawResult, FONT, PlotError, de, draw_caption, draw_text, register_fonts, strategy_color,
};
use mergeplan::estimation_benchmark::{Detection, detection_delay};
use mergeplan::record::{EstimatePoint, EstimateRow, StrategyName, TrialRecord};
use mergeplan::switching::KaplanMeier;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::HPos;
use std::collections::BTreeMap;
use std::path::Path;

/// One strategy's detections of the switches from `from` to `to`.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectionCurve {
    /// The strategy.
    pub strategy: StrategyName,
    /// T's c before the switch.
    pub from: f64,
    /// T's c after it.
    pub to: f64,
    /// Trials whose estimate was on the old side at the switch (the curve's 100 %).
    pub trials: usize,
    /// Their detection delays, s, ascending (the trials detected before they ended).
    pub delays: Vec<f64>,
    /// For the others, the time from the switch to their last estimate, s, ascending.
    pub censored: Vec<f64>,
}

impl DetectionCurve {
    /// The Kaplan-Meier estimate of the time to detection.
    pub fn kaplan_meier(&self) -> KaplanMeier {
        let obs: Vec<(f64, bool)> = self
            .delays
            .iter()
            .map(|&d| (d, true))
            .chain(self.censored.iter().map(|&c| (c, false)))
            .collect();
        KaplanMeier::of(&obs)
    }
}

/// The detection curves of every strategy that estimates c, per direction (c descending),
/// from the completed trials' `records` and their estimation `rows`. A trial whose estimate
/// was already on the new side at the switch has no delay and is not counted; a trial that
/// switched more than once is left out.
pub fn detection_curves(records: &[TrialRecord], rows: &[EstimateRow]) -> Vec<DetectionCurve> {
    let switched: BTreeMap<(StrategyName, u64), &TrialRecord> = records
        .iter()
        .filter(|r| r.strategy.is_learned() && r.switch_time.is_some() && r.switches <= 1)
        .map(|r| ((r.strategy, r.trial_id), r))
        .collect();
    let mut traces: BTreeMap<(StrategyName, u64), Vec<EstimatePoint>> = BTreeMap::new();
    for row in rows {
        if switched.contains_key(&(row.strategy, row.trial_id)) {
            traces
                .entry((row.strategy, row.trial_id))
                .or_default()
                .push(row.point());
        }
    }
    // (strategy, bits of from, bits of to) -> (trials, delays, censored); sorted below.
    type Tally = (usize, Vec<f64>, Vec<f64>);
    let mut curves: BTreeMap<(StrategyName, u64, u64), Tally> = BTreeMap::new();
    for (key, pts) in &mut traces {
        pts.sort_by(|a, b| a.time.total_cmp(&b.time));
        let r = switched[key];
        let (Some(at), Some(to)) = (r.switch_time, r.driver_coop) else {
            continue;
        };
        let d = detection_delay(pts, at, r.c_true, to);
        if d == Detection::AlreadyPast {
            continue;
        }
        let e = curves
            .entry((r.strategy, r.c_true.to_bits(), to.to_bits()))
            .or_default();
        e.0 += 1;
        match d {
            Detection::After(delay) => e.1.push(delay),
            _ => e.2.push(pts.last().map_or(0.0, |p| (p.time - at).max(0.0))),
        }
    }
    let mut out: Vec<DetectionCurve> = curves
        .into_iter()
        .map(
            |((strategy, from, to), (trials, mut delays, mut censored))| {
                delays.sort_by(f64::total_cmp);
                censored.sort_by(f64::total_cmp);
                DetectionCurve {
                    strategy,
                    from: f64::from_bits(from),
                    to: f64::from_bits(to),
                    trials,
                    delays,
                    censored,
                }
            },
        )
        .collect();
    // Directions in the outer order, strategies within.
    out.sort_by(|a, b| {
        b.from
            .total_cmp(&a.from)
            .then(a.to.total_cmp(&b.to))
            .then(a.strategy.cmp(&b.strategy))
    });
    out
}

const PANEL: (u32, u32) = (760, 520);
const CAPTION: u32 = 50;

/// The detection-delay plot into `path_stem.png` and `.svg`: a panel per direction of the
/// switch, in each a step curve per strategy ([`detection_curves`]) over the time after the
/// switch, and a dashed vertical line at `target` s (`None`: none).
pub fn detection_delays(
    path_stem: &Path,
    curves: &[DetectionCurve],
    target: Option<f64>,
) -> Result<(), PlotError> {
    if curves.is_empty() {
        return Err(PlotError::NoData(
            "no switching trial with an estimate".into(),
        ));
    }
    register_fonts()?;
    let mut directions: Vec<(f64, f64)> = Vec::new();
    for c in curves {
        if !directions.contains(&(c.from, c.to)) {
            directions.push((c.from, c.to));
        }
    }
    let t_max = curves
        .iter()
        .flat_map(|c| {
            c.delays
                .last()
                .into_iter()
                .chain(c.censored.last())
                .copied()
        })
        .chain(target)
        .fold(1.0, f64::max)
        .ceil();
    let size = (PANEL.0 * directions.len() as u32, PANEL.1 + CAPTION);
    let caption = [
        "Share of the switching trials (estimate on the old side at the switch) whose posterior \
         mean of c has crossed the midpoint toward the new c by the time after the switch."
            .to_string(),
        format!(
            "Kaplan-Meier: a trial that ended first is censored at its last estimate; a curve \
             ends where its last trial does.{}",
            target.map_or(String::new(), |t| format!(" Dashed: {t} s."))
        ),
    ];
    render_both!(path_stem, size, |root: &DrawingArea<_, Shift>| {
        root.fill(&WHITE).map_err(de)?;
        let (body, foot) = root.split_vertically(size.1 - CAPTION);
        draw_caption(&foot, &caption)?;
        let cells = body.split_evenly((1, directions.len()));
        for (cell, &(from, to)) in cells.iter().zip(&directions) {
            let here: Vec<&DetectionCurve> = curves
                .iter()
                .filter(|c| c.from == from && c.to == to)
                .collect();
            draw_panel(cell, from, to, &here, t_max, target)?;
        }
        Ok(())
    })
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    from: f64,
    to: f64,
    curves: &[&DetectionCurve],
    t_max: f64,
    target: Option<f64>,
) -> DrawResult {
    let (w, _) = area.dim_in_pixel();
    let (head, body) = area.split_vertically(36);
    let title = format!("T switches from c = {from} to c = {to}");
    draw_text(&head, &title, (w as i32 / 2, 20), 19, BLACK, HPos::Center)?;
    let mut chart = ChartBuilder::on(&body)
        .margin(12)
        .margin_top(4)
        .x_label_area_size(48)
        .y_label_area_size(62)
        .build_cartesian_2d(0.0..t_max, 0.0..100.0)
        .map_err(de)?;
    chart
        .configure_mesh()
        .x_desc("time after the switch (s)")
        .y_desc("switches detected (%)")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(238, 238, 238))
        .draw()
        .map_err(de)?;
    if let Some(t) = target {
        chart
            .draw_series(DashedLineSeries::new(
                [(t, 0.0), (t, 100.0)],
                7,
                6,
                RGBColor(90, 90, 90).stroke_width(2),
            ))
            .map_err(de)?;
    }
    for c in curves {
        let km = c.kaplan_meier();
        // 1 - S as steps, flat to the last observation.
        let mut pts = vec![(0.0, 0.0)];
        let mut before = 0.0;
        for (t, s) in km.times.iter().zip(&km.survival) {
            pts.push((*t, before));
            before = 100.0 * (1.0 - s);
            pts.push((*t, before));
        }
        let end = c
            .delays
            .iter()
            .chain(&c.censored)
            .fold(0.0f64, |a, &b| a.max(b));
        pts.push((end.min(t_max), before));
        let color = strategy_color(c.strategy);
        let median = km
            .median()
            .map_or("not reached".into(), |d| format!("{d:.2} s"));
        chart
            .draw_series(LineSeries::new(pts, color.stroke_width(3)))
            .map_err(de)?
            .label(format!(
                "{}: {}/{} detected, median {median}",
                c.strategy,
                c.delays.len(),
                c.trials
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 24, y)], color.stroke_width(3))
            });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .label_font((FONT, 15))
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(180, 180, 180))
        .draw()
        .map_err(de)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use mergeplan::record::{TrialOutput, TrialSpec};

    fn rows_of(record: &TrialRecord, pts: &[(f64, f64)]) -> Vec<EstimateRow> {
        let estimates = pts
            .iter()
            .map(|&(time, mean)| EstimatePoint {
                time,
                mean,
                q05: 0.0,
                q95: 1.0,
                driver: None,
            })
            .collect();
        TrialOutput {
            record: record.clone(),
            estimates,
            warnings: Vec::new(),
        }
        .estimate_rows()
    }

    #[test]
    fn curves_count_detections_from_the_old_side_only() {
        let s = StrategyName::Learned;
        let rec = |id, switches| TrialRecord {
            switch_time: Some(1.0),
            switches,
            driver_coop: Some(0.0),
            ..TrialRecord::new(&TrialSpec {
                strategy: s,
                c_true: 1.0,
                trial_id: id,
                seed: id,
            })
        };
        let records = [rec(0, 1), rec(1, 1), rec(2, 1), rec(3, 2), {
            // Not a learned strategy: no curve.
            let mut r = rec(4, 1);
            r.strategy = StrategyName::Oracle;
            r
        }];
        // 0: detected 0.4 s after; 1: never; 2: already past at the switch; 3: two switches;
        // 4: not learned.
        let traces: [&[(f64, f64)]; 5] = [
            &[(0.8, 0.8), (1.0, 0.7), (1.2, 0.6), (1.4, 0.3)],
            &[(0.8, 0.8), (1.0, 0.7), (1.2, 0.6)],
            &[(0.8, 0.8), (1.0, 0.4)],
            &[(1.2, 0.2)],
            &[(1.2, 0.2)],
        ];
        let rows: Vec<EstimateRow> = records
            .iter()
            .zip(traces)
            .flat_map(|(r, pts)| rows_of(r, pts))
            .collect();
        let curves = detection_curves(&records, &rows);
        assert_eq!(curves.len(), 1);
        let c = &curves[0];
        assert_eq!((c.strategy, c.from, c.to, c.trials), (s, 1.0, 0.0, 2));
        assert_eq!(c.delays.len(), 1);
        assert!((c.delays[0] - 0.4).abs() < 1e-12);
        // The trial never detected is censored at its last estimate, 0.2 s after the switch;
        // the detection at 0.4 s then has one trial at risk: S drops to 0.
        assert_eq!(c.censored.len(), 1);
        assert!((c.censored[0] - 0.2).abs() < 1e-12);
        let km = c.kaplan_meier();
        assert_eq!(km.survival, [0.0]);
        let dir = std::env::temp_dir().join(format!("mergeplan-detection-{}", std::process::id()));
        let stem = dir.join("detection_delay");
        detection_delays(&stem, &curves, Some(1.0)).unwrap();
        assert!(stem.with_extension("png").metadata().unwrap().len() > 1000);
        let svg = std::fs::read_to_string(stem.with_extension("svg")).unwrap();
        assert!(svg.contains("1/2 detected"), "the legend counts the trials");
        std::fs::remove_dir_all(dir).unwrap();
        assert!(matches!(
            detection_delays(&stem, &[], None),
            Err(PlotError::NoData(_))
        ));
    }
}
