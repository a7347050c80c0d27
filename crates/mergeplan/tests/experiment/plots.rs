//! Plots render with the embedded font (no system fonts needed), and a study (the library
//! side of `mergeplan experiment`) runs end to end.

use mergeplan::experiment::{ExperimentError, StudyOptions, run_study, synthetic_trial};
use mergeplan::plan::ExperimentConfig;
use mergeplan::plot::{Metric, PlotError, distributions, estimation_single, register_fonts};
use mergeplan::record::EstimatePoint;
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
            }
        })
        .collect();
    estimation_single(&stem, &pts, 1.0).unwrap();
    let png = fs::read(stem.with_extension("png")).unwrap();
    assert_eq!(png_size(&png), (900, 480));
    let svg = fs::read_to_string(stem.with_extension("svg")).unwrap();
    for text in ["true c = 1", "simulation time (s)", "90 % band"] {
        assert!(svg.contains(text), "svg lacks {text}");
    }
    assert!(matches!(
        estimation_single(&stem, &[], 1.0),
        Err(PlotError::NoData(_))
    ));
    assert!(matches!(
        distributions(&dir.join("d"), Metric::MinTtc, &[], &[], &[]),
        Err(PlotError::NoData(_))
    ));
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn study_runs_end_to_end_and_a_dry_run_is_kept_apart() {
    let dir = tmp("cmd");
    let exp = ExperimentConfig {
        trials: 6,
        seed: 5,
        ..ExperimentConfig::default()
    };
    let mut t = toml::Table::new();
    t.insert("experiment".into(), toml::Value::try_from(&exp).unwrap());
    let opts = StudyOptions {
        threads: Some(2),
        plots: false,
        ..StudyOptions::new(&dir)
    };
    let out = run_study(&opts, &exp, t.to_string(), synthetic_trial).unwrap();
    assert_eq!(out.run.completed, 30);
    assert_eq!(out.summary.trials_missing, 0);
    assert_eq!(out.summary.strategies.len(), 10);
    assert!(out.plots.is_empty());
    // A dry run never runs the real trial function, and its directory is marked so that a
    // real run cannot resume it.
    let dry = tmp("dry");
    let dry_opts = StudyOptions {
        dry_run: true,
        plots: false,
        ..StudyOptions::new(&dry)
    };
    let never =
        |_: &mergeplan::record::TrialSpec| -> Result<mergeplan::record::TrialOutput, String> {
            panic!("the real trial function ran in a dry run")
        };
    let out_dry = run_study(&dry_opts, &exp, t.to_string(), never).unwrap();
    assert_eq!(out_dry.run.completed, 30);
    // Same records as the synthetic run above (the thread count changes nothing).
    assert_eq!(out_dry.summary.strategies, out.summary.strategies);
    let resume_real = StudyOptions {
        out_dir: dry.clone(),
        resume: true,
        ..opts.clone()
    };
    let err = run_study(&resume_real, &exp, t.to_string(), synthetic_trial).unwrap_err();
    assert!(err.to_string().contains("dry_run"), "{err}");
    fs::remove_dir_all(&dry).unwrap();
    // A configuration text that does not carry the overrides is refused, but one that
    // differs only in the thread count is not.
    let stale = "[experiment]\ntrials = 500\n".to_string();
    let err = run_study(&opts, &exp, stale, synthetic_trial).unwrap_err();
    assert!(matches!(err, ExperimentError::ConfigTextMismatch), "{err}");
    let threads = ExperimentConfig {
        threads: Some(3),
        ..exp.clone()
    };
    let mut t3 = toml::Table::new();
    t3.insert(
        "experiment".into(),
        toml::Value::try_from(&threads).unwrap(),
    );
    let resume = StudyOptions {
        resume: true,
        ..opts.clone()
    };
    let again = run_study(&resume, &exp, t3.to_string(), synthetic_trial).unwrap();
    assert_eq!((again.run.already_done, again.run.completed), (30, 0));
    fs::remove_dir_all(dir).unwrap();
}
