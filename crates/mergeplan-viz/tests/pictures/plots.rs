//! Plots render with the embedded font (no system fonts needed) and put their marks where
//! the data says.

use crate::svg::{attr, polylines, text_ys};
use mergeplan::experiment::synthetic_trial;
use mergeplan::record::{DriverPoint, EstimatePoint};
use mergeplan_viz::plot::{
    Metric, PlotError, TrajectoryPoint, TrialMarks, distributions, estimation_marked,
    estimation_single, register_fonts, trajectory,
};
use plotters::style::{FontDesc, FontFamily, FontStyle};
use std::fs;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-plot-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    d
}

#[test]
fn embedded_font_is_registered_and_measures_text() {
    register_fonts().unwrap();
    let font = FontDesc::new(FontFamily::SansSerif, 20.0, FontStyle::Normal);
    let (w, h) = font.box_size("hard brake 65.2 %").unwrap();
    assert!(w > 100 && h > 10, "{w} x {h}");
    // A family that was never registered cannot be laid out: the check above is real.
    let missing = FontDesc::new(FontFamily::Name("no-such-family"), 20.0, FontStyle::Normal);
    assert!(missing.box_size("x").is_err());
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes(bytes[i..i + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn single_estimation_plot_writes_png_and_svg() {
    let dir = tmp("single");
    let stem = dir.join("estimate");
    let pts: Vec<EstimatePoint> = (0..40)
        .map(|i| {
            let t = i as f64 * 0.2;
            let m = 1.0 - 0.5 * (-t).exp();
            EstimatePoint {
                time: t,
                mean: m,
                q05: m - 0.1,
                q95: (m + 0.1).min(1.0),
                driver: None,
            }
        })
        .collect();
    estimation_single(&stem, &pts, 1.0).unwrap();
    let png = fs::read(stem.with_extension("png")).unwrap();
    assert_eq!(png_size(&png), (900, 500));
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    for text in ["true c = 1", "simulation time (s)", "90 % band"] {
        assert!(svg.contains(text), "svg lacks {text}");
    }
    assert!(matches!(
        estimation_single(&stem, &[], 1.0),
        Err(PlotError::NoData(_))
    ));
    // Three learned driver parameters: two rows of panels below c, each titled by its name.
    let learned: Vec<EstimatePoint> = pts
        .iter()
        .map(|p| {
            let mut d = DriverPoint::default();
            for (i, v) in [(1usize, 1.5), (2, 0.8), (3, 2.0)] {
                d.mean[i] = v + 0.01 * p.time;
                d.q05[i] = v - 0.2;
                d.q95[i] = v + 0.3;
                d.truth[i] = v + 0.1;
            }
            EstimatePoint {
                driver: Some(d),
                ..*p
            }
        })
        .collect();
    estimation_single(&stem, &learned, 1.0).unwrap();
    let png = fs::read(stem.with_extension("png")).unwrap();
    assert_eq!(png_size(&png), (900, 500 + 2 * 300));
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    for text in ["time_headway", "a_max", "b_comf"] {
        assert!(svg.contains(text), "svg lacks {text}");
    }
    assert!(!svg.contains("onset_time"));
    assert!(matches!(
        distributions(&dir.join("d"), Metric::MinTtc, &[], &[], &[]),
        Err(PlotError::NoData(_))
    ));
    fs::remove_dir_all(dir).unwrap();
}

/// Vertical lines among `lines` (both ends at one x): their x.
fn verticals(lines: &[Vec<(f64, f64)>]) -> Vec<f64> {
    lines
        .iter()
        .filter(|l| {
            l.len() >= 2
                && l.iter().all(|p| (p.0 - l[0].0).abs() < 0.01)
                && (l[0].1 - l[1].1).abs() > 0.5
        })
        .map(|l| l[0].0)
        .collect()
}

const MERGE_MARK: &str = "#282828";
const BRAKE_MARK: &str = "#9467BD";

#[test]
fn trajectory_plot_marks_the_merge_the_hard_brake_and_the_safety_distance_where_they_are() {
    let dir = tmp("trajectory");
    let stem = dir.join("trajectory");
    // 8 s of a merge: E-T distance falling 30 -> 6.6 m through d_safety = 15 m at 5 s.
    let pts: Vec<TrajectoryPoint> = (0..40)
        .map(|i| {
            let t = 0.2 * i as f64;
            TrajectoryPoint {
                time: t,
                ego_s: -100.0 + 20.0 * t,
                trailing_s: -90.0 + 22.0 * t,
                lead_s: -60.0 + 22.0 * t,
                distance_et: 30.0 - 3.0 * t,
            }
        })
        .collect();
    let marks = TrialMarks {
        merge_time: Some(5.0),
        hard_brake_time: Some(5.4),
    };
    trajectory(&stem, &pts, 15.0, &marks, "a constructed merge").unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    // The E-T distance is the only black curve of the lower chart: its first and last points
    // give the chart's time and distance axes in pixels.
    let black = polylines(&svg, "#000000");
    let curve = black
        .iter()
        .find(|l| l.len() == pts.len())
        .expect("the E-T curve");
    let (a, b) = (curve[0], curve[pts.len() - 1]);
    let (t_end, d_end) = (pts[pts.len() - 1].time, pts[pts.len() - 1].distance_et);
    let x_of = |t: f64| a.0 + t / t_end * (b.0 - a.0);
    let y_of = |d: f64| a.1 + (d - 30.0) / (d_end - 30.0) * (b.1 - a.1);
    // Brake: one vertical line per chart at x(5.4); merge: dashes at x(5.0), both charts.
    let brake = verticals(&polylines(&svg, BRAKE_MARK));
    assert_eq!(brake.len(), 2, "{brake:?}");
    assert!(
        brake.iter().all(|x| (x - x_of(5.4)).abs() < 1.5),
        "{brake:?} vs {}",
        x_of(5.4)
    );
    let merge = verticals(&polylines(&svg, MERGE_MARK));
    assert!(merge.len() >= 4, "{merge:?}");
    assert!(
        merge.iter().all(|x| (x - x_of(5.0)).abs() < 1.5),
        "{merge:?} vs {}",
        x_of(5.0)
    );
    // d_safety: red dashes along y(15).
    let red: Vec<(f64, f64)> = polylines(&svg, "#D62728").into_iter().flatten().collect();
    assert!(red.len() > 4);
    let on_line = red
        .iter()
        .filter(|p| (p.1 - y_of(15.0)).abs() < 1.5)
        .count();
    assert!(
        on_line * 2 > red.len(),
        "{on_line} of {} red points at y(15) = {}",
        red.len(),
        y_of(15.0)
    );
    // Legends name the marks and sit above their chart's curves, never on them.
    let brake_text = text_ys(&svg, "hard brake (5.40 s)");
    let merge_text = text_ys(&svg, "merge (5.00 s)");
    assert_eq!((brake_text.len(), merge_text.len()), (2, 2));
    let ego = polylines(&svg, "#1F77B4");
    let ego_curve = ego.iter().find(|l| l.len() == pts.len()).unwrap();
    let top_of = |l: &[(f64, f64)]| l.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    let bottom_of = |l: &[(f64, f64)]| l.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    assert!(brake_text[0] < top_of(ego_curve) - 8.0);
    assert!(brake_text[1] < top_of(curve) - 8.0 && brake_text[1] > bottom_of(ego_curve));
    // No marks, no mark lines.
    trajectory(&stem, &pts, 15.0, &TrialMarks::default(), "no marks").unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    assert!(polylines(&svg, BRAKE_MARK).is_empty() && polylines(&svg, MERGE_MARK).is_empty());
    assert!(matches!(
        trajectory(&stem, &[], 15.0, &marks, "empty"),
        Err(PlotError::NoData(_))
    ));
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn estimation_plot_marks_the_merge_and_the_hard_brake_with_the_legend_off_the_curve() {
    let dir = tmp("estimation-marks");
    let stem = dir.join("estimation");
    // The estimate rises to 1 near the top of the chart, where a legend inside would sit.
    let pts: Vec<EstimatePoint> = (0..50)
        .map(|i| {
            let t = 0.2 * i as f64;
            let m = 1.0 - 0.6 * (-t).exp();
            EstimatePoint {
                time: t,
                mean: m,
                q05: (m - 0.1).max(0.0),
                q95: m,
                driver: None,
            }
        })
        .collect();
    let marks = TrialMarks {
        merge_time: Some(6.0),
        hard_brake_time: Some(3.0),
    };
    estimation_marked(&stem, &pts, 1.0, &marks).unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    let mean = polylines(&svg, "#1F77B4");
    let curve = mean
        .iter()
        .find(|l| l.len() == pts.len())
        .expect("the mean curve");
    let t_end = pts[pts.len() - 1].time;
    let x_of = |t: f64| curve[0].0 + t / t_end * (curve[pts.len() - 1].0 - curve[0].0);
    let brake = verticals(&polylines(&svg, BRAKE_MARK));
    assert_eq!(brake.len(), 1);
    assert!(
        (brake[0] - x_of(3.0)).abs() < 1.5,
        "{brake:?} vs {}",
        x_of(3.0)
    );
    let merge = verticals(&polylines(&svg, MERGE_MARK));
    assert!(!merge.is_empty() && merge.iter().all(|x| (x - x_of(6.0)).abs() < 1.5));
    let top = curve.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    for text in [
        "estimate ĉ",
        "true c = 1",
        "merge (6.00 s)",
        "hard brake (3.00 s)",
    ] {
        let ys = text_ys(&svg, text);
        assert_eq!(ys.len(), 1, "{text}");
        assert!(
            ys[0] < top - 8.0,
            "legend entry {text} at y {} is not above the curve (top {top})",
            ys[0]
        );
    }
    fs::remove_dir_all(dir).unwrap();
}

/// The y of each box's median line (black, stroke width 3, horizontal), left to right.
fn median_ys(svg: &str) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = svg
        .split("<polyline")
        .skip(1)
        .map(|el| &el[..el.find("/>").unwrap()])
        .filter(|el| {
            attr(el, "stroke").is_some_and(|c| c.eq_ignore_ascii_case("#000000"))
                && attr(el, "stroke-width") == Some("3")
        })
        .filter_map(|el| {
            let pts: Vec<(f64, f64)> = attr(el, "points")?
                .split_whitespace()
                .map(|p| {
                    let (x, y) = p.split_once(',').unwrap();
                    (x.parse().unwrap(), y.parse().unwrap())
                })
                .collect();
            (pts.len() == 2 && (pts[0].1 - pts[1].1).abs() < 0.01)
                .then(|| ((pts[0].0 + pts[1].0) / 2.0, pts[0].1))
        })
        .collect();
    out.sort_by(|a, b| a.0.total_cmp(&b.0));
    out
}

#[test]
fn min_ttc_plot_separates_strategies_that_differ_far_above_ten_seconds() {
    use mergeplan::record::StrategyName;
    use mergeplan::record::TrialRecord;
    // A cooperative-driver panel as the default experiment gives it: every minimum TTC is
    // above a minute, and two strategies differ by a factor of 30 there; a third never
    // closes on anyone (infinite TTC). A linear axis capped at 20 s drew all three on the cap.
    let rec = |strategy: StrategyName, id: u64, ttc: f64| {
        let spec = mergeplan::record::TrialSpec {
            strategy,
            c_true: 1.0,
            trial_id: id,
            seed: id,
        };
        let Ok(out) = synthetic_trial(&spec);
        let mut r = out.record;
        r.min_ttc = ttc;
        r
    };
    let mut records: Vec<TrialRecord> = Vec::new();
    for id in 0..9 {
        let k = id as f64;
        records.push(rec(StrategyName::Fixed0, id, 80.0 + k));
        records.push(rec(StrategyName::Learned, id, 2400.0 + 10.0 * k));
        records.push(rec(StrategyName::Oracle, id, f64::INFINITY));
    }
    let dir = tmp("ttc-log");
    fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("min_ttc");
    let order = [
        StrategyName::Fixed0,
        StrategyName::Learned,
        StrategyName::Oracle,
    ];
    distributions(&stem, Metric::MinTtc, &records, &[], &order).unwrap();
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    let tick = |t: &str| {
        let ys = text_ys(&svg, t);
        assert_eq!(ys.len(), 1, "one tick labelled {t:?}, got {ys:?}");
        ys[0]
    };
    let (y10, y100, y1000, y10000, y_inf) = (
        tick("10"),
        tick("100"),
        tick("1000"),
        tick("10000"),
        tick("∞"),
    );
    // Decades equally spaced (a log axis), the infinite row above the ceiling, as far from
    // it as a decade is from the next: its label clear of the ceiling's, not touching it.
    assert!(((y10 - y100) - (y1000 - y10000)).abs() < 2.0);
    assert!(
        ((y10000 - y_inf) - (y1000 - y10000)).abs() < 2.0,
        "∞ at {y_inf}, 10000 at {y10000}, 1000 at {y1000}"
    );
    // Their text boxes apart, with room to spare (labels are centred on their y; the SVG
    // writes font sizes in points, 1/1.24 of plotters' pixels).
    let all = crate::svg::texts(&svg);
    let height = |text: &str| {
        let t = all.iter().find(|t| t.text == text).unwrap();
        let font = FontDesc::new(FontFamily::SansSerif, t.size * 1.24, FontStyle::Normal);
        font.box_size(text).unwrap().1 as f64
    };
    let clearance = (y10000 - y_inf) - (height("∞") + height("10000")) / 2.0;
    assert!(clearance >= 8.0, "∞ and 10000 only {clearance} px apart");
    // Every label of the y axis clear of the axis' title (rotated, left of them).
    let title = all
        .iter()
        .find(|t| t.text.starts_with("minimum TTC in the main lane"))
        .unwrap();
    let width = |text: &str| {
        let t = all.iter().find(|t| t.text == text).unwrap();
        let font = FontDesc::new(FontFamily::SansSerif, t.size * 1.24, FontStyle::Normal);
        (t.x, font.box_size(text).unwrap().0 as f64)
    };
    let (right, w) = width("10000");
    let title_half = title.size * 1.24 / 2.0;
    assert!(
        right - w > title.x + title_half + 4.0,
        "10000 (from {} to {right}) runs into the axis title (at {} ± {title_half})",
        right - w,
        title.x
    );
    let medians = median_ys(&svg);
    assert_eq!(medians.len(), 3, "{medians:?}");
    // Median of fixed0 (84 s) between the 10 and 100 s ticks, near log10(84) = 1.92; of
    // learned (2440 s) between 1000 and 10000 s; of oracle on the infinite row. Tick labels
    // are centred on their value, so compare against the labels' y with a few pixels' slack.
    let decade = y10 - y100;
    let expect = |log10: f64| y10 - (log10 - 1.0) * decade;
    assert!(
        (medians[0].1 - expect(84f64.log10())).abs() < 4.0,
        "{medians:?}"
    );
    assert!(
        (medians[1].1 - expect(2440f64.log10())).abs() < 4.0,
        "{medians:?}"
    );
    assert!((medians[2].1 - y_inf).abs() < 4.0, "{medians:?}");
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn box_annotations_stay_clear_of_each_other_and_of_the_axis_ticks() {
    use mergeplan::record::{StrategyName, TrialRecord};
    // Five strategies with every rate at 100 %, the widest numbers the annotations write;
    // trials that merge between 6 and 8 s.
    let strategies = [
        StrategyName::Learned,
        StrategyName::Fixed0,
        StrategyName::Fixed1,
        StrategyName::Oracle,
        StrategyName::Sidm,
    ];
    let mut records: Vec<TrialRecord> = Vec::new();
    for &strategy in &strategies {
        for id in 0..12u64 {
            let spec = mergeplan::record::TrialSpec {
                strategy,
                c_true: 0.0,
                trial_id: id,
                seed: id,
            };
            let Ok(out) = synthetic_trial(&spec);
            let mut r = out.record;
            (r.hard_brake, r.close_approach) = (true, true);
            r.time_to_merge = Some(6.0 + id as f64 / 6.0);
            records.push(r);
        }
    }
    let dir = tmp("annotations");
    fs::create_dir_all(&dir).unwrap();
    for metric in [Metric::MinTtc, Metric::TimeToMerge] {
        let stem = dir.join("d");
        distributions(&stem, metric, &records, &[], &strategies).unwrap();
        let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
        let all = crate::svg::texts(&svg);
        let lines: Vec<&crate::svg::Text> = all
            .iter()
            .filter(|t| {
                t.text.starts_with("hard brake")
                    || t.text.starts_with("close approach")
                    || t.text.starts_with("n = ")
            })
            .collect();
        assert_eq!(lines.len(), 3 * strategies.len(), "{metric:?}");
        // A line's horizontal extent by its anchor (the SVG font size is 1/1.24 of plotters'
        // pixel size).
        let extent = |t: &crate::svg::Text| {
            let font = FontDesc::new(FontFamily::SansSerif, t.size * 1.24, FontStyle::Normal);
            let w = font.box_size(&t.text).unwrap().0 as f64;
            match t.anchor.as_str() {
                "middle" => (t.x - w / 2.0, t.x + w / 2.0),
                "end" => (t.x - w, t.x),
                _ => (t.x, t.x + w),
            }
        };
        for (i, a) in lines.iter().enumerate() {
            for b in &lines[i + 1..] {
                if (a.y - b.y).abs() < 8.0 {
                    let ((a0, a1), (b0, b1)) = (extent(a), extent(b));
                    assert!(
                        a1 + 6.0 <= b0 || b1 + 6.0 <= a0,
                        "{metric:?}: {:?} and {:?} overlap",
                        a.text,
                        b.text
                    );
                }
            }
        }
        // No number of the y axis in the band of the annotations: it would read as data.
        let lowest_line = lines.iter().map(|t| t.y).fold(f64::NEG_INFINITY, f64::max);
        let ticks: Vec<&crate::svg::Text> = all
            .iter()
            .filter(|t| t.anchor == "end" && t.text.parse::<f64>().is_ok())
            .collect();
        assert!(!ticks.is_empty());
        for t in ticks {
            assert!(
                t.y > lowest_line + 8.0,
                "{metric:?}: tick {:?} at {}",
                t.text,
                t.y
            );
        }
    }
    fs::remove_dir_all(dir).unwrap();
}
