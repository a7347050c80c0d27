//! A study (the library side of `mergeplan experiment`) runs end to end, and a dry run is
//! kept apart from a real one.

use mergeplan::experiment::{ExperimentError, Hooks, StudyOptions, run_study, synthetic_trial};
use mergeplan::experiment_config::ExperimentConfig;
use std::fs;

fn tmp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("mergeplan-study-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    d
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
    let out = run_study(&opts, &exp, t.to_string(), synthetic_trial, &Hooks::SILENT).unwrap();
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
    let out_dry = run_study(&dry_opts, &exp, t.to_string(), never, &Hooks::SILENT).unwrap();
    assert_eq!(out_dry.run.completed, 30);
    // Same records as the synthetic run above (the thread count changes nothing).
    assert_eq!(out_dry.summary.strategies, out.summary.strategies);
    let resume_real = StudyOptions {
        out_dir: dry.clone(),
        resume: true,
        ..opts.clone()
    };
    let err = run_study(
        &resume_real,
        &exp,
        t.to_string(),
        synthetic_trial,
        &Hooks::SILENT,
    )
    .unwrap_err();
    assert!(err.to_string().contains("dry_run"), "{err}");
    fs::remove_dir_all(&dry).unwrap();
    // A configuration text that does not carry the overrides is refused, but one that
    // differs only in the thread count is not.
    let stale = "[experiment]\ntrials = 500\n".to_string();
    let err = run_study(&opts, &exp, stale, synthetic_trial, &Hooks::SILENT).unwrap_err();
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
    let again = run_study(
        &resume,
        &exp,
        t3.to_string(),
        synthetic_trial,
        &Hooks::SILENT,
    )
    .unwrap();
    assert_eq!((again.run.already_done, again.run.completed), (30, 0));
    fs::remove_dir_all(dir).unwrap();
}
